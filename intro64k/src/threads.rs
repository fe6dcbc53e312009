//! Frames on every core: one pthread per extra CPU, started once, plus the
//! calling thread. A frame is one round: the caller publishes the job, wakes
//! the workers, and every thread takes bands from a shared counter until none
//! is left. Each thread keeps its own scratch; the output does not depend on
//! which thread renders which band. Threads sleep on futexes between rounds.

use crate::sys::{self, futex_wait, futex_wake, Mem};
use core::ffi::c_void;
use core::sync::atomic::{AtomicPtr, AtomicU32, Ordering::*};
use raytro_engine::frame::{Bands, Frame};
use raytro_engine::subdivision::{Scratch, Settings};

/// What a round renders; lives on the caller's stack for the round.
struct Job {
    frame: *const Frame<'static>,
    settings: Settings,
    bands: Bands,
    out: *mut u32,
}

/// The job of the current round.
static JOB: AtomicPtr<Job> = AtomicPtr::new(core::ptr::null_mut());
/// Number of rounds published: workers wait for it to change.
static ROUND: AtomicU32 = AtomicU32::new(0);
/// The next band to hand out in this round.
static NEXT_BAND: AtomicU32 = AtomicU32::new(0);
/// Workers still rendering this round: the caller waits for it to reach 0.
static BUSY: AtomicU32 = AtomicU32::new(0);

/// The caller's side of the pool.
pub struct Pool {
    workers: u32,
    scratch: Mem<Scratch>,
}

impl Pool {
    /// Starts one worker per online CPU but one. A worker that cannot be
    /// started leaves its share to the others.
    pub fn start() -> Pool {
        let scratch = || Mem::new(1, Scratch::new).unwrap_or_else(|| sys::out_of_memory());
        let mut workers = 0;
        for _ in 1..sys::cpus() {
            let mut mem = scratch();
            let mut thread = 0;
            // SAFETY: the worker gets its scratch for good (leaked here on
            // purpose: workers live as long as the process).
            let started = unsafe { sys::pthread_create(&mut thread, core::ptr::null(), worker, mem.as_mut_ptr().cast()) } == 0;
            if started {
                core::mem::forget(mem);
                workers += 1;
            }
        }
        Pool { workers, scratch: scratch() }
    }

    /// Renders `frame` into `out` (its `width × height` pixels, row-major) on
    /// every thread of the pool; returns when every band is done.
    pub fn render(&mut self, frame: &Frame<'static>, settings: &Settings, out: &mut [u32]) {
        debug_assert_eq!(out.len(), (frame.width() * frame.height()) as usize);
        let job = Job { frame, settings: *settings, bands: frame.bands(settings), out: out.as_mut_ptr() };
        JOB.store(&job as *const Job as *mut Job, Relaxed);
        NEXT_BAND.store(0, Relaxed);
        BUSY.store(self.workers, Relaxed);
        // Release: the job and the counters above are visible to the workers
        // that see the new round.
        ROUND.fetch_add(1, Release);
        futex_wake(&ROUND);
        render_bands(&job, &mut self.scratch[0]);
        loop {
            let busy = BUSY.load(Acquire);
            if busy == 0 {
                break;
            }
            futex_wait(&BUSY, busy);
        }
    }
}

/// A worker: renders bands of every round, then sleeps until the next one.
extern "C" fn worker(scratch: *mut c_void) -> *mut c_void {
    // SAFETY: the pool gave this thread a scratch of its own, for good.
    let scratch = unsafe { &mut *scratch.cast::<Scratch>() };
    let mut seen = 0;
    loop {
        let round = ROUND.load(Acquire);
        if round == seen {
            futex_wait(&ROUND, seen);
            continue;
        }
        seen = round;
        // SAFETY: the caller keeps the job alive until BUSY reaches 0, and
        // BUSY counts this worker until the fetch_sub below.
        render_bands(unsafe { &*JOB.load(Relaxed) }, scratch);
        // Release: this worker's pixels are visible to the caller once it
        // sees BUSY at 0.
        if BUSY.fetch_sub(1, Release) == 1 {
            futex_wake(&BUSY);
        }
    }
}

/// Takes bands from the shared counter and renders them until none is left.
fn render_bands(job: &Job, scratch: &mut Scratch) {
    loop {
        let band = NEXT_BAND.fetch_add(1, Relaxed);
        if band >= job.bands.count() {
            return;
        }
        let pixels = job.bands.pixels(job.bands.get(band));
        // SAFETY: bands are disjoint pixel ranges inside the caller's `out`,
        // and each band index is handed out once per round.
        let out = unsafe { core::slice::from_raw_parts_mut(job.out.add(pixels.start), pixels.len()) };
        // SAFETY: the frame outlives the round (see `Pool::render`).
        unsafe { &*job.frame }.render_band(&job.settings, band, out, scratch);
    }
}
