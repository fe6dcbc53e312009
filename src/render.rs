//! Frames on all cores: the engine renders bands, rayon hands them to threads,
//! each thread keeps its own scratch. Also the parallel up-scaling used by
//! dynamic resolution. Output does not depend on the number of threads: every band
//! is a pure function of the frame and its index.

use raytro_engine::frame::Frame;
use raytro_engine::subdivision::{Scratch, Settings};
use raytro_engine::timeline::Timeline;
use raytro_engine::tracer::Stats;
use raytro_engine::upscale::Upscale;
use raytro_synth::Song;
use rayon::prelude::*;
use std::cell::RefCell;

thread_local! {
    /// Scratch of this thread, allocated on its first band and reused.
    static SCRATCH: RefCell<Box<Scratch>> = RefCell::new(Box::new(Scratch::new()));
    /// The up-scaler's scratch, grown to the widest rows seen.
    static ROW: RefCell<Vec<u32>> = const { RefCell::new(Vec::new()) };
}

/// Renders `frame` into `out` (`width × height`, row-major `0x00RRGGBB`) on
/// the current rayon pool.
pub fn render(frame: &Frame, settings: &Settings, out: &mut [u32]) -> Stats {
    bands(frame, settings, out, |band, rows| {
        SCRATCH.with(|s| frame.render_band(settings, band, rows, &mut s.borrow_mut()))
    })
}

/// Renders `frame` tracing every pixel: the reference image.
pub fn render_reference(frame: &Frame, settings: &Settings, out: &mut [u32]) -> Stats {
    bands(frame, settings, out, |band, rows| frame.render_reference_band(settings, band, rows))
}

/// Runs `f` on every band of `frame` in parallel: band `i` is the `i`-th
/// run of [`Bands::stride`](raytro_engine::frame::Bands::stride) pixels.
fn bands(frame: &Frame, settings: &Settings, out: &mut [u32], f: impl Fn(u32, &mut [u32]) -> Stats + Sync) -> Stats {
    debug_assert_eq!(out.len(), (frame.width() * frame.height()) as usize);
    let stride = frame.bands(settings).stride();
    if stride == 0 {
        return Stats::default();
    }
    out.par_chunks_mut(stride)
        .enumerate()
        .map(|(band, rows)| f(band as u32, rows))
        .reduce(Stats::default, |mut a, b| {
            a.add(&b);
            a
        })
}

/// Renders the moment at `t` of `timeline` and `song` at `width × height` into a new image.
pub fn render_at(timeline: &Timeline, song: &Song, t: f32, width: u32, height: u32, settings: &Settings) -> (Vec<u32>, Stats) {
    let moment = crate::intro::moment(timeline, song, t);
    let frame = Frame::new(&moment.scene, &moment.texts, width, height);
    let mut image = vec![0; (width * height) as usize];
    let stats = render(&frame, settings, &mut image);
    (image, stats)
}

/// The per-pixel reference of the intro at `t`, `width × height`, on all cores.
pub fn reference_at(timeline: &Timeline, song: &Song, t: f32, width: u32, height: u32) -> Vec<u32> {
    let moment = crate::intro::moment(timeline, song, t);
    let frame = Frame::new(&moment.scene, &moment.texts, width, height);
    let mut image = vec![0; (width * height) as usize];
    render_reference(&frame, &Settings::default(), &mut image);
    image
}

/// Up-scales a `sw × sh` image to fill a `dw × dh` one with the engine's
/// [`Upscale`], rows in parallel.
pub fn upscale(src: &[u32], sw: u32, sh: u32, dst: &mut [u32], dw: u32, dh: u32) {
    debug_assert_eq!((src.len(), dst.len()), ((sw * sh) as usize, (dw * dh) as usize));
    if sw == dw && sh == dh {
        dst.copy_from_slice(src);
        return;
    }
    if sw == 0 || sh == 0 || dw == 0 || dh == 0 {
        dst.fill(0);
        return;
    }
    let up = Upscale::new(sw, sh, dw, dh);
    dst.par_chunks_mut((UPSCALE_ROWS * dw) as usize).enumerate().for_each(|(i, rows)| {
        ROW.with(|blend| {
            let mut blend = blend.borrow_mut();
            blend.resize(Upscale::scratch(sw, dw), 0);
            up.rows(src, i as u32 * UPSCALE_ROWS, rows, &mut blend);
        })
    });
}

/// Destination rows up-scaled per task.
const UPSCALE_ROWS: u32 = 16;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parallel_upscale_equals_the_engine_rows() {
        let src: Vec<u32> = (0..37 * 21).map(|i| (i * 0x071325) & 0xffffff).collect();
        let mut dst = vec![0; 100 * 57];
        upscale(&src, 37, 21, &mut dst, 100, 57);
        let mut whole = vec![0; 100 * 57];
        Upscale::new(37, 21, 100, 57).rows(&src, 0, &mut whole, &mut [0; Upscale::scratch(37, 100)]);
        assert_eq!(dst, whole);
        let mut same = vec![0; 37 * 21];
        upscale(&src, 37, 21, &mut same, 37, 21);
        assert_eq!(same, src);
    }
}
