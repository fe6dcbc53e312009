//! The picture's clock while sound plays. The sound's clock is what the
//! device has played (frames written less its delay), measured now and then
//! by the thread that writes; between measures it is extrapolated on the
//! wall clock. The picture runs on the wall clock and is steered toward that
//! target: a large error (sound starting, a stall, a seek) is taken at once,
//! a small one is worked off over [`SETTLE`], so the coarse steps some
//! devices report do not make the picture jerk, and a device whose crystal
//! runs a little fast or slow keeps the picture with it.

use core::sync::atomic::{AtomicU8, Ordering::*};

/// An error over this many seconds is a jump, not drift: taken at once.
pub const SNAP: f64 = 0.1;
/// Seconds over which a small error is worked off. Above [`SNAP`], so a
/// correction never turns the clock back.
pub const SETTLE: f64 = 0.25;
/// A measure is extrapolated this many seconds at most: when the device
/// stops reporting (stalled, gone), the picture stops soon after.
pub const STALE: f64 = 0.5;

/// The picture clock, in intro seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Follow {
    /// Intro time shown at wall time `at` (seconds, any origin).
    t: f64,
    at: f64,
}

impl Follow {
    /// A clock showing intro time `t` at wall time `now`.
    pub fn new(t: f64, now: f64) -> Follow {
        Follow { t, at: now }
    }

    /// The intro time at wall time `now`, given the latest measure of the
    /// sound, if any: intro time `heard` at wall time `measured`. Without
    /// one, real time from the last call.
    pub fn at(&mut self, now: f64, sound: Option<(f64, f64)>) -> f64 {
        let dt = (now - self.at).max(0.0);
        let free = self.t + dt;
        self.t = match sound {
            None => free,
            Some((heard, measured)) => {
                let target = heard + (now - measured).clamp(0.0, STALE);
                let error = target - free;
                if error.abs() > SNAP { target } else { free + error * (dt / SETTLE).min(1.0) }
            }
        };
        self.at = self.at.max(now);
        self.t
    }
}

/// Where the sound is, as the picture reads it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    /// The writer has not played yet: the picture waits at its start.
    Waiting,
    /// The device plays: the picture follows what it has played.
    Playing,
    /// No sound (no device, or it failed): the picture runs on its own.
    Silent,
}

/// A [`State`] the sound thread sets and the picture reads.
pub struct SoundState(AtomicU8);

impl SoundState {
    /// Waiting.
    pub const fn new() -> SoundState {
        SoundState(AtomicU8::new(0))
    }

    pub fn get(&self) -> State {
        match self.0.load(Acquire) {
            0 => State::Waiting,
            1 => State::Playing,
            _ => State::Silent,
        }
    }

    pub fn set(&self, state: State) {
        self.0.store(state as u8, Release);
    }
}

impl Default for SoundState {
    fn default() -> SoundState {
        SoundState::new()
    }
}

impl Follow {
    /// The picture's time at wall time `now`, for a picture that starts at
    /// intro time `start`, with the sound in `state`: the start while the
    /// sound waits (the clock starts over there), then the sound's clock
    /// with its latest measure `heard` (asked only while it plays), or real
    /// time without sound.
    pub fn picture(&mut self, state: State, start: f64, now: f64, heard: impl FnOnce() -> Option<(f64, f64)>) -> f64 {
        match state {
            State::Waiting => {
                *self = Follow::new(start, now);
                start
            }
            State::Playing => self.at(now, heard()),
            State::Silent => self.at(now, None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use raytro_engine::test_support::Rng;

    const RATE: f64 = 44_100.0;
    const FRAME: f64 = 1.0 / 60.0;

    /// Seeded numbers in [0, 1) from the tests' one generator.
    fn uniform(rng: &mut Rng) -> f64 {
        rng.unit()
    }

    /// Plays `seconds` at ~60 frames a second with jittery frame times; the
    /// device starts at intro time `start`, runs `speed` times real time and
    /// reports its position in steps of `period` frames, measured at random
    /// moments. Returns the worst |picture - heard| after the first second,
    /// and whether the picture ever went backwards.
    fn play(start: f64, speed: f64, period: f64, seconds: f64, seed: u64) -> (f64, bool) {
        let mut seed = Rng(seed);
        let heard = |wall: f64| start + speed * wall;
        let mut clock = Follow::new(0.0, 0.0);
        let (mut wall, mut last, mut worst, mut backwards) = (0.0, f64::NEG_INFINITY, 0.0f64, false);
        let mut measure = None;
        while wall < seconds {
            wall += FRAME * (0.5 + uniform(&mut seed));
            if uniform(&mut seed) < 0.7 {
                // The writer measured a little while ago; the device's pointer moves by periods.
                let seen = wall - 0.02 * uniform(&mut seed);
                let frames = (heard(seen) * RATE / period).floor() * period;
                measure = Some((frames / RATE, seen));
            }
            let t = clock.at(wall, measure);
            backwards |= t < last;
            last = t;
            if wall > 1.0 {
                worst = worst.max((t - heard(wall)).abs());
            }
        }
        (worst, backwards)
    }

    #[test]
    fn without_sound_it_is_the_wall_clock() {
        let mut c = Follow::new(2.5, 10.0);
        assert_eq!(c.at(10.0, None), 2.5);
        assert!((c.at(11.5, None) - 4.0).abs() < 1e-12);
        // Time before the last call (never expected) does not run it backwards.
        assert!((c.at(11.0, None) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn stays_within_a_frame_of_the_sound() {
        for (i, &(start, speed, period)) in
            [(0.0, 1.0, 1.0), (40.0, 1.0, 256.0), (3.0, 1.0, 512.0), (0.0, 1.003, 512.0), (85.0, 0.997, 64.0)].iter().enumerate()
        {
            let (worst, backwards) = play(start, speed, period, 20.0, 17 + i as u64);
            assert!(worst < FRAME, "start {start}, speed {speed}, period {period}: {:.1} ms off", worst * 1e3);
            assert!(!backwards, "start {start}, speed {speed}, period {period}: the picture went backwards");
        }
    }

    #[test]
    fn a_jump_is_taken_at_once() {
        let mut c = Follow::new(0.0, 0.0);
        c.at(1.0, None);
        // Sound starts at 30 s: the next frame shows it.
        let t = c.at(1.0 + FRAME, Some((30.0, 1.0 + FRAME)));
        assert!((t - 30.0).abs() < 1e-9, "{t}");
    }

    #[test]
    fn a_stalled_device_holds_the_picture_near_what_was_heard() {
        let mut c = Follow::new(5.0, 0.0);
        let mut t = 0.0;
        for i in 1..600 {
            t = c.at(i as f64 * FRAME, Some((5.0, 0.0)));
            assert!(t <= 5.0 + STALE + SNAP + FRAME, "frame {i}: {t}");
        }
        assert!(t >= 5.0 + STALE - SNAP, "{t}");
    }

    #[test]
    fn the_picture_waits_at_its_start_then_follows_the_sound_or_the_wall() {
        let mut c = Follow::new(0.0, 0.0);
        let never = || -> Option<(f64, f64)> { panic!("a waiting or silent sound is not measured") };
        assert_eq!(c.picture(State::Waiting, 12.0, 3.0, never), 12.0);
        assert_eq!(c.picture(State::Waiting, 12.0, 4.0, never), 12.0, "it waits, however long");
        // Sound starts at 12 s, heard at wall time 4: the picture is there a frame later.
        let t = c.picture(State::Playing, 12.0, 4.0 + FRAME, || Some((12.0, 4.0)));
        assert!((t - (12.0 + FRAME)).abs() < 1e-9, "{t}");
        let silent = c.picture(State::Silent, 12.0, 5.0 + FRAME, never);
        assert!((silent - (13.0 + FRAME)).abs() < 1e-9, "without sound, real time: {silent}");
        let state = SoundState::new();
        assert_eq!(state.get(), State::Waiting);
        for s in [State::Playing, State::Silent, State::Waiting] {
            state.set(s);
            assert_eq!(state.get(), s);
        }
    }
}
