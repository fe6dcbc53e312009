//! Image tests of big textured ground spheres (radius 50 on the f32 path,
//! 5000 on the f64 one) against a per-pixel trace in f64 written here, apart
//! from the engine's tracer: Whitted with Phong, a shadow ray per light and
//! reflection, the same scene model and output encoding. The engine's frames
//! must be close to it (PSNR floors) and the same on every instruction set.

use raytro::engine::color::{encode, pack};
use raytro::engine::test_support::{self, sphere_roots};
use raytro::engine::frame::Frame;
use raytro::engine::glam::{DVec3, Vec3};
use raytro::engine::scene::{Camera, Light, Material, Object, Scene, Shape, Texture};
use raytro::engine::simd::{Portable, Real};
use raytro::engine::subdivision::Settings;
use raytro::engine::tracer::{MAX_DEPTH, MIN_RAY_WEIGHT};
use raytro::engine::Isa;
use raytro::headless::image;
use raytro::render;

const W: u32 = 480;
const H: u32 = 270;

/// A checkered ground sphere of `radius` with its top at the origin, a
/// plain ball on it casting a shadow, one light.
fn ground(radius: f32, eye: Vec3, target: Vec3) -> Scene {
    let mut s = Scene {
        background: Vec3::new(0.55, 0.6, 0.7),
        zenith: Vec3::new(0.1, 0.2, 0.5),
        ambient: Vec3::splat(0.15),
        camera: Camera { eye, target, sky: Vec3::Y, fov: 60.0 },
        ..Scene::default()
    };
    let floor = Material {
        color: Vec3::new(0.9, 0.85, 0.7),
        color2: Vec3::new(0.15, 0.2, 0.35),
        texture: Texture::Checker { scale: 1.0 },
        ambient: 1.0,
        diffuse: 0.75,
        specular: 0.3,
        shininess: 20.0,
        reflection: 0.25,
        ..Material::default()
    };
    let ball = Material { color: Vec3::new(0.8, 0.2, 0.1), ambient: 1.0, diffuse: 0.8, specular: 0.5, shininess: 40.0, ..Material::default() };
    s.materials.push(floor).unwrap();
    s.materials.push(ball).unwrap();
    s.objects.push(Object { shape: Shape::Sphere { center: Vec3::new(0.0, -radius, 0.0), radius }, material: 0 }).unwrap();
    s.objects.push(Object { shape: Shape::Sphere { center: Vec3::new(1.5, 1.0, 2.0), radius: 1.0 }, material: 1 }).unwrap();
    s.lights.push(Light { position: Vec3::new(-4.0, 9.0, -3.0), color: Vec3::splat(0.9), radius: 0.2 }).unwrap();
    s
}

/// The engine's frame: every pixel traced (`square` 1) or adaptive.
fn engine(scene: &Scene, settings: &Settings) -> Vec<u32> {
    let frame = Frame::new(scene, &[], W, H);
    let mut out = vec![0; (W * H) as usize];
    if settings.square == 1 {
        render::render_reference(&frame, settings, &mut out);
    } else {
        render::render(&frame, settings, &mut out);
    }
    out
}

/// Nearest positive root of `|o + t d - c| = r` for unit `d`, in f64.
fn sphere(o: DVec3, d: DVec3, c: DVec3, r: f64) -> Option<f64> {
    let (t0, t1) = sphere_roots(o, d, c, r)?;
    [t0, t1].into_iter().find(|&t| t > 1e-9 * (1.0 + (o - c).length()))
}

/// The scene in f64, traced pixel by pixel.
struct F64Tracer {
    scene: Scene,
    spheres: Vec<(DVec3, f64, Material)>,
}

impl F64Tracer {
    fn new(scene: &Scene) -> F64Tracer {
        let spheres = scene
            .objects
            .iter()
            .map(|o| match o.shape {
                Shape::Sphere { center, radius } => (center.as_dvec3(), radius as f64, scene.materials[o.material as usize]),
                Shape::Plane { .. } => unreachable!("spheres only"),
            })
            .collect();
        F64Tracer { scene: *scene, spheres }
    }

    /// Closest sphere hit (index, distance) or light (None, distance).
    fn closest(&self, o: DVec3, d: DVec3) -> Option<(Option<usize>, f64)> {
        let mut best: Option<(Option<usize>, f64)> = None;
        let mut take = |id, t: Option<f64>| {
            if let Some(t) = t
                && best.is_none_or(|(_, b)| t < b)
            {
                best = Some((id, t));
            }
        };
        for (i, (c, r, _)) in self.spheres.iter().enumerate() {
            take(Some(i), sphere(o, d, *c, *r));
        }
        for l in self.scene.lights.iter() {
            take(None, sphere(o, d, l.position.as_dvec3(), l.radius as f64));
        }
        best
    }

    /// Linear colour along a ray with path weight `weight` at `depth`.
    fn trace(&self, o: DVec3, d: DVec3, weight: f64, depth: u32) -> DVec3 {
        let s = &self.scene;
        let Some((id, t)) = self.closest(o, d) else {
            let (bg, zenith) = (s.background.as_dvec3(), s.zenith.as_dvec3());
            return (bg + (zenith - bg) * d.y.max(0.0)) * weight;
        };
        let Some(i) = id else {
            return s.lights[0].color.as_dvec3() * weight;
        };
        let (c, r, m) = self.spheres[i];
        let p = o + d * t;
        let n = (p - c) / r;
        let base = match m.texture {
            Texture::Checker { scale } => {
                let inv = (1.0 / scale) as f64;
                let local = (p - c) * inv;
                let sum = local.x.floor() + local.y.floor() + local.z.floor();
                let parity = sum - (sum * 0.5).floor() * 2.0;
                if parity > 0.5 { m.color2.as_dvec3() } else { m.color.as_dvec3() }
            }
            Texture::Plain => m.color.as_dvec3(),
        };
        let mut factor = s.ambient.as_dvec3() * m.ambient as f64;
        let mut specular = DVec3::ZERO;
        for l in s.lights.iter() {
            let to_light = l.position.as_dvec3() - p;
            let dist = to_light.length();
            let l_dir = to_light / dist;
            let n_dot_l = n.dot(l_dir);
            if n_dot_l <= 0.0 {
                continue;
            }
            // Exact geometry: the shadow ray starts on the surface and the
            // hit at t = 0 is excluded by `sphere`'s threshold.
            let blocked = self.spheres.iter().any(|(c, r, _)| sphere(p, l_dir, *c, *r).is_some_and(|t| t < dist));
            if blocked {
                continue;
            }
            let v_dot_r = -d.dot(n * (2.0 * n_dot_l) - l_dir);
            factor += l.color.as_dvec3() * (m.diffuse as f64 * n_dot_l);
            if v_dot_r > 0.0 {
                specular += l.color.as_dvec3() * (m.specular as f64 * v_dot_r.min(1.0).powf(m.shininess as f64));
            }
        }
        let mut color = (base * factor + specular) * weight;
        let w_r = weight * m.reflection as f64;
        if depth < MAX_DEPTH && w_r > MIN_RAY_WEIGHT as f64 {
            color += self.trace(p, d - n * (2.0 * d.dot(n)), w_r, depth + 1);
        }
        color
    }

    /// The frame, encoded like the engine's (12-bit linear, sRGB).
    fn render(&self) -> Vec<u32> {
        let cam = &self.scene.camera;
        let (eye, target) = (cam.eye.as_dvec3(), cam.target.as_dvec3());
        let forward = (target - eye).normalize();
        let right = cam.sky.as_dvec3().cross(forward).normalize();
        let up = forward.cross(right);
        let pixel = 2.0 * ((cam.fov as f64).to_radians() * 0.5).tan() / H as f64;
        let (du, dv) = (right * pixel, -up * pixel);
        let corner = forward - du * (W as f64 * 0.5 - 0.5) - dv * (H as f64 * 0.5 - 0.5);
        let channel = |v: f64| encode(Portable::splat(v as f32))[0];
        let mut out = Vec::with_capacity((W * H) as usize);
        for y in 0..H {
            for x in 0..W {
                let d = (corner + du * x as f64 + dv * y as f64).normalize();
                let c = self.trace(eye, d, 1.0, 0);
                out.push(pack(channel(c.x), channel(c.y), channel(c.z)));
            }
        }
        out
    }
}

fn settings(square: u32, isa: Isa) -> Settings {
    Settings { square, isa, ..Settings::default() }
}

/// The engine's per-pixel and adaptive frames of `scene` against the f64
/// trace, each above its PSNR floor, and the same on every instruction set.
fn check(name: &str, scene: &Scene, per_pixel_floor: f64, adaptive_floor: f64) {
    let want = F64Tracer::new(scene).render();
    let got = engine(scene, &settings(1, Isa::detect()));
    let per_pixel = image::compare(&got, &want);
    let adaptive = image::compare(&engine(scene, &settings(8, Isa::detect())), &want);
    eprintln!("{name}: per pixel {:.2} dB ({:.3}% off by > 2/255), square 8 {:.2} dB", per_pixel.psnr, 100.0 * per_pixel.off_by_more_than_2, adaptive.psnr);
    if let Ok(dir) = std::env::var("RAYTRO_TEST_IMAGES") {
        let dir = std::path::Path::new(&dir);
        image::write_png(&dir.join(format!("{name}-engine.png")), &got, W, H).unwrap();
        image::write_png(&dir.join(format!("{name}-f64.png")), &want, W, H).unwrap();
    }
    assert!(per_pixel.psnr >= per_pixel_floor, "{name}: per-pixel frame {:.2} dB against the f64 trace, under {per_pixel_floor} dB", per_pixel.psnr);
    assert!(adaptive.psnr >= adaptive_floor, "{name}: square 8 {:.2} dB against the f64 trace, under {adaptive_floor} dB", adaptive.psnr);
    for isa in [Isa::Portable, Isa::Sse2, Isa::Avx2, Isa::Avx512] {
        if !isa.supported() {
            test_support::skip(&format!("part of {name}: this CPU has no {}", isa.name()));
            continue;
        }
        for square in [1, 8] {
            let reference = engine(scene, &settings(square, Isa::detect()));
            assert!(engine(scene, &settings(square, isa)) == reference, "{name}: {} differs at square {square}", isa.name());
        }
    }
}

#[test]
fn ground_sphere_of_radius_50_is_lit_without_acne() {
    // Self-shadowed and speckled all over, it was 14.8 dB (square 8: 15.0).
    check("ground-50", &ground(50.0, Vec3::new(0.0, 2.5, -7.0), Vec3::new(0.5, 0.0, 3.0)), 45.0, 30.0);
}

#[test]
fn ground_sphere_of_radius_5000_has_its_checker_in_place() {
    // With a disc of swapped cells 3 units wide at its top (texture
    // coordinates in f32, to ulp(5000)), it was 20.3 dB (square 8: 19.9).
    check("ground-5000", &ground(5000.0, Vec3::new(0.0, 3.0, -4.0), Vec3::new(0.0, 0.0, 0.5)), 45.0, 30.0);
}
