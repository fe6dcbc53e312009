//! The song text format (`docs/song.md`): a header of settings, then patches
//! (instruments), patterns (lanes of sixteenth-note steps) and tracks (a patch
//! playing patterns placed on bars). Parsed into fixed-capacity tables that
//! keep no borrow of the text; errors are `line:column: reason` like the
//! timeline's.

use crate::RATE;
use raytro_lex::{decimal, line_column};

/// Patches (instruments) per song.
pub const MAX_PATCHES: usize = 16;
/// Patterns per song.
pub const MAX_PATTERNS: usize = 64;
/// Steps of all lanes of all patterns together.
pub const MAX_STEPS: usize = 16_384;
/// Tracks per song.
pub const MAX_TRACKS: usize = 12;
/// Lanes (simultaneous notes) per pattern, so voices per track.
pub const MAX_LANES: usize = 4;
/// Patterns placed on tracks, all tracks together.
pub const MAX_PLACEMENTS: usize = 512;
/// Steps per bar: sixteenth notes in 4/4.
pub const STEPS_PER_BAR: u32 = 16;

/// A parse error: where (1-based line and column, in characters) and why.
/// `start` and `len` locate the offending word in the text (`len` 0 when the
/// error is about something missing).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Error {
    pub line: u32,
    pub column: u32,
    pub message: &'static str,
    pub start: u32,
    pub len: u32,
}

impl Error {
    /// The offending word's text, empty when the error is about a missing one.
    pub fn found<'a>(&self, src: &'a str) -> &'a str {
        src.get(self.start as usize..(self.start + self.len) as usize)
            .unwrap_or("")
    }
}

/// An oscillator's waveform.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Wave {
    Off,
    Sine,
    Triangle,
    Saw,
    Square,
    Noise,
}

/// The voice filter's response.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Filter {
    Off,
    Low,
    High,
    Band,
}

/// An instrument: what one voice of a track sounds like.
#[derive(Clone, Copy, Debug)]
pub struct Patch {
    pub wave: Wave,
    pub wave2: Wave,
    /// Second oscillator's offset in semitones and its level.
    pub detune2: f32,
    pub level2: f32,
    /// Duty cycle of the square waves.
    pub width: f32,
    /// White noise level added to the oscillators.
    pub noise: f32,
    /// Pitch envelope: octaves above the note at the start, decaying with this time constant.
    pub sweep: f32,
    pub sweep_time: f32,
    pub attack: f32,
    pub decay: f32,
    pub sustain: f32,
    pub release: f32,
    pub filter: Filter,
    pub cutoff: f32,
    pub resonance: f32,
    /// Filter envelope: octaves above the cutoff at the start, decaying with this time constant.
    pub fenv: f32,
    pub fenv_time: f32,
    pub gain: f32,
    pub pan: f32,
    pub delay: f32,
    pub reverb: f32,
    /// Vibrato depth in semitones and rate in Hz.
    pub vibrato: f32,
    pub vibrato_rate: f32,
    /// The MIDI note `x` and `X` steps play.
    pub key: u8,
}

impl Patch {
    const DEFAULT: Patch = Patch {
        wave: Wave::Saw,
        wave2: Wave::Off,
        detune2: 0.0,
        level2: 0.0,
        width: 0.5,
        noise: 0.0,
        sweep: 0.0,
        sweep_time: 0.05,
        attack: 0.005,
        decay: 0.2,
        sustain: 0.7,
        release: 0.2,
        filter: Filter::Off,
        cutoff: 20_000.0,
        resonance: 0.0,
        fenv: 0.0,
        fenv_time: 0.1,
        gain: 0.5,
        pan: 0.0,
        delay: 0.0,
        reverb: 0.0,
        vibrato: 0.0,
        vibrato_rate: 5.0,
        key: 69,
    };
}

/// Step codes: a rest (releases the note), a hold (keeps it), the patch's key
/// soft and accented, and from `NOTE` on MIDI note numbers.
pub(crate) const REST: u8 = 0;
pub(crate) const HOLD: u8 = 1;
pub(crate) const SOFT: u8 = 2;
pub(crate) const ACCENT: u8 = 3;
pub(crate) const NOTE: u8 = 4;

#[derive(Clone, Copy, Debug, Default)]
#[doc(hidden)]
pub struct Pattern {
    /// First step of lane 0 in `Song::steps`; lane `l` follows at `start + l * len`.
    pub start: u16,
    pub len: u16,
    pub lanes: u8,
}

#[derive(Clone, Copy, Debug, Default)]
#[doc(hidden)]
pub struct Track {
    pub patch: u8,
    /// Its placements: `placements[first..first + count]`, in time order.
    pub first: u16,
    pub count: u16,
}

#[derive(Clone, Copy, Debug, Default)]
#[doc(hidden)]
pub struct Placement {
    /// Absolute step where the pattern starts.
    pub step: u32,
    pub pattern: u8,
    pub transpose: i8,
}

/// A parsed song: fixed capacity, no allocation, no borrow of its text. Its
/// fields are public, hidden from the docs, for a build script that writes a
/// parsed song as a Rust `static` from its `Debug` form (`intro64k/build.rs`).
#[derive(Clone, Debug)]
pub struct Song {
    pub bpm: f32,
    pub master: f32,
    pub tail: f32,
    pub delay_steps: f32,
    pub delay_feedback: f32,
    pub delay_damp: f32,
    pub reverb_size: f32,
    pub reverb_damp: f32,
    /// The track whose envelope `pulse` follows.
    pub pulse_track: Option<u8>,
    /// First step after the last pattern of any track.
    pub end_step: u32,
    pub patches: [Patch; MAX_PATCHES],
    pub patterns: [Pattern; MAX_PATTERNS],
    pub steps: [u8; MAX_STEPS],
    pub tracks: [Track; MAX_TRACKS],
    pub placements: [Placement; MAX_PLACEMENTS],
    pub n_patches: u8,
    pub n_patterns: u8,
    pub n_steps: u16,
    pub n_tracks: u8,
    pub n_placements: u16,
}

impl Song {
    /// Parses a song text (`docs/song.md`).
    pub fn parse(text: &str) -> Result<Song, Error> {
        parse(text)
    }

    /// Seconds from the start to where the music ends (the last pattern's end).
    pub fn duration(&self) -> f32 {
        (self.step_frame(self.end_step) as f64 / RATE as f64) as f32
    }

    /// Frames to render in all: the music and its tail (releases, echoes).
    pub fn frames(&self) -> usize {
        self.step_frame(self.end_step) as usize + (self.tail as f64 * RATE as f64) as usize
    }

    /// Tempo in beats (quarter notes) per minute.
    pub fn bpm(&self) -> f32 {
        self.bpm
    }

    /// The envelope of the `pulse` track's notes at time `t` seconds, in [0, 1]
    /// (0 when the song names no pulse track): a pure function of `t`.
    pub fn pulse(&self, t: f32) -> f32 {
        let Some(track) = self.pulse_track else {
            return 0.0;
        };
        if t.is_nan() || t < 0.0 {
            return 0.0;
        }
        let frame = (t as f64 * RATE as f64) as u64;
        // The step playing at `frame`, then back to the note that sounds.
        // Past the end every step is a rest: the last one is as good as any.
        let last = self.end_step;
        let mut step = ((frame as f64 * self.bpm as f64) / (RATE as f64 * 15.0)).min(last as f64) as u32;
        while step > 0 && self.step_frame(step) > frame {
            step -= 1;
        }
        while step < last && self.step_frame(step + 1) <= frame {
            step += 1;
        }
        let patch = &self.patches[self.tracks[track as usize].patch as usize];
        let mut on = step;
        loop {
            let (code, _) = self.code(track as usize, 0, on);
            if code >= SOFT {
                break;
            }
            if on == 0 || step - on >= 256 {
                return 0.0;
            }
            on -= 1;
        }
        // The gate closes at the first rest or new note after `on`.
        let mut off = on + 1;
        while off <= step && self.code(track as usize, 0, off).0 == HOLD {
            off += 1;
        }
        let seconds = |a: u64, b: u64| ((b - a) as f64 / RATE as f64) as f32;
        let t_on = self.step_frame(on);
        let released = (off <= step).then(|| seconds(t_on, self.step_frame(off)));
        crate::dsp::envelope(patch, seconds(t_on, frame), released).clamp(0.0, 1.0)
    }

    /// The first frame of step `step`.
    pub(crate) fn step_frame(&self, step: u32) -> u64 {
        (step as f64 * (RATE as f64 * 15.0) / self.bpm as f64) as u64
    }

    /// What lane `lane` of track `track` plays at step `step`, and its transposition.
    pub(crate) fn code(&self, track: usize, lane: usize, step: u32) -> (u8, i8) {
        let t = &self.tracks[track];
        let placed = &self.placements[t.first as usize..(t.first + t.count) as usize];
        for p in placed {
            if step < p.step {
                break;
            }
            let pattern = &self.patterns[p.pattern as usize];
            if step < p.step + pattern.len as u32 {
                if lane >= pattern.lanes as usize {
                    return (REST, 0);
                }
                let i =
                    pattern.start as usize + lane * pattern.len as usize + (step - p.step) as usize;
                return (self.steps[i], p.transpose);
            }
        }
        (REST, 0)
    }
}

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
    track_names: [&'a str; MAX_TRACKS],
    pulse: Option<Word<'a>>,
}

type Props = [(&'static str, usize)];

/// Patch properties and how many numbers each takes (waves and filter types are words).
const PATCH_PROPS: &Props = &[
    ("wave", 1),
    ("wave2", 3),
    ("width", 1),
    ("noise", 1),
    ("sweep", 2),
    ("env", 4),
    ("filter", 3),
    ("fenv", 2),
    ("gain", 1),
    ("pan", 1),
    ("delay", 1),
    ("reverb", 1),
    ("vibrato", 2),
    ("key", 1),
];

const HEADER_PROPS: &Props = &[
    ("bpm", 1),
    ("master", 1),
    ("tail", 1),
    ("delay", 3),
    ("reverb", 2),
    ("pulse", 1),
];

fn parse(src: &str) -> Result<Song, Error> {
    let mut p = Parser {
        src,
        song: Song {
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
            steps: [REST; MAX_STEPS],
            tracks: [Track::default(); MAX_TRACKS],
            placements: [Placement::default(); MAX_PLACEMENTS],
            n_patches: 0,
            n_patterns: 0,
            n_steps: 0,
            n_tracks: 0,
            n_placements: 0,
        },
        block: Block::Header,
        patch_names: [""; MAX_PATCHES],
        pattern_names: [""; MAX_PATTERNS],
        track_names: [""; MAX_TRACKS],
        pulse: None,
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
    fn error_at(&self, start: usize, message: &'static str, len: usize) -> Error {
        let start = start.min(self.src.len());
        let (line, column) = line_column(self.src.as_bytes(), start);
        Error {
            line,
            column,
            message,
            start: start as u32,
            len: len as u32,
        }
    }

    fn error(&self, w: &Word, message: &'static str) -> Error {
        self.error_at(w.start, message, w.text.len())
    }

    /// An error about something missing after word `w`.
    fn missing(&self, w: &Word, message: &'static str) -> Error {
        self.error_at(w.start + w.text.len(), message, 0)
    }

    fn words(
        &self,
        line: &'a str,
        offset: usize,
        out: &mut [Word<'a>; MAX_WORDS],
    ) -> Result<usize, Error> {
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

    fn number(&self, w: &Word) -> Result<f32, Error> {
        decimal(w.text).ok_or_else(|| self.error(w, "expected a number"))
    }

    /// The numbers after the property word: exactly `count` of them.
    fn values(&self, words: &[Word], count: usize, out: &mut [f32; 4]) -> Result<(), Error> {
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

    fn name(&self, words: &[Word<'a>], what: &'static str) -> Result<&'a str, Error> {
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

    fn close_block(&mut self) -> Result<(), Error> {
        if let Block::Pattern(at) = self.block {
            let pattern = &self.song.patterns[self.song.n_patterns as usize - 1];
            if pattern.lanes == 0 || pattern.len == 0 {
                return Err(self.error_at(at, "the pattern has no steps", 7));
            }
        }
        Ok(())
    }

    fn command(&mut self, words: &[Word<'a>]) -> Result<(), Error> {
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
            Block::Track => self.placement(words),
        }
    }

    fn open(&mut self, words: &[Word<'a>]) -> Result<(), Error> {
        let head = &words[0];
        let name = self.name(words, "missing a name")?;
        let s = &mut self.song;
        match head.text {
            "patch" => {
                if find(&self.patch_names[..s.n_patches as usize], name).is_some() {
                    return Err(self.error(&words[1], "a patch of this name is already defined"));
                }
                if s.n_patches as usize == MAX_PATCHES {
                    return Err(self.error(head, "too many patches (16 at most)"));
                }
                if let Some(extra) = words.get(2) {
                    return Err(self.error(extra, "unexpected extra word"));
                }
                self.patch_names[s.n_patches as usize] = name;
                s.n_patches += 1;
                self.block = Block::Patch;
            }
            "pattern" => {
                if find(&self.pattern_names[..s.n_patterns as usize], name).is_some() {
                    return Err(self.error(&words[1], "a pattern of this name is already defined"));
                }
                if s.n_patterns as usize == MAX_PATTERNS {
                    return Err(self.error(head, "too many patterns (64 at most)"));
                }
                if let Some(extra) = words.get(2) {
                    return Err(self.error(extra, "unexpected extra word"));
                }
                self.pattern_names[s.n_patterns as usize] = name;
                s.patterns[s.n_patterns as usize] = Pattern {
                    start: s.n_steps,
                    len: 0,
                    lanes: 0,
                };
                s.n_patterns += 1;
                self.block = Block::Pattern(head.start);
            }
            _ => {
                if find(&self.track_names[..s.n_tracks as usize], name).is_some() {
                    return Err(self.error(&words[1], "a track of this name is already defined"));
                }
                if s.n_tracks as usize == MAX_TRACKS {
                    return Err(self.error(head, "too many tracks (12 at most)"));
                }
                let Some(patch) = words.get(2) else {
                    return Err(self.missing(&words[1], "missing the track's patch"));
                };
                let Some(index) = find(&self.patch_names[..s.n_patches as usize], patch.text)
                else {
                    return Err(self.error(patch, "unknown patch"));
                };
                if let Some(extra) = words.get(3) {
                    return Err(self.error(extra, "unexpected extra word"));
                }
                self.track_names[s.n_tracks as usize] = name;
                s.tracks[s.n_tracks as usize] = Track {
                    patch: index as u8,
                    first: s.n_placements,
                    count: 0,
                };
                s.n_tracks += 1;
                self.block = Block::Track;
            }
        }
        Ok(())
    }

    fn lookup(&self, props: &Props, w: &Word, unknown: &'static str) -> Result<usize, Error> {
        props
            .iter()
            .position(|(name, _)| *name == w.text)
            .ok_or_else(|| self.error(w, unknown))
    }

    fn header(&mut self, words: &[Word<'a>]) -> Result<(), Error> {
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
            _ => {
                s.reverb_size = v[0].clamp(0.0, 1.0);
                s.reverb_damp = v[1].clamp(0.0, 1.0);
            }
        }
        Ok(())
    }

    fn patch_property(&mut self, words: &[Word<'a>]) -> Result<(), Error> {
        let head = &words[0];
        if HEADER_PROPS.iter().any(|(n, _)| *n == head.text)
            && !PATCH_PROPS.iter().any(|(n, _)| *n == head.text)
        {
            return Err(self.error(
                head,
                "song settings come before the first patch, pattern or track",
            ));
        }
        let prop = self.lookup(PATCH_PROPS, head, "unknown patch property")?;
        let (name, count) = PATCH_PROPS[prop];
        let mut v = [0.0; 4];
        // Words, not numbers: the waveforms, the filter type and the key.
        let word_value = |p: &Self, at: usize| -> Result<&'a str, Error> {
            match words.get(at) {
                Some(w) => Ok(w.text),
                None => Err(p.missing(&words[at - 1], "missing a value")),
            }
        };
        let patch_index = self.song.n_patches as usize - 1;
        match name {
            "wave" | "wave2" => {
                let w = word_value(self, 1)?;
                let wave = wave(w).ok_or_else(|| {
                    self.error(
                        &words[1],
                        "unknown wave (sine, triangle, saw, square, noise)",
                    )
                })?;
                if name == "wave" {
                    if let Some(extra) = words.get(2) {
                        return Err(self.error(extra, "unexpected extra word"));
                    }
                    self.song.patches[patch_index].wave = wave;
                } else {
                    self.values(&words[1..], 2, &mut v)?;
                    let p = &mut self.song.patches[patch_index];
                    p.wave2 = wave;
                    p.detune2 = v[0].clamp(-48.0, 48.0);
                    p.level2 = v[1].clamp(0.0, 4.0);
                }
            }
            "filter" => {
                let w = word_value(self, 1)?;
                let kind = match w {
                    "off" => Filter::Off,
                    "low" => Filter::Low,
                    "high" => Filter::High,
                    "band" => Filter::Band,
                    _ => return Err(self.error(&words[1], "unknown filter (off, low, high, band)")),
                };
                self.values(&words[1..], 2, &mut v)?;
                let p = &mut self.song.patches[patch_index];
                p.filter = kind;
                p.cutoff = v[0].clamp(10.0, 0.45 * RATE as f32);
                p.resonance = v[1].clamp(0.0, 0.97);
            }
            "key" => {
                let w = word_value(self, 1)?;
                let code = note(w).ok_or_else(|| {
                    self.error(&words[1], "expected a note such as `A4` or `C#2`")
                })?;
                if let Some(extra) = words.get(2) {
                    return Err(self.error(extra, "unexpected extra word"));
                }
                self.song.patches[patch_index].key = code - NOTE;
            }
            _ => {
                self.values(words, count, &mut v)?;
                let time = |x: f32| x.clamp(0.0, 60.0);
                let p = &mut self.song.patches[patch_index];
                match name {
                    "width" => p.width = v[0].clamp(0.01, 0.99),
                    "noise" => p.noise = v[0].clamp(0.0, 4.0),
                    "sweep" => {
                        (p.sweep, p.sweep_time) = (v[0].clamp(-8.0, 8.0), time(v[1]).max(1e-4))
                    }
                    "env" => {
                        (p.attack, p.decay, p.sustain, p.release) =
                            (time(v[0]), time(v[1]), v[2].clamp(0.0, 1.0), time(v[3]))
                    }
                    "fenv" => {
                        (p.fenv, p.fenv_time) = (v[0].clamp(-10.0, 10.0), time(v[1]).max(1e-4))
                    }
                    "gain" => p.gain = v[0].clamp(0.0, 4.0),
                    "pan" => p.pan = v[0].clamp(-1.0, 1.0),
                    "delay" => p.delay = v[0].clamp(0.0, 2.0),
                    "reverb" => p.reverb = v[0].clamp(0.0, 2.0),
                    _ => {
                        (p.vibrato, p.vibrato_rate) = (v[0].clamp(0.0, 12.0), v[1].clamp(0.0, 50.0))
                    }
                }
            }
        }
        Ok(())
    }

    fn lane(&mut self, words: &[Word<'a>]) -> Result<(), Error> {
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
            if s.n_steps as usize == MAX_STEPS {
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

    fn placement(&mut self, words: &[Word<'a>]) -> Result<(), Error> {
        let head = &words[0];
        let bar = self
            .number(head)
            .map_err(|_| self.error(head, "expected a bar number"))?;
        if !((0.0..=10_000.0).contains(&bar) && bar == (bar as u32) as f32) {
            return Err(self.error(head, "expected a bar number"));
        }
        let Some(_) = words.get(1) else {
            return Err(self.missing(head, "missing a pattern"));
        };
        let mut step = bar as u32 * STEPS_PER_BAR;
        let track_index = self.song.n_tracks as usize - 1;
        let mut last: Option<Placement> = None;
        for w in &words[1..] {
            let (repeat, placed) = match (
                w.text.strip_prefix('x').and_then(|n| n.parse::<u32>().ok()),
                last,
            ) {
                (Some(n), Some(p))
                    if (1..=256).contains(&n)
                        && self.pattern_names[..self.song.n_patterns as usize]
                            .iter()
                            .all(|&name| name != w.text) =>
                {
                    (n - 1, p)
                }
                _ => {
                    let (name, transpose) = match w.text.find(['+', '-']) {
                        Some(i) => {
                            let t = decimal(&w.text[i..])
                                .filter(|t| *t == (*t as i32) as f32 && (-48.0..=48.0).contains(t));
                            let t = t.ok_or_else(|| {
                                self.error(
                                    w,
                                    "expected a transposition in semitones, such as `bass+5`",
                                )
                            })?;
                            (&w.text[..i], t as i8)
                        }
                        None => (w.text, 0),
                    };
                    let pattern = find(&self.pattern_names[..self.song.n_patterns as usize], name)
                        .ok_or_else(|| self.error(w, "unknown pattern"))?;
                    (
                        1,
                        Placement {
                            step: 0,
                            pattern: pattern as u8,
                            transpose,
                        },
                    )
                }
            };
            for _ in 0..repeat {
                let s = &mut self.song;
                let track = &mut s.tracks[track_index];
                if track.count > 0 {
                    let prev = s.placements[(track.first + track.count - 1) as usize];
                    if step < prev.step + s.patterns[prev.pattern as usize].len as u32 {
                        return Err(self.error(w, "overlaps the previous pattern on this track"));
                    }
                }
                if s.n_placements as usize == MAX_PLACEMENTS {
                    return Err(self.error(w, "too many placed patterns (512 at most)"));
                }
                let p = Placement { step, ..placed };
                s.placements[s.n_placements as usize] = p;
                s.n_placements += 1;
                track.count += 1;
                step += s.patterns[p.pattern as usize].len as u32;
                s.end_step = s.end_step.max(step);
                last = Some(p);
            }
        }
        Ok(())
    }
}

fn wave(w: &str) -> Option<Wave> {
    Some(match w {
        "sine" => Wave::Sine,
        "triangle" => Wave::Triangle,
        "saw" => Wave::Saw,
        "square" => Wave::Square,
        "noise" => Wave::Noise,
        "off" => Wave::Off,
        _ => return None,
    })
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
