//! The frame rate in the title and the summary on exit (`raytro --fps`).

use raytro_engine::governor::Step;
use std::time::{Duration, Instant};

/// Frames counted since the start and in the current second.
pub struct Meter {
    enabled: bool,
    began: Instant,
    frames: u64,
    render: Duration,
    scale_sum: f64,
    rung_sum: f64,
    /// The current second: its start, frames and render time.
    lap: Instant,
    lap_frames: u32,
    lap_render: Duration,
}

impl Meter {
    pub fn new(enabled: bool, now: Instant) -> Meter {
        Meter { enabled, began: now, frames: 0, render: Duration::ZERO, scale_sum: 0.0, rung_sum: 0.0, lap: now, lap_frames: 0, lap_render: Duration::ZERO }
    }

    /// Counts a frame; about once a second, the new window title.
    pub fn frame(&mut self, now: Instant, render: Duration, step: Step) -> Option<String> {
        if !self.enabled {
            return None;
        }
        self.frames += 1;
        self.render += render;
        self.scale_sum += step.scale as f64;
        self.rung_sum += step.rung as f64;
        self.lap_frames += 1;
        self.lap_render += render;
        let lap = now.saturating_duration_since(self.lap).as_secs_f32();
        if lap < 1.0 {
            return None;
        }
        let title = format!(
            "raytro: {:.1} fps, render {:.1} ms, rung {}, scale {:.2}",
            self.lap_frames as f32 / lap,
            self.lap_render.as_secs_f32() * 1e3 / self.lap_frames as f32,
            step.rung,
            step.scale
        );
        (self.lap, self.lap_frames, self.lap_render) = (now, 0, Duration::ZERO);
        Some(title)
    }

    pub fn summary(&self, now: Instant) -> String {
        let seconds = now.saturating_duration_since(self.began).as_secs_f64();
        let per_frame = |v: f64| if self.frames == 0 { 0.0 } else { v / self.frames as f64 };
        format!(
            "{} frames in {:.1} s: {:.1} fps, mean render {:.1} ms, mean rung {:.1}, mean scale {:.2}",
            self.frames,
            seconds,
            if seconds > 0.0 { self.frames as f64 / seconds } else { 0.0 },
            per_frame(self.render.as_secs_f64() * 1e3),
            per_frame(self.rung_sum),
            per_frame(self.scale_sum)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_reports_means() {
        let t0 = Instant::now();
        let mut m = Meter::new(true, t0);
        m.frame(t0, Duration::from_millis(10), Step { rung: 9, scale: 0.5 });
        m.frame(t0, Duration::from_millis(30), Step { rung: 4, scale: 1.0 });
        let line = m.summary(t0 + Duration::from_secs(2));
        assert_eq!(line, "2 frames in 2.0 s: 1.0 fps, mean render 20.0 ms, mean rung 6.5, mean scale 0.75");
    }
}
