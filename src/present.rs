//! The engine's frame step ([`raytro_engine::present`]) with this crate's
//! threads and clock: [`Cores`] renders bands and up-scales rows on the
//! rayon pool, [`now_ns`] is the monotonic clock the player and
//! `bench --shown` pace and time frames with.

use crate::render;
use raytro_engine::frame::Frame;
use raytro_engine::present::Workers;
use raytro_engine::subdivision::Settings;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The rayon pool, as the frame step's workers.
pub struct Cores;

impl<'a> Workers<'a> for Cores {
    fn render(&mut self, frame: &Frame<'a>, settings: &Settings, out: &mut [u32]) {
        render::render(frame, settings, out);
    }
    fn upscale(&mut self, src: &[u32], sw: u32, sh: u32, dst: &mut [u32], dw: u32, dh: u32) {
        render::upscale(src, sw, sh, dst, dw, dh);
    }
}

/// The clock's origin: the first time it is read.
fn epoch() -> Instant {
    static EPOCH: OnceLock<Instant> = OnceLock::new();
    *EPOCH.get_or_init(Instant::now)
}

/// Nanoseconds on the monotonic clock since it was first read.
pub fn now_ns() -> u64 {
    epoch().elapsed().as_nanos() as u64
}

/// The instant `ns` on the clock of [`now_ns`].
pub fn instant(ns: u64) -> Instant {
    epoch() + Duration::from_nanos(ns)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::shown::replay_frame;
    use crate::{audio, intro, player};
    use raytro_engine::governor::{Governor, Step};
    use raytro_engine::present::Presenter;
    use std::cell::Cell;

    thread_local! {
        /// A fake clock, nanoseconds, moved only by the test.
        static NOW: Cell<u64> = const { Cell::new(0) };
    }

    fn fake_now() -> u64 {
        NOW.with(Cell::get)
    }

    fn advance(ns: u64) {
        NOW.with(|c| c.set(c.get() + ns));
    }

    /// Workers whose work takes a known time on the fake clock: 20 µs a
    /// traced pixel, 0.5 µs an up-scaled one.
    struct Timed;

    impl<'a> Workers<'a> for Timed {
        fn render(&mut self, frame: &Frame<'a>, _: &Settings, _: &mut [u32]) {
            advance(20_000 * (frame.width() * frame.height()) as u64);
        }
        fn upscale(&mut self, _: &[u32], _: u32, _: u32, dst: &mut [u32], _: u32, _: u32) {
            advance(500 * dst.len() as u64);
        }
    }

    /// The steps and the frame times the governor got over 60 frames, shown
    /// by `bench --shown`'s replay or by the player's frame step.
    fn replayed(by_bench: bool) -> Vec<(Step, u64)> {
        let (timeline, song) = (intro::builtin(), audio::builtin());
        let settings = Settings::default();
        NOW.with(|c| c.set(0));
        let mut presenter = Presenter::new(Governor::auto(60.0), 60.0, fake_now);
        let (size, mut window, mut inner) = ((64, 36), vec![0; 64 * 36], vec![0; 64 * 36]);
        let mut seen = Vec::new();
        for i in 0..60 {
            let moment = intro::moment(&timeline, &song, 20.0 + i as f32 / 60.0);
            // Time outside the frame step (events, the moment): not the frame's work.
            advance(3_000_000);
            let shown = if by_bench {
                replay_frame(&mut presenter, &moment, size, &settings, &mut window, &mut inner, &mut Timed)
            } else {
                presenter.pace();
                let plan = presenter.plan(size.0, size.1);
                player::show(&mut presenter, plan, &moment, &settings, &mut window, &mut inner, &mut Timed)
            };
            seen.push((shown.plan.step, shown.work_ns()));
        }
        seen
    }

    #[test]
    fn the_bench_and_the_player_time_the_same_interval() {
        let (bench, player) = (replayed(true), replayed(false));
        assert_eq!(bench, player, "the governor sees the same times and takes the same steps");
        for (step, ns) in &bench {
            let (w, h) = raytro_engine::governor::internal_size(64, 36, step.scale);
            let upscale = if (w, h) == (64, 36) { 0 } else { 500 * 64 * 36 };
            assert_eq!(*ns, 20_000 * (w * h) as u64 + upscale, "{step:?}: the render and the up-scale, nothing else");
        }
        assert!(bench.iter().any(|(s, _)| s.scale < 1.0), "46 ms frames at 60 Hz: the governor lowers the scale");
    }
}
