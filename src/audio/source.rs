//! Where the song comes from: the built-in one, or a `--song` file, and its
//! errors as one line each.

use raytro_synth::{SongError, Song};
use std::path::Path;
use std::sync::Arc;

/// Path of the built-in song, as error messages name it.
pub const BUILTIN_PATH: &str = "assets/intro.song";
/// The built-in song's text.
pub const BUILTIN: &str = include_str!("../../assets/intro.song");

/// The built-in song. `build.rs` parses the same text and fails the build on
/// any error, so this cannot fail at run time.
pub fn builtin() -> Arc<Song> {
    Arc::new(Song::parse(BUILTIN).unwrap_or_else(|e| unreachable!("{}", describe(BUILTIN_PATH, BUILTIN, &e))))
}

/// `file:line:column: reason`, with the offending word quoted.
pub fn describe(path: &str, src: &str, e: &SongError) -> String {
    let found = e.found(src);
    let found = if found.is_empty() { String::new() } else { format!(" `{found}`") };
    format!("{path}:{}:{}: {}{found}", e.line, e.column, e.message)
}

/// Reads and parses a song file; the error is one line.
pub fn load(path: &Path) -> Result<Arc<Song>, String> {
    raytro_synth::load(path).map(Arc::new)
}

/// The song of `--song FILE`, or the built-in one.
pub fn load_source(path: Option<&Path>) -> Result<Arc<Song>, String> {
    path.map_or_else(|| Ok(builtin()), load)
}

