//! The song text's parser (`docs/song.md`): lines of words, a header of
//! settings, then blocks. Errors are `line:column: reason` like the
//! timeline's, located with `raytro_lex`.

use crate::model::{
    ACCENT, SongError, HOLD, MAX_PATCHES, MAX_PATTERNS, MAX_PLACEMENTS, MAX_PATTERN_STEPS, MAX_SONG_TRACKS,
    MAX_LANES, MAX_RAMPS, NOTE, Patch, Pattern, Placement, REST, Ramp, SOFT, STEPS_PER_BAR, Song, Track,
};
use crate::RATE;
use crate::props::{self, FILTERS, Lead, WAVES};
use raytro_lex::{decimal, line_column};

/// Tokens of one line: at most this many words.
const MAX_WORDS: usize = 80;

#[derive(Clone, Copy, Default)]
struct Word<'a> {
    text: &'a str,
    /// Byte offset in the source.
    start: usize,
}

#[derive(Clone, Copy, PartialEq)]
enum Block {
    Header,
    Patch,
    /// The pattern being read and where its keyword stands (for "no steps").
    Pattern(usize),
    Track,
}

struct Parser<'a> {
    src: &'a str,
    song: Song,
    block: Block,
    patch_names: [&'a str; MAX_PATCHES],
    pattern_names: [&'a str; MAX_PATTERNS],
    track_names: [&'a str; MAX_SONG_TRACKS],
    pulse: Option<Word<'a>>,
    /// The master's fade, in bars (frames once the tempo is known).
    fade: Option<(f32, f32)>,
}

type Props = [(&'static str, usize)];

const HEADER_PROPS: &Props = &[
    ("bpm", 1),
    ("master", 1),
    ("tail", 1),
    ("delay", 3),
    ("reverb", 2),
    ("pulse", 1),
    ("fade", 2),
];

/// The parameters a ramp moves, by name; a ramp's `param` is the index.
const RAMP_PARAMS: [&str; 5] = ["cutoff", "gain", "delay", "reverb", "drive"];
/// The ranges of the ramped parameters, as the patch properties clamp them.
const RAMP_RANGES: [(f32, f32); 5] = [(10.0, 0.45 * RATE as f32), (0.0, 4.0), (0.0, 2.0), (0.0, 2.0), (0.0, 8.0)];

/// Longest song text, in bytes: far more than a song of the format's
/// limits needs, little enough to read at once.
pub const MAX_SOURCE_BYTES: usize = 1 << 18;
/// Longest music, in seconds: a song's length and so its render are bounded
/// (the `tail` comes on top, 30 s at most).
pub const MAX_SECONDS: u32 = 600;

const TOO_LONG: &str = "the song is longer than 256 KiB (262144 bytes)";

impl Song {
    /// Parses a song text (`docs/song.md`).
    pub fn parse(text: &str) -> Result<Song, SongError> {
        if text.len() > MAX_SOURCE_BYTES {
            return Err(error_in(text.as_bytes(), MAX_SOURCE_BYTES, TOO_LONG));
        }
        parse(text)
    }

    /// Parses a song file's bytes: too long a file or invalid UTF-8 is an
    /// error at its line and column too.
    pub fn parse_bytes(src: &[u8]) -> Result<Song, SongError> {
        if src.len() > MAX_SOURCE_BYTES {
            return Err(error_in(src, MAX_SOURCE_BYTES, TOO_LONG));
        }
        match core::str::from_utf8(src) {
            Ok(text) => parse(text),
            Err(e) => Err(error_in(src, e.valid_up_to(), "invalid UTF-8: a song is UTF-8 text")),
        }
    }
}

/// An error about nothing in particular at byte `at` of `src`, which need not be UTF-8.
fn error_in(src: &[u8], at: usize, message: &'static str) -> SongError {
    let (line, column) = line_column(src, at);
    SongError { line, column, message, start: at as u32, len: 0 }
}

/// A song with the defaults of every setting and nothing in its tables.
fn blank() -> Song {
    Song {
        bpm: 120.0,
        master: 1.0,
        tail: 2.0,
        delay_steps: 3.0,
        delay_feedback: 0.0,
        delay_damp: 0.3,
        reverb_size: 0.5,
        reverb_damp: 0.5,
        pulse_track: None,
        end_step: 0,
        patches: [Patch::DEFAULT; MAX_PATCHES],
        patterns: [Pattern::default(); MAX_PATTERNS],
        steps: [REST; MAX_PATTERN_STEPS],
        tracks: [Track::default(); MAX_SONG_TRACKS],
        placements: [Placement::default(); MAX_PLACEMENTS],
        n_patches: 0,
        n_patterns: 0,
        n_steps: 0,
        n_tracks: 0,
        n_placements: 0,
        ramps: [Ramp::default(); MAX_RAMPS],
        n_ramps: 0,
        fade_start: 0,
        fade_end: 0,
    }
}

fn parse(src: &str) -> Result<Song, SongError> {
    let mut p = Parser {
        src,
        song: blank(),
        block: Block::Header,
        patch_names: [""; MAX_PATCHES],
        pattern_names: [""; MAX_PATTERNS],
        track_names: [""; MAX_SONG_TRACKS],
        pulse: None,
        fade: None,
    };
    let mut offset = 0;
    for line in src.split('\n') {
        let mut words = [Word::default(); MAX_WORDS];
        let n = p.words(line, offset, &mut words)?;
        offset += line.len() + 1;
        if n > 0 {
            p.command(&words[..n])?;
        }
    }
    p.close_block()?;
    if p.song.n_tracks == 0 {
        return Err(p.error_at(src.len(), "the song has no tracks", 0));
    }
    if p.song.end_step == 0 {
        return Err(p.error_at(src.len(), "the song places no patterns", 0));
    }
    if let Some((from, to)) = p.fade {
        (p.song.fade_start, p.song.fade_end) = (p.bar_frame(from), p.bar_frame(to));
    }
    if let Some(w) = p.pulse {
        match find(&p.track_names[..p.song.n_tracks as usize], w.text) {
            Some(i) => p.song.pulse_track = Some(i as u8),
            None => return Err(p.error(&w, "unknown track")),
        }
    }
    Ok(p.song)
}

fn find(names: &[&str], name: &str) -> Option<usize> {
    names.iter().position(|n| *n == name)
}

impl<'a> Parser<'a> {
    fn error_at(&self, start: usize, message: &'static str, len: usize) -> SongError {
        let start = start.min(self.src.len());
        SongError { len: len as u32, ..error_in(self.src.as_bytes(), start, message) }
    }

    fn error(&self, w: &Word, message: &'static str) -> SongError {
        self.error_at(w.start, message, w.text.len())
    }

    /// An error about something missing after word `w`.
    fn missing(&self, w: &Word, message: &'static str) -> SongError {
        self.error_at(w.start + w.text.len(), message, 0)
    }

    fn words(
        &self,
        line: &'a str,
        offset: usize,
        out: &mut [Word<'a>; MAX_WORDS],
    ) -> Result<usize, SongError> {
        // A comment starts with a word that starts with `#` (so `F#3` is a note).
        let mut n = 0;
        let mut rest = line;
        while let Some(begin) = rest.find(|c: char| !c.is_ascii_whitespace()) {
            let tail = &rest[begin..];
            let len = tail
                .find(|c: char| c.is_ascii_whitespace())
                .unwrap_or(tail.len());
            let word = Word {
                text: &tail[..len],
                start: offset + (line.len() - tail.len()),
            };
            if word.text.starts_with('#') {
                break;
            }
            if n == MAX_WORDS {
                return Err(self.error(&word, "too many words on one line (80 at most)"));
            }
            out[n] = word;
            n += 1;
            rest = &tail[len..];
        }
        Ok(n)
    }

    fn number(&self, w: &Word) -> Result<f32, SongError> {
        decimal(w.text).ok_or_else(|| self.error(w, "expected a number"))
    }

    /// The numbers after the property word: exactly `count` of them.
    fn values(&self, words: &[Word], count: usize, out: &mut [f32; 4]) -> Result<(), SongError> {
        if words.len() < count + 1 {
            return Err(self.missing(&words[words.len() - 1], "missing a value"));
        }
        if let Some(extra) = words.get(count + 1) {
            return Err(self.error(extra, "unexpected extra word"));
        }
        for i in 0..count {
            out[i] = self.number(&words[i + 1])?;
        }
        Ok(())
    }

    fn name(&self, words: &[Word<'a>], what: &'static str) -> Result<&'a str, SongError> {
        let Some(w) = words.get(1) else {
            return Err(self.missing(&words[0], what));
        };
        if !w
            .text
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_')
            || w.text.as_bytes()[0].is_ascii_digit()
        {
            return Err(self.error(
                w,
                "a name is letters, digits and `_`, not starting with a digit",
            ));
        }
        Ok(w.text)
    }

    fn close_block(&mut self) -> Result<(), SongError> {
        if let Block::Pattern(at) = self.block {
            let pattern = &self.song.patterns[self.song.n_patterns as usize - 1];
            if pattern.lanes == 0 || pattern.len == 0 {
                return Err(self.error_at(at, "the pattern has no steps", 7));
            }
        }
        Ok(())
    }

    fn command(&mut self, words: &[Word<'a>]) -> Result<(), SongError> {
        let head = &words[0];
        match head.text {
            "patch" | "pattern" | "track" => {
                self.close_block()?;
                return self.open(words);
            }
            _ => {}
        }
        match self.block {
            Block::Header => self.header(words),
            Block::Patch => self.patch_property(words),
            Block::Pattern(_) => self.lane(words),
            Block::Track if matches!(head.text, "duck" | "ramp") => self.track_property(words),
            Block::Track => self.placement(words),
        }
    }

    /// Checks a new block's name against those of its kind (`names`, `max` at most).
    fn check_new(&self, words: &[Word<'a>], names: &[&str], max: usize, what: [&'static str; 2]) -> Result<(), SongError> {
        if find(names, words[1].text).is_some() {
            return Err(self.error(&words[1], what[0]));
        }
        if names.len() == max {
            return Err(self.error(&words[0], what[1]));
        }
        Ok(())
    }

    /// An error if a word follows the first `n` of `words`.
    fn no_extra(&self, words: &[Word], n: usize) -> Result<(), SongError> {
        match words.get(n) {
            Some(extra) => Err(self.error(extra, "unexpected extra word")),
            None => Ok(()),
        }
    }

    fn open(&mut self, words: &[Word<'a>]) -> Result<(), SongError> {
        let head = &words[0];
        let name = self.name(words, "missing a name")?;
        match head.text {
            "patch" => self.open_patch(words, name),
            "pattern" => self.open_pattern(words, name),
            _ => self.open_track(words, name),
        }
    }

    fn open_patch(&mut self, words: &[Word<'a>], name: &'a str) -> Result<(), SongError> {
        let n = self.song.n_patches as usize;
        let what = ["a patch of this name is already defined", "too many patches (16 at most)"];
        self.check_new(words, &self.patch_names[..n], MAX_PATCHES, what)?;
        self.no_extra(words, 2)?;
        self.patch_names[n] = name;
        self.song.n_patches += 1;
        self.block = Block::Patch;
        Ok(())
    }

    fn open_pattern(&mut self, words: &[Word<'a>], name: &'a str) -> Result<(), SongError> {
        let n = self.song.n_patterns as usize;
        let what = ["a pattern of this name is already defined", "too many patterns (64 at most)"];
        self.check_new(words, &self.pattern_names[..n], MAX_PATTERNS, what)?;
        self.no_extra(words, 2)?;
        self.pattern_names[n] = name;
        let s = &mut self.song;
        s.patterns[n] = Pattern { start: s.n_steps, len: 0, lanes: 0 };
        s.n_patterns += 1;
        self.block = Block::Pattern(words[0].start);
        Ok(())
    }

    fn open_track(&mut self, words: &[Word<'a>], name: &'a str) -> Result<(), SongError> {
        let n = self.song.n_tracks as usize;
        let what = ["a track of this name is already defined", "too many tracks (12 at most)"];
        self.check_new(words, &self.track_names[..n], MAX_SONG_TRACKS, what)?;
        let Some(patch) = words.get(2) else {
            return Err(self.missing(&words[1], "missing the track's patch"));
        };
        let Some(index) = find(&self.patch_names[..self.song.n_patches as usize], patch.text) else {
            return Err(self.error(patch, "unknown patch"));
        };
        self.no_extra(words, 3)?;
        self.track_names[n] = name;
        let s = &mut self.song;
        s.tracks[n] = Track {
            patch: index as u8,
            first: s.n_placements,
            count: 0,
            duck: None,
            duck_depth: 0.0,
            first_ramp: s.n_ramps,
            n_ramps: 0,
        };
        s.n_tracks += 1;
        self.block = Block::Track;
        Ok(())
    }

    fn lookup(&self, props: &Props, w: &Word, unknown: &'static str) -> Result<usize, SongError> {
        props
            .iter()
            .position(|(name, _)| *name == w.text)
            .ok_or_else(|| self.error(w, unknown))
    }

    fn header(&mut self, words: &[Word<'a>]) -> Result<(), SongError> {
        let head = &words[0];
        let prop = self.lookup(HEADER_PROPS, head, "unknown setting")?;
        if HEADER_PROPS[prop].0 == "pulse" {
            self.name(words, "missing a track name")?;
            if let Some(extra) = words.get(2) {
                return Err(self.error(extra, "unexpected extra word"));
            }
            self.pulse = Some(words[1]);
            return Ok(());
        }
        let mut v = [0.0; 4];
        self.values(words, HEADER_PROPS[prop].1, &mut v)?;
        let s = &mut self.song;
        match HEADER_PROPS[prop].0 {
            "bpm" => {
                if !(20.0..=400.0).contains(&v[0]) {
                    return Err(self.error(&words[1], "the tempo must be 20 to 400 bpm"));
                }
                s.bpm = v[0];
            }
            "master" => s.master = v[0].clamp(0.0, 4.0),
            "tail" => s.tail = v[0].clamp(0.0, 30.0),
            "delay" => {
                s.delay_steps = v[0].clamp(0.0, 64.0);
                s.delay_feedback = v[1].clamp(0.0, 0.95);
                s.delay_damp = v[2].clamp(0.0, 1.0);
            }
            "fade" => {
                let (from, to) = (self.bar(&words[1], v[0])?, self.bar(&words[2], v[1])?);
                if to <= from {
                    return Err(self.error(&words[2], "the fade ends before it starts"));
                }
                self.fade = Some((from, to));
            }
            _ => {
                s.reverb_size = v[0].clamp(0.0, 1.0);
                s.reverb_damp = v[1].clamp(0.0, 1.0);
            }
        }
        Ok(())
    }

    /// A bar number written as `w` with value `v`: 0 to 10000, fractions allowed.
    fn bar(&self, w: &Word, v: f32) -> Result<f32, SongError> {
        if (0.0..=10_000.0).contains(&v) { Ok(v) } else { Err(self.error(w, "expected a bar, 0 to 10000")) }
    }

    /// The song frame where bar `bar` starts, at the song's tempo.
    fn bar_frame(&self, bar: f32) -> u32 {
        (bar as f64 * STEPS_PER_BAR as f64 * (RATE as f64 * 15.0) / self.song.bpm as f64).min(u32::MAX as f64) as u32
    }

    /// A line of a track that is not a placement: `duck TRACK DEPTH` or
    /// `ramp PARAM FROM_BAR TO_BAR FROM TO`.
    fn track_property(&mut self, words: &[Word<'a>]) -> Result<(), SongError> {
        let head = &words[0];
        let n = self.song.n_tracks as usize - 1;
        let mut v = [0.0; 4];
        if head.text == "duck" {
            let Some(w) = words.get(1) else {
                return Err(self.missing(head, "missing a track name"));
            };
            let Some(source) = find(&self.track_names[..n], w.text) else {
                return Err(self.error(w, "unknown track (a track ducks under one defined before it)"));
            };
            self.values(&words[1..], 1, &mut v)?;
            let t = &mut self.song.tracks[n];
            (t.duck, t.duck_depth) = (Some(source as u8), v[0].clamp(0.0, 1.0));
            return Ok(());
        }
        let Some(w) = words.get(1) else {
            return Err(self.missing(head, "missing a parameter"));
        };
        let Some(param) = RAMP_PARAMS.iter().position(|p| *p == w.text) else {
            return Err(self.error(w, "unknown ramp parameter (cutoff, gain, delay, reverb, drive)"));
        };
        self.values(&words[1..], 4, &mut v)?;
        let (from_bar, to_bar) = (self.bar(&words[2], v[0])?, self.bar(&words[3], v[1])?);
        if to_bar < from_bar {
            return Err(self.error(&words[3], "the ramp ends before it starts"));
        }
        let s = &self.song;
        if s.n_ramps as usize == MAX_RAMPS {
            return Err(self.error(head, "too many ramps (64 at most)"));
        }
        let (lo, hi) = RAMP_RANGES[param];
        let (from, to) = (v[2].clamp(lo, hi), v[3].clamp(lo, hi));
        let span = if param == 0 { libm::log2f(to / from) } else { to - from };
        let ramp = Ramp { param: param as u8, start: self.bar_frame(from_bar), end: self.bar_frame(to_bar), from, span };
        let s = &mut self.song;
        s.ramps[s.n_ramps as usize] = ramp;
        s.n_ramps += 1;
        s.tracks[n].n_ramps += 1;
        Ok(())
    }

    fn patch_property(&mut self, words: &[Word<'a>]) -> Result<(), SongError> {
        let head = &words[0];
        if HEADER_PROPS.iter().any(|(n, _)| *n == head.text) && props::find(head.text).is_none() {
            return Err(self.error(head, "song settings come before the first patch, pattern or track"));
        }
        let prop = props::find(head.text).ok_or_else(|| self.error(head, "unknown patch property"))?;
        let mut v = [0.0; 4];
        let code = match prop.lead {
            Lead::None => {
                self.values(words, prop.numbers, &mut v)?;
                0
            }
            lead => {
                let Some(w) = words.get(1) else {
                    return Err(self.missing(head, "missing a value"));
                };
                let code = self.lead_word(lead, w)?;
                self.values(&words[1..], prop.numbers, &mut v)?;
                code
            }
        };
        (prop.apply)(&mut self.song.patches[self.song.n_patches as usize - 1], code, &v);
        Ok(())
    }

    /// The code of a property's leading word: a waveform's or filter's index, or a note's step code.
    fn lead_word(&self, lead: Lead, w: &Word) -> Result<u8, SongError> {
        let index = |names: &[&str]| names.iter().position(|n| *n == w.text).map(|i| i as u8);
        let (code, message) = match lead {
            Lead::Wave => (index(&WAVES.map(|(n, _)| n)), "unknown wave (sine, triangle, saw, square, noise)"),
            Lead::Filter => (index(&FILTERS.map(|(n, _)| n)), "unknown filter (off, low, high, band)"),
            _ => (note(w.text), "expected a note such as `A4` or `C#2`"),
        };
        code.ok_or_else(|| self.error(w, message))
    }

    fn lane(&mut self, words: &[Word<'a>]) -> Result<(), SongError> {
        let index = self.song.n_patterns as usize - 1;
        let pattern = self.song.patterns[index];
        if pattern.lanes as usize == MAX_LANES {
            return Err(self.error(&words[0], "too many lanes in one pattern (4 at most)"));
        }
        let mut len = 0u16;
        for w in words {
            let code = match w.text {
                "|" => continue,
                "." => REST,
                "_" => HOLD,
                "x" => SOFT,
                "X" => ACCENT,
                t => note(t).ok_or_else(|| {
                    self.error(
                        w,
                        "expected a step: a note such as `C#3`, `x`, `X`, `.` or `_`",
                    )
                })?,
            };
            let s = &mut self.song;
            if s.n_steps as usize == MAX_PATTERN_STEPS {
                return Err(self.error(w, "too many steps in the song (16384 at most)"));
            }
            s.steps[s.n_steps as usize] = code;
            s.n_steps += 1;
            len += 1;
        }
        if len == 0 {
            return Err(self.error(&words[0], "a lane needs at least one step"));
        }
        if pattern.lanes > 0 && len != pattern.len {
            return Err(self.error(
                &words[0],
                "this lane's length differs from the pattern's first lane",
            ));
        }
        let p = &mut self.song.patterns[index];
        p.len = len;
        p.lanes += 1;
        Ok(())
    }

    fn placement(&mut self, words: &[Word<'a>]) -> Result<(), SongError> {
        let head = &words[0];
        let bar = self.number(head).map_err(|_| self.error(head, "expected a bar number"))?;
        if !((0.0..=10_000.0).contains(&bar) && bar == (bar as u32) as f32) {
            return Err(self.error(head, "expected a bar number"));
        }
        let Some(_) = words.get(1) else {
            return Err(self.missing(head, "missing a pattern"));
        };
        let mut step = bar as u32 * STEPS_PER_BAR;
        let mut last: Option<Placement> = None;
        for w in &words[1..] {
            let (repeat, placed) = match self.repeat(w, last) {
                Some(r) => r,
                None => (1, self.item(w)?),
            };
            for _ in 0..repeat {
                let p = Placement { step, ..placed };
                self.place(w, p)?;
                step += self.song.patterns[p.pattern as usize].len as u32;
                last = Some(p);
            }
        }
        Ok(())
    }

    /// `xN` after an item (and not a pattern's name): the item N - 1 more times.
    fn repeat(&self, w: &Word, last: Option<Placement>) -> Option<(u32, Placement)> {
        let n = w.text.strip_prefix('x').and_then(|n| n.parse::<u32>().ok())?;
        let names = &self.pattern_names[..self.song.n_patterns as usize];
        let p = last?;
        ((1..=256).contains(&n) && names.iter().all(|&name| name != w.text)).then_some((n - 1, p))
    }

    /// A pattern's name, optionally transposed (`bass+5`), placed at step 0.
    fn item(&self, w: &Word) -> Result<Placement, SongError> {
        let (name, transpose) = match w.text.find(['+', '-']) {
            Some(i) => {
                let t = decimal(&w.text[i..]).filter(|t| *t == (*t as i32) as f32 && (-48.0..=48.0).contains(t));
                let t = t.ok_or_else(|| self.error(w, "expected a transposition in semitones, such as `bass+5`"))?;
                (&w.text[..i], t as i8)
            }
            None => (w.text, 0),
        };
        let pattern = find(&self.pattern_names[..self.song.n_patterns as usize], name)
            .ok_or_else(|| self.error(w, "unknown pattern"))?;
        Ok(Placement { step: 0, pattern: pattern as u8, transpose })
    }

    /// Appends placement `p` (written as `w`) to the current track.
    fn place(&mut self, w: &Word, p: Placement) -> Result<(), SongError> {
        let s = &mut self.song;
        let track = s.tracks[s.n_tracks as usize - 1];
        if track.count > 0 {
            let prev = s.placements[(track.first + track.count - 1) as usize];
            if p.step < prev.step + s.patterns[prev.pattern as usize].len as u32 {
                return Err(self.error(w, "overlaps the previous pattern on this track"));
            }
        }
        if s.n_placements as usize == MAX_PLACEMENTS {
            return Err(self.error(w, "too many placed patterns (512 at most)"));
        }
        let end = p.step + s.patterns[p.pattern as usize].len as u32;
        if s.step_frame(end) > MAX_SECONDS as u64 * RATE as u64 {
            return Err(self.error(w, "the song is longer than 10 minutes"));
        }
        s.placements[s.n_placements as usize] = p;
        s.n_placements += 1;
        s.tracks[s.n_tracks as usize - 1].count += 1;
        s.end_step = s.end_step.max(end);
        Ok(())
    }
}

/// A note name (`C4`, `F#2`, `Bb3`; octave -1 to 9, A4 = MIDI 69) as a step code.
fn note(w: &str) -> Option<u8> {
    let b = w.as_bytes();
    let class: i32 = match b.first()? {
        b'C' => 0,
        b'D' => 2,
        b'E' => 4,
        b'F' => 5,
        b'G' => 7,
        b'A' => 9,
        b'B' => 11,
        _ => return None,
    };
    let (accidental, rest) = match b.get(1) {
        Some(b'#') => (1, &w[2..]),
        Some(b'b') => (-1, &w[2..]),
        _ => (0, &w[1..]),
    };
    let octave: i32 = match rest {
        "-1" => -1,
        r if r.len() == 1 && r.as_bytes()[0].is_ascii_digit() => (r.as_bytes()[0] - b'0') as i32,
        _ => return None,
    };
    let midi = 12 * (octave + 1) + class + accidental;
    (0..=127).contains(&midi).then(|| midi as u8 + NOTE)
}
