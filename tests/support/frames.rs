//! What the window tests check a window by: the headless reference frame of
//! a moment, photographs of the window compared with it, and the keys and
//! the close button every program answers alike.

use super::launch::{covers_screen, PATIENCE, RAYTRO, SCREEN};
use super::x11::{self, Display, Window};
use raytro::headless::image::{compare, read_png};
use std::path::Path;
use std::process::Command;
use std::time::Duration;

/// A window must show the headless frame this closely (dB).
pub const PSNR_FLOOR: f64 = 40.0;

/// `raytro render` of `time` at `size` (plus `extra` flags): the reference.
pub fn headless(dir: &Path, name: &str, time: &str, (w, h): (u32, u32), extra: &[&str]) -> Vec<u32> {
    let out = dir.join(name);
    let mut c = Command::new(RAYTRO);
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
    display.wait_geometry(window, Duration::from_secs(5), covers_screen).unwrap_or_else(|g| panic!("{what}: F did not cover the screen: {g:?}"));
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
