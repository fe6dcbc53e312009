//! The Windows build, `raytro.exe` (`cargo xtask windows`), under Wine on
//! Xvfb with openbox: `render` gives the Linux build's pixels and soundtrack
//! byte for byte; `--help` and bad input print as on Linux (one line, exit
//! 2) although it is a GUI program; the player's window shows the intro, F
//! and W switch fullscreen, Esc quits with 0; and the sound it plays through
//! waveOut, which Wine hands to ALSA, is captured by ALSA's `file` plugin and
//! must be the soundtrack from `--start` to the end, every frame in order.
//! Without Wine, MinGW or the exe these tests say SKIPPED, or fail under
//! `RAYTRO_REQUIRE_WINE` (CI).

mod support;

use raytro::headless::image::read_png;
use raytro_synth::RATE;
use std::path::Path;
use std::process::Command;
use support::frames::{assert_escape_quits, assert_fullscreen_and_back, assert_shows};
use support::launch::{display, open, RAYTRO};
use support::wine::{exe, wine, Wine, PATIENCE};
use support::x11::{self, Display};

fn scratch(test: &str) -> std::path::PathBuf {
    support::launch::scratch(&format!("windows-{test}"))
}

/// Runs `command` in `dir` to its end; its output.
fn run_in(mut command: Command, dir: &Path) -> x11::Output {
    command.current_dir(dir);
    x11::run(command, PATIENCE).unwrap_or_else(|e| panic!("{e}"))
}

/// The Linux build with `args`, in `dir`.
fn linux(dir: &Path, args: &[&str]) -> x11::Output {
    let mut c = Command::new(RAYTRO);
    c.args(args).env_remove("DISPLAY").env_remove("WAYLAND_DISPLAY");
    run_in(c, dir)
}

/// The processor Wine tells Windows programs it has.
fn processor(wine: &Wine) -> String {
    let mut c = wine.command("cmd");
    c.args(["/c", "echo", "%PROCESSOR_IDENTIFIER%"]);
    x11::run(c, PATIENCE).map(|o| o.stdout.trim().to_string()).unwrap_or_default()
}

#[test]
fn render_gives_the_linux_pixels_and_soundtrack_byte_for_byte() {
    let Some(wine) = wine() else { return };
    let _session = wine.session();
    let dir = scratch("render");
    // Wine runs the program on this CPU and asks the OS nothing for cpuid:
    // raytro.exe's tracer picks the instruction set this process does.
    eprintln!("Wine reports: {}; tracer ISA {}", processor(wine), raytro::engine::Isa::detect().name());
    let cases: [(&str, &str, &[&str]); 5] = [
        ("4", "640x360", &[]),
        ("20", "320x180", &[]),
        ("60.05", "333x187", &[]),
        ("85", "1280x720", &[]),
        ("33", "160x90", &["--reference"]),
    ];
    for (time, size, extra) in cases {
        let name = |os: &str| format!("{os}-{time}-{size}.png");
        fn args<'a>(time: &'a str, size: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
            [&["render", "--time", time, "--size", size, "--out", out][..], extra].concat()
        }
        let (linux_png, windows_png) = (name("linux"), name("windows"));
        let l = linux(&dir, &args(time, size, &linux_png, extra));
        assert!(l.status.success(), "Linux render: {}", l.stderr);
        let w = run_in(wine.raytro(&args(time, size, &windows_png, extra)), &dir);
        assert!(w.status.success(), "raytro.exe render {time} {size}: {}; stderr: {}", w.status, w.stderr);
        assert_eq!(w.stderr, "", "a clean render prints nothing");
        let (a, b) = (read_png(&dir.join(name("linux"))).unwrap(), read_png(&dir.join(name("windows"))).unwrap());
        assert_eq!((a.1, a.2), (b.1, b.2), "{time} {size}: sizes differ");
        let differ = a.0.iter().zip(&b.0).filter(|(x, y)| x != y).count();
        assert_eq!(differ, 0, "{time} {size} {extra:?}: {differ} pixels differ from the Linux build's");
        eprintln!("{time} s at {size} {extra:?}: the same pixels");
    }
    let l = linux(&dir, &["render", "--audio", "linux.wav"]);
    assert!(l.status.success(), "Linux render --audio: {}", l.stderr);
    let w = run_in(wine.raytro(&["render", "--audio", "windows.wav"]), &dir);
    assert!(w.status.success(), "raytro.exe render --audio: {}", w.stderr);
    let (a, b) = (std::fs::read(dir.join("linux.wav")).unwrap(), std::fs::read(dir.join("windows.wav")).unwrap());
    assert!(a.len() > 44 && a == b, "the soundtracks differ ({} and {} bytes)", a.len(), b.len());
}

#[test]
fn help_and_bad_input_print_as_on_linux() {
    let Some(wine) = wine() else { return };
    let _session = wine.session();
    let dir = scratch("cli");
    let cases: [&[&str]; 7] = [
        &["--help"],
        &["--version"],
        &["--frobnicate"],
        &["--size", "0x720"],
        &["render", "--out", "x.png", "--size", "100000x100000"],
        &["render", "--out", "x.png", "--time", "1e30"],
        &["dance"],
    ];
    for args in cases {
        let (l, w) = (linux(&dir, args), run_in(wine.raytro(args), &dir));
        assert_eq!(w.status.code(), l.status.code(), "{args:?}: status; stderr: {}", w.stderr);
        assert_eq!(w.stdout, l.stdout, "{args:?}: stdout");
        assert_eq!(w.stderr, l.stderr, "{args:?}: stderr");
        if l.status.code() == Some(2) {
            assert_eq!(w.stderr.lines().count(), 1, "{args:?}: one line: {}", w.stderr);
        } else {
            assert!(w.status.success() && w.stdout.starts_with("raytro"), "{args:?}: {}", w.stdout);
        }
    }
    assert!(!dir.join("x.png").exists(), "nothing was written");
}

/// The environment of `raytro.exe` in the player tests (the display is
/// added by the harness); `HOME` holds the ALSA settings Wine reads.
fn wine_env<'a>(wine: &'a Wine, home: &'a Path) -> Vec<(&'a str, &'a str)> {
    let prefix = wine.prefix.to_str().unwrap();
    vec![("WINEPREFIX", prefix), ("WINEDEBUG", "-all"), ("WINEDLLOVERRIDES", "mscoree,mshtml="), ("HOME", home.to_str().unwrap())]
}

/// A HOME whose `.asoundrc` makes ALSA's default device write what it
/// plays to `capture.raw` (raw 16-bit frames).
fn capturing_home(dir: &Path) -> std::path::PathBuf {
    let home = dir.join("home");
    std::fs::create_dir_all(&home).unwrap();
    let rc = format!("pcm.!default {{ type file; slave.pcm \"null\"; file \"{}\"; format \"raw\" }}\n", home.join("capture.raw").display());
    std::fs::write(home.join(".asoundrc"), rc).unwrap();
    home
}

/// Starts `raytro.exe` with `args` on `display`: the app and its window.
fn open_exe(display: &Display, wine: &Wine, args: &[&str], env: &[(&str, &str)]) -> (x11::App, x11::Window) {
    let exe = exe();
    let args = [&[exe.to_str().unwrap()][..], args].concat();
    open(display, &wine.loader, &args, env)
}

/// Runs `raytro.exe` with `args` on `display` until it ends by itself; its
/// exit status must be 0; its stderr.
fn run_exe(display: &Display, wine: &Wine, args: &[&str], env: &[(&str, &str)]) -> String {
    let exe = exe();
    let args = [&[exe.to_str().unwrap()][..], args].concat();
    let mut app = display.launch(&wine.loader, &args, env).unwrap_or_else(|e| panic!("{e}"));
    let status = app.wait_exit(PATIENCE).expect("raytro.exe did not end");
    assert!(status.success(), "{status}; stderr: {}", app.stderr());
    app.stderr()
}

#[test]
fn player_shows_the_intro_switches_fullscreen_plays_its_sound_and_quits() {
    let Some(wine) = wine() else { return };
    let dir = scratch("player");
    let Some(display) = display(&dir) else { return };
    let _session = wine.session();
    let home = capturing_home(&dir);
    let env = wine_env(wine, &home);

    // A held frame (silent): the Linux render's picture, F and W, Esc.
    let (mut app, window) = open_exe(&display, wine, &["--hold", "4", "--size", "640x360"], &env);
    assert_shows(&display, window, &dir, "4", (640, 360), "raytro.exe's held frame");
    assert_fullscreen_and_back(&display, window, &dir, "4", (640, 360), "raytro.exe's held frame");
    assert_escape_quits(&display, window, &mut app);
    assert_eq!(app.stderr(), "", "a clean run prints nothing");

    assert!(!home.join("capture.raw").exists(), "a held frame opened the sound device");

    // --mute: no sound is opened.
    let stderr = run_exe(&display, wine, &["--mute", "--start", "95", "--size", "320x180"], &env);
    assert_eq!(stderr, "", "--mute prints nothing");
    assert!(!home.join("capture.raw").exists(), "--mute opened the sound device");

    // The last seconds with sound, to the end.
    let start = 92.0;
    let stderr = run_exe(&display, wine, &["--start", "92", "--size", "320x180"], &env);
    assert_eq!(stderr, "", "a run with sound prints nothing");
    let track = soundtrack(&dir);
    let capture = raw(&std::fs::read(home.join("capture.raw")).expect("nothing was played"));
    assert_plays_in_order_to_the_end(&track, &capture, start);

    // Without a sound driver: one line, and the intro plays silent to its end.
    let env = [&env[..], &[("WINEDLLOVERRIDES", "mscoree,mshtml=;winealsa.drv=d")]].concat();
    let stderr = run_exe(&display, wine, &["--start", "95", "--size", "320x180"], &env);
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(stderr.starts_with("raytro: no sound: ") && stderr.ends_with("playing silent\n"), "{stderr}");
}

type Frame = [i16; 2];

fn raw(bytes: &[u8]) -> Vec<Frame> {
    bytes.chunks_exact(4).map(|f| [i16::from_le_bytes([f[0], f[1]]), i16::from_le_bytes([f[2], f[3]])]).collect()
}

/// The Linux build's `render --audio`, as frames.
fn soundtrack(dir: &Path) -> Vec<Frame> {
    let out = linux(dir, &["render", "--audio", "track.wav"]);
    assert!(out.status.success(), "render --audio: {}", out.stderr);
    raw(&std::fs::read(dir.join("track.wav")).unwrap()[44..])
}

/// Asserts that `capture` is `track` from `start` seconds (or at most 0.1 s
/// after) to its end, every frame in order, where Wine may have put runs of
/// silence between them. Wine's mixer runs at the device's 48 kHz and 16
/// bits here, so the frames arrive as written, not resampled. The runs of
/// silence are Wine's: ALSA's `null` device takes sound as fast as it comes,
/// so Wine's clock runs ahead of real time and its queue sometimes finds
/// nothing to send; it then sends a period of silence and goes on where it
/// was. Music lost, repeated or changed fails.
fn assert_plays_in_order_to_the_end(track: &[Frame], capture: &[Frame], start: f32) {
    let lead = capture.iter().take_while(|f| **f == [0, 0]).count();
    let key = &capture[lead..(lead + 4800).min(capture.len())];
    assert!(key.len() == 4800 && key.iter().any(|f| *f != [0, 0]), "less than 0.1 s of sound was captured ({} frames)", capture.len());
    let from = (start * RATE as f32) as usize;
    let at = (from..from + RATE as usize / 10).find(|&i| track[i..].starts_with(key));
    let at = at.unwrap_or_else(|| panic!("the first captured 0.1 s of sound is not the soundtrack within 0.1 s of --start {start}"));
    let (mut t, mut c, mut gaps, mut silence) = (at, lead, 0, 0);
    while t < track.len() && c < capture.len() {
        if capture[c] == track[t] {
            t += 1;
            c += 1;
        } else if capture[c] == [0, 0] {
            let run = capture[c..].iter().take_while(|f| **f == [0, 0]).count();
            gaps += 1;
            silence += run;
            c += run;
        } else {
            panic!("the capture leaves the soundtrack {:.3} s after --start ({gaps} runs of silence before)", (t - from) as f32 / RATE as f32);
        }
    }
    let seconds = |n: usize| n as f32 / RATE as f32;
    eprintln!(
        "raytro.exe: sound from {:.4} s to the end ({:.3} s), in order; Wine added {gaps} runs of silence, {:.3} s in all",
        seconds(at),
        seconds(t - at),
        seconds(silence)
    );
    assert_eq!(t, track.len(), "the capture ends {:.3} s before the intro does", seconds(track.len() - t));
    assert!(capture[c..].iter().all(|f| *f == [0, 0]), "sound after the intro's end");
    assert!(silence < 2 * RATE as usize, "Wine added {:.2} s of silence: is the player starving its device?", seconds(silence));
}
