//! A display for window tests: Xvfb with openbox, a program under test on it,
//! and xdotool, xwininfo and ImageMagick's `import` to find its window,
//! measure it, photograph it and type into it. Standard library only, so any
//! crate's tests can include it (`#[path = ".../x11.rs"] mod x11;`). Every
//! wait has a timeout, and whatever it starts is killed on drop, even when
//! an assertion fails half-way.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{mpsc, Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

/// Tools the harness runs; each must be on PATH.
pub const TOOLS: [&str; 5] = ["Xvfb", "openbox", "xdotool", "xwininfo", "import"];

/// Whether `program` is an executable file on PATH.
pub fn on_path(program: &str) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::env::var_os("PATH").is_some_and(|paths| {
        std::env::split_paths(&paths).any(|dir| {
            std::fs::metadata(dir.join(program)).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        })
    })
}

/// The tools of [`TOOLS`] that are missing.
pub fn missing_tools() -> Vec<&'static str> {
    TOOLS.into_iter().filter(|t| !on_path(t)).collect()
}

/// Output of a finished command.
pub struct Output {
    pub status: ExitStatus,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `command` to its end, killing it after `timeout`.
pub fn run(mut command: Command, timeout: Duration) -> Result<Output, String> {
    let what = format!("{command:?}");
    let mut child = command
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {what}: {e}"))?;
    let stdout = drain(child.stdout.take());
    let stderr = drain(child.stderr.take());
    let status = wait_for(&mut child, timeout);
    let Some(status) = status else {
        let _ = child.kill();
        let _ = child.wait();
        return Err(format!("{what} did not finish within {timeout:?}"));
    };
    let text = |rx: mpsc::Receiver<String>| rx.recv_timeout(Duration::from_secs(5)).unwrap_or_default();
    Ok(Output { status, stdout: text(stdout), stderr: text(stderr) })
}

/// Reads a pipe to its end on a thread; the text arrives on the channel.
fn drain(pipe: Option<impl Read + Send + 'static>) -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    if let Some(mut pipe) = pipe {
        thread::spawn(move || {
            let mut bytes = Vec::new();
            let _ = pipe.read_to_end(&mut bytes);
            let _ = tx.send(String::from_utf8_lossy(&bytes).into_owned());
        });
    }
    rx
}

/// The child's exit status, or None if it still runs after `timeout`.
fn wait_for(child: &mut Child, timeout: Duration) -> Option<ExitStatus> {
    let end = Instant::now() + timeout;
    loop {
        if let Ok(Some(status)) = child.try_wait() {
            return Some(status);
        }
        if Instant::now() >= end {
            return None;
        }
        thread::sleep(Duration::from_millis(20));
    }
}

/// Polls `probe` every 100 ms until it gives a value or `timeout` passes.
pub fn poll<T>(timeout: Duration, mut probe: impl FnMut() -> Option<T>) -> Option<T> {
    let end = Instant::now() + timeout;
    loop {
        if let Some(v) = probe() {
            return Some(v);
        }
        if Instant::now() >= end {
            return None;
        }
        thread::sleep(Duration::from_millis(100));
    }
}

/// A process that is killed when dropped.
struct Guard(Child);

impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// An X window by id.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window(pub u64);

/// A window's client area on the screen, pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Geometry {
    pub x: i32,
    pub y: i32,
    pub width: u32,
    pub height: u32,
}

/// Openbox settings of the tests: Alt+F4 closes the focused window the way
/// its close button does (WM_DELETE_WINDOW), whatever the system's rc.xml says.
const OPENBOX_RC: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<openbox_config xmlns="http://openbox.org/3.4/rc">
  <keyboard>
    <keybind key="A-F4"><action name="Close"/></keybind>
  </keyboard>
</openbox_config>
"#;

/// A virtual screen with a window manager. The window manager is dropped
/// (killed) before the X server.
pub struct Display {
    wm: Guard,
    _xvfb: Guard,
    number: u32,
    pub width: u32,
    pub height: u32,
}

impl Display {
    /// Starts Xvfb on a free display of `width × height` (24 bits), then
    /// openbox on it; returns once both accept work. `scratch` is a directory
    /// for the window manager's settings.
    pub fn start(width: u32, height: u32, scratch: &Path) -> Result<Display, String> {
        Display::start_at_depth(width, height, 24, scratch)
    }

    /// As [`Display::start`], with a screen of `depth` bits per pixel.
    pub fn start_at_depth(width: u32, height: u32, depth: u32, scratch: &Path) -> Result<Display, String> {
        // `-displayfd 1`: Xvfb picks a free display itself and writes its
        // number to stdout once it accepts connections.
        let mut xvfb = Command::new("Xvfb");
        xvfb.args(["-displayfd", "1", "-screen", "0", &format!("{width}x{height}x{depth}"), "-nolisten", "tcp", "-noreset"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null());
        let mut child = xvfb.spawn().map_err(|e| format!("cannot start Xvfb: {e}"))?;
        let stdout = child.stdout.take();
        let xvfb = Guard(child);
        let (tx, rx) = mpsc::channel();
        if let Some(stdout) = stdout {
            thread::spawn(move || {
                let mut line = String::new();
                let _ = BufReader::new(stdout).read_line(&mut line);
                let _ = tx.send(line);
            });
        }
        let line = rx.recv_timeout(Duration::from_secs(20)).map_err(|_| "Xvfb did not report a display within 20 s".to_string())?;
        let number: u32 = line.trim().parse().map_err(|_| format!("Xvfb reported `{}` instead of a display number", line.trim()))?;

        std::fs::create_dir_all(scratch).map_err(|e| format!("{}: {e}", scratch.display()))?;
        let rc = scratch.join(format!("openbox-rc-{number}.xml"));
        std::fs::write(&rc, OPENBOX_RC).map_err(|e| format!("{}: {e}", rc.display()))?;
        let mut openbox = Command::new("openbox");
        openbox
            .args(["--sm-disable", "--config-file"])
            .arg(&rc)
            .env("DISPLAY", format!(":{number}"))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        let wm = Guard(openbox.spawn().map_err(|e| format!("cannot start openbox: {e}"))?);
        let display = Display { wm, _xvfb: xvfb, number, width, height };
        // An EWMH window manager announces itself on the root window.
        poll(Duration::from_secs(20), || {
            let mut xprop = display.command("xprop");
            xprop.args(["-root", "_NET_SUPPORTING_WM_CHECK"]);
            run(xprop, Duration::from_secs(5)).ok().filter(|o| o.stdout.contains("window id")).map(|_| ())
        })
        .ok_or("openbox did not take the screen within 20 s")?;
        Ok(display)
    }

    /// The display's name, as DISPLAY holds it.
    pub fn name(&self) -> String {
        format!(":{}", self.number)
    }

    /// `program` set to run on this display (and no other).
    pub fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut c = Command::new(program);
        c.env("DISPLAY", self.name()).env_remove("WAYLAND_DISPLAY").env_remove("WAYLAND_SOCKET");
        c
    }

    /// Starts `program` with `args` (and `env`) on this display; its stderr is collected.
    pub fn launch(&self, program: &Path, args: &[&str], env: &[(&str, &str)]) -> Result<App, String> {
        let mut c = self.command(program);
        c.args(args).envs(env.iter().copied()).stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::piped());
        App::spawn(c)
    }

    /// Runs an X tool on this display, failing on a non-zero status.
    fn tool(&self, program: &str, args: &[&str]) -> Result<String, String> {
        let mut c = self.command(program);
        c.args(args);
        let out = run(c, Duration::from_secs(20))?;
        if !out.status.success() {
            return Err(format!("{program} {}: {} {}", args.join(" "), out.status, out.stderr.trim()));
        }
        Ok(out.stdout)
    }

    /// The first visible window whose name matches `pattern` (a regular
    /// expression, as xdotool takes it), once there is one.
    pub fn find_window(&self, pattern: &str, timeout: Duration) -> Result<Window, String> {
        poll(timeout, || {
            let out = self.tool("xdotool", &["search", "--onlyvisible", "--name", pattern]).ok()?;
            out.lines().find_map(|l| l.trim().parse().ok()).map(Window)
        })
        .ok_or_else(|| format!("no window named `{pattern}` appeared within {timeout:?}"))
    }

    /// Where `window`'s client area is on the screen.
    pub fn geometry(&self, window: Window) -> Result<Geometry, String> {
        let out = self.tool("xwininfo", &["-id", &window.0.to_string()])?;
        let field = |name: &str| -> Result<i64, String> {
            out.lines()
                .find_map(|l| l.trim().strip_prefix(name)?.trim().parse().ok())
                .ok_or_else(|| format!("xwininfo gave no `{name}`: {out}"))
        };
        Ok(Geometry {
            x: field("Absolute upper-left X:")? as i32,
            y: field("Absolute upper-left Y:")? as i32,
            width: field("Width:")? as u32,
            height: field("Height:")? as u32,
        })
    }

    /// Polls `window`'s geometry until `wanted` holds; the last one seen either way.
    pub fn wait_geometry(&self, window: Window, timeout: Duration, wanted: impl Fn(&Geometry) -> bool) -> Result<Geometry, Geometry> {
        let mut last = None;
        poll(timeout, || {
            let g = self.geometry(window).ok()?;
            last = Some(g);
            wanted(&g).then_some(g)
        })
        .ok_or(last.unwrap_or(Geometry { x: 0, y: 0, width: 0, height: 0 }))
    }

    /// Writes the screen's pixels inside `area` to `out` as an 8-bit RGB PNG.
    pub fn screenshot(&self, area: Geometry, out: &Path) -> Result<(), String> {
        let crop = format!("{}x{}+{}+{}", area.width, area.height, area.x, area.y);
        let target = format!("PNG24:{}", out.display());
        self.tool("import", &["-window", "root", "-crop", &crop, "+repage", &target]).map(|_| ())
    }

    /// Presses and releases key `key` (an X keysym name such as `f` or
    /// `Escape`) in `window`. The release may find the window gone when the
    /// press closed it; that is not an error.
    pub fn key(&self, window: Window, key: &str) -> Result<(), String> {
        let id = window.0.to_string();
        self.tool("xdotool", &["keydown", "--window", &id, key])?;
        let _ = self.tool("xdotool", &["keyup", "--window", &id, key]);
        Ok(())
    }

    /// Holds key `key` down on the keyboard (no window: whichever has the
    /// focus, if any), until [`Display::release_key`].
    pub fn hold_key(&self, key: &str) -> Result<(), String> {
        self.tool("xdotool", &["keydown", key]).map(|_| ())
    }

    /// `xprop`'s line for property `name` of `window`, such as
    /// `WM_CLASS(STRING) = "raytro", "raytro"`.
    pub fn property(&self, window: Window, name: &str) -> Result<String, String> {
        self.tool("xprop", &["-id", &window.0.to_string(), name]).map(|out| out.trim().to_string())
    }

    /// The window that has the keyboard focus, if any.
    pub fn focused(&self) -> Option<Window> {
        self.tool("xdotool", &["getwindowfocus"]).ok()?.trim().parse().ok().map(Window)
    }

    /// Lets go of a key held with [`Display::hold_key`].
    pub fn release_key(&self, key: &str) -> Result<(), String> {
        self.tool("xdotool", &["keyup", key]).map(|_| ())
    }

    /// Asks the window manager to close `window`, as its close button does:
    /// openbox sends WM_DELETE_WINDOW. (`xdotool windowclose` destroys the
    /// window instead, and `windowkill` kills the client: neither is the
    /// close button.)
    pub fn close(&self, window: Window) -> Result<(), String> {
        self.tool("xdotool", &["windowactivate", "--sync", &window.0.to_string()])?;
        self.tool("xdotool", &["key", "alt+F4"]).map(|_| ())
    }

    /// Asks for `window`'s client area to be `width × height`.
    pub fn resize(&self, window: Window, width: u32, height: u32) -> Result<(), String> {
        self.tool("xdotool", &["windowsize", "--sync", &window.0.to_string(), &width.to_string(), &height.to_string()]).map(|_| ())
    }

    /// Iconifies `window`.
    pub fn minimise(&self, window: Window) -> Result<(), String> {
        self.tool("xdotool", &["windowminimize", "--sync", &window.0.to_string()]).map(|_| ())
    }

    /// Maps and raises `window` again.
    pub fn restore(&self, window: Window) -> Result<(), String> {
        self.tool("xdotool", &["windowactivate", "--sync", &window.0.to_string()]).map(|_| ())
    }
}

/// A program under test, killed when dropped; its stderr is collected as it
/// comes.
pub struct App {
    child: Guard,
    stderr: Arc<Mutex<String>>,
}

impl App {
    fn spawn(mut command: Command) -> Result<App, String> {
        let mut child = command.spawn().map_err(|e| format!("cannot start {command:?}: {e}"))?;
        let stderr = Arc::new(Mutex::new(String::new()));
        if let Some(pipe) = child.stderr.take() {
            let sink = stderr.clone();
            thread::spawn(move || {
                for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                    let mut s = sink.lock().unwrap_or_else(|e| e.into_inner());
                    s.push_str(&line);
                    s.push('\n');
                }
            });
        }
        Ok(App { child: Guard(child), stderr })
    }

    pub fn id(&self) -> u32 {
        self.child.0.id()
    }

    /// Everything the program wrote to stderr so far.
    pub fn stderr(&self) -> String {
        self.stderr.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// Waits until stderr holds `needle`; whether it did within `timeout`.
    pub fn wait_stderr(&self, needle: &str, timeout: Duration) -> bool {
        poll(timeout, || self.stderr().contains(needle).then_some(())).is_some()
    }

    /// Whether the program is still running.
    pub fn running(&mut self) -> bool {
        matches!(self.child.0.try_wait(), Ok(None))
    }

    /// The exit status, if the program ends within `timeout`.
    pub fn wait_exit(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let status = wait_for(&mut self.child.0, timeout);
        if status.is_some() {
            // Let the reader thread take the last lines.
            poll(Duration::from_secs(2), || Arc::strong_count(&self.stderr).eq(&1).then_some(()));
        }
        status
    }
}

/// A fresh directory for one test's files, under `base`; kept afterwards
/// for inspection.
pub fn test_dir(base: &Path, name: &str) -> PathBuf {
    let dir = base.join(name);
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::create_dir_all(&dir);
    dir
}
