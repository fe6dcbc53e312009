//! `raytro-64k`: the intro in one small executable. The engine renders
//! exactly as in the player; the presenter around it is libc, Xlib opened at
//! run time and a pthread pool, without std, formatting or unwinding, so the
//! packed file fits 64 KiB (see docs/64k.md). The soundtrack plays as in the
//! player (`sound.rs`), and the picture follows it.
//!
//! Exit status: 0 at the end of the intro or when the user quits, 2 for bad
//! arguments, 1 for anything else (no display, no libX11, no memory).
#![no_std]
#![no_main]

mod args;
mod sound;
mod sys;
mod threads;
mod x11;

use args::Mode;
use core::ffi::{c_char, c_int, CStr};
use core::mem::MaybeUninit;
use raytro_engine::color::unpack;
use raytro_engine::frame::{Frame, MAX_SIDE};
use raytro_engine::governor::Governor;
use raytro_engine::present::Presenter;
use raytro_engine::subdivision::Settings;
use raytro_engine::timeline::Timeline;
use raytro_pcm::clock::Follow;
use sys::Mem;
use threads::Pool;
use x11::Event;

/// The built-in timeline, validated when the player is built, without its
/// comments and indentation (build.rs, `minify.rs`): the same words.
const INTRO: &str = include_str!(concat!(env!("OUT_DIR"), "/intro.timeline"));
/// Window size at start, as the player's.
const WIDTH: u32 = 1280;
const HEIGHT: u32 = 720;
/// Frames a second the governor aims for and the most shown, as the player's.
const FRAME_RATE: f32 = 60.0;

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    sys::say(&[b"internal error"]);
    // SAFETY: abort has no preconditions.
    unsafe { sys::abort() }
}

/// The C entry point.
///
/// # Safety
/// `argv` holds `argc` pointers to NUL-terminated strings that live as long
/// as the process, as the C runtime passes them.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn main(argc: c_int, argv: *const *const c_char) -> c_int {
    // SAFETY: the one call, before any other thread exists.
    let timeline = unsafe { timeline() };
    // SAFETY: the caller passes `argc` NUL-terminated strings that live as
    // long as the process (see above).
    let args = (1..argc.max(1) as usize).map(|i| unsafe { CStr::from_ptr(*argv.add(i)) }.to_bytes());
    let mode = args::parse(args, timeline.duration()).unwrap_or_else(|m| sys::fail(2, &m));
    // The player's settings: the same pixels for the same moment and size.
    let settings = Settings::default();
    // SAFETY: the one pool of the process.
    let mut pool = unsafe { Pool::start() };
    match mode {
        Mode::Frame { t, width, height } => write_frame(timeline, &mut pool, &settings, t, width, height),
        Mode::Play { start, hold } => play(timeline, &mut pool, &settings, start, hold),
    }
}

/// Parses the built-in timeline into a static: it is too big for comfort
/// on a stack, and every frame borrows it.
///
/// # Safety
/// Called once, before any other thread exists: a second call would write
/// the static under the borrows the first one handed out.
unsafe fn timeline() -> &'static Timeline {
    static mut TIMELINE: MaybeUninit<Timeline> = MaybeUninit::uninit();
    match Timeline::parse(INTRO) {
        Ok(t) => {
            let slot = &raw mut TIMELINE;
            // SAFETY: written once, before any other thread exists (the
            // caller's contract).
            unsafe { (*slot).write(t) }
        }
        Err(e) => {
            let mut digits = [0; 10];
            let line = sys::decimal(e.line, &mut digits);
            sys::fail(1, &[b"the built-in timeline does not parse: line ", line, b": ", e.message.as_bytes()])
        }
    }
}

/// Renders the moment at `t` at `width × height` into `out` on every core,
/// its lights following the song's pulse, as the player's (`intro::moment`).
fn render(timeline: &'static Timeline, pool: &mut Pool, settings: &Settings, t: f32, width: u32, height: u32, out: &mut [u32]) {
    let moment = timeline.eval_synced(t, sound::SONG.pulse(t));
    let frame = Frame::new(&moment.scene, &moment.texts, width, height);
    pool.render(&frame, settings, out);
}

/// The test hook: the frame at `t` as a binary PPM on stdout.
fn write_frame(timeline: &'static Timeline, pool: &mut Pool, settings: &Settings, t: f32, width: u32, height: u32) -> ! {
    let mut pixels = Mem::new((width * height) as usize, || 0u32).unwrap_or_else(|| sys::out_of_memory());
    render(timeline, pool, settings, t, width, height, &mut pixels);
    let (mut w, mut h) = ([0; 10], [0; 10]);
    let header = [b"P6\n" as &[u8], sys::decimal(width, &mut w), b" ", sys::decimal(height, &mut h), b"\n255\n"];
    let mut ok = header.iter().all(|part| sys::write_all(1, part));
    let mut rgb = [0u8; 3 * MAX_SIDE as usize];
    for row in pixels.chunks(width as usize) {
        for (p, out) in row.iter().zip(rgb.chunks_mut(3)) {
            out.copy_from_slice(&unpack(*p).map(|c| c as u8));
        }
        ok = ok && sys::write_all(1, &rgb[..row.len() * 3]);
    }
    if !ok {
        sys::fail(1, &[b"cannot write the frame to stdout"]);
    }
    sys::exit(0)
}

/// Plays in a window from `start` on the clock until the end, or shows the
/// moment `hold` (rendered again when the size changes) until the user quits.
/// Each frame goes through the engine's frame step, as in the player: the
/// governor walks the quality ladder, then lowers the internal resolution,
/// when frames are too slow for the window, and frames are paced at the
/// most [`FRAME_RATE`] a second; a held frame is at rung 0 and full
/// resolution.
fn play(timeline: &'static Timeline, pool: &mut Pool, settings: &Settings, start: f32, hold: Option<f32>) -> ! {
    let mut window = x11::Window::open(WIDTH, HEIGHT).unwrap_or_else(|m| sys::fail(1, &m));
    let end = timeline.duration();
    let clock = sys::now();
    let governor = if hold.is_some() { Governor::fixed(1.0) } else { Governor::auto(FRAME_RATE) };
    let mut presenter = Presenter::new(governor, FRAME_RATE, sys::now_ns);
    // The frame at internal resolution, grown to the largest seen.
    let mut inner = Mem::new(0, || 0u32).unwrap_or_else(|| sys::out_of_memory());
    // A held frame is a still: no sound.
    if hold.is_none() {
        sound::play(sound::Start { start, clock, end });
    }
    let mut follow = Follow::new(start as f64, clock);
    // Size of the frame on show, if any.
    let mut shown = None;
    loop {
        // A held frame already on show at this size: sleep until an event.
        let on_show = hold.is_some() && shown == Some(window.size());
        events(&mut window, on_show);
        if hold.is_some() && shown == Some(window.size()) {
            continue;
        }
        presenter.pace();
        let t = hold.unwrap_or_else(|| follow.picture(sound::state(), start as f64, sys::now(), sound::heard) as f32);
        if hold.is_none() && t >= end {
            sound::finish();
            sys::exit(0);
        }
        show(timeline, &mut presenter, &mut window, &mut inner, pool, settings, t);
        shown = Some(window.size());
        if hold.is_none() {
            sys::sleep_until(presenter.due());
        }
    }
}

/// Handles the window's events, waiting for the first one if `wait`.
fn events(window: &mut x11::Window, mut wait: bool) {
    while let Some(event) = window.next_event(wait) {
        wait = false;
        match event {
            Event::Close | Event::Key(x11::XK_ESCAPE) => sys::exit(0),
            Event::Key(x11::XK_F) => window.set_fullscreen(true),
            Event::Key(x11::XK_W) => window.set_fullscreen(false),
            Event::Expose => window.present(),
            Event::Key(_) | Event::Resize => {}
        }
    }
}

/// Shows the moment at `t` in the window through the frame step.
fn show(timeline: &'static Timeline, presenter: &mut Presenter, window: &mut x11::Window, inner: &mut Mem<u32>, pool: &mut Pool, settings: &Settings, t: f32) {
    let (width, height) = window.size();
    let plan = presenter.plan(width.min(MAX_SIDE), height.min(MAX_SIDE));
    if inner.len() < plan.internal_len() {
        *inner = Mem::new(plan.internal_len(), || 0u32).unwrap_or_else(|| sys::out_of_memory());
    }
    let canvas = window.canvas(plan.size.0, plan.size.1).unwrap_or_else(|m| sys::fail(1, &m));
    let moment = timeline.eval_synced(t, sound::SONG.pulse(t));
    presenter.show(plan, &moment, settings, canvas, inner, pool);
    window.present();
}
