//! The packed 64 KiB executable as a user runs it: its window on Xvfb with
//! openbox shows the frame `raytro render` makes, F covers the screen, W
//! restores the window, Esc and the close button quit with 0, keys held at
//! launch do nothing, the window has WM_CLASS and _NET_WM_PID, no display is
//! one line and exit 1; and frames rendered through its code path (`--frame`,
//! no display needed) equal the player's. `cargo xtask test` builds the file
//! first; without Xvfb the window tests say SKIPPED.

mod support;

use raytro::headless::image::compare;
use std::process::Command;
use support::frames::{assert_close_quits, assert_escape_quits, assert_fullscreen_and_back, assert_shows, headless};
use support::launch::{assert_keys_held_at_launch_do_nothing, assert_no_display_is_one_line, display, open, packed, scratch, PATIENCE};
use support::x11;

/// The presenter's window at start.
const WINDOW: (u32, u32) = (1280, 720);
const HOLD: &str = "3";
/// The issue's floor for the 64k code path against the player; the engine
/// is the same code with the same float operations, so equality is expected.
const FRAME_PSNR_FLOOR: f64 = 45.0;

#[test]
fn packed_intro_window_matches_the_player_and_keys_work() {
    let exe = packed();
    let dir = scratch("window-64k");
    let Some(display) = display(&dir) else { return };
    let (mut app, window) = open(&display, &exe, &["--hold", HOLD], &[]);

    assert_shows(&display, window, &dir, HOLD, WINDOW, "raytro-64k --hold");
    assert_fullscreen_and_back(&display, window, &dir, HOLD, WINDOW, "raytro-64k --hold");

    assert_escape_quits(&display, window, &mut app);
}

#[test]
fn packed_intro_close_button_quits_with_status_0() {
    let exe = packed();
    let dir = scratch("window-64k-close");
    let Some(display) = display(&dir) else { return };
    let (mut app, window) = open(&display, &exe, &[], &[]);
    assert_close_quits(&display, window, &mut app);
}

#[test]
fn packed_intro_names_its_window_and_ignores_keys_held_at_launch() {
    let exe = packed();
    let dir = scratch("window-64k-held");
    let Some(display) = display(&dir) else { return };
    let (mut app, window) = assert_keys_held_at_launch_do_nothing(&display, &exe, &[], WINDOW, "raytro-64k");

    // What window managers and `xdotool search --pid` go by.
    let class = display.property(window, "WM_CLASS").unwrap();
    assert_eq!(class, r#"WM_CLASS(STRING) = "raytro", "raytro""#);
    let pid = display.property(window, "_NET_WM_PID").unwrap();
    assert_eq!(pid, format!("_NET_WM_PID(CARDINAL) = {}", app.id()));

    // A real press still acts.
    assert_escape_quits(&display, window, &mut app);
}

#[test]
fn packed_intro_without_a_display_fails_in_one_line() {
    let exe = packed();
    assert_no_display_is_one_line(&exe);
}

#[test]
fn packed_intro_rejects_bad_arguments_in_one_line() {
    let exe = packed();
    let times = [&["--hold", "1.2.3"][..], &["--start", "."], &["--hold", "1e"], &["--start", "nan"]];
    for args in [&["--bogus"][..], &["--hold", "-1"], &["--hold", "abc"], &["--start", "1e9"], &["--frame", "1", "0x0"]].into_iter().chain(times) {
        let mut c = Command::new(&exe);
        c.args(args).env_remove("DISPLAY");
        let out = x11::run(c, PATIENCE).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}; stderr: {}", out.status, out.stderr);
        assert_eq!(out.stderr.lines().count(), 1, "{args:?}: one line, got: {}", out.stderr);
    }
}

/// Texts for a time, good and bad: both builds read them with one reader
/// (`raytro_lex::seconds`), so they must take and refuse the same ones.
const TIMES: [&str; 24] = [
    "0", "3", "2.5", "1e1", ".5", "5.", "1e-1", "+5", "-0", "96", "95.999", "96.001", "-1", "-0.5", "abc", "nan", "inf", "-inf", "1e30",
    "1e39", "1.2.3", "", "1e", "0x10",
];

#[test]
fn both_builds_take_and_refuse_the_same_times() {
    let exe = packed();
    let dir = scratch("times-64k");
    let png = dir.join("t.png");
    let mut answers = Vec::new();
    for t in TIMES {
        let player = Command::new(env!("CARGO_BIN_EXE_raytro")).args(["render", "--size", "8x8", "--time", t, "--out"]).arg(&png).output().unwrap();
        let packed = Command::new(&exe).args(["--frame", t, "8x8"]).env_remove("DISPLAY").output().unwrap();
        let (p, k) = (player.status.code(), packed.status.code());
        assert!(matches!(p, Some(0 | 2)) && matches!(k, Some(0 | 2)), "`{t}`: raytro render {p:?}, raytro-64k --frame {k:?}");
        answers.push((t, p == Some(0), k == Some(0)));
    }
    let differ: Vec<_> = answers.iter().filter(|(_, p, k)| p != k).collect();
    assert!(differ.is_empty(), "taken by one build and not the other (time, raytro, raytro-64k): {differ:?}");
    // The list holds both kinds: the test would pass if both refused everything.
    let taken: Vec<&str> = answers.iter().filter(|a| a.1).map(|a| a.0).collect();
    assert_eq!(taken, ["0", "3", "2.5", "1e1", ".5", "5.", "1e-1", "+5", "-0", "96", "95.999"]);
}

/// A binary PPM (P6) as `0x00RRGGBB` pixels.
fn read_ppm(bytes: &[u8]) -> (Vec<u32>, u32, u32) {
    let mut fields = Vec::new();
    let mut i = 0;
    while fields.len() < 4 {
        while bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        let start = i;
        while !bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        fields.push(std::str::from_utf8(&bytes[start..i]).unwrap().to_string());
    }
    assert_eq!((fields[0].as_str(), fields[3].as_str()), ("P6", "255"), "not an 8-bit P6 PPM");
    let (w, h): (u32, u32) = (fields[1].parse().unwrap(), fields[2].parse().unwrap());
    let data = &bytes[i + 1..];
    assert_eq!(data.len(), (w * h * 3) as usize, "PPM data size");
    (data.chunks(3).map(|c| raytro::engine::color::pack(c[0] as u32, c[1] as u32, c[2] as u32)).collect(), w, h)
}

#[test]
fn frames_through_the_64k_code_path_equal_the_players() {
    let exe = packed();
    let dir = scratch("frames-64k");
    // 60.05 s is on a kick: a light flashes with the song's pulse (tests/sync.rs).
    for (time, size) in [("3", (640u32, 360u32)), ("25", (480, 270)), ("47.5", (333, 77)), ("60.05", (320, 180)), ("61", (640, 360))] {
        let mut c = Command::new(&exe);
        c.args(["--frame", time, &format!("{}x{}", size.0, size.1)]).env_remove("DISPLAY");
        let out = c.output().unwrap();
        assert!(out.status.success(), "--frame {time}: {}; stderr: {}", out.status, String::from_utf8_lossy(&out.stderr));
        let (pixels, w, h) = read_ppm(&out.stdout);
        assert_eq!((w, h), size);
        let reference = headless(&dir, &format!("reference-{time}.png"), time, size, &[]);
        let e = compare(&pixels, &reference);
        eprintln!("t = {time} at {w}x{h}: 64k code path against `raytro render`: PSNR {:.1} dB, max error {}", e.psnr, e.max_abs);
        assert!(e.psnr >= FRAME_PSNR_FLOOR, "t = {time}: PSNR {:.1} dB under {FRAME_PSNR_FLOOR}", e.psnr);
        assert!(pixels == reference, "t = {time}: not the same pixels although the float paths are the same (max error {})", e.max_abs);
    }
}
