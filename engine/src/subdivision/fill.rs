//! Filling a square without tracing (thesis ch. 3.4): flat with one colour,
//! bilinear between its corners' colours, or textured: bilinear light with
//! the checker of the textured node (the primary hit, or the floor in a
//! mirror or through glass) evaluated per pixel where the ray that reaches
//! it, interpolated, meets its plane. A fill writes its square
//! without the right and bottom edges, which the next square fills, so each
//! pixel is written once.

use super::refine::Refiner;
use super::scratch::Square;
use crate::color::unpack;
use crate::features::{checker_cell, checker_color, compose, resolve, Sample};
use crate::simd::{Real, LANES};
use crate::vec::V3;
use glam::Vec3;

impl Refiner<'_> {
    /// The grid rows a fill of `r` writes: its own, up to the next square's
    /// (the shared edge is that square's), and only those in this band.
    fn fill_rows(&self, r: Square) -> core::ops::Range<usize> {
        let last = self.y as usize + r.y1 as usize + 1 == self.tracer.height as usize;
        let y_end = if last || r.y1 == r.y0 { r.y1 } else { r.y1 - 1 };
        r.y0 as usize..(y_end as usize).min(self.band_rows - 1) + 1
    }

    /// The last grid column a fill of `r` writes: like [`Refiner::fill_rows`],
    /// the right edge belongs to the next square, except at the frame's edge.
    /// Each pixel is filled once, which keeps the fills short (8, not 9, pixels
    /// a row for square 8: one packet of lanes for the textured fill).
    fn fill_last_column(&self, r: Square) -> usize {
        let last = self.x as usize + r.x1 as usize + 1 == self.width;
        (if last || r.x1 == r.x0 { r.x1 } else { r.x1 - 1 }) as usize
    }

    pub(super) fn fill_flat(&mut self, r: Square, rgb: u32) {
        let x_end = self.fill_last_column(r);
        for gy in self.fill_rows(r) {
            let row = gy * self.width + self.x as usize;
            let span = &mut self.out[row + r.x0 as usize..=row + x_end];
            // A square-8 row is one fixed-size store, not a loop.
            match span.len() {
                LANES => span.copy_from_slice(&[rgb; LANES]),
                _ => span.fill(rgb),
            }
        }
    }

    /// Bilinear interpolation of the corners' encoded colours.
    #[inline(always)]
    pub(super) fn fill_bilinear<R: Real>(&mut self, r: Square, c: [&Sample; 4]) {
        let corners = c.map(|s| unpack(s.rgb).map(|v| v as f32));
        self.fill_with::<R, 3, BilinearShade>(r, corners, BilinearShade);
    }

    /// The checker of the corners' textured node re-evaluated per pixel over
    /// bilinear light: each corner is shaded and encoded on both colours of
    /// the checker (`base ∘ factor + rest`); where the ray that reaches the
    /// node, interpolated between the corners, meets the plane picks which
    /// of the two interpolated colours the pixel shows. That point's plane
    /// coordinates are a ratio of two functions linear in the ray's
    /// direction (for one origin), so the fill interpolates their numerators
    /// and denominator, projected at the corners, and divides per pixel.
    #[inline(always)]
    pub(super) fn fill_textured<R: Real>(&mut self, r: Square, c: [&Sample; 4]) {
        let Some(tex) = self.tracer.texture(c[0].object) else {
            return self.fill_bilinear::<R>(r, c);
        };
        // Lane k: corner k % 4 on checker colour k / 4.
        let second = R::gather(|k| (k / 4) as f32).gt(R::splat(0.5));
        let base = checker_color::<R>(second, V3::splat(tex.color), V3::splat(tex.color2));
        let corner = |k: usize| c[k % 4];
        let factor = V3::<R>::gather(|k| Vec3::from_array(corner(k).base_factor));
        let rest = V3::<R>::gather(|k| Vec3::from_array(corner(k).rest));
        let encoded = resolve(compose(base, factor, rest), self.tracer.fade());
        // The ray `o + d t` meets the plane at `t = (c - o)·n / d·n`; its
        // coordinates there along the axes, times `d·n`, are `(o - c)·u d·n
        // + (c - o)·n d·u` and the same along `v`.
        let o = V3::<R>::gather(|k| Vec3::from_array(corner(k).texture_origin));
        let d = V3::<R>::gather(|k| Vec3::from_array(corner(k).texture_dir));
        let (normal, from_center) = (V3::splat(tex.normal), o - V3::splat(tex.center));
        let (d_n, to_plane) = (d.dot(normal), R::splat(0.0) - from_center.dot(normal));
        let (u, v) = (V3::splat(tex.u), V3::splat(tex.v));
        let along_u = from_center.dot(u) * d_n + to_plane * d.dot(u);
        let along_v = from_center.dot(v) * d_n + to_plane * d.dot(v);
        let projected = [along_u.to_array(), along_v.to_array(), d_n.to_array()];
        // Channels: red, green, blue on either checker colour, then the
        // plane coordinates' numerators and their denominator.
        let corners: [[f32; 9]; 4] = core::array::from_fn(|i| {
            let e = |k: usize, j: usize| encoded[k][i + j] as f32;
            [e(0, 0), e(1, 0), e(2, 0), e(0, 4), e(1, 4), e(2, 4), projected[0][i], projected[1][i], projected[2][i]]
        });
        self.fill_with::<R, 9, CheckerShade>(r, corners, CheckerShade { inv_scale: tex.inv_scale });
    }

    /// Interpolates `N` channels given at the corners `[c00, c10, c01, c11]`
    /// of `r` bilinearly over the pixels its fill writes, eight at a time,
    /// and stores the colours `shade` makes of them. (No vector code in
    /// closures here: a closure does not get the caller's instruction set.)
    #[inline(always)]
    fn fill_with<R: Real, const N: usize, S: Shade<N>>(&mut self, r: Square, c: [[f32; N]; 4], shade: S) {
        let (w, h) = ((r.x1 - r.x0) as f32, (r.y1 - r.y0) as f32);
        let (inv_w, inv_h) = (if w > 0.0 { 1.0 / w } else { 0.0 }, if h > 0.0 { 1.0 / h } else { 0.0 });
        let x_end = self.fill_last_column(r);
        // Only the bilinear fill: the textured one would add about 1 KB to
        // the 64 KiB build (measured with its twelve channels of then) for
        // the fewer small squares it fills.
        match x_end + 1 - r.x0 as usize {
            _ if N != 3 => {}
            2 => return self.fill_rows_packed::<R, N, S, 2>(r, c, shade, [inv_w, inv_h]),
            4 => return self.fill_rows_packed::<R, N, S, 4>(r, c, shade, [inv_w, inv_h]),
            _ => {}
        }
        let lanes = R::gather(|i| i as f32);
        let rows = self.fill_rows(r);
        let mut gy0 = rows.start;
        while gy0 < rows.end {
            // The rows' left ends and spans, eight rows a packet: the same
            // operations as row by row, without scalar code per channel.
            let fy = (lanes + R::splat((gy0 - r.y0 as usize) as f32)) * R::splat(inv_h);
            let mut left = [[0.0; LANES]; N];
            let mut span = [[0.0; LANES]; N];
            for k in 0..N {
                let l = R::splat(c[0][k]) + R::splat(c[2][k] - c[0][k]) * fy;
                let right = R::splat(c[1][k]) + R::splat(c[3][k] - c[1][k]) * fy;
                left[k] = l.to_array();
                span[k] = (right - l).to_array();
            }
            // Rows inside groups of pixels: a row's channels are used once,
            // not kept in registers (or spilled) across the groups of a row.
            let mut x0 = r.x0 as usize;
            while x0 <= x_end {
                let fx = (lanes + R::splat((x0 - r.x0 as usize) as f32)) * R::splat(inv_w);
                let n = (x_end + 1 - x0).min(LANES);
                for j in 0..(rows.end - gy0).min(LANES) {
                    let mut channels = [fx; N];
                    for k in 0..N {
                        channels[k] = R::splat(left[k][j]) + R::splat(span[k][j]) * fx;
                    }
                    let rgb = shade.shade(&channels);
                    let row = (gy0 + j) * self.width + self.x as usize + x0;
                    // A full group is one fixed-size store, not a call to memmove.
                    if n == LANES {
                        self.out[row..row + LANES].copy_from_slice(&rgb);
                    } else {
                        for (p, v) in self.out[row..row + n].iter_mut().zip(rgb) {
                            *p = v;
                        }
                    }
                }
                x0 += LANES;
            }
            gy0 += LANES;
        }
    }

    /// [`Refiner::fill_with`] for a square whose rows are `COLS` pixels, half
    /// a packet or less: as many rows a packet as fit, each lane taking
    /// the same operations as in a packet of one row, so the same colours
    /// (small squares are most of the fills in glass and mirrors).
    #[inline(always)]
    fn fill_rows_packed<R: Real, const N: usize, S: Shade<N>, const COLS: usize>(&mut self, r: Square, c: [[f32; N]; 4], shade: S, [inv_w, inv_h]: [f32; 2]) {
        let (rows, cols) = (self.fill_rows(r), COLS);
        let per_packet = LANES / cols;
        let fx = R::gather(|i| (i % cols) as f32) * R::splat(inv_w);
        let mut gy = rows.start;
        while gy < rows.end {
            let n_rows = (rows.end - gy).min(per_packet);
            // Spare lanes repeat the last row; they are not stored.
            let fy = R::gather(|i| ((gy + (i / cols).min(n_rows - 1)) - r.y0 as usize) as f32 * inv_h);
            let mut channels = [fx; N];
            for k in 0..N {
                let left = R::splat(c[0][k]) + R::splat(c[2][k] - c[0][k]) * fy;
                let right = R::splat(c[1][k]) + R::splat(c[3][k] - c[1][k]) * fy;
                channels[k] = left + (right - left) * fx;
            }
            let rgb = shade.shade(&channels);
            let x = self.x as usize + r.x0 as usize;
            for (i, &v) in rgb.iter().enumerate().take(n_rows * cols) {
                self.out[(gy + i / cols) * self.width + x + i % cols] = v;
            }
            gy += n_rows;
        }
    }
}

/// What a fill makes of its interpolated channels: eight packed colours.
trait Shade<const N: usize> {
    fn shade<R: Real>(&self, channels: &[R; N]) -> [u32; LANES];
}

/// Encoded red, green and blue, as they are.
struct BilinearShade;

impl Shade<3> for BilinearShade {
    #[inline(always)]
    fn shade<R: Real>(&self, ch: &[R; 3]) -> [u32; LANES] {
        round_and_pack(ch[0], ch[1], ch[2])
    }
}

/// Red, green and blue on either checker colour, chosen by the cell at the
/// plane coordinates the last three channels give (numerators, denominator).
struct CheckerShade {
    /// The checker's cells per unit.
    inv_scale: f32,
}

impl Shade<9> for CheckerShade {
    #[inline(always)]
    fn shade<R: Real>(&self, ch: &[R; 9]) -> [u32; LANES] {
        let inv_d_n = R::splat(1.0) / ch[8];
        let local = V3::new(ch[6] * inv_d_n, ch[7] * inv_d_n, R::splat(0.0));
        let (second, _) = checker_cell(local, R::splat(self.inv_scale));
        let c = checker_color(second, V3::new(ch[0], ch[1], ch[2]), V3::new(ch[3], ch[4], ch[5]));
        round_and_pack(c.x, c.y, c.z)
    }
}

/// Encoded channel values rounded and packed as `0x00RRGGBB`, lane by lane
/// (the sum is exact in `f32`: it is below 2^24).
#[inline(always)]
fn round_and_pack<R: Real>(r: R, g: R, b: R) -> [u32; LANES] {
    let half = R::splat(0.5);
    let packed = (r + half).floor() * R::splat(65536.0) + (g + half).floor() * R::splat(256.0) + (b + half).floor();
    packed.value_as_bits().to_array().map(f32::to_bits)
}
