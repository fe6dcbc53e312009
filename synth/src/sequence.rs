//! The sequencer's queries: what each lane of a track plays at a step, and
//! the `pulse` track's envelope at a time (for visuals), both pure functions
//! of the song's tables.

use crate::RATE;
use crate::dsp;
use crate::model::{HOLD, REST, SOFT, Song};

impl Song {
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
        dsp::envelope(patch, seconds(t_on, frame), released).clamp(0.0, 1.0)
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
    }}
