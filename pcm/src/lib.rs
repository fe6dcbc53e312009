//! Sound out, and the picture clock that follows it: both builds (the
//! player and the 64 KiB build) play the soundtrack and time the picture
//! with this crate. [`writer`] is the loop that writes the soundtrack to a
//! device and measures what it has played; the device is ALSA's
//! `libasound.so.2`, opened at run time, on Linux (`alsa`) and waveOut on
//! Windows (`waveout`); [`clock`] is the picture
//! clock that follows the measures, and the sound's state the picture reads.
//! `no_std` without an allocator.
#![no_std]

#[cfg(unix)]
pub mod alsa;
pub mod clock;
#[cfg(windows)]
pub mod waveout;
pub mod writer;

#[cfg(unix)]
pub use alsa::{SoundError, Pcm};
#[cfg(windows)]
pub use waveout::{SoundError, Pcm};

impl SoundError {
    /// The one line both builds say when there is no sound, in parts:
    /// `no sound: WHAT (REASON); playing silent`, without the parentheses
    /// when there is no reason.
    pub fn silent_line(&self) -> [&'static [u8]; 6] {
        let (what, reason) = self.parts();
        let (open, close): (&[u8], &[u8]) = if reason.is_empty() { (b"", b"") } else { (b" (", b")") };
        [b"no sound: ", what.as_bytes(), open, reason, close, b"; playing silent"]
    }
}

#[cfg(all(test, unix))]
mod tests {
    extern crate std;
    use super::*;

    #[test]
    fn the_silent_line_has_parentheses_only_around_a_reason() {
        assert_eq!(SoundError::NoLibrary.silent_line().concat(), b"no sound: cannot load libasound.so.2, the ALSA library; playing silent");
        let line = SoundError::NoDevice(c"No such device").silent_line().concat();
        assert_eq!(line, b"no sound: cannot open the sound device `default` (No such device); playing silent");
    }
}
