//! The signal path: voices (two oscillators and noise, a pitch sweep, an ADSR
//! envelope, a state-variable filter after Zavalishin's "The Art of VA Filter
//! Design", ch. 3 and 4), a ping-pong delay and a Schroeder-Moorer reverb in
//! the Freeverb layout, and a soft limiter. Every step is plain f32 arithmetic
//! (no FMA, the `libm` crate for exp2) so the output is the same on every machine.

use crate::RATE;
use crate::model::{Filter, Patch, Wave};

const DT: f32 = 1.0 / RATE as f32;

/// An ADSR envelope: linear attack, then decay and release falling as the
/// square of the time left, so each segment ends on its level at exactly its
/// stated time.
#[derive(Clone, Copy, Default)]
pub(crate) struct Envelope {
    attack: f32,
    inv_attack: f32,
    decay_end: f32,
    inv_decay: f32,
    sustain: f32,
    inv_release: f32,
}

impl Envelope {
    pub fn new(p: &Patch) -> Envelope {
        let inv = |t: f32| if t > 0.0 { 1.0 / t } else { 0.0 };
        Envelope {
            attack: p.attack,
            inv_attack: inv(p.attack),
            decay_end: p.attack + p.decay,
            inv_decay: inv(p.decay),
            sustain: p.sustain,
            inv_release: if p.release > 0.0 {
                1.0 / p.release
            } else {
                f32::INFINITY
            },
        }
    }

    /// The level `t` seconds after a note started from level `from`, while the gate is open.
    #[inline]
    pub fn gated(&self, from: f32, t: f32) -> f32 {
        if t < self.attack {
            from + (1.0 - from) * (t * self.inv_attack)
        } else if t < self.decay_end {
            let x = (self.decay_end - t) * self.inv_decay;
            self.sustain + (1.0 - self.sustain) * x * x
        } else {
            self.sustain
        }
    }

    /// The level `since` seconds after the gate closed at level `at_release`.
    #[inline]
    pub fn released(&self, at_release: f32, since: f32) -> f32 {
        let x = since * self.inv_release;
        // A release of 0 s is an infinite `inv_release`: 0 · ∞ is NaN, and over.
        if x >= 1.0 || x.is_nan() {
            0.0
        } else {
            at_release * (1.0 - x) * (1.0 - x)
        }
    }
}

/// The envelope of patch `p` at `t` seconds after its note started from 0,
/// the gate closing at `released` seconds if it did.
pub(crate) fn envelope(p: &Patch, t: f32, released: Option<f32>) -> f32 {
    let e = Envelope::new(p);
    match released {
        Some(t_r) if t >= t_r => e.released(e.gated(0.0, t_r), t - t_r),
        _ => e.gated(0.0, t),
    }
}

/// sin(2πp) for p in [0, 1): a parabola with one refinement (error below 0.1%).
#[inline]
pub(crate) fn sin01(p: f32) -> f32 {
    let x = 0.5 - p;
    let y = 8.0 * x * (1.0 - 2.0 * x.abs());
    0.225 * (y * y.abs() - y) + y
}

/// The residual that removes a step's aliasing (PolyBLEP), `t` the phase, `dt` its increment.
#[inline]
fn blep(t: f32, dt: f32) -> f32 {
    if t < dt {
        let x = t / dt;
        x + x - x * x - 1.0
    } else if t > 1.0 - dt {
        let x = (t - 1.0) / dt;
        x * x + x + x + 1.0
    } else {
        0.0
    }
}

/// tan(x) for x in [0, 1.5]: the [3/2] Padé approximant (0.1% at π/4, 4% at 1.4).
#[inline]
pub(crate) fn tan_pade(x: f32) -> f32 {
    let x2 = x * x;
    x * (15.0 - x2) / (15.0 - 6.0 * x2)
}

/// The state-variable filter's coefficient for a cutoff in Hz, kept below 0.45 of the rate.
#[inline]
pub(crate) fn filter_g(cutoff: f32) -> f32 {
    let c = if cutoff < 10.0 {
        10.0
    } else if cutoff > 0.45 * RATE as f32 {
        0.45 * RATE as f32
    } else {
        cutoff
    };
    tan_pade(core::f32::consts::PI * DT * c)
}

/// White noise from a 32-bit xorshift, in [-1, 1).
#[inline]
fn noise(seed: &mut u32) -> f32 {
    let mut s = *seed;
    s ^= s << 13;
    s ^= s >> 17;
    s ^= s << 5;
    *seed = s;
    (s as i32) as f32 * (1.0 / 2_147_483_648.0)
}

fn oscillator(wave: Wave, phase: f32, dt: f32, width: f32, seed: &mut u32) -> f32 {
    match wave {
        Wave::Off => 0.0,
        Wave::Sine => sin01(phase),
        Wave::Triangle => 1.0 - 4.0 * (phase - 0.5).abs(),
        Wave::Saw => 2.0 * phase - 1.0 - blep(phase, dt),
        Wave::Square => {
            let down = phase - width;
            let down = if down < 0.0 { down + 1.0 } else { down };
            (if phase < width { 1.0 } else { -1.0 }) + blep(phase, dt) - blep(down, dt)
        }
        Wave::Noise => noise(seed),
    }
}

/// Frames between updates of the pitch, the vibrato and the filter's coefficients.
const CONTROL: u32 = 16;

/// One voice: a lane of a track. All zeros is a valid idle voice.
#[derive(Clone, Copy, Default)]
pub(crate) struct Voice {
    pub active: bool,
    pub gate: bool,
    /// Frames since the note started.
    pub t: u32,
    /// When the gate closed (frames since the note started) and the level then.
    pub t_release: u32,
    pub at_release: f32,
    /// Envelope level at the note's start (a retrigger starts where it was).
    pub from: f32,
    pub level: f32,
    pub velocity: f32,
    pub phase: f32,
    pub phase2: f32,
    /// Phase increments of the note, without sweep or vibrato.
    pub dt: f32,
    pub dt2: f32,
    pub vibrato_phase: f32,
    /// Octaves of pitch sweep and of filter envelope left.
    pub sweep: f32,
    pub fenv: f32,
    /// Control-rate values: the pitch factor and the filter's coefficients.
    pub bend: f32,
    pub a1: f32,
    pub a2: f32,
    pub a3: f32,
    pub ic1: f32,
    pub ic2: f32,
    pub seed: u32,
}

/// Per-patch constants. All zeros is valid (it is replaced before use).
#[derive(Clone, Copy)]
pub(crate) struct Derived {
    env: Envelope,
    sweep_k: f32,
    fenv_k: f32,
    k: f32,
    left: f32,
    right: f32,
}

impl Derived {
    pub fn new(p: &Patch) -> Derived {
        let pan = 0.5 * (p.pan + 1.0);
        let per_tick = CONTROL as f32 * DT;
        Derived {
            env: Envelope::new(p),
            sweep_k: libm::expf(-per_tick / p.sweep_time),
            fenv_k: libm::expf(-per_tick / p.fenv_time),
            k: 2.0 - 2.0 * p.resonance,
            left: libm::sqrtf(1.0 - pan),
            right: libm::sqrtf(pan),
        }
    }
}

impl Voice {
    pub fn trigger(&mut self, p: &Patch, midi: i32, velocity: f32) {
        let f = 440.0 * libm::exp2f((midi - 69) as f32 * (1.0 / 12.0));
        if !self.active {
            self.level = 0.0;
            self.phase = 0.0;
            self.phase2 = 0.0;
            self.vibrato_phase = 0.0;
            self.ic1 = 0.0;
            self.ic2 = 0.0;
        }
        self.active = true;
        self.gate = true;
        self.t = 0;
        self.from = self.level;
        self.velocity = velocity;
        self.dt = (f * DT).min(0.45);
        self.dt2 = (f * libm::exp2f(p.detune2 * (1.0 / 12.0)) * DT).min(0.45);
        self.sweep = p.sweep;
        self.fenv = p.fenv;
    }

    pub fn release(&mut self, d: &Derived) {
        if self.gate && self.active {
            self.gate = false;
            self.t_release = self.t;
            self.at_release = d.env.gated(self.from, self.t as f32 * DT);
        }
    }

    /// The pitch factor, vibrato and filter coefficients for the next `CONTROL` frames.
    fn control(&mut self, p: &Patch, d: &Derived) {
        let mut bend = 1.0;
        if self.sweep != 0.0 {
            bend = libm::exp2f(self.sweep);
            self.sweep *= d.sweep_k;
            if self.sweep.abs() < 1e-4 {
                self.sweep = 0.0;
            }
        }
        if p.vibrato > 0.0 {
            // 2^(s/12) is about 1 + s·ln 2/12 for a few semitones.
            bend *= 1.0 + sin01(self.vibrato_phase) * p.vibrato * 0.057_762_265;
            self.vibrato_phase += p.vibrato_rate * (CONTROL as f32 * DT);
            if self.vibrato_phase >= 1.0 {
                self.vibrato_phase -= 1.0;
            }
        }
        self.bend = bend;
        if p.filter != Filter::Off {
            let g = filter_g(
                p.cutoff
                    * if self.fenv != 0.0 {
                        libm::exp2f(self.fenv)
                    } else {
                        1.0
                    },
            );
            self.fenv *= d.fenv_k;
            if self.fenv.abs() < 1e-4 {
                self.fenv = 0.0;
            }
            self.a1 = 1.0 / (1.0 + g * (g + d.k));
            self.a2 = g * self.a1;
            self.a3 = g * self.a2;
        }
    }

    /// The next frame of the oscillators and noise, through the filter.
    #[inline]
    fn source(&mut self, p: &Patch, d: &Derived) -> f32 {
        let dt = (self.dt * self.bend).min(0.45);
        let mut x = oscillator(p.wave, self.phase, dt, p.width, &mut self.seed);
        self.phase += dt;
        if self.phase >= 1.0 {
            self.phase -= 1.0;
        }
        if p.wave2 != Wave::Off {
            let dt2 = (self.dt2 * self.bend).min(0.45);
            x += p.level2 * oscillator(p.wave2, self.phase2, dt2, p.width, &mut self.seed);
            self.phase2 += dt2;
            if self.phase2 >= 1.0 {
                self.phase2 -= 1.0;
            }
        }
        if p.noise > 0.0 {
            x += p.noise * noise(&mut self.seed);
        }

        if p.filter != Filter::Off {
            let v3 = x - self.ic2;
            let v1 = self.a1 * self.ic1 + self.a2 * v3;
            let v2 = self.ic2 + self.a2 * self.ic1 + self.a3 * v3;
            self.ic1 = v1 + v1 - self.ic1;
            self.ic2 = v2 + v2 - self.ic2;
            x = match p.filter {
                Filter::Low => v2,
                Filter::Band => v1,
                _ => x - d.k * v1 - v2,
            };
        }
        x
    }

    /// Adds `dry.len()` frames of this voice to the dry bus and the two send buses.
    pub fn run(
        &mut self,
        p: &Patch,
        d: &Derived,
        dry: &mut [[f32; 2]],
        delay: &mut [f32],
        reverb: &mut [f32],
    ) {
        let gain = p.gain * self.velocity;
        for i in 0..dry.len() {
            let t = self.t as f32 * DT;
            let level = if self.gate {
                d.env.gated(self.from, t)
            } else {
                d.env
                    .released(self.at_release, (self.t - self.t_release) as f32 * DT)
            };
            if level <= 0.0 && (!self.gate || t >= d.env.decay_end) {
                self.active = false;
                self.level = 0.0;
                return;
            }
            self.level = level;
            if self.t.is_multiple_of(CONTROL) {
                self.control(p, d);
            }
            self.t = self.t.saturating_add(1);

            let x = self.source(p, d);

            let y = x * level * gain;
            dry[i][0] += y * d.left;
            dry[i][1] += y * d.right;
            delay[i] += y * p.delay;
            reverb[i] += y * p.reverb;
        }
    }
}

/// Longest echo, in frames per channel (0.68 s at 48 kHz).
pub(crate) const DELAY_LEN: usize = 32_768;
/// Freeverb's comb and all-pass lengths at 44.1 kHz; the right channel adds `SPREAD`.
const COMBS: [usize; 4] = [1116, 1188, 1277, 1356];
const ALLPASSES: [usize; 2] = [556, 441];
const SPREAD: usize = 23;
const COMB_CAP: usize = 1536;
const ALLPASS_CAP: usize = 640;

/// Scales a 44.1 kHz delay length to `RATE`.
const fn at_rate(n: usize) -> usize {
    n * RATE as usize / 44_100
}

/// The effects and their memory. All zeros is silence.
pub(crate) struct Fx {
    delay: [[f32; DELAY_LEN]; 2],
    delay_at: u32,
    delay_lp: f32,
    combs: [[f32; COMB_CAP]; 8],
    comb_at: [u16; 8],
    comb_lp: [f32; 8],
    allpasses: [[f32; ALLPASS_CAP]; 4],
    allpass_at: [u16; 4],
    /// The DC blocker's last input and output per channel.
    dc_in: [f32; 2],
    dc_out: [f32; 2],
    /// The largest magnitude before the limiter so far (NaN once one was NaN).
    pub peak: f32,
}

/// Effect settings of a song, derived once.
#[derive(Clone, Copy)]
pub(crate) struct FxSettings {
    pub delay_frames: u32,
    pub feedback: f32,
    pub damp: f32,
    pub room: f32,
    pub room_damp: f32,
    pub master: f32,
}

/// The DC blocker's pole: 1 - 2π·8 Hz / RATE.
const DC_POLE: f32 = 1.0 - 2.0 * core::f32::consts::PI * 8.0 / RATE as f32;

/// Below this, feedback paths are flushed to zero (no denormals in long tails).
const TINY: f32 = 1e-20;

#[inline]
fn flush(x: f32) -> f32 {
    if x.abs() < TINY { 0.0 } else { x }
}

impl Fx {
    /// One frame: dry plus echoes plus reverb, then the limiter.
    #[inline]
    pub fn frame(
        &mut self,
        s: &FxSettings,
        dry: [f32; 2],
        delay_in: f32,
        reverb_in: f32,
    ) -> [f32; 2] {
        // Ping-pong: the send enters on the left, each echo crosses over.
        let at = self.delay_at as usize;
        let read = (at + DELAY_LEN - s.delay_frames as usize) % DELAY_LEN;
        let (echo_l, echo_r) = (self.delay[0][read], self.delay[1][read]);
        self.delay_lp = flush(echo_r + s.damp * (self.delay_lp - echo_r));
        self.delay[0][at] = delay_in + s.feedback * self.delay_lp;
        self.delay[1][at] = flush(s.feedback * echo_l);
        self.delay_at = ((at + 1) % DELAY_LEN) as u32;

        let input = reverb_in * 0.1;
        let mut wet = [0.0f32; 2];
        for c in 0..8 {
            let len = at_rate(COMBS[c % 4]) + (c / 4) * SPREAD;
            let i = self.comb_at[c] as usize;
            let y = self.combs[c][i];
            self.comb_lp[c] = flush(y + s.room_damp * (self.comb_lp[c] - y));
            self.combs[c][i] = input + s.room * self.comb_lp[c];
            self.comb_at[c] = if i + 1 >= len { 0 } else { i as u16 + 1 };
            wet[c / 4] += y;
        }
        for a in 0..4 {
            let len = at_rate(ALLPASSES[a % 2]) + (a / 2) * SPREAD;
            let i = self.allpass_at[a] as usize;
            let b = self.allpasses[a][i];
            let x = wet[a / 2];
            self.allpasses[a][i] = flush(x + 0.5 * b);
            wet[a / 2] = b - x;
            self.allpass_at[a] = if i + 1 >= len { 0 } else { i as u16 + 1 };
        }
        let mix = [dry[0] + echo_l + wet[0], dry[1] + echo_r + wet[1]];
        let mut out = [0.0; 2];
        for c in 0..2 {
            // A one-pole high-pass at about 8 Hz: swept kicks leave a DC offset.
            let y = flush(mix[c] - self.dc_in[c] + DC_POLE * self.dc_out[c]);
            self.dc_in[c] = mix[c];
            self.dc_out[c] = y;
            let y = y * s.master;
            if y.abs() > self.peak || y.is_nan() {
                self.peak = y.abs();
            }
            out[c] = limit(y);
        }
        out
    }
}

/// Where the limiter's curve leaves the straight line.
const KNEE: f32 = 0.6;

/// The soft limiter: the identity up to the knee, then a curve that meets it
/// with slope 1 and approaches full scale, never past it; NaN becomes silence.
#[inline]
pub(crate) fn limit(x: f32) -> f32 {
    let a = x.abs();
    if a <= KNEE {
        return x;
    }
    if !a.is_finite() {
        return if a.is_nan() {
            0.0
        } else {
            x.signum() * (1.0 - f32::EPSILON)
        };
    }
    let u = (a - KNEE) / (1.0 - KNEE);
    let y = KNEE + (1.0 - KNEE) * (u / (1.0 + u));
    if x < 0.0 { -y } else { y }
}

const _: () = assert!(
    at_rate(COMBS[3]) + SPREAD <= COMB_CAP && at_rate(ALLPASSES[0]) + SPREAD <= ALLPASS_CAP
);
