//! Reading a song file (with the `std` feature): at most one byte past
//! [`MAX_SOURCE_BYTES`] is read, so `/dev/zero` fails at once, and every
//! error is one line, `FILE:LINE:COLUMN: reason`, like the timeline's.

use crate::{MAX_SOURCE_BYTES, Song};
use std::format;
use std::io::Read;
use std::path::Path;
use std::string::String;
use std::vec::Vec;

/// Reads and parses the song file at `path`; the error is one line.
pub fn load(path: &Path) -> Result<Song, String> {
    let mut src = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_SOURCE_BYTES as u64 + 1).read_to_end(&mut src))
        .map_err(|e| format!("{}: cannot read the song: {e}", path.display()))?;
    Song::parse_bytes(&src).map_err(|e| {
        // The offending word is a word of a line that was read, so it is UTF-8.
        let span = e.start as usize..(e.start + e.len) as usize;
        let found = src.get(span).and_then(|b| core::str::from_utf8(b).ok()).unwrap_or("");
        let found = if found.is_empty() { String::new() } else { format!(" `{found}`") };
        format!("{}:{}:{}: {}{found}", path.display(), e.line, e.column, e.message)
    })
}
