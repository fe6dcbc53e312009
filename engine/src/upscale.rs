//! Up-scaling of a frame rendered at a lower internal resolution to the
//! window's size, row by row so that callers spread rows over their threads.
//! Shared by the player and the 64 KiB build: the same pixels in both.

/// Bilinear up-scaling of a `sw × sh` image to `dw × dh`, pixel centres
/// aligned. Source positions are 32.32 fixed point, so no division per pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Upscale {
    sw: u32,
    sh: u32,
    dw: u32,
    dh: u32,
    step_x: u64,
    step_y: u64,
}

/// Source index of destination pixel `d` and the weight of the next source
/// pixel, 0 to 255, for an axis of `from` source pixels and step `step`.
#[inline(always)]
fn position(d: u32, from: u32, step: u64) -> (usize, u32) {
    const ONE: i64 = 1 << 32;
    let p = (d as i64 * step as i64 + (step as i64 >> 1) - ONE / 2).clamp(0, (from as i64 - 1) * ONE);
    let (i, f) = ((p >> 32) as usize, ((p & (ONE - 1)) + (1 << 23)) >> 24);
    if f >= 256 { (i + 1, 0) } else { (i, f as u32) }
}

impl Upscale {
    /// From `sw × sh` to `dw × dh`, every side at least 1.
    pub fn new(sw: u32, sh: u32, dw: u32, dh: u32) -> Upscale {
        debug_assert!(sw > 0 && sh > 0 && dw > 0 && dh > 0);
        let step = |from: u32, to: u32| ((from as u64) << 32) / to.max(1) as u64;
        Upscale { sw, sh, dw, dh, step_x: step(sw, dw), step_y: step(sh, dh) }
    }

    /// Scratch [`Upscale::rows`] needs for a `sw`-pixel source row and a
    /// `dw`-pixel destination row.
    pub const fn scratch(sw: u32, dw: u32) -> usize {
        sw as usize + 1 + dw as usize
    }

    /// Writes destination rows from `y0` on into `out` (whole rows) from the
    /// source image `src`; `scratch` holds at least [`Upscale::scratch`].
    pub fn rows(&self, src: &[u32], y0: u32, out: &mut [u32], scratch: &mut [u32]) {
        let (sw, dw) = (self.sw as usize, self.dw as usize);
        debug_assert!(src.len() == sw * self.sh as usize && out.len().is_multiple_of(dw) && scratch.len() >= Self::scratch(self.sw, self.dw));
        if (self.sw, self.sh) == (self.dw, self.dh) {
            out.copy_from_slice(&src[y0 as usize * dw..][..out.len()]);
            return;
        }
        let (blend, columns) = scratch.split_at_mut(sw + 1);
        // Each destination column's source column and weight, packed, once
        // for all rows.
        for (x, c) in columns[..dw].iter_mut().enumerate() {
            let (x0, fx) = position(x as u32, self.sw, self.step_x);
            *c = (x0 as u32) << 8 | fx;
        }
        for (y, row) in (y0..).zip(out.chunks_exact_mut(dw)) {
            debug_assert!(y < self.dh);
            // Blend the two source rows once, then sample across: sw + dw
            // lerps per row instead of 3·dw. One spare pixel for x0 + 1.
            let (y0, fy) = position(y, self.sh, self.step_y);
            let r0 = &src[y0 * sw..][..sw];
            let r1 = &src[(y0 + (fy > 0) as usize) * sw..][..sw];
            for ((b, &a), &c) in blend.iter_mut().zip(r0).zip(r1) {
                *b = lerp(a, c, fy);
            }
            blend[sw] = blend[sw - 1];
            for (p, &c) in row.iter_mut().zip(&columns[..dw]) {
                let x0 = (c >> 8) as usize;
                *p = lerp(blend[x0], blend[x0 + 1], c & 0xff);
            }
        }
    }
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

    fn scale(src: &[u32], sw: u32, sh: u32, dw: u32, dh: u32) -> Vec<u32> {
        let mut out = vec![0; (dw * dh) as usize];
        let mut scratch = vec![0; Upscale::scratch(sw, dw)];
        Upscale::new(sw, sh, dw, dh).rows(src, 0, &mut out, &mut scratch);
        out
    }

    #[test]
    fn same_size_copies_and_upscale_keeps_flat_colour() {
        let src = vec![0x123456; 4 * 3];
        assert_eq!(scale(&src, 4, 3, 4, 3), src);
        assert!(scale(&src, 4, 3, 9, 7).iter().all(|&p| p == 0x123456));
    }

    #[test]
    fn upscale_interpolates_between_pixels() {
        let g: Vec<u32> = scale(&[0x000000, 0xfefefe], 2, 1, 4, 1).iter().map(|p| p & 0xff).collect();
        assert!(g.windows(2).all(|w| w[0] <= w[1]), "monotonic: {g:?}");
        assert_eq!((g[0], g[3]), (0, 0xfe), "ends keep the end pixels: {g:?}");
        // Centres aligned: doubling puts destination centres at a quarter
        // and three quarters between source centres.
        assert_eq!(g, [0, 0x3f, 0xbe, 0xfe]);
    }

    #[test]
    fn positions_match_exact_arithmetic_over_many_sizes() {
        // Seeded sizes from 1 to 16384: the fixed-point position equals the
        // exactly computed one to half a weight step (plus the 2^-32 steps
        // summed over at most 16384 pixels).
        let mut rng = crate::test_support::Rng(7);
        let mut next = |n: u32| 1 + (rng.next_u64() >> 11) as u32 % n;
        for _ in 0..300 {
            let to = next(16384);
            let from = next(to);
            let step = ((from as u64) << 32) / to as u64;
            for _ in 0..20 {
                let d = next(to) - 1;
                let s = ((d as f64 + 0.5) * from as f64 / to as f64 - 0.5).clamp(0.0, (from - 1) as f64);
                let (i, f) = position(d, from, step);
                let got = i as f64 + f as f64 / 256.0;
                assert!((got - s).abs() <= 0.5 / 256.0 + 1e-5, "{from} -> {to}, pixel {d}: {got} vs {s}");
                assert!(i < from as usize && (f == 0 || i + 1 < from as usize));
            }
        }
    }

    #[test]
    fn rows_written_in_pieces_equal_the_whole() {
        let src: Vec<u32> = (0..7 * 5).map(|i| (i * 0x071325) & 0xffffff).collect();
        let whole = scale(&src, 7, 5, 20, 13);
        let up = Upscale::new(7, 5, 20, 13);
        let mut pieces = vec![0; 20 * 13];
        let mut scratch = [0; Upscale::scratch(7, 20)];
        for (band, rows) in pieces.chunks_mut(20 * 4).enumerate() {
            up.rows(&src, band as u32 * 4, rows, &mut scratch);
        }
        assert_eq!(pieces, whole);
    }
}
