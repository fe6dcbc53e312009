//! Sound out, and the picture clock that follows it: both builds (the
//! player and the 64 KiB build) play the soundtrack and time the picture
//! with this crate. [`writer`] is the loop that writes the soundtrack to a
//! device and measures what it has played; [`alsa`] is the device on Linux
//! (ALSA's `libasound.so.2`, opened at run time); [`clock`] is the picture
//! clock that follows the measures, and the sound's state the picture reads.
//! `no_std` without an allocator.
#![no_std]

pub mod alsa;
pub mod clock;
pub mod writer;

use core::ffi::CStr;

/// Why there is no sound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Error {
    /// `libasound.so.2` (or one of its functions) cannot be loaded.
    NoLibrary,
    /// The default device cannot be opened: the device's reason.
    NoDevice(&'static CStr),
    /// The device refuses 16-bit stereo at the rate asked: its reason.
    Refused(&'static CStr),
    /// Writing failed and could not be recovered: the device's reason.
    Write(&'static CStr),
}

impl Error {
    /// What went wrong, in words, and the device's reason (empty if none).
    pub fn parts(&self) -> (&'static str, &'static [u8]) {
        match self {
            Error::NoLibrary => ("cannot load libasound.so.2, the ALSA library", b""),
            Error::NoDevice(r) => ("cannot open the sound device `default`", r.to_bytes()),
            Error::Refused(r) => ("the sound device refuses 16-bit stereo", r.to_bytes()),
            Error::Write(r) => ("the sound device failed", r.to_bytes()),
        }
    }

    /// The one line both builds say when there is no sound, in parts:
    /// `no sound: WHAT (REASON); playing silent`, without the parentheses
    /// when there is no reason.
    pub fn silent_line(&self) -> [&'static [u8]; 6] {
        let (what, reason) = self.parts();
        let (open, close): (&[u8], &[u8]) = if reason.is_empty() { (b"", b"") } else { (b" (", b")") };
        [b"no sound: ", what.as_bytes(), open, reason, close, b"; playing silent"]
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    #[test]
    fn the_silent_line_has_parentheses_only_around_a_reason() {
        assert_eq!(Error::NoLibrary.silent_line().concat(), b"no sound: cannot load libasound.so.2, the ALSA library; playing silent");
        let line = Error::NoDevice(c"No such device").silent_line().concat();
        assert_eq!(line, b"no sound: cannot open the sound device `default` (No such device); playing silent");
    }
}
