//! Hostile song files: invalid UTF-8, oversized files and `/dev/zero` on
//! load, and fuzzing: byte mutations of `assets/intro.song` and of a short
//! song that uses every feature. Every outcome is either one error with its
//! file, line and column, or a song whose every rendered sample is finite and
//! whose mix before the limiter stays bounded, rendered to its end (the
//! format's caps bound its length). Seeded and bounded: the same cases on
//! every run. The inputs that failed once are replayed from
//! `tests/song-corpus/`.

// Each fuzz test uses a different part of the helpers.
#[allow(dead_code)]
#[path = "support/fuzz.rs"]
mod fuzz;

use fuzz::{config_with, failure, located, mutate, mutation, temp};
use proptest::prelude::*;
use raytro::audio::load;
use raytro_synth::{MAX_SECONDS, MAX_SOURCE_BYTES, RATE, Song, Synth};
use std::path::Path;
use std::process::Command;

/// Mutated songs rendered to their end: each is up to a minute and a half
/// of sound, so fewer cases than the parser-only tests.
const RENDERED_CASES: u32 = 24;

/// Largest absolute sample before the limiter that a song may reach. The
/// format's caps bound it: a voice is at most (1 + 4 + 4) (two oscillators
/// and noise) times the filter's resonant gain (1 / (2 - 2 · 0.97), about
/// 17) times a gain of 4; 48 voices, a master of 4 and an echo feedback of
/// 0.95 (20 times) make some 2e6. A feedback that runs away grows past any
/// bound within the song.
const RUNAWAY: f32 = 1e7;

/// Renders `song` to its end and checks every sample and the mix before the limiter.
fn render_checked(song: &Song) -> Result<(), String> {
    let frames = song.frames();
    if frames as f64 > (MAX_SECONDS as f64 + 30.0) * RATE as f64 {
        return Err(format!("{frames} frames: longer than the format allows"));
    }
    let mut slot = Box::new(std::mem::MaybeUninit::uninit());
    let synth = Synth::init(&mut slot, song);
    let mut block = vec![[0.0f32; 2]; 4096];
    let mut left = frames;
    while left > 0 {
        let n = left.min(block.len());
        synth.render(&mut block[..n]);
        if let Some(x) = block[..n].iter().flatten().find(|x| !(x.is_finite() && x.abs() <= 1.0)) {
            return Err(format!("sample {x} near frame {}", frames - left));
        }
        left -= n;
    }
    let peak = synth.peak();
    if !(peak.is_finite() && peak < RUNAWAY) {
        return Err(format!("the mix before the limiter reached {peak}"));
    }
    Ok(())
}

/// Loads `src` from a file: one located error, or a song that renders clean.
fn check_file(name: &str, src: &[u8]) -> Result<(), String> {
    let path = temp(name);
    std::fs::write(&path, src).unwrap();
    let result = load(&path);
    std::fs::remove_file(&path).ok();
    match result {
        Err(e) => located(&path, &e),
        Ok(song) => render_checked(&song),
    }
}

/// A short song that uses every feature of the format.
const FEATURES: &str = include_str!("song-corpus/seed-features.song");

const WORDS: &[&[u8]] = &[
    b" 3e38", b" -3e38", b" 0", b" -1", b" 1e-45", b" 4", b" 0.97", b" 400", b" 20", b"\xe9", b"\xff", b"\xc3", b"#", b"\n", b"\t",
    b"\0", b" x256", b" X", b" _", b" .", b"\n  ramp cutoff 0 1000 10 20000\n", b"\n  duck kick 1\n", b"\n  unison 4 1 1\n",
    b"\n  drive 4\n", b"\nfade 0 10000\n",
];

proptest! {
    #![proptest_config(config_with(0x736f_6e67, RENDERED_CASES))]

    #[test]
    fn mutated_feature_songs_render_clean_or_give_located_errors(ops in mutation()) {
        let src = mutate(FEATURES.as_bytes(), &ops, WORDS);
        if let Err(e) = check_file("mutated.song", &src) {
            failure("features", "song", &src, format!("{e}\nmutations: {ops:?}"))?;
        }
    }
}

proptest! {
    #![proptest_config(config_with(0x0069_6e74_726f, RENDERED_CASES / 3))]

    #[test]
    fn mutated_intros_render_clean_or_give_located_errors(ops in mutation()) {
        let src = mutate(raytro::audio::BUILTIN.as_bytes(), &ops, WORDS);
        if let Err(e) = check_file("mutated-intro.song", &src) {
            failure("intro", "song", &src, format!("{e}\nmutations: {ops:?}"))?;
        }
    }
}

proptest! {
    #![proptest_config(config_with(0x0070_6172_7365, 512))]

    /// The parser alone, on many more mutations (a parsed song is not rendered).
    #[test]
    fn mutated_songs_parse_or_give_one_located_error(ops in mutation(), intro in any::<bool>()) {
        let seed = if intro { raytro::audio::BUILTIN } else { FEATURES };
        let src = mutate(seed.as_bytes(), &ops, WORDS);
        let path = temp("parsed.song");
        std::fs::write(&path, &src).unwrap();
        let result = load(&path);
        std::fs::remove_file(&path).ok();
        if let Err(e) = result
            && let Err(why) = located(&path, &e)
        {
            failure("parsed", "song", &src, format!("{why}\nmutations: {ops:?}"))?;
        }
    }
}

/// Every file of the corpus: the seeds, and inputs that once gave a bad
/// sample, an unlocated error or a panic.
#[test]
fn the_corpus_replays() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/song-corpus");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "song") {
            continue;
        }
        let src = std::fs::read(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        check_file(&name, &src).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        n += 1;
    }
    assert!(n >= 4, "the corpus has {n} songs");
}

#[test]
fn the_feature_seed_parses() {
    let song = Song::parse(FEATURES).unwrap_or_else(|e| panic!("{}:{}: {}", e.line, e.column, e.message));
    render_checked(&song).unwrap();
}

/// A Latin-1 `é` (one byte, 0xe9) in a comment on line 2, column 6.
const LATIN1: &[u8] = b"bpm 120\n# caf\xe9s\npatch p\npattern a\n  x\ntrack t p\n  0 a\n";

#[test]
fn invalid_utf8_is_located() {
    let path = temp("latin1.song");
    std::fs::write(&path, LATIN1).unwrap();
    let e = load(&path).expect_err("not UTF-8");
    assert_eq!(e, format!("{}:2:6: invalid UTF-8: a song is UTF-8 text", path.display()));
}

#[test]
fn an_oversized_song_is_one_located_error() {
    let path = temp("big.song");
    let mut src = b"bpm 120\npatch p\npattern a\n  x\ntrack t p\n  0 a\n".to_vec();
    let head = src.len();
    src.resize(MAX_SOURCE_BYTES + 1, b' ');
    std::fs::write(&path, &src).unwrap();
    let e = load(&path).expect_err("over the limit");
    // The first byte past the limit: line 7, after the `head` bytes of lines 1 to 6.
    let column = MAX_SOURCE_BYTES - head + 1;
    assert_eq!(e, format!("{}:7:{column}: the song is longer than 256 KiB (262144 bytes)", path.display()));
    // At the limit it parses.
    src.truncate(MAX_SOURCE_BYTES);
    std::fs::write(&path, &src).unwrap();
    assert!(load(&path).is_ok());
}

/// A song longer than the format's cap, even at the slowest tempo: located at the placement.
#[test]
fn a_song_too_long_is_one_located_error() {
    let src = "bpm 20\npatch p\npattern a\n  x _ _ _ _ _ _ _ _ _ _ _ _ _ _ _\ntrack t p\n  0 a x256\n";
    let e = Song::parse(src).expect_err("256 bars at 20 bpm are 51 minutes");
    assert_eq!((e.line, e.message), (6, "the song is longer than 10 minutes"), "{}:{}", e.column, e.message);
}

/// `scene --song /dev/zero` reads one byte past the limit and stops: exit
/// status 2, one line.
#[test]
fn dev_zero_is_refused_at_once() {
    let out = Command::new(env!("CARGO_BIN_EXE_raytro")).args(["scene", "--time", "0", "--song", "/dev/zero"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end(), "raytro: /dev/zero:1:262145: the song is longer than 256 KiB (262144 bytes)");
}

/// A parse error from the command line: one line, `FILE:LINE:COLUMN: reason`, exit 2.
#[test]
fn a_broken_song_is_one_line_and_exit_2() {
    let path = temp("broken.song");
    std::fs::write(&path, "bpm 120\npatch p\n  wave piano\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_raytro")).args(["scene", "--time", "0", "--song"]).arg(&path).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let want = format!("raytro: {}:3:8: unknown wave (sine, triangle, saw, square, noise) `piano`", path.display());
    assert_eq!(err.trim_end(), want);
}
