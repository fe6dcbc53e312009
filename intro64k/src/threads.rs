//! Frames on every core: one pthread per extra CPU, started once, plus the
//! calling thread. A frame is one round (and one more to up-scale it when it
//! was rendered below the window's size): the caller publishes the job, wakes
//! the workers, and every thread takes bands from a shared counter until none
//! is left. Each thread keeps its own scratch; the output does not depend on
//! which thread renders which band. Threads sleep on futexes between rounds.

use crate::sys::{self, futex_wait, futex_wake, Mem};
use core::ffi::c_void;
use core::sync::atomic::{AtomicPtr, AtomicU32, Ordering::*};
use raytro_engine::frame::{Bands, Frame, MAX_SIDE};
use raytro_engine::present::Workers;
use raytro_engine::subdivision::{Scratch, Settings};
use raytro_engine::upscale::Upscale;

/// What a round does; lives on the caller's stack for the round.
struct Job {
    work: Work,
    out: *mut u32,
}

enum Work {
    Render(*const Frame<'static>, Settings, Bands),
    /// Up-scales the source image (its pixels and length) into `out`, whose
    /// rows are `width` pixels, `height` of them.
    Upscale(Upscale, *const u32, usize, usize, u32),
}

/// Destination rows per band of an up-scaling round.
const UPSCALE_ROWS: u32 = 16;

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
    ///
    /// # Safety
    /// At most one pool in the process: the rounds run on process-wide
    /// counters, so a second pool's workers would take the first one's
    /// bands, and a round could end while another pool still writes.
    pub unsafe fn start() -> Pool {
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
        self.run(Job { work: Work::Render(frame, *settings, frame.bands(settings)), out: out.as_mut_ptr() });
    }

    /// Up-scales `src` (`sw × sh`) to fill `out` (`dw × dh`) on every thread.
    pub fn upscale(&mut self, src: &[u32], sw: u32, sh: u32, out: &mut [u32], dw: u32, dh: u32) {
        debug_assert!(src.len() == (sw * sh) as usize && out.len() == (dw * dh) as usize);
        let work = Work::Upscale(Upscale::new(sw, sh, dw, dh), src.as_ptr(), src.len(), dw as usize, dh);
        self.run(Job { work, out: out.as_mut_ptr() });
    }

    fn run(&mut self, job: Job) {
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

/// The engine's frame step renders and up-scales on the pool.
impl Workers<'static> for Pool {
    fn render(&mut self, frame: &Frame<'static>, settings: &Settings, out: &mut [u32]) {
        Pool::render(self, frame, settings, out);
    }
    fn upscale(&mut self, src: &[u32], sw: u32, sh: u32, dst: &mut [u32], dw: u32, dh: u32) {
        Pool::upscale(self, src, sw, sh, dst, dw, dh);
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

/// Takes bands from the shared counter and renders (or up-scales) them
/// until none is left.
fn render_bands(job: &Job, scratch: &mut Scratch) {
    let bands = match &job.work {
        Work::Render(_, _, bands) => bands.count(),
        Work::Upscale(.., height) => height.div_ceil(UPSCALE_ROWS),
    };
    loop {
        let band = NEXT_BAND.fetch_add(1, Relaxed);
        if band >= bands {
            return;
        }
        match job.work {
            Work::Render(frame, settings, bands) => {
                let pixels = bands.pixels(bands.get(band));
                // SAFETY: bands are disjoint pixel ranges inside the caller's
                // `out`, and each band index is handed out once per round.
                let out = unsafe { core::slice::from_raw_parts_mut(job.out.add(pixels.start), pixels.len()) };
                // SAFETY: the frame outlives the round (see `Pool::render`).
                unsafe { &*frame }.render_band(&settings, band, out, scratch);
            }
            Work::Upscale(up, src, len, width, height) => {
                let y = band * UPSCALE_ROWS;
                let rows = UPSCALE_ROWS.min(height - y) as usize;
                // SAFETY: as for rendering: disjoint row ranges, once each.
                let out = unsafe { core::slice::from_raw_parts_mut(job.out.add(y as usize * width), rows * width) };
                let mut scratch = [0u32; Upscale::scratch(MAX_SIDE, MAX_SIDE)];
                // SAFETY: the source outlives the round and nothing writes it.
                up.rows(unsafe { core::slice::from_raw_parts(src, len) }, y, out, &mut scratch);
            }
        }
    }
}
