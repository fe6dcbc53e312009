//! The tracer against Phong in f64, Snell's law, shadows, the depth and
//! weight limits, nested media and degenerate rays.

use super::prepare::highlight_cosines;
use super::*;
use crate::features::{Sample, LIGHT_HIGHLIGHT, LIGHT_LIT, LIGHT_SHADOW, MISS_ID};
use crate::scene::{Camera, Light, Material, Object, Scene, Shape, Texture};
use crate::simd::mix_u32;
use crate::test_support::{assert_approx_eq, assert_vec_approx};
use glam::Vec2;

fn scene(objects: &[(Shape, Material)], lights: &[Light]) -> Scene {
    let mut s = Scene {
        background: Vec3::new(0.1, 0.2, 0.3),
        zenith: Vec3::new(0.0, 0.0, 0.5),
        ambient: Vec3::splat(0.2),
        camera: Camera { eye: Vec3::new(0.0, 0.0, -5.0), target: Vec3::ZERO, ..Camera::default() },
        ..Scene::default()
    };
    for (i, (shape, m)) in objects.iter().enumerate() {
        s.materials.push(*m).unwrap();
        s.objects.push(Object { shape: *shape, material: i as u8 }).unwrap();
    }
    for l in lights {
        s.lights.push(*l).unwrap();
    }
    s
}

fn sphere(center: Vec3, radius: f32) -> Shape {
    Shape::Sphere { center, radius }
}

fn matte() -> Material {
    Material { color: Vec3::new(0.5, 0.25, 1.0), ambient: 1.0, diffuse: 0.7, specular: 0.5, shininess: 10.0, ..Material::default() }
}

fn light(position: Vec3) -> Light {
    Light { position, color: Vec3::ONE, radius: 0.1 }
}

/// Phong in f64 for one light: ambient + diffuse + specular (thesis ch. 2).
fn phong(m: &Material, ambient: Vec3, p: Vec3, n: Vec3, eye: Vec3, light: Vec3) -> Vec3 {
    let l = (light - p).normalize();
    let v = (eye - p).normalize();
    let n_dot_l = n.dot(l).max(0.0);
    let r = n * 2.0 * n.dot(l) - l;
    let spec = if n_dot_l > 0.0 { m.specular * v.dot(r).max(0.0).powf(m.shininess) } else { 0.0 };
    ambient * m.color * m.ambient + m.color * m.diffuse * n_dot_l + Vec3::splat(spec)
}

#[test]
fn phong_terms_head_on_and_oblique() {
    let lights = [light(Vec3::new(0.0, 0.0, -10.0))];
    let s = scene(&[(sphere(Vec3::ZERO, 1.0), matte())], &lights);
    let t = Tracer::new(&s, 8, 8);
    let eye = Vec3::new(0.0, 0.0, -5.0);
    // Head on: n·l = 1 and v·r = 1.
    let (c, sample, _) = t.trace_ray(eye, Vec3::Z);
    assert_vec_approx(c, phong(&matte(), s.ambient, -Vec3::Z, -Vec3::Z, eye, lights[0].position), 1e-4);
    assert_eq!(sample.lights, LIGHT_HIGHLIGHT, "head-on point is lit with a highlight");
    // Oblique points: diffuse falls with n·l, the highlight with v·r.
    for target in [Vec3::new(0.5, 0.2, -0.8), Vec3::new(-0.7, 0.6, -0.3), Vec3::new(0.1, -0.9, -0.4)] {
        let p = target.normalize();
        let (c, _, _) = t.trace_ray(eye, p - eye);
        // The pow approximation is within 3e-5·h relative.
        assert_vec_approx(c, phong(&matte(), s.ambient, p, p, eye, lights[0].position), 1e-3);
    }
}

#[test]
fn misses_see_the_sky_and_lights_are_visible() {
    let s = scene(&[], &[Light { position: Vec3::new(0.0, 0.0, 5.0), color: Vec3::new(1.0, 0.5, 0.25), radius: 0.5 }]);
    let t = Tracer::new(&s, 8, 8);
    let (c, sample, _) = t.trace_ray(Vec3::ZERO, Vec3::new(1.0, 0.0, 0.0));
    assert_vec_approx(c, s.background, 1e-6);
    assert_eq!(sample.ids, mix_u32(0, MISS_ID * 4));
    let (c, _, _) = t.trace_ray(Vec3::ZERO, Vec3::Y);
    assert_vec_approx(c, s.zenith, 1e-6);
    let (c, _, _) = t.trace_ray(Vec3::ZERO, Vec3::Z);
    assert_vec_approx(c, Vec3::new(1.0, 0.5, 0.25), 1e-6);
}

#[test]
fn shadows_and_lights_that_do_not_shadow() {
    let floor = Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: Vec2::splat(20.0) };
    let plain = Material { specular: 0.0, ..matte() };
    // A big light right above the point: its own sphere must not shadow it,
    // nor may the second light's sphere, which sits on the first one's path.
    let lights = [Light { position: Vec3::new(0.0, 4.0, 0.0), color: Vec3::ONE, radius: 0.5 }, Light { position: Vec3::new(0.0, 2.0, 0.0), color: Vec3::ZERO, radius: 0.5 }];
    let blocker = (sphere(Vec3::new(3.0, 2.0, 0.0), 0.5), plain);
    let s = scene(&[(floor, plain), blocker], &lights);
    let t = Tracer::new(&s, 8, 8);
    let eye = Vec3::new(0.0, 1.0, -3.0);
    let (c, sample, stats) = t.trace_ray(eye, Vec3::new(0.0, 0.0, 0.0) - eye);
    assert_eq!(sample.lights & 3, LIGHT_LIT, "light 0 reaches the floor under it");
    assert_eq!(stats.shadow, 2, "one shadow ray per light");
    assert_approx_eq!(c.x, plain.color.x * (s.ambient.x + plain.diffuse), 1e-5);
    // Under the blocker, straight below it from light 0: in shadow, ambient only.
    let p = Vec3::new(6.0, 0.0, 0.0);
    let (c, sample, _) = t.trace_ray(eye, p - eye);
    assert_eq!(sample.lights & 3, LIGHT_SHADOW, "blocked point is in shadow");
    assert_vec_approx(c, plain.color * s.ambient, 1e-5);
}

#[test]
fn opaque_shadows_are_hard_and_shadows_through_glass_soft() {
    let floor = Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: Vec2::splat(20.0) };
    let plain = Material { specular: 0.0, ..matte() };
    let lights = [light(Vec3::new(0.0, 4.0, 0.0))];
    // Straight below the light's path: an opaque ball over x = -3, glass over x = 3.
    let opaque = (sphere(Vec3::new(-1.5, 2.0, 0.0), 0.5), plain);
    let s = scene(&[(floor, plain), opaque, (sphere(Vec3::new(1.5, 2.0, 0.0), 0.5), glass(1.5))], &lights);
    let t = Tracer::new(&s, 8, 8);
    let eye = Vec3::new(0.0, 1.0, -3.0);
    let at = |x: f32| t.trace_ray(eye, Vec3::new(x, 0.0, 0.0) - eye).1;
    let (dark, faint, open) = (at(-3.0), at(3.0), at(1.0));
    assert_eq!((dark.lights & 3, faint.lights & 3, open.lights & 3), (LIGHT_SHADOW, LIGHT_SHADOW, LIGHT_LIT), "thesis light states");
    assert_ne!(dark.detail, faint.detail, "opaque against glass shadow is a hard edge");
    assert_eq!(faint.detail, open.detail, "a shadow through glass is no hard edge");
    assert_ne!(faint.soft, open.soft, "but a soft one");
}

#[test]
fn bounded_planes_shadow_from_either_side_and_walls_beside_the_light_do_not() {
    // A floor under a light, a square roof between them (its normal up or
    // down: a shadow ray meets it from either side), and a wall at x = -2
    // that the shadow ray from x = -1 heads for but ends before.
    let floor = Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: Vec2::splat(20.0) };
    let wall = Shape::Plane { center: Vec3::new(-2.0, 2.0, 0.0), normal: Vec3::X, size: Vec2::splat(8.0) };
    let plain = Material { specular: 0.0, ..matte() };
    let lights = [light(Vec3::new(-1.8, 4.0, 0.0))];
    let eye = Vec3::new(0.0, 1.0, -3.0);
    for normal in [Vec3::Y, -Vec3::Y] {
        let roof = Shape::Plane { center: Vec3::new(2.0, 2.0, 0.0), normal, size: Vec2::splat(1.0) };
        let t = Tracer::new(&scene(&[(floor, plain), (wall, plain), (roof, plain)], &lights), 8, 8);
        let state = |x: f32| t.trace_ray(eye, Vec3::new(x, 0.0, 0.0) - eye).1.lights & 3;
        // The roof's shadow on the floor spans x = 4.8 to 6.8.
        assert_eq!(state(5.8), LIGHT_SHADOW, "roof with normal {normal} shadows the floor");
        assert_eq!(state(4.0), LIGHT_LIT, "past the roof's shadow (normal {normal})");
        assert_eq!(state(-1.0), LIGHT_LIT, "the wall beside the light casts no shadow (normal {normal})");
    }
}

#[test]
fn the_shadow_cone_culls_no_lane_that_crosses_a_sphere() {
    // Seeded spheres and lights over five magnitudes (radii below
    // `WIDE_RADIUS`, whose spheres are tested in f64); shadow rays from points
    // anywhere around, and from points a hair inside and outside the cone
    // from the light that touches the sphere: the light let through is what
    // `crosses_sphere` alone gives, lane by lane.
    let mut rng = crate::test_support::Rng(0x5eed_c0de);
    let opaque = Material { refraction: 0.0, ..matte() };
    let mut near_edge = 0;
    for round in 0..600 {
        let scale = libm::pow(10.0, rng.range(-2.0, 3.0));
        let center = rng.direction() * scale * rng.range(0.0, 3.0);
        let radius = scale * rng.range(0.05, 1.0);
        let light_at = center + rng.direction() * radius * rng.range(1.01, 40.0);
        let (c, l) = (center.as_vec3(), light_at.as_vec3());
        let s = scene(&[(sphere(c, radius as f32), opaque)], &[light(l)]);
        let t = Tracer::new(&s, 8, 8);
        let points: [Vec3; LANES] = core::array::from_fn(|k| {
            if (round + k) % 2 == 0 {
                return (center + rng.direction() * scale * rng.range(0.0, 6.0)).as_vec3();
            }
            // On the cone: a tangent direction from the light, turned by up
            // to a millionth of a radian either way, beyond the sphere.
            let axis = (center - light_at).normalize();
            let side = axis.cross(rng.direction()).normalize();
            let theta = libm::asin(radius / (center - light_at).length()) + rng.range(-1e-6, 1e-6);
            let dir = axis * libm::cos(theta) + side * libm::sin(theta);
            near_edge += 1;
            (light_at + dir * (center - light_at).length() * rng.range(1.0, 3.0)).as_vec3()
        });
        let to_light = points.map(|p| l - p);
        let ray = Ray { origin: V3::<Portable>::gather(|k| points[k]), dir: V3::gather(|k| to_light[k].normalize()) };
        let t_max = Portable::gather(|k| to_light[k].length());
        let all = Portable::splat(0.0).eq(Portable::splat(0.0));
        let got = t.transmittance(&ray, l, t_max, all).to_array();
        let crosses = crate::shapes::crosses_sphere(&ray, c, radius as f32 * radius as f32, t_max).bits();
        for k in 0..LANES {
            let want = if crosses >> k & 1 != 0 { 0.0 } else { 1.0 };
            assert_eq!(got[k], want, "round {round} lane {k}: point {} light {l} sphere {c} r {radius}", points[k]);
        }
    }
    assert!(near_edge > 2000, "{near_edge} points near the cone's edge");
}

#[test]
fn no_shadow_ray_where_a_light_cannot_show() {
    // A plane without a diffuse term shows a light only in its highlight.
    let floor = Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: Vec2::splat(20.0) };
    let shiny = Material { diffuse: 0.0, specular: 0.9, shininess: 120.0, ..matte() };
    let lights = [light(Vec3::new(0.0, 4.0, 0.0))];
    let blocker = (sphere(Vec3::new(3.0, 2.0, 0.0), 0.5), matte());
    let eye = Vec3::new(0.0, 1.0, -3.0);
    let open = Tracer::new(&scene(&[(floor, shiny)], &lights), 8, 8);
    let blocked = Tracer::new(&scene(&[(floor, shiny), blocker], &lights), 8, 8);
    // Far from the highlight and under the blocker: no shadow ray, and the
    // colour of the unblocked scene.
    let p = Vec3::new(6.0, 0.0, 0.0);
    let (c, sample, stats) = blocked.trace_ray(eye, p - eye);
    assert_eq!(stats.shadow, 0, "no shadow ray outside the specular cone");
    assert_eq!(sample.lights & 3, LIGHT_LIT, "an invisible shadow is no feature");
    assert_vec_approx(c, open.trace_ray(eye, p - eye).0, 1e-6);
    // In the highlight (the mirror direction of the eye), the ray is traced.
    let (_, sample, stats) = open.trace_ray(eye, Vec3::new(0.0, 0.0, -2.4) - eye);
    assert_eq!(stats.shadow, 1);
    assert_eq!(sample.lights & 3, LIGHT_HIGHLIGHT);
}

#[test]
fn snell_law_and_index_one() {
    let n = V3::<Portable>::splat(Vec3::Y);
    for (i, eta) in [0.6f32, 1.0 / 1.5, 1.0, 1.33, 1.5, 2.4].into_iter().enumerate() {
        for k in 0..40 {
            let theta = k as f32 / 40.0 * 1.55;
            let d = Vec3::new(theta.sin(), -theta.cos(), 0.0);
            let (t, tir) = refract(V3::splat(d), n, Portable::splat(eta));
            let sin_t = eta * theta.sin();
            if sin_t < 0.999 {
                assert_eq!(tir.bits() & 1, 0, "case {i}: eta {eta}, theta {theta}: no TIR expected");
                let t = t.lane(0);
                assert_approx_eq!(t.x, sin_t, 1e-5);
                assert!(t.y < 0.0 && (t.length() - 1.0).abs() < 1e-5, "goes through, unit: {t}");
                if eta == 1.0 {
                    assert_vec_approx(t, d, 2e-6);
                }
            } else if sin_t > 1.001 {
                assert_eq!(tir.bits() & 1, 1, "eta {eta}, theta {theta}: total internal reflection");
            }
        }
    }
}

#[test]
fn critical_angle_is_the_boundary() {
    // Glass to air: sin(theta_c) = 1 / 1.5.
    let eta = 1.5f32;
    let theta_c = (1.0 / eta).asin();
    let n = V3::<Portable>::splat(Vec3::Y);
    let at = |theta: f32| refract(V3::splat(Vec3::new(theta.sin(), -theta.cos(), 0.0)), n, Portable::splat(eta));
    assert_eq!(at(theta_c - 1e-3).1.bits() & 1, 0, "just under the critical angle refracts");
    assert_eq!(at(theta_c + 1e-3).1.bits() & 1, 1, "just over it reflects totally");
    // A microradian under it the refracted ray leaves almost along the
    // surface: its cosine is about sqrt(2 eta cos(theta_c) · 1e-6) = 1.5e-3.
    let (t, tir) = at(theta_c - 1e-6);
    assert_eq!(tir.bits() & 1, 0, "a microradian under the critical angle refracts");
    assert!(t.lane(0).y.abs() < 2e-3 && t.lane(0).y < 0.0, "grazing exit: {}", t.lane(0));
}

fn glass(ior: f32) -> Material {
    Material { color: Vec3::ONE, ambient: 0.0, diffuse: 0.0, specular: 0.0, reflection: 0.0, refraction: 0.9, ior, ..Material::default() }
}

#[test]
fn total_internal_reflection_inside_glass_until_the_depth_cap() {
    let s = scene(&[(sphere(Vec3::ZERO, 1.0), glass(1.5))], &[]);
    let t = Tracer::new(&s, 8, 8);
    // From inside at height 0.9: every bounce meets the surface at 64 degrees
    // from the normal, over the critical 41.8: it never leaves the sphere.
    let (_, _, stats) = t.trace_ray(Vec3::new(0.0, 0.9, 0.0), Vec3::X);
    assert_eq!(stats.refracted, 0, "no ray escapes");
    assert_eq!(stats.reflected, MAX_DEPTH as u64, "one reflection per level down to MAX_DEPTH");
    // Straight out from the centre: it leaves.
    let (_, _, stats) = t.trace_ray(Vec3::ZERO, Vec3::X);
    assert_eq!(stats.refracted, 1);
}

#[test]
fn weight_threshold_stops_recursion_before_the_cap() {
    // Mirror with reflection 0.3: 0.3^4 = 0.008 < MIN_RAY_WEIGHT, so at most
    // 3 reflections, between two parallel mirrors that would bounce forever.
    let mirror = Material { reflection: 0.3, ..matte() };
    let wall = |x: f32| Shape::Plane { center: Vec3::new(x, 0.0, 0.0), normal: Vec3::X, size: Vec2::splat(100.0) };
    let t = Tracer::new(&scene(&[(wall(-1.0), mirror), (wall(1.0), mirror)], &[]), 8, 8);
    let (_, _, stats) = t.trace_ray(Vec3::ZERO, Vec3::new(1.0, 0.0, 0.01));
    let expected = (1..).take_while(|&k| 0.3f32.powi(k) > MIN_RAY_WEIGHT).count() as u64;
    assert_eq!((stats.reflected, expected), (3, 3));
}

#[test]
fn limits_cut_the_ray_tree_where_they_say() {
    let mirror = Material { reflection: 0.3, ..matte() };
    let wall = |x: f32| Shape::Plane { center: Vec3::new(x, 0.0, 0.0), normal: Vec3::X, size: Vec2::splat(100.0) };
    let t = Tracer::new(&scene(&[(wall(-1.0), mirror), (wall(1.0), mirror)], &[]), 8, 8);
    let reflected = |limits: Limits| t.with_limits(limits).trace_ray(Vec3::ZERO, Vec3::new(1.0, 0.0, 0.01)).2.reflected;
    // 0.3^2 = 0.09 > 0.05 > 0.3^3: two reflections.
    assert_eq!(reflected(Limits { min_weight: 0.05, ..Limits::default() }), 2);
    assert_eq!(reflected(Limits { max_depth: 1, ..Limits::default() }), 1, "depth cap 1");
    assert_eq!(reflected(Limits { max_depth: 100, min_weight: 0.0, ..Limits::default() }), MAX_DEPTH as u64, "capped at MAX_DEPTH");
    let key = |s: Sample| (s.rgb, s.ids, s.detail, s.soft);
    assert_eq!(key(t.with_limits(Limits::default()).trace_ray(Vec3::ZERO, Vec3::X).1), key(t.trace_ray(Vec3::ZERO, Vec3::X).1));
    // Glass: the objects, shadows and cells seen through weak paths move
    // from the hard signatures to the soft one.
    let s = scene(&[(sphere(Vec3::ZERO, 1.0), glass(1.5)), (wall(-3.0), Material { texture: Texture::Checker { scale: 0.5 }, ..matte() })], &[]);
    let t = Tracer::new(&s, 8, 8);
    let traced = |limits: Limits| t.with_limits(limits).trace_ray(Vec3::new(3.0, 0.1, 0.2), -Vec3::X).1;
    let sample = |soft_below: f32| traced(Limits { soft_below, ..Limits::default() });
    let (strong, weak) = (sample(0.0), sample(0.95));
    assert_eq!(strong.rgb, weak.rgb, "same path, same colour");
    assert_ne!(strong.ids, weak.ids, "the objects behind the glass are no longer hard");
    assert_eq!(weak.ids, traced(Limits { max_depth: 0, ..Limits::default() }).ids, "only the primary hit (weight 1) is");
    assert_ne!(strong.detail, weak.detail, "the checker behind the glass is no longer hard");
    assert_ne!(strong.soft, weak.soft, "they are soft instead");
    let half = sample(0.5);
    assert_eq!((half.ids, half.detail), (strong.ids, strong.detail), "a path of weight 0.9 is not weak under 0.5");
}

#[test]
fn nested_glass_uses_the_enclosing_medium() {
    let s = scene(&[(sphere(Vec3::ZERO, 2.0), glass(1.5)), (sphere(Vec3::ZERO, 1.0), glass(1.33))], &[]);
    let t = Tracer::new(&s, 8, 8);
    let on_inner = V3::<Portable>::splat(Vec3::new(1.0, 0.0, 0.0));
    let on_outer = V3::<Portable>::splat(Vec3::new(0.0, 2.0, 0.0));
    let medium = |p, exclude: u32| t.medium_at(p, Portable::splat(exclude as f32)).to_array()[0];
    assert_eq!(medium(on_inner, 1), 1.5, "outside the inner sphere is the outer glass");
    assert_eq!(medium(on_outer, 0), 1.0, "outside the outer sphere is air");
    assert_eq!(medium(V3::splat(Vec3::new(0.0, 0.5, 0.0)), 0), 1.33, "innermost sphere wins");
    // A ray crossing into a sphere of the same index does not bend: same
    // index inside and out gives eta = 1.
    let same = scene(&[(sphere(Vec3::ZERO, 2.0), glass(1.5)), (sphere(Vec3::ZERO, 1.0), glass(1.5))], &[]);
    let t = Tracer::new(&same, 8, 8);
    assert_eq!(t.medium_at(on_inner, Portable::splat(1.0)).to_array()[0], 1.5);
}

#[test]
fn degenerate_rays_give_finite_colours() {
    let floor = Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: Vec2::splat(20.0) };
    let s = scene(&[(sphere(Vec3::ZERO, 1.0), glass(1.5)), (floor, matte())], &[light(Vec3::new(1.0, 3.0, -1.0))]);
    let t = Tracer::new(&s, 8, 8);
    for (o, d) in [
        (Vec3::new(0.0, 0.5, -5.0), Vec3::ZERO),
        (Vec3::new(0.0, 0.5, -5.0), Vec3::NAN),
        (Vec3::NAN, Vec3::Z),
        (Vec3::INFINITY, Vec3::Z),
        (Vec3::new(0.0, 1.0, -5.0), Vec3::new(0.0, -1e-30, 1.0)),
        (Vec3::new(0.0, 0.0, 0.0), Vec3::Y),
    ] {
        let (c, _, _) = t.trace_ray(o, d);
        assert!(c.is_finite(), "origin {o}, dir {d}: colour {c}");
    }
}

#[test]
fn highlight_cosines_match_the_threshold() {
    let (c, near) = highlight_cosines(0.5, 30.0);
    // The engine's powf is within 1e-4 relative.
    assert_approx_eq!(0.5 * c.powf(30.0), HIGHLIGHT_MIN, HIGHLIGHT_MIN * 1e-4);
    let angle = c.acos() * HIGHLIGHT_NEAR as f32;
    assert_approx_eq!(near, angle.cos(), 1e-5);
    assert_eq!(highlight_cosines(0.0, 30.0), (2.0, 2.0), "no specular, no highlight");
}

#[test]
fn the_weak_layer_keeps_the_colour_of_weak_paths_apart_and_out_of_the_signatures() {
    let wall = |x: f32| Shape::Plane { center: Vec3::new(x, 0.0, 0.0), normal: Vec3::X, size: Vec2::splat(100.0) };
    let checker = Material { texture: Texture::Checker { scale: 0.5 }, ..matte() };
    let s = scene(&[(sphere(Vec3::ZERO, 1.0), glass(1.5)), (wall(-3.0), checker)], &[light(Vec3::new(0.0, 5.0, 0.0))]);
    let t = Tracer::new(&s, 8, 8);
    let (eye, dir) = (Vec3::new(3.0, 0.1, 0.2), -Vec3::X);
    let traced = |limits: Limits| t.with_limits(limits).trace_ray(eye, dir);
    let (full_color, full, full_stats) = traced(Limits::default());
    let (primary_color, primary, _) = traced(Limits { max_depth: 0, ..Limits::default() });
    // The refracted paths have weight 0.9 and less: all weak under 0.95.
    let (color, layered, stats) = traced(Limits { weak_below: 0.95, ..Limits::default() });
    assert_eq!((color, layered.rgb, stats), (full_color, full.rgb, full_stats), "the whole tree is traced, the colour is the same");
    assert_vec_approx(Vec3::from_array(layered.weak), full_color - primary_color, 1e-6);
    assert_eq!(full.weak, [0.0; 3], "no weak layer by default");
    let key = |s: &Sample| (s.ids, s.detail, s.soft, s.lights, s.cell);
    assert_eq!(key(&layered), key(&primary), "only the primary hit is in the signatures");
    assert_ne!(key(&full), key(&primary), "the paths through the glass are in them by default");
    let (_, half, _) = traced(Limits { weak_below: 0.5, ..Limits::default() });
    assert_eq!((key(&half), half.weak), (key(&full), [0.0; 3]), "a path of weight 0.9 is not weak under 0.5");
    // The strong layer alone: the weak branches are not traced.
    let layered_tracer = t.with_limits(Limits { weak_below: 0.95, ..Limits::default() });
    let ray = Ray { origin: V3::<Portable>::splat(eye), dir: V3::splat(dir) };
    let mut strong_stats = Stats::default();
    let (strong, weak, _) = layered_tracer.trace_tree::<Portable, true>(ray, EVERYWHERE, true, &mut strong_stats);
    assert_eq!((strong_stats.refracted, strong_stats.reflected), (0, 0), "no weak branch is traced");
    assert_eq!((strong.lane(0), weak.lane(0)), (primary_color, Vec3::ZERO));
}

#[test]
fn containment_culling_changes_no_ray() {
    // A glass ball holding a bubble, with a floor, a wall, a sphere and a
    // light outside: rays from inside the ball (deep, near the surface
    // either way, in the bubble) and from outside, traced with and without
    // the culling, give the same colour, sample and rays.
    let floor = Shape::Plane { center: Vec3::new(0.0, -3.0, 0.0), normal: Vec3::Y, size: Vec2::splat(40.0) };
    let wall = Shape::Plane { center: Vec3::new(0.0, 0.0, 6.0), normal: -Vec3::Z, size: Vec2::splat(40.0) };
    let checker = Material { texture: Texture::Checker { scale: 0.5 }, reflection: 0.3, ..matte() };
    let bubble = Material { refraction: 0.9, reflection: 0.1, ior: 1.0, ..glass(1.0) };
    let objects = [
        (sphere(Vec3::ZERO, 2.0), Material { reflection: 0.1, ..glass(1.5) }),
        (sphere(Vec3::new(0.6, 0.2, 0.0), 0.7), bubble),
        (floor, checker),
        (wall, matte()),
        (sphere(Vec3::new(4.0, 0.0, 1.0), 1.0), Material { reflection: 0.5, ..matte() }),
    ];
    let t = Tracer::new(&scene(&objects, &[light(Vec3::new(1.0, 8.0, -3.0))]), 8, 8);
    assert_eq!(t.containers.len(), 2, "one per glass sphere");
    let plain = t.without_containment();
    let mut seed = 0x2545_f491_u32;
    let mut random = || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        seed as f32 / u32::MAX as f32 * 2.0 - 1.0
    };
    let mut culled = 0;
    for i in 0..4000 {
        let dir = Vec3::new(random(), random(), random()).normalize_or(Vec3::X);
        let radius = [0.5, 1.9, 1.999_999, 2.000_001, 2.5, 6.0][i % 6];
        let origin = Vec3::new(random(), random(), random()).normalize_or(Vec3::Y) * radius;
        let ray = Ray { origin: V3::<Portable>::splat(origin), dir: V3::splat(dir) };
        culled += t.container(&ray, Portable::splat(0.0).eq(Portable::splat(0.0))).is_some() as u32;
        let (a, b) = (t.trace_ray(origin, dir), plain.trace_ray(origin, dir));
        assert!(a.0 == b.0 && a.1 == b.1 && a.2 == b.2, "ray {i} from {origin} along {dir}: {a:?} against {b:?}");
    }
    assert!(culled > 1000, "only {culled} of 4000 rays start inside");
}

#[test]
fn the_textured_node_is_the_heavy_floor_seen_in_a_mirror_or_through_glass() {
    let floor = (Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: Vec2::splat(100.0) }, Material { texture: Texture::Checker { scale: 0.5 }, ..matte() });
    let mirror = |reflection: f32| (Shape::Plane { center: Vec3::new(0.0, 0.0, 5.0), normal: -Vec3::Z, size: Vec2::splat(100.0) }, Material { diffuse: 0.05, reflection, ..matte() });
    let eye = Vec3::new(0.3, 2.0, 0.2);
    let dir = (Vec3::new(0.1, 1.07, 5.0) - eye).normalize();
    // Where the eye sees the floor in the mirror, by hand.
    let on_mirror = eye + dir * ((5.0 - eye.z) / dir.z);
    let reflected = Vec3::new(dir.x, dir.y, -dir.z);
    let on_floor = on_mirror + reflected * (on_mirror.y / -reflected.y);
    let lights = [light(Vec3::new(0.0, 5.0, 0.0))];
    for (reflection, heavy) in [(0.9, true), (0.4, false)] {
        let s = scene(&[floor, mirror(reflection)], &lights);
        let (_, sample, _) = Tracer::new(&s, 8, 8).trace_ray(eye, dir);
        if heavy {
            // The unfolded ray meets the floor where the path does.
            let (o, d) = (Vec3::from_array(sample.texture_origin), Vec3::from_array(sample.texture_dir));
            assert_vec_approx(o + d * (-o.y / d.y), on_floor, 1e-4);
            assert_eq!((sample.object, sample.texture_curved), (0, false), "the floor, through a plane");
            assert_ne!(sample.cell, 0);
        } else {
            assert_eq!((sample.object, sample.cell), (MISS_ID, 0), "a path of weight 0.4 is no textured node");
        }
    }
    // Another cell of the floor: in the cell of a heavy path, in the detail of a light one.
    let across = (Vec3::new(0.7, 1.07, 5.0) - eye).normalize();
    for reflection in [0.9, 0.4] {
        let t = Tracer::new(&scene(&[floor, mirror(reflection)], &lights), 8, 8);
        let ((_, a, _), (_, b, _)) = (t.trace_ray(eye, dir), t.trace_ray(eye, across));
        assert_eq!(a.ids, b.ids);
        assert_eq!((a.cell != b.cell, a.detail != b.detail), (reflection > 0.5, reflection < 0.5), "reflection {reflection}");
    }
    // Through a glass ball in front of the mirror, the path bends.
    let ball = (sphere(on_mirror - dir * 1.5, 0.5), glass(1.5));
    let (_, bent, _) = Tracer::new(&scene(&[floor, mirror(0.9), ball], &lights), 8, 8).trace_ray(eye, dir);
    assert!(bent.texture_curved && bent.object == 0, "{bent:?}");
}
