//! raytro around its engine: the windowed player, the headless renderer, the
//! scene dump and the bench. The engine (`engine/`) knows nothing of windows,
//! files or threads; this crate supplies them.

pub mod audio;
pub mod bench;
pub mod cli;
#[cfg(windows)]
pub mod console;
pub mod image;
pub mod intro;
pub mod player;
pub mod render;
pub mod scene_json;
pub mod shown;

pub use raytro_engine as engine;
