//! The song's data model: settings, patches (instruments), patterns (lanes
//! of sixteenth-note steps) and tracks (a patch playing patterns placed on
//! bars), in fixed-capacity tables that keep no borrow of the text. The
//! parser (`parse.rs`) fills them; the sequencer (`sequence.rs`) reads them.

use crate::RATE;


/// Patches (instruments) per song.
pub const MAX_PATCHES: usize = 16;
/// Patterns per song.
pub const MAX_PATTERNS: usize = 64;
/// Steps of all lanes of all patterns together.
pub const MAX_PATTERN_STEPS: usize = 16_384;
/// Tracks per song.
pub const MAX_SONG_TRACKS: usize = 12;
/// Lanes (simultaneous notes) per pattern, so voices per track.
pub const MAX_LANES: usize = 4;
/// Patterns placed on tracks, all tracks together.
pub const MAX_PLACEMENTS: usize = 512;
/// Ramps (automation) per song, all tracks together.
pub const MAX_RAMPS: usize = 64;
/// Unison copies of a patch's first oscillator.
pub const MAX_UNISON: usize = 4;
/// Steps per bar: sixteenth notes in 4/4.
pub const STEPS_PER_BAR: u32 = 16;

/// A parse error: where (1-based line and column, in characters) and why.
/// `start` and `len` locate the offending word in the text (`len` 0 when the
/// error is about something missing).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SongError {
    pub line: u32,
    pub column: u32,
    pub message: &'static str,
    pub start: u32,
    pub len: u32,
}

impl SongError {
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
    /// Soft-clip drive after the filter: 0 is none.
    pub drive: f32,
    /// Copies of the first oscillator, their spread in pitch (semitones
    /// from the lowest to the highest) and across the stereo image (0 to 1).
    pub unison: u8,
    pub detune: f32,
    pub spread: f32,
}

impl Patch {
    pub(crate) const DEFAULT: Patch = Patch {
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
        drive: 0.0,
        unison: 1,
        detune: 0.0,
        spread: 0.0,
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
    /// The earlier track whose envelope this one ducks under, and how deep (0 to 1).
    pub duck: Option<u8>,
    pub duck_depth: f32,
    /// Its ramps: `ramps[first_ramp..first_ramp + n_ramps]`.
    pub first_ramp: u8,
    pub n_ramps: u8,
}

/// The parameters a ramp moves (`Ramp::param`).
pub(crate) const RAMP_CUTOFF: u8 = 0;
pub(crate) const RAMP_GAIN: u8 = 1;
pub(crate) const RAMP_DELAY: u8 = 2;
pub(crate) const RAMP_REVERB: u8 = 3;
pub(crate) const RAMP_DRIVE: u8 = 4;

/// A track's parameter moving from `from` at frame `start` to its end value
/// at frame `end`, then held there: linearly by `span`, or for the cutoff
/// by `span` octaves.
#[derive(Clone, Copy, Debug, Default)]
#[doc(hidden)]
pub struct Ramp {
    pub param: u8,
    pub start: u32,
    pub end: u32,
    pub from: f32,
    pub span: f32,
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
    /// The master fades out from frame `fade_start` to silence at
    /// `fade_end` (both 0: no fade).
    pub fade_start: u32,
    pub fade_end: u32,
    pub patches: [Patch; MAX_PATCHES],
    pub patterns: [Pattern; MAX_PATTERNS],
    pub steps: [u8; MAX_PATTERN_STEPS],
    pub tracks: [Track; MAX_SONG_TRACKS],
    pub placements: [Placement; MAX_PLACEMENTS],
    pub ramps: [Ramp; MAX_RAMPS],
    pub n_ramps: u8,
    pub n_patches: u8,
    pub n_patterns: u8,
    pub n_steps: u16,
    pub n_tracks: u8,
    pub n_placements: u16,
}

impl Song {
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

    /// The master's fade at `frame`: 1, then falling as a square to 0.
    #[inline]
    pub(crate) fn fade(&self, frame: u64) -> f32 {
        if frame < self.fade_start as u64 || self.fade_end == 0 {
            return 1.0;
        }
        let x = 1.0 - (frame - self.fade_start as u64) as f32 / (self.fade_end - self.fade_start).max(1) as f32;
        let x = x.max(0.0);
        x * x
    }

    /// The first frame of step `step`.
    pub(crate) fn step_frame(&self, step: u32) -> u64 {
        (step as f64 * (RATE as f64 * 15.0) / self.bpm as f64) as u64
    }
}
