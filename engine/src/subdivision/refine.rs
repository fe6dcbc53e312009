//! One block of a band, refined level by level (thesis `checkSquare`): its
//! square corners traced, then every square filled or split into four, the
//! new corners of a level traced together, down to single pixels.

use super::scratch::{Scratch, Square};
use super::{classify, edge_agrees, mean_rgb, Fill, Settings, GRID, POINT_MARK};
use crate::features::Sample;
use crate::simd::Real;
use crate::tracer::{Layer, Stats, Tracer};

/// Corner coordinates along one axis of a block: multiples of the square size,
/// and the block's last point.
fn corners(extent: usize, square: usize) -> impl Iterator<Item = usize> {
    (0..extent).step_by(square).chain(core::iter::once(extent))
}

/// Consecutive corner pairs: the squares along one axis (one degenerate span
/// `(0, 0)` for a block one pixel wide).
fn spans(extent: usize, square: usize) -> impl Iterator<Item = (usize, usize)> {
    let ends = corners(extent, square).skip(1).chain((extent == 0).then_some(0));
    corners(extent, square).zip(ends)
}

/// One block being refined: its place in the frame and the band's pixels.
pub(super) struct Refiner<'a> {
    pub(super) tracer: &'a Tracer,
    pub(super) settings: &'a Settings,
    /// Pixel of grid point (0, 0).
    pub(super) x: u32,
    pub(super) y: u32,
    /// Rows of the band slice (grid rows at or past it belong to the next band).
    pub(super) band_rows: usize,
    pub(super) width: usize,
    pub(super) out: &'a mut [u32],
}

impl Refiner<'_> {
    /// Refines the block of `grid_w × grid_h` grid steps at `(self.x,
    /// self.y)`; with `carried`, its first column is traced already.
    #[inline(always)]
    pub(super) fn render<R: Real>(&mut self, grid_w: usize, grid_h: usize, carried: bool, s: &mut Scratch, stats: &mut Stats) {
        s.begin_block(carried);
        let square = self.settings.square_side() as usize;
        // Level 0: the corners of every square.
        let mut n_todo = 0;
        for gy in corners(grid_h, square) {
            for gx in corners(grid_w, square) {
                s.want(gx, gy, &mut n_todo);
            }
        }
        let mut n_squares = 0;
        for (y0, y1) in spans(grid_h, square) {
            for (x0, x1) in spans(grid_w, square) {
                s.squares[n_squares] = Square { x0: x0 as u8, y0: y0 as u8, x1: x1 as u8, y1: y1 as u8 };
                n_squares += 1;
            }
        }
        // Trace a level's points, then fill or split its squares, until every
        // square is filled or down to pixels. With a weak layer, the points
        // after level 0 trace the strong layer only.
        let layered = self.tracer.limits().weak_below > 0.0 && square > 1;
        let mut level0 = true;
        loop {
            let grid = (!level0 && layered).then_some(Grid { square, w: grid_w, h: grid_h });
            self.trace::<R>(s, n_todo, grid, stats);
            level0 = false;
            if n_squares == 0 {
                break;
            }
            (n_squares, n_todo) = self.refine_level::<R>(s, n_squares);
        }
        // Traced points always show their own colour, over any fill.
        for &i in s.done() {
            let rgb = if self.settings.show_points { POINT_MARK } else { s.samples[i as usize].rgb };
            self.put(i as usize % GRID, i as usize / GRID, rgb);
        }
    }

    /// Fills or splits the first `n` squares of `s.squares`: the squares of
    /// the next level (in their place) and the number of points they queued.
    #[inline(always)]
    fn refine_level<R: Real>(&mut self, s: &mut Scratch, n: usize) -> (usize, usize) {
        let (mut n_next, mut n_todo) = (0, 0);
        for i in 0..n {
            let r = s.squares[i];
            let (w, h) = ((r.x1 - r.x0) as usize, (r.y1 - r.y0) as usize);
            if w <= 1 && h <= 1 {
                continue;
            }
            let at = |x: u8, y: u8| &s.samples[y as usize * GRID + x as usize];
            let c = [at(r.x0, r.y0), at(r.x1, r.y0), at(r.x0, r.y1), at(r.x1, r.y1)];
            match classify(self.settings.rule, self.settings.spans, c, w.max(h) as u32) {
                Fill::Flat => self.fill_flat(r, c[0].rgb),
                Fill::Bilinear => self.fill_bilinear::<R>(r, c),
                Fill::Textured => self.fill_textured::<R>(r, c),
                Fill::Split => {
                    let means = self.edge_means(r, c);
                    self.split(s, r, means, &mut n_next, &mut n_todo);
                }
            }
        }
        // Only the squares queued: swapping the whole arrays would move 34 KB.
        s.squares[..n_next].copy_from_slice(&s.next[..n_next]);
        (n_next, n_todo)
    }

    /// For a square `r` with corners `c` that splits into single pixels,
    /// the colour of each edge midpoint (top, left, right, bottom) that is
    /// the mean of agreeing ends instead of traced.
    #[inline(always)]
    fn edge_means(&self, r: Square, c: [&Sample; 4]) -> [Option<u32>; 4] {
        let mut mean = [None; 4];
        if r.x1 - r.x0 <= 2 && r.y1 - r.y0 <= 2 {
            for (m, (a, b)) in mean.iter_mut().zip([(0, 1), (0, 2), (1, 3), (2, 3)]) {
                if edge_agrees(self.settings.rule, c[a], c[b]) {
                    *m = Some(mean_rgb(c[a].rgb, c[b].rgb));
                }
            }
        }
        mean
    }

    /// Splits square `r` into its (up to four) children in `s.next`, and
    /// queues their new corners: the edge midpoints (except those given a
    /// `mean`) and the centre.
    #[inline(always)]
    fn split(&mut self, s: &mut Scratch, r: Square, mean: [Option<u32>; 4], n_next: &mut usize, n_todo: &mut usize) {
        let (w, h) = (r.x1 - r.x0, r.y1 - r.y0);
        let mx = if w >= 2 { Some((r.x0 + r.x1) / 2) } else { None };
        let my = if h >= 2 { Some((r.y0 + r.y1) / 2) } else { None };
        // Top, left, right and bottom edge midpoints.
        let mids = [mx.map(|x| (x, r.y0)), my.map(|y| (r.x0, y)), my.map(|y| (r.x1, y)), mx.map(|x| (x, r.y1))];
        let xs = [(r.x0, mx.unwrap_or(r.x1)), (mx.unwrap_or(r.x1), r.x1)];
        let ys = [(r.y0, my.unwrap_or(r.y1)), (my.unwrap_or(r.y1), r.y1)];
        for (y0, y1) in ys.into_iter().take(1 + my.is_some() as usize) {
            for (x0, x1) in xs.into_iter().take(1 + mx.is_some() as usize) {
                s.next[*n_next] = Square { x0, y0, x1, y1 };
                *n_next += 1;
            }
        }
        for (at, mean) in mids.into_iter().zip(mean) {
            match (at, mean) {
                (Some((x, y)), Some(rgb)) => self.put(x as usize, y as usize, rgb),
                (Some((x, y)), None) => s.want(x as usize, y as usize, n_todo),
                (None, _) => {}
            }
        }
        if let (Some(x), Some(y)) = (mx, my) {
            s.want(x as usize, y as usize, n_todo);
        }
    }

    /// Writes the pixel of grid point `(gx, gy)`, if it is in this band.
    #[inline(always)]
    pub(super) fn put(&mut self, gx: usize, gy: usize, rgb: u32) {
        if gy < self.band_rows {
            self.out[gy * self.width + self.x as usize + gx] = rgb;
        }
    }

    /// Traces the `n` grid points queued in `s.todo` and stores their
    /// samples: their whole ray trees, or with `grid` (a refinement level
    /// of a layered fill) their strong layer, the weak one taken bilinearly
    /// from the level-0 corners of the square of `grid` that holds them.
    #[inline(always)]
    fn trace<R: Real>(&self, s: &mut Scratch, n: usize, grid: Option<Grid>, stats: &mut Stats) {
        if n == 0 {
            return;
        }
        for (p, &i) in s.points[..n].iter_mut().zip(&s.todo[..n]) {
            let (gx, gy) = (i as usize % GRID, i as usize / GRID);
            *p = ((self.x as usize + gx) as u16, (self.y as usize + gy) as u16);
        }
        let layer = match grid {
            None => Layer::Full,
            Some(g) => {
                for (weak, &i) in s.weak[..n].iter_mut().zip(&s.todo[..n]) {
                    *weak = g.weak_at(&s.samples, i as usize % GRID, i as usize / GRID);
                }
                Layer::Strong(&s.weak[..n])
            }
        };
        self.tracer.trace_in::<R>(&s.points[..n], layer, &mut s.traced[..n], stats);
        for (&i, t) in s.todo[..n].iter().zip(&s.traced[..n]) {
            s.samples[i as usize] = *t;
        }
    }
}

/// The level-0 squares of a block of `w × h` grid steps, `square` pixels a side.
#[derive(Clone, Copy)]
struct Grid {
    square: usize,
    w: usize,
    h: usize,
}

impl Grid {
    /// The corners `(a, b)` of the square holding grid coordinate `g` along an
    /// axis `extent` steps long, and `g`'s place between them, 0 to 1. A
    /// coordinate on a corner belongs to the square it starts (the last one
    /// at the block's end); either square gives it the same weights there.
    fn between(&self, g: usize, extent: usize) -> (usize, usize, f32) {
        let i = if extent == 0 { 0 } else { (g / self.square).min((extent - 1) / self.square) };
        let (a, b) = (i * self.square, (i * self.square + self.square).min(extent));
        (a, b, if b > a { (g - a) as f32 / (b - a) as f32 } else { 0.0 })
    }

    /// The weak layer's colour at grid point `(gx, gy)`: bilinear between the
    /// level-0 corners of its square in `samples`.
    fn weak_at(&self, samples: &[Sample], gx: usize, gy: usize) -> [f32; 3] {
        let ((x0, x1, fx), (y0, y1, fy)) = (self.between(gx, self.w), self.between(gy, self.h));
        let at = |x: usize, y: usize| samples[y * GRID + x].weak;
        let c = [at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1)];
        // `a (1 - f) + b f` is exactly `a` at 0 and `b` at 1.
        let lerp = |a: f32, b: f32, f: f32| a * (1.0 - f) + b * f;
        core::array::from_fn(|k| lerp(lerp(c[0][k], c[1][k], fx), lerp(c[2][k], c[3][k], fx), fy))
    }
}
