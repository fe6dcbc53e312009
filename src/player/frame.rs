//! Showing a frame: the moment at `t` through the engine's frame step
//! (`raytro_engine::present`) into the window's buffer, or what the buffer
//! already holds when nothing changed (a held frame is traced once).

use super::display::one_line;
use super::view::View;
use super::Player;
use crate::intro;
use crate::present::{instant, Cores};
use crate::render;
use raytro_engine::present::{Plan, Presenter, Shown, Workers};
use raytro_engine::subdivision::Settings;
use raytro_engine::timeline::Moment;
use softbuffer::Context;
use std::num::NonZeroU32;
use std::time::{Duration, Instant};
use winit::dpi::PhysicalSize;
use winit::event_loop::ActiveEventLoop;

/// What the window's buffer or the image holds, so a held frame is traced once.
#[derive(Clone, Copy, PartialEq)]
pub struct OnShow {
    t: f32,
    /// The song's pulse at `t`: a reloaded song may change the frame.
    pulse: f32,
    width: u32,
    height: u32,
    rung: u32,
    /// Traced into the window's buffer (at full resolution), not the image.
    in_window: bool,
    /// Reload count of the timeline it was traced from.
    generation: u64,
}

/// The player's frame step: `moment` as `plan` says into the window's
/// buffer `canvas`, through `inner` below full resolution. `bench --shown`
/// replays the player with the same step.
pub fn show<'a, W: Workers<'a>>(presenter: &mut Presenter, plan: Plan, moment: &Moment<'a>, settings: &Settings, canvas: &mut [u32], inner: &mut [u32], workers: &mut W) -> Shown {
    presenter.show(plan, moment, settings, canvas, inner, workers)
}

impl Player<'_> {
    pub(super) fn redraw(&mut self, event_loop: &ActiveEventLoop) {
        let now = Instant::now();
        let Some(t) = self.tick(event_loop, now) else { return };
        if let Err(e) = self.draw(t, now) {
            self.fail(event_loop, one_line(e));
        }
    }

    /// Shows the frame at `t`, tracing it unless the image already holds it.
    fn draw(&mut self, t: f32, now: Instant) -> Result<(), String> {
        let Some(view) = &mut self.view else { return Ok(()) };
        let PhysicalSize { width: w, height: h } = view.window.inner_size();
        let (Some(nw), Some(nh)) = (NonZeroU32::new(w), NonZeroU32::new(h)) else {
            return Ok(()); // minimised: nothing to show
        };
        if view.size != (w, h) {
            view.surface.resize(nw, nh).map_err(|e| format!("cannot size the window's buffer to {w}x{h}: {e}"))?;
            view.size = (w, h);
            self.image.resize(w as usize * h as usize, 0);
        }
        self.next_frame = instant(self.presenter.pace());
        // At full resolution the frame is traced straight into the window's
        // buffer, as in the 64 KiB build: a copy of a 1920x1080 frame costs
        // about 2 ms, an eighth of a 60 Hz period.
        let plan = self.presenter.plan(w, h);
        let song = self.sound.song();
        let (iw, ih) = plan.internal;
        let wanted = OnShow { t, pulse: song.pulse(t), width: iw, height: ih, rung: plan.step.rung, in_window: plan.full(), generation: self.generation };
        let mut buffer = view.surface.buffer_mut().map_err(|e| format!("cannot draw into the window: {e}"))?;
        // A held frame is traced once, while the buffer (or the image) keeps it.
        let kept = self.shown == Some(wanted) && (!plan.full() || buffer.age() == 1);
        if !kept {
            let moment = intro::moment(self.timelines.current(), &song, t);
            let shown = show(&mut self.presenter, plan, &moment, &self.settings, &mut buffer, &mut self.image, &mut Cores);
            self.shown = Some(wanted);
            if let Some(title) = self.meter.frame(now, Duration::from_nanos(shown.render_ns), plan.step) {
                view.window.set_title(&title);
            }
        } else if !plan.full() {
            render::upscale(&self.image[..plan.internal_len()], iw, ih, &mut buffer, w, h);
        }
        view.window.pre_present_notify();
        buffer.present().map_err(|e| format!("cannot present the frame: {e}"))?;
        if view.presented() {
            // The old surface goes first, then the context it came from.
            let window = view.window.clone();
            self.view = None;
            self.context = Context::new(self.display.clone()).map_err(|e| format!("cannot use the display: {e}"))?;
            self.view = Some(View::new(&self.context, window)?);
        }
        Ok(())
    }
}
