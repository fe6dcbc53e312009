//! The soundtrack, as the player plays it: the same song and synthesiser,
//! ALSA's default device opened at run time (`raytro-pcm`), and the picture
//! clock following what the device has played. One pthread renders the song
//! from frame 0 up to where the picture starts (the picture waits there),
//! then writes from there to the intro's end with the player's writer loop
//! (`raytro_pcm::writer`). Without a device or libasound it says so in one
//! line and the picture runs on its own.

use crate::sys;
use core::ffi::c_void;
use core::mem::MaybeUninit;
use core::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering::*};
use raytro_pcm::Pcm;
use raytro_pcm::clock::{SoundState, State};
use raytro_pcm::writer::{self, Feed, Next, CHUNK, LATENCY_US};
use raytro_synth::{to_i16, Song, Synth, RATE};

/// The built-in song, `assets/intro.song` parsed by `build.rs`: no parser
/// and no text in the executable.
pub static SONG: Song = include!(concat!(env!("OUT_DIR"), "/song.rs"));
/// [`HEARD`] before the device has played anything.
const NOTHING: u64 = u64::MAX;

/// What the device has played: frames of the intro in the high half, the
/// wall time of the measure in microseconds from [`Start::clock`] in the low.
static HEARD: AtomicU64 = AtomicU64::new(NOTHING);
/// 1 once the writer is done (played out, or no sound): the end waits for it.
static DONE: AtomicU32 = AtomicU32::new(0);
/// Where the sound is, for the picture clock.
static STATE: SoundState = SoundState::new();
/// Set by the first [`play`]: the sound starts once.
static STARTED: AtomicBool = AtomicBool::new(false);

/// Where the sound is: waiting to start, playing, or silent.
pub fn state() -> State {
    STATE.get()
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

/// Starts the sound thread for a picture that starts as `start` says. Only
/// the first call does anything: the sound plays once.
pub fn play(start: Start) {
    if STARTED.swap(true, AcqRel) {
        return;
    }
    // SAFETY: written once (the flag above), before the only thread that
    // reads it exists.
    unsafe { START = start };
    let mut thread = 0;
    // SAFETY: a plain start routine; nothing is passed.
    if unsafe { sys::pthread_create(&mut thread, core::ptr::null(), writer, core::ptr::null_mut()) } != 0 {
        STATE.set(State::Silent);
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
    // SAFETY: this thread alone touches the renderer, once ([`play`] starts
    // one writer).
    let synth = unsafe { Synth::init(&mut *slot, &SONG) };
    let mut pcm = match Pcm::open(RATE, LATENCY_US) {
        Ok(pcm) => pcm,
        Err(e) => return silent(e),
    };
    // Rounded to the nearest frame, as the player rounds (times are not negative).
    let frame = |t: f32| (t as f64 * RATE as f64 + 0.5) as u64;
    let (end, origin) = (frame(end), frame(start));
    let mut song = Rendering { synth, block: [[0.0; 2]; CHUNK], skip: 0, fresh: true, end, clock };
    // Render up to where the picture waits, then play from there.
    let mut rendered = 0;
    loop {
        song.synth.render(&mut song.block);
        rendered += CHUNK as u64;
        if rendered > origin {
            break;
        }
    }
    song.skip = (origin + CHUNK as u64 - rendered) as usize;
    if let Err(e) = writer::write(&mut pcm, &mut song, origin, RATE) {
        silent(e);
    }
}

/// The song rendered a chunk at a time as the writer asks for it.
struct Rendering<'a> {
    synth: &'a mut Synth<'static>,
    block: [[f32; 2]; CHUNK],
    /// Frames of `block` already played (or before the start).
    skip: usize,
    /// `block` has not been handed out yet.
    fresh: bool,
    end: u64,
    clock: f64,
}

impl Feed for Rendering<'_> {
    fn next(&mut self, at: u64, chunk: &mut [[i16; 2]; CHUNK]) -> Next {
        if at >= self.end {
            return Next::End;
        }
        if !self.fresh {
            self.synth.render(&mut self.block);
            self.skip = 0;
        }
        self.fresh = false;
        let n = (CHUNK - self.skip).min((self.end - at) as usize);
        for (o, s) in chunk.iter_mut().zip(&self.block[self.skip..self.skip + n]) {
            *o = [to_i16(s[0]), to_i16(s[1])];
        }
        Next::Frames(n)
    }

    fn now(&self) -> f64 {
        sys::now()
    }

    fn sleep(&self, seconds: f64) {
        sys::sleep(seconds);
    }

    fn heard(&mut self, frame: u64, at: f64) {
        HEARD.store(frame << 32 | ((at - self.clock) * 1e6) as u32 as u64, Release);
        STATE.set(State::Playing);
    }
}

/// The one line said when there is no sound.
fn silent(e: raytro_pcm::SoundError) {
    STATE.set(State::Silent);
    sys::say(&e.silent_line());
}
