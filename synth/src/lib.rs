//! raytro's soundtrack: a song text format (`docs/song.md`) and a streaming
//! synthesiser in the manner of the tiny intro synths (4klang, sointu):
//! tracks of monophonic lanes playing patches, mixed with headroom into a
//! delay, a reverb and a soft limiter. `no_std`, no allocator, `libm` only.
//!
//! The sound is a pure function of time: `Synth` always starts at frame 0
//! and renders sample by sample with no dependence on how calls are chunked,
//! in plain f32 arithmetic (no FMA, no platform maths), so every run on every
//! machine gives the same bits.

#![no_std]

#[cfg(feature = "std")]
extern crate std;

mod dsp;
#[cfg(feature = "std")]
mod load;
mod model;
mod parse;
mod props;
mod sequence;

use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;

#[cfg(feature = "std")]
pub use load::load;
pub use parse::{MAX_SECONDS, MAX_SOURCE_BYTES};
pub use model::{
    SongError, Filter, MAX_LANES, MAX_RAMPS, MAX_UNISON, MAX_PATCHES, MAX_PATTERNS, MAX_PLACEMENTS, MAX_PATTERN_STEPS, MAX_SONG_TRACKS,
    Patch, STEPS_PER_BAR, Song, Wave,
};
/// A song's tables, public so that a build script can write a parsed song as
/// a Rust `static` (the 64k build carries no parser and no text).
#[doc(hidden)]
pub use model::{Pattern, Placement, Ramp, Track};

/// Frames per second. 48 kHz is the native rate of PipeWire and of most sound
/// hardware (the device need not resample), and at 120 bpm a sixteenth note
/// is exactly 6000 frames.
pub const RATE: u32 = 48_000;

/// Voices: one per lane of every track.
const VOICES: usize = MAX_SONG_TRACKS * MAX_LANES;
/// Frames mixed per inner block.
const BLOCK: usize = 256;

/// The streaming renderer. Its state is fixed-size (about 420 KB, mostly the
/// delay and reverb lines): build it in place with [`Synth::init`] (into a
/// `Box<MaybeUninit<Synth>>` or a static) where a thread's stack is small.
pub struct Synth<'a> {
    song: &'a Song,
    /// The next frame to render.
    frame: u64,
    /// The next step to start, and its first frame.
    step: u32,
    step_frame: u64,
    voices: [dsp::Voice; VOICES],
    /// Each patch's constants, derived once.
    derived: [dsp::Derived; MAX_PATCHES],
    settings: dsp::FxSettings,
    fx: dsp::Fx,
    dry: [[f32; 2]; BLOCK],
    delay_bus: [[f32; 2]; BLOCK],
    reverb_bus: [f32; BLOCK],
    /// Each track's loudest envelope over the block: what later tracks duck under.
    envelopes: [[f32; BLOCK]; MAX_SONG_TRACKS],
}

impl<'a> Synth<'a> {
    /// A renderer at frame 0 of `song`, returned by value (see [`Synth::init`]).
    pub fn new(song: &'a Song) -> Synth<'a> {
        let mut slot = MaybeUninit::uninit();
        Synth::init(&mut slot, song);
        // SAFETY: `init` wrote every field.
        unsafe { slot.assume_init() }
    }

    /// Builds a renderer at frame 0 of `song` in place, without a copy on the stack.
    pub fn init<'s>(slot: &'s mut MaybeUninit<Synth<'a>>, song: &'a Song) -> &'s mut Synth<'a> {
        let p = slot.as_mut_ptr();
        // SAFETY: every field but `song` is numbers, bools and arrays of them,
        // for which all-zero bytes are valid (an idle voice, silent lines);
        // `song` is written before the reference to the whole is made.
        unsafe {
            core::ptr::write_bytes(p, 0, 1);
            addr_of_mut!((*p).song).write(song);
            addr_of_mut!((*p).settings).write(dsp::FxSettings {
                delay_frames: ((song.delay_steps as f64 * song.step_frame(1) as f64) as u32)
                    .clamp(1, dsp::DELAY_LEN as u32 - 1),
                feedback: song.delay_feedback,
                damp: song.delay_damp,
                room: 0.7 + 0.28 * song.reverb_size,
                room_damp: song.reverb_damp * 0.4,
                master: song.master,
            });
            for (d, patch) in (*p).derived.iter_mut().zip(&song.patches) {
                *d = dsp::Derived::new(patch);
            }
            for (i, v) in (*p).voices.iter_mut().enumerate() {
                v.seed = 0x9E37_79B9 ^ (i as u32).wrapping_mul(0x85EB_CA6B) | 1;
            }
            slot.assume_init_mut()
        }
    }

    /// Renders the next `out.len()` frames, stereo, each within [-1, 1].
    pub fn render(&mut self, out: &mut [[f32; 2]]) {
        let song = self.song;
        let settings = self.settings;
        let mut done = 0;
        while done < out.len() {
            while self.frame == self.step_frame {
                self.start_step();
            }
            let n = (out.len() - done).min(BLOCK).min((self.step_frame - self.frame) as usize);
            self.voices_block(n);
            for i in 0..n {
                let fade = song.fade(self.frame + i as u64);
                out[done + i] = self.fx.frame(&settings, self.dry[i], self.delay_bus[i], self.reverb_bus[i], fade);
            }
            self.frame += n as u64;
            done += n;
        }
    }

    /// The largest magnitude the mix reached before the limiter so far (NaN
    /// if it was ever NaN): the limiter hides a runaway, this shows it.
    pub fn peak(&self) -> f32 {
        self.fx.peak
    }

    /// Mixes the next `n` frames of every voice into the buses, track by
    /// track, so that a track ducks under an earlier one's envelope.
    fn voices_block(&mut self, n: usize) {
        let song = self.song;
        self.dry[..n].fill([0.0; 2]);
        self.delay_bus[..n].fill([0.0; 2]);
        self.reverb_bus[..n].fill(0.0);
        for track in 0..song.n_tracks as usize {
            let t = &song.tracks[track];
            let (earlier, rest) = self.envelopes.split_at_mut(track);
            let envelope = &mut rest[0][..n];
            envelope.fill(0.0);
            let patch = t.patch as usize;
            let play = dsp::Play {
                patch: &song.patches[patch],
                derived: &self.derived[patch],
                ramps: &song.ramps[t.first_ramp as usize..][..t.n_ramps as usize],
                duck: t.duck.map(|d| (&earlier[d as usize][..n], t.duck_depth)),
            };
            let mut buses = dsp::Buses {
                dry: &mut self.dry[..n],
                delay: &mut self.delay_bus[..n],
                reverb: &mut self.reverb_bus[..n],
                envelope,
            };
            for v in &mut self.voices[track * MAX_LANES..][..MAX_LANES] {
                if v.active {
                    v.run(&play, &mut buses);
                }
            }
        }
    }

    /// Starts or releases the notes of step `self.step`, then schedules the next one.
    fn start_step(&mut self) {
        let song = self.song;
        let step = self.step;
        for track in 0..song.n_tracks as usize {
            let index = song.tracks[track].patch as usize;
            let (patch, derived) = (&song.patches[index], &self.derived[index]);
            for lane in 0..MAX_LANES {
                let voice = &mut self.voices[track * MAX_LANES + lane];
                let (code, transpose) = song.code(track, lane, step);
                match code {
                    model::REST => voice.release(derived),
                    model::HOLD => {}
                    model::SOFT => voice.trigger(patch, patch.key as i32 + transpose as i32, 0.5, self.frame),
                    model::ACCENT => voice.trigger(patch, patch.key as i32 + transpose as i32, 1.0, self.frame),
                    _ => voice.trigger(patch, (code - model::NOTE) as i32 + transpose as i32, 1.0, self.frame),
                }
            }
        }
        self.step += 1;
        // After the music ends nothing starts: the tails play out.
        self.step_frame = if self.step > song.end_step {
            u64::MAX
        } else {
            song.step_frame(self.step)
        };
    }
}

/// One conversion from a sample to 16-bit PCM, for WAV files and the sound device.
pub fn to_i16(x: f32) -> i16 {
    if x.is_nan() {
        return 0;
    }
    libm::roundf(x.clamp(-1.0, 1.0) * 32767.0) as i16
}

/// Renders the next `frames` frames in blocks of 1024 and returns an FNV-1a
/// hash of their 16-bit PCM: a whole-song workload for benchmarks that also
/// proves the output unchanged.
pub fn fingerprint(synth: &mut Synth, frames: usize) -> u64 {
    let mut block = [[0.0f32; 2]; 1024];
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    let mut left = frames;
    while left > 0 {
        let n = left.min(block.len());
        synth.render(&mut block[..n]);
        for frame in &block[..n] {
            for &x in frame {
                for b in to_i16(x).to_le_bytes() {
                    hash = (hash ^ b as u64).wrapping_mul(0x100_0000_01b3);
                }
            }
        }
        left -= n;
    }
    hash
}
