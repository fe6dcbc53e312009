//! The built-in song, and the song parser's errors.

use raytro_synth::{RATE, Song, Synth, fingerprint};

const INTRO: &str = include_str!("../../assets/intro.song");

fn parse(src: &str) -> Song {
    Song::parse(src)
        .unwrap_or_else(|e| panic!("{}:{}: {} `{}`", e.line, e.column, e.message, e.found(src)))
}

/// The whole song rendered in calls of `chunk` frames.
fn render(song: &Song, chunk: usize) -> Vec<[f32; 2]> {
    let mut slot = Box::new(std::mem::MaybeUninit::uninit());
    let synth = Synth::init(&mut slot, song);
    let mut out = vec![[0.0f32; 2]; song.frames()];
    for c in out.chunks_mut(chunk) {
        synth.render(c);
    }
    out
}

fn bits(x: &[[f32; 2]]) -> Vec<u32> {
    x.iter().flatten().map(|v| v.to_bits()).collect()
}

#[test]
fn the_intro_song_parses_and_lasts_at_least_90_seconds() {
    let song = parse(INTRO);
    assert!(song.duration() >= 90.0, "{} s", song.duration());
    assert_eq!(song.duration(), 96.0);
    assert_eq!(song.frames(), 99 * RATE as usize);
    assert_eq!(song.bpm(), 120.0);
}

#[test]
fn the_intro_song_is_the_same_however_it_is_chunked() {
    let song = parse(INTRO);
    let whole = bits(&render(&song, usize::MAX));
    assert_eq!(
        whole,
        bits(&render(&song, usize::MAX)),
        "two renders differ"
    );
    for chunk in [1, 7, 256, 1000, 48_000] {
        assert!(
            whole == bits(&render(&song, chunk)),
            "chunks of {chunk} frames differ from one call"
        );
    }
    // `fingerprint` hashes the same 16-bit output.
    let mut slot = Box::new(std::mem::MaybeUninit::uninit());
    let a = fingerprint(Synth::init(&mut slot, &song), song.frames());
    let mut slot = Box::new(std::mem::MaybeUninit::uninit());
    let b = fingerprint(Synth::init(&mut slot, &song), song.frames());
    assert_eq!(a, b);
}

fn rms(x: &[[f32; 2]]) -> f64 {
    (x.iter()
        .flatten()
        .map(|&v| v as f64 * v as f64)
        .sum::<f64>()
        / (2 * x.len()) as f64)
        .sqrt()
}

#[test]
fn the_intro_song_is_neither_silent_nor_clipped() {
    let song = parse(INTRO);
    let x = render(&song, 4096);
    let whole = rms(&x);
    assert!((0.1..0.3).contains(&whole), "RMS {whole}");
    // Every 8-bar section (16 s) is heard, none is at the limiter all along.
    for (i, section) in x[..96 * RATE as usize]
        .chunks(16 * RATE as usize)
        .enumerate()
    {
        let r = rms(section);
        assert!((0.03..0.3).contains(&r), "section {i}: RMS {r}");
    }
    let peak = x.iter().flatten().fold(0.0f32, |m, v| m.max(v.abs()));
    assert!(peak < 0.95, "peak {peak}");
    // The limiter's curve (above 0.6) shapes under 0.5% of the samples.
    let limited = x.iter().flatten().filter(|v| v.abs() > 0.6).count();
    assert!(
        limited * 200 < 2 * x.len(),
        "{limited} samples above the knee"
    );
    // The tail fades out: the last 100 ms are near silence.
    let end = rms(&x[x.len() - RATE as usize / 10..]);
    assert!(end < 1e-3, "the tail ends at RMS {end}");
}

#[test]
fn the_pulse_follows_the_kick() {
    let song = parse(INTRO);
    // No kick in the intro; the kick's first hit is bar 12 (24 s).
    assert_eq!(song.pulse(10.0), 0.0);
    assert!(song.pulse(24.002) > 0.95);
    assert!(song.pulse(24.2) < song.pulse(24.05));
    // Each beat of bar 16 (32 s) starts a hit.
    for beat in 0..4 {
        let t = 32.0 + beat as f32 * 0.5;
        assert!(
            song.pulse(t + 0.002) > 0.9 && song.pulse(t + 0.45) < 0.2,
            "beat {beat}"
        );
    }
    assert_eq!(song.pulse(-1.0), 0.0);
    assert_eq!(song.pulse(1e9), 0.0);
}

#[test]
fn a_small_song_renders_within_full_scale() {
    let song = parse("patch p\n  wave saw\npattern a\n  C4 _ _ . E4 _ _ .\ntrack t p\n  0 a\n");
    assert_eq!(song.duration(), 1.0);
    let x = render(&song, 100);
    let peak = x.iter().flatten().fold(0.0f32, |m, v| m.max(v.abs()));
    assert!(peak > 0.1 && peak <= 1.0, "peak {peak}");
}

/// (source, line, column, part of the message, the offending word).
const ERRORS: &[(&str, u32, u32, &str, &str)] = &[
    ("tempo 120\n", 1, 1, "unknown setting", "tempo"),
    ("bpm\n", 1, 4, "missing a value", ""),
    ("bpm fast\n", 1, 5, "expected a number", "fast"),
    ("bpm 1e40\n", 1, 5, "expected a number", "1e40"),
    ("bpm 10\n", 1, 5, "the tempo must be 20 to 400 bpm", "10"),
    ("bpm 120 130\n", 1, 9, "unexpected extra word", "130"),
    ("delay 3 0.5\n", 1, 12, "missing a value", ""),
    ("pulse\n", 1, 6, "missing a track name", ""),
    (
        "pulse drums\npatch p\npattern a\n  x\ntrack t p\n  0 a\n",
        1,
        7,
        "unknown track",
        "drums",
    ),
    ("patch\n", 1, 6, "missing a name", ""),
    ("patch 9lives\n", 1, 7, "a name is letters", "9lives"),
    (
        "patch p\npatch p\n",
        2,
        7,
        "a patch of this name is already defined",
        "p",
    ),
    (
        "patch p\n  radius 1\n",
        2,
        3,
        "unknown patch property",
        "radius",
    ),
    (
        "patch p\n  bpm 120\n",
        2,
        3,
        "song settings come before",
        "bpm",
    ),
    ("patch p\n  wave piano\n", 2, 8, "unknown wave", "piano"),
    ("patch p\n  wave\n", 2, 7, "missing a value", ""),
    ("patch p\n  wave2 saw 7\n", 2, 14, "missing a value", ""),
    (
        "patch p\n  filter notch 100 0\n",
        2,
        10,
        "unknown filter",
        "notch",
    ),
    (
        "patch p\n  env 0 0.1 x 0\n",
        2,
        13,
        "expected a number",
        "x",
    ),
    ("patch p\n  key H2\n", 2, 7, "expected a note", "H2"),
    (
        "patch p\n  gain 1 # loud\n  pan 0 0\n",
        3,
        9,
        "unexpected extra word",
        "0",
    ),
    ("pattern a\n  C4 D4 Q4\n", 2, 9, "expected a step", "Q4"),
    ("pattern a\n  C4 D10\n", 2, 6, "expected a step", "D10"),
    (
        "pattern a\n  C4 D4\n  E4\n",
        3,
        3,
        "differs from the pattern's first lane",
        "E4",
    ),
    (
        "pattern a\n  x\n  x\n  x\n  x\n  x\n",
        6,
        3,
        "too many lanes",
        "x",
    ),
    (
        "pattern a\n  |\n",
        2,
        3,
        "a lane needs at least one step",
        "|",
    ),
    (
        "pattern a\npattern b\n  x\n",
        1,
        1,
        "the pattern has no steps",
        "pattern",
    ),
    (
        "pattern a\n  x\npattern a\n",
        3,
        9,
        "a pattern of this name is already defined",
        "a",
    ),
    (
        "pattern a\n  x\ntrack t\n",
        3,
        8,
        "missing the track's patch",
        "",
    ),
    (
        "pattern a\n  x\ntrack t organ\n",
        3,
        9,
        "unknown patch",
        "organ",
    ),
    (
        "patch p\npattern a\n  x\ntrack t p\n  0 b\n",
        5,
        5,
        "unknown pattern",
        "b",
    ),
    (
        "patch p\npattern a\n  x\ntrack t p\n  1.5 a\n",
        5,
        3,
        "expected a bar number",
        "1.5",
    ),
    (
        "patch p\npattern a\n  x\ntrack t p\n  -1 a\n",
        5,
        3,
        "expected a bar number",
        "-1",
    ),
    (
        "patch p\npattern a\n  x\ntrack t p\n  2\n",
        5,
        4,
        "missing a pattern",
        "",
    ),
    (
        "patch p\npattern a\n  x\ntrack t p\n  0 a+x\n",
        5,
        5,
        "expected a transposition",
        "a+x",
    ),
    (
        "patch p\npattern a\n  x _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _\ntrack t p\n  0 a\n  1 a\n",
        6,
        5,
        "overlaps the previous pattern",
        "a",
    ),
    (
        "patch p\npattern a\n  x\ntrack t p\ntrack t p\n",
        5,
        7,
        "a track of this name is already defined",
        "t",
    ),
    (
        "patch p\npattern a\n  x\n",
        4,
        1,
        "the song has no tracks",
        "",
    ),
    (
        "patch p\npattern a\n  x\ntrack t p\n",
        5,
        1,
        "the song places no patterns",
        "",
    ),
    ("bpm 120\n\n\t  tempo 1\n", 3, 4, "unknown setting", "tempo"),
];

#[test]
fn every_kind_of_error_names_its_line_and_column() {
    for &(src, line, column, reason, found) in ERRORS {
        let e = Song::parse(src)
            .err()
            .unwrap_or_else(|| panic!("no error for {src:?}"));
        let got = format!("{}:{}: {} `{}`", e.line, e.column, e.message, e.found(src));
        assert!(
            e.line == line
                && e.column == column
                && e.message.contains(reason)
                && e.found(src) == found,
            "{src:?}: got {got}, want {line}:{column}: {reason} `{found}`"
        );
    }
}

#[test]
fn limits_are_errors_not_crashes() {
    let many = |what: &str, n: usize| {
        (0..n)
            .map(|i| format!("{what} n{i}\n  x\n"))
            .collect::<String>()
    };
    // Patches: 16 at most.
    let e = Song::parse(&(0..17).map(|i| format!("patch p{i}\n")).collect::<String>()).unwrap_err();
    assert_eq!((e.line, e.message), (17, "too many patches (16 at most)"));
    let e = Song::parse(&many("pattern", 65)).unwrap_err();
    assert_eq!((e.line, e.message), (129, "too many patterns (64 at most)"));
    let tracks = "patch p\n".to_string()
        + &(0..13)
            .map(|i| format!("track t{i} p\n"))
            .collect::<String>();
    let e = Song::parse(&tracks).unwrap_err();
    assert_eq!((e.line, e.message), (14, "too many tracks (12 at most)"));
    let long = format!("pattern a\n  {}\n", vec!["x"; 81].join(" "));
    let e = Song::parse(&long).unwrap_err();
    assert_eq!(
        (e.line, e.column, e.message),
        (2, 163, "too many words on one line (80 at most)")
    );
    let steps = (0..210)
        .map(|i| format!("pattern s{i}\n  {}\n", vec!["x"; 79].join(" ")))
        .collect::<String>();
    let e = Song::parse(&steps).unwrap_err();
    assert!(e.message.starts_with("too many"), "{}", e.message);
    let placed = "patch p\npattern a\n  x\ntrack t p\n  0 a x256\n  16 a x256\n  32 a\n";
    let e = Song::parse(placed).unwrap_err();
    assert_eq!(
        (e.line, e.column, e.message),
        (7, 6, "too many placed patterns (512 at most)")
    );
    // Garbage: no panic, an error.
    assert!(Song::parse("\u{0}\u{1}é\t\r\n#\n###").is_err());
    assert!(Song::parse("").is_err());
}
