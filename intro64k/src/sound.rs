//! The soundtrack, as the player plays it: the same song and synthesiser,
//! ALSA's default device opened at run time (`raytro-pcm`), and the picture
//! clock following what the device has played. One pthread renders the song
//! from frame 0 up to where the picture starts (the picture waits there),
//! then writes from there to the intro's end. Without a device or libasound
//! it says so in one line and the picture runs on its own.

use crate::sys;
use core::ffi::c_void;
use core::mem::MaybeUninit;
use core::sync::atomic::{AtomicU32, AtomicU64, Ordering::*};
use raytro_pcm::Pcm;
use raytro_synth::{to_i16, Song, Synth, RATE};

/// The built-in song, `assets/intro.song` parsed by `build.rs`: no parser
/// and no text in the executable.
pub static SONG: Song = include!(concat!(env!("OUT_DIR"), "/song.rs"));
/// Frames rendered and written at a time.
const CHUNK: usize = 1024;
/// The device's buffer, as the player's.
const LATENCY_US: u32 = 100_000;
/// [`HEARD`] before the device has played anything.
const NOTHING: u64 = u64::MAX;

/// What the device has played: frames of the intro in the high half, the
/// wall time of the measure in microseconds from [`Start::clock`] in the low.
static HEARD: AtomicU64 = AtomicU64::new(NOTHING);
/// 1 once the writer is done (played out, or no sound): the end waits for it.
static DONE: AtomicU32 = AtomicU32::new(0);
/// [`WAITING`], [`PLAYING`] or [`SILENT`].
static STATE: AtomicU32 = AtomicU32::new(WAITING);
/// The writer has not played yet: the picture waits at its start.
pub const WAITING: u32 = 0;
/// The device plays: the picture follows [`heard`].
pub const PLAYING: u32 = 1;
/// No sound: the picture runs on its own.
pub const SILENT: u32 = 2;

/// Where the sound is: [`WAITING`], [`PLAYING`] or [`SILENT`].
pub fn state() -> u32 {
    STATE.load(Acquire)
}

/// Where the picture starts: intro time `start`, measured from wall time
/// `clock`; the intro ends at `end` seconds.
#[derive(Clone, Copy)]
pub struct Start {
    pub start: f32,
    pub clock: f64,
    pub end: f32,
}

static mut START: Start = Start { start: 0.0, clock: 0.0, end: 0.0 };

/// Starts the sound thread for a picture that starts as `start` says.
pub fn play(start: Start) {
    // SAFETY: written before the only thread that reads it exists.
    unsafe { START = start };
    let mut thread = 0;
    // SAFETY: a plain start routine; nothing is passed.
    if unsafe { sys::pthread_create(&mut thread, core::ptr::null(), writer, core::ptr::null_mut()) } != 0 {
        STATE.store(SILENT, Release);
        done();
    }
}

/// The latest measure of the sound for the picture clock: intro seconds
/// heard at a wall time (as `sys::now`), if the device has played.
pub fn heard() -> Option<(f64, f64)> {
    let h = HEARD.load(Acquire);
    // SAFETY: START is written once, before the writer starts.
    let clock = unsafe { START.clock };
    (h != NOTHING).then(|| ((h >> 32) as f64 / RATE as f64, clock + (h as u32) as f64 * 1e-6))
}

/// Waits until the sound has played out (at the intro's end).
pub fn finish() {
    loop {
        let done = DONE.load(Acquire);
        if done != 0 {
            return;
        }
        sys::futex_wait(&DONE, done);
    }
}

fn done() {
    DONE.store(1, Release);
    sys::futex_wake(&DONE);
}

/// The renderer lives in a static: it is ~340 KB.
static mut SYNTH: MaybeUninit<Synth<'static>> = MaybeUninit::uninit();

extern "C" fn writer(_: *mut c_void) -> *mut c_void {
    run();
    done();
    core::ptr::null_mut()
}

fn run() {
    // SAFETY: START was written before this thread started.
    let Start { start, clock, end } = unsafe { START };
    // Through a raw pointer: a reference to a `static mut` is not taken directly.
    let slot = &raw mut SYNTH;
    // SAFETY: this thread alone touches the renderer, once.
    let synth = unsafe { Synth::init(&mut *slot, &SONG) };
    let mut pcm = match Pcm::open(RATE, LATENCY_US) {
        Ok(pcm) => pcm,
        Err(e) => return silent(e),
    };
    // Rounded to the nearest frame, as the player rounds (times are not negative).
    let frame = |t: f32| (t as f64 * RATE as f64 + 0.5) as u64;
    let (end, origin) = (frame(end), frame(start));
    let mut block = [[0.0f32; 2]; CHUNK];
    let mut pcm16 = [[0i16; 2]; CHUNK];
    // Render up to where the picture waits, then play from there.
    let mut rendered = 0;
    loop {
        synth.render(&mut block);
        rendered += CHUNK as u64;
        if rendered > origin {
            break;
        }
    }
    let mut skip = (origin + CHUNK as u64 - rendered) as usize;
    let began = sys::now();
    let mut written = 0u64;
    while origin + written < end {
        let n = (CHUNK - skip).min((end - origin - written) as usize);
        for (o, s) in pcm16.iter_mut().zip(&block[skip..skip + n]) {
            *o = [to_i16(s[0]), to_i16(s[1])];
        }
        if let Err(e) = pcm.write(&pcm16[..n]) {
            return silent(e);
        }
        written += n as u64;
        let delay = pcm.delay();
        let played = origin + written.saturating_sub(delay);
        let now = sys::now();
        HEARD.store(played << 32 | ((now - clock) * 1e6) as u32 as u64, Release);
        STATE.store(PLAYING, Release);
        if delay == 0 {
            // A device that keeps no queue (a file, a null sink): hold it to real time.
            let ahead = (written - delay) as f64 / RATE as f64 - (now - began);
            if ahead > 0.0 {
                sys::sleep(ahead);
            }
        }
        synth.render(&mut block);
        skip = 0;
    }
    pcm.drain();
}

/// The one line said when there is no sound.
fn silent(e: raytro_pcm::Error) {
    STATE.store(SILENT, Release);
    let (what, reason) = e.parts();
    sys::say(&[b"no sound: ", what.as_bytes(), b" (", reason, b"); playing silent"]);
}
