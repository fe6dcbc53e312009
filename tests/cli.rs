//! The command line as a user meets it: what works, and every kind of bad
//! input answered by one clear line and exit status 2, never a panic.

use std::path::PathBuf;
use std::process::{Command, Output};

fn raytro(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_raytro")).args(args).env_remove("DISPLAY").env_remove("WAYLAND_DISPLAY").output().unwrap()
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("raytro-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Exit status 2 and exactly one line on stderr that mentions `needle`.
fn assert_bad_input(args: &[&str], needle: &str) {
    let out = raytro(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: status {:?}, stderr: {err}", out.status);
    assert_eq!(err.lines().count(), 1, "{args:?}: not one line: {err}");
    assert!(err.contains(needle), "{args:?}: `{}` does not mention `{needle}`", err.trim());
    assert!(!err.contains("panicked"), "{args:?}: panicked: {err}");
}

#[test]
fn bad_flags_sizes_and_times() {
    let png = temp("never.png");
    let png = png.to_str().unwrap();
    assert_bad_input(&["--frobnicate"], "unknown option `--frobnicate`");
    assert_bad_input(&["render", "--out", png, "--bogus"], "unknown option `--bogus`");
    assert_bad_input(&["render", "--out", png, "--size", "0x0"], "at least 1");
    assert_bad_input(&["render", "--out", png, "--size", "abc"], "expected WIDTHxHEIGHT");
    assert_bad_input(&["render", "--out", png, "--size", "100000x100000"], "at most 16384");
    assert_bad_input(&["--size", "0x720"], "at least 1");
    assert_bad_input(&["render", "--out", png, "--time", "-1"], "cannot be negative");
    assert_bad_input(&["--start", "-0.5"], "cannot be negative");
    assert_bad_input(&["--hold", "1e9"], "past the end");
    assert_bad_input(&["render", "--out", png, "--time", "abc"], "expected a time");
    assert_bad_input(&["render", "--out", png, "--square", "65"], "from 1 to 64");
    assert_bad_input(&["render"], "needs --out");
    assert_bad_input(&["scene", "--time", "nan"], "expected a time");
    assert_bad_input(&["dance"], "unknown command `dance`");
    assert!(!std::path::Path::new(png).exists(), "nothing was written");
}

#[test]
fn signs_huge_times_and_empty_paths_are_answered_plainly() {
    let png = temp("never-either.png");
    let png = png.to_str().unwrap();
    for size in ["+5x5", "5x+5", "-5x5", " 5x5", "5x5 "] {
        assert_bad_input(&["render", "--out", png, "--size", size], "expected WIDTHxHEIGHT");
    }
    // The time as the user would write it, not thirty-one digits.
    for flag in ["--start", "--hold"] {
        let out = raytro(&[flag, "1e30"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag} 1e30: {err}");
        assert!(err.contains(&format!("{flag} 1e30: past the end")), "{flag} 1e30: {err}");
    }
    assert_bad_input(&["render", "--out", png, "--time", "1e30"], "--time 1e30: past the end");
    assert_bad_input(&["render", "--out", ""], "--out needs a path, got an empty one");
    assert_bad_input(&["bench", "--out", ""], "--out needs a path, got an empty one");
    assert!(!std::path::Path::new(png).exists(), "nothing was written");
}

#[test]
fn missing_and_broken_timeline_files() {
    assert_bad_input(&["scene", "--timeline", "/nonexistent/intro.timeline"], "cannot read the timeline");
    let broken = temp("broken.timeline");
    std::fs::write(&broken, "material m\nshot \"a\" 0 5\n  sphere m\n    radious 2\n").unwrap();
    let path = broken.to_str().unwrap();
    // file:line:column: reason
    assert_bad_input(&["scene", "--timeline", path], &format!("{path}:4:5: unknown sphere property `radious`"));
    assert_bad_input(&["--timeline", path], &format!("{path}:4:5:"));
}

#[test]
fn render_writes_a_png_of_the_asked_size() {
    let out = temp("frame.png");
    let o = raytro(&["render", "--time", "3", "--size", "64x36", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (pixels, w, h) = raytro::headless::image::read_png(&out).unwrap();
    assert_eq!((w, h), (64, 36));
    assert!(pixels.iter().any(|&p| p != pixels[0]), "the frame is not a flat colour");
}

#[test]
fn render_range_writes_numbered_frames() {
    let dir = temp("frames");
    let o = raytro(&["render", "--from", "2", "--to", "2.5", "--rate", "4", "--size", "32x18", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    assert_eq!(names, ["frame_00000.png", "frame_00001.png", "frame_00002.png"]);
}

#[test]
fn scene_prints_the_evaluated_scene_as_json() {
    let o = raytro(&["scene", "--time", "5"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("valid JSON");
    assert_eq!(v["schema"], 1);
    assert_eq!(v["t"], 5.0);
    assert_eq!(v["shot"]["name"], "Title");
    assert_eq!(v["objects"].as_array().unwrap().len(), 5, "the thesis scene: 4 spheres and a plane");
    assert_eq!(v["lights"].as_array().unwrap().len(), 2);
    assert_eq!(v["objects"][0]["type"], "sphere");
    assert!(v["camera"]["eye"].as_array().unwrap().len() == 3);
}

#[test]
fn help_and_version() {
    let o = raytro(&["--help"]);
    assert!(o.status.success());
    let help = String::from_utf8_lossy(&o.stdout);
    for flag in ["--fullscreen", "--size", "--start", "--hold", "--loop", "--square", "--fps", "--timeline", "render", "scene"] {
        assert!(help.contains(flag), "help does not mention {flag}");
    }
    let o = raytro(&["--version"]);
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), format!("raytro {}", env!("CARGO_PKG_VERSION")));
}
