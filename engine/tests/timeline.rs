//! The timeline format: what parses, how it evaluates at any time, and the
//! line, column and reason of every kind of mistake.

use raytro_engine::glam::Vec3;
use raytro_engine::scene::{Shape, Texture};
use raytro_engine::timeline::Timeline;

const SMALL: &str = r#"
# materials first
material red
  color 1 0 0  specular 0.5 shininess 20
material floor
  color 0.9 0.9 0.9  color2 0.1 0.1 0.1  checker 2  reflect 0.25

shot "One" 0 10
  background 0 0 0.5
  fade in 2
  fade out 1
  camera
    eye 0 1 -5  target 0 0 0  fov 50
    at 10 eye 10 1 -5 ease inout
  sphere red
    center 0 1 0  radius 1
    at 4 center 0 3 0
    at 8 center 0 1 0 ease hold
  plane floor
    center 0 0 0  normal 0 1 0  size 8 6
  light
    position 2 5 -2  color 1 1 1
  material red
    at 0 color 1 0 0
    at 10 color 0 0 1
  text "HELLO" 1 5
    position 0.5 0.25  size 0.1  fade 1

shot "Two" 12 20
  zenith 0 0 1
  camera
    eye 0 0 -3
  sphere red
"#;

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).abs().max_element() < 1e-5
}

#[test]
fn parses_shots_materials_and_blocks() {
    let t = Timeline::parse(SMALL).unwrap();
    assert_eq!(t.shots.len(), 2);
    assert_eq!((t.shot_name(0), t.shot_name(1)), ("One", "Two"));
    assert_eq!(t.duration(), 20.0);
    assert_eq!(t.materials.len(), 2);
    assert_eq!(t.materials[1].material.texture, Texture::Checker { scale: 2.0 });
    assert_eq!(t.materials[1].material.reflection, 0.25);
}

#[test]
fn keyframes_interpolate_with_easing_and_hold_at_the_ends() {
    let t = Timeline::parse(SMALL).unwrap();
    let eye = |time: f32| t.eval(time).scene.camera.eye;
    assert!(close(eye(0.0), Vec3::new(0.0, 1.0, -5.0)));
    assert!(close(eye(5.0), Vec3::new(5.0, 1.0, -5.0)), "inout is symmetric: halfway at the middle");
    assert!(eye(2.5).x < 2.5, "inout starts slowly: {}", eye(2.5));
    assert!((eye(9.999) - Vec3::new(10.0, 1.0, -5.0)).length() < 1e-3, "reaches the last key: {}", eye(9.999));
    let center = |time: f32| match t.eval(time).scene.objects[0].shape {
        Shape::Sphere { center, .. } => center,
        _ => panic!("object 0 is the sphere"),
    };
    assert!(close(center(2.0), Vec3::new(0.0, 2.0, 0.0)), "linear between keys: {}", center(2.0));
    assert!(close(center(7.9), Vec3::new(0.0, 3.0, 0.0)), "hold keeps the previous value: {}", center(7.9));
    assert!(close(center(8.0), Vec3::new(0.0, 1.0, 0.0)), "and jumps at the key");
    assert!(close(center(9.5), Vec3::new(0.0, 1.0, 0.0)), "after the last key the value holds");
}

#[test]
fn spline_passes_through_its_keys_smoothly() {
    let src = "shot \"s\" 0 10\n  camera\n    eye 1 0 0\n    at 1 eye 0 1 0 ease spline\n    at 2 eye -1 0 0 ease spline\n    at 3 eye 0 -1 0 ease spline\n";
    let t = Timeline::parse(src).unwrap();
    let eye = |time: f32| t.eval(time).scene.camera.eye;
    for (time, want) in [(1.0, Vec3::Y), (2.0, -Vec3::X), (3.0, -Vec3::Y)] {
        assert!(close(eye(time), want), "through the key at {time}: {}", eye(time));
    }
    // Between keys the path bulges outwards like a circle, unlike a chord.
    let mid = eye(1.5);
    assert!(mid.length() > 0.75 && mid.length() < 1.05, "|eye(1.5)| = {}", mid.length());
    // No jump in velocity at a key: central differences agree on both sides.
    let v = |a: f32, b: f32| (eye(b) - eye(a)) / (b - a);
    assert!((v(1.99, 2.0) - v(2.0, 2.01)).length() < 0.05, "velocity is continuous at 2");
}

#[test]
fn unkeyed_properties_are_constants_and_defaults_fill_the_rest() {
    let t = Timeline::parse(SMALL).unwrap();
    let s = t.eval(3.0).scene;
    assert_eq!(s.camera.fov, 50.0);
    assert_eq!(s.camera.sky, Vec3::Y, "sky defaults to +y");
    assert_eq!(s.background, Vec3::new(0.0, 0.0, 0.5));
    assert_eq!(s.zenith, s.background, "zenith defaults to the background");
    match s.objects[1].shape {
        Shape::Plane { size, normal, .. } => assert_eq!((size.x, size.y, normal), (8.0, 6.0, Vec3::Y)),
        _ => panic!("object 1 is the plane"),
    }
    assert_eq!(s.lights.len(), 1);
    assert_eq!(s.lights[0].radius, 0.1, "default light radius");
}

#[test]
fn materials_animate_inside_a_shot() {
    let t = Timeline::parse(SMALL).unwrap();
    let red = |time: f32| t.eval(time).scene.materials[0];
    assert!(close(red(5.0).color, Vec3::new(0.5, 0.0, 0.5)));
    assert_eq!(red(5.0).specular, 0.5, "other properties keep their definition");
    // The second shot does not animate it: the definition holds.
    assert_eq!(red(15.0).color, Vec3::new(1.0, 0.0, 0.0));
}

#[test]
fn fades_and_text_visibility() {
    let t = Timeline::parse(SMALL).unwrap();
    let fade = |time: f32| t.eval(time).scene.fade;
    assert_eq!(fade(0.0), 0.0);
    assert_eq!(fade(1.0), 0.5);
    assert_eq!(fade(5.0), 1.0);
    assert!((fade(9.5) - 0.5).abs() < 1e-6, "fade out over the last second: {}", fade(9.5));
    let texts = |time: f32| t.eval(time).texts;
    assert!(texts(0.5).is_empty(), "before the text appears");
    let mid = texts(3.0);
    assert_eq!((mid.len(), mid[0].text, mid[0].alpha), (1, "HELLO", 1.0));
    assert_eq!(texts(1.5)[0].alpha, 0.5, "fades in over 1 s");
    assert!(texts(5.0).is_empty(), "gone at its end time");
}

#[test]
fn shots_are_chosen_by_time_and_gaps_are_black() {
    let t = Timeline::parse(SMALL).unwrap();
    assert_eq!(t.eval(9.99).shot, Some(0));
    assert_eq!(t.eval(11.0).shot, None, "between shots");
    assert_eq!(t.eval(11.0).scene.fade, 0.0, "a gap is black");
    assert_eq!(t.eval(12.0).shot, Some(1));
    let m = t.eval(14.0);
    assert_eq!((m.shot_time, m.scene.objects.len()), (2.0, 1));
    assert_eq!(t.eval(20.0).shot, Some(1), "the end time shows the last shot");
    assert_eq!(t.eval(1e9).shot, Some(1));
}

/// Evaluation keeps no state: moments taken in any order, with music levels
/// in between, are the ones taken in order. A cache or a cursor kept from
/// call to call would break this.
#[test]
fn evaluation_out_of_order_equals_evaluation_in_order() {
    let t = Timeline::parse(SMALL).unwrap();
    let times: Vec<f32> = (0..=84).map(|i| i as f32 * 0.25).collect();
    let in_order: Vec<_> = times.iter().map(|&time| t.eval(time)).collect();
    // A fixed permutation: stride 37 through 85 moments.
    for k in 0..times.len() {
        let i = k * 37 % times.len();
        let _ = t.eval_synced(times[times.len() - 1 - i], 1.0);
        let m = t.eval(times[i]);
        assert_eq!(m.scene, in_order[i].scene, "t = {}", times[i]);
        assert_eq!(m.texts, in_order[i].texts, "t = {}", times[i]);
    }
}

#[test]
fn the_builtin_intro_parses_and_is_long_enough() {
    let src = include_str!("../../assets/intro.timeline");
    let t = Timeline::parse(src).unwrap_or_else(|e| panic!("intro.timeline:{}:{}: {}", e.line, e.column, e.message));
    assert!(t.duration() >= 60.0, "the intro lasts {} s", t.duration());
    assert!(t.shots.len() >= 4, "{} shots", t.shots.len());
}

/// Each broken file, the position and the reason its error must report.
#[test]
fn errors_name_line_column_and_reason() {
    let cases: &[(&str, u32, u32, &str, &str)] = &[
        ("shot \"a\" 0 1\n  sphere nope\n", 2, 10, "unknown material", "nope"),
        ("material m\nshot \"a\" 0 1\n  sphere m\n    radious 2\n", 4, 5, "unknown sphere property", "radious"),
        ("material m\nshot \"a\" 0 1\n  sphere m\n    radius two\n", 4, 12, "expected a number", "two"),
        ("material m\nshot \"a\" 0 1\n  sphere m\n    center 1 2\n", 4, 15, "expected a number", ""),
        ("shot \"a\" 0 1\n  camera\n    at 2 eye 0 0 0\n    at 1 eye 1 1 1\n", 4, 10, "earlier than the previous key", "eye"),
        ("shot \"a\" 0 1\n  camera\n    eye 0 0 0 ease bouncy\n", 3, 20, "unknown ease", "bouncy"),
        ("shot \"a\" 5 2\n", 1, 12, "must end after it starts", "2"),
        ("shot \"a\" 0 5\nshot \"b\" 4 8\n", 2, 10, "before the previous shot ends", "4"),
        ("shot \"a\" 0 1\n  camera\n  camera\n", 3, 3, "only one camera", "camera"),
        ("camera\n", 1, 1, "belongs inside a shot", "camera"),
        ("frobnicate 3\n", 1, 1, "unknown command", "frobnicate"),
        ("shot \"a\" 0 1\n  text \"unterminated 0 1\n", 2, 8, "unterminated string", "\"unterminated 0 1"),
        ("shot \"a\" 0 1\n  text hello 0 1\n", 2, 8, "expected the text in quotes", "hello"),
        ("material m\nmaterial m\n", 2, 10, "already defined", "m"),
        ("material m\n  at 1 color 1 0 0\nshot \"a\" 0 1\n", 2, 3, "material definitions are static", "at"),
        ("shot \"a\" 0 1\n  fade sideways 1\n", 2, 8, "expected `in` or `out`", "sideways"),
        ("shot \"a\" -1 1\n", 1, 10, "cannot be negative", "-1"),
        ("# nothing but a comment\n", 2, 1, "no shots", ""),
        ("shot \"a\" 0 1\n  camera\n    eye 0 0 0 extra\n", 3, 15, "unknown camera property", "extra"),
        ("shot \"a\" 0 1\n  fade in -1\n", 2, 11, "cannot be negative", "-1"),
        ("shot \"a\" 0 1\n  text \"x\" 0 2e6\n", 2, 14, "times are 0 to 1e6", "2e6"),
        ("shot \"a\" 0 8b\n", 1, 12, "need a `bpm` line", "8b"),
        ("shot \"a\" 0 4bar\n", 1, 12, "need a `bpm` line", "4bar"),
        ("shot \"a\" 0 1\nbpm 120\n", 2, 1, "before the first shot", "bpm"),
        ("bpm 0\nshot \"a\" 0 1\n", 1, 5, "the tempo is 1 to 1000", "0"),
        ("bpm 120 3.5\nshot \"a\" 0 1\n", 1, 9, "whole number of beats per bar", "3.5"),
        ("shot \"a\" 0 4 bars\n", 1, 14, "unexpected extra word", "bars"),
        ("shot \"a\" 0 1\n  camera\n    at 2x fov 50\n", 3, 8, "expected a time", "2x"),
        // Columns count characters, not bytes.
        ("shot \"é\" 0 1\n  camera\n    fov x\n", 3, 9, "expected a number", "x"),
    ];
    assert_located_errors(cases);
}

#[test]
fn limits_are_errors_not_crashes() {
    // More spheres than a shot holds.
    let mut src = String::from("material m\nshot \"a\" 0 1\n");
    for _ in 0..17 {
        src += "  sphere m\n";
    }
    let e = Timeline::parse(&src).unwrap_err();
    assert!(e.message.contains("too many objects"), "{}", e.message);
    assert_eq!(e.line, 19);
    // More keyframes than the timeline holds.
    let mut src = String::from("shot \"a\" 0 1\n  camera\n");
    for i in 0..3000 {
        src += &format!("    at {i} fov 50\n");
    }
    assert!(Timeline::parse(&src).unwrap_err().message.contains("too many keyframes"));
}

/// The example of issue 15 and its kin: values the renderer cannot use are
/// errors where they are written, not infinities or NaNs at some moment.
#[test]
fn values_out_of_range_are_errors_at_their_place() {
    let cases: &[(&str, u32, u32, &str, &str)] = &[
        ("shot \"a\" 0 10\n  camera\n    fov 3e38\n    at 2 fov -3e38\n", 3, 9, "field of view is 1 to 179", "3e38"),
        ("shot \"a\" 0 10\n  camera\n    fov 50\n    at 2 fov -3e38\n", 4, 14, "field of view is 1 to 179", "-3e38"),
        ("shot \"a\" 0 1\n  camera\n    fov 180\n", 3, 9, "field of view", "180"),
        ("shot \"a\" 0 1\n  camera\n    fov 0\n", 3, 9, "field of view", "0"),
        ("shot \"a\" 0 1\n  camera\n    eye 0 3e38 0\n", 3, 11, "coordinates are -1e7 to 1e7", "3e38"),
        ("shot \"a\" 0 1\n  camera\n    target -2e7 0 0\n", 3, 12, "coordinates", "-2e7"),
        ("shot \"a\" 0 1\n  camera\n    sky 0 0 0\n", 3, 5, "at least 0.01 long", "sky"),
        ("shot \"a\" 0 1\n  camera\n    sky 0 1e30 0\n", 3, 11, "direction components", "1e30"),
        ("shot \"a\" 0 1\n  light\n    position 1e30 0 0\n", 3, 14, "coordinates", "1e30"),
        ("shot \"a\" 0 1\n  light\n    color 1 -1 1\n", 3, 13, "colours are 0 to 1000", "-1"),
        ("shot \"a\" 0 1\n  light\n    color 1 1 3e38\n", 3, 15, "colours", "3e38"),
        ("shot \"a\" 0 1\n  light\n    radius -1\n", 3, 12, "radius is 0 to 1e7", "-1"),
        ("shot \"a\" 0 1\n  light\n    pulse 1000\n", 3, 11, "pulse is 0 to 100", "1000"),
        ("material m\nshot \"a\" 0 1\n  sphere m\n    radius 0\n", 4, 12, "lengths are 0.001 to 1e7", "0"),
        ("material m\nshot \"a\" 0 1\n  sphere m\n    radius -3e38\n", 4, 12, "lengths", "-3e38"),
        ("material m\nshot \"a\" 0 1\n  sphere m\n    center 0 0 -1e38\n", 4, 16, "coordinates", "-1e38"),
        ("material m\nshot \"a\" 0 1\n  plane m\n    size 0 5\n", 4, 10, "lengths", "0"),
        ("material m\nshot \"a\" 0 1\n  plane m\n    normal 0 0 0\n", 4, 5, "at least 0.01 long", "normal"),
        ("material m\n  ior 0\nshot \"a\" 0 1\n", 2, 7, "index of refraction", "0"),
        ("material m\n  shininess -5\nshot \"a\" 0 1\n", 2, 13, "Phong exponent", "-5"),
        ("material m\n  reflect 1.5\nshot \"a\" 0 1\n", 2, 11, "fractions are 0 to 1", "1.5"),
        ("material m\n  checker -1\nshot \"a\" 0 1\n", 2, 11, "checker cell", "-1"),
        ("material m\nshot \"a\" 0 1\n  material m\n    at 1 color 1e30 0 0\n", 4, 16, "colours", "1e30"),
        ("shot \"a\" 0 1\n  background 0 0 -1\n", 2, 18, "colours", "-1"),
        ("shot \"a\" 0 1\n  text \"x\" 0 1\n    size 0\n", 3, 10, "text sizes", "0"),
        ("shot \"a\" 0 1\n  text \"x\" 0 1\n    position 1e30 0\n", 3, 14, "text positions", "1e30"),
        ("shot \"a\" 0 3e38\n", 1, 12, "times are 0 to 1e6", "3e38"),
        // The path between keys: a normal turned through zero, a radius whose
        // spline dips below zero.
        ("material m\nshot \"a\" 0 9\n  plane m\n    normal 0 1 0\n    at 2 normal 0 -1 0\n", 5, 10, "too close to zero", "normal"),
        ("shot \"a\" 0 9\n  camera\n    sky 1 1 0\n    at 2 sky -1 -1 0 ease inout\n", 4, 10, "too close to zero", "sky"),
        (
            "material m\nshot \"a\" 0 9\n  sphere m\n    radius 1\n    at 1 radius 0.01 ease spline\n    at 2 radius 0.01 ease spline\n",
            6,
            10,
            "spline overshoots",
            "radius",
        ),
    ];
    assert_located_errors(cases);
}

/// Keys at the ends of every property's range, joined by every ease, give
/// finite values inside the range at every moment tried. (Two keys a track:
/// a spline through a third key at the end of a range would overshoot it,
/// which is an error of its own.)
#[test]
fn keys_at_the_ends_of_their_ranges_interpolate_inside_them() {
    let eases = ["linear", "in", "out", "inout", "hold", "spline"];
    for ease in eases {
        let src = format!(
            "material m\nshot \"a\" 0 10\n  camera\n    eye 1e7 -1e7 1e7  target -1e7 1e7 -1e7  fov 1  sky 1000 1000 -1000\n\
             \x20   at 3 eye -1e7 1e7 -1e7  target 1e7 -1e7 1e7  fov 179  sky 1000 1000 1000 ease {ease}\n\
             \x20 sphere m\n    center 1e7 1e7 1e7  radius 1e7\n    at 1 center -1e7 -1e7 -1e7 radius 0.001 ease {ease}\n\
             \x20 plane m\n    size 1e7 0.001  normal 0.01 0 0\n    at 4 size 0.001 1e7  normal 0.01 0.01 0 ease {ease}\n\
             \x20 light\n    color 1000 0 1000  pulse 100\n    at 4 color 0 1000 0  pulse 0 ease {ease}\n"
        );
        let t = Timeline::parse(&src).unwrap_or_else(|e| panic!("{ease}: {}:{}: {} `{}`", e.line, e.column, e.message, e.found(&src)));
        for i in 0..=2000 {
            let time = i as f32 * 0.005;
            for level in [0.0, 1.0] {
                let s = t.eval_synced(time, level).scene;
                let c = s.camera;
                assert!(c.eye.abs().max_element() <= 1e7 && c.target.abs().max_element() <= 1e7, "{ease} at {time}: {c:?}");
                assert!((1.0..=179.0).contains(&c.fov) && c.sky.length() >= 0.01 && c.sky.is_finite(), "{ease} at {time}: {c:?}");
                match s.objects[0].shape {
                    Shape::Sphere { center, radius } => {
                        assert!(center.abs().max_element() <= 1e7 && (1e-3..=1e7).contains(&radius), "{ease} at {time}: {center} {radius}")
                    }
                    _ => unreachable!(),
                }
                match s.objects[1].shape {
                    Shape::Plane { size, normal, .. } => {
                        assert!(size.min_element() >= 1e-3 && size.max_element() <= 1e7 && normal.length() >= 0.01, "{ease} at {time}: {size} {normal}")
                    }
                    _ => unreachable!(),
                }
                let l = s.lights[0].color;
                assert!(l.is_finite() && l.min_element() >= 0.0 && l.max_element() <= 1000.0 * 101.0, "{ease} at {time}: {l}");
            }
        }
    }
}

#[test]
fn times_in_beats_and_bars_follow_the_tempo() {
    let src = "bpm 120\nshot \"a\" 0 4bar\n  camera\n    fov 10\n    at 2b fov 20\n    at 1bar fov 30\nshot \"b\" 4bar 6bar\n  fade in 1b\n";
    let t = Timeline::parse(src).unwrap();
    let tempo = t.tempo.unwrap();
    assert_eq!((tempo.bpm, tempo.beats_per_bar), (120.0, 4.0));
    assert_eq!((t.shots[0].end, t.shots[1].start, t.shots[1].end, t.shots[1].fade_in), (8.0, 8.0, 12.0, 0.5));
    let fov = |time: f32| t.eval(time).scene.camera.fov;
    assert_eq!((fov(0.5), fov(1.0), fov(1.5), fov(2.0)), (15.0, 20.0, 25.0, 30.0));
    // Three beats to the bar, 90 beats a minute: a bar is 2 s.
    let t = Timeline::parse("bpm 90 3\nshot \"a\" 1.5bar 3bar\n").unwrap();
    assert_eq!((t.shots[0].start, t.shots[0].end), (3.0, 6.0));
    // Seconds may say so.
    let t = Timeline::parse("shot \"a\" 0.5s 2s\n").unwrap();
    assert_eq!((t.shots[0].start, t.shots[0].end), (0.5, 2.0));
}

#[test]
fn a_pulsing_light_follows_the_music_level() {
    let src = "shot \"a\" 0 10\n  light\n    color 0.5 0.25 1  pulse 2\n  light\n    color 0.5 0.5 0.5\n";
    let t = Timeline::parse(src).unwrap();
    let colors = |level: f32| {
        let s = t.eval_synced(1.0, level).scene;
        (s.lights[0].color, s.lights[1].color)
    };
    assert_eq!(colors(0.0), (Vec3::new(0.5, 0.25, 1.0), Vec3::splat(0.5)), "silence: the keyed colour");
    assert_eq!(colors(0.25), (Vec3::new(0.75, 0.375, 1.5), Vec3::splat(0.5)), "1 + 2 × 0.25; the other light does not pulse");
    assert_eq!(colors(1.0).0, Vec3::new(1.5, 0.75, 3.0));
    assert_eq!(t.eval(1.0).scene, t.eval_synced(1.0, 0.0).scene, "eval is the level-0 evaluation");
    assert_eq!(colors(7.0), colors(1.0), "levels above 1 count as 1");
    assert_eq!(colors(f32::NAN), colors(0.0), "NaN counts as silence");
    assert_eq!(colors(-1.0), colors(0.0));
}

#[test]
fn invalid_utf8_and_oversized_sources_are_located_errors() {
    // A Latin-1 é inside a text on line 3.
    let src = b"shot \"a\" 0 1\n  camera\n  text \"caf\xe9\" 0 1\n";
    let e = Timeline::parse_bytes(src).unwrap_err();
    assert_eq!((e.line, e.column), (3, 12), "{}", e.message);
    assert!(e.message.contains("invalid UTF-8"), "{}", e.message);
    // Columns count characters before it.
    let e = Timeline::parse_bytes(&["# ééé".as_bytes(), b"\xff\n"].concat()).unwrap_err();
    assert_eq!((e.line, e.column), (1, 6));
    // One byte over the limit, all spaces.
    let big = vec![b' '; raytro_engine::timeline::MAX_SOURCE_BYTES + 1];
    let e = Timeline::parse_bytes(&big).unwrap_err();
    assert!(e.message.contains("longer than 1 MiB"), "{}", e.message);
    assert_eq!((e.line, e.column), (1, raytro_engine::timeline::MAX_SOURCE_BYTES as u32 + 1));
    assert!(Timeline::parse_bytes(include_bytes!("../../assets/intro.timeline")).is_ok());
}

/// Each `(source, line, column, reason, found)` fails to parse at that line
/// and column, with a message containing `reason`, quoting `found`.
fn assert_located_errors(cases: &[(&str, u32, u32, &str, &str)]) {
    for &(src, line, column, reason, found) in cases {
        let e = match Timeline::parse(src) {
            Ok(_) => panic!("parsed, but should fail with `{reason}`:\n{src}"),
            Err(e) => e,
        };
        let got = format!("{}:{}: {} `{}`", e.line, e.column, e.message, e.found(src));
        assert!(
            e.line == line && e.column == column && e.message.contains(reason) && e.found(src) == found,
            "expected {line}:{column}: {reason} `{found}`, got {got}\n--- source ---\n{src}"
        );
    }
}
