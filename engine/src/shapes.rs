//! Ray–shape intersection for packets: spheres in the numerically stable form
//! of Ray Tracing Gems ch. 7, bounded planes, a ball around all spheres that
//! lets packets missing it skip them, and the origin offsets that keep
//! secondary rays from hitting their own surface.
//!
//! Offsets (Ray Tracing Gems ch. 6, Wächter and Binder, "A Fast and Robust
//! Method for Avoiding Self-Intersection", with the error bounds of pbrt-v4
//! for re-projected sphere points): a secondary ray leaves from its hit point
//! moved along the normal by the error bound of that point as it was
//! computed. A sphere point re-projected in f32 as `c + n·r` is off by about
//! ε·(|c| + r), whatever its own coordinates; one re-projected in f64 and
//! rounded (spheres of at least [`WIDE_RADIUS`]) by half an ulp of each of its
//! coordinates. Planes keep the chapter's steps in ulps of the point.

use crate::simd::{Mask, Real, LANES};
use crate::vec::{Ray, V3};
use glam::{DVec3, Vec3};

/// Distances along each ray to the first intersection with a sphere beyond
/// `t = 0`, and the lanes that hit. Rays starting inside hit the far side.
///
/// With `f = origin - center` and unit `d`, the roots of `t² + 2(f·d)t + c = 0`
/// are taken as `q` and `c / q` with `q = b + sign(b)·√Δ`, `b = -(f·d)`,
/// `c = f·f - r²`, and `Δ = r² - |f + b·d|²`: the discriminant from the
/// distance of the centre to the line, which stays accurate far from the origin.
#[inline(always)]
pub fn hit_sphere<R: Real>(ray: &Ray<R>, center: Vec3, radius_sq: f32) -> (R, R::M) {
    let f = ray.origin - V3::splat(center);
    let b = -f.dot(ray.dir);
    let l = f + ray.dir * b;
    let r2 = R::splat(radius_sq);
    let disc = r2 - l.length_squared();
    let zero = R::splat(0.0);
    let touches = disc.ge(zero);
    // Most spheres miss every ray of a packet: skip the root and the division.
    if !touches.any() {
        return (R::splat(f32::INFINITY), touches);
    }
    let c = f.length_squared() - r2;
    let root = disc.max(zero).sqrt();
    let q = b + R::select(b.lt(zero), -root, root);
    let t0 = c / q;
    let t1 = q;
    let near = t0.min(t1);
    let far = t0.max(t1);
    let t = R::select(near.gt(zero), near, far);
    (t, touches & t.gt(zero))
}

/// Whether the segments from each ray's origin to distance `t_max` cross
/// the surface of a sphere: the shadow test, which needs no hit distance.
/// From outside, the segment's point closest to the centre must be inside;
/// from inside, the far end must be outside. No square root, no division.
#[inline(always)]
pub fn crosses_sphere<R: Real>(ray: &Ray<R>, center: Vec3, radius_sq: f32, t_max: R) -> R::M {
    let f = ray.origin - V3::splat(center);
    let r2 = R::splat(radius_sq);
    let zero = R::splat(0.0);
    let outside = f.length_squared().gt(r2);
    let closest = (-f.dot(ray.dir)).max(zero).min(t_max);
    let reaches = (f + ray.dir * closest).length_squared().le(r2);
    let leaves = (f + ray.dir * t_max).length_squared().gt(r2);
    (outside & reaches) | (!outside & leaves)
}

/// A ball, for culling: packets that miss it skip what is inside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ball {
    pub center: Vec3,
    /// Negative for a ball that nothing meets.
    pub radius_sq: f32,
}

/// A ball around spheres given as (centre, radius), grown by a thousandth so
/// that no f32 rounding lets a ray hit a sphere but miss the ball; with no
/// spheres, one that nothing meets.
pub fn bounding_ball(spheres: impl Iterator<Item = (Vec3, f32)> + Clone) -> Ball {
    let (lo, hi) = spheres.clone().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), (c, r)| (lo.min(c - r), hi.max(c + r)));
    if lo.x > hi.x {
        return Ball { center: Vec3::ZERO, radius_sq: -1.0 };
    }
    let center = (lo + hi) * 0.5;
    let r = spheres.map(|(c, r)| (c - center).length() + r).fold(0.0, f32::max);
    let r = r * (1.0 + 1e-3) + 1e-3 * (1.0 + center.length());
    Ball { center, radius_sq: r * r }
}

/// Whether each ray's segment from its origin to distance `t_max` meets the
/// ball, inside included: the cull before the sphere tests of a packet.
#[inline(always)]
pub fn meets_ball<R: Real>(ray: &Ray<R>, ball: &Ball, t_max: R) -> R::M {
    let f = ray.origin - V3::splat(ball.center);
    let closest = (-f.dot(ray.dir)).max(R::splat(0.0)).min(t_max);
    (f + ray.dir * closest).length_squared().le(R::splat(ball.radius_sq))
}

/// Spheres at least this large are intersected in f64 ([`hit_sphere_wide`]).
pub const WIDE_RADIUS: f32 = 1024.0;

/// [`hit_sphere`] for huge spheres (a ground of radius 6.4e6, say), in f64 lane
/// by lane. In f32, `origin - center` itself rounds to a fraction of a unit at
/// such magnitudes, so no reformulation can find a point a metre above the
/// surface; the f64 difference can. The intro has no such sphere, so this costs
/// nothing there.
#[inline(always)]
pub fn hit_sphere_wide<R: Real>(ray: &Ray<R>, center: DVec3, radius: f64) -> (R, R::M) {
    let [ox, oy, oz] = [ray.origin.x, ray.origin.y, ray.origin.z].map(|c| c.to_array());
    let [dx, dy, dz] = [ray.dir.x, ray.dir.y, ray.dir.z].map(|c| c.to_array());
    let mut t = [f32::INFINITY; LANES];
    for i in 0..LANES {
        let f = DVec3::new(ox[i] as f64, oy[i] as f64, oz[i] as f64) - center;
        let d = DVec3::new(dx[i] as f64, dy[i] as f64, dz[i] as f64);
        let b = -f.dot(d);
        let disc = radius * radius - (f + d * b).length_squared();
        let c = f.length_squared() - radius * radius;
        let q = b + libm::sqrt(disc.max(0.0)).copysign(b);
        let (t0, t1) = (c / q, q);
        let (near, far) = (t0.min(t1), t0.max(t1));
        let hit = if near > 0.0 { near } else { far };
        if disc >= 0.0 && hit > 0.0 {
            t[i] = hit as f32;
        }
    }
    let t = R::from_array(t);
    (t, t.lt(R::splat(f32::INFINITY)))
}

/// Precomputed bounded plane: a rectangle with unit axes and half extents.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub center: Vec3,
    pub normal: Vec3,
    pub u: Vec3,
    pub v: Vec3,
    pub half_u: f32,
    pub half_v: f32,
}

/// Distances to a rectangle and the lanes that hit it (bound edges included).
/// Parallel rays give an infinite or NaN `t` that fails every comparison.
#[inline(always)]
pub fn hit_rect<R: Real>(ray: &Ray<R>, rect: &Rect) -> (R, R::M) {
    let n = V3::splat(rect.normal);
    let to_center = V3::splat(rect.center) - ray.origin;
    let (towards, along) = (n.dot(to_center), n.dot(ray.dir));
    // t > 0 needs both of the same sign: rays leaving the plane skip the rest.
    if !(towards * along).gt(R::splat(0.0)).any() {
        return (R::splat(f32::INFINITY), R::splat(0.0).lt(R::splat(0.0)));
    }
    let t = towards / along;
    let local = ray.at(t) - V3::splat(rect.center);
    let inside_u = local.dot(V3::splat(rect.u)).abs().le(R::splat(rect.half_u));
    let inside_v = local.dot(V3::splat(rect.v)).abs().le(R::splat(rect.half_v));
    let finite = t.lt(R::splat(f32::INFINITY));
    (t, t.gt(R::splat(0.0)) & finite & inside_u & inside_v)
}

/// A sphere hit point moved onto the surface, and the outward unit normal.
/// `origin + t·dir` carries an error of the order of ε·(|origin| + t); after
/// re-projection it is within [`sphere_point_error`] of the surface.
#[inline(always)]
pub fn onto_sphere<R: Real>(p: V3<R>, center: V3<R>, radius: R) -> (V3<R>, V3<R>) {
    let n = (p - center).normalize();
    (center + n * radius, n)
}

/// Bound on the error of [`onto_sphere`]'s points, in units of
/// `|n|·|c| + |n|₁·r`: the normalisation, the product by the radius and the
/// sum with the centre leave about 10 u (u = 2⁻²⁴), and the new ray's own
/// intersection test about 3 u·r. Twice their sum also covers the rounding
/// of the moved origin. The property test over radii 1e-3 to 1e7 and points
/// up to 1e5 from the origin (`tests/numerics.rs`) finds self-hits with 2 u
/// and none with 4 u.
const SPHERE_GAMMA: f32 = 32.0 / 16_777_216.0;

/// How far along the unit normal `n` a point of [`onto_sphere`] on the sphere
/// `(center, radius)` may lie off the surface: γ·(|n|·|c| + |n|₁·r), pbrt-v4's
/// bound for re-projected sphere points with the centre's magnitude added.
#[inline(always)]
pub fn sphere_point_error<R: Real>(center: V3<R>, radius: R, n: V3<R>) -> R {
    let a = V3::new(n.x.abs(), n.y.abs(), n.z.abs());
    let c = V3::new(center.x.abs(), center.y.abs(), center.z.abs());
    (a.dot(c) + (a.x + a.y + a.z) * radius) * R::splat(SPHERE_GAMMA)
}

/// Bound on the error of [`onto_sphere_wide`]'s points relative to their
/// own coordinates: half an ulp from the rounding to f32 and half an ulp for
/// the rounding of the moved origin, with a margin of four.
const WIDE_GAMMA: f64 = 4.0 / 8_388_608.0;
/// The f64 part of that error, relative to `|c| + r`: the re-projection and
/// the f64 intersection test leave a few ulps of f64.
const WIDE_GAMMA_F64: f64 = 64.0 / 9_007_199_254_740_992.0;

/// A hit point on a sphere of at least [`WIDE_RADIUS`] re-projected in f64:
/// the point (f64, to round and to take texture coordinates from), the
/// outward unit normal, and the bound of [`sphere_point_error`] for the point
/// rounded to f32, along the normal.
#[inline(always)]
pub fn onto_sphere_wide(p: Vec3, center: DVec3, radius: f64) -> (DVec3, Vec3, f32) {
    let v = p.as_dvec3() - center;
    let n = v * (1.0 / libm::sqrt(v.length_squared()));
    let q = center + n * radius;
    let a = n.abs();
    let rounded = q.as_vec3().as_dvec3().abs();
    let error = a.dot(rounded) * WIDE_GAMMA + (a.dot(center.abs()) + (a.x + a.y + a.z) * radius) * WIDE_GAMMA_F64;
    (q, n.as_vec3(), error as f32)
}

/// A plane hit point moved onto the plane through `center` with unit `normal`.
#[inline(always)]
pub fn onto_plane<R: Real>(p: V3<R>, center: V3<R>, normal: V3<R>) -> V3<R> {
    p - normal * (p - center).dot(normal)
}

/// Steps of Ray Tracing Gems ch. 6 for plane points: near the origin a fixed
/// float step, elsewhere a step in units in the last place, so it scales with
/// the magnitude of the point. 64 ulps leave no self-hit at 0, 1e4 and 1e5
/// while 32 still do at 0 (`tests/numerics.rs`,
/// `secondary_rays_never_hit_their_own_surface`).
const OFFSET_ORIGIN: f32 = 1.0 / 32.0;
const OFFSET_FLOAT_SCALE: f32 = 1.0 / 65536.0;
const OFFSET_INT_SCALE: f32 = 64.0;

/// Moves surface points `p` off their surface along the unit normal `n`
/// (which must point to the side the new ray leaves to): by `error`, the
/// bound on the point's distance from the surface along `n`, where it is
/// positive ([`sphere_point_error`], [`onto_sphere_wide`]); by the steps of
/// ch. 6 in ulps of the point where it is 0 (planes).
#[inline(always)]
pub fn offset_origin<R: Real>(p: V3<R>, n: V3<R>, error: R) -> V3<R> {
    let by_ulps = V3::new(offset_axis(p.x, n.x), offset_axis(p.y, n.y), offset_axis(p.z, n.z));
    V3::select(error.gt(R::splat(0.0)), p + n * error, by_ulps)
}

// A function, not a closure: closures do not reliably inline into the
// AVX-enabled caller, and an intrinsic that does not inline becomes a call.
#[inline(always)]
fn offset_axis<R: Real>(p: R, n: R) -> R {
    let zero = R::splat(0.0);
    let ulps = n * R::splat(OFFSET_INT_SCALE);
    let moved = p.add_ulps(R::select(p.lt(zero), -ulps, ulps));
    let near_origin = p.abs().lt(R::splat(OFFSET_ORIGIN));
    R::select(near_origin, p + n * R::splat(OFFSET_FLOAT_SCALE), moved)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::{Mask, Portable};
    use crate::test_support::assert_approx_eq;

    fn ray(o: Vec3, d: Vec3) -> Ray<Portable> {
        Ray { origin: V3::splat(o), dir: V3::splat(d.normalize()) }
    }

    fn one(r: (Portable, crate::simd::Bits)) -> Option<f32> {
        (r.1.bits() & 1 != 0).then(|| r.0.to_array()[0])
    }

    #[test]
    fn sphere_front_hit_and_normal_distance() {
        let t = one(hit_sphere(&ray(Vec3::new(0.0, 0.0, -5.0), Vec3::Z), Vec3::ZERO, 1.0)).unwrap();
        assert_approx_eq!(t, 4.0, 1e-6);
    }

    #[test]
    fn sphere_from_inside_hits_far_side() {
        let t = one(hit_sphere(&ray(Vec3::new(0.0, 0.0, 0.5), Vec3::Z), Vec3::ZERO, 1.0)).unwrap();
        assert_approx_eq!(t, 0.5, 1e-6);
    }

    #[test]
    fn sphere_behind_is_a_miss() {
        assert_eq!(one(hit_sphere(&ray(Vec3::new(0.0, 0.0, 5.0), Vec3::Z), Vec3::ZERO, 1.0)), None);
    }

    #[test]
    fn sphere_clear_miss() {
        assert_eq!(one(hit_sphere(&ray(Vec3::new(0.0, 1.5, -5.0), Vec3::Z), Vec3::ZERO, 1.0)), None);
    }

    #[test]
    fn rect_hit_inside_and_miss_outside_the_bound() {
        let rect = Rect { center: Vec3::ZERO, normal: Vec3::Y, u: Vec3::X, v: Vec3::Z, half_u: 1.0, half_v: 2.0 };
        let t = one(hit_rect(&ray(Vec3::new(0.5, 3.0, 1.5), -Vec3::Y), &rect)).unwrap();
        assert_approx_eq!(t, 3.0, 1e-6);
        assert_eq!(one(hit_rect(&ray(Vec3::new(1.5, 3.0, 0.0), -Vec3::Y), &rect)), None);
        assert_eq!(one(hit_rect(&ray(Vec3::new(0.0, 3.0, 2.5), -Vec3::Y), &rect)), None);
    }

    #[test]
    fn rect_parallel_ray_misses() {
        let rect = Rect { center: Vec3::ZERO, normal: Vec3::Y, u: Vec3::X, v: Vec3::Z, half_u: 1.0, half_v: 1.0 };
        assert_eq!(one(hit_rect(&ray(Vec3::new(0.0, 0.0, -5.0), Vec3::Z), &rect)), None);
        assert_eq!(one(hit_rect(&ray(Vec3::new(0.0, 1.0, -5.0), Vec3::Z), &rect)), None);
    }

    #[test]
    fn offset_moves_to_the_normal_side() {
        for p in [Vec3::ZERO, Vec3::splat(1e-3), Vec3::splat(1.0), Vec3::splat(-1e5)] {
            let o = offset_origin(V3::<Portable>::splat(p), V3::splat(Vec3::Y), Portable::splat(0.0)).lane(0);
            assert!(o.y > p.y, "offset of {p} went to {o}");
            assert_eq!((o.x, o.z), (p.x, p.z), "only the normal's axes move");
        }
    }
}
