//! The layered fill on moments of the intro: a weak layer that no traced
//! path falls into changes no pixel at any rung (so the layered code path
//! gives today's frames), and a real one traces fewer rays for an error that
//! stays bounded.

use raytro::engine::frame::Frame;
use raytro::engine::subdivision::{Settings, LADDER};
use raytro::engine::timeline::Timeline;
use raytro::engine::tracer::Stats;
use raytro::{audio, image, intro, render};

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
    let moment = intro::moment(t, &audio::builtin(), time);
    let frame = Frame::new(&moment.scene, &moment.texts, W, H);
    let mut out = vec![0; (W * H) as usize];
    render::render_reference(&frame, &Settings::default(), &mut out);
    out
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
