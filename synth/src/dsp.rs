//! The signal path: voices (two oscillators, the first in unison copies
//! spread across the stereo image, and noise, a pitch sweep, an ADSR
//! envelope, a stereo state-variable filter after Zavalishin's "The Art of VA
//! Filter Design", ch. 3 and 4, a soft-clip drive, ducking under another
//! track and automation by ramps), a ping-pong delay and a Schroeder-Moorer
//! reverb in the Freeverb layout, and a soft limiter. Every step is plain f32 arithmetic
//! (no FMA, the `libm` crate for exp2) so the output is the same on every machine.

use crate::RATE;
use crate::model::{Filter, MAX_UNISON, Patch, RAMP_CUTOFF, RAMP_DELAY, RAMP_DRIVE, RAMP_GAIN, RAMP_REVERB, Ramp, Wave};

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

/// Frames between updates of the pitch, the vibrato, the filter's
/// coefficients and the automated values.
const CONTROL: u32 = 16;

/// One voice: a lane of a track. All zeros is a valid idle voice.
#[derive(Clone, Copy, Default)]
pub(crate) struct Voice {
    pub active: bool,
    pub gate: bool,
    /// Frames since the note started, and the song's frame where it started.
    pub t: u32,
    pub start: u64,
    /// When the gate closed (frames since the note started) and the level then.
    pub t_release: u32,
    pub at_release: f32,
    /// Envelope level at the note's start (a retrigger starts where it was).
    pub from: f32,
    pub level: f32,
    pub velocity: f32,
    /// The first oscillator's phase for each unison copy, and the second's.
    pub phases: [f32; MAX_UNISON],
    pub phase2: f32,
    /// Phase increments of the note, without sweep or vibrato.
    pub dt: f32,
    pub dt2: f32,
    pub vibrato_phase: f32,
    /// Octaves of pitch sweep and of filter envelope left.
    pub sweep: f32,
    pub fenv: f32,
    /// Control-rate values: the pitch factor, the filter's coefficients and
    /// the automated gain, sends and drive.
    pub bend: f32,
    pub a1: f32,
    pub a2: f32,
    pub a3: f32,
    pub now: Automated,
    /// The filter's state, left and right.
    pub ic1: [f32; 2],
    pub ic2: [f32; 2],
    pub seed: u32,
}

/// The values a track's ramps move (`docs/song.md`, "Automation").
#[derive(Clone, Copy, Default)]
pub(crate) struct Automated {
    pub gain: f32,
    pub delay: f32,
    pub reverb: f32,
    pub drive: f32,
}

/// Per-patch constants. All zeros is valid (it is replaced before use).
#[derive(Clone, Copy)]
pub(crate) struct Derived {
    pub env: Envelope,
    sweep_k: f32,
    fenv_k: f32,
    k: f32,
    left: f32,
    right: f32,
    /// Each unison copy's pitch factor and its left and right gains.
    unison: [(f32, [f32; 2]); MAX_UNISON],
}

impl Derived {
    pub fn new(p: &Patch) -> Derived {
        let pan = 0.5 * (p.pan + 1.0);
        let per_tick = CONTROL as f32 * DT;
        let n = p.unison.clamp(1, MAX_UNISON as u8) as usize;
        let mut unison = [(1.0, [0.0; 2]); MAX_UNISON];
        for (k, u) in unison.iter_mut().enumerate().take(n) {
            // From -1 to 1 across the copies; one copy is in the middle.
            let x = if n > 1 { 2.0 * k as f32 / (n - 1) as f32 - 1.0 } else { 0.0 };
            let side = 0.5 * (1.0 + x * p.spread);
            let norm = libm::sqrtf(2.0 / n as f32);
            *u = (libm::exp2f(x * 0.5 * p.detune * (1.0 / 12.0)), [libm::sqrtf(1.0 - side) * norm, libm::sqrtf(side) * norm]);
        }
        Derived {
            env: Envelope::new(p),
            sweep_k: libm::expf(-per_tick / p.sweep_time),
            fenv_k: libm::expf(-per_tick / p.fenv_time),
            k: 2.0 - 2.0 * p.resonance,
            left: libm::sqrtf(1.0 - pan),
            right: libm::sqrtf(pan),
            unison,
        }
    }
}

/// What one voice reads while it renders a block: its patch, the patch's
/// constants, its track's ramps and the envelope it ducks under.
pub(crate) struct Play<'s> {
    pub patch: &'s Patch,
    pub derived: &'s Derived,
    pub ramps: &'s [Ramp],
    /// The ducking track's envelope over the block, and how deep it ducks.
    pub duck: Option<(&'s [f32], f32)>,
}

/// Where one voice adds a block: the dry mix, the echo's send (left and
/// right), the reverb's send, and its track's envelope (for ducking).
pub(crate) struct Buses<'b> {
    pub dry: &'b mut [[f32; 2]],
    pub delay: &'b mut [[f32; 2]],
    pub reverb: &'b mut [f32],
    pub envelope: &'b mut [f32],
}

/// The value of automated parameter `param` at song frame `frame`: the
/// latest ramp of `ramps` begun by then (held at its end), else `base`.
fn automated(ramps: &[Ramp], param: u8, frame: u64, base: f32) -> f32 {
    let (mut value, mut begun) = (base, None);
    for r in ramps {
        if r.param == param && frame >= r.start as u64 && begun.is_none_or(|b| r.start >= b) {
            begun = Some(r.start);
            let x = ((frame - r.start as u64) as f32 / (r.end - r.start).max(1) as f32).min(1.0);
            value = if param == RAMP_CUTOFF { r.from * libm::exp2f(x * r.span) } else { r.from + r.span * x };
        }
    }
    value
}

impl Voice {
    pub fn trigger(&mut self, p: &Patch, midi: i32, velocity: f32, frame: u64) {
        let f = 440.0 * libm::exp2f((midi - 69) as f32 * (1.0 / 12.0));
        if !self.active {
            self.level = 0.0;
            // Unison copies start apart, so they do not begin in phase.
            for (k, phase) in self.phases.iter_mut().enumerate() {
                *phase = k as f32 * 0.3;
            }
            self.phase2 = 0.0;
            self.vibrato_phase = 0.0;
            self.ic1 = [0.0; 2];
            self.ic2 = [0.0; 2];
        }
        self.active = true;
        self.gate = true;
        self.t = 0;
        self.start = frame;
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

    /// The pitch factor, vibrato, filter coefficients and automated values for the next `CONTROL` frames.
    fn control(&mut self, s: &Play) {
        let (p, d) = (s.patch, s.derived);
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
        let frame = self.start + self.t as u64;
        self.now = Automated {
            gain: automated(s.ramps, RAMP_GAIN, frame, p.gain),
            delay: automated(s.ramps, RAMP_DELAY, frame, p.delay),
            reverb: automated(s.ramps, RAMP_REVERB, frame, p.reverb),
            drive: automated(s.ramps, RAMP_DRIVE, frame, p.drive),
        };
        if p.filter != Filter::Off {
            let cutoff = automated(s.ramps, RAMP_CUTOFF, frame, p.cutoff);
            let g = filter_g(cutoff * if self.fenv != 0.0 { libm::exp2f(self.fenv) } else { 1.0 });
            self.fenv *= d.fenv_k;
            if self.fenv.abs() < 1e-4 {
                self.fenv = 0.0;
            }
            self.a1 = 1.0 / (1.0 + g * (g + d.k));
            self.a2 = g * self.a1;
            self.a3 = g * self.a2;
        }
    }

    /// The next frame of the oscillators (the first as unison copies spread
    /// across the stereo image) and noise, left and right.
    #[inline]
    fn source(&mut self, p: &Patch, d: &Derived) -> [f32; 2] {
        let mut out = [0.0f32; 2];
        let n = p.unison.clamp(1, MAX_UNISON as u8) as usize;
        for k in 0..n {
            let (ratio, gains) = d.unison[k];
            let dt = (self.dt * self.bend * ratio).min(0.45);
            let phase = &mut self.phases[k];
            let x = oscillator(p.wave, *phase, dt, p.width, &mut self.seed);
            *phase += dt;
            if *phase >= 1.0 {
                *phase -= 1.0;
            }
            out[0] += x * gains[0];
            out[1] += x * gains[1];
        }
        let mut x = 0.0;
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
        [out[0] + x, out[1] + x]
    }

    /// Channel `c` of a frame through the filter and the drive.
    #[inline]
    fn shape(&mut self, p: &Patch, d: &Derived, c: usize, x: f32) -> f32 {
        let mut x = x;
        if p.filter != Filter::Off {
            let (ic1, ic2) = (self.ic1[c], self.ic2[c]);
            let v3 = x - ic2;
            let v1 = self.a1 * ic1 + self.a2 * v3;
            let v2 = ic2 + self.a2 * ic1 + self.a3 * v3;
            self.ic1[c] = v1 + v1 - ic1;
            self.ic2[c] = v2 + v2 - ic2;
            x = match p.filter {
                Filter::Low => v2,
                Filter::Band => v1,
                _ => x - d.k * v1 - v2,
            };
        }
        let k = self.now.drive;
        if k > 0.0 {
            // A soft clip with slope 1 + k at 0 that passes through ±1.
            x = x * (1.0 + k) / (1.0 + k * x.abs());
        }
        x
    }

    /// Adds `buses.dry.len()` frames of this voice to the buses.
    pub fn run(&mut self, s: &Play, buses: &mut Buses) {
        let (p, d) = (s.patch, s.derived);
        for i in 0..buses.dry.len() {
            let t = self.t as f32 * DT;
            let level = if self.gate {
                d.env.gated(self.from, t)
            } else {
                d.env.released(self.at_release, (self.t - self.t_release) as f32 * DT)
            };
            if level <= 0.0 && (!self.gate || t >= d.env.decay_end) {
                self.active = false;
                self.level = 0.0;
                return;
            }
            self.level = level;
            if self.t.is_multiple_of(CONTROL) {
                self.control(s);
            }
            self.t = self.t.saturating_add(1);
            let [l, r] = self.source(p, d);
            let (l, r) = (self.shape(p, d, 0, l), self.shape(p, d, 1, r));
            let envelope = level * self.velocity;
            buses.envelope[i] = buses.envelope[i].max(envelope);
            let mut gain = envelope * self.now.gain;
            if let Some((side, depth)) = s.duck {
                gain *= 1.0 - depth * side[i];
            }
            let (l, r) = (l * gain * d.left, r * gain * d.right);
            buses.dry[i][0] += l;
            buses.dry[i][1] += r;
            buses.delay[i][0] += l * self.now.delay;
            buses.delay[i][1] += r * self.now.delay;
            buses.reverb[i] += (l + r) * self.now.reverb;
        }
    }
}

/// Longest echo, in frames per channel (0.68 s at 48 kHz).
pub(crate) const DELAY_LEN: usize = 32_768;
/// Freeverb's eight comb and four all-pass lengths at 44.1 kHz (Jezar's
/// public-domain reverb, after Schroeder and Moorer); the right channel adds
/// `SPREAD`, so the two tails are uncorrelated.
const COMBS: [usize; 8] = [1116, 1188, 1277, 1356, 1422, 1491, 1557, 1617];
const ALLPASSES: [usize; 4] = [556, 441, 341, 225];
const SPREAD: usize = 23;
const COMB_CAP: usize = 1792;
const ALLPASS_CAP: usize = 640;

/// Scales a 44.1 kHz delay length to `RATE`.
const fn at_rate(n: usize) -> usize {
    n * RATE as usize / 44_100
}

/// The effects and their memory. All zeros is silence.
pub(crate) struct Fx {
    delay: [[f32; DELAY_LEN]; 2],
    delay_at: u32,
    delay_lp: [f32; 2],
    combs: [[f32; COMB_CAP]; 16],
    comb_at: [u16; 16],
    comb_lp: [f32; 16],
    allpasses: [[f32; ALLPASS_CAP]; 8],
    allpass_at: [u16; 8],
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
    /// One frame: dry plus echoes plus reverb, faded by `fade`, then the limiter.
    #[inline]
    pub fn frame(&mut self, s: &FxSettings, dry: [f32; 2], delay_in: [f32; 2], reverb_in: f32, fade: f32) -> [f32; 2] {
        let echo = self.echo(s, delay_in);
        let wet = self.reverb(s, reverb_in);
        let mut out = [0.0; 2];
        for c in 0..2 {
            let mix = dry[c] + echo[c] + wet[c];
            // A one-pole high-pass at about 8 Hz: swept kicks leave a DC offset.
            let y = flush(mix - self.dc_in[c] + DC_POLE * self.dc_out[c]);
            self.dc_in[c] = mix;
            self.dc_out[c] = y;
            let y = y * s.master * fade;
            if y.abs() > self.peak || y.is_nan() {
                self.peak = y.abs();
            }
            out[c] = limit(y);
        }
        out
    }

    /// The ping-pong echo: each side's send enters its own side, and each
    /// echo crosses over, damped.
    #[inline]
    fn echo(&mut self, s: &FxSettings, input: [f32; 2]) -> [f32; 2] {
        let at = self.delay_at as usize;
        let read = (at + DELAY_LEN - s.delay_frames as usize) % DELAY_LEN;
        let echo = [self.delay[0][read], self.delay[1][read]];
        for c in 0..2 {
            let other = echo[1 - c];
            self.delay_lp[c] = flush(other + s.damp * (self.delay_lp[c] - other));
            self.delay[c][at] = input[c] + s.feedback * self.delay_lp[c];
        }
        self.delay_at = ((at + 1) % DELAY_LEN) as u32;
        echo
    }

    /// The reverb: eight damped combs in parallel, then four all-passes in
    /// series, per channel.
    #[inline]
    fn reverb(&mut self, s: &FxSettings, input: f32) -> [f32; 2] {
        let input = input * 0.03;
        let mut wet = [0.0f32; 2];
        for c in 0..16 {
            let len = at_rate(COMBS[c % 8]) + (c / 8) * SPREAD;
            let i = self.comb_at[c] as usize;
            let y = self.combs[c][i];
            self.comb_lp[c] = flush(y + s.room_damp * (self.comb_lp[c] - y));
            self.combs[c][i] = input + s.room * self.comb_lp[c];
            self.comb_at[c] = if i + 1 >= len { 0 } else { i as u16 + 1 };
            wet[c / 8] += y;
        }
        for a in 0..8 {
            let len = at_rate(ALLPASSES[a % 4]) + (a / 4) * SPREAD;
            let i = self.allpass_at[a] as usize;
            let b = self.allpasses[a][i];
            let x = wet[a / 4];
            self.allpasses[a][i] = flush(x + 0.5 * b);
            wet[a / 4] = b - x;
            self.allpass_at[a] = if i + 1 >= len { 0 } else { i as u16 + 1 };
        }
        wet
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
    at_rate(COMBS[7]) + SPREAD <= COMB_CAP && at_rate(ALLPASSES[0]) + SPREAD <= ALLPASS_CAP
);
