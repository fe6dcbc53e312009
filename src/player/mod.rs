//! The windowed player: a winit window whose frames the engine ray traces on
//! all cores at the moment the wall clock shows, presented with softbuffer.
//! The window code only sizes buffers, scales and presents; what a frame shows
//! is a pure function of its time and settings. Slow frames are dropped,
//! never slowed: when the window is too large for the machine, the engine's
//! governor steps down the quality ladder, then renders at a lower internal
//! resolution and scales up (the frame step, `frame`). While sound plays,
//! the picture's clock is the sound's (`audio`). The other jobs each have a
//! file: the display's failure messages (`display`), the surface (`view`),
//! keys (`keys`), the wall clock (`clock`), reloading (`reload`) and the
//! frame rate (`meter`).

mod clock;
mod display;
mod frame;
mod keys;
mod meter;
mod reload;
mod view;

use crate::audio::{self, Sound};
use crate::cli::{Play, Scale};
use crate::intro::{Source, Watched};
use crate::present::now_ns;
use clock::Clock;
use display::{headless, one_line, open_event_loop, unsupported_depth};
use frame::OnShow;
use meter::Meter;
use raytro_engine::governor::Governor;
use raytro_engine::present::Presenter;
use raytro_engine::subdivision::Settings;
use raytro_engine::timeline::Timeline;
use raytro_synth::Song;
use reload::{Timelines, POLL};
use softbuffer::Context;
use std::rc::Rc;
use std::sync::Arc;
use std::time::{Duration, Instant};
use view::{showable, View};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, OwnedDisplayHandle};
use winit::keyboard::PhysicalKey;
use winit::window::{Fullscreen, Window, WindowId};

pub use frame::show;

/// Frame rate the dynamic resolution aims for; also the most frames shown a
/// second, so a fast machine does not trace frames nobody sees.
pub const TARGET_FPS: f32 = 60.0;
/// How often a minimised window looks whether it is back.
const IDLE: Duration = Duration::from_millis(100);

/// Plays the intro and its `song` in a window until it ends or the user quits.
pub fn run(args: &Play, source: Source, timeline: Timeline, song: Arc<Song>) -> Result<(), String> {
    // A held frame is a still: no sound.
    let options = audio::Options { mute: args.mute || args.hold.is_some(), looped: args.looped, watch: args.song.as_deref(), duration: timeline.duration() };
    let timelines = match source {
        Source::Builtin => Timelines::Fixed(timeline),
        Source::File(path) => Timelines::Watched(Watched::new(path.clone())?, path),
    };
    let event_loop = open_event_loop()?;
    if let Some(message) = unsupported_depth() {
        return Err(message);
    }
    let display = event_loop.owned_display_handle();
    let context = Context::new(display.clone()).map_err(|e| headless(format!("cannot use the display: {e}")))?;
    let mut player = Player::new(args, timelines, display, context, Sound::start(song, &options));
    let ran = event_loop.run_app(&mut player);
    if let Some(failure) = player.failure.take() {
        return Err(failure);
    }
    ran.map_err(|e| one_line(format!("the window's event loop failed: {e}")))?;
    if args.fps {
        eprintln!("{}", player.meter.summary(Instant::now()));
        if let Some(n) = player.sound.underruns() {
            eprintln!("sound: {n} underrun{}", if n == 1 { "" } else { "s" });
        }
    }
    Ok(())
}

struct Player<'a> {
    args: &'a Play,
    settings: Settings,
    timelines: Timelines,
    generation: u64,
    display: OwnedDisplayHandle,
    context: Context<OwnedDisplayHandle>,
    view: Option<View>,
    clock: Clock,
    sound: Sound,
    /// The governor and the frame grid.
    presenter: Presenter,
    meter: Meter,
    /// The traced frame below full resolution, before it is scaled up; sized
    /// for the whole window so a change of scale never allocates.
    image: Vec<u32>,
    shown: Option<OnShow>,
    /// Inner size to return to when leaving fullscreen.
    windowed: PhysicalSize<u32>,
    /// Keys that were down when the window got the focus, until let go.
    held: Vec<PhysicalKey>,
    next_frame: Instant,
    next_poll: Instant,
    failure: Option<String>,
}

impl<'a> Player<'a> {
    fn new(args: &'a Play, timelines: Timelines, display: OwnedDisplayHandle, context: Context<OwnedDisplayHandle>, sound: Sound) -> Player<'a> {
        let now = Instant::now();
        // A held frame must equal `raytro render` of the same size: full resolution.
        let scale = if args.hold.is_some() { Scale::Fixed(1.0) } else { args.scale };
        let governor = match scale {
            Scale::Auto => Governor::auto(TARGET_FPS),
            Scale::Fixed(s) => Governor::fixed(s),
        };
        Player {
            args,
            settings: Settings { square: args.square, ..Settings::default() },
            timelines,
            generation: 0,
            display,
            context,
            view: None,
            clock: Clock { origin: now, start: args.start },
            sound,
            presenter: Presenter::new(governor, TARGET_FPS, now_ns),
            meter: Meter::new(args.fps, now),
            image: Vec::new(),
            shown: None,
            windowed: PhysicalSize::new(args.size.0, args.size.1),
            held: Vec::new(),
            next_frame: now,
            next_poll: now + POLL,
            failure: None,
        }
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, message: String) {
        self.failure.get_or_insert(message);
        event_loop.exit();
    }

    /// The intro time now, starting over or ending at the end (None: ended).
    fn tick(&mut self, event_loop: &ActiveEventLoop, now: Instant) -> Option<f32> {
        if let Some(t) = self.args.hold {
            return Some(t);
        }
        let t = self.sound.time(now, self.clock.at(now));
        let end = self.timelines.current().duration() as f64;
        if t < end {
            Some(t as f32)
        } else if self.args.looped && end > 0.0 {
            Some((t % end) as f32)
        } else {
            event_loop.exit();
            None
        }
    }

    /// When to wake next for a playing intro: at the next frame, soon if
    /// minimised, or now (a redraw is asked); None once it has ended.
    fn wake(&mut self, event_loop: &ActiveEventLoop, now: Instant) -> Option<Option<Instant>> {
        // No window yet (or it failed): the intro, and its sound, have not started.
        self.view.as_ref()?;
        self.tick(event_loop, now)?;
        match &self.view {
            None => None,
            Some(view) if !showable(&view.window) => Some(Some(now + IDLE)),
            Some(_) if now < self.next_frame => Some(Some(self.next_frame)),
            Some(view) => {
                view.window.request_redraw();
                Some(None)
            }
        }
    }
}

impl ApplicationHandler for Player<'_> {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.view.is_some() {
            return;
        }
        let (w, h) = self.args.size;
        let mut attributes = Window::default_attributes().with_title("raytro").with_inner_size(PhysicalSize::new(w, h));
        if self.args.fullscreen {
            attributes = attributes.with_fullscreen(Some(Fullscreen::Borderless(None)));
        }
        let window = match event_loop.create_window(attributes) {
            Ok(w) => Rc::new(w),
            Err(e) => return self.fail(event_loop, headless(format!("cannot open a window: {e}"))),
        };
        match View::new(&self.context, window) {
            Ok(view) => self.view = Some(view),
            Err(e) => return self.fail(event_loop, e),
        }
        // The intro starts when there is a window to show it.
        let now = Instant::now();
        self.clock.origin = now;
        self.meter = Meter::new(self.args.fps, now);
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested | WindowEvent::Destroyed => event_loop.exit(),
            WindowEvent::RedrawRequested => self.redraw(event_loop),
            WindowEvent::Resized(_) | WindowEvent::ScaleFactorChanged { .. } => {
                if let Some(view) = &self.view {
                    view.window.request_redraw();
                }
            }
            WindowEvent::KeyboardInput { event, is_synthetic, .. } => self.keyboard(event_loop, &event, is_synthetic),
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let now = Instant::now();
        let watched = matches!(self.timelines, Timelines::Watched(..));
        if watched && now >= self.next_poll {
            self.reload();
            self.next_poll = now + POLL;
        }
        // A held frame waits for events (resize, expose, key) and file checks.
        let mut wake = if self.args.hold.is_some() {
            None
        } else {
            match self.wake(event_loop, now) {
                Some(wake) => wake,
                None => return,
            }
        };
        if watched {
            wake = Some(wake.map_or(self.next_poll, |w| w.min(self.next_poll)));
        }
        event_loop.set_control_flow(wake.map_or(ControlFlow::Wait, ControlFlow::WaitUntil));
    }
}
