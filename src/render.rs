//! Frames on all cores: the engine renders bands, rayon hands them to threads,
//! each thread keeps its own scratch. Also the up-scaling used by dynamic
//! resolution. Output does not depend on the number of threads: every band
//! is a pure function of the frame and its index.

use raytro_engine::frame::Frame;
use raytro_engine::subdivision::{Scratch, Settings};
use raytro_engine::timeline::Timeline;
use raytro_engine::tracer::Stats;
use raytro_synth::Song;
use rayon::prelude::*;
use std::cell::RefCell;

thread_local! {
    /// Scratch of this thread, allocated on its first band and reused.
    static SCRATCH: RefCell<Box<Scratch>> = RefCell::new(Box::new(Scratch::new()));
    /// A blended source row of the up-scaler, grown to the widest source seen.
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

/// Bilinear up-scaling of a `sw × sh` image to fill a `dw × dh` one, pixel
/// centres aligned, rows in parallel; the per-column and per-row source
/// positions are computed once per pair of sizes.
#[derive(Default)]
pub struct Upscaler {
    sizes: (u32, u32, u32, u32),
    /// For each destination column (row): the first source column (row) and
    /// the weight of the next one, 0 to 256.
    columns: Vec<(u32, u32)>,
    rows: Vec<(u32, u32)>,
}

impl Upscaler {
    pub fn scale(&mut self, src: &[u32], sw: u32, sh: u32, dst: &mut [u32], dw: u32, dh: u32) {
        debug_assert_eq!((src.len(), dst.len()), ((sw * sh) as usize, (dw * dh) as usize));
        if sw == dw && sh == dh {
            dst.copy_from_slice(src);
            return;
        }
        if sw == 0 || sh == 0 || dw == 0 || dh == 0 {
            dst.fill(0);
            return;
        }
        if self.sizes != (sw, sh, dw, dh) {
            self.sizes = (sw, sh, dw, dh);
            self.columns = positions(sw, dw);
            self.rows = positions(sh, dh);
        }
        let (columns, rows) = (&self.columns, &self.rows);
        let sw = sw as usize;
        dst.par_chunks_mut(dw as usize).zip(rows.par_iter()).for_each(|(row, &(y0, fy))| {
            ROW.with(|blend| {
                // Blend the two source rows once, then sample across: sw + dw
                // lerps per row instead of 3·dw. One spare pixel for x0 + 1.
                let mut blend = blend.borrow_mut();
                blend.resize(sw + 1, 0);
                let r0 = &src[y0 as usize * sw..][..sw];
                let r1 = &src[(y0 as usize + (fy > 0) as usize) * sw..][..sw];
                for ((b, &a), &c) in blend.iter_mut().zip(r0).zip(r1) {
                    *b = lerp(a, c, fy);
                }
                blend[sw] = blend[sw - 1];
                for (p, &(x0, fx)) in row.iter_mut().zip(columns) {
                    let x0 = x0 as usize;
                    *p = lerp(blend[x0], blend[x0 + 1], fx);
                }
            })
        });
    }
}

/// Source position of each of `to` destination pixels along an axis of
/// `from` source pixels, centres aligned: index and weight of the next.
fn positions(from: u32, to: u32) -> Vec<(u32, u32)> {
    (0..to)
        .map(|d| {
            let s = ((d as f64 + 0.5) * from as f64 / to as f64 - 0.5).clamp(0.0, (from - 1) as f64);
            let i = s.floor() as u32;
            let f = ((s - i as f64) * 256.0).round() as u32;
            if f >= 256 { (i + 1, 0) } else { (i, f) }
        })
        .collect()
}

/// `a + (b - a)·f/256` on the three channels, red and blue in one multiply.
#[inline(always)]
fn lerp(a: u32, b: u32, f: u32) -> u32 {
    let g = 256 - f;
    let rb = ((a & 0xff00ff) * g + (b & 0xff00ff) * f) >> 8 & 0xff00ff;
    let green = ((a & 0x00ff00) * g + (b & 0x00ff00) * f) >> 8 & 0x00ff00;
    rb | green
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_same_size_copies_and_upscale_keeps_flat_colour() {
        let src = vec![0x123456; 4 * 3];
        let mut dst = vec![0; 4 * 3];
        Upscaler::default().scale(&src, 4, 3, &mut dst, 4, 3);
        assert_eq!(dst, src);
        let mut big = vec![0; 9 * 7];
        Upscaler::default().scale(&src, 4, 3, &mut big, 9, 7);
        assert!(big.iter().all(|&p| p == 0x123456));
    }

    #[test]
    fn upscale_interpolates_between_pixels() {
        let src = [0x000000, 0xfefefe];
        let mut dst = [0; 4];
        Upscaler::default().scale(&src, 2, 1, &mut dst, 4, 1);
        let g: Vec<u32> = dst.iter().map(|p| p & 0xff).collect();
        assert!(g.windows(2).all(|w| w[0] <= w[1]), "monotonic: {g:?}");
        assert_eq!((g[0], g[3]), (0, 0xfe), "ends keep the end pixels: {g:?}");
    }
}
