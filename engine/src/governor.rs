//! The governor: picks each frame's settings (a rung of the quality ladder
//! and an internal scale) from the measured times of the frames before it,
//! rendering and scaling up, shared by the player and the 64 KiB build so
//! both keep the same frame rate the same way. Only the choice of settings
//! depends on the past; a frame itself stays a pure function of its time
//! and those settings.
//!
//! The steps are one list ordered by error, least first: the rungs of
//! [`LADDER`] at full resolution, then lower internal scales at the rung
//! that loses least there. The order is the measured error curve
//! (docs/performance.md, "A ladder of quality at full resolution": rungs 4
//! to 9 cost less than scale 0.7 at rung 0 and have 1 to 16 dB more PSNR
//! mean, so resolution drops last, and only to 0.5 and below, where it saves
//! time; "The ladder governor").
//! Each step's cost starts from that curve and is learnt from the measured
//! times around every change of step.

use crate::subdivision::{Settings, DEFAULT_SQUARE, LADDER, MAX_SQUARE};

/// Steps of the automatic scale: a twentieth of the window's side.
pub const LEVELS: u32 = 20;
/// Lowest automatic scale, in levels: a quarter of the side.
pub const MIN_LEVEL: u32 = 5;
/// Share of the frame period allowed for a frame's work, rendering and
/// scaling up; the rest is for presenting and the jitter of the machine
/// (0.9 against 0.8: docs/performance.md, "A budget of 0.9 of the period").
pub const FRAME_SHARE: f32 = 0.9;
/// A step up is taken when it is predicted to need at most this share of
/// the budget; the gap to the budget is the hysteresis.
const RAISE_FIT: f32 = 0.9;
/// A step down aims at this share of the budget.
const LOWER_FIT: f32 = 0.85;
/// Renders measured at a step before it is lowered, unless far over budget.
const LOWER_AFTER: u32 = 3;
/// Renders measured at a step before it is raised, and before the cost of
/// the step is learnt from them.
const RAISE_AFTER: u32 = 10;
/// Cost of each rung of [`LADDER`] at full resolution relative to rung 0:
/// measured at 1920x1080 over the intro (docs/performance.md, "The textured
/// fill through mirrors and glass", for rungs 2, 3, 5 and 6 "The ladder
/// retuned", for rung 11 "A rung at square 16"; rung 9 of then left out in
/// "Rung 9 left out"; rung 4 in "Rung 4 split finer").
const RUNG_COST: [f32; LADDER.len()] = [1.0, 0.969, 0.81, 0.70, 0.57, 0.52, 0.46, 0.376, 0.348, 0.292, 0.240, 0.205];
/// Share of a frame's cost that does not shrink with the scale, the prior of
/// the steps of [`Steps::Scales`]: rung 0 at scale 0.7 costs 0.78 of scale 1
/// (the squares grow relative to the scene, so more of them split).
const SCALE_FIXED: f32 = 0.55;
/// The rung the ladder lowers the scale at: the last, so that the costs
/// keep falling along the list. Before the layered fill it was the rung of
/// hard span 2 with soft weak paths (since left out): at 0.2 of rung 0's time it had
/// 26.2 / 24.2 dB mean / worst at scale 0.35, hard span 4 (since left out) at 0.5
/// 26.1 / 22.9, rung 0 at 0.25 25.9 / 23.2 (docs/performance.md, "The
/// ladder governor"). The last rung is now rung 10 at square 16, which
/// costs less than rung 10 at 0.5 for 6.7 dB more, and at 0.35 what rung 10
/// costs there, for 0.2 dB less (docs/performance.md, "A rung at square 16").
const SCALED_RUNG: u32 = LADDER.len() as u32 - 1;
/// Highest scale of the ladder below 1, in levels: the old scaled rung at 0.7 costs as
/// much as at full resolution (1.03), at 0.5 0.66 of it.
const LADDER_TOP_LEVEL: u32 = 10;
/// Cost of [`SCALED_RUNG`] at scale `s` relative to full resolution,
/// `a + b s²` fitted to the points measured at 0.5, 0.35 and 0.25 over the
/// intro at 1920x1080 (0.87, 0.72, 0.63; the up-scale's cost per window
/// pixel is most of the `a` that does not shrink).
const LADDER_SCALE_COST: (f32, f32) = (0.54, 1.3);
/// Least cost of a step relative to the first: a quarter of the side still
/// traces a sixteenth of the points, and a frame has fixed costs.
const MIN_COST: f32 = 0.01;
/// Most steps of any list.
const MAX_STEPS: usize = {
    let (ladder, scales) = (Steps::Ladder.count(), Steps::Scales.count());
    if ladder > scales { ladder } else { scales }
};

/// Internal image size for a window of `w × h` at `scale` of its side: never
/// zero, never larger than the window.
pub fn internal_size(w: u32, h: u32, scale: f32) -> (u32, u32) {
    let side = |n: u32| (libm::roundf(n as f32 * scale) as u32).clamp(1, n.max(1));
    (side(w), side(h))
}

/// The settings of one frame: a rung of [`LADDER`] at an internal scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    pub rung: u32,
    /// Internal resolution as a fraction of the window's side.
    pub scale: f32,
}

impl Step {
    /// `base` with the rung's spans and ray limits, and its square relative
    /// to the default one (rung 11 doubles the caller's square); the rule
    /// and instruction set stay the caller's.
    pub fn settings(&self, base: &Settings) -> Settings {
        let q = &LADDER[self.rung as usize];
        let square = (base.square * q.square / DEFAULT_SQUARE).clamp(1, MAX_SQUARE);
        Settings { square, spans: q.spans, limits: q.limits, ..*base }
    }
}

/// The ordered lists of steps a governor walks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Steps {
    /// Every rung at full resolution, then scales from 0.5 down at [`SCALED_RUNG`].
    Ladder,
    /// Rung 0 only, at every scale: resolution is the one lever.
    Scales,
}

impl Steps {
    /// Number of steps.
    pub const fn count(self) -> usize {
        match self {
            Steps::Ladder => LADDER.len() + (LADDER_TOP_LEVEL - MIN_LEVEL + 1) as usize,
            Steps::Scales => (LEVELS - MIN_LEVEL + 1) as usize,
        }
    }

    /// Step `i`, 0 (least error) ..< [`Steps::count`].
    pub fn at(self, i: usize) -> Step {
        debug_assert!(i < self.count());
        let (rung, level) = match self {
            Steps::Ladder if i < LADDER.len() => (i, LEVELS),
            Steps::Ladder => (SCALED_RUNG as usize, LADDER_TOP_LEVEL - (i - LADDER.len()) as u32),
            Steps::Scales => (0, LEVELS - i as u32),
        };
        Step { rung: rung as u32, scale: level as f32 / LEVELS as f32 }
    }

    /// The cost of step `i` before anything is measured, relative to rung 0
    /// at full resolution.
    fn prior(self, i: usize) -> f32 {
        let step = self.at(i);
        let s2 = step.scale * step.scale;
        let (a, b) = LADDER_SCALE_COST;
        RUNG_COST[step.rung as usize]
            * match self {
                _ if step.scale == 1.0 => 1.0,
                Steps::Ladder => a + b * s2,
                Steps::Scales => SCALE_FIXED + (1.0 - SCALE_FIXED) * s2,
            }
    }
}

/// How a frame's settings are chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Governor {
    /// Rung 0 at a scale that never moves.
    Fixed(f32),
    /// A step of a list, steered by the smoothed frame time.
    Auto(Auto),
}

/// Frame time is modelled as `k cost[step]`: `k` follows the current
/// measurement (the shot's own load), `cost` is relative and learnt at each
/// change of step from the times on both sides of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Auto {
    steps: Steps,
    /// Frame time allowed, seconds.
    budget: f32,
    at: usize,
    /// Frame time at this step, seconds: smoothed quickly (to go down
    /// fast), slowly (to go up and to learn from), and the sum over
    /// `samples` renders.
    smoothed: f32,
    slow: f32,
    sum: f32,
    samples: u32,
    /// Cost of each step relative to the first, non-increasing along the list.
    cost: [f32; MAX_STEPS],
    /// The step left last and its slowly smoothed time, until the cost
    /// learns from it.
    left: Option<(usize, f32)>,
}

impl Auto {
    fn new(steps: Steps, budget: f32) -> Auto {
        let mut cost = [0.0; MAX_STEPS];
        for (i, c) in cost.iter_mut().enumerate().take(steps.count()) {
            *c = steps.prior(i);
        }
        Auto { steps, budget, at: 0, smoothed: 0.0, slow: 0.0, sum: 0.0, samples: 0, cost, left: None }
    }

    /// Frame time expected at step `i` from `time` measured at this one.
    fn predict(&self, time: f32, i: usize) -> f32 {
        time * self.cost[i] / self.cost[self.at]
    }

    /// Learns from `time_left` at step `left` and `time` at this step: this
    /// step's cost relative to `left`'s moves half way (in ratio) towards what
    /// was measured, the steps between part of the way, those beyond all of
    /// it; the list stays non-increasing.
    fn learn(&mut self, (left, time_left): (usize, f32), time: f32) {
        if time_left <= 0.0 || time <= 0.0 {
            return;
        }
        let predicted = self.cost[self.at] / self.cost[left];
        let g = libm::sqrtf(time / time_left / predicted).clamp(0.5, 2.0);
        let (n, span) = (self.steps.count(), self.at.abs_diff(left) as f32);
        for (j, c) in self.cost[..n].iter_mut().enumerate() {
            // How far `j` is from `left` towards this step, 0 to 1.
            let part = if (j > left) == (self.at > left) && j != left { (j.abs_diff(left) as f32 / span).min(1.0) } else { 0.0 };
            *c *= 1.0 + (g - 1.0) * part;
        }
        // Relative to the first step, which costs 1.
        let first = self.cost[0];
        self.cost[0] = 1.0;
        for i in 1..n {
            self.cost[i] = (self.cost[i] / first).clamp(MIN_COST, self.cost[i - 1]);
        }
    }

    fn observe(&mut self, seconds: f32) {
        let first = self.samples == 0;
        self.smoothed = if first { seconds } else { self.smoothed + 0.25 * (seconds - self.smoothed) };
        self.slow = if first { seconds } else { self.slow + 0.1 * (seconds - self.slow) };
        self.sum += seconds;
        self.samples += 1;
        if self.samples == RAISE_AFTER
            && let Some(left) = self.left.take()
        {
            self.learn(left, self.sum / self.samples as f32);
        }
        let (budget, last) = (self.budget, self.steps.count() - 1);
        let next = if self.smoothed > budget && self.at < last && (self.samples >= LOWER_AFTER || self.smoothed > 2.0 * budget) {
            // Leaving early: learn from the renders there were, so that a
            // step raised to and found too slow tells how much cheaper the
            // step it came from is.
            if let Some(left) = self.left.take() {
                self.learn(left, self.sum / self.samples as f32);
            }
            // Down to the least error predicted to fit, or the last step.
            (self.at + 1..=last).find(|&i| self.predict(self.smoothed, i) <= LOWER_FIT * budget).unwrap_or(last)
        } else if let Some(up) = (self.samples >= RAISE_AFTER).then(|| (0..self.at).find(|&i| self.predict(self.slow, i) <= RAISE_FIT * budget)).flatten() {
            // Up on the slow average (a lucky run of fast frames is no
            // reason), straight to the least error predicted to fit.
            up
        } else {
            return;
        };
        *self = Auto { at: next, smoothed: 0.0, slow: 0.0, sum: 0.0, samples: 0, left: Some((self.at, self.slow)), ..*self };
    }
}

impl Governor {
    /// The ladder of steps for a display refreshed `rate` times a second.
    pub fn auto(rate: f32) -> Governor {
        Governor::walking(Steps::Ladder, rate)
    }

    /// The list `steps` for a display refreshed `rate` times a second.
    pub fn walking(steps: Steps, rate: f32) -> Governor {
        Governor::Auto(Auto::new(steps, FRAME_SHARE / rate))
    }

    /// A scale that never moves, clamped to 0..=1.
    pub fn fixed(scale: f32) -> Governor {
        Governor::Fixed(scale.clamp(0.0, 1.0))
    }

    /// The settings of the next frame.
    pub fn step(&self) -> Step {
        match self {
            Governor::Fixed(s) => Step { rung: 0, scale: *s },
            Governor::Auto(a) => a.steps.at(a.at),
        }
    }

    /// The scale of the next frame, a fraction of the window's side.
    pub fn scale(&self) -> f32 {
        self.step().scale
    }

    /// Takes the time of a frame at the current step, rendered and scaled
    /// up, in seconds.
    pub fn observe(&mut self, seconds: f32) {
        if let Governor::Auto(a) = self {
            a.observe(seconds);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::Rng;

    const RATE: f32 = 60.0;
    const BUDGET: f32 = FRAME_SHARE / RATE;

    /// Feeds `frames` renders whose time follows `cost(step)`; the steps seen.
    fn steer(governor: &mut Governor, frames: usize, mut cost: impl FnMut(Step) -> f32) -> Vec<Step> {
        (0..frames)
            .map(|_| {
                let s = governor.step();
                governor.observe(cost(s));
                s
            })
            .collect()
    }

    fn scales() -> Governor {
        Governor::walking(Steps::Scales, RATE)
    }

    /// Number of step changes in `seen`.
    fn changes(seen: &[Step]) -> usize {
        seen.windows(2).filter(|w| w[0] != w[1]).count()
    }

    /// The position of `step` in `steps`, if it is one of them.
    fn index(steps: Steps, step: Step) -> Option<usize> {
        (0..steps.count()).find(|&i| steps.at(i) == step)
    }

    /// Numbers in 0..1 from the workspace's one seeded generator.
    fn uniform(seed: u64) -> impl FnMut() -> f32 {
        let mut rng = Rng(seed);
        move || rng.unit() as f32
    }

    #[test]
    fn the_lists_go_from_least_error_to_cheapest() {
        let ladder: Vec<Step> = (0..Steps::Ladder.count()).map(|i| Steps::Ladder.at(i)).collect();
        assert_eq!(MAX_STEPS, ladder.len().max(Steps::Scales.count()));
        // Every rung at full resolution first, then the scales at the last rung.
        for (i, s) in ladder.iter().enumerate().take(LADDER.len()) {
            assert_eq!(*s, Step { rung: i as u32, scale: 1.0 });
        }
        for s in &ladder[LADDER.len()..] {
            assert_eq!(s.rung, SCALED_RUNG);
        }
        assert_eq!(ladder[LADDER.len()].scale, 0.5);
        assert_eq!(ladder.last().unwrap().scale, MIN_LEVEL as f32 / LEVELS as f32);
        let only: Vec<Step> = (0..Steps::Scales.count()).map(|i| Steps::Scales.at(i)).collect();
        assert!(only.iter().all(|s| s.rung == 0));
        assert_eq!((only[0].scale, only.last().unwrap().scale), (1.0, 0.25));
        for steps in [Steps::Ladder, Steps::Scales] {
            for i in 1..steps.count() {
                assert!(steps.prior(i) < steps.prior(i - 1), "{steps:?}: step {i} is not cheaper than {}", i - 1);
                assert!(steps.at(i).scale <= steps.at(i - 1).scale);
            }
        }
        // A rung's settings are the ladder's spans and limits on the
        // caller's, and its square relative to the default.
        let base = Settings { square: 4, ..Settings::default() };
        let s = Step { rung: 7, scale: 1.0 }.settings(&base);
        assert_eq!((s.square, s.spans, s.limits), (4, LADDER[7].spans, LADDER[7].limits));
        assert_eq!(Step { rung: 0, scale: 0.5 }.settings(&base), base);
        let last = LADDER.len() as u32 - 1;
        assert_eq!(LADDER[last as usize].square, 2 * DEFAULT_SQUARE);
        assert_eq!(Step { rung: last, scale: 1.0 }.settings(&base).square, 8);
        assert_eq!(Step { rung: last, scale: 1.0 }.settings(&Settings::default()), LADDER[last as usize].apply(&Settings::default()));
        assert_eq!(Step { rung: last, scale: 1.0 }.settings(&Settings { square: MAX_SQUARE, ..Settings::default() }).square, MAX_SQUARE);
    }

    #[test]
    fn auto_scale_settles_within_budget_and_stays() {
        // Time in proportion to the pixels, full resolution three budgets:
        // about half the side fits.
        let cost = |s: Step| 3.0 * BUDGET * s.scale * s.scale;
        let mut g = scales();
        let seen = steer(&mut g, 3000, cost);
        let settled = &seen[1000..];
        assert_eq!(changes(settled), 0, "the scale keeps moving: {:?}", &settled[..20]);
        let s = settled[0];
        assert!(cost(s) <= BUDGET, "settled at {s:?}, over budget: {} > {BUDGET}", cost(s));
        let up = Step { scale: s.scale + 1.0 / LEVELS as f32, ..s };
        assert!(cost(up) > RAISE_FIT * BUDGET, "settled at {s:?}, needlessly low");
    }

    #[test]
    fn the_budget_follows_the_refresh_rate() {
        // The same load on a 30 Hz display has twice the time: a higher scale.
        let cost = |s: Step| 3.0 * BUDGET * s.scale * s.scale;
        let (mut at60, mut at30) = (Governor::walking(Steps::Scales, 60.0), Governor::walking(Steps::Scales, 30.0));
        steer(&mut at60, 2000, cost);
        steer(&mut at30, 2000, cost);
        assert!(at30.scale() > at60.scale() + 0.15, "30 Hz {} vs 60 Hz {}", at30.scale(), at60.scale());
        assert!(cost(at30.step()) <= 2.0 * BUDGET);
    }

    #[test]
    fn fixed_costs_do_not_drive_the_scale_to_the_floor() {
        // Half the budget is spent whatever the size: the side that fits is
        // about 0.45, well above the floor that a pure pixel model would pick.
        let cost = |s: Step| BUDGET * (0.55 + 1.9 * s.scale * s.scale);
        let mut g = scales();
        let seen = steer(&mut g, 3000, cost);
        let settled = &seen[1000..];
        let mean = settled.iter().map(|&s| cost(s)).sum::<f32>() / settled.len() as f32;
        assert!(mean <= BUDGET, "mean render {mean} over budget {BUDGET}");
        let lowest = settled.iter().map(|s| s.scale).fold(1.0, f32::min);
        assert!(lowest >= 0.35, "sank to {lowest}");
        assert!(changes(settled) <= 4, "oscillates: {} changes in {} frames", changes(settled), settled.len());
    }

    #[test]
    fn noisy_render_times_do_not_make_it_oscillate() {
        // Render times jitter by up to ±15 % around a cost that fits at 0.5
        // (scales) or around rung 4 (the ladder).
        let on_scales: fn(Step) -> f32 = |s| 3.2 * s.scale * s.scale;
        let on_ladder: fn(Step) -> f32 = |s| 1.5 * RUNG_COST[s.rung as usize] * s.scale * s.scale;
        for (mut g, base, floor) in [(scales(), on_scales, 0.45), (Governor::auto(RATE), on_ladder, 1.0)] {
            let mut jitter = uniform(12345);
            let seen = steer(&mut g, 6000, |s| BUDGET * base(s) * (1.0 + 0.3 * (jitter() - 0.5)));
            let settled = &seen[1000..];
            assert!(changes(settled) <= 4, "{} changes in {} frames", changes(settled), settled.len());
            let low = settled.iter().map(|s| s.scale).fold(1.0, f32::min);
            assert!(low >= floor, "noise pushed the scale down to {low}");
        }
    }

    #[test]
    fn auto_scale_follows_the_load_both_ways() {
        let mut g = scales();
        steer(&mut g, 200, |s| 4.0 * BUDGET * s.scale * s.scale);
        let low = g.scale();
        assert!(low <= 0.5, "heavy load, scale {low}");
        steer(&mut g, 3000, |s| 0.2 * BUDGET * s.scale * s.scale);
        assert_eq!(g.scale(), 1.0, "light load goes back to full resolution");
        // Hopeless load: the floor, never below.
        steer(&mut g, 200, |_| 10.0 * BUDGET);
        assert_eq!(g.scale(), MIN_LEVEL as f32 / LEVELS as f32);
        // From the floor, a load with a large fixed part: it climbs to what fits.
        let cost = |s: Step| BUDGET * (0.55 + 1.9 * s.scale * s.scale);
        steer(&mut g, 3000, cost);
        assert!(g.scale() >= 0.35 && cost(g.step()) <= BUDGET, "stuck at {}", g.scale());
    }

    #[test]
    fn a_lighter_load_is_followed_within_a_second() {
        // A heavy shot, then a light one: full resolution again within 60
        // frames (a second at 60 Hz), not a level every few frames.
        let mut g = scales();
        steer(&mut g, 300, |s| BUDGET * (0.2 + 4.0 * s.scale * s.scale));
        assert!(g.scale() <= 0.5, "heavy load, scale {}", g.scale());
        let seen = steer(&mut g, 60, |s| BUDGET * (0.1 + 0.5 * s.scale * s.scale));
        assert_eq!(seen.last().map(|s| s.scale), Some(1.0), "climbed only to {:?}", seen.last());
        assert!(changes(&seen) <= 3, "{} steps: {seen:?}", changes(&seen));
        // The ladder too: from the floor back to rung 0 at full resolution.
        let mut g = Governor::auto(RATE);
        steer(&mut g, 300, |s| BUDGET * 6.0 * RUNG_COST[s.rung as usize] * (0.3 + 0.7 * s.scale * s.scale));
        assert!(g.scale() < 1.0, "heavy load, {:?}", g.step());
        let seen = steer(&mut g, 60, |s| BUDGET * 0.5 * RUNG_COST[s.rung as usize] * s.scale * s.scale);
        assert_eq!(seen.last(), Some(&Step { rung: 0, scale: 1.0 }), "{seen:?}");
        assert!(changes(&seen) <= 3, "{} steps: {seen:?}", changes(&seen));
    }

    /// A modelled machine: the ladder's rungs cost `rungs[r]` of rung 0 and
    /// a scale `s` costs `fixed + (1 - fixed) s²` of full resolution.
    fn machine(load: f32, rungs: [f32; LADDER.len()], fixed: f32) -> impl Fn(Step) -> f32 {
        move |s: Step| load * BUDGET * rungs[s.rung as usize] * (fixed + (1.0 - fixed) * s.scale * s.scale)
    }

    #[test]
    fn the_ladder_is_walked_at_full_resolution_before_the_scale_drops() {
        // Rung 0 needs 1.6 budgets: a rung at full resolution fits (rung 4
        // is about 0.91), no scale below 1 is needed.
        let cost = machine(1.6, RUNG_COST, 0.5);
        let mut g = Governor::auto(RATE);
        let seen = steer(&mut g, 2000, &cost);
        let settled = &seen[500..];
        assert_eq!(changes(settled), 0, "{:?}", &settled[..20]);
        let s = settled[0];
        assert_eq!(s.scale, 1.0, "lowered the resolution at {s:?}");
        assert!(cost(s) <= BUDGET && s.rung > 0, "{s:?} costs {}", cost(s));
        // Eight budgets: every rung is too slow, so the scale drops, at SCALED_RUNG.
        let cost = machine(8.0, RUNG_COST, 0.3);
        let s = *steer(&mut g, 2000, &cost).last().unwrap();
        assert!(s.scale < 1.0 && s.rung == SCALED_RUNG && cost(s) <= BUDGET, "{s:?} costs {}", cost(s));
    }

    #[test]
    fn steady_loads_settle_on_one_step_that_fits_whatever_the_true_costs() {
        // Seeded machines whose rungs cost 0.7 to 1.4 times the measured
        // curve (not even in order) and whose scales have a fixed share of 0.2
        // to 0.8, under loads from a tenth of the budget to fifty budgets.
        let mut random = uniform(2026);
        for case in 0..400 {
            let mut rungs = RUNG_COST;
            for r in &mut rungs[1..] {
                *r *= 0.7 + 0.7 * random();
            }
            let fixed = 0.2 + 0.6 * random();
            let load = libm::powf(10.0, -1.0 + 2.7 * random());
            let cost = machine(load, rungs, fixed);
            let mut g = Governor::auto(RATE);
            let seen = steer(&mut g, 3000, &cost);
            let settled = &seen[2000..];
            let s = settled[0];
            let i = index(Steps::Ladder, s).expect("a step of the list");
            assert_eq!(changes(settled), 0, "case {case}: load {load}, fixed {fixed}, rungs {rungs:?}: {:?}", &settled[..30]);
            assert!(cost(s) <= BUDGET || i == Steps::Ladder.count() - 1, "case {case}: settled over budget at {s:?}: {}", cost(s) / BUDGET);
            // Not needlessly low: no step before it costs less than 0.6 of
            // the budget and no less than it. (A step before it that truly
            // costs less is out of the order the costs are learnt in, one
            // curve falling along the list, and is not seen to have room:
            // docs/performance.md, "A rung at square 16".)
            let roomy = (0..i).find(|&j| cost(Steps::Ladder.at(j)) <= 0.6 * BUDGET && cost(Steps::Ladder.at(j)) >= cost(s));
            assert_eq!(roomy, None, "case {case}: load {load}: settled at {s:?} though step {roomy:?} has room");
        }
    }

    #[test]
    fn every_step_taken_is_in_the_list() {
        // Loads that jump at random by four orders of magnitude.
        for (steps, seed) in [(Steps::Ladder, 7), (Steps::Scales, 8)] {
            let mut random = uniform(seed);
            let mut g = Governor::walking(steps, RATE);
            let mut load = 1.0;
            let seen = steer(&mut g, 20_000, |s| {
                if random() < 0.01 {
                    load = libm::powf(10.0, -2.0 + 4.0 * random());
                }
                load * BUDGET * RUNG_COST[s.rung as usize] * s.scale
            });
            for s in &seen {
                assert!(index(steps, *s).is_some(), "{s:?} is not a step of {steps:?}");
            }
            // Both ends are reached.
            assert!(seen.contains(&steps.at(0)) && seen.contains(&steps.at(steps.count() - 1)));
        }
    }

    #[test]
    fn fixed_scale_never_moves() {
        let mut g = Governor::fixed(0.7);
        let seen = steer(&mut g, 100, |_| 10.0 * BUDGET);
        assert!(seen.iter().all(|&s| s == Step { rung: 0, scale: 0.7 }));
        let mut g = Governor::fixed(1.0);
        assert!(steer(&mut g, 100, |_| 10.0 * BUDGET).iter().all(|&s| s.scale == 1.0));
    }

    #[test]
    fn internal_size_is_never_zero_nor_larger_than_the_window() {
        assert_eq!(internal_size(1280, 720, 1.0), (1280, 720));
        assert_eq!(internal_size(1280, 720, 0.25), (320, 180));
        assert_eq!(internal_size(1, 1, 0.25), (1, 1));
        assert_eq!(internal_size(3, 1000, 0.1), (1, 100));
    }
}
