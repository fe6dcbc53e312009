//! The music drives the picture: lights with a `pulse` flash on the song's
//! kick in every path that shows a frame (`intro::moment`, `raytro render`,
//! `raytro scene`), while the frame stays a pure function of `t`. The 64k
//! build's and the player's flashes are checked against `raytro render` in
//! `window_64k.rs` and `window.rs`.

use raytro::engine::subdivision::Settings;
use raytro::engine::timeline::Moment;
use raytro::headless::image::compare;
use raytro::headless::image;
use raytro::{audio, intro, render};
use raytro_synth::Song;
use std::path::PathBuf;
use std::process::Command;

const RAYTRO: &str = env!("CARGO_BIN_EXE_raytro");
/// The shots whose lights pulse (assets/intro.timeline): In motion from the
/// kick's entry, Glass, Mirrors, and Orbit once the drums return.
const FLASHING: [(f32, f32); 4] = [(24.0, 32.0), (32.0, 48.0), (48.0, 64.0), (72.0, 80.0)];
/// A kick's pulse counts as a flash above this level.
const PEAK: f32 = 0.9;

/// The built-in song's text without its `pulse` line: the same music, no sync.
fn unsynced_text() -> String {
    audio::BUILTIN.lines().filter(|l| !l.trim_start().starts_with("pulse")).map(|l| format!("{l}\n")).collect()
}

fn unsynced_song() -> Song {
    let text = unsynced_text();
    Song::parse(&text).unwrap_or_else(|e| panic!("{}", audio::describe("unsynced", &text, &e)))
}

/// The first time in `[from, to)` where the song's pulse is above [`PEAK`].
fn first_flash(song: &Song, (from, to): (f32, f32)) -> Option<f32> {
    (0..((to - from) * 1000.0) as u32).map(|ms| from + ms as f32 / 1000.0).find(|&t| song.pulse(t) > PEAK)
}

/// The largest ratio of a light's colour in `synced` to the same light in `plain`.
fn brightest_ratio(synced: &Moment, plain: &Moment) -> f32 {
    assert_eq!(synced.scene.lights.len(), plain.scene.lights.len(), "the pulse adds or removes no light");
    synced.scene.lights.iter().zip(plain.scene.lights.iter()).map(|(a, b)| a.color.x / b.color.x.max(1e-6)).fold(0.0, f32::max)
}

#[test]
fn the_lights_that_pulse_flash_on_the_kick_and_only_then() {
    let (timeline, song) = (intro::builtin(), audio::builtin());
    for span in FLASHING {
        let t = first_flash(&song, span).unwrap_or_else(|| panic!("no kick in {span:?}"));
        let ratio = brightest_ratio(&intro::moment(&timeline, &song, t), &timeline.eval(t));
        // The weakest pulse in the timeline is 0.8: 1 + 0.8 · 0.9 = 1.72.
        assert!(ratio > 1.7, "t = {t}: the brightest light is only {ratio}x its colour on a kick");
        // Once the kick has died away the lights are as written.
        let quiet = (0..500).map(|ms| t + ms as f32 / 1000.0).find(|&q| song.pulse(q) == 0.0).expect("the kick decays within a beat");
        assert_eq!(intro::moment(&timeline, &song, quiet).scene, timeline.eval(quiet).scene, "t = {quiet}: no kick, no flash");
    }
    // The kick enters at bar 12 (t = 24 s): until then nothing flashes.
    for ms in (0..24_000).step_by(7) {
        let t = ms as f32 / 1000.0;
        assert_eq!(intro::moment(&timeline, &song, t).scene, timeline.eval(t).scene, "t = {t}: a flash before the kick enters");
    }
}

#[test]
fn a_flash_brightens_the_rendered_frame() {
    let (timeline, song) = (intro::builtin(), audio::builtin());
    // Past the fade-in, so the flash is not lost in the dark.
    let t = first_flash(&song, (52.0, 64.0)).expect("a kick in the Mirrors shot");
    let s = Settings::default();
    let (synced, _) = render::render_at(&timeline, &song, t, 160, 90, &s);
    let (plain, _) = render::render_at(&timeline, &unsynced_song(), t, 160, 90, &s);
    let luminance = |img: &[u32]| img.iter().map(|p| ((p >> 16) & 255) + ((p >> 8) & 255) + (p & 255)).sum::<u32>() as f64 / img.len() as f64;
    let (lit, dark) = (luminance(&synced), luminance(&plain));
    assert!(lit > dark * 1.05, "t = {t}: mean {lit:.1} on the kick against {dark:.1} without sync");
    let e = compare(&synced, &plain);
    assert!(e.psnr < 35.0, "t = {t}: the flash is hard to see, PSNR {:.1} dB from the unsynced frame", e.psnr);
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("sync-{name}"));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn render_and_scene_show_the_flash_and_follow_the_song_flag() {
    let (timeline, song) = (intro::builtin(), audio::builtin());
    let t = first_flash(&song, (74.0, 80.0)).expect("a kick in the Orbit shot");
    let dir = scratch("cli");
    let unsynced = dir.join("unsynced.song");
    std::fs::write(&unsynced, unsynced_text()).unwrap();
    let time = t.to_string();
    let run = |args: &[&str]| {
        let out = Command::new(RAYTRO).args(args).output().unwrap();
        assert!(out.status.success(), "raytro {args:?}: {}; stderr: {}", out.status, String::from_utf8_lossy(&out.stderr));
        out.stdout
    };
    // render: the library's frame at that moment, with the built-in song and with --song.
    let plain_song = unsynced_song();
    for (song_args, song) in [(&[][..], &*song), (&["--song", unsynced.to_str().unwrap()][..], &plain_song)] {
        let png = dir.join("frame.png");
        run(&[&["render", "--time", &time, "--size", "160x90", "--out", png.to_str().unwrap()][..], song_args].concat());
        let (pixels, _, _) = image::read_png(&png).unwrap();
        let (expected, _) = render::render_at(&timeline, song, t, 160, 90, &Settings::default());
        assert!(pixels == expected, "render {song_args:?} at t = {t}: not the frame of intro::moment");
    }
    // scene: the JSON's light colours are the flashed ones, or the written ones with --song.
    let colours = |json: Vec<u8>| -> Vec<f64> {
        let v: serde_json::Value = serde_json::from_slice(&json).unwrap();
        v["lights"].as_array().unwrap().iter().flat_map(|l| l["color"].as_array().unwrap().iter().map(|c| c.as_f64().unwrap()).collect::<Vec<_>>()).collect()
    };
    let flashed = colours(run(&["scene", "--time", &time]));
    let plain = colours(run(&["scene", "--time", &time, "--song", unsynced.to_str().unwrap()]));
    let expected = |m: Moment| -> Vec<f64> { m.scene.lights.iter().flat_map(|l| l.color.to_array()).map(|c| format!("{c}").parse().unwrap()).collect() };
    assert_eq!(flashed, expected(intro::moment(&timeline, &song, t)), "scene at t = {t}");
    assert_eq!(plain, expected(timeline.eval(t)), "scene --song (no pulse track) at t = {t}");
    assert!(flashed != plain, "t = {t}: the scene shows no flash");
}
