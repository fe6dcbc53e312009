//! Dynamic resolution: the governor that picks each frame's internal scale
//! from the measured render times of the frames before it, shared by the
//! player and the 64 KiB build so both keep the same frame rate the same way.
//! Only the choice of settings depends on the past; a frame itself stays a
//! pure function of its time and those settings.

/// Steps of the automatic scale: a twentieth of the window's side.
pub const LEVELS: u32 = 20;
/// Lowest automatic scale, in levels: a quarter of the side.
pub const MIN_LEVEL: u32 = 5;
/// Share of the frame period allowed for rendering; the rest is for scaling
/// and presenting.
pub const RENDER_SHARE: f32 = 0.75;
/// A step up is taken when the next level is predicted to need at most this
/// share of the budget; the gap to the budget is the hysteresis.
const RAISE_FIT: f32 = 0.9;
/// A step down aims at this share of the budget.
const LOWER_FIT: f32 = 0.85;
/// Renders measured at a level before it is lowered, unless far over budget.
const LOWER_AFTER: u32 = 3;
/// Renders measured at a level before it is raised.
const RAISE_AFTER: u32 = 10;
/// Largest share of a full-resolution render that the model takes as fixed.
const MAX_FIXED: f32 = 0.8;

/// Internal image size for a window of `w × h` at `scale` of its side: never
/// zero, never larger than the window.
pub fn internal_size(w: u32, h: u32, scale: f32) -> (u32, u32) {
    let side = |n: u32| (libm::roundf(n as f32 * scale) as u32).clamp(1, n.max(1));
    (side(w), side(h))
}

/// Internal resolution as a fraction of the window's side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Governor {
    Fixed(f32),
    /// `level / LEVELS`, steered by the smoothed render time.
    Auto(Auto),
}

/// Render time is modelled as `k (fixed + (1 - fixed) s²)` at scale `s`: part
/// of a frame costs the same at any size (setup, text, edges growing with the
/// side rather than the area). `k` follows the current measurement; `fixed`
/// is learnt from the times at the two levels around each change.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Auto {
    /// Render time allowed per frame, seconds.
    budget: f32,
    level: u32,
    /// Render time at this level, seconds: smoothed quickly (to go down
    /// fast), slowly (to go up and to learn from), and the sum over
    /// `samples` renders.
    smoothed: f32,
    slow: f32,
    sum: f32,
    samples: u32,
    fixed: f32,
    /// The level left last and its slowly smoothed time, until `fixed` learns
    /// from it.
    left: Option<(u32, f32)>,
}

impl Auto {
    fn model(&self, level: u32) -> f32 {
        let s = level as f32 / LEVELS as f32;
        self.fixed + (1.0 - self.fixed) * s * s
    }

    /// Render time expected at `level` from `time` measured at this one.
    fn predict(&self, time: f32, level: u32) -> f32 {
        time * self.model(level) / self.model(self.level)
    }

    /// Learns `fixed` from times `c0` at level `l0` and `c1` at `l1`.
    fn learn(&mut self, (l0, c0): (u32, f32), (l1, c1): (u32, f32)) {
        let square = |l: u32| {
            let s = l as f32 / LEVELS as f32;
            s * s
        };
        let (a, b) = (square(l0), square(l1));
        // c0 / c1 = (f + (1 - f) a) / (f + (1 - f) b), solved for f.
        let r = c0 / c1;
        let den = 1.0 - a - r + r * b;
        if c1 > 0.0 && libm::fabsf(den) > 1e-6 {
            let f = ((r * b - a) / den).clamp(0.0, MAX_FIXED);
            self.fixed += 0.25 * (f - self.fixed);
        }
    }

    fn observe(mut self, seconds: f32) -> Auto {
        let first = self.samples == 0;
        self.smoothed = if first { seconds } else { self.smoothed + 0.25 * (seconds - self.smoothed) };
        self.slow = if first { seconds } else { self.slow + 0.1 * (seconds - self.slow) };
        self.sum += seconds;
        self.samples += 1;
        if self.samples == RAISE_AFTER
            && let Some(left) = self.left.take()
        {
            self.learn(left, (self.level, self.sum / self.samples as f32));
        }
        let budget = self.budget;
        let next = if self.smoothed > budget && self.level > MIN_LEVEL && (self.samples >= LOWER_AFTER || self.smoothed > 2.0 * budget) {
            (MIN_LEVEL..self.level).rev().find(|&l| self.predict(self.smoothed, l) <= LOWER_FIT * budget).unwrap_or(MIN_LEVEL)
        } else if let Some(up) = (self.samples >= RAISE_AFTER)
            .then(|| (self.level + 1..=LEVELS).rev().find(|&l| self.predict(self.slow, l) <= RAISE_FIT * budget))
            .flatten()
        {
            // Up on the slow average (a lucky run of fast frames is no
            // reason), straight to the highest level predicted to fit.
            up
        } else {
            return self;
        };
        Auto { level: next, left: Some((self.level, self.slow)), ..Auto::at(budget, LEVELS, self.fixed) }
    }

    /// A fresh start at `level`.
    fn at(budget: f32, level: u32, fixed: f32) -> Auto {
        Auto { budget, level, smoothed: 0.0, slow: 0.0, sum: 0.0, samples: 0, fixed, left: None }
    }
}

impl Governor {
    /// The automatic scale for a display refreshed `rate` times a second.
    pub fn auto(rate: f32) -> Governor {
        Governor::Auto(Auto::at(RENDER_SHARE / rate, LEVELS, 0.0))
    }

    /// A scale that never moves, clamped to 0..=1.
    pub fn fixed(scale: f32) -> Governor {
        Governor::Fixed(scale.clamp(0.0, 1.0))
    }

    /// The scale of the next frame, a fraction of the window's side.
    pub fn scale(&self) -> f32 {
        match self {
            Governor::Fixed(s) => *s,
            Governor::Auto(a) => a.level as f32 / LEVELS as f32,
        }
    }

    /// Takes the render time of a frame at the current scale, in seconds.
    pub fn observe(&mut self, seconds: f32) {
        if let Governor::Auto(a) = self {
            *a = a.observe(seconds);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RATE: f32 = 60.0;
    const BUDGET: f32 = RENDER_SHARE / RATE;

    /// Feeds `frames` renders whose time follows `cost(scale)`; the scales seen.
    fn steer(governor: &mut Governor, frames: usize, mut cost: impl FnMut(f32) -> f32) -> Vec<f32> {
        (0..frames)
            .map(|_| {
                let s = governor.scale();
                governor.observe(cost(s));
                s
            })
            .collect()
    }

    /// Number of scale changes in `seen`.
    fn changes(seen: &[f32]) -> usize {
        seen.windows(2).filter(|w| w[0] != w[1]).count()
    }

    #[test]
    fn auto_scale_settles_within_budget_and_stays() {
        // Time in proportion to the pixels, full resolution three budgets:
        // about half the side fits.
        let cost = |s: f32| 3.0 * BUDGET * s * s;
        let mut g = Governor::auto(RATE);
        let seen = steer(&mut g, 3000, cost);
        let settled = &seen[1000..];
        assert_eq!(changes(settled), 0, "the scale keeps moving: {:?}", &settled[..20]);
        let s = settled[0];
        assert!(cost(s) <= BUDGET, "settled at {s}, over budget: {} > {BUDGET}", cost(s));
        assert!(cost(s + 1.0 / LEVELS as f32) > RAISE_FIT * BUDGET, "settled at {s}, needlessly low");
    }

    #[test]
    fn the_budget_follows_the_refresh_rate() {
        // The same load on a 30 Hz display has twice the time: a higher scale.
        let cost = |s: f32| 3.0 * BUDGET * s * s;
        let (mut at60, mut at30) = (Governor::auto(60.0), Governor::auto(30.0));
        steer(&mut at60, 2000, cost);
        steer(&mut at30, 2000, cost);
        assert!(at30.scale() > at60.scale() + 0.15, "30 Hz {} vs 60 Hz {}", at30.scale(), at60.scale());
        assert!(cost(at30.scale()) <= 2.0 * BUDGET);
    }

    #[test]
    fn fixed_costs_do_not_drive_the_scale_to_the_floor() {
        // Half the budget is spent whatever the size: the side that fits is
        // about 0.45, well above the floor that a pure pixel model would pick.
        let cost = |s: f32| BUDGET * (0.55 + 1.9 * s * s);
        let mut g = Governor::auto(RATE);
        let seen = steer(&mut g, 3000, cost);
        let settled = &seen[1000..];
        let mean = settled.iter().map(|&s| cost(s)).sum::<f32>() / settled.len() as f32;
        assert!(mean <= BUDGET, "mean render {mean} over budget {BUDGET}");
        let lowest = settled.iter().copied().fold(1.0, f32::min);
        assert!(lowest >= 0.35, "sank to {lowest}");
        assert!(changes(settled) <= 4, "oscillates: {} changes in {} frames", changes(settled), settled.len());
    }

    #[test]
    fn noisy_render_times_do_not_make_it_oscillate() {
        // Render times jitter by up to ±15 % around a cost that fits at 0.5.
        let mut seed = 12345u32;
        let mut jitter = move || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            1.0 + 0.3 * ((seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5)
        };
        let mut g = Governor::auto(RATE);
        let seen = steer(&mut g, 6000, |s| 3.2 * BUDGET * s * s * jitter());
        let settled = &seen[1000..];
        assert!(changes(settled) <= 4, "{} changes in {} frames", changes(settled), settled.len());
        let low = settled.iter().copied().fold(1.0, f32::min);
        assert!(low >= 0.45, "noise pushed the scale down to {low}");
    }

    #[test]
    fn auto_scale_follows_the_load_both_ways() {
        let mut g = Governor::auto(RATE);
        steer(&mut g, 200, |s| 4.0 * BUDGET * s * s);
        let low = g.scale();
        assert!(low <= 0.5, "heavy load, scale {low}");
        steer(&mut g, 3000, |s| 0.2 * BUDGET * s * s);
        assert_eq!(g.scale(), 1.0, "light load goes back to full resolution");
        // Hopeless load: the floor, never below.
        steer(&mut g, 200, |_| 10.0 * BUDGET);
        assert_eq!(g.scale(), MIN_LEVEL as f32 / LEVELS as f32);
        // From the floor, a load with a large fixed part: it climbs to what fits.
        let cost = |s: f32| BUDGET * (0.55 + 1.9 * s * s);
        steer(&mut g, 3000, cost);
        assert!(g.scale() >= 0.35 && cost(g.scale()) <= BUDGET, "stuck at {}", g.scale());
    }

    #[test]
    fn a_lighter_load_is_followed_within_a_second() {
        // A heavy shot, then a light one: full resolution again within 60
        // frames (a second at 60 Hz), not a level every few frames.
        let mut g = Governor::auto(RATE);
        steer(&mut g, 300, |s| BUDGET * (0.2 + 4.0 * s * s));
        assert!(g.scale() <= 0.5, "heavy load, scale {}", g.scale());
        let seen = steer(&mut g, 60, |s| BUDGET * (0.1 + 0.5 * s * s));
        assert_eq!(seen.last(), Some(&1.0), "climbed only to {:?}", seen.last());
        assert!(changes(&seen) <= 3, "{} steps: {seen:?}", changes(&seen));
    }

    #[test]
    fn fixed_scale_never_moves() {
        let mut g = Governor::fixed(0.7);
        let seen = steer(&mut g, 100, |_| 10.0 * BUDGET);
        assert!(seen.iter().all(|&s| s == 0.7));
        let mut g = Governor::fixed(1.0);
        assert!(steer(&mut g, 100, |_| 10.0 * BUDGET).iter().all(|&s| s == 1.0));
    }

    #[test]
    fn internal_size_is_never_zero_nor_larger_than_the_window() {
        assert_eq!(internal_size(1280, 720, 1.0), (1280, 720));
        assert_eq!(internal_size(1280, 720, 0.25), (320, 180));
        assert_eq!(internal_size(1, 1, 0.25), (1, 1));
        assert_eq!(internal_size(3, 1000, 0.1), (1, 100));
    }
}
