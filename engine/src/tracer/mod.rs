//! Whitted ray tracer for packets of eight rays (thesis ch. 2 and 3.3):
//! closest hit, a shadow ray per light, Phong shading, reflection, refraction
//! by Snell's law with total internal reflection, and adaptive recursion depth.
//!
//! The ray tree of a packet is walked with a small explicit stack instead of
//! recursion, so that the whole trace inlines into the function [`Isa::run`]
//! compiles for the caller's instruction set. Every node adds `weight × local
//! colour` to its lanes; lane `i` of every node belongs to point `i` of the
//! packet, so a lane's result never depends on the other lanes it was traced
//! with. What a point leaves for the subdivision is defined in
//! [`crate::features`].
//!
//! - `prepare`: the scene made ready for one image size ([`Tracer::new`]);
//! - `hits`: closest hits and shadow rays;
//! - `contain`: which objects a ray inside a glass sphere can hit;
//! - `shade`: one ray-tree node: surface, lights and shadows, features, child rays;
//! - `medium`: Snell's law and the medium a refracted ray travels in.
//!
//! [`Isa::run`]: crate::Isa::run

mod contain;
mod hits;
mod medium;
mod prepare;
mod shade;
#[cfg(test)]
mod tests;

use crate::camera::{CameraRays, EVERYWHERE};
use crate::features::{resolve_packed, CheckerTexture, RayKind, Sample, Trail};
use crate::fixed::List;
use crate::scene::{MAX_LIGHTS, MAX_OBJECTS};
use crate::shapes::Ball;
use crate::simd::{Mask, Portable, Real, LANES};
use crate::vec::{Ray, V3};
use glam::Vec3;
pub use medium::refract;
use contain::Container;
use prepare::{LightData, RectData, SphereData, Surface, WideSphereData};

/// Deepest ray-tree level traced (the primary ray is level 0).
pub const MAX_DEPTH: u32 = 6;
/// A secondary ray is traced only while the product of the reflection and
/// refraction coefficients along its path stays above this.
pub const MIN_RAY_WEIGHT: f32 = 0.02;

/// How far a ray tree is followed: a quality knob of the subdivision's
/// points (the per-pixel reference always uses the defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Deepest level traced, at most [`MAX_DEPTH`].
    pub max_depth: u32,
    /// Path weight a secondary ray needs to be traced.
    pub min_weight: f32,
    /// Path weight below which a node's hard features (the object hit, its
    /// texture cell, opaque shadows) count as soft for the improved rule; 0
    /// keeps all hard.
    pub soft_below: f32,
    /// Path weight θ below which a branch belongs to the weak layer of the
    /// layered fill: traced only at the squares' level-0 corners, its colour
    /// kept apart ([`Sample::weak`]) and its features in no signature; the
    /// points that refine a square trace only the strong layer and take the
    /// weak one bilinearly from the square's corners. 0 traces every point
    /// in full.
    pub weak_below: f32,
    /// Largest spread of the weak layer's linear colour over the corners of
    /// a square that the layered fill interpolates: a square whose corners
    /// (traced in full) differ by more in a channel is split, and its new
    /// corners trace their whole trees too, down to squares of
    /// [`crate::subdivision::WEAK_SPAN`] pixels. Infinite interpolates the
    /// weak layer over the whole square.
    pub weak_spread: f32,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { max_depth: MAX_DEPTH, min_weight: MIN_RAY_WEIGHT, soft_below: 0.0, weak_below: 0.0, weak_spread: f32::INFINITY }
    }
}
/// A lit point has light state 2 when that light's specular term adds more
/// than this to a colour channel (one 8-bit step).
pub const HIGHLIGHT_MIN: f32 = 1.0 / 255.0;
/// A point is "near" a highlight (for the improved rule) within three times
/// the angular radius of the visible highlight.
pub const HIGHLIGHT_NEAR: u32 = 3;
/// Specular terms below this (linear, per light) are not computed: it is the
/// step of the 12-bit quantisation before sRGB encoding, so they never show.
pub const SPECULAR_CUTOFF: f32 = 1.0 / 4096.0;

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Points traced (one primary ray each).
    pub points: u64,
    pub shadow: u64,
    pub reflected: u64,
    pub refracted: u64,
    /// Points whose linear colour was NaN or infinite before encoding (the
    /// encoding maps them to valid pixels; this must stay 0).
    pub non_finite: u64,
}

impl Stats {
    pub fn add(&mut self, o: &Stats) {
        self.points += o.points;
        self.shadow += o.shadow;
        self.reflected += o.reflected;
        self.refracted += o.refracted;
        self.non_finite += o.non_finite;
    }
    /// All rays of all kinds.
    pub fn rays(&self) -> u64 {
        self.points + self.shadow + self.reflected + self.refracted
    }
}

/// A scene prepared for tracing at one image size: everything per-frame is
/// computed here once, so the per-ray code only reads.
#[derive(Clone, Debug)]
pub struct Tracer {
    pub width: u32,
    pub height: u32,
    pub camera: CameraRays,
    spheres: List<SphereData, MAX_OBJECTS>,
    wide_spheres: List<WideSphereData, MAX_OBJECTS>,
    rects: List<RectData, MAX_OBJECTS>,
    lights: List<LightData, MAX_LIGHTS>,
    /// Indexed by object id.
    surfaces: [Surface; MAX_OBJECTS],
    /// Refractive spheres, for the medium a refracted ray travels in.
    glass: List<(SphereData, f32), MAX_OBJECTS>,
    /// The glass spheres, smallest first, with what a ray inside can hit.
    containers: List<Container, MAX_OBJECTS>,
    /// A ball around all of `spheres`: a packet whose rays all miss it skips
    /// every sphere test.
    bound: Ball,
    background: Vec3,
    zenith: Vec3,
    ambient: Vec3,
    fade: f32,
    limits: Limits,
}

/// One pending node of a packet's ray tree.
#[derive(Clone, Copy)]
struct Node<R: Real> {
    ray: Ray<R>,
    active: R::M,
    /// Product of coefficients from the primary ray down to this node.
    weight: R,
    depth: u32,
    kind: RayKind,
    /// The lanes whose path met a sphere: its rays no longer fan out from
    /// one point, as a camera's (or a mirrored camera's) do.
    curved: R::M,
    /// Length of the path from the eye to the ray's origin.
    travelled: R,
}

/// Which layers of a point's ray tree are traced (see [`Limits::weak_below`]).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Layer<'a> {
    /// The whole tree; the weak layer's colour is also kept apart.
    Full,
    /// The strong layer only, with the weak layer's linear colour given per
    /// point (the points' order), added before encoding.
    Strong(&'a [[f32; 3]]),
}

/// Largest stack a depth-first walk needs: each level leaves at most one
/// sibling waiting.
const STACK: usize = MAX_DEPTH as usize + 2;

impl Tracer {
    /// Traces the centres of pixels `points` into `out[at[k]]` for point `k`
    /// (`at` as long as `points`) in the lanes `R` that [`crate::Isa::run`]
    /// picked, with the signatures the subdivision compares, tracing the ray
    /// trees' `layer`. The result is the same for every `R`.
    #[inline(always)]
    pub(crate) fn trace_in<R: Real>(&self, points: &[(u16, u16)], layer: Layer<'_>, out: &mut [Sample], at: &[u16], stats: &mut Stats) {
        debug_assert_eq!(points.len(), at.len());
        for (k, (p, o)) in points.chunks(LANES).zip(at.chunks(LANES)).enumerate() {
            // A short last packet repeats its last point in the spare lanes.
            let lane = |i: usize| i.min(p.len() - 1);
            let px = core::array::from_fn(|i| p[lane(i)].0 as f32);
            let py = core::array::from_fn(|i| p[lane(i)].1 as f32);
            let weak_given = match layer {
                Layer::Full => None,
                Layer::Strong(weak) => Some(V3::gather(|i| Vec3::from_array(weak[k * LANES + lane(i)]))),
            };
            let (rgb, color, weak, trail) = self.trace_lanes::<R, true>(px, py, o.len(), weak_given, stats);
            trail.samples(&rgb, color, weak, out, o);
        }
    }

    /// The per-pixel reference's trace of row `y` into `out` (one pixel per
    /// column from 0), in the lanes `R`, without the signatures, which only
    /// the subdivision compares.
    #[inline(always)]
    pub(crate) fn trace_row_in<R: Real>(&self, y: u32, out: &mut [u32], stats: &mut Stats) {
        let py = [y as f32; LANES];
        for (k, o) in out.chunks_mut(LANES).enumerate() {
            let x = k * LANES;
            let px = core::array::from_fn(|i| (x + i.min(o.len() - 1)) as f32);
            let (rgb, _, _, _) = self.trace_lanes::<R, false>(px, py, o.len(), None, stats);
            match <&mut [u32; LANES]>::try_from(&mut *o) {
                Ok(full) => *full = rgb,
                Err(_) => o.copy_from_slice(&rgb[..o.len()]),
            }
        }
    }

    /// The checker texture of object `id`, if it is a textured plane.
    pub fn texture(&self, id: u32) -> Option<CheckerTexture> {
        let s = self.surfaces.get(id as usize)?;
        (s.inv_scale > 0.0 && s.inv_radius == 0.0).then_some(CheckerTexture { color: s.color, color2: s.color2, inv_scale: s.inv_scale, center: s.center, normal: s.normal, u: s.u, v: s.v })
    }

    /// The brightness of the frame (its fade), applied before encoding.
    pub fn limits(&self) -> Limits {
        self.limits
    }

    /// A copy that follows `limits` (the depth capped at [`MAX_DEPTH`]).
    pub fn with_limits(&self, limits: Limits) -> Tracer {
        Tracer { limits: Limits { max_depth: limits.max_depth.min(MAX_DEPTH), ..limits }, ..self.clone() }
    }

    /// The brightness of the frame (its fade), applied before encoding.
    pub fn fade(&self) -> f32 {
        self.fade
    }

    /// One ray from anywhere, for tests and tools: its linear colour (before
    /// the fade), its sample and the rays it took.
    pub fn trace_ray(&self, origin: Vec3, dir: Vec3) -> (Vec3, Sample, Stats) {
        let mut stats = Stats { points: 1, ..Stats::default() };
        let ray = Ray { origin: V3::<Portable>::splat(origin), dir: V3::splat(dir.normalize_or_zero()) };
        let (color, weak, trail) = self.trace_tree::<Portable, true>(ray, EVERYWHERE, false, &mut stats);
        let mut sample = [Sample::default()];
        trail.samples(&resolve_packed(color, self.fade), color, weak, &mut sample, &[0]);
        // All eight lanes traced the same ray: keep one lane's counts.
        let per_lane = |n: u64| n / LANES as u64;
        let stats = Stats { shadow: per_lane(stats.shadow), reflected: per_lane(stats.reflected), refracted: per_lane(stats.refracted), ..stats };
        (color.lane(0), sample[0], stats)
    }

    /// Traces one packet through the centres of pixels `(px[i], py[i])`: the
    /// encoded and the linear colour of every lane, its weak layer's colour
    /// and its trail. With `weak_given`, only the strong layer is traced and
    /// that weak colour is added. The first `n` lanes count as points;
    /// callers repeat a valid point in the rest.
    #[inline(always)]
    fn trace_lanes<R: Real, const SIG: bool>(&self, px: [f32; LANES], py: [f32; LANES], n: usize, weak_given: Option<V3<R>>, stats: &mut Stats) -> ([u32; LANES], V3<R>, V3<R>, Trail<R>) {
        debug_assert!(n <= LANES);
        stats.points += n as u64;
        let ray = self.camera.rays(R::from_array(px), R::from_array(py));
        let pixels = [min_lane(px), min_lane(py), max_lane(px), max_lane(py)];
        let (color, weak, trail) = self.trace_tree::<R, SIG>(ray, pixels, weak_given.is_some(), stats);
        let (color, weak) = match weak_given {
            Some(given) => (color + given, given),
            None => (color, weak),
        };
        let inf = R::splat(f32::INFINITY);
        let finite = color.x.abs().lt(inf) & color.y.abs().lt(inf) & color.z.abs().lt(inf);
        stats.non_finite += ((!finite).bits() & ((1 << n) - 1)).count_ones() as u64;
        (resolve_packed(color, self.fade), color, weak, trail)
    }

    /// Walks the ray tree of a packet depth first (its strong layer only
    /// when `strong_only`): linear colour, the part of it from the weak
    /// layer, and (when `SIG`, for the subdivision) the trail of each lane.
    #[inline(always)]
    fn trace_tree<R: Real, const SIG: bool>(&self, ray: Ray<R>, pixels: [f32; 4], strong_only: bool, stats: &mut Stats) -> (V3<R>, V3<R>, Trail<R>) {
        let all = R::splat(0.0).eq(R::splat(0.0));
        let mut color = V3::<R>::zero();
        let mut weak = V3::<R>::zero();
        let mut trail = Trail::new();
        // Refracted children wait on the stack; the reflected one, visited
        // first, is walked straight away without the round trip through it.
        let mut stack: [Option<Node<R>>; STACK] = [None; STACK];
        let mut top = 0;
        let mut next = Some(Node { ray, active: all, weight: R::splat(1.0), depth: 0, kind: RayKind::Primary, curved: !all, travelled: R::splat(0.0) });
        while let Some(node) = next {
            let [refracted, reflected] = self.shade::<R, SIG>(&node, &pixels, strong_only, [&mut color, &mut weak], &mut trail, stats);
            next = match (refracted, reflected) {
                (Some(refracted), Some(reflected)) => {
                    debug_assert!(top < STACK);
                    stack[top] = Some(refracted);
                    top += 1;
                    Some(reflected)
                }
                (Some(child), None) | (None, Some(child)) => Some(child),
                (None, None) if top > 0 => {
                    top -= 1;
                    stack[top].take()
                }
                (None, None) => None,
            };
        }
        (color, weak, trail)
    }
}

#[inline(always)]
fn min_lane(a: [f32; LANES]) -> f32 {
    a.into_iter().fold(f32::INFINITY, f32::min)
}

#[inline(always)]
fn max_lane(a: [f32; LANES]) -> f32 {
    a.into_iter().fold(f32::NEG_INFINITY, f32::max)
}
