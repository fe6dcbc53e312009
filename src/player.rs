//! The windowed player: a winit window whose frames the engine ray traces on
//! all cores at the moment the wall clock shows, presented with softbuffer.
//! The window code only sizes buffers, scales and presents; what a frame shows
//! is a pure function of its time and settings. Slow frames are dropped,
//! never slowed: when the window is too large for the machine, the engine's
//! governor steps down the quality ladder, then renders at a lower internal
//! resolution and scales up. While sound plays, the picture's clock is
//! the sound's (`audio`).

use crate::audio::{self, Sound};
use crate::cli::{Play, Scale};
use crate::intro::{self, Source, Watched};
use crate::render;
use raytro_engine::frame::Frame;
use raytro_engine::governor::{internal_size, Governor, Step};
use raytro_engine::subdivision::Settings;
use raytro_engine::timeline::Timeline;
use raytro_synth::Song;
use softbuffer::{Context, Surface};
use std::fmt::Display;
use std::num::NonZeroU32;
use std::path::PathBuf;
use std::rc::Rc;
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, KeyEvent, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, OwnedDisplayHandle};
use winit::keyboard::{Key, NamedKey, PhysicalKey};
use winit::window::{Fullscreen, Window, WindowId};

/// Frame rate the dynamic resolution aims for; also the most frames shown a
/// second, so a fast machine does not trace frames nobody sees.
const TARGET_FPS: f32 = 60.0;
/// How often a `--timeline` file is checked for changes.
const POLL: Duration = Duration::from_millis(250);
/// How often a minimised window looks whether it is back.
const IDLE: Duration = Duration::from_millis(100);
/// Presents after which the surface and its context are made anew. On X11,
/// softbuffer 0.4's present leaves the sequence number of one request (8
/// bytes) with its connection, which keeps them until events are read from
/// it, and softbuffer never reads any: a looping player grew by about 14 KB
/// every 30 s. A fresh context drops them; 2048 frames is about 30 s at
/// 60 fps, and at most 16 KB.
const RENEW_AFTER: u32 = 2048;

/// Plays the intro and its `song` in a window until it ends or the user quits.
pub fn run(args: &Play, source: Source, timeline: Timeline, song: Arc<Song>) -> Result<(), String> {
    // A held frame is a still: no sound.
    let options = audio::Options { mute: args.mute || args.hold.is_some(), looped: args.looped, watch: args.song.as_deref(), duration: timeline.duration() };
    let timelines = match source {
        Source::Builtin => Timelines::Fixed(timeline),
        Source::File(path) => Timelines::Watched(Watched::new(path.clone())?, path),
    };
    let event_loop = open_event_loop()?;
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

/// The event loop, or one line saying there is no display to open it on.
fn open_event_loop() -> Result<EventLoop<()>, String> {
    let set = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
    // Windows always has its desktop.
    #[cfg(unix)]
    if !set("DISPLAY") && !set("WAYLAND_DISPLAY") {
        return Err("no display found (DISPLAY and WAYLAND_DISPLAY are unset); render frames headless with `raytro render`".into());
    }
    // Some back ends panic on a display they cannot open; the user gets the
    // line below instead of the panic's message.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let opened = std::panic::catch_unwind(EventLoop::new);
    std::panic::set_hook(hook);
    let display = ["WAYLAND_DISPLAY", "DISPLAY"].into_iter().find(|v| set(v)).map(|v| {
        format!("{v}={}", std::env::var_os(v).unwrap_or_default().to_string_lossy())
    });
    let display = display.unwrap_or_default();
    match opened {
        Ok(Ok(event_loop)) => Ok(event_loop),
        Ok(Err(e)) => Err(headless(format!("cannot open the display ({display}): {}", without_location(&e.to_string())))),
        Err(_) => Err(headless(format!("cannot open the display ({display})"))),
    }
}

/// A winit OS error without the source location it starts with.
fn without_location(message: &str) -> &str {
    message.find(".rs:").and_then(|i| message[i..].find(": ").map(|j| &message[i + j + 2..])).unwrap_or(message)
}

/// `what`, on one line, pointing to the headless renderer.
fn headless(what: impl Display) -> String {
    format!("{}; render frames headless with `raytro render`", one_line(what))
}

fn one_line(text: impl Display) -> String {
    text.to_string().split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Why the window cannot be drawn into, on one line. The usual cause is an X
/// screen whose pixels are not 24-bit true colour, the one format softbuffer
/// writes: that is said plainly, with the depth it has and the one needed.
fn surface_failure(error: &softbuffer::SoftBufferError) -> String {
    if let Some(depth) = x11_depth().filter(|&d| d != 24 && d != 32) {
        return format!("the display's colour depth is {depth} bits, which raytro cannot draw to; it needs a 24-bit (true colour) display");
    }
    let reason = match error {
        softbuffer::SoftBufferError::PlatformError(Some(message), _) => message.clone(),
        other => other.to_string(),
    };
    one_line(format!("cannot draw into the window: {reason}"))
}

/// The depth of the default screen of the X display in `DISPLAY`, asked on
/// a connection of its own; None without one.
#[cfg(all(unix, not(target_vendor = "apple")))]
fn x11_depth() -> Option<u8> {
    use x11rb::connection::Connection;
    let (connection, screen) = x11rb::connect(None).ok()?;
    connection.setup().roots.get(screen).map(|s| s.root_depth)
}

#[cfg(not(all(unix, not(target_vendor = "apple"))))]
fn x11_depth() -> Option<u8> {
    None
}

/// The timeline being played: the one given, or a file reloaded on change.
enum Timelines {
    Fixed(Timeline),
    Watched(Watched, PathBuf),
}

impl Timelines {
    fn current(&self) -> &Timeline {
        match self {
            Timelines::Fixed(t) => t,
            Timelines::Watched(w, _) => &w.timeline,
        }
    }
}

/// Intro time from the wall clock: `start` at `origin`, then real time (not
/// wrapped by loops).
#[derive(Clone, Copy)]
struct Clock {
    origin: Instant,
    start: f32,
}

impl Clock {
    fn at(&self, now: Instant) -> f64 {
        self.start as f64 + now.saturating_duration_since(self.origin).as_secs_f64()
    }
}

/// What the window's buffer or the image holds, so a held frame is traced once.
#[derive(Clone, Copy, PartialEq)]
struct Shown {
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

/// The window and the surface presenting into it.
struct View {
    window: Rc<Window>,
    surface: Surface<OwnedDisplayHandle, Rc<Window>>,
    /// The surface's size, physical pixels.
    size: (u32, u32),
    /// Frames presented since the surface was made.
    presents: u32,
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
    governor: Governor,
    meter: Meter,
    /// The traced frame below full resolution, before it is scaled up; sized
    /// for the whole window so a change of scale never allocates.
    image: Vec<u32>,
    shown: Option<Shown>,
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
            governor: match scale {
                Scale::Auto => Governor::auto(TARGET_FPS),
                Scale::Fixed(s) => Governor::fixed(s),
            },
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

    fn reload(&mut self) {
        let Timelines::Watched(watched, path) = &mut self.timelines else { return };
        match watched.poll() {
            None => {}
            Some(Ok(())) => {
                eprintln!("reloaded {}", path.display());
                self.generation += 1;
                self.sound.set_duration(watched.timeline.duration());
                if let Some(view) = &self.view {
                    view.window.request_redraw();
                }
            }
            Some(Err(line)) => eprintln!("raytro: {line}"),
        }
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) {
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
        self.next_frame = next_due(self.next_frame, now, Duration::from_secs_f32(1.0 / TARGET_FPS));
        let step = self.governor.step();
        let (iw, ih) = internal_size(w, h, step.scale);
        // At full resolution the frame is traced straight into the window's
        // buffer, as in the 64 KiB build: a copy of a 1920x1080 frame costs
        // about 2 ms, an eighth of a 60 Hz period.
        let in_window = (iw, ih) == (w, h);
        let song = self.sound.song();
        let wanted = Shown { t, pulse: song.pulse(t), width: iw, height: ih, rung: step.rung, in_window, generation: self.generation };
        let mut buffer = view.surface.buffer_mut().map_err(|e| format!("cannot draw into the window: {e}"))?;
        let inner = &mut self.image[..iw as usize * ih as usize];
        // A held frame is traced once, while the buffer (or the image) keeps it.
        let kept = self.shown == Some(wanted) && (!in_window || buffer.age() == 1);
        if !kept {
            let moment = intro::moment(self.timelines.current(), &song, t);
            let frame = Frame::new(&moment.scene, &moment.texts, iw, ih);
            let began = Instant::now();
            render::render(&frame, &step.settings(&self.settings), if in_window { &mut buffer } else { &mut *inner });
            let took = began.elapsed();
            if !in_window {
                render::upscale(inner, iw, ih, &mut buffer, w, h);
            }
            self.shown = Some(wanted);
            // The governor budgets the whole frame's work: up-scaling too.
            self.governor.observe(began.elapsed().as_secs_f32());
            if let Some(title) = self.meter.frame(now, took, step) {
                view.window.set_title(&title);
            }
        } else if !in_window {
            render::upscale(inner, iw, ih, &mut buffer, w, h);
        }
        view.window.pre_present_notify();
        buffer.present().map_err(|e| format!("cannot present the frame: {e}"))?;
        view.presents += 1;
        if view.presents >= RENEW_AFTER {
            // The old surface goes first, then the context it came from.
            let window = view.window.clone();
            self.view = None;
            self.context = Context::new(self.display.clone()).map_err(|e| format!("cannot use the display: {e}"))?;
            let surface = Surface::new(&self.context, window.clone()).map_err(|e| surface_failure(&e))?;
            self.view = Some(View { window, surface, size: (0, 0), presents: 0 });
        }
        Ok(())
    }

    /// Only real presses act. On focus winit makes up presses (`synthetic`)
    /// for keys already down, such as a key held at launch; such a key's
    /// auto-repeat then looks like a first press, so it is ignored until
    /// the key is let go.
    fn keyboard(&mut self, event_loop: &ActiveEventLoop, event: &KeyEvent, synthetic: bool) {
        let code = event.physical_key;
        match event.state {
            ElementState::Pressed if synthetic => {
                if !self.held.contains(&code) {
                    self.held.push(code);
                }
            }
            ElementState::Released => self.held.retain(|&k| k != code),
            ElementState::Pressed if event.repeat || self.held.contains(&code) => {}
            ElementState::Pressed => self.key(event_loop, &event.logical_key),
        }
    }

    fn key(&mut self, event_loop: &ActiveEventLoop, key: &Key) {
        let Some(view) = &self.view else { return };
        let window = &view.window;
        match key {
            Key::Named(NamedKey::Escape) => event_loop.exit(),
            Key::Character(c) if c.eq_ignore_ascii_case("f") && window.fullscreen().is_none() => {
                self.windowed = window.inner_size();
                window.set_fullscreen(Some(Fullscreen::Borderless(window.current_monitor())));
            }
            Key::Character(c) if c.eq_ignore_ascii_case("w") && window.fullscreen().is_some() => {
                window.set_fullscreen(None);
                let _ = window.request_inner_size(self.windowed);
            }
            _ => {}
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
        let surface = match Surface::new(&self.context, window.clone()) {
            Ok(s) => s,
            Err(e) => return self.fail(event_loop, surface_failure(&e)),
        };
        self.view = Some(View { window, surface, size: (0, 0), presents: 0 });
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
            // No window yet (or it failed): the intro, and its sound, have not started.
            if self.view.is_none() {
                return;
            }
            if self.tick(event_loop, now).is_none() {
                return;
            }
            match &self.view {
                None => return,
                Some(view) if !showable(&view.window) => Some(now + IDLE),
                Some(_) if now < self.next_frame => Some(self.next_frame),
                Some(view) => {
                    view.window.request_redraw();
                    None
                }
            }
        };
        if watched {
            wake = Some(wake.map_or(self.next_poll, |w| w.min(self.next_poll)));
        }
        event_loop.set_control_flow(wake.map_or(ControlFlow::Wait, ControlFlow::WaitUntil));
    }
}

/// When the frame after one due at `due` and started at `now` is due: a
/// period later on the same grid, so that waking up late does not lengthen
/// the next period too (at 60 Hz half a millisecond late each time is
/// 58 fps); a period from now after a frame that fell a whole period
/// behind, or one drawn early (a redraw the window system asked for).
pub(crate) fn next_due(due: Instant, now: Instant, period: Duration) -> Instant {
    let behind = now.saturating_duration_since(due);
    if behind < period { due.min(now) + period } else { now + period }
}

/// Whether the window has pixels to show (not minimised).
fn showable(window: &Window) -> bool {
    let size = window.inner_size();
    size.width > 0 && size.height > 0 && window.is_minimized() != Some(true)
}

/// Frame rate in the title and the summary on exit (`--fps`).
struct Meter {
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
    fn new(enabled: bool, now: Instant) -> Meter {
        Meter { enabled, began: now, frames: 0, render: Duration::ZERO, scale_sum: 0.0, rung_sum: 0.0, lap: now, lap_frames: 0, lap_render: Duration::ZERO }
    }

    /// Counts a frame; about once a second, the new window title.
    fn frame(&mut self, now: Instant, render: Duration, step: Step) -> Option<String> {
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

    fn summary(&self, now: Instant) -> String {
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
    fn clock_runs_in_real_time_from_start() {
        let origin = Instant::now();
        let clock = Clock { origin, start: 2.5 };
        assert_eq!(clock.at(origin), 2.5);
        assert!((clock.at(origin + Duration::from_millis(1500)) - 4.0).abs() < 1e-4);
        // An instant before the origin (never expected) does not run backwards.
        let later = Clock { origin: origin + Duration::from_secs(1), start: 2.5 };
        assert_eq!(later.at(origin), 2.5);
    }

    #[test]
    fn summary_reports_means() {
        let t0 = Instant::now();
        let mut m = Meter::new(true, t0);
        m.frame(t0, Duration::from_millis(10), Step { rung: 9, scale: 0.5 });
        m.frame(t0, Duration::from_millis(30), Step { rung: 4, scale: 1.0 });
        let line = m.summary(t0 + Duration::from_secs(2));
        assert_eq!(line, "2 frames in 2.0 s: 1.0 fps, mean render 20.0 ms, mean rung 6.5, mean scale 0.75");
    }

    #[test]
    fn os_errors_lose_their_source_location() {
        assert_eq!(without_location("os error at /src/linux/mod.rs:788: Failed to open"), "Failed to open");
        assert_eq!(without_location("plain"), "plain");
    }

    #[test]
    fn error_lines_are_one_line_and_name_the_headless_renderer() {
        let line = headless("cannot open the display: failed\nto connect");
        assert!(!line.contains('\n') && line.contains("`raytro render`"), "{line}");
    }

    #[test]
    fn frames_stay_on_their_grid_when_woken_late() {
        let period = Duration::from_micros(16_667);
        let due = Instant::now();
        let late = |us: u64| next_due(due, due + Duration::from_micros(us), period);
        assert_eq!(late(0), due + period);
        // Half a millisecond late, sixty times a second: still 60 frames a second.
        assert_eq!(late(500), due + period);
        assert_eq!(late(16_000), due + period, "a slow frame keeps the grid");
        assert_eq!(late(20_000), due + Duration::from_micros(20_000) + period, "a whole period behind starts over from now");
        let early = next_due(due + period, due, period);
        assert_eq!(early, due + period, "a frame drawn early is followed a period later, not two");
    }
}
