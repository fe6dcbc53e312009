//! Visibility: the closest hit of a packet among objects and visible lights,
//! and the light a shadow ray lets through.

use super::contain::Container;
use super::Tracer;
use crate::camera::overlap;
use crate::scene::light_id;
use crate::features::MISS_ID;
use crate::shapes::{crosses_sphere, hit_rect, hit_sphere, hit_sphere_wide, meets_ball};
use crate::simd::{Mask, Real};
use crate::vec::{Ray, V3};
use glam::Vec3;

/// The shadow cone test's margins: its `(|axis| cos θ)²` times `1 - 1e-4`
/// (the cosine lowered by 5e-5, a hundred times the rounding of `dir·axis`)
/// with the radius grown by a thousandth, as for the ball around the
/// spheres: no lane that [`crosses_sphere`] finds crossing is culled.
const SHADOW_CONE_MARGIN: [f32; 2] = [1.0 - 1e-4, 1.001 * 1.001];

impl Tracer {
    /// Closest hit among objects and visible lights: distance and id per lane.
    /// Primary packets pass the pixel rectangle they cover: objects whose
    /// projection lies elsewhere are skipped. Other packets skip the spheres
    /// when they miss the ball around them all. Packets `within` a glass
    /// sphere test only what a ray inside it can hit.
    #[inline(always)]
    pub(super) fn closest_hit<R: Real>(&self, ray: &Ray<R>, pixels: Option<&[f32; 4]>, within: Option<&Container>) -> (R, R) {
        let mut t = R::splat(f32::INFINITY);
        let mut id = R::splat(MISS_ID as f32);
        let mut take = |ts: R, m: R::M, object: u32, t: &mut R| {
            let closer = m & ts.lt(*t);
            *t = R::select(closer, ts, *t);
            id = R::select(closer, R::splat(object as f32), id);
        };
        let on_screen = |screen: &[f32; 4]| pixels.is_none_or(|p| overlap(screen, p));
        let (spheres, wide, rects, lights) = within.map_or((!0, !0, !0, !0), |c| (c.spheres, c.wide, c.rects, c.lights));
        let kept = |bits: u32, i: usize| bits >> i & 1 != 0;
        if pixels.is_some() || meets_ball(ray, &self.bound, R::splat(f32::INFINITY)).any() {
            for (_, s) in self.spheres.iter().enumerate().filter(|(i, s)| kept(spheres, *i) && on_screen(&s.screen)) {
                let (ts, m) = hit_sphere(ray, s.center, s.radius_sq);
                take(ts, m, s.id, &mut t);
            }
        }
        for (_, s) in self.wide_spheres.iter().enumerate().filter(|(i, _)| kept(wide, *i)) {
            let (ts, m) = hit_sphere_wide(ray, s.center, s.radius);
            take(ts, m, s.id, &mut t);
        }
        for (_, r) in self.rects.iter().enumerate().filter(|(i, r)| kept(rects, *i) && on_screen(&r.screen)) {
            let (ts, m) = hit_rect(ray, &r.rect);
            take(ts, m, r.id, &mut t);
        }
        for (i, l) in self.lights.iter().enumerate().filter(|(i, l)| kept(lights, *i) && on_screen(&l.screen)) {
            let (ts, m) = hit_sphere(ray, l.position, l.radius_sq);
            take(ts, m, light_id(i), &mut t);
        }
        (t, id)
    }

    /// Fraction of light reaching the end of each shadow ray, towards the
    /// light at `light` (lights do not occlude; glass lets its refraction
    /// coefficient through).
    #[inline(always)]
    pub(super) fn transmittance<R: Real>(&self, ray: &Ray<R>, light: Vec3, t_max: R, active: R::M) -> R {
        let zero = R::splat(0.0);
        let mut tr = R::select(active, R::splat(1.0), zero);
        if (meets_ball(ray, &self.bound, t_max) & active).any() {
            for s in self.spheres.iter() {
                // Only points in the cone from the light around the sphere
                // can be in its shadow: `-dir·axis` at least the distance to
                // where the cone touches it, |axis| cos θ (here squared and
                // widened, so that no rounding culls a lane that crosses).
                let axis = s.center - light;
                let (axis_sq, [widen, grow]) = (axis.length_squared(), SHADOW_CONE_MARGIN);
                let edge_sq = axis_sq * widen - s.radius_sq * grow;
                if edge_sq > 0.0 {
                    let away = V3::splat(axis).dot(ray.dir);
                    if !((away * away).gt(R::splat(edge_sq)) & away.lt(zero) & tr.gt(zero)).any() {
                        continue;
                    }
                }
                tr = R::select(crosses_sphere(ray, s.center, s.radius_sq, t_max), tr * R::splat(s.transmit), tr);
                if !tr.gt(zero).any() {
                    return tr;
                }
            }
        }
        for s in self.wide_spheres.iter() {
            let (ts, m) = hit_sphere_wide(ray, s.center, s.radius);
            tr = R::select(m & ts.lt(t_max), tr * R::splat(s.transmit), tr);
        }
        for r in self.rects.iter() {
            // A segment to the light meets its plane only from the plane's
            // other side: between walls lit from inside, no shadow ray can,
            // though half of them head for a wall and pass the light first.
            let light_side = r.rect.normal.dot(light - r.rect.center);
            let towards = V3::splat(r.rect.normal).dot(V3::splat(r.rect.center) - ray.origin);
            if !((towards * R::splat(light_side)).ge(zero) & tr.gt(zero)).any() {
                continue;
            }
            let (ts, m) = hit_rect(ray, &r.rect);
            tr = R::select(m & ts.lt(t_max), tr * R::splat(r.transmit), tr);
            if !tr.gt(zero).any() {
                return tr;
            }
        }
        tr
    }
}
