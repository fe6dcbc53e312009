//! Exact containment culling: a ray that starts inside a glass sphere meets
//! that sphere's surface before anything outside it, so its closest hit is
//! that sphere or an object that reaches into it. A packet whose rays all
//! start inside one tests only those objects. The closest hit is the one the
//! full test finds: objects are kept with a margin far above the rounding of
//! the hit distances, and a ray counts as inside only where the sphere test
//! is sure to find its way out.

use super::Tracer;
use crate::shapes::Rect;
use crate::simd::{Mask, Real};
use crate::vec::{Ray, V3};
use glam::{DVec3, Vec3};

/// Share of a sphere's radius (plus as much in absolute units) that objects
/// are kept within beyond its surface, that an origin must lie deeper than
/// to be inside whatever its direction, and that an origin near the surface
/// must move inward by (per unit of its path): far above f32 rounding.
const MARGIN: f32 = 1e-3;
/// How fast (the cosine against the inward normal, times the radius) an
/// origin near the surface must move inward to count as inside: so that the
/// sphere test's discriminant stays far above its rounding.
const INWARD: f32 = 1e-2;

/// A glass sphere and what a ray inside it can hit: bits of the tracer's
/// `spheres`, `wide_spheres`, `rects` and `lights`, by index.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Container {
    center: Vec3,
    radius_sq: f32,
    /// Origins closer to the centre than this (squared) are inside in any direction.
    deep_sq: f32,
    /// Origins on or inside the surface moving inward faster than this
    /// (`-(origin - centre)·dir`) are inside.
    inward_min: f32,
    pub(super) spheres: u32,
    pub(super) wide: u32,
    pub(super) rects: u32,
    pub(super) lights: u32,
}

/// The bits `0..n` for which `keep` holds.
fn bits(n: usize, keep: impl Fn(usize) -> bool) -> u32 {
    (0..n).filter(|&i| keep(i)).fold(0, |m, i| m | 1 << i)
}

/// Whether the surface of the sphere at `c` of radius `r` comes within
/// `reach` of `p`.
fn surface_near(c: DVec3, r: f64, p: DVec3, reach: f64) -> bool {
    let d = (c - p).length();
    d < r + reach && d > r - reach
}

/// Distance from `p` to the nearest point of `rect`.
fn rect_distance(rect: &Rect, p: Vec3) -> f32 {
    let d = p - rect.center;
    let (u, v) = (d.dot(rect.u).clamp(-rect.half_u, rect.half_u), d.dot(rect.v).clamp(-rect.half_v, rect.half_v));
    (d - rect.u * u - rect.v * v).length()
}

impl Tracer {
    /// One container per glass sphere that is not intersected in f64, the
    /// smallest first.
    pub(super) fn prepare_containers(&mut self) {
        for (g, _) in self.glass.iter() {
            let r = libm::sqrtf(g.radius_sq);
            if self.wide_spheres.iter().any(|w| w.id == g.id) {
                continue;
            }
            let reach = r * MARGIN + MARGIN;
            let p = g.center.as_dvec3();
            let near = |c: DVec3, radius: f64| surface_near(c, radius, p, (r + reach) as f64);
            let c = Container {
                center: g.center,
                radius_sq: g.radius_sq,
                deep_sq: (r - reach) * (r - reach),
                inward_min: INWARD * r,
                spheres: bits(self.spheres.len(), |i| near(self.spheres[i].center.as_dvec3(), libm::sqrtf(self.spheres[i].radius_sq) as f64)),
                wide: bits(self.wide_spheres.len(), |i| near(self.wide_spheres[i].center, self.wide_spheres[i].radius)),
                rects: bits(self.rects.len(), |i| rect_distance(&self.rects[i].rect, g.center) < r + reach),
                lights: bits(self.lights.len(), |i| (self.lights[i].position - g.center).length() < r + reach + libm::sqrtf(self.lights[i].radius_sq)),
            };
            let _ = self.containers.push(c);
        }
        // Smallest first: the first container of a packet culls the most.
        for i in 1..self.containers.len() {
            let mut j = i;
            while j > 0 && self.containers[j - 1].radius_sq > self.containers[j].radius_sq {
                self.containers.swap(j - 1, j);
                j -= 1;
            }
        }
    }

    /// The smallest container that every `active` ray of the packet starts
    /// inside of: deep inside, or on or inside its surface and moving inward.
    /// (A loop, not a closure: a closure the compiler leaves out of line
    /// loses the caller's instruction set.)
    #[inline(always)]
    pub(super) fn container<R: Real>(&self, ray: &Ray<R>, active: R::M) -> Option<&Container> {
        for c in self.containers.iter() {
            let f = ray.origin - V3::splat(c.center);
            let d2 = f.length_squared();
            let deep = d2.lt(R::splat(c.deep_sq));
            let entering = d2.le(R::splat(c.radius_sq)) & (-f.dot(ray.dir)).gt(R::splat(c.inward_min));
            if (deep | entering | !active).all() {
                return Some(c);
            }
        }
        None
    }

    /// The same tracer without containment culling: the same pixels, more
    /// tests (for checking that and measuring it).
    pub fn without_containment(&self) -> Tracer {
        let mut t = self.clone();
        t.containers = crate::fixed::List::new();
        t
    }
}
