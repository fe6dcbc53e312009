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
//! [`Settings`] also carries the knobs of cost against error ([`Spans`],
//! [`Limits`]); [`LADDER`] orders measured combinations of them by error.
//!
//! - `band`: the bands of rows a frame is cut into;
//! - `refine`: one block, level by level ([`render_band`] runs the blocks of a band);
//! - `fill`: the flat, bilinear and textured fills;
//! - `scratch`: the per-thread working memory.

mod band;
mod fill;
mod refine;
mod scratch;
#[cfg(test)]
mod tests;

use crate::features::Sample;
use crate::simd::Real;
use crate::tracer::{Limits, Stats, Tracer};
use crate::{InLanes, Isa};
use refine::Refiner;
pub use band::{Band, Bands};
pub use scratch::Scratch;

/// The thesis square size: its measured best balance of speed and detail.
pub const DEFAULT_SQUARE: u32 = 8;
/// Largest square size accepted.
pub const MAX_SQUARE: u32 = 64;
/// Target side of a block; a block holds whole squares.
const BLOCK_TARGET: u32 = 64;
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
    /// the texture cell of the textured node differs (the primary hit, or
    /// the floor in a mirror or through glass), the texture is evaluated per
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
    /// Bilinear light, the textured node's checker evaluated per pixel.
    Textured,
    Split,
}

/// Largest square side, in pixels, that the improved rule fills across a
/// soft feature (the terminator of a light, the edge of a highlight or of
/// the area near one): diffuse and specular terms fade smoothly across them,
/// so bilinear light there is within a step or two, while tracing such edges
/// pixel by pixel takes many points.
pub const SOFT_SPAN: u32 = 2;
/// Largest square side the improved rule fills across a hard feature: 1,
/// they are resolved to the pixel.
pub const HARD_SPAN: u32 = 1;

/// The spans the improved rule resolves features to: a square whose longer
/// side is at most `hard` (`soft`) pixels is filled even where its corners
/// differ in hard (soft) features. Larger spans trade error for points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Spans {
    pub hard: u32,
    pub soft: u32,
    /// Longest side of a square whose textured fill follows rays that bent
    /// at a sphere (the floor through glass); 0 splits such squares, as
    /// their corners' cells differ. Rays that met only planes are always
    /// followed: there the fill is exact.
    pub curved: u32,
}

impl Default for Spans {
    fn default() -> Self {
        Spans { hard: HARD_SPAN, soft: SOFT_SPAN, curved: 0 }
    }
}

/// The refinement rule: how a square with corners `c` and longer side `span`
/// pixels is completed.
#[inline(always)]
pub fn classify(rule: Rule, spans: Spans, c: [&Sample; 4], span: u32) -> Fill {
    let same = |f: fn(&Sample) -> u32| c.iter().all(|s| f(s) == f(c[0]));
    match rule {
        Rule::Thesis if same(|s| s.rgb) => Fill::Flat,
        Rule::Thesis if same(|s| s.ids) && same(|s| s.lights) => Fill::Bilinear,
        Rule::Thesis => Fill::Split,
        Rule::Improved => {
            let one_object = same(|s| s.ids) && same(|s| s.detail);
            // Same objects all round (the ids agree), the textured node in
            // other cells: a hard feature only where the fill cannot follow.
            let textured = one_object && !same(|s| s.cell);
            let hard = (one_object && (!textured || texture_follows(spans, c, span))) || span <= spans.hard;
            let soft = same(|s| s.soft) || span <= spans.soft;
            match (hard && soft, textured, same(|s| s.rgb)) {
                (false, _, _) => Fill::Split,
                (true, true, _) => Fill::Textured,
                (true, false, true) => Fill::Flat,
                (true, false, false) => Fill::Bilinear,
            }
        }
    }
}

/// Most checker cells per pixel, over a square's corners, at which the
/// textured fill follows rays that bent at a sphere on their way: there the
/// interpolated rays drift from the traced ones, and where the checker is
/// strongly minified (near the horizon) a small drift picks another cell.
pub const CURVED_CELLS_PER_PIXEL: f32 = 0.25;

/// Whether the textured fill may follow the rays of corners `c` of a square
/// of side `span` to their textured node: always where the paths meet only
/// planes (the rays of a camera, or of its mirror image, are exact), else up
/// to `spans.curved` and where the node's cells change slowly enough.
#[inline(always)]
pub fn texture_follows(spans: Spans, c: [&Sample; 4], span: u32) -> bool {
    !c.iter().any(|s| s.texture_curved)
        || span <= spans.curved
            && (0..2).all(|k| {
                let (lo, hi) = c.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), s| (lo.min(s.texture_cells[k]), hi.max(s.texture_cells[k])));
                hi - lo <= CURVED_CELLS_PER_PIXEL * span as f32
            })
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

/// Smallest square side the layered fill splits where its weak layer
/// varies: squares of 2 pixels interpolate it, as they would a soft feature.
pub const WEAK_SPAN: u32 = 2;

/// For a layered fill, whether a square with corners `c` (their whole trees
/// traced) and longer side `span` pixels is split because its weak layer's
/// linear colour differs by more than `spread` in a channel: the thesis'
/// equal-colour bet, made on the weak layer apart from the features of the
/// strong one (faint reflections are smooth, but not over 8 pixels).
#[inline(always)]
pub fn weak_varies(spread: f32, c: [&Sample; 4], span: u32) -> bool {
    span > WEAK_SPAN
        && (0..3).any(|k| {
            let (lo, hi) = c.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), s| (lo.min(s.weak[k]), hi.max(s.weak[k])));
            hi - lo > spread
        })
}

/// The mean of two packed colours, channel by channel, rounded up.
#[inline(always)]
fn mean_rgb(a: u32, b: u32) -> u32 {
    (a | b) - (((a ^ b) & 0x00fe_fefe) >> 1)
}

/// How a frame is refined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Square size in pixels, 1 ..= [`MAX_SQUARE`]; 1 traces every pixel.
    pub square: u32,
    pub rule: Rule,
    pub isa: Isa,
    /// Paint the points the subdivision traced in [`POINT_MARK`] instead of
    /// their colour: a picture of where the rule spends its rays.
    pub show_points: bool,
    /// Spans the improved rule resolves hard and soft features to.
    pub spans: Spans,
    /// Ray-tree limits of the traced points.
    pub limits: Limits,
}

/// The colour of traced points when [`Settings::show_points`] is set.
pub const POINT_MARK: u32 = 0xff00ff;

impl Default for Settings {
    fn default() -> Self {
        Settings { square: DEFAULT_SQUARE, rule: Rule::Improved, isa: Isa::detect(), show_points: false, spans: Spans::default(), limits: Limits::default() }
    }
}

impl Settings {
    /// The square side in pixels: [`Settings::square`] clamped to 1 ..= [`MAX_SQUARE`].
    pub fn square_side(&self) -> u32 {
        self.square.clamp(1, MAX_SQUARE)
    }
    /// Side of a block: the largest multiple of the square size up to 64.
    pub fn block(&self) -> u32 {
        let s = self.square_side();
        s * (BLOCK_TARGET / s).max(1)
    }
}

/// The knobs of a frame's cost against its error, together: a rung of
/// [`LADDER`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quality {
    pub square: u32,
    pub spans: Spans,
    pub limits: Limits,
}

impl Quality {
    /// `settings` with this rung's knobs (rule, instruction set and point
    /// marks kept).
    pub fn apply(&self, settings: &Settings) -> Settings {
        Settings { square: self.square, spans: self.spans, limits: self.limits, ..*settings }
    }
}

/// A rung of [`LADDER`] at square 8: hard and soft spans and the span the
/// textured fill follows bent rays to, then the ray weight limit, depth
/// cap, weakest path with hard features, and the weak layer's path weight
/// and the spread of its colour it interpolates.
const fn rung([hard, soft, curved]: [u32; 3], min_weight: f32, max_depth: u32, soft_below: f32, [weak_below, weak_spread]: [f32; 2]) -> Quality {
    Quality { square: DEFAULT_SQUARE, spans: Spans { hard, soft, curved }, limits: Limits { max_depth, min_weight, soft_below, weak_below, weak_spread } }
}

/// `q` at squares of `square` pixels.
const fn at_square(q: Quality, square: u32) -> Quality {
    Quality { square, ..q }
}

/// A rung's weak layer: none.
const NO_WEAK: [f32; 2] = [0.0, f32::INFINITY];

/// A weak layer below path weight `weak_below`, interpolated over whole squares.
const fn weak(weak_below: f32) -> [f32; 2] {
    [weak_below, f32::INFINITY]
}

/// A weak layer below path weight `weak_below`, split where its colour
/// spreads more than `weak_spread`.
const fn weak_split(weak_below: f32, weak_spread: f32) -> [f32; 2] {
    [weak_below, weak_spread]
}

/// Rungs from the least error (rung 0, today's default) to the cheapest, all
/// at full resolution, for a governor to step down when a frame would miss
/// its budget. Measured speed against error at 1920x1080 and 1280x720 over
/// the intro: docs/performance.md, "A ladder of quality", "The layered
/// fill", "Splitting where the weak layer varies" and "The textured fill
/// through mirrors and glass"; rungs 2, 3, 5 and 6 were retuned in "The ladder
/// retuned", rung 4 in "Rung 4 split finer". Rungs 4 to 11 have a weak
/// layer, split where it varies at rungs 4 to 7; rung 11 is rung 10 at
/// square 16 ("A rung at square 16"); from rung 7 the textured fill follows rays bent by glass (over 4
/// pixels at rung 7, 8 below), which costs 0.4 to 0.9 dB over the intro for
/// 7 to 10 % less time. The rungs with a depth cap of 4 and with hard span
/// 2 alone that the layered fill left out had more error than the rungs 6
/// and 8 of then for no less time; hard span 4 without a weak layer, more
/// than rung 10 for more time. Hard span 2 with soft weak paths (rung 9
/// until "Rung 9 left out") cost more than rung 8 in the glass and mirror
/// frames, and lay 0.5 to 1.1 dB under the line from rung 8 to the next
/// over the intro.
pub const LADDER: [Quality; 12] = {
    use crate::tracer::{MAX_DEPTH as D, MIN_RAY_WEIGHT as W};
    let cheapest_at_8 = rung([4, 8, 8], 0.05, D, 0.0, weak(0.5));
    [
        rung([HARD_SPAN, SOFT_SPAN, 0], W, D, 0.0, NO_WEAK),
        rung([HARD_SPAN, 4, 0], W, D, 0.0, NO_WEAK),
        // Hard features of paths under 0.05 and 0.1 soft: rung 2 costs what
        // the ray weight 0.035 did (0.81 of rung 0) for 2.2 dB more, rung 3
        // (0.70) fills the gap down to rung 4 (docs/performance.md, "The
        // ladder retuned").
        rung([HARD_SPAN, 8, 0], W, D, 0.05, NO_WEAK),
        rung([HARD_SPAN, 8, 0], W, D, 0.1, NO_WEAK),
        // A weak layer below 0.3, not 0.5: 1.2 dB more for 2 % more time,
        // and more than the ray weight 0.05 with soft weak paths, which it
        // replaces, for less time; split at a spread of 0.02, 0.04, then
        // 0.08 (docs/performance.md, "The ladder retuned"). At 0.02 it
        // replaces the hard features of paths under 0.2 soft: the same time
        // over the intro for 4 dB more in the worst frame, and in the glass
        // approach, where that cost what 0.04 does, 2.8 dB more ("Rung 4
        // split finer").
        rung([HARD_SPAN, 8, 0], W, D, 0.0, weak_split(0.3, 0.02)),
        rung([HARD_SPAN, 8, 0], W, D, 0.0, weak_split(0.3, 0.04)),
        rung([HARD_SPAN, 8, 0], W, D, 0.0, weak_split(0.3, 0.08)),
        rung([HARD_SPAN, 8, 4], W, D, 0.0, weak_split(0.5, 0.16)),
        // (Its hard features of paths under 0.2 were soft until "Soft
        // features under the weak layer": inert under a weak layer below 0.5.)
        rung([HARD_SPAN, 8, 8], 0.05, D, 0.0, weak(0.5)),
        rung([2, 8, 8], 0.05, D, 0.0, weak(0.5)),
        cheapest_at_8,
        // Before the scale drops: in the glass and mirror frames as cheap
        // as rung 10 at half the side, for 3.8 dB more (its corners are
        // traced at full resolution, and nothing is scaled up).
        at_square(cheapest_at_8, 16),
    ]
};

/// Renders `band` of the frame into `out`, which holds exactly that band's
/// rows, `tracer.width` pixels each. The one dispatch of the band: every
/// block, trace and fill below runs in the lanes of `settings.isa`.
pub fn render_band(tracer: &Tracer, settings: &Settings, band: Band, out: &mut [u32], scratch: &mut Scratch) -> Stats {
    /// One band in the lanes of the chosen instruction set.
    struct Job<'a>(&'a Tracer, &'a Settings, Band, &'a mut [u32], &'a mut Scratch);
    impl InLanes for Job<'_> {
        type Output = Stats;
        #[inline(always)]
        fn run<R: Real>(self) -> Stats {
            render_band_in::<R>(self.0, self.1, self.2, self.3, self.4)
        }
    }
    settings.isa.run(Job(tracer, settings, band, out, scratch))
}

/// [`render_band`] in the lanes `R`: its blocks left to right, each passing
/// the column it shares with the next one on.
#[inline(always)]
fn render_band_in<R: Real>(tracer: &Tracer, settings: &Settings, band: Band, out: &mut [u32], scratch: &mut Scratch) -> Stats {
    let (w, h) = (tracer.width, tracer.height);
    let (y, rows) = (band.y, band.rows as usize);
    debug_assert_eq!(out.len(), rows * w as usize, "band slice size");
    let mut stats = Stats::default();
    if rows == 0 || w == 0 {
        return stats;
    }
    let bw = settings.block();
    // Other ray-tree limits than the frame's: a copy of its tracer (a few
    // kilobytes, once per band).
    let limited;
    let tracer = if settings.limits == tracer.limits() {
        tracer
    } else {
        limited = tracer.with_limits(settings.limits);
        &limited
    };
    // Corner rows of this band's grid: up to the band's last row, or one past
    // it where the next band starts (the shared row, which single-pixel
    // squares do not need); a band below starts at row `y + rows`.
    let grid_h = if settings.square_side() == 1 { rows as u32 - 1 } else { (rows as u32).min(h - 1 - y) };
    let blocks = ((w - 1).div_ceil(bw)).max(1);
    let mut block = Refiner { tracer, settings, x: 0, y, band_rows: rows, width: w as usize, out };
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
