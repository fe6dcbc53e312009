//! The player's own clock, when no sound leads: intro time from the wall
//! clock, from `--start` at the moment the window opened.

use std::time::Instant;

/// Intro time from the wall clock: `start` at `origin`, then real time (not
/// wrapped by loops).
#[derive(Clone, Copy)]
pub struct Clock {
    pub origin: Instant,
    pub start: f32,
}

impl Clock {
    pub fn at(&self, now: Instant) -> f64 {
        self.start as f64 + now.saturating_duration_since(self.origin).as_secs_f64()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn clock_runs_in_real_time_from_start() {
        let origin = Instant::now();
        let clock = Clock { origin, start: 2.5 };
        assert_eq!(clock.at(origin), 2.5);
        assert!((clock.at(origin + Duration::from_millis(1500)) - 4.0).abs() < 1e-4);
        // An instant before the origin (never expected) does not run backwards.
        let later = Clock { origin: origin + Duration::from_secs(1), start: 2.5 };
        assert_eq!(later.at(origin), 2.5);
    }
}
