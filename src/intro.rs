//! The intro's timeline: the built-in one (checked at build time, compiled
//! into the binary) or a file given with `--timeline`, watched for changes so
//! a scene can be edited while it plays; and the moment the intro shows at
//! `t`, its lights following the song.

use raytro_engine::timeline::{TimelineError, Moment, Timeline, MAX_SOURCE_BYTES};
use raytro_synth::Song;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// Path of the built-in timeline, as error messages name it.
pub const BUILTIN_PATH: &str = "assets/intro.timeline";
/// The built-in timeline's text.
pub const BUILTIN: &str = include_str!("../assets/intro.timeline");

/// The built-in timeline. `build.rs` parses the same text and fails the build
/// on any error, so this cannot fail at run time.
pub fn builtin() -> Timeline {
    Timeline::parse(BUILTIN).unwrap_or_else(|e| unreachable!("{}", describe(BUILTIN_PATH, BUILTIN.as_bytes(), &e)))
}

/// The moment the intro shows at `t`: the timeline's, with every light that
/// has a `pulse` following `song`'s pulse track (its kick). The song is a pure
/// function of `t`, so the frame still is, whether or not the sound plays:
/// every path that shows a frame (player, `render`, `scene`, `bench`) comes here.
pub fn moment<'a>(timeline: &'a Timeline, song: &Song, t: f32) -> Moment<'a> {
    timeline.eval_synced(t, song.pulse(t))
}

/// `file:line:column: reason`, with the offending word quoted.
pub fn describe(path: &str, src: &[u8], e: &TimelineError) -> String {
    // The offending word is a token of a line that was read, so it is UTF-8.
    let span = e.found.start as usize..(e.found.start + e.found.len) as usize;
    let found = src.get(span).and_then(|b| std::str::from_utf8(b).ok()).unwrap_or("");
    let found = if found.is_empty() { String::new() } else { format!(" `{found}`") };
    format!("{path}:{}:{}: {}{found}", e.line, e.column, e.message)
}

/// Reads and parses a timeline file; the error is one line. At most one
/// byte past the size limit is read, so `/dev/zero` fails at once.
pub fn load(path: &Path) -> Result<Timeline, String> {
    let mut src = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_SOURCE_BYTES as u64 + 1).read_to_end(&mut src))
        .map_err(|e| format!("{}: cannot read the timeline: {e}", path.display()))?;
    Timeline::parse_bytes(&src).map_err(|e| describe(&path.display().to_string(), &src, &e))
}

/// Where the timeline comes from.
pub enum Source {
    Builtin,
    File(PathBuf),
}

impl Source {
    pub fn new(path: Option<PathBuf>) -> Source {
        path.map_or(Source::Builtin, Source::File)
    }
    pub fn load(&self) -> Result<Timeline, String> {
        match self {
            Source::Builtin => Ok(builtin()),
            Source::File(p) => load(p),
        }
    }
}

/// A timeline file reloaded when it changes on disk; a broken edit keeps the
/// last good timeline.
pub struct Watched {
    path: PathBuf,
    modified: Option<SystemTime>,
    pub timeline: Timeline,
}

impl Watched {
    pub fn new(path: PathBuf) -> Result<Watched, String> {
        let modified = mtime(&path);
        let timeline = load(&path)?;
        Ok(Watched { path, modified, timeline })
    }

    /// Reloads if the file's modification time changed: `Some(Ok)` when the
    /// new timeline is in use, `Some(Err(line))` when it is broken.
    pub fn poll(&mut self) -> Option<Result<(), String>> {
        let now = mtime(&self.path);
        if now == self.modified {
            return None;
        }
        self.modified = now;
        Some(load(&self.path).map(|t| self.timeline = t))
    }
}

fn mtime(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}
