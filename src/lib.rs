//! raytro around its engine, in a folder per program: the windowed player
//! (`player`), the headless renderer and scene dump (`headless`) and the
//! benches (`bench`), and what they share: the command line (`cli`), the
//! intro's timeline (`intro`), its sound (`audio`), frames on all cores
//! (`render`) and the engine's frame step with this crate's threads and
//! clock (`present`). The engine (`engine/`) knows nothing of windows,
//! files or threads; this crate supplies them.

pub mod audio;
pub mod bench;
pub mod cli;
#[cfg(windows)]
pub mod console;
pub mod headless;
pub mod intro;
pub mod player;
pub mod present;
pub mod render;

pub use raytro_engine as engine;
