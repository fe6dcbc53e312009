//! Image tests: the adaptive renderer against the per-pixel reference on
//! moments of the intro, exactness where exactness is the point (square 1,
//! thread count, instruction set), PSNR floors where it is not.

use raytro::engine::frame::Frame;
use raytro::engine::subdivision::{Rule, Settings, LADDER};
use raytro::engine::test_support::skip;
use raytro::engine::timeline::Timeline;
use raytro::engine::tracer::Stats;
use raytro::engine::Isa;
use raytro::headless::image;
use raytro::{audio, intro, render};

const W: u32 = 640;
const H: u32 = 360;

/// Ten moments spread over the shots of the intro, away from the black frames
/// of the fades at shot boundaries.
fn moments(t: &Timeline) -> Vec<f32> {
    let d = t.duration();
    (0..10).map(|i| (i as f32 + 0.5) * d / 10.0).collect()
}

fn settings(square: u32, rule: Rule, isa: Isa) -> Settings {
    Settings { square, rule, isa, ..Settings::default() }
}

fn adaptive(t: &Timeline, time: f32, s: &Settings) -> (Vec<u32>, Stats) {
    render::render_at(t, &audio::builtin(), time, W, H, s)
}

fn reference(t: &Timeline, time: f32) -> Vec<u32> {
    render::reference_at(t, &audio::builtin(), time, W, H)
}

#[test]
fn square_one_equals_the_reference_exactly() {
    let t = intro::builtin();
    for time in moments(&t).into_iter().step_by(3) {
        let (img, stats) = adaptive(&t, time, &settings(1, Rule::Improved, Isa::detect()));
        assert!(img == reference(&t, time), "t = {time}: square 1 differs from the per-pixel reference");
        assert_eq!(stats.points, (W * H) as u64);
    }
}

#[test]
fn one_and_many_threads_give_identical_frames() {
    let t = intro::builtin();
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let many = rayon::ThreadPoolBuilder::new().num_threads(7).build().unwrap();
    for time in moments(&t) {
        let s = Settings::default();
        let (a, _) = one.install(|| adaptive(&t, time, &s));
        let (b, _) = many.install(|| adaptive(&t, time, &s));
        assert!(a == b, "t = {time}: 1 and 7 threads differ");
    }
}

#[test]
fn every_instruction_set_gives_identical_frames() {
    let t = intro::builtin();
    let all = [Isa::Portable, Isa::Sse2, Isa::Avx2, Isa::Avx512];
    let isas: Vec<Isa> = all.into_iter().filter(|isa| isa.supported()).collect();
    for isa in all.iter().filter(|isa| !isa.supported()) {
        skip(&format!("part of every_instruction_set_gives_identical_frames: this CPU has no {}", isa.name()));
    }
    for time in moments(&t).into_iter().step_by(2) {
        let frames: Vec<Vec<u32>> = isas.iter().map(|&isa| adaptive(&t, time, &settings(8, Rule::Improved, isa)).0).collect();
        for (isa, f) in isas.iter().zip(&frames) {
            assert!(*f == frames[0], "t = {time}: {} differs from {}", isa.name(), isas[0].name());
        }
    }
}

#[test]
fn square_eight_is_close_to_the_reference_and_traces_far_fewer_points() {
    let t = intro::builtin();
    let pixels = (W * H) as f64;
    let times = moments(&t);
    let references: Vec<Vec<u32>> = times.iter().map(|&time| reference(&t, time)).collect();
    let mut improved = (0.0, 0.0);
    // The default (improved) rule must hold the floors; the thesis rule is
    // reported beside it: it loses texture detail, as the thesis says.
    for rule in [Rule::Improved, Rule::Thesis] {
        let (mut psnr_sum, mut worst, mut points) = (0.0, f64::INFINITY, 0);
        for (&time, reference) in times.iter().zip(&references) {
            let (img, stats) = adaptive(&t, time, &settings(8, rule, Isa::detect()));
            let e = image::compare(&img, reference);
            eprintln!("{rule:?} t = {time:5.2}: PSNR {:6.2} dB, {:.3} points per pixel", e.psnr, stats.points as f64 / pixels);
            psnr_sum += e.psnr.min(99.0);
            worst = worst.min(e.psnr);
            points += stats.points;
        }
        let mean = psnr_sum / times.len() as f64;
        let per_pixel = points as f64 / (pixels * times.len() as f64);
        eprintln!("{rule:?}: mean PSNR {mean:.2} dB, worst {worst:.2} dB, {per_pixel:.3} points per pixel");
        if rule == Rule::Improved {
            improved = (worst, per_pixel);
            assert!(mean >= 35.0, "mean PSNR {mean:.2} dB under the 35 dB floor");
        }
    }
    let (worst, per_pixel) = improved;
    assert!(worst >= 35.0, "worst frame {worst:.2} dB under the 35 dB floor");
    assert!(per_pixel < 0.35, "{per_pixel:.3} points per pixel is not far fewer than pixels");
}

#[test]
fn every_rung_is_identical_on_every_instruction_set_and_thread_count() {
    let t = intro::builtin();
    let all = [Isa::Portable, Isa::Sse2, Isa::Avx2, Isa::Avx512];
    let isas: Vec<Isa> = all.into_iter().filter(|isa| isa.supported()).collect();
    for isa in all.iter().filter(|isa| !isa.supported()) {
        skip(&format!("part of every_rung_is_identical_on_every_instruction_set_and_thread_count: this CPU has no {}", isa.name()));
    }
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let many = rayon::ThreadPoolBuilder::new().num_threads(7).build().unwrap();
    // A glass shot and a shot of mirrors and text.
    for time in [39.5, 12.5] {
        for (rung, q) in LADDER.iter().enumerate().skip(1) {
            let frames: Vec<Vec<u32>> = isas.iter().map(|&isa| adaptive(&t, time, &q.apply(&settings(8, Rule::Improved, isa))).0).collect();
            for (isa, f) in isas.iter().zip(&frames) {
                assert!(*f == frames[0], "t = {time}, rung {rung}: {} differs from {}", isa.name(), isas[0].name());
            }
            let s = q.apply(&Settings::default());
            assert!(one.install(|| adaptive(&t, time, &s)).0 == many.install(|| adaptive(&t, time, &s)).0, "t = {time}, rung {rung}: 1 and 7 threads differ");
        }
    }
}

#[test]
fn the_whole_intro_has_finite_colours_and_valid_pixels() {
    let t = intro::builtin();
    let (w, h) = (64, 36);
    let s = Settings::default();
    // Every pixel starts as a sentinel no render writes: a pixel left
    // unwritten, or written outside 0x00RRGGBB, has a non-zero top byte.
    const SENTINEL: u32 = 0xdead_beef;
    let mut img = vec![SENTINEL; (w * h) as usize];
    let song = audio::builtin();
    let mut time = 0.0;
    while time <= t.duration() {
        let moment = intro::moment(&t, &song, time);
        img.fill(SENTINEL);
        let stats = render::render(&Frame::new(&moment.scene, &moment.texts, w, h), &s, &mut img);
        assert_eq!(stats.non_finite, 0, "t = {time}: {} points had NaN or infinite colour", stats.non_finite);
        let bad = img.iter().filter(|&&p| p >> 24 != 0).count();
        assert_eq!(bad, 0, "t = {time}: {bad} pixels unwritten or outside 0x00RRGGBB");
        time += 0.25;
    }
}
