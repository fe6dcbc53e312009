//! One block of a band, refined level by level (thesis `checkSquare`): its
//! square corners traced, then every square filled or split into four, the
//! new corners of a level traced together, down to single pixels.

use super::scratch::{Queued, Scratch, Square};
use super::{classify, edge_agrees, mean_rgb, weak_varies, Fill, Settings, GRID, POINT_MARK};
use crate::features::Sample;
use crate::simd::{Real, LANES};
use crate::tracer::{Layer, Stats, Tracer};

/// Corner coordinates along one axis of a block, into `out`: multiples of
/// the square size, and the block's last point; their number. (A plain
/// loop: iterator chains here cost about 2 % of a cheap frame's instructions.)
fn corners(extent: usize, square: usize, out: &mut [u8; GRID]) -> usize {
    let (mut n, mut c) = (0, 0);
    while c < extent {
        out[n] = c as u8;
        (n, c) = (n + 1, c + square);
    }
    out[n] = extent as u8;
    n + 1
}

/// The squares along one axis from its `n` corners: consecutive pairs (one
/// degenerate square `(0, 0)` for a block one pixel wide).
fn spans(corners: &[u8; GRID], n: usize) -> impl Iterator<Item = (u8, u8)> + '_ {
    (0..n.max(2) - 1).map(move |i| (corners[i], corners[(i + 1).min(n - 1)]))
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
        // Level 0: the corners of every square, in tiles of two rows by
        // half a packet of columns (past the carried column, traced
        // already), so that a packet's rays start close together.
        let (mut xs, mut ys) = ([0; GRID], [0; GRID]);
        let (nx, ny) = (corners(grid_w, square, &mut xs), corners(grid_h, square, &mut ys));
        let mut n_todo = 0;
        let first = (carried as usize).min(nx - 1);
        for rows in ys[..ny].chunks(2) {
            for cols in xs[first..nx].chunks(LANES / 2) {
                for &gy in rows {
                    for &gx in cols {
                        s.want(gx as usize, gy as usize, &mut n_todo);
                    }
                }
            }
        }
        let mut n_squares = 0;
        for (y0, y1) in spans(&ys, ny) {
            for (x0, x1) in spans(&xs, nx) {
                let square = Square { x0, y0, x1, y1 };
                s.squares[n_squares] = Queued { square, weak_from: square };
                n_squares += 1;
            }
        }
        // Trace a level's points, then fill or split its squares, until every
        // square is filled or down to pixels. With a weak layer, the points
        // after level 0 may trace the strong layer only.
        let layered = self.tracer.limits().weak_below > 0.0 && square > 1;
        let mut level0 = true;
        loop {
            self.trace::<R>(s, n_todo, !level0 && layered, stats);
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
        let limits = self.tracer.limits();
        // Only a weak layer with a spread to split at can split a square.
        let weak_splits = limits.weak_below > 0.0 && limits.weak_spread.is_finite();
        for i in 0..n {
            let Queued { square: r, weak_from } = s.squares[i];
            let (w, h) = ((r.x1 - r.x0) as usize, (r.y1 - r.y0) as usize);
            if w <= 1 && h <= 1 {
                continue;
            }
            let at = |x: u8, y: u8| &s.samples[y as usize * GRID + x as usize];
            let c = [at(r.x0, r.y0), at(r.x1, r.y0), at(r.x0, r.y1), at(r.x1, r.y1)];
            let span = w.max(h) as u32;
            // Only corners traced in full know their weak layer.
            let weak_split = weak_splits && weak_from == r && weak_varies(limits.weak_spread, c, span);
            match if weak_split { Fill::Split } else { classify(self.settings.rule, self.settings.spans, c, span) } {
                Fill::Flat => self.fill_flat(r, c[0].rgb),
                Fill::Bilinear => self.fill_bilinear::<R>(r, c),
                Fill::Textured => self.fill_textured::<R>(r, c),
                Fill::Split => {
                    let means = self.edge_means(r, c);
                    let weak_from = (!weak_split).then_some(weak_from);
                    self.split(s, r, weak_from, means, &mut n_next, &mut n_todo);
                }
            }
        }
        // Only the squares queued: swapping the whole arrays would move 68 KB.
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
    /// `mean`) and the centre. Their weak layer comes from the corners of
    /// `weak_from`, or with `None` from their whole trees.
    #[inline(always)]
    fn split(&mut self, s: &mut Scratch, r: Square, weak_from: Option<Square>, mean: [Option<u32>; 4], n_next: &mut usize, n_todo: &mut usize) {
        let (w, h) = (r.x1 - r.x0, r.y1 - r.y0);
        let mx = if w >= 2 { Some((r.x0 + r.x1) / 2) } else { None };
        let my = if h >= 2 { Some((r.y0 + r.y1) / 2) } else { None };
        // Top, left, right and bottom edge midpoints.
        let mids = [mx.map(|x| (x, r.y0)), my.map(|y| (r.x0, y)), my.map(|y| (r.x1, y)), mx.map(|x| (x, r.y1))];
        let xs = [(r.x0, mx.unwrap_or(r.x1)), (mx.unwrap_or(r.x1), r.x1)];
        let ys = [(r.y0, my.unwrap_or(r.y1)), (my.unwrap_or(r.y1), r.y1)];
        for (y0, y1) in ys.into_iter().take(1 + my.is_some() as usize) {
            for (x0, x1) in xs.into_iter().take(1 + mx.is_some() as usize) {
                let square = Square { x0, y0, x1, y1 };
                s.next[*n_next] = Queued { square, weak_from: weak_from.unwrap_or(square) };
                *n_next += 1;
            }
        }
        for (at, mean) in mids.into_iter().zip(mean) {
            match (at, mean) {
                (Some((x, y)), Some(rgb)) => self.put(x as usize, y as usize, rgb),
                (Some((x, y)), None) => s.want_layer(x as usize, y as usize, n_todo, weak_from),
                (None, _) => {}
            }
        }
        if let (Some(x), Some(y)) = (mx, my) {
            s.want_layer(x as usize, y as usize, n_todo, weak_from);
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
    /// samples: their whole ray trees, or with `layered` (a refinement level
    /// of a layered fill) the whole trees of those queued so and the strong
    /// layer of the rest, their weak one taken bilinearly from the corners
    /// of the square each was queued with.
    #[inline(always)]
    fn trace<R: Real>(&self, s: &mut Scratch, n: usize, layered: bool, stats: &mut Stats) {
        if n == 0 {
            return;
        }
        let Scratch { samples, todo, weak_from, order, points, weak, .. } = s;
        // On a layered level, the whole trees first, then the strong layers,
        // each in queue order.
        let mut n_full = n;
        let order: &[u16] = if layered {
            n_full = 0;
            for &i in todo[..n].iter().filter(|&&i| weak_from[i as usize].is_none()) {
                order[n_full] = i;
                n_full += 1;
            }
            for (k, (&i, from)) in todo[..n].iter().filter_map(|i| Some((i, weak_from[*i as usize]?))).enumerate() {
                weak[k] = weak_at(samples, from, i as usize % GRID, i as usize / GRID);
                order[n_full + k] = i;
            }
            &order[..n]
        } else {
            &todo[..n]
        };
        for (p, &i) in points[..n].iter_mut().zip(order) {
            let (gx, gy) = (i as usize % GRID, i as usize / GRID);
            *p = ((self.x as usize + gx) as u16, (self.y as usize + gy) as u16);
        }
        // One call site: the tracer is inlined here, once per instruction set.
        // Samples go straight to their grid points.
        for (range, layer) in [(0..n_full, Layer::Full), (n_full..n, Layer::Strong(&weak[..n - n_full]))] {
            self.tracer.trace_in::<R>(&points[range.clone()], layer, samples, &order[range], stats);
        }
    }
}

/// The weak layer's colour at grid point `(gx, gy)`: bilinear between the
/// corners of square `from` in `samples`, which holds the point.
fn weak_at(samples: &[Sample], from: Square, gx: usize, gy: usize) -> [f32; 3] {
    let between = |g: usize, a: u8, b: u8| if b > a { (g - a as usize) as f32 / (b - a) as f32 } else { 0.0 };
    let (fx, fy) = (between(gx, from.x0, from.x1), between(gy, from.y0, from.y1));
    let at = |x: u8, y: u8| samples[y as usize * GRID + x as usize].weak;
    let c = [at(from.x0, from.y0), at(from.x1, from.y0), at(from.x0, from.y1), at(from.x1, from.y1)];
    // `a (1 - f) + b f` is exactly `a` at 0 and `b` at 1, so two squares
    // sharing an edge give its points the same colour.
    let lerp = |a: f32, b: f32, f: f32| a * (1.0 - f) + b * f;
    core::array::from_fn(|k| lerp(lerp(c[0][k], c[1][k], fx), lerp(c[2][k], c[3][k], fx), fy))
}
