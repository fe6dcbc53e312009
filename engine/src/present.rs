//! One frame step of a presenter: the player, `raytro bench --shown` and the
//! 64 KiB build all show a frame through [`Presenter`]. It asks the
//! governor for the frame's rung and scale, renders the moment into the
//! canvas at full resolution or small and up-scaled, gives the governor the
//! time of exactly that work (preparing the frame, rendering, up-scaling),
//! and paces frames on a fixed grid. The threads that render bands and the
//! clock are the caller's ([`Workers`], a `fn() -> u64` of nanoseconds), so
//! the engine stays free of both.

use crate::frame::Frame;
use crate::governor::{internal_size, Governor, Step};
use crate::subdivision::Settings;
use crate::timeline::Moment;

/// The caller's way to run a frame's bands and an up-scale's rows on its
/// threads. `'a` is the lifetime of the texts frames borrow.
pub trait Workers<'a> {
    /// Renders `frame` into `out` (its `width × height` pixels, row-major).
    fn render(&mut self, frame: &Frame<'a>, settings: &Settings, out: &mut [u32]);
    /// Up-scales `src` (`sw × sh`) to fill `dst` (`dw × dh`).
    fn upscale(&mut self, src: &[u32], sw: u32, sh: u32, dst: &mut [u32], dw: u32, dh: u32);
}

/// How the next frame is made: the governor's step and the internal size
/// it gives for the canvas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    pub step: Step,
    /// The canvas's size.
    pub size: (u32, u32),
    /// The size the frame is rendered at.
    pub internal: (u32, u32),
}

impl Plan {
    /// Whether the frame is rendered at the canvas's size, straight into it.
    pub fn full(&self) -> bool {
        self.internal == self.size
    }

    /// Pixels of the internal image.
    pub fn internal_len(&self) -> usize {
        self.internal.0 as usize * self.internal.1 as usize
    }
}

/// What one shown frame took, in nanoseconds of the presenter's clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shown {
    pub plan: Plan,
    /// Preparing and rendering the frame.
    pub render_ns: u64,
    /// Up-scaling it (0 at full resolution).
    pub upscale_ns: u64,
}

impl Shown {
    /// The time the governor was given: the whole frame's work.
    pub fn work_ns(&self) -> u64 {
        self.render_ns + self.upscale_ns
    }
}

/// The governor, the frame grid and the clock of one presenter.
pub struct Presenter {
    pub governor: Governor,
    /// The frame period, nanoseconds.
    period: u64,
    /// When the next frame is due.
    due: u64,
    clock: fn() -> u64,
}

impl Presenter {
    /// A presenter steered by `governor`, showing at most `rate` frames a
    /// second, on `clock` (nanoseconds from any origin); the first frame is
    /// due now.
    pub fn new(governor: Governor, rate: f32, clock: fn() -> u64) -> Presenter {
        let period = (1e9 / rate as f64) as u64;
        Presenter { governor, period, due: clock(), clock }
    }

    /// The clock's time now, nanoseconds.
    pub fn now(&self) -> u64 {
        (self.clock)()
    }

    /// When the next frame is due, on the clock.
    pub fn due(&self) -> u64 {
        self.due
    }

    /// The governor's step for the next frame on a `width × height` canvas.
    pub fn plan(&self, width: u32, height: u32) -> Plan {
        let step = self.governor.step();
        Plan { step, size: (width, height), internal: internal_size(width, height, step.scale) }
    }

    /// A frame begins now: the next one is due a period later on the grid.
    /// Returns when that is, on the clock.
    pub fn pace(&mut self) -> u64 {
        self.due = next_due(self.due, self.now(), self.period);
        self.due
    }

    /// Renders `moment` as `plan` says into `canvas` (`plan.size`), through
    /// `inner` (at least [`Plan::internal_len`] pixels) when below full
    /// resolution, with `base`'s square, rule and instruction set, and gives
    /// the governor the time it took.
    pub fn show<'a, W: Workers<'a>>(&mut self, plan: Plan, moment: &Moment<'a>, base: &Settings, canvas: &mut [u32], inner: &mut [u32], workers: &mut W) -> Shown {
        let ((w, h), (iw, ih)) = (plan.size, plan.internal);
        debug_assert!(canvas.len() == w as usize * h as usize && inner.len() >= plan.internal_len());
        let settings = plan.step.settings(base);
        let began = self.now();
        let frame = Frame::new(&moment.scene, &moment.texts, iw, ih);
        let inner = &mut inner[..plan.internal_len()];
        workers.render(&frame, &settings, if plan.full() { &mut *canvas } else { &mut *inner });
        let rendered = self.now();
        if !plan.full() {
            workers.upscale(inner, iw, ih, canvas, w, h);
        }
        let done = self.now();
        let shown = Shown { plan, render_ns: rendered - began, upscale_ns: done - rendered };
        self.governor.observe((shown.work_ns() as f64 * 1e-9) as f32);
        shown
    }
}

/// When the frame after one due at `due` and started at `now` is due: a
/// period later on the same grid, so that waking up late does not lengthen
/// the next period too (at 60 Hz half a millisecond late each time is
/// 58 fps); a period from now after a frame that fell a whole period
/// behind, or one drawn early (a redraw the window system asked for).
pub fn next_due(due: u64, now: u64, period: u64) -> u64 {
    let behind = now.saturating_sub(due);
    if behind < period { due.min(now) + period } else { now + period }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timeline::Timeline;
    use core::cell::Cell;

    std::thread_local! {
        /// The fake clock of this test thread, nanoseconds.
        static NOW: Cell<u64> = const { Cell::new(0) };
    }

    fn fake_now() -> u64 {
        NOW.with(Cell::get)
    }

    fn advance(ns: u64) {
        NOW.with(|c| c.set(c.get() + ns));
    }

    /// Workers that take a known time on the fake clock and write a mark.
    struct Timed {
        render_ns: u64,
        upscale_ns: u64,
    }

    impl<'a> Workers<'a> for Timed {
        fn render(&mut self, frame: &Frame<'a>, _: &Settings, out: &mut [u32]) {
            assert_eq!(out.len(), (frame.width() * frame.height()) as usize);
            out.fill(1);
            advance(self.render_ns);
        }
        fn upscale(&mut self, src: &[u32], sw: u32, sh: u32, dst: &mut [u32], dw: u32, dh: u32) {
            assert!(src.len() == (sw * sh) as usize && dst.len() == (dw * dh) as usize && (sw, sh) != (dw, dh));
            dst.fill(2);
            advance(self.upscale_ns);
        }
    }

    #[test]
    fn the_governor_is_given_the_render_and_the_upscale_and_nothing_else() {
        let timeline = Timeline::parse("shot \"One\" 0 1\n").unwrap();
        let moment = timeline.eval(0.5);
        let mut p = Presenter::new(Governor::fixed(0.5), 60.0, fake_now);
        let mut workers = Timed { render_ns: 3_000_000, upscale_ns: 1_000_000 };
        let (mut canvas, mut inner) = (vec![0; 64 * 36], vec![0; 64 * 36]);
        advance(5_000_000); // time before the step is not the frame's
        let plan = p.plan(64, 36);
        assert_eq!((plan.internal, plan.full()), ((32, 18), false));
        let shown = p.show(plan, &moment, &Settings::default(), &mut canvas, &mut inner, &mut workers);
        assert_eq!((shown.render_ns, shown.upscale_ns, shown.work_ns()), (3_000_000, 1_000_000, 4_000_000));
        assert!(canvas.iter().all(|&c| c == 2), "the canvas holds the up-scaled frame");

        let mut full = Presenter::new(Governor::fixed(1.0), 60.0, fake_now);
        let plan = full.plan(64, 36);
        let shown = full.show(plan, &moment, &Settings::default(), &mut canvas, &mut inner, &mut workers);
        assert_eq!((plan.full(), shown.work_ns()), (true, 3_000_000));
        assert!(canvas.iter().all(|&c| c == 1), "at full resolution the frame goes straight to the canvas");
    }

    #[test]
    fn an_auto_governor_lowers_its_step_from_the_times_it_is_given() {
        let timeline = Timeline::parse("shot \"One\" 0 1\n").unwrap();
        let moment = timeline.eval(0.5);
        let mut p = Presenter::new(Governor::auto(60.0), 60.0, fake_now);
        // Four periods a frame: far over budget.
        let mut workers = Timed { render_ns: 66_000_000, upscale_ns: 0 };
        let (mut canvas, mut inner) = (vec![0; 64 * 36], vec![0; 64 * 36]);
        let first = p.plan(64, 36).step;
        let plan = p.plan(64, 36);
        p.show(plan, &moment, &Settings::default(), &mut canvas, &mut inner, &mut workers);
        assert_ne!(p.plan(64, 36).step, first, "a frame over twice the budget lowers the step at once");
    }

    #[test]
    fn frames_stay_on_their_grid_when_woken_late() {
        let period = 16_667_000;
        let due = 1_000_000_000;
        let late = |us: u64| next_due(due, due + us * 1000, period);
        assert_eq!(late(0), due + period);
        // Half a millisecond late, sixty times a second: still 60 frames a second.
        assert_eq!(late(500), due + period);
        assert_eq!(late(16_000), due + period, "a slow frame keeps the grid");
        assert_eq!(late(20_000), due + 20_000_000 + period, "a whole period behind starts over from now");
        let early = next_due(due + period, due, period);
        assert_eq!(early, due + period, "a frame drawn early is followed a period later, not two");
    }

    #[test]
    fn pace_moves_the_due_time_along_the_grid() {
        let mut p = Presenter::new(Governor::fixed(1.0), 50.0, fake_now);
        let start = p.due();
        assert_eq!(p.pace(), start + 20_000_000);
        advance(21_000_000);
        assert_eq!(p.pace(), start + 40_000_000, "one millisecond late keeps the grid");
    }
}
