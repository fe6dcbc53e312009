//! The soundtrack around the synthesiser (`synth/`): the built-in song
//! (checked at build time) or a `--song` file (`source`), the whole
//! soundtrack as PCM and WAV (`wav`), and the player's sound (`live`). While
//! the intro plays, one thread renders the song from frame 0 into memory,
//! far ahead of playback; another writes it to ALSA's default device from
//! where the picture starts (`raytro_pcm::writer`, as in the 64 KiB build),
//! and measures what the device has played, the clock the picture follows
//! (`raytro_pcm::clock`). The picture waits at its first moment until the
//! sound is there (at `--start 80` the synthesiser first renders 80 s of
//! music: a second or two), so the two start together. The intro's length
//! is the timeline's: the song is cut there, or followed by silence if it
//! is shorter.

mod live;
mod source;
mod wav;

pub use live::{Options, Sound};
pub use source::{builtin, describe, load, load_source, BUILTIN, BUILTIN_PATH};
pub use wav::{intro_frames, soundtrack, wav};
