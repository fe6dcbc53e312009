//! Numerical hard cases of the intersection code, checked against f64
//! references on the same f32 inputs: tangent rays, far and huge spheres,
//! parallel and grazing planes, self-intersection of secondary rays on
//! spheres of every radius and at every distance from the origin, and the
//! shadow term of big lit ground spheres. Every tolerance is stated where it
//! is used, and failures print the numbers.

use raytro_engine::glam::{DVec3, Vec3};
use raytro_engine::scene::{Camera, Light, Material, Object, Scene, Shape};
use raytro_engine::shapes::{bounding_ball, crosses_sphere, hit_rect, hit_sphere, hit_sphere_wide, meets_ball, offset_origin, onto_plane, onto_sphere, onto_sphere_wide, sphere_point_error, Rect, WIDE_RADIUS};
use raytro_engine::features::LIGHT_LIT;
use raytro_engine::tracer::{refract, Tracer};
use raytro_engine::simd::{Bits, Mask, Portable, Real};
use raytro_engine::test_support::{sphere_roots, Rng};
use raytro_engine::vec::{Ray, V3};

fn ray(o: Vec3, d: Vec3) -> Ray<Portable> {
    Ray { origin: V3::splat(o), dir: V3::splat(d) }
}

/// Lane 0 of a hit result.
fn first((t, m): (Portable, Bits)) -> Option<f32> {
    (m.bits() & 1 != 0).then(|| t.to_array()[0])
}

/// f64 reference: nearest positive root of |o + t d - c| = r for the given
/// (f32) inputs, with `d` normalised in f64.
fn sphere_f64(o: Vec3, d: Vec3, c: DVec3, r: f64) -> Option<f64> {
    let (t0, t1) = sphere_roots(o.as_dvec3(), d.as_dvec3().normalize(), c, r)?;
    [t0, t1].into_iter().find(|&t| t > 0.0)
}

const EPS: f64 = f32::EPSILON as f64;

#[test]
fn sphere_tangent_ray_and_one_ulp_either_side() {
    // Unit sphere at the origin, rays along +z at height y.
    let hit = |y: f32| first(hit_sphere(&ray(Vec3::new(0.0, y, -10.0), Vec3::Z), Vec3::ZERO, 1.0));
    let t = hit(1.0).expect("discriminant exactly 0 counts as a (tangent) hit");
    assert!((t - 10.0).abs() < 1e-5, "tangent hit at t = {t}, expected 10");
    let below = hit(1.0f32.next_down()).expect("one ulp inside the silhouette hits");
    // t = 10 - sqrt(1 - y^2); sqrt(2 ulp) is about 3.5e-4.
    assert!((below - 10.0).abs() < 1e-3, "t = {below}");
    assert_eq!(hit(1.0f32.next_up()), None, "one ulp outside the silhouette misses");
}

#[test]
fn unit_sphere_far_away_agrees_with_f64() {
    let mut rng = Rng(0x5eed_0001);
    for distance in [1e3, 1e4, 1e5] {
        // f32 geometry at distance D is uncertain by about D·ε; rays whose f64
        // impact parameter lies within 8·D·ε of the radius are left out.
        let margin = 8.0 * distance * EPS;
        let center = DVec3::new(0.0, 0.0, distance);
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..20_000 {
            // Aim at a point within 1.5 radii of the centre, seen from the origin.
            let aim = center + DVec3::new(rng.range(-1.5, 1.5), rng.range(-1.5, 1.5), 0.0);
            let d = aim.normalize().as_vec3().normalize();
            let o = Vec3::ZERO;
            let impact = {
                let dd = d.as_dvec3().normalize();
                (center - dd * center.dot(dd)).length()
            };
            if (impact - 1.0).abs() < margin {
                continue;
            }
            let got = first(hit_sphere(&ray(o, d), center.as_vec3(), 1.0));
            let want = sphere_f64(o, d, center, 1.0);
            match (got, want) {
                (Some(t), Some(w)) => {
                    hits += 1;
                    // Relative error of t: a few ε (stated bound 4e-6, about 32 ε).
                    let rel = (t as f64 - w).abs() / w;
                    assert!(rel < 4e-6, "D={distance}: t = {t}, f64 {w}, relative error {rel:e}");
                }
                (None, None) => misses += 1,
                _ => panic!("D={distance}, dir {d}: f32 says {got:?}, f64 says {want:?} (impact {impact})"),
            }
        }
        assert!(hits > 1000 && misses > 1000, "D={distance}: both cases covered ({hits} hits, {misses} misses)");
    }
}

#[test]
fn ray_just_outside_a_huge_sphere() {
    // The "ground as a sphere" case: radius 6.4e6, the surface at y = 0.
    let r = 6.4e6;
    let center = DVec3::new(0.0, -r, 0.0);
    let mut rng = Rng(0x5eed_0002);
    for _ in 0..2000 {
        let height = rng.range(1e-3, 10.0) as f32;
        let o = Vec3::new(rng.range(-50.0, 50.0) as f32, height, rng.range(-50.0, 50.0) as f32);
        // Downward rays, from straight down to 5 degrees under the horizon.
        let down = rng.range(5f64.to_radians().sin(), 1.0);
        let a = rng.range(0.0, std::f64::consts::TAU);
        let side = (1.0 - down * down).sqrt();
        let d = DVec3::new(side * a.cos(), -down, side * a.sin()).as_vec3().normalize();
        let want = sphere_f64(o, d, center, r).expect("downward rays hit the ground");
        let got = first(hit_sphere_wide(&ray(o, d), center, r)).expect("f32 packet finds the ground");
        // t is rounded to f32 at the end: relative error within 2 ε.
        let rel = (got as f64 - want).abs() / want;
        assert!(rel < 2.0 * EPS, "origin {o}, dir {d}: t = {got}, f64 {want}, relative error {rel:e}");
    }
    // Horizontal and upward rays from above the ground miss it.
    for d in [Vec3::X, Vec3::new(1.0, 0.01, 0.0).normalize(), Vec3::Y] {
        assert_eq!(first(hit_sphere_wide(&ray(Vec3::new(0.0, 1.0, 0.0), d), center, r)), None, "dir {d}");
    }
}

#[test]
fn sphere_origin_inside_and_sphere_behind() {
    let mut rng = Rng(0x5eed_0003);
    for _ in 0..5000 {
        let c = DVec3::new(rng.range(-10.0, 10.0), rng.range(-10.0, 10.0), rng.range(-10.0, 10.0));
        let r = rng.range(0.1, 5.0);
        let d = rng.direction().as_vec3();
        // Inside: the hit is the far side, at distance in (0, 2r].
        let o = (c + rng.direction() * r * rng.range(0.0, 0.9)).as_vec3();
        let t = first(hit_sphere(&ray(o, d), c.as_vec3(), (r * r) as f32)).expect("a ray from inside hits");
        let w = sphere_f64(o, d, c, r).unwrap();
        assert!((t as f64 - w).abs() <= 1e-5 * r.max(w), "inside: t = {t}, f64 {w}");
        // Behind: a ray pointing away from a sphere it starts outside of misses.
        let o = (c + d.as_dvec3() * r * rng.range(1.01, 10.0)).as_vec3();
        assert_eq!(first(hit_sphere(&ray(o, d), c.as_vec3(), (r * r) as f32)), None, "sphere behind");
    }
}

fn floor_rect(half: f32) -> Rect {
    Rect { center: Vec3::ZERO, normal: Vec3::Y, u: Vec3::X, v: Vec3::Z, half_u: half, half_v: half }
}

#[test]
fn plane_parallel_rays_miss() {
    let rect = floor_rect(1e6);
    let cases = [
        (Vec3::new(0.0, 1.0, 0.0), Vec3::X),                        // n·d exactly 0, above
        (Vec3::new(0.0, 0.0, 0.0), Vec3::X),                        // n·d exactly 0, in the plane
        (Vec3::new(0.0, 1.0, 0.0), Vec3::new(1.0, -1e-30, 0.0)),   // tiny n·d: t ~ 1e30, far outside
        (Vec3::new(0.0, 1.0, 0.0), Vec3::new(1.0, 1e-7, 0.0).normalize()), // moving away
    ];
    for (o, d) in cases {
        assert_eq!(first(hit_rect(&ray(o, d), &rect)), None, "origin {o}, dir {d}");
    }
}

#[test]
fn plane_origin_on_plane_grazing_and_huge_t() {
    let rect = floor_rect(1e7);
    // Origin on the plane, leaving it: no hit at t = 0.
    assert_eq!(first(hit_rect(&ray(Vec3::new(0.3, 0.0, 0.2), Vec3::new(0.0, 1.0, 1.0).normalize()), &rect)), None);
    assert_eq!(first(hit_rect(&ray(Vec3::new(0.3, 0.0, 0.2), -Vec3::Y), &rect)), None, "t = 0 is not a hit");
    // Grazing: height 1, slope 1e-3, the hit at 1000 / cos.
    let mut rng = Rng(0x5eed_0004);
    for _ in 0..2000 {
        let slope = rng.range(1e-4, 1.0);
        let d = DVec3::new(1.0, -slope, 0.0).normalize();
        let want = 1.0 / slope * (1.0 + slope * slope).sqrt();
        let t = first(hit_rect(&ray(Vec3::Y, d.as_vec3()), &rect)).expect("grazing ray hits");
        // t = (n·(c - o)) / (n·d): two roundings of the f32 inputs, 4 ε.
        let rel = (t as f64 - want).abs() / want;
        assert!(rel < 4.0 * EPS + 1e-6 / slope * EPS, "slope {slope}: t = {t}, want {want}, relative {rel:e}");
    }
    // Huge t: a 1e7-wide floor seen from height 1 at slope 1e-6 (t = 1e6).
    let t = first(hit_rect(&ray(Vec3::Y, DVec3::new(1.0, -1e-6, 0.0).normalize().as_vec3()), &rect)).expect("far hit");
    assert!((t as f64 - 1e6).abs() / 1e6 < 1e-5, "huge t = {t}");
}

#[test]
fn plane_hit_exactly_on_the_bound_edge() {
    let rect = floor_rect(1.0);
    // Straight down onto x = 1 exactly (the edge), x = 1 + ulp (outside), corner.
    let down = |x: f32, z: f32| first(hit_rect(&ray(Vec3::new(x, 2.0, z), -Vec3::Y), &rect));
    assert_eq!(down(1.0, 0.0), Some(2.0), "the edge belongs to the plane");
    assert_eq!(down(-1.0, 1.0), Some(2.0), "so does the corner");
    assert_eq!(down(1.0f32.next_up(), 0.0), None, "one ulp outside misses");
}

/// Counts self-hits of secondary rays leaving random surface points of a
/// sphere and of a plane, with everything translated by `shift`.
fn self_hits(shift: f64, seed: u64) -> (usize, usize) {
    let mut rng = Rng(seed);
    let (mut bad, mut tried) = (0, 0);
    for _ in 0..4000 {
        let c = DVec3::new(shift, shift * 0.5, shift) + DVec3::new(rng.range(-5.0, 5.0), rng.range(0.5, 3.0), rng.range(-5.0, 5.0));
        let r = rng.range(0.5, 2.0);
        let (cf, r2) = (c.as_vec3(), (r * r) as f32);
        // A surface point as the tracer finds it: hit by a camera ray.
        let eye = (c + rng.direction() * r * rng.range(2.0, 10.0)).as_vec3();
        let aim = (c + rng.direction() * r * 0.7).as_vec3();
        let d = (aim - eye).normalize();
        let Some(t) = first(hit_sphere(&ray(eye, d), cf, r2)) else { continue };
        // Re-projected onto the surface, as the tracer does.
        let (p, n) = onto_sphere(V3::<Portable>::splat(eye + d * t), V3::splat(cf), Portable::splat(r as f32));
        let (p, n) = (p.lane(0), n.lane(0));
        let n = if n.dot(d) > 0.0 { -n } else { n };
        tried += 1;
        // Shadow ray and reflected ray: leave on the normal's side, must not
        // hit the sphere at all (it is convex).
        let error = sphere_point_error(V3::splat(cf), Portable::splat(r as f32), V3::splat(n));
        let out = offset_origin(V3::<Portable>::splat(p), V3::splat(n), error).lane(0);
        let to_light = (n + rng.direction().as_vec3() * 0.9).normalize();
        let to_light = if to_light.dot(n) <= 0.0 { n } else { to_light };
        let reflected = d - n * 2.0 * d.dot(n);
        for dir in [to_light, reflected] {
            if let Some(t) = first(hit_sphere(&ray(out, dir), cf, r2)) {
                bad += 1;
                eprintln!("self-hit leaving {p} (shift {shift}): t = {t}");
            }
        }
        // The shadow test proper, to a light 1 to 100 radii away.
        let t_max = Portable::splat((r * rng.range(1.0, 100.0)) as f32);
        if crosses_sphere(&ray(out, to_light), cf, r2, t_max).bits() & 1 != 0 {
            bad += 1;
            eprintln!("shadow ray from {p} (shift {shift}) blocked by its own sphere");
        }
        // Refracted ray: enters through the surface, must reach the far side
        // (at least half the f64 chord), not the near side again.
        let inward = offset_origin(V3::<Portable>::splat(p), V3::splat(-n), error).lane(0);
        let into = (d * 0.8 - n * 0.6).normalize();
        let chord = sphere_f64(p, into, c, r).unwrap_or(0.0);
        match first(hit_sphere(&ray(inward, into), cf, r2)) {
            Some(t) if (t as f64) >= 0.5 * chord => {}
            other => {
                bad += 1;
                eprintln!("refracted ray from {p} (shift {shift}) hit at {other:?}, chord {chord}");
            }
        }
        // A floor plane at the shifted height: rays leaving it upwards.
        let rect = Rect { center: Vec3::new(shift as f32, (shift * 0.5) as f32, shift as f32), normal: Vec3::Y, u: Vec3::X, v: Vec3::Z, half_u: 50.0, half_v: 50.0 };
        let down = Vec3::new(rng.range(-1.0, 1.0) as f32, -1.0, rng.range(-1.0, 1.0) as f32).normalize();
        let from = rect.center + Vec3::new(rng.range(-3.0, 3.0) as f32, rng.range(1.0, 5.0) as f32, rng.range(-3.0, 3.0) as f32);
        if let Some(t) = first(hit_rect(&ray(from, down), &rect)) {
            let hit = onto_plane(V3::<Portable>::splat(from + down * t), V3::splat(rect.center), V3::splat(Vec3::Y));
            let q = offset_origin(hit, V3::splat(Vec3::Y), Portable::splat(0.0)).lane(0);
            let up = Vec3::new(down.x, -down.y, down.z);
            if let Some(t2) = first(hit_rect(&ray(q, up), &rect)) {
                bad += 1;
                eprintln!("plane self-hit at shift {shift}: t = {t2}");
            }
        }
    }
    (bad, tried)
}

#[test]
fn secondary_rays_never_hit_their_own_surface() {
    for (shift, seed) in [(0.0, 11), (1e4, 12), (1e5, 13)] {
        let (bad, tried) = self_hits(shift, seed);
        assert!(tried > 3000, "shift {shift}: only {tried} surface points");
        assert_eq!(bad, 0, "shift {shift}: {bad} self-hits out of {tried} points (x4 rays)");
    }
}

#[test]
fn shadow_test_agrees_with_the_hit_distance() {
    // crosses_sphere(t_max) must say what hit_sphere's t < t_max says, away
    // from the two borderline cases (grazing the silhouette, ending on the surface).
    let mut rng = Rng(0x5eed_0006);
    let mut checked = 0;
    for _ in 0..50_000 {
        let c = DVec3::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
        let r = rng.range(0.2, 2.0);
        let inside = rng.unit() < 0.2;
        let o = c + rng.direction() * r * if inside { rng.range(0.0, 0.95) } else { rng.range(1.05, 6.0) };
        let d = rng.direction();
        let t_max = rng.range(0.0, 12.0);
        let (of, df) = (o.as_vec3(), d.as_vec3().normalize());
        let f = o - c;
        let impact = (f - d * f.dot(d)).length();
        let end = (o + d * t_max - c).length();
        if (impact - r).abs() < 1e-4 * r || (end - r).abs() < 1e-4 * r {
            continue;
        }
        let want = sphere_f64(of, df, c, r).is_some_and(|t| t < t_max);
        let got = crosses_sphere(&ray(of, df), c.as_vec3(), (r * r) as f32, Portable::splat(t_max as f32)).bits() & 1 != 0;
        assert_eq!(got, want, "origin {of} (inside: {inside}), dir {df}, r {r}, t_max {t_max}");
        checked += 1;
    }
    assert!(checked > 45_000, "{checked} cases");
}

#[test]
fn property_reported_hits_lie_on_the_surface_and_misses_are_real() {
    // Seeded rays over many magnitudes: scene scale s from 1e-2 to 1e4.
    let mut rng = Rng(0x5eed_0005);
    for _ in 0..20_000 {
        let s = 10f64.powf(rng.range(-2.0, 4.0));
        let c = DVec3::new(rng.range(-10.0, 10.0), rng.range(-10.0, 10.0), rng.range(-10.0, 10.0)) * s;
        let r = rng.range(0.05, 3.0) * s;
        let o = c + rng.direction() * r * rng.range(1.05, 20.0);
        let d = rng.direction();
        let (of, df) = (o.as_vec3(), d.as_vec3().normalize());
        let got = first(hit_sphere(&ray(of, df), c.as_vec3(), (r * r) as f32));
        let want = sphere_f64(of, df, c, r);
        match (got, want) {
            (Some(t), _) => {
                // On the surface: | |p - c| - r | within 1e-5 of the scale of
                // the numbers involved (|o - c| and r).
                let p = of.as_dvec3() + df.as_dvec3().normalize() * t as f64;
                let err = ((p - c).length() - r).abs();
                let scale = (o - c).length().max(r);
                assert!(err <= 1e-5 * scale, "hit off the surface by {err:e} (scale {scale:e})");
            }
            (None, Some(w)) => {
                // A miss must be real: allow only rays within the f32 error of
                // the silhouette (impact parameter within 1e-5 of the scale).
                let dd = df.as_dvec3().normalize();
                let f = of.as_dvec3() - c;
                let impact = (f - dd * f.dot(dd)).length();
                let scale = f.length();
                assert!((impact - r).abs() <= 1e-5 * scale, "missed a real hit at t = {w} (impact {impact}, r {r})");
            }
            (None, None) => {}
        }
    }
}

#[test]
fn property_the_bounding_ball_never_culls_a_hit_or_a_shadow() {
    // Seeded clusters of 1 to 8 spheres over scales 1e-2 to 1e4, with rays
    // from outside and inside: whenever the f32 tests report a hit or a
    // shadow crossing, the ball's cull must let the ray through. Exact, no
    // tolerance: the cull may only skip work, never change a pixel.
    let mut rng = Rng(0x5eed_0006);
    let (mut hits, mut crossings) = (0, 0);
    for _ in 0..5_000 {
        let s = 10f64.powf(rng.range(-2.0, 4.0));
        let at = DVec3::new(rng.range(-50.0, 50.0), rng.range(-50.0, 50.0), rng.range(-50.0, 50.0)) * s;
        let spheres: Vec<(Vec3, f32)> = (0..1 + rng.next_u64() % 8).map(|_| ((at + rng.direction() * rng.range(0.0, 5.0) * s).as_vec3(), (rng.range(0.05, 2.0) * s) as f32)).collect();
        let ball = bounding_ball(spheres.iter().copied());
        for _ in 0..20 {
            let o = (at + rng.direction() * rng.range(0.0, 12.0) * s).as_vec3();
            let d = rng.direction().as_vec3().normalize();
            let t_max = (rng.range(0.0, 15.0) * s) as f32;
            let r = ray(o, d);
            let meets = |t: f32| meets_ball(&r, &ball, Portable::splat(t)).bits() & 1 != 0;
            for &(c, radius) in &spheres {
                if first(hit_sphere(&r, c, radius * radius)).is_some() {
                    hits += 1;
                    assert!(meets(f32::INFINITY), "ray {o} -> {d} hits sphere {c} r {radius}, but misses the ball {ball:?}");
                }
                if crosses_sphere(&r, c, radius * radius, Portable::splat(t_max)).bits() & 1 != 0 {
                    crossings += 1;
                    assert!(meets(t_max), "segment {o} -> {d} to {t_max} crosses sphere {c} r {radius}, but misses the ball {ball:?}");
                }
            }
        }
    }
    // Both kinds of case must occur often for the test to mean anything.
    assert!(hits > 10_000 && crossings > 10_000, "{hits} hits, {crossings} crossings");
}

/// A sphere of the scene as the tracer holds it: f32 centre and radius, in
/// f64 when the radius is at least [`WIDE_RADIUS`].
#[derive(Clone, Copy, Debug)]
struct Ball32 {
    c: Vec3,
    r: f32,
}

impl Ball32 {
    fn wide(&self) -> bool {
        self.r >= WIDE_RADIUS
    }
    /// The tracer's hit distance along a ray.
    fn hit(&self, o: Vec3, d: Vec3) -> Option<f32> {
        if self.wide() {
            first(hit_sphere_wide(&ray(o, d), self.c.as_dvec3(), self.r as f64))
        } else {
            first(hit_sphere(&ray(o, d), self.c, self.r * self.r))
        }
    }
    /// The tracer's shadow test: the segment to `t_max` meets the sphere.
    fn blocks(&self, o: Vec3, d: Vec3, t_max: f32) -> bool {
        if self.wide() {
            self.hit(o, d).is_some_and(|t| t < t_max)
        } else {
            crosses_sphere(&ray(o, d), self.c, self.r * self.r, Portable::splat(t_max)).bits() & 1 != 0
        }
    }
    /// The surface point the tracer shades for a hit at `t` along `o + t·d`:
    /// re-projected, with its outward normal and the bound of its distance
    /// from the surface along the normal.
    fn surface(&self, o: Vec3, d: Vec3, t: f32) -> (Vec3, Vec3, Portable) {
        let hit = o + d * t;
        if self.wide() {
            let (q, n, error) = onto_sphere_wide(hit, self.c.as_dvec3(), self.r as f64);
            (q.as_vec3(), n, Portable::splat(error))
        } else {
            // The tracer keeps 1 / radius and takes its reciprocal.
            let radius = Portable::splat(1.0 / (1.0 / self.r));
            let (p, n) = onto_sphere(V3::<Portable>::splat(hit), V3::splat(self.c), radius);
            (p.lane(0), n.lane(0), sphere_point_error(V3::splat(self.c), radius, n))
        }
    }
    /// Distance of `p` from the centre, exactly (in f64, from f32 inputs).
    fn distance(&self, p: Vec3) -> f64 {
        (p.as_dvec3() - self.c.as_dvec3()).length()
    }
}

/// Counts of the property test below, by kind of failure.
#[derive(Debug, Default)]
struct Leaving {
    points: usize,
    wide: usize,
    shadow: usize,
    reflected: usize,
    refracted: usize,
    /// Offset origins on the wrong side of the exact surface.
    wrong_side: usize,
    /// Shadow, reflected or refracted rays that hit the sphere they leave
    /// where the exact geometry says they do not, or much too early.
    self_hits: usize,
}

/// Secondary rays from seeded hit points on spheres of radius `10^radius_exp`
/// (exponent range) centred `10^distance_exp` from the origin.
fn leaving_rays(seed: u64, n: usize, radius_exp: (f64, f64), distance_exp: (f64, f64)) -> Leaving {
    let mut rng = Rng(seed);
    let mut k = Leaving::default();
    for _ in 0..n {
        let r = 10f64.powf(rng.range(radius_exp.0, radius_exp.1));
        let distance = if rng.unit() < 0.1 { 0.0 } else { 10f64.powf(rng.range(distance_exp.0, distance_exp.1)) };
        let at = rng.direction() * distance;
        // An eye above the surface: at a height relative to the radius, or
        // (for grounds) of 0.01 to 100 units.
        let height = if rng.unit() < 0.5 { r * 10f64.powf(rng.range(-4.0, 1.0)) } else { 10f64.powf(rng.range(-2.0, 2.0)) };
        let (ball, eye, aim) = if rng.unit() < 0.5 {
            // The centre `distance` from the origin, seen from anywhere.
            let c = at.as_vec3().as_dvec3();
            (Ball32 { c: c.as_vec3(), r: r as f32 }, c + rng.direction() * (r + height), c + rng.direction() * r * 0.9)
        } else {
            // A ground: its surface `distance` from the origin, seen from
            // above that point, looking down at up to 70 degrees off the normal.
            let up = rng.direction();
            let c = (at - up * r).as_vec3().as_dvec3();
            let side = (rng.direction() - up * rng.direction().dot(up)).normalize_or_zero() * rng.range(0.0, 2.7);
            (Ball32 { c: c.as_vec3(), r: r as f32 }, at + (up + side) * height, at)
        };
        let (c, r) = (ball.c.as_dvec3(), ball.r as f64);
        let (eye, aim) = (eye.as_vec3(), aim.as_vec3());
        let d = (aim - eye).normalize();
        if ball.distance(eye) <= r || !d.is_finite() {
            continue;
        }
        let Some(t) = ball.hit(eye, d) else { continue };
        let (p, n, error) = ball.surface(eye, d, t);
        k.points += 1;
        k.wide += ball.wide() as usize;
        let mut self_hit = |what: &str, o: Vec3, dir: Vec3, got: f32| {
            k.self_hits += 1;
            if k.self_hits <= 10 {
                eprintln!("{what} self-hit: sphere {ball:?}, from {o} along {dir} at t = {got} (point {p}, error bound {})", error.0[0]);
            }
        };
        let outward = offset_origin(V3::splat(p), V3::splat(n), error).lane(0);
        if ball.distance(outward) <= r {
            k.wrong_side += 1;
        }
        // A shadow ray to a light 1e-2 to 1e8 away in the hemisphere of n.
        let l = (n + rng.direction().as_vec3() * 0.95).normalize();
        if l.dot(n) > 0.01 && sphere_f64(outward, l, c, r).is_none() {
            k.shadow += 1;
            let t_max = 10f64.powf(rng.range(-2.0, 8.0)) as f32;
            if ball.blocks(outward, l, t_max) {
                self_hit("shadow", outward, l, t_max);
            } else if let Some(t) = ball.hit(outward, l) {
                self_hit("shadow ray", outward, l, t);
            }
        }
        // The reflected ray, as the tracer mirrors it.
        let reflected = V3::<Portable>::splat(d).reflect(V3::splat(n)).lane(0);
        if sphere_f64(outward, reflected, c, r).is_none() {
            k.reflected += 1;
            if let Some(t) = ball.hit(outward, reflected) {
                self_hit("reflected", outward, reflected, t);
            }
        }
        // The refracted ray into the sphere: it must reach the far side.
        let eta = rng.range(0.4, 0.95) as f32;
        let (into, _) = refract(V3::<Portable>::splat(d), V3::splat(n), Portable::splat(eta));
        let into = into.lane(0);
        let inward = offset_origin(V3::splat(p), V3::splat(-n), error).lane(0);
        // Where the bound is a good part of the radius, f32 cannot hold a
        // point inside the sphere near its surface: there, only no early hit.
        let resolved = (error.0[0] as f64) < 0.01 * r;
        if resolved && ball.distance(inward) >= r {
            k.wrong_side += 1;
        }
        if let Some(chord) = sphere_f64(inward, into, c, r) {
            k.refracted += 1;
            match ball.hit(inward, into) {
                Some(t) if t as f64 >= 0.5 * chord => {}
                None if !resolved => {}
                got => self_hit("refracted", inward, into, got.unwrap_or(f32::NAN)),
            }
        }
    }
    k
}

#[test]
fn property_secondary_rays_leave_spheres_of_every_size_at_every_distance() {
    // Radii 1e-3 to 1e7 (both sides of WIDE_RADIUS), centres 1e-3 to 1e5 from
    // the origin (and at it), random directions. Exact: no self-hit at all.
    for (seed, radii, distances) in [(0x5eed_0010, (-3.0, 7.0), (-3.0, 5.0)), (0x5eed_0011, (0.0, 3.0), (-3.0, 5.0)), (0x5eed_0012, (3.0, 7.0), (-3.0, 5.0))] {
        let n = 30_000;
        let k = leaving_rays(seed, n, radii, distances);
        eprintln!("radii 1e{} to 1e{}: {k:?}", radii.0, radii.1);
        assert!(k.points > n / 2 && k.shadow > n / 4 && k.reflected > n / 4 && k.refracted > n / 4, "too few cases: {k:?}");
        if radii.1 > 3.1 {
            assert!(k.wide > k.points / 5, "too few huge spheres: {k:?}");
        }
        assert_eq!((k.wrong_side, k.self_hits), (0, 0), "radii 1e{} to 1e{}: {k:?}", radii.0, radii.1);
    }
}

fn ground_scene(radius: f32, shift: Vec3, light: Vec3, eye: Vec3) -> Scene {
    let mut s = Scene { ambient: Vec3::splat(0.2), camera: Camera { eye, target: shift, ..Camera::default() }, ..Scene::default() };
    let ground = Material { color: Vec3::new(0.8, 0.6, 0.4), ambient: 1.0, diffuse: 0.7, specular: 0.0, ..Material::default() };
    s.materials.push(ground).unwrap();
    s.objects.push(Object { shape: Shape::Sphere { center: shift - Vec3::Y * radius, radius }, material: 0 }).unwrap();
    s.lights.push(Light { position: light, color: Vec3::ONE, radius: 0.1 }).unwrap();
    s
}

#[test]
fn big_lit_ground_spheres_are_lit_where_the_light_sees_them() {
    // A ground sphere whose top is at `shift`, a light 10 units above it and a
    // viewer 3 units up: every ground point seen within 8 units of the top
    // faces the light and nothing is between them, so it is lit, with the
    // diffuse term of the f64 geometry (no self-shadowing, no acne).
    let mut rng = Rng(0x5eed_0020);
    for radius in [1.5f32, 8.0, 50.0, 400.0, 1000.0, 5000.0, 6.4e6] {
        for shift in [Vec3::ZERO, Vec3::new(1e3, 0.0, -2e3), Vec3::new(-3e4, 1e4, 5e4)] {
            let light = shift + Vec3::new(2.0, 10.0, -1.0);
            let eye = shift + Vec3::new(0.0, 3.0, -6.0);
            let scene = ground_scene(radius, shift, light, eye);
            let m = scene.materials[0];
            let tracer = Tracer::new(&scene, 8, 8);
            let center = shift.as_dvec3() - DVec3::Y * radius as f64;
            let mut shadowed = 0;
            let tries = 400;
            for _ in 0..tries {
                // A point on the sphere within 8 units of its top (at most a
                // quarter of the way round on the smaller ones).
                let a = rng.range(0.0, std::f64::consts::TAU);
                let arc = rng.range(0.0, (8.0 / radius as f64).min(0.5));
                let n = DVec3::new(arc.sin() * a.cos(), arc.cos(), arc.sin() * a.sin());
                let dir = (center + n * radius as f64 - eye.as_dvec3()).as_vec3();
                let (color, sample, _) = tracer.trace_ray(eye, dir);
                // The point the ray sees first, in f64.
                let Some(t) = sphere_f64(eye, dir, center, radius as f64) else { continue };
                let target = eye.as_dvec3() + dir.as_dvec3().normalize() * t;
                let n = (target - center).normalize();
                let l = (light.as_dvec3() - target).normalize();
                let n_dot_l = n.dot(l);
                if n_dot_l < 0.05 {
                    continue;
                }
                let want = (m.color * (scene.ambient.x * m.ambient + m.diffuse * n_dot_l as f32)).as_dvec3();
                if sample.lights & 3 != LIGHT_LIT || (color.as_dvec3() - want).abs().max_element() > 2e-3 {
                    shadowed += 1;
                    if shadowed <= 5 {
                        eprintln!("radius {radius}, top at {shift}: point {target} is {color}, lit it is {want} (light state {})", sample.lights & 3);
                    }
                }
            }
            assert_eq!(shadowed, 0, "radius {radius}, top at {shift}: {shadowed} of {tries} lit points shadowed or off");
        }
    }
}
