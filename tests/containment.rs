//! Containment culling on moments of the intro: the frames are the same
//! with it and without it, for the per-pixel reference and every rung,
//! above all in the glass shot, where the camera enters the ball.

use raytro::engine::frame::Frame;
use raytro::engine::subdivision::{Settings, LADDER};
use raytro::{audio, intro, render};

const W: u32 = 320;
const H: u32 = 180;

#[test]
fn containment_culling_changes_no_pixel() {
    let t = intro::builtin();
    let song = audio::builtin();
    // Every half second of the glass shot, and a moment of every other shot.
    let glass = (0..32).map(|i| 32.25 + i as f32 * 0.5);
    for time in glass.chain([5.5, 20.5, 55.5, 70.5, 85.5]) {
        let m = intro::moment(&t, &song, time);
        let culled = Frame::new(&m.scene, &m.texts, W, H);
        let mut plain = Frame::new(&m.scene, &m.texts, W, H);
        plain.tracer = plain.tracer.without_containment();
        let mut a = vec![0; (W * H) as usize];
        let mut b = a.clone();
        let d = Settings::default();
        let (sa, sb) = (render::render_reference(&culled, &d, &mut a), render::render_reference(&plain, &d, &mut b));
        assert!(a == b && sa == sb, "t = {time}: the reference changed");
        for (rung, q) in LADDER.iter().enumerate() {
            let s = q.apply(&d);
            let (sa, sb) = (render::render(&culled, &s, &mut a), render::render(&plain, &s, &mut b));
            assert!(a == b && sa == sb, "t = {time}, rung {rung}: the frame changed");
        }
    }
}
