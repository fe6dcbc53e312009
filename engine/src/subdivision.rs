//! Adaptive subdivision of the image (thesis ch. 3.4, `checkSquare`).
//!
//! The frame is cut into squares of `square` pixels that overlap: neighbours
//! share their corner pixels. Only corners are traced at first; a square whose
//! corners agree is filled without tracing, one whose corners disagree is split
//! into four (tracing its edge midpoints and centre), down to single pixels.
//! In that last split the improved rule traces an edge midpoint only where
//! the edge's two ends disagree; elsewhere the pixel is their mean.
//! A fill writes its square without the right and bottom edges, which the
//! next square fills, so each pixel is written once.
//! Squares at the right and bottom edge of a frame whose size is not a multiple
//! of the square size are narrower; the same rule handles them.
//!
//! Work is done per band of rows (the unit the caller parallelises), and within
//! a band per block of `block × block` pixels, left to right. A block keeps its
//! traced points in a grid; the column it shares with the next block is carried
//! over, so within a band no point is traced twice. The row a band shares with
//! the band below is traced by both (they run in parallel). Subdivision goes
//! level by level: all points a level needs are traced as one list, so packets
//! of eight rays stay full.

use crate::color::encode;
use crate::simd::{Real, LANES};
use crate::tracer::{checker, Sample, Stats, Tracer};
use crate::vec::V3;
use crate::{InLanes, Isa};

/// The thesis square size: its measured best balance of speed and detail.
pub const DEFAULT_SQUARE: u32 = 8;
/// Largest square size accepted.
pub const MAX_SQUARE: u32 = 64;
/// Target side of a block; a block holds whole squares.
const BLOCK_TARGET: u32 = 64;
/// Target height of a band (a block is as high as its band).
const BAND_TARGET: u32 = 32;
/// Side of the point grid of the largest block.
const GRID: usize = BLOCK_TARGET as usize + 1;

/// Which corner properties must agree for a square to be filled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// Thesis ch. 3.4: equal colours fill flat; else equal object ids along the
    /// ray path and equal light states fill by bilinear interpolation.
    Thesis,
    /// The thesis rule split in two. Hard features (objects along the path,
    /// shadows of opaque objects and texture cells at every hit) must agree
    /// even when the colours are equal, down to single pixels; soft ones
    /// (terminators, highlights and nearness to them, faint shadows cast
    /// through glass only, at every hit) down to [`SOFT_SPAN`]. Where only
    /// the primary hit's texture cell differs, the texture is evaluated per
    /// pixel instead of splitting (thesis ch. 4
    /// names texture detail and small highlights between corners as what its
    /// rule loses).
    Improved,
}

/// What to do with a square, given its corners.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fill {
    Flat,
    Bilinear,
    /// Bilinear light, the primary hit's texture evaluated per pixel.
    Textured,
    Split,
}

/// Largest square side, in pixels, that the improved rule fills across a
/// soft feature (the terminator of a light, the edge of a highlight or of
/// the area near one): diffuse and specular terms fade smoothly across them,
/// so bilinear light there is within a step or two, while tracing such edges
/// pixel by pixel takes many points.
pub const SOFT_SPAN: u32 = 2;

/// The refinement rule: how a square with corners `c` and longer side `span`
/// pixels is completed.
#[inline(always)]
pub fn classify(rule: Rule, c: [&Sample; 4], span: u32) -> Fill {
    let same = |f: fn(&Sample) -> u32| c.iter().all(|s| f(s) == f(c[0]));
    match rule {
        Rule::Thesis if same(|s| s.rgb) => Fill::Flat,
        Rule::Thesis if same(|s| s.ids) && same(|s| s.lights) => Fill::Bilinear,
        Rule::Thesis => Fill::Split,
        Rule::Improved => {
            let (hard, soft) = (same(|s| s.ids) && same(|s| s.detail), same(|s| s.soft));
            match (hard && (soft || span <= SOFT_SPAN), same(|s| s.cell), same(|s| s.rgb)) {
                (false, _, _) => Fill::Split,
                (true, true, true) => Fill::Flat,
                (true, true, false) => Fill::Bilinear,
                // Same object all round (the ids agree), in other cells.
                (true, false, _) => Fill::Textured,
            }
        }
    }
}

/// For the improved rule, whether the pixel between corners `a` and `b`, two
/// pixels apart on the edge of a square being split into single pixels, is
/// their mean instead of traced. They must agree on everything the rule
/// compares at that size: the bet the rule makes on a square whose corners
/// agree, made on the one pixel between two of them.
#[inline(always)]
pub fn edge_agrees(rule: Rule, a: &Sample, b: &Sample) -> bool {
    rule == Rule::Improved && a.ids == b.ids && a.detail == b.detail && a.cell == b.cell
}

/// The mean of two packed colours, channel by channel, rounded up.
#[inline(always)]
fn mean_rgb(a: u32, b: u32) -> u32 {
    (a | b) - (((a ^ b) & 0x00fe_fefe) >> 1)
}

/// How a frame is refined.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Settings {
    /// Square size in pixels, 1 ..= [`MAX_SQUARE`]; 1 traces every pixel.
    pub square: u32,
    pub rule: Rule,
    pub isa: Isa,
    /// Paint the points the subdivision traced in [`POINT_MARK`] instead of
    /// their colour: a picture of where the rule spends its rays.
    pub show_points: bool,
}

/// The colour of traced points when [`Settings::show_points`] is set.
pub const POINT_MARK: u32 = 0xff00ff;

impl Default for Settings {
    fn default() -> Self {
        Settings { square: DEFAULT_SQUARE, rule: Rule::Improved, isa: Isa::detect(), show_points: false }
    }
}

impl Settings {
    fn square(&self) -> u32 {
        self.square.clamp(1, MAX_SQUARE)
    }
    /// Side of a block: the largest multiple of the square size up to 64.
    pub fn block(&self) -> u32 {
        let s = self.square();
        s * (BLOCK_TARGET / s).max(1)
    }
    /// Rows per band; every band but the last has this many: the largest
    /// multiple of the square size up to 32, so that a frame has enough
    /// bands to spread evenly over the threads (a 768-row frame has 24).
    pub fn band_height(&self) -> u32 {
        let s = self.square();
        s * (BAND_TARGET / s).max(1)
    }
    /// Number of bands of a frame `height` rows high.
    pub fn bands(&self, height: u32) -> u32 {
        height.div_ceil(self.band_height())
    }
}

/// A rectangle of the point grid, corners inclusive.
#[derive(Clone, Copy, Debug, Default)]
struct Rect {
    x0: u8,
    y0: u8,
    x1: u8,
    y1: u8,
}

/// Per-thread working memory for [`render_band`]; allocate once, reuse.
pub struct Scratch {
    samples: [Sample; GRID * GRID],
    /// `stamp[i] == generation` when grid point `i` is traced for this block.
    stamp: [u32; GRID * GRID],
    generation: u32,
    rects: [Rect; GRID * GRID],
    next: [Rect; GRID * GRID],
    /// Grid indices waiting to be traced, their pixel coordinates and results.
    todo: [u16; GRID * GRID],
    /// Every grid index traced for the current block (including the carried
    /// column), for the final pass.
    done: [u16; GRID * GRID],
    n_done: usize,
    points: [(u16, u16); GRID * GRID],
    traced: [Sample; GRID * GRID],
}

impl Scratch {
    pub fn new() -> Self {
        Scratch {
            samples: [Sample::default(); GRID * GRID],
            stamp: [0; GRID * GRID],
            generation: 0,
            rects: [Rect::default(); GRID * GRID],
            next: [Rect::default(); GRID * GRID],
            todo: [0; GRID * GRID],
            done: [0; GRID * GRID],
            n_done: 0,
            points: [(0, 0); GRID * GRID],
            traced: [Sample::default(); GRID * GRID],
        }
    }
}

impl Default for Scratch {
    fn default() -> Self {
        Self::new()
    }
}

/// One block being refined: its place in the frame and the band's pixels.
struct Block<'a> {
    tracer: &'a Tracer,
    settings: &'a Settings,
    /// Pixel of grid point (0, 0).
    x: u32,
    y: u32,
    /// Rows of the band slice (grid rows at or past it belong to the next band).
    rows: usize,
    width: usize,
    out: &'a mut [u32],
}

/// Renders band `band` (rows `band * band_height ..`) of the frame into `out`,
/// which holds exactly that band's rows, `tracer.width` pixels each.
pub fn render_band(tracer: &Tracer, settings: &Settings, band: u32, out: &mut [u32], scratch: &mut Scratch) -> Stats {
    /// One band, its fills in the lanes of the tracer's instruction set.
    struct Job<'a>(&'a Tracer, &'a Settings, u32, &'a mut [u32], &'a mut Scratch);
    impl InLanes for Job<'_> {
        type Output = Stats;
        #[inline(always)]
        fn run<R: Real>(self) -> Stats {
            render_band_in::<R>(self.0, self.1, self.2, self.3, self.4)
        }
    }
    settings.isa.run(Job(tracer, settings, band, out, scratch))
}

#[inline(always)]
fn render_band_in<R: Real>(tracer: &Tracer, settings: &Settings, band: u32, out: &mut [u32], scratch: &mut Scratch) -> Stats {
    let (w, h) = (tracer.width, tracer.height);
    let bh = settings.band_height();
    let y = band * bh;
    let rows = bh.min(h.saturating_sub(y)) as usize;
    debug_assert_eq!(out.len(), rows * w as usize, "band slice size");
    let mut stats = Stats::default();
    if rows == 0 || w == 0 {
        return stats;
    }
    let bw = settings.block();
    // Corner rows of this band's grid: up to the band's last row, or one past
    // it where the next band starts (the shared row, which single-pixel
    // squares do not need).
    let grid_h = if settings.square() == 1 { rows as u32 - 1 } else { bh.min(h - 1 - y) };
    let blocks = ((w - 1).div_ceil(bw)).max(1);
    let mut block = Block { tracer, settings, x: 0, y, rows, width: w as usize, out };
    for b in 0..blocks {
        block.x = b * bw;
        let grid_w = bw.min(w - 1 - block.x);
        let carried = b > 0;
        block.render::<R>(grid_w as usize, grid_h as usize, carried, scratch, &mut stats);
        if b + 1 < blocks {
            scratch.carry(bw as usize, grid_h as usize);
        }
    }
    stats
}

impl Scratch {
    /// Moves the traced points of grid column `col` to column 0, stamped for
    /// the next block.
    fn carry(&mut self, col: usize, grid_h: usize) {
        let next = self.generation + 1;
        self.n_done = 0;
        for gy in 0..=grid_h {
            let (from, to) = (gy * GRID + col, gy * GRID);
            if self.stamp[from] == self.generation {
                self.samples[to] = self.samples[from];
                self.stamp[to] = next;
                self.done[self.n_done] = to as u16;
                self.n_done += 1;
            }
        }
    }
}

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

impl Block<'_> {
    #[inline(always)]
    fn render<R: Real>(&mut self, grid_w: usize, grid_h: usize, carried: bool, s: &mut Scratch, stats: &mut Stats) {
        s.generation += 1;
        debug_assert!(!carried || s.stamp[0] == s.generation, "carried column is stamped");
        if !carried {
            s.n_done = 0;
        }
        let square = self.settings.square() as usize;
        // Level 0: the corners of every square.
        let mut n_todo = 0;
        for gy in corners(grid_h, square) {
            for gx in corners(grid_w, square) {
                s.want(gx, gy, &mut n_todo);
            }
        }
        self.trace(s, n_todo, stats);
        let mut n_rects = 0;
        for (y0, y1) in spans(grid_h, square) {
            for (x0, x1) in spans(grid_w, square) {
                s.rects[n_rects] = Rect { x0: x0 as u8, y0: y0 as u8, x1: x1 as u8, y1: y1 as u8 };
                n_rects += 1;
            }
        }
        // Refine level by level until every square is filled or down to pixels.
        while n_rects > 0 {
            let mut n_next = 0;
            let mut n_todo = 0;
            for i in 0..n_rects {
                let r = s.rects[i];
                let (w, h) = ((r.x1 - r.x0) as usize, (r.y1 - r.y0) as usize);
                if w <= 1 && h <= 1 {
                    continue;
                }
                let at = |x: u8, y: u8| &s.samples[y as usize * GRID + x as usize];
                let c = [at(r.x0, r.y0), at(r.x1, r.y0), at(r.x0, r.y1), at(r.x1, r.y1)];
                match classify(self.settings.rule, c, w.max(h) as u32) {
                    Fill::Flat => self.fill_flat(r, c[0].rgb),
                    Fill::Bilinear => self.fill_bilinear::<R>(r, c),
                    Fill::Textured => self.fill_textured::<R>(r, c),
                    Fill::Split => {
                        let mx = if w >= 2 { Some((r.x0 + r.x1) / 2) } else { None };
                        let my = if h >= 2 { Some((r.y0 + r.y1) / 2) } else { None };
                        // The children's new corners: the edge midpoints
                        // (top, left, right, bottom) and the centre.
                        let mids = [mx.map(|x| (x, r.y0)), my.map(|y| (r.x0, y)), my.map(|y| (r.x1, y)), mx.map(|x| (x, r.y1))];
                        // Into single pixels: each edge midpoint between
                        // agreeing corners is their mean, not traced.
                        let mut mean = [None; 4];
                        if w <= 2 && h <= 2 {
                            for (m, (a, b)) in mean.iter_mut().zip([(0, 1), (0, 2), (1, 3), (2, 3)]) {
                                if edge_agrees(self.settings.rule, c[a], c[b]) {
                                    *m = Some(mean_rgb(c[a].rgb, c[b].rgb));
                                }
                            }
                        }
                        let xs = [(r.x0, mx.unwrap_or(r.x1)), (mx.unwrap_or(r.x1), r.x1)];
                        let ys = [(r.y0, my.unwrap_or(r.y1)), (my.unwrap_or(r.y1), r.y1)];
                        for (y0, y1) in ys.into_iter().take(1 + my.is_some() as usize) {
                            for (x0, x1) in xs.into_iter().take(1 + mx.is_some() as usize) {
                                s.next[n_next] = Rect { x0, y0, x1, y1 };
                                n_next += 1;
                            }
                        }
                        for (at, mean) in mids.into_iter().zip(mean) {
                            match (at, mean) {
                                (Some((x, y)), Some(rgb)) => self.put(x as usize, y as usize, rgb),
                                (Some((x, y)), None) => s.want(x as usize, y as usize, &mut n_todo),
                                (None, _) => {}
                            }
                        }
                        if let (Some(x), Some(y)) = (mx, my) {
                            s.want(x as usize, y as usize, &mut n_todo);
                        }
                    }
                }
            }
            self.trace(s, n_todo, stats);
            // Only the squares queued: swapping the whole arrays would move 34 KB.
            s.rects[..n_next].copy_from_slice(&s.next[..n_next]);
            n_rects = n_next;
        }
        // Traced points always show their own colour, over any fill.
        for &i in &s.done[..s.n_done] {
            let rgb = if self.settings.show_points { POINT_MARK } else { s.samples[i as usize].rgb };
            self.put(i as usize % GRID, i as usize / GRID, rgb);
        }
    }

    /// Writes the pixel of grid point `(gx, gy)`, if it is in this band.
    #[inline(always)]
    fn put(&mut self, gx: usize, gy: usize, rgb: u32) {
        if gy < self.rows {
            self.out[gy * self.width + self.x as usize + gx] = rgb;
        }
    }

    /// Traces the `n` grid points queued in `s.todo` and stores their samples.
    fn trace(&self, s: &mut Scratch, n: usize, stats: &mut Stats) {
        if n == 0 {
            return;
        }
        for (p, &i) in s.points[..n].iter_mut().zip(&s.todo[..n]) {
            let (gx, gy) = (i as usize % GRID, i as usize / GRID);
            *p = ((self.x as usize + gx) as u16, (self.y as usize + gy) as u16);
        }
        self.tracer.trace(self.settings.isa, &s.points[..n], &mut s.traced[..n], stats);
        for (&i, t) in s.todo[..n].iter().zip(&s.traced[..n]) {
            s.samples[i as usize] = *t;
        }
    }

    /// The grid rows a fill of `r` writes: its own, up to the next square's
    /// (the shared edge is that square's), and only those in this band.
    fn rows(&self, r: Rect) -> core::ops::Range<usize> {
        let last = self.y as usize + r.y1 as usize + 1 == self.tracer.height as usize;
        let y_end = if last || r.y1 == r.y0 { r.y1 } else { r.y1 - 1 };
        r.y0 as usize..(y_end as usize).min(self.rows - 1) + 1
    }

    /// The last grid column a fill of `r` writes: like [`Block::rows`], the
    /// right edge belongs to the next square, except at the frame's edge.
    /// Each pixel is filled once, which keeps the fills short (8, not 9, pixels
    /// a row for square 8: one packet of lanes for the textured fill).
    fn last_column(&self, r: Rect) -> usize {
        let last = self.x as usize + r.x1 as usize + 1 == self.width;
        (if last || r.x1 == r.x0 { r.x1 } else { r.x1 - 1 }) as usize
    }

    fn fill_flat(&mut self, r: Rect, rgb: u32) {
        let x_end = self.last_column(r);
        for gy in self.rows(r) {
            let row = gy * self.width + self.x as usize;
            self.out[row + r.x0 as usize..=row + x_end].fill(rgb);
        }
    }

    /// Bilinear interpolation of the corners' encoded colours.
    #[inline(always)]
    fn fill_bilinear<R: Real>(&mut self, r: Rect, c: [&Sample; 4]) {
        let corners = c.map(|s| crate::color::unpack(s.rgb).map(|v| v as f32));
        self.fill_with::<R, 3, Plain>(r, corners, Plain);
    }

    /// The checker re-evaluated per pixel from perspective-correct texture
    /// coordinates over bilinear light: each corner is shaded and encoded on
    /// both colours of the checker (`base ∘ factor + rest`), and the pixel's
    /// cell picks which of the two interpolated colours it shows.
    #[inline(always)]
    fn fill_textured<R: Real>(&mut self, r: Rect, c: [&Sample; 4]) {
        let Some(tex) = self.tracer.checker(c[0].object) else {
            return self.fill_bilinear::<R>(r, c);
        };
        // Lane k: corner k % 4 on checker colour k / 4.
        let second = R::gather(|k| (k / 4) as f32).gt(R::splat(0.5));
        let base = V3::<R>::select(second, V3::splat(tex.color2), V3::splat(tex.color));
        let factor = V3::<R>::new(R::gather(|k| c[k % 4].base_factor[0]), R::gather(|k| c[k % 4].base_factor[1]), R::gather(|k| c[k % 4].base_factor[2]));
        let rest = V3::<R>::new(R::gather(|k| c[k % 4].rest[0]), R::gather(|k| c[k % 4].rest[1]), R::gather(|k| c[k % 4].rest[2]));
        let lin = (base.mul_v(factor) + rest) * R::splat(self.tracer.fade());
        let encoded = [encode(lin.x), encode(lin.y), encode(lin.z)];
        // Channels: red, green, blue on either checker colour, then the
        // texture coordinates over depth and 1 / depth.
        let corners: [[f32; 10]; 4] = core::array::from_fn(|i| {
            let e = |k: usize, j: usize| encoded[k][i + j] as f32;
            let (q, w) = (c[i].texture_q, c[i].texture_w);
            [e(0, 0), e(1, 0), e(2, 0), e(0, 4), e(1, 4), e(2, 4), q[0], q[1], q[2], w]
        });
        self.fill_with::<R, 10, Checkered>(r, corners, Checkered { inv_scale: tex.inv_scale });
    }

    /// Interpolates `N` channels given at the corners `[c00, c10, c01, c11]`
    /// of `r` bilinearly over the pixels its fill writes, eight at a time,
    /// and stores the colours `shade` makes of them. (No vector code in
    /// closures here: a closure does not get the caller's instruction set.)
    #[inline(always)]
    fn fill_with<R: Real, const N: usize, S: Shade<N>>(&mut self, r: Rect, c: [[f32; N]; 4], shade: S) {
        let (w, h) = ((r.x1 - r.x0) as f32, (r.y1 - r.y0) as f32);
        let (inv_w, inv_h) = (if w > 0.0 { 1.0 / w } else { 0.0 }, if h > 0.0 { 1.0 / h } else { 0.0 });
        let x_end = self.last_column(r);
        let lanes = R::gather(|i| i as f32);
        for gy in self.rows(r) {
            let fy = (gy - r.y0 as usize) as f32 * inv_h;
            let left: [f32; N] = core::array::from_fn(|k| c[0][k] + (c[2][k] - c[0][k]) * fy);
            let right: [f32; N] = core::array::from_fn(|k| c[1][k] + (c[3][k] - c[1][k]) * fy);
            let row = gy * self.width + self.x as usize;
            let mut x0 = r.x0 as usize;
            while x0 <= x_end {
                let fx = (lanes + R::splat((x0 - r.x0 as usize) as f32)) * R::splat(inv_w);
                let mut channels = [fx; N];
                for k in 0..N {
                    channels[k] = R::splat(left[k]) + R::splat(right[k] - left[k]) * fx;
                }
                let rgb = shade.shade(&channels);
                // A full group is one fixed-size store, not a call to memmove.
                let n = (x_end + 1 - x0).min(LANES);
                if n == LANES {
                    self.out[row + x0..row + x0 + LANES].copy_from_slice(&rgb);
                } else {
                    for (p, v) in self.out[row + x0..row + x0 + n].iter_mut().zip(rgb) {
                        *p = v;
                    }
                }
                x0 += LANES;
            }
        }
    }
}

/// What a fill makes of its interpolated channels: eight packed colours.
trait Shade<const N: usize> {
    fn shade<R: Real>(&self, channels: &[R; N]) -> [u32; LANES];
}

/// Encoded red, green and blue, as they are.
struct Plain;

impl Shade<3> for Plain {
    #[inline(always)]
    fn shade<R: Real>(&self, ch: &[R; 3]) -> [u32; LANES] {
        round_and_pack(ch[0], ch[1], ch[2])
    }
}

/// Red, green and blue on either checker colour, chosen by the cell of the
/// texture coordinates (over depth) and 1 / depth that follow.
struct Checkered {
    inv_scale: f32,
}

impl Shade<10> for Checkered {
    #[inline(always)]
    fn shade<R: Real>(&self, ch: &[R; 10]) -> [u32; LANES] {
        let inv_depth = ch[9].recip();
        let (parity, _) = checker(V3::new(ch[6] * inv_depth, ch[7] * inv_depth, ch[8] * inv_depth), R::splat(self.inv_scale));
        let odd = parity.gt(R::splat(0.5));
        round_and_pack(R::select(odd, ch[3], ch[0]), R::select(odd, ch[4], ch[1]), R::select(odd, ch[5], ch[2]))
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

impl Scratch {
    /// Queues grid point `(gx, gy)` for tracing unless it is traced already.
    fn want(&mut self, gx: usize, gy: usize, n: &mut usize) {
        let i = gy * GRID + gx;
        if self.stamp[i] != self.generation {
            self.stamp[i] = self.generation;
            self.todo[*n] = i as u16;
            *n += 1;
            self.done[self.n_done] = i as u16;
            self.n_done += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixed::List;
    use crate::frame::Frame;
    use crate::scene::Scene;
    use crate::timeline::Moment;

    fn sample(rgb: u32, ids: u32, lights: u32, detail: u32) -> Sample {
        Sample { rgb, ids, lights, detail, ..Sample::default() }
    }

    #[test]
    fn thesis_rule() {
        let a = sample(0x102030, 1, 1, 7);
        // Equal colours fill flat even across different objects.
        assert_eq!(classify(Rule::Thesis, [a, a, a, sample(0x102030, 2, 0, 0)].each_ref(), 8), Fill::Flat);
        // Same path and lights: bilinear; detail is ignored by the thesis rule.
        assert_eq!(classify(Rule::Thesis, [a, a, a, sample(0x405060, 1, 1, 9)].each_ref(), 8), Fill::Bilinear);
        assert_eq!(classify(Rule::Thesis, [a, a, a, sample(0x405060, 2, 1, 7)].each_ref(), 8), Fill::Split, "ids differ");
        assert_eq!(classify(Rule::Thesis, [a, a, a, sample(0x405060, 1, 2, 7)].each_ref(), 8), Fill::Split, "light states differ");
        assert_eq!(classify(Rule::Thesis, [a, a, a, sample(0x405060, 1, 2, 7)].each_ref(), 2), Fill::Split, "at any size");
    }

    #[test]
    fn improved_rule_also_needs_equal_detail() {
        let a = sample(0x102030, 1, 1, 7);
        assert_eq!(classify(Rule::Improved, [a, a, a, a].each_ref(), 8), Fill::Flat);
        assert_eq!(classify(Rule::Improved, [a, a, a, sample(0x405060, 1, 1, 7)].each_ref(), 8), Fill::Bilinear);
        assert_eq!(classify(Rule::Improved, [a, a, a, sample(0x102030, 1, 1, 8)].each_ref(), 8), Fill::Split, "equal colours, other hard detail");
        assert_eq!(classify(Rule::Improved, [a, a, a, sample(0x102030, 1, 1, 8)].each_ref(), 1), Fill::Split, "hard detail at any size");
        assert_eq!(classify(Rule::Improved, [a, a, a, sample(0x102030, 2, 1, 7)].each_ref(), 8), Fill::Split, "equal colours, other object");
        let other_cell = Sample { cell: 5, ..a };
        assert_eq!(classify(Rule::Improved, [a, a, other_cell, a].each_ref(), 8), Fill::Textured, "same object, other texture cell");
        assert_eq!(classify(Rule::Thesis, [a, a, other_cell, a].each_ref(), 8), Fill::Flat, "the thesis rule sees equal colours");
    }

    #[test]
    fn improved_rule_resolves_soft_features_to_soft_span() {
        let a = sample(0x102030, 1, 1, 7);
        let highlight = Sample { rgb: 0x405060, soft: 2, ..a };
        let near = Sample { soft: 4, ..a };
        for span in [SOFT_SPAN + 1, 8, 64] {
            assert_eq!(classify(Rule::Improved, [a, a, a, highlight].each_ref(), span), Fill::Split, "highlight edge, span {span}");
            assert_eq!(classify(Rule::Improved, [a, near, a, a].each_ref(), span), Fill::Split, "equal colours, span {span}");
        }
        for span in 1..=SOFT_SPAN {
            assert_eq!(classify(Rule::Improved, [a, a, a, highlight].each_ref(), span), Fill::Bilinear, "highlight edge, span {span}");
            assert_eq!(classify(Rule::Improved, [a, near, a, a].each_ref(), span), Fill::Flat, "equal colours, span {span}");
            let shadowed = Sample { detail: 9, ..highlight };
            assert_eq!(classify(Rule::Improved, [a, a, shadowed, a].each_ref(), span), Fill::Split, "hard and soft, span {span}");
        }
    }

    #[test]
    fn edge_midpoints_between_agreeing_corners_are_their_mean() {
        let a = sample(0x102030, 1, 1, 7);
        // Colours and soft features may differ (below SOFT_SPAN they fade smoothly).
        assert!(edge_agrees(Rule::Improved, &a, &Sample { rgb: 0x405060, soft: 3, lights: 2, ..a }));
        assert!(!edge_agrees(Rule::Improved, &a, &Sample { ids: 2, ..a }), "other objects");
        assert!(!edge_agrees(Rule::Improved, &a, &Sample { detail: 8, ..a }), "a shadow or a secondary cell between");
        assert!(!edge_agrees(Rule::Improved, &a, &Sample { cell: 5, ..a }), "another texture cell");
        assert!(!edge_agrees(Rule::Thesis, &a, &a), "the thesis rule traces every pixel of a split square");
        assert_eq!(mean_rgb(0x000000, 0x010203), 0x010102, "rounded up per channel");
        assert_eq!(mean_rgb(0xffffff, 0x000000), 0x808080);
        assert_eq!(mean_rgb(0xff00ff, 0x00ff00), 0x808080, "no carry between channels");
        assert_eq!(mean_rgb(0x123456, 0x123456), 0x123456);
    }

    fn thesis_frame(w: u32, h: u32) -> Frame<'static> {
        let moment = Moment { t: 0.0, shot: None, shot_time: 0.0, scene: Scene::thesis(), texts: List::new() };
        Frame::new(&moment, w, h)
    }

    fn render(frame: &Frame, square: u32, rule: Rule) -> (std::vec::Vec<u32>, Stats) {
        let settings = Settings { square, rule, ..Settings::default() };
        let mut out = std::vec![0xff00_0000; (frame.width() * frame.height()) as usize];
        let stats = frame.render(&settings, &mut out, &mut Scratch::new());
        (out, stats)
    }

    fn reference(frame: &Frame) -> std::vec::Vec<u32> {
        let settings = Settings { square: 1, ..Settings::default() };
        let mut out = std::vec![0xff00_0000; (frame.width() * frame.height()) as usize];
        let band_len = (settings.band_height() * frame.width()) as usize;
        for (band, rows) in out.chunks_mut(band_len).enumerate() {
            frame.render_reference_band(&settings, band as u32, rows);
        }
        out
    }

    #[test]
    fn square_one_is_exactly_the_reference_at_any_size() {
        for (w, h) in [(1, 1), (1, 9), (9, 1), (37, 23), (64, 64), (65, 66), (130, 70)] {
            let frame = thesis_frame(w, h);
            let (image, stats) = render(&frame, 1, Rule::Improved);
            assert!(image == reference(&frame), "{w}x{h}: square 1 differs from the reference");
            assert_eq!(stats.points, (w * h) as u64, "{w}x{h}: every pixel traced once");
        }
    }

    #[test]
    fn shown_points_are_the_traced_corners_over_the_same_fills() {
        let frame = thesis_frame(130, 70);
        let (image, stats) = render(&frame, 8, Rule::Improved);
        let settings = Settings { square: 8, show_points: true, ..Settings::default() };
        let mut marked = std::vec![0; image.len()];
        let marked_stats = frame.render(&settings, &mut marked, &mut Scratch::new());
        assert_eq!(marked_stats, stats, "the same points are traced");
        let n = marked.iter().filter(|&&p| p == POINT_MARK).count();
        assert!(n > 0 && n as u64 <= stats.points, "{n} marked pixels for {} traced points", stats.points);
        for (i, (&a, &b)) in marked.iter().zip(&image).enumerate() {
            assert!(a == b || a == POINT_MARK, "pixel {i}: {a:06x}, neither the image's {b:06x} nor the mark");
        }
        // Every square corner is traced.
        for y in (0..70).step_by(8) {
            for x in (0..130).step_by(8) {
                assert_eq!(marked[y * 130 + x], POINT_MARK, "corner ({x}, {y}) not marked");
            }
        }
    }

    #[test]
    fn every_pixel_is_written_at_odd_sizes() {
        for square in [2, 3, 8, 16, 64] {
            for (w, h) in [(1, 1), (2, 2), (1, 17), (17, 1), (37, 23), (65, 65), (129, 67)] {
                let (image, _) = render(&thesis_frame(w, h), square, Rule::Improved);
                let unwritten = image.iter().filter(|&&p| p >> 24 != 0).count();
                assert_eq!(unwritten, 0, "square {square}, {w}x{h}: {unwritten} pixels left unwritten");
            }
        }
    }

    #[test]
    fn corners_are_traced_once_within_a_band() {
        // One band (height <= 64), one square: exactly the 4 corners, plus any
        // refinement; a flat background frame needs no refinement at all.
        let moment = Moment { t: 0.0, shot: None, shot_time: 0.0, scene: Scene::default(), texts: List::new() };
        let frame = Frame::new(&moment, 17, 9);
        let (_, stats) = render(&frame, 8, Rule::Improved);
        // Corners at x = 0, 8, 16 and y = 0, 8: 3 x 2 points.
        assert_eq!(stats.points, 6);
        let frame = Frame::new(&moment, 200, 32);
        let (_, stats) = render(&frame, 8, Rule::Thesis);
        // One band. x: 0, 8, ..., 192, 199 (26 columns), y: 0, 8, 16, 24, 31
        // (5 rows); the column shared by neighbouring blocks is carried, not
        // retraced.
        assert_eq!(stats.points, 26 * 5);
        // Two bands: each traces the row they share (y = 32).
        let frame = Frame::new(&moment, 200, 64);
        let (_, stats) = render(&frame, 8, Rule::Thesis);
        assert_eq!(stats.points, 26 * (5 + 5));
    }
}
