//! The command line: `--start T` and `--hold T` as for the player (times
//! are read by the same reader, `raytro_lex::seconds`), and
//! `--frame T WxH`, which writes one frame as a binary PPM to stdout (the
//! hook tests use to compare this build with `raytro render`). A mistake is
//! one line naming the culprit.

use raytro_engine::frame::MAX_SIDE;
use raytro_lex::{seconds, NotSeconds};

/// What the run does.
#[derive(Clone, Copy, PartialEq)]
pub enum Mode {
    /// Play from `start` in a window; with `hold`, show that moment only.
    Play { start: f32, hold: Option<f32> },
    /// Write the frame at `t` of `width × height` pixels to stdout.
    Frame { t: f32, width: u32, height: u32 },
}

/// A bad argument, as its one-line message.
pub type Bad = crate::sys::Message;

const OPTIONS: &[u8] = b" (options: --start T, --hold T, --frame T WxH)";

/// Parses the arguments after the program name, for an intro `end` seconds long.
pub fn parse(mut args: impl Iterator<Item = &'static [u8]>, end: f32) -> Result<Mode, Bad> {
    let (mut start, mut hold, mut frame) = (None, None, None);
    while let Some(arg) = args.next() {
        let mut value = |flag: &'static [u8]| args.next().ok_or([flag as &[u8], b" needs a value", b"", b""]);
        match arg {
            b"--start" => start = Some(time(b"--start", value(b"--start")?, end)?),
            b"--hold" => hold = Some(time(b"--hold", value(b"--hold")?, end)?),
            b"--frame" => {
                let t = time(b"--frame", value(b"--frame")?, end)?;
                let size = size(args.next().ok_or([b"--frame" as &[u8], b" needs a time and a size WxH", b"", b""])?)?;
                frame = Some((t, size));
            }
            _ => return Err([b"unknown argument `", arg, b"`", OPTIONS]),
        }
    }
    match frame {
        Some(_) if start.is_some() || hold.is_some() => Err([b"--frame" as &[u8], b" goes alone, without --start or --hold", b"", b""]),
        Some((t, (width, height))) => Ok(Mode::Frame { t, width, height }),
        None => Ok(Mode::Play { start: start.unwrap_or(0.0), hold }),
    }
}

/// A time in seconds from 0 to `end`, read as the player reads it
/// ([`raytro_lex::seconds`]).
fn time(flag: &'static [u8], text: &'static [u8], end: f32) -> Result<f32, Bad> {
    match core::str::from_utf8(text).map(seconds) {
        Ok(Ok(t)) if t > end => Err([flag, b" ", text, b": past the end of the intro"]),
        Ok(Ok(t)) => Ok(t),
        Ok(Err(NotSeconds::Negative)) => Err([flag, b" ", text, b": times cannot be negative"]),
        _ => Err([flag, b": expected a time in seconds, got `", text, b"`"]),
    }
}

/// `WxH`, each side from 1 to [`MAX_SIDE`].
fn size(text: &'static [u8]) -> Result<(u32, u32), Bad> {
    let bad = [b"--frame: expected a size WIDTHxHEIGHT like 1280x720, got `" as &[u8], text, b"`", b""];
    let x = text.iter().position(|&b| b == b'x' || b == b'X').ok_or(bad)?;
    match (side(&text[..x]), side(&text[x + 1..])) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(bad),
    }
}

/// A decimal number from 1 to [`MAX_SIDE`].
fn side(digits: &[u8]) -> Option<u32> {
    let mut n = 0u32;
    for &d in digits {
        if !d.is_ascii_digit() || n > MAX_SIDE {
            return None;
        }
        n = n * 10 + (d - b'0') as u32;
    }
    (1..=MAX_SIDE).contains(&n).then_some(n)
}
