//! The player in a real window, on Xvfb with openbox: the held frame equals
//! `raytro render` of the same size, F and W switch fullscreen, Esc and the
//! close button quit with 0, the intro ends (or loops) on the clock, a
//! `--timeline` file reloads, keys held at launch do nothing, a 16-bit
//! display and no display at all are one plain line each. Where Xvfb is not
//! installed the window tests fail saying SKIPPED, or pass saying so under
//! `RAYTRO_ALLOW_SKIP`, and fail under `RAYTRO_REQUIRE_X` all the same.

mod support;

use raytro::engine::test_support::ALLOW_SKIP;
use raytro::headless::image::compare;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use support::frames::{assert_close_quits, assert_escape_quits, assert_fullscreen_and_back, assert_shows, headless, photo, psnr_shown, PSNR_FLOOR};
use support::launch::{assert_keys_held_at_launch_do_nothing, assert_no_display_is_one_line, covers_screen, display, display_at_depth, open, run_to_end, PATIENCE, RAYTRO, REQUIRE_X};
use support::x11;

/// A moment of the first shot with the title and the subtitle on screen.
const HOLD: &str = "4";
fn scratch(test: &str) -> PathBuf {
    support::launch::scratch(&format!("window-{test}"))
}

/// A small timeline: a red ball before `background`, for `seconds`.
fn small_timeline(background: &str, seconds: f32) -> String {
    format!(
        "material m\n  color 1 0 0\nshot \"s\" 0 {seconds}\n  background {background}\n  camera\n    eye 0 1 -5  target 0 0 0\n  \
         sphere m\n    center 0 0 0  radius 1\n  light\n    position 3 5 -3\n"
    )
}

#[test]
fn held_frame_matches_the_headless_render_and_keys_switch_fullscreen() {
    let dir = scratch("held");
    let Some(display) = display(&dir) else { return };
    let (mut app, window) = open(&display, Path::new(RAYTRO), &["--hold", HOLD, "--size", "640x360"], &[]);

    assert_shows(&display, window, &dir, HOLD, (640, 360), "the held frame");
    assert_fullscreen_and_back(&display, window, &dir, HOLD, (640, 360), "the held frame");

    // A resize by hand: the held frame is traced again at the new size.
    display.resize(window, 500, 280).unwrap();
    let reference = headless(&dir, "reference-500x280.png", HOLD, (500, 280), &[]);
    let psnr = psnr_shown(&display, window, (500, 280), &reference, &dir.join("window-500x280.png"));
    assert!(psnr >= PSNR_FLOOR, "after a resize to 500x280: PSNR {psnr:.1} dB");

    assert_escape_quits(&display, window, &mut app);
    assert_eq!(app.stderr(), "", "a clean run prints nothing");
}

#[test]
fn a_held_kick_shows_the_flash_of_the_headless_render() {
    // 60.05 s is on a kick, where a light flashes with the song's pulse
    // (tests/sync.rs); a held frame is muted, and flashes all the same.
    let dir = scratch("kick");
    let Some(display) = display(&dir) else { return };
    let (mut app, window) = open(&display, Path::new(RAYTRO), &["--hold", "60.05", "--size", "320x180"], &[]);
    assert_shows(&display, window, &dir, "60.05", (320, 180), "the held kick");
    assert_escape_quits(&display, window, &mut app);
}

#[test]
fn starts_fullscreen_and_w_returns_to_the_requested_size() {
    let dir = scratch("fullscreen");
    let Some(display) = display(&dir) else { return };
    let (mut app, window) = open(&display, Path::new(RAYTRO), &["--fullscreen", "--hold", HOLD, "--size", "480x270"], &[]);
    display.wait_geometry(window, Duration::from_secs(10), covers_screen).unwrap_or_else(|g| panic!("--fullscreen: {g:?}"));
    display.key(window, "w").unwrap();
    let windowed = |g: &x11::Geometry| (g.width, g.height) == (480, 270);
    display.wait_geometry(window, Duration::from_secs(5), windowed).unwrap_or_else(|g| panic!("W after --fullscreen: {g:?}"));
    assert_shows(&display, window, &dir, HOLD, (480, 270), "after W, the held frame");
    assert_escape_quits(&display, window, &mut app);
}

#[test]
fn close_button_quits_with_status_0() {
    let dir = scratch("close");
    let Some(display) = display(&dir) else { return };
    // Playing, not held: the close must get through while frames render.
    let (mut app, window) = open(&display, Path::new(RAYTRO), &["--size", "320x180", "--loop"], &[]);
    assert_close_quits(&display, window, &mut app);
}

#[test]
fn hidpi_window_keeps_physical_pixels() {
    let dir = scratch("hidpi");
    let Some(display) = display(&dir) else { return };
    // winit's X11 back end takes the scale factor from here.
    let env = [("WINIT_X11_SCALE_FACTOR", "2")];
    let (mut app, window) = open(&display, Path::new(RAYTRO), &["--hold", HOLD, "--size", "400x240"], &env);
    let sized = |g: &x11::Geometry| (g.width, g.height) == (400, 240);
    display.wait_geometry(window, Duration::from_secs(10), sized).unwrap_or_else(|g| panic!("--size is physical pixels: {g:?}"));
    assert_shows(&display, window, &dir, HOLD, (400, 240), "the held frame at scale factor 2");
    assert_escape_quits(&display, window, &mut app);
}

#[test]
fn intro_ends_on_the_clock_and_reports_its_frame_rate() {
    let dir = scratch("end");
    let Some(display) = display(&dir) else { return };
    let file = dir.join("short.timeline");
    std::fs::write(&file, small_timeline("0 0 1", 1.5)).unwrap();
    let began = Instant::now();
    // Muted: a machine without a sound device adds its one line to stderr.
    let args = ["--timeline", file.to_str().unwrap(), "--fps", "--mute", "--size", "320x180"];
    let stderr = run_to_end(&display, Path::new(RAYTRO), &args, &[]);
    let took = began.elapsed();
    // Frames are dropped, never sped up: 1.5 s of intro take 1.5 s.
    assert!(took >= Duration::from_millis(1500), "ended after {took:?}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one summary line: {stderr}");
    // "N frames in S s: F fps, mean render R ms, mean rung Q, mean scale K"
    let words: Vec<&str> = lines[0].split_whitespace().collect();
    assert_eq!((words.get(1), words.get(2), words.get(4)), (Some(&"frames"), Some(&"in"), Some(&"s:")), "{}", lines[0]);
    let frames: u64 = words[0].parse().unwrap();
    let seconds: f64 = words[3].parse().unwrap();
    let scale: f64 = words.last().unwrap().parse().unwrap();
    assert!(frames >= 1, "{}", lines[0]);
    assert!(seconds >= 1.45, "the summary counts the intro's time: {}", lines[0]);
    assert!((0.25..=1.0).contains(&scale), "{}", lines[0]);
}

#[test]
fn looped_intro_starts_over_and_survives_minimising() {
    let dir = scratch("loop");
    let Some(display) = display(&dir) else { return };
    let file = dir.join("short.timeline");
    std::fs::write(&file, small_timeline("0 0 1", 1.0)).unwrap();
    let args = ["--timeline", file.to_str().unwrap(), "--loop", "--size", "320x180"];
    let (mut app, window) = open(&display, Path::new(RAYTRO), &args, &[]);
    display.minimise(window).unwrap();
    // Past the end twice over, minimised: still playing.
    std::thread::sleep(Duration::from_millis(2500));
    assert!(app.running(), "a looped intro stopped: {}", app.stderr());
    display.restore(window).unwrap();
    let blue = x11::poll(PATIENCE, || {
        let shot = photo(&display, window, &dir.join("restored.png"));
        let bluish = shot.iter().filter(|&&p| p & 0xff > 0xc0 && p >> 16 < 0x40).count();
        (bluish * 2 > shot.len()).then_some(())
    });
    assert!(blue.is_some(), "after restoring, the window does not show the blue scene (see {})", dir.display());
    assert_escape_quits(&display, window, &mut app);
}

#[test]
fn timeline_file_reloads_and_a_broken_edit_keeps_the_last_good_one() {
    let dir = scratch("reload");
    let Some(display) = display(&dir) else { return };
    let file = dir.join("edit.timeline");
    let size = (320, 180);
    std::fs::write(&file, small_timeline("0 0 1", 5.0)).unwrap();
    let path = file.to_str().unwrap();
    let (mut app, window) = open(&display, Path::new(RAYTRO), &["--timeline", path, "--hold", "1", "--size", "320x180"], &[]);
    let blue = headless(&dir, "blue.png", "1", size, &["--timeline", path]);
    let psnr = psnr_shown(&display, window, size, &blue, &dir.join("window-blue.png"));
    assert!(psnr >= PSNR_FLOOR, "first timeline: PSNR {psnr:.1} dB");

    std::fs::write(&file, small_timeline("0 1 0", 5.0)).unwrap();
    assert!(app.wait_stderr(&format!("reloaded {path}"), Duration::from_secs(10)), "no `reloaded` line: {}", app.stderr());
    let green = headless(&dir, "green.png", "1", size, &["--timeline", path]);
    assert!(compare(&green, &blue).psnr < 20.0, "the edit must change the picture");
    let psnr = psnr_shown(&display, window, size, &green, &dir.join("window-green.png"));
    eprintln!("reloaded timeline: PSNR {psnr:.1} dB");
    assert!(psnr >= PSNR_FLOOR, "after the edit the window does not show it: PSNR {psnr:.1} dB");

    std::fs::write(&file, "shot \"s\" 0 x\n").unwrap();
    let error = format!("{path}:1:");
    assert!(app.wait_stderr(&error, Duration::from_secs(10)), "no error line for the broken edit: {}", app.stderr());
    // The poll that printed the error has passed; the window keeps the last good frame.
    std::thread::sleep(Duration::from_millis(600));
    let shot = photo(&display, window, &dir.join("window-broken.png"));
    let psnr = compare(&shot, &green).psnr;
    assert!(psnr >= PSNR_FLOOR, "a broken edit changed the picture: PSNR {psnr:.1} dB");
    assert!(app.running(), "a broken edit stopped the player: {}", app.stderr());
    let stderr = app.stderr();
    let error_lines: Vec<&str> = stderr.lines().filter(|l| l.contains(&error)).collect();
    assert_eq!(error_lines.len(), 1, "the error is one line, once: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");

    assert_escape_quits(&display, window, &mut app);
}

#[test]
fn keys_held_at_launch_do_nothing() {
    let dir = scratch("held-keys");
    let Some(display) = display(&dir) else { return };
    let (mut app, window) = assert_keys_held_at_launch_do_nothing(&display, Path::new(RAYTRO), &["--loop", "--size", "320x180"], (320, 180), "the player");
    // A real press still acts.
    assert_escape_quits(&display, window, &mut app);
}

#[test]
fn a_16_bit_display_is_one_plain_line() {
    let dir = scratch("depth16");
    let Some(display) = display_at_depth(&dir, 16) else { return };
    // And no sound device either: the failure to draw comes first, alone.
    let home = dir.join("home");
    std::fs::create_dir_all(&home).unwrap();
    std::fs::write(home.join(".asoundrc"), "pcm.!default { type no_such_plugin }\n").unwrap();
    let mut app = display.launch(Path::new(RAYTRO), &["--size", "320x180"], &[("HOME", home.to_str().unwrap())]).unwrap();
    let status = app.wait_exit(PATIENCE).expect("the player neither played nor quit on a 16-bit display");
    let stderr = app.stderr();
    assert_eq!(status.code(), Some(1), "{status}; stderr: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(stderr.contains("colour depth is 16 bits") && stderr.contains("needs a 24-bit"), "{stderr}");
    // Neither Rust's debug text nor a hint that there is no display.
    for word in ["Some(", "Platform error", "headless", "no display"] {
        assert!(!stderr.contains(word), "`{word}` in: {stderr}");
    }
}

#[test]
fn without_xvfb_window_tests_fail_unless_skips_are_allowed_and_x_is_not_required() {
    // This test binary again, on one window test, with nothing on PATH.
    let me = std::env::current_exe().unwrap();
    let empty = scratch("no-xvfb").join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let run = |allowed: bool, required: bool| {
        let mut c = Command::new(&me);
        c.args(["--exact", "close_button_quits_with_status_0"]).env("PATH", &empty).env_remove(REQUIRE_X).env_remove(ALLOW_SKIP);
        if allowed {
            c.env(ALLOW_SKIP, "1");
        }
        if required {
            c.env(REQUIRE_X, "1");
        }
        let out = x11::run(c, PATIENCE).unwrap_or_else(|e| panic!("{e}"));
        (out.status.success(), format!("{}{}", out.stdout, out.stderr))
    };
    let (passed, said) = run(false, false);
    assert!(!passed && said.contains("SKIPPED: Xvfb not installed") && said.contains(ALLOW_SKIP), "without {ALLOW_SKIP} a skip fails, saying why: {said}");
    let (passed, said) = run(true, false);
    assert!(passed && said.contains("SKIPPED: Xvfb not installed"), "with {ALLOW_SKIP} a skip passes and says so: {said}");
    let (passed, said) = run(true, true);
    assert!(!passed, "{REQUIRE_X}=1 without Xvfb passed: {said}");
    assert!(said.contains(REQUIRE_X) && said.contains("Xvfb is not installed"), "the failure names the cause: {said}");
}

#[test]
fn without_a_display_the_player_fails_in_one_line() {
    for line in assert_no_display_is_one_line(Path::new(RAYTRO)) {
        assert!(line.contains("`raytro render`"), "{line}");
        assert!(!line.contains("panicked") && !line.contains("internal error"), "{line}");
    }
}
