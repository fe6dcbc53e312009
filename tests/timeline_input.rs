//! Hostile timeline files: invalid UTF-8 and oversized files on load and on
//! live reload, and fuzzing. Generated timelines (extreme finite values, keys at odd
//! times, shots of zero or huge length, thousands of objects, unicode texts)
//! and byte mutations of `assets/intro.timeline`. Every outcome is either one
//! error with its file, line and column, or a scene that is finite at every
//! moment tried, whose JSON holds no `null` but the documented `shot` between
//! shots. Seeded and bounded: the same cases on every run, in a few seconds.
//! The inputs that failed once are replayed from `tests/timeline-corpus/`.

// Each fuzz test uses a different part of the helpers.
#[allow(dead_code)]
#[path = "support/fuzz.rs"]
mod fuzz;

use fuzz::{config, failure, located, mutate, mutation, temp};
use proptest::prelude::*;
use raytro::intro::{load, Watched};
use raytro::headless::scene_json::scene_at;
use raytro_engine::scene::{Scene, Shape, Texture};
use raytro_engine::timeline::{Moment, Timeline};
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, SystemTime};

fn finite(s: &Scene) -> Result<(), String> {
    let v = |name: &str, v: raytro_engine::glam::Vec3| if v.is_finite() { Ok(()) } else { Err(format!("{name} = {v}")) };
    let f = |name: &str, x: f32| if x.is_finite() { Ok(()) } else { Err(format!("{name} = {x}")) };
    let c = &s.camera;
    v("eye", c.eye)?;
    v("target", c.target)?;
    v("sky", c.sky)?;
    f("fov", c.fov)?;
    if !(c.fov > 0.0 && c.fov < 180.0) {
        return Err(format!("fov = {}", c.fov));
    }
    if c.sky.length_squared() == 0.0 || !c.sky.length_squared().is_normal() {
        return Err(format!("sky = {}", c.sky));
    }
    v("background", s.background)?;
    v("zenith", s.zenith)?;
    v("ambient", s.ambient)?;
    f("fade", s.fade)?;
    for o in s.objects.iter() {
        match o.shape {
            Shape::Sphere { center, radius } => {
                v("sphere center", center)?;
                if !(radius.is_finite() && radius > 0.0) {
                    return Err(format!("sphere radius = {radius}"));
                }
            }
            Shape::Plane { center, normal, size } => {
                v("plane center", center)?;
                v("plane normal", normal)?;
                if !normal.length_squared().is_normal() {
                    return Err(format!("plane normal = {normal}"));
                }
                if !(size.is_finite() && size.min_element() > 0.0) {
                    return Err(format!("plane size = {size}"));
                }
            }
        }
    }
    for l in s.lights.iter() {
        v("light position", l.position)?;
        v("light color", l.color)?;
        f("light radius", l.radius)?;
    }
    for m in s.materials.iter() {
        v("material color", m.color)?;
        v("material color2", m.color2)?;
        for x in [m.ambient, m.diffuse, m.specular, m.shininess, m.reflection, m.refraction, m.ior] {
            f("material", x)?;
        }
        if let Texture::Checker { scale } = m.texture {
            f("checker", scale)?;
        }
    }
    Ok(())
}

fn finite_moment(m: &Moment) -> Result<(), String> {
    finite(&m.scene)?;
    for t in m.texts.iter() {
        if !(t.position.is_finite() && t.size.is_finite() && t.color.is_finite() && t.alpha.is_finite()) {
            return Err(format!("text `{}`: {t:?}", t.text));
        }
    }
    Ok(())
}

/// A `null` anywhere but the documented `shot` between shots.
fn find_null(v: &Value, path: &str) -> Option<String> {
    match v {
        Value::Null => Some(path.to_string()),
        Value::Array(a) => a.iter().enumerate().find_map(|(i, x)| find_null(x, &format!("{path}[{i}]"))),
        Value::Object(o) => o.iter().filter(|(k, x)| !(k.as_str() == "shot" && x.is_null())).find_map(|(k, x)| find_null(x, &format!("{path}.{k}"))),
        _ => None,
    }
}

/// The moments worth trying: every shot's ends, every key's time and its
/// neighbours, halfway between keys, and times before, between and after.
fn probe_times(t: &Timeline) -> Vec<f32> {
    let mut times = vec![0.0, 1e-3, 0.5, 1.0, t.duration(), t.duration() * 0.5, t.duration() + 1.0, 1e9];
    for s in t.shots.iter() {
        times.extend([s.start, s.end, s.start.next_up(), s.end.next_down(), (s.start + s.end) * 0.5]);
        for e in &t.entities[s.first_entity as usize..][..s.entities as usize] {
            for tr in &t.tracks[e.first_track as usize..][..e.tracks as usize] {
                let keys = &t.keys[tr.first_key as usize..][..tr.keys as usize];
                for (i, k) in keys.iter().enumerate() {
                    times.extend([s.start + k.t, (s.start + k.t).next_down(), (s.start + k.t).next_up()]);
                    if let Some(n) = keys.get(i + 1) {
                        for f in [0.25, 0.5, 0.75, 0.999] {
                            times.push(s.start + k.t + (n.t - k.t) * f);
                        }
                    }
                }
            }
        }
    }
    times.retain(|t| t.is_finite() && *t >= 0.0);
    times.truncate(400);
    times
}

/// Parses `src` from a file; the outcome must be one located error or a
/// finite scene at every probe time.
fn check_file(name: &str, src: &[u8], level: f32) -> Result<(), String> {
    let path = temp(name);
    std::fs::write(&path, src).unwrap();
    let result = load(&path);
    std::fs::remove_file(&path).ok();
    check_outcome(&path, result, level)
}

/// The built-in song, parsed once: the JSON's lights follow its pulse.
fn song() -> &'static raytro_synth::Song {
    static SONG: std::sync::OnceLock<std::sync::Arc<raytro_synth::Song>> = std::sync::OnceLock::new();
    SONG.get_or_init(raytro::audio::builtin)
}

/// The outcome of loading `path`, the scenes evaluated with the music at `level`.
fn check_outcome(path: &Path, result: Result<Timeline, String>, level: f32) -> Result<(), String> {
    let timeline = match result {
        Err(e) => return located(path, &e),
        Ok(t) => t,
    };
    for (i, t) in probe_times(&timeline).into_iter().enumerate() {
        let m = timeline.eval_synced(t, level);
        finite_moment(&m).map_err(|e| format!("t = {t}: {e}"))?;
        finite_moment(&timeline.eval(t)).map_err(|e| format!("t = {t}, no music: {e}"))?;
        // The JSON of a few of them.
        if i % 8 == 0
            && let Some(at) = find_null(&scene_at(&timeline, song(), t), "")
        {
            return Err(format!("t = {t}: null at {at}"));
        }
    }
    Ok(())
}

// Structural generation.

/// Numbers as a hostile user writes them: mostly plain, often extreme,
/// tiny, negative, at the edges of f32, in every notation.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => prop::sample::select(vec!["0", "0.5", "1", "2", "0.1", "10", "45", "0.01", "1000", "1e7", "0.001", "-0.5", "3"]).prop_map(String::from),
        2 => prop::sample::select(vec![
            "-0", "-1", "179.9", "180", "360", "1e-30", "-1e-30", "1e-45", "1e-3", "1e3", "-1e7", "1.0000001e7", "1e30", "-1e30",
            "3e38", "-3e38", "3.4028235e38", "-3.4028235e38", "1.17549435e-38", "16777217", "100", "100.00001",
        ])
        .prop_map(String::from),
        2 => (-20.0f32..20.0).prop_map(|x| format!("{x}")),
        1 => any::<f32>().prop_filter("finite", |x| x.is_finite()).prop_map(|x| format!("{x:e}")),
    ]
}

/// Times: odd ones, in seconds and in beats or bars (an error without a tempo).
fn time() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => prop::sample::select(vec!["0", "0", "1", "2", "5", "1e-30", "1e-7", "0.1", "1000000", "1e30", "3e38", "16b", "4bar", "0.5b", "2s", "1e6b"])
            .prop_map(String::from),
        4 => (0.0f32..20.0).prop_map(|x| format!("{x}")),
        1 => number(),
    ]
}

fn ease() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec!["", "", " ease linear", " ease in", " ease out", " ease inout", " ease hold", " ease spline", " ease spline"])
}

/// Texts, unicode included.
fn text() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec!["HELLO", "", "é", "日本語", "🦀🦀", "a\u{301}", "\u{200b}", "\u{feff}x", "ÅÄÖ"]).prop_map(String::from),
        "[^\"\n]{0,40}",
    ]
}

/// Block headers and their properties: name, arity and the range a tame
/// timeline keeps to (`docs/timeline.md`).
type Prop = (&'static str, usize, f32, f32);
const PROPS: &[(&str, &[Prop])] = &[
    ("camera", &[("eye", 3, -1e7, 1e7), ("target", 3, -1e7, 1e7), ("sky", 3, -1e3, 1e3), ("fov", 1, 1.0, 179.0)]),
    ("sphere m0", &[("center", 3, -1e7, 1e7), ("radius", 1, 1e-3, 1e7)]),
    ("plane m1", &[("center", 3, -1e7, 1e7), ("normal", 3, -1e3, 1e3), ("size", 2, 1e-3, 1e7)]),
    ("light", &[("position", 3, -1e7, 1e7), ("color", 3, 0.0, 1e3), ("radius", 1, 0.0, 1e7), ("pulse", 1, 0.0, 100.0)]),
    (
        "material m0",
        &[
            ("color", 3, 0.0, 1e3),
            ("color2", 3, 0.0, 1e3),
            ("checker", 1, 0.0, 1e6),
            ("ambient", 1, 0.0, 1e3),
            ("diffuse", 1, 0.0, 1e3),
            ("specular", 1, 0.0, 1e3),
            ("shininess", 1, 1.0, 1e4),
            ("reflect", 1, 0.0, 1.0),
            ("refract", 1, 0.0, 1.0),
            ("ior", 1, 0.05, 100.0),
        ],
    ),
    ("text \"日本語 HELLO 🦀\" 0 1e6", &[("position", 2, -10.0, 10.0), ("size", 1, 1e-3, 10.0), ("color", 3, 0.0, 1e3), ("fade", 1, 0.0, 1e6)]),
];

/// A number in `lo..=hi` that stresses it: the ends, next to them, the
/// middle, anywhere, and anywhere on a log scale.
fn in_range(lo: f32, hi: f32) -> BoxedStrategy<String> {
    let span = (hi - lo).max(f32::MIN_POSITIVE);
    prop_oneof![
        3 => prop::sample::select(vec![lo, hi, lo + span * 1e-7, hi - span * 1e-7, (lo + hi) * 0.5, lo.max(0.0).min(hi)]),
        2 => lo..=hi,
        1 => (-30.0f32..0.0).prop_map(move |e| (lo + span * 10f32.powf(e)).min(hi)),
    ]
    .prop_map(|x| format!("{x}"))
    .boxed()
}

/// A property line of block `b`: `[at TIME] NAME VALUES [ease E]`; wild
/// values anywhere, tame ones in the property's range.
fn property_line(b: usize, wild: bool) -> impl Strategy<Value = (Prop, Vec<String>, &'static str)> {
    prop::sample::select(PROPS[b].1.to_vec()).prop_flat_map(move |p| {
        let value = if wild { number().boxed() } else { in_range(p.2, p.3) };
        (Just(p), prop::collection::vec(value, 3), ease())
    })
}

/// A block: its header and property lines, keyed at times that grow by `dt`
/// (in beats when `beats`), or at wild times.
fn block(wild: bool) -> impl Strategy<Value = String> {
    let lines = (0..PROPS.len()).prop_flat_map(move |b| {
        let keyed = prop::sample::select(vec![0.0f32, 0.0, 1e-7, 0.25, 2.0, 1e5]);
        (Just(b), prop::collection::vec((property_line(b, wild), prop::option::of(time())), 0..6), keyed, any::<bool>())
    });
    prop_oneof![
        6 => lines.prop_map(move |(b, lines, dt, beats)| {
            let mut out = format!("  {}\n", PROPS[b].0);
            for (k, (((name, arity, ..), values, ease), wild_time)) in lines.into_iter().enumerate() {
                let at = match (wild, wild_time) {
                    (true, Some(t)) => format!("at {t} "),
                    (true, None) => String::new(),
                    (false, _) if k == 0 => String::new(),
                    (false, _) => format!("at {}{} ", k as f32 * dt, if beats { "b" } else { "" }),
                };
                let ease = if at.is_empty() { "" } else { ease };
                out += &format!("    {at}{name} {}{ease}\n", values[..arity].join(" "));
            }
            out
        }),
        1 => (text(), time(), time()).prop_map(|(s, from, to)| format!("  text \"{s}\" {from} {to}\n")),
        1 => (number(), number(), number()).prop_map(|(r, g, b)| format!("  background {r} {g} {b}  zenith {g} {b} {r}\n  ambient {b} {r} {g}\n")),
        1 => (time(), time()).prop_map(|(a, b)| format!("  fade in {a}\n  fade out {b}\n")),
    ]
}

/// A shot's start and end (wild, or after the previous one with a length
/// from a microsecond to days) and its blocks.
fn shot(wild: bool) -> impl Strategy<Value = (Option<(String, String)>, f32, Vec<String>)> {
    let times = if wild { prop::option::of((time(), time())).boxed() } else { Just(None).boxed() };
    (times, prop::sample::select(vec![1e-6f32, 0.5, 5.0, 20.0, 1e5]), prop::collection::vec(block(wild), 0..8))
}

/// A whole timeline: wild (anything goes, most are errors) or tame (values
/// at the ends of their ranges, times in order, most parse).
fn timeline_text() -> impl Strategy<Value = String> {
    any::<bool>().prop_flat_map(|wild| {
        let bpm = if wild {
            prop::option::of(prop_oneof![4 => prop::sample::select(vec!["120", "90 3", "174", "60 7"]).prop_map(String::from), 1 => number()]).boxed()
        } else {
            Just(Some("120".to_string())).boxed()
        };
        (bpm, prop::collection::vec(shot(wild), 1..4)).prop_map(|(bpm, shots)| {
            let mut src = String::new();
            if let Some(bpm) = bpm {
                src += &format!("bpm {bpm}\n");
            }
            src += "material m0\n  color 1 0 0\nmaterial m1\n  checker 1\n";
            let mut end = 0.0f32;
            for (i, (times, length, blocks)) in shots.into_iter().enumerate() {
                let (start, stop) = times.unwrap_or_else(|| (format!("{end}"), format!("{}", end + length)));
                end += length;
                src += &format!("shot \"s{i}\" {start} {stop}\n");
                src += &blocks.concat();
            }
            src
        })
    })
}

/// Generated timelines; at least a tenth of them parse, so the evaluation
/// is fuzzed as well as the parser.
#[test]
fn generated_timelines_give_finite_scenes_or_located_errors() {
    let parsed = std::sync::atomic::AtomicU32::new(0);
    let mut runner = proptest::test_runner::TestRunner::new(config(0x7469_6d65_6c69_6e65));
    let levels = prop_oneof![Just(0.0f32), Just(1.0), 0.0f32..1.0];
    let result = runner.run(&(timeline_text(), levels), |(src, level)| {
        if Timeline::parse(&src).is_ok() {
            parsed.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        match check_file("generated.timeline", src.as_bytes(), level) {
            Err(e) => failure("generated", "timeline", src.as_bytes(), format!("{e}\n--- source ---\n{src}")),
            Ok(()) => Ok(()),
        }
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let (parsed, cases) = (parsed.into_inner(), runner.config().cases);
    eprintln!("{parsed} of {cases} generated timelines parse");
    assert!(parsed * 10 >= cases, "only {parsed} of {cases} generated timelines parse");
}

const WORDS: &[&[u8]] = &[b" 3e38", b" -3e38", b" 0", b" -1", b" 1e-45", b"\xe9", b"\xff", b"\xc3", b"\"", b"#", b"\n", b" at 1e30", b" ease spline", b"\t", b"\0"];

proptest! {
    #![proptest_config(config(0x6d75_7461_7465))]

    #[test]
    fn mutated_intros_give_finite_scenes_or_located_errors(ops in mutation()) {
        let src = mutate(raytro::intro::BUILTIN.as_bytes(), &ops, WORDS);
        if let Err(e) = check_file("mutated.timeline", &src, 0.75) {
            failure("mutated", "timeline", &src, format!("{e}\nmutations: {ops:?}"))?;
        }
    }
}

#[test]
fn thousands_of_objects_are_one_located_error() {
    let mut src = String::from("material m\nshot \"a\" 0 10\n");
    for i in 0..5000 {
        src += &format!("  sphere m\n    center {i} 0 0 radius 0.5\n");
    }
    let path = temp("many.timeline");
    std::fs::write(&path, &src).unwrap();
    let e = load(&path).expect_err("5000 spheres do not fit in a shot");
    located(&path, &e).unwrap();
    assert!(e.contains(":35:3: too many objects"), "{e}");
}

/// Every file of the corpus: inputs that once gave a non-finite scene, an
/// unlocated error or a panic.
#[test]
fn the_corpus_replays() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/timeline-corpus");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let src = std::fs::read(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        check_file(&name, &src, 1.0).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        n += 1;
    }
    assert!(n >= 10, "the corpus has {n} files");
}

/// Writes `src` to `path` with a modification time `age` seconds ago, so a
/// watcher sees every write as a change.
fn write_aged(path: &Path, src: &[u8], age: u64) {
    std::fs::write(path, src).unwrap();
    let f = std::fs::File::options().write(true).open(path).unwrap();
    f.set_modified(SystemTime::now() - Duration::from_secs(age)).unwrap();
}

/// A Latin-1 `é` (one byte, 0xe9) in a text on line 3, column 12.
const LATIN1: &[u8] = b"shot \"a\" 0 5\n  camera\n  text \"caf\xe9\" 0 1\n";

#[test]
fn invalid_utf8_is_located_on_load_and_on_live_reload() {
    let path = temp("latin1.timeline");
    write_aged(&path, LATIN1, 100);
    let want = format!("{}:3:12: invalid UTF-8", path.display());
    let e = load(&path).expect_err("not UTF-8");
    assert!(e.starts_with(&want), "{e}");
    // Live: a good file, then the broken edit.
    write_aged(&path, b"shot \"a\" 0 5\n", 50);
    let mut watched = Watched::new(path.clone()).unwrap();
    write_aged(&path, LATIN1, 10);
    let e = watched.poll().expect("the file changed").expect_err("the edit is broken");
    assert!(e.starts_with(&want), "{e}");
    assert_eq!(watched.timeline.shots.len(), 1, "the last good timeline plays on");
}

#[test]
fn an_oversized_timeline_is_one_located_error() {
    let path = temp("big.timeline");
    let mut src = b"shot \"a\" 0 1\n".to_vec();
    src.resize(raytro_engine::timeline::MAX_SOURCE_BYTES + 1, b' ');
    std::fs::write(&path, &src).unwrap();
    let e = load(&path).expect_err("over the limit");
    // The first byte past the limit: line 2, after the 13 bytes of line 1.
    let column = raytro_engine::timeline::MAX_SOURCE_BYTES - 13 + 1;
    assert_eq!(e, format!("{}:2:{column}: the timeline is longer than 1 MiB (1048576 bytes)", path.display()));
    // At the limit it parses.
    src.truncate(raytro_engine::timeline::MAX_SOURCE_BYTES);
    std::fs::write(&path, &src).unwrap();
    assert!(load(&path).is_ok());
}

/// `--timeline /dev/zero` reads one byte past the limit and stops: exit
/// status 2, one line.
#[test]
fn dev_zero_is_refused_at_once() {
    let out = Command::new(env!("CARGO_BIN_EXE_raytro")).args(["scene", "--timeline", "/dev/zero", "--time", "0"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end(), "raytro: /dev/zero:1:1048577: the timeline is longer than 1 MiB (1048576 bytes)");
}

/// The example of issue 15: `scene` printed `"fov": null` and exited 0.
#[test]
fn a_huge_fov_is_refused_where_it_is_written() {
    let path = temp("fov.timeline");
    std::fs::write(&path, "shot \"a\" 0 10\n  camera\n    fov 3e38\n    at 2 fov -3e38\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_raytro")).args(["scene", "--time", "1", "--timeline"]).arg(&path).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("{}:3:9: out of range: the field of view is 1 to 179 degrees `3e38`", path.display())), "{err}");
    assert!(out.stdout.is_empty(), "no scene printed");
}
