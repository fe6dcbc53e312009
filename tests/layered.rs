//! The layered fill on moments of the intro: a weak layer that no traced
//! path falls into changes no pixel at any rung (so the layered code path
//! gives today's frames), nor do soft features below it; a real one traces
//! fewer rays for an error that stays bounded, and splitting where the weak
//! layer varies buys back error for rays.

use raytro::engine::subdivision::{Settings, LADDER};
use raytro::engine::timeline::Timeline;
use raytro::engine::tracer::Stats;
use raytro::headless::image;
use raytro::{audio, intro, render};

const W: u32 = 480;
const H: u32 = 270;

/// Moments spread over the whole intro, a third of a second off the second.
fn moments(t: &Timeline) -> Vec<f32> {
    let n = 24;
    (0..n).map(|i| ((i as f32 + 0.33) * t.duration() / n as f32).floor() + 0.33).collect()
}

fn adaptive(t: &Timeline, time: f32, s: &Settings) -> (Vec<u32>, Stats) {
    render::render_at(t, &audio::builtin(), time, W, H, s)
}

fn reference(t: &Timeline, time: f32) -> Vec<u32> {
    render::reference_at(t, &audio::builtin(), time, W, H)
}

#[test]
fn a_weak_layer_below_every_traced_path_changes_no_pixel() {
    let t = intro::builtin();
    for time in moments(&t) {
        for (rung, q) in LADDER.iter().enumerate().filter(|(_, q)| q.limits.weak_below == 0.0) {
            let s = q.apply(&Settings::default());
            // Only paths heavier than `min_weight` are traced: none is weak.
            let mut layered = s;
            layered.limits.weak_below = s.limits.min_weight;
            let (today, stats) = adaptive(&t, time, &s);
            let (frame, layered_stats) = adaptive(&t, time, &layered);
            assert!(frame == today, "t = {time}, rung {rung}: the layered path changed pixels");
            assert_eq!(layered_stats, stats, "t = {time}, rung {rung}");
        }
    }
}

#[test]
fn soft_features_below_the_weak_layer_change_no_pixel() {
    // A path weaker than `weak_below` puts its features in no signature, so
    // making the hard features of paths weaker still soft is inert: no rung
    // needs both.
    let t = intro::builtin();
    for time in moments(&t) {
        for (rung, q) in LADDER.iter().enumerate().filter(|(_, q)| q.limits.weak_below > 0.0) {
            assert!(q.limits.soft_below == 0.0 || q.limits.soft_below > q.limits.weak_below, "rung {rung} sets an inert soft_below");
            let s = q.apply(&Settings::default());
            let mut soft = s;
            soft.limits.soft_below = s.limits.weak_below;
            let ((today, stats), (frame, soft_stats)) = (adaptive(&t, time, &s), adaptive(&t, time, &soft));
            assert!(frame == today, "t = {time}, rung {rung}: soft features below the weak layer changed pixels");
            assert_eq!(soft_stats, stats, "t = {time}, rung {rung}");
        }
    }
}

#[test]
fn the_weak_layer_traces_fewer_rays_for_a_bounded_error() {
    let t = intro::builtin();
    // The median frame, the glass approach and inside, the mirrors.
    for time in [20.5, 40.5, 45.5, 58.5] {
        let truth = reference(&t, time);
        for (rung, q) in LADDER.iter().enumerate().filter(|(_, q)| q.limits.weak_below > 0.0) {
            // The weak layer alone: the textured fill follows no bent rays
            // (tests/textured.rs measures that).
            let mut s = q.apply(&Settings::default());
            s.spans.curved = 0;
            let mut whole = s;
            whole.limits.weak_below = 0.0;
            let ((frame, stats), (whole_frame, whole_stats)) = (adaptive(&t, time, &s), adaptive(&t, time, &whole));
            let (db, whole_db) = (image::compare(&frame, &truth).psnr, image::compare(&whole_frame, &truth).psnr);
            println!("t = {time}, rung {rung}: {} rays, {db:.2} dB (without the weak layer {} rays, {whole_db:.2} dB)", stats.rays(), whole_stats.rays());
            assert!(stats.rays() < whole_stats.rays(), "t = {time}, rung {rung}: no fewer rays");
            // The weak layer loses at most 1.5 dB, or stays above 28 dB: at
            // 480x270 an edge is a larger share of the frame than at 1080p
            // (docs/performance.md), and in the glass the 8-pixel weak layer
            // is the error floor (about 30 dB here).
            assert!(db >= whole_db - 1.5 || db >= 28.0, "t = {time}, rung {rung}: {db:.2} dB ({whole_db:.2} without the weak layer)");
        }
    }
}

#[test]
fn splitting_where_the_weak_layer_varies_buys_back_error_for_rays() {
    let t = intro::builtin();
    // The glass approach and inside, the mirrors: where the 8-pixel weak
    // layer is the error floor.
    for time in [40.5, 45.5, 58.5] {
        let truth = reference(&t, time);
        let mut s = Settings::default();
        s.limits.weak_below = 0.5;
        // Interpolated over whole squares, split where it varies by more than
        // 0.04, wherever it varies at all, and no weak layer.
        let curve: Vec<(u64, f64)> = [(0.5, f32::INFINITY), (0.5, 0.04), (0.5, 0.0), (0.0, f32::INFINITY)]
            .into_iter()
            .map(|(weak_below, weak_spread)| {
                s.limits.weak_below = weak_below;
                s.limits.weak_spread = weak_spread;
                let (frame, stats) = adaptive(&t, time, &s);
                (stats.rays(), image::compare(&frame, &truth).psnr)
            })
            .collect();
        println!("t = {time}: (rays, dB) {curve:?}");
        assert!(curve.windows(2).all(|w| w[0].0 < w[1].0), "t = {time}: rays do not grow with the splits: {curve:?}");
        // Measured here: 3.1 to 3.9 dB more at 0.04.
        assert!(curve[1].1 >= curve[0].1 + 1.5, "t = {time}: splitting at 0.04 gains under 1.5 dB: {curve:?}");
        assert!(curve[2].1 >= curve[1].1 - 0.5, "t = {time}: splitting everywhere loses to 0.04: {curve:?}");
    }
}
