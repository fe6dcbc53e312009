//! The textured fill through the ray tree: the checker seen in plane mirrors
//! is filled from the interpolated rays that reach it, exactly, instead of
//! splitting at its cells; through glass the fill follows bent rays only as
//! far as the rung lets it, for fewer rays at a bounded error.

use raytro::engine::frame::Frame;
use raytro::engine::glam::{Vec2, Vec3};
use raytro::engine::scene::{Camera, Light, Material, Object, Scene, Shape, Texture};
use raytro::engine::subdivision::{Settings, LADDER};
use raytro::engine::tracer::Stats;
use raytro::headless::image;
use raytro::{audio, intro, render};

const W: u32 = 480;
const H: u32 = 270;

/// Two facing mirrors over a floor, checkered or `plain`, seen from
/// between them: the floor, and the floor in the mirrors, many times over.
fn hall(plain: bool) -> Scene {
    let mut s = Scene {
        background: Vec3::new(0.4, 0.5, 0.7),
        zenith: Vec3::new(0.1, 0.2, 0.5),
        ambient: Vec3::splat(0.15),
        camera: Camera { eye: Vec3::new(0.4, 1.6, -2.0), target: Vec3::new(0.0, 0.6, 6.0), sky: Vec3::Y, fov: 60.0 },
        ..Scene::default()
    };
    let texture = if plain { Texture::Plain } else { Texture::Checker { scale: 0.5 } };
    let floor = Material { color: Vec3::new(0.9, 0.85, 0.7), color2: Vec3::new(0.15, 0.2, 0.35), texture, ambient: 1.0, diffuse: 0.75, ..Material::default() };
    let mirror = Material { color: Vec3::splat(0.9), ambient: 0.0, diffuse: 0.05, specular: 0.0, reflection: 0.9, ..Material::default() };
    s.materials.push(floor).unwrap();
    s.materials.push(mirror).unwrap();
    let plane = |center: Vec3, normal: Vec3, size: Vec2, material| Object { shape: Shape::Plane { center, normal, size }, material };
    s.objects.push(plane(Vec3::ZERO, Vec3::Y, Vec2::splat(40.0), 0)).unwrap();
    s.objects.push(plane(Vec3::new(0.0, 2.0, 6.0), -Vec3::Z, Vec2::new(8.0, 4.0), 1)).unwrap();
    s.objects.push(plane(Vec3::new(0.0, 2.0, -6.0), Vec3::Z, Vec2::new(8.0, 4.0), 1)).unwrap();
    s.lights.push(Light { position: Vec3::new(-1.0, 5.0, 0.0), color: Vec3::splat(0.9), radius: 0.2 }).unwrap();
    s
}

fn frame(scene: &Scene, settings: &Settings) -> (Vec<u32>, Stats) {
    let frame = Frame::new(scene, &[], W, H);
    let mut out = vec![0; (W * H) as usize];
    let stats = if settings.square == 1 { render::render_reference(&frame, settings, &mut out) } else { render::render(&frame, settings, &mut out) };
    (out, stats)
}

#[test]
fn the_checker_in_plane_mirrors_is_filled_exactly_without_splitting_at_its_cells() {
    let adaptive = Settings::default();
    let (checkered, stats) = frame(&hall(false), &adaptive);
    let (truth, _) = frame(&hall(false), &Settings { square: 1, ..adaptive });
    let (_, plain_stats) = frame(&hall(true), &adaptive);
    // Wrong cells would be whole steps of the checker's contrast; only ties
    // on cell edges (a few pixels) and the bilinear light may differ.
    let c = image::compare(&checkered, &truth);
    let wrong = checkered.iter().zip(&truth).filter(|(a, b)| (0..3).any(|k| ((**a >> (8 * k)) & 0xff).abs_diff((**b >> (8 * k)) & 0xff) > 16)).count();
    println!("{:.2} dB, {wrong} pixels off by more than 16; {} points with the checker, {} without", c.psnr, stats.points, plain_stats.points);
    assert!(c.psnr >= 45.0, "{:.2} dB", c.psnr);
    assert!(wrong <= (W * H / 2000) as usize, "{wrong} pixels in wrong cells");
    // The checker's edges, in the floor and in every reflection of it, add
    // few points: where the corners see the same plane, the fill draws them.
    assert!(stats.points as f64 <= 1.25 * plain_stats.points as f64, "{} points with the checker, {} without", stats.points, plain_stats.points);
}

#[test]
fn following_bent_rays_through_glass_trades_rays_for_a_bounded_error() {
    let t = intro::builtin();
    let song = audio::builtin();
    // Outside the glass, the approach, inside it.
    for time in [36.5, 40.5, 45.5] {
        let truth = render::reference_at(&t, &song, time, W, H);
        for (rung, q) in LADDER.iter().enumerate().filter(|(_, q)| q.spans.curved > 0) {
            let s = q.apply(&Settings::default());
            let straight = Settings { spans: raytro::engine::subdivision::Spans { curved: 0, ..s.spans }, ..s };
            let ((bent, stats), (split, split_stats)) = (render::render_at(&t, &song, time, W, H, &s), render::render_at(&t, &song, time, W, H, &straight));
            let (db, split_db) = (image::compare(&bent, &truth).psnr, image::compare(&split, &truth).psnr);
            println!("t = {time}, rung {rung}: {} rays, {db:.2} dB (splitting at bent cells {} rays, {split_db:.2} dB)", stats.rays(), split_stats.rays());
            assert!(stats.rays() < split_stats.rays(), "t = {time}, rung {rung}: no fewer rays");
            assert!(db >= split_db - 2.5, "t = {time}, rung {rung}: {db:.2} dB ({split_db:.2} splitting)");
        }
    }
}
