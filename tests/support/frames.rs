//! What the window tests share: a display (or a loud skip without Xvfb),
//! the headless reference frame of a moment, and photographs of a window
//! compared with it.

use super::x11::{self, Display, Window};
use raytro::image::{compare, read_png};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// The screen of the virtual display.
pub const SCREEN: (u32, u32) = (1920, 1080);
/// A window must show the headless frame this closely (dB).
pub const PSNR_FLOOR: f64 = 40.0;
/// Long enough for a loaded machine; every wait ends at the first success.
pub const PATIENCE: Duration = Duration::from_secs(60);

/// A fresh directory for one test's files (the process id keeps concurrent
/// runs apart).
pub fn scratch(name: &str) -> PathBuf {
    x11::test_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), &format!("{name}-{}", std::process::id()))
}

/// The variable that makes a missing Xvfb a failure instead of a skip; CI
/// (`.ci/run`) sets it.
pub const REQUIRE_X: &str = "RAYTRO_REQUIRE_X";

/// Whether [`REQUIRE_X`] is set to anything but empty or `0`.
pub fn x_required() -> bool {
    std::env::var_os(REQUIRE_X).is_some_and(|v| !v.is_empty() && v != "0")
}

/// A display for a window test, or None (saying so loudly) without Xvfb;
/// under [`REQUIRE_X`] a missing Xvfb fails the test.
pub fn display(dir: &Path) -> Option<Display> {
    display_at_depth(dir, 24)
}

/// As [`display`], with a screen of `depth` bits per pixel.
pub fn display_at_depth(dir: &Path, depth: u32) -> Option<Display> {
    if !x11::on_path("Xvfb") {
        assert!(!x_required(), "{REQUIRE_X} is set, and Xvfb is not installed: the window tests cannot run");
        // Straight to stderr, past the test harness's capture: a skip must show.
        use std::io::Write;
        let _ = writeln!(std::io::stderr(), "SKIPPED: Xvfb not installed");
        return None;
    }
    let missing = x11::missing_tools();
    assert!(missing.is_empty(), "window tests need {missing:?} on PATH");
    Some(Display::start_at_depth(SCREEN.0, SCREEN.1, depth, dir).unwrap_or_else(|e| panic!("{e}")))
}

/// `raytro render` of `time` at `size` (plus `extra` flags): the reference.
pub fn headless(dir: &Path, name: &str, time: &str, (w, h): (u32, u32), extra: &[&str]) -> Vec<u32> {
    let out = dir.join(name);
    let mut c = Command::new(env!("CARGO_BIN_EXE_raytro"));
    c.args(["render", "--time", time, "--size", &format!("{w}x{h}"), "--out"]).arg(&out).args(extra);
    let o = x11::run(c, PATIENCE).unwrap_or_else(|e| panic!("{e}"));
    assert!(o.status.success(), "raytro render failed: {}", o.stderr);
    let (pixels, pw, ph) = read_png(&out).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((pw, ph), (w, h));
    pixels
}

/// Photographs `window` into `path` until it is `size` and shows `reference`
/// to [`PSNR_FLOOR`]; the PSNR of the last photograph (-inf if none was
/// of the right size).
pub fn psnr_shown(display: &Display, window: Window, size: (u32, u32), reference: &[u32], path: &Path) -> f64 {
    let mut psnr = f64::NEG_INFINITY;
    x11::poll(PATIENCE, || {
        let g = display.geometry(window).ok().filter(|g| (g.width, g.height) == size)?;
        display.screenshot(g, path).ok()?;
        let (pixels, w, h) = read_png(path).ok().filter(|(_, w, h)| (*w, *h) == size)?;
        debug_assert_eq!((w, h), size);
        psnr = compare(&pixels, reference).psnr;
        (psnr >= PSNR_FLOOR).then_some(())
    });
    psnr
}

/// Photographs `window` once, as it is now.
pub fn photo(display: &Display, window: Window, path: &Path) -> Vec<u32> {
    let g = display.geometry(window).unwrap_or_else(|e| panic!("{e}"));
    display.screenshot(g, path).unwrap_or_else(|e| panic!("{e}"));
    read_png(path).unwrap_or_else(|e| panic!("{e}")).0
}

/// A display number with no server behind it.
pub fn absent_display() -> String {
    let n = (987..)
        .find(|n| !Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() && !Path::new(&format!("/tmp/.X{n}-lock")).exists())
        .expect("some display number is free");
    format!(":{n}")
}


/// Asserts that `window` shows the headless frame of `time` at `size`
/// (waiting for it to be that size), to [`PSNR_FLOOR`].
pub fn assert_shows(display: &Display, window: Window, dir: &Path, time: &str, size: (u32, u32), what: &str) {
    let name = format!("{}x{}", size.0, size.1);
    let reference = headless(dir, &format!("reference-{name}.png"), time, size, &[]);
    let psnr = psnr_shown(display, window, size, &reference, &dir.join(format!("window-{name}.png")));
    eprintln!("{what} at {name} against `raytro render`: PSNR {psnr:.1} dB");
    assert!(psnr >= PSNR_FLOOR, "{what} at {name} does not show the frame: PSNR {psnr:.1} dB < {PSNR_FLOOR}");
}

/// F: the window covers the screen and shows the frame of `time` at screen
/// size; W: it is back at `size`.
pub fn assert_fullscreen_and_back(display: &Display, window: Window, dir: &Path, time: &str, size: (u32, u32), what: &str) {
    display.key(window, "f").unwrap();
    let full = |g: &x11::Geometry| (g.x, g.y, g.width, g.height) == (0, 0, SCREEN.0, SCREEN.1);
    display.wait_geometry(window, Duration::from_secs(5), full).unwrap_or_else(|g| panic!("{what}: F did not cover the screen: {g:?}"));
    assert_shows(display, window, dir, time, SCREEN, &format!("{what} fullscreen"));
    display.key(window, "w").unwrap();
    let windowed = |g: &x11::Geometry| (g.width, g.height) == size;
    display.wait_geometry(window, Duration::from_secs(5), windowed).unwrap_or_else(|g| panic!("{what}: W did not restore {size:?}: {g:?}"));
}

/// Presses Esc in `window`: the program must exit 0 within 2 s.
pub fn assert_escape_quits(display: &Display, window: Window, app: &mut x11::App) {
    display.key(window, "Escape").unwrap();
    let status = app.wait_exit(Duration::from_secs(2)).expect("Esc did not quit within 2 s");
    assert!(status.success(), "Esc: {status}; stderr: {}", app.stderr());
}

/// Closes `window` through the window manager (what the close button does):
/// the program must exit 0 within 2 s.
pub fn assert_close_quits(display: &Display, window: Window, app: &mut x11::App) {
    display.close(window).unwrap();
    let status = app.wait_exit(Duration::from_secs(2)).expect("closing the window did not quit within 2 s");
    assert!(status.success(), "close: {status}; stderr: {}", app.stderr());
}
