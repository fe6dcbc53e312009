//! Starting the programs under test: the player and the packed 64 KiB file,
//! a display for them (or a loud skip without Xvfb), their window, a run to
//! its end, and the checks every program must pass alike: no display is one
//! line, keys held at launch do nothing.

use super::x11::{self, App, Display, Window};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// The player.
pub const RAYTRO: &str = env!("CARGO_BIN_EXE_raytro");
/// The screen of the virtual display.
pub const SCREEN: (u32, u32) = (1920, 1080);
/// Long enough for a loaded machine; every wait ends at the first success.
pub const PATIENCE: Duration = Duration::from_secs(60);

/// A fresh directory for one test's files (the process id keeps concurrent
/// runs apart).
pub fn scratch(name: &str) -> PathBuf {
    x11::test_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), &format!("{name}-{}", std::process::id()))
}

/// `target/dist/raytro-64k`, which `cargo xtask dist` (and `cargo xtask test`) makes.
pub fn packed() -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/dist/raytro-64k");
    assert!(path.exists(), "{} is missing: build it with `cargo xtask dist` (the test command `cargo xtask test` does)", path.display());
    let size = std::fs::metadata(&path).unwrap().len();
    assert!(size <= 65_536, "{} is {size} bytes, over the 65,536-byte budget", path.display());
    path
}

/// The workspace's one skip: fails the test unless `RAYTRO_ALLOW_SKIP` is
/// set, then says `SKIPPED: reason` past the harness's capture.
pub use raytro::engine::test_support::skip;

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
        skip("Xvfb not installed");
        return None;
    }
    let missing = x11::missing_tools();
    assert!(missing.is_empty(), "window tests need {missing:?} on PATH");
    Some(Display::start_at_depth(SCREEN.0, SCREEN.1, depth, dir).unwrap_or_else(|e| panic!("{e}")))
}

/// Starts `program` on `display` and waits for its window (both programs
/// name theirs `raytro...`).
pub fn open(display: &Display, program: &Path, args: &[&str], env: &[(&str, &str)]) -> (App, Window) {
    let app = display.launch(program, args, env).unwrap_or_else(|e| panic!("{e}"));
    let window = display.find_window("^raytro", PATIENCE).unwrap_or_else(|e| panic!("{e}; stderr: {}", app.stderr()));
    (app, window)
}

/// Starts `program` on `display` and waits for it to end by itself with
/// status 0; its stderr.
pub fn run_to_end(display: &Display, program: &Path, args: &[&str], env: &[(&str, &str)]) -> String {
    let mut app = display.launch(program, args, env).unwrap_or_else(|e| panic!("{e}"));
    let status = app.wait_exit(PATIENCE).expect("the intro did not end");
    assert!(status.success(), "{status}; stderr: {}", app.stderr());
    app.stderr()
}

/// Whether `g` covers the screen (fullscreen).
pub fn covers_screen(g: &x11::Geometry) -> bool {
    (g.x, g.y, g.width, g.height) == (0, 0, SCREEN.0, SCREEN.1)
}

/// Starts `program` with Esc and F held down before its window exists: only
/// presses made while it plays may act, so it must neither quit nor leave
/// `size`, and its window must get the focus. The program, still running.
pub fn assert_keys_held_at_launch_do_nothing(display: &Display, program: &Path, args: &[&str], size: (u32, u32), what: &str) -> (App, Window) {
    display.hold_key("Escape").unwrap();
    display.hold_key("f").unwrap();
    let mut app = display.launch(program, args, &[]).unwrap_or_else(|e| panic!("{e}"));
    let found = display.find_window("^raytro", PATIENCE);
    // Until the window has the focus, or the program has quit.
    let focused = found.as_ref().is_ok_and(|&w| {
        x11::poll(PATIENCE, || (display.focused() == Some(w) || !app.running()).then_some(())).is_some() && display.focused() == Some(w)
    });
    // Time for the presses made up on focus to arrive, and for auto-repeat.
    std::thread::sleep(Duration::from_millis(1500));
    let running = app.running();
    let geometry = found.as_ref().ok().and_then(|&w| display.geometry(w).ok());
    display.release_key("f").unwrap();
    display.release_key("Escape").unwrap();
    assert!(running, "Esc held at launch quit {what}: {:?}, stderr: {}", app.wait_exit(Duration::ZERO), app.stderr());
    let window = found.unwrap_or_else(|e| panic!("{e}; stderr: {}", app.stderr()));
    assert!(focused, "the window never got the keyboard focus");
    let g = geometry.expect("the window's geometry");
    assert_eq!((g.width, g.height), size, "F held at launch changed the window: {g:?}");
    (app, window)
}

/// A display number with no server behind it.
pub fn absent_display() -> String {
    let n = (987..)
        .find(|n| !Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() && !Path::new(&format!("/tmp/.X{n}-lock")).exists())
        .expect("some display number is free");
    format!(":{n}")
}

/// Runs `program` with no `DISPLAY` and with one that has no server: each
/// time it must exit 1 with one line on stderr, which is returned.
pub fn assert_no_display_is_one_line(program: &Path) -> Vec<String> {
    let absent = absent_display();
    let mut lines = Vec::new();
    for display in [None, Some(absent.as_str())] {
        let mut c = Command::new(program);
        c.env_remove("DISPLAY").env_remove("WAYLAND_DISPLAY").env_remove("WAYLAND_SOCKET");
        if let Some(d) = display {
            c.env("DISPLAY", d);
        }
        let out = x11::run(c, PATIENCE).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(out.status.code(), Some(1), "DISPLAY={display:?}: {}; stderr: {}", out.status, out.stderr);
        assert_eq!(out.stderr.lines().count(), 1, "DISPLAY={display:?}: one line, got: {}", out.stderr);
        lines.push(out.stderr.trim_end().to_string());
    }
    lines
}
