//! The Windows build under Wine: `raytro.exe` as `cargo xtask windows`
//! leaves it, one Wine prefix shared by every test (made once, since
//! `wineboot` takes half a minute; kept under the test directory for the
//! next run), and sessions on it. Wine 8 lacks `bcryptprimitives.dll`, whose
//! `ProcessPrng` Rust's standard library imports (Windows 10 and 11 have
//! it): the prefix gets a stand-in built from three lines of C with MinGW,
//! for these tests only. Without Wine or the exe the tests say SKIPPED, or
//! fail under [`REQUIRE_WINE`] (CI sets it).

use super::launch::skip;
use super::x11::{self, on_path};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, MutexGuard, OnceLock};
use std::time::Duration;

/// The variable that makes a missing Wine or `raytro.exe` a failure instead
/// of a skip; `.ci/run` sets it.
pub const REQUIRE_WINE: &str = "RAYTRO_REQUIRE_WINE";
/// The Rust target of the Windows build.
pub const TARGET: &str = "x86_64-pc-windows-gnu";
/// MinGW-w64's C compiler, which links the Windows build and builds the stand-in DLL.
const MINGW_CC: &str = "x86_64-w64-mingw32-gcc";
/// A Windows program and Wine take long to start on a loaded machine.
pub const PATIENCE: Duration = Duration::from_secs(120);

/// The stand-in for the one function of `bcryptprimitives.dll` that Rust's
/// standard library calls: random bytes, from advapi32's generator.
const PRNG_C: &str = "#include <windows.h>\n#include <ntsecapi.h>\n\
BOOL WINAPI ProcessPrng(PBYTE bytes, SIZE_T n) { return RtlGenRandom(bytes, (ULONG)n); }\n";
const PRNG_DEF: &str = "LIBRARY bcryptprimitives\nEXPORTS\nProcessPrng\n";

/// Whether [`REQUIRE_WINE`] is set to anything but empty or `0`.
pub fn wine_required() -> bool {
    std::env::var_os(REQUIRE_WINE).is_some_and(|v| !v.is_empty() && v != "0")
}

/// `target/x86_64-pc-windows-gnu/release/raytro.exe`.
pub fn exe() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target").join(TARGET).join("release/raytro.exe")
}

/// Wine's programs: the loader and the server.
pub struct Wine {
    pub loader: PathBuf,
    server: PathBuf,
    pub prefix: PathBuf,
}

/// Wine sessions take turns: a session's first window decides the X display
/// of all its windows, so each test runs its own session, alone.
static TURN: Mutex<()> = Mutex::new(());

/// Made once per run of the tests.
static WINE: OnceLock<Result<Option<Wine>, String>> = OnceLock::new();

/// Wine with its prefix ready, or None (saying SKIPPED) without Wine, MinGW
/// or `raytro.exe`; under [`REQUIRE_WINE`] each of those fails the test.
pub fn wine() -> Option<&'static Wine> {
    match WINE.get_or_init(prepare) {
        Ok(Some(wine)) => Some(wine),
        Ok(None) => None,
        Err(e) => panic!("{e}"),
    }
}

fn prepare() -> Result<Option<Wine>, String> {
    let missing = |what: String| -> Result<Option<Wine>, String> {
        if wine_required() {
            return Err(format!("{REQUIRE_WINE} is set, and {what}: the Windows tests cannot run"));
        }
        skip(&what);
        Ok(None)
    };
    let Some((loader, server)) = find_wine() else { return missing("Wine (wine64) is not installed".into()) };
    if !on_path(MINGW_CC) {
        return missing(format!("{MINGW_CC} is not installed"));
    }
    if !exe().exists() {
        return missing(format!("{} is missing: build it with `cargo xtask windows`", exe().display()));
    }
    let prefix = Path::new(env!("CARGO_TARGET_TMPDIR")).join("wine-prefix");
    let wine = Wine { loader, server, prefix };
    wine.boot()?;
    Ok(Some(wine))
}

/// Debian keeps the 64-bit loader out of PATH, in /usr/lib/wine.
fn find_wine() -> Option<(PathBuf, PathBuf)> {
    let lib = Path::new("/usr/lib/wine");
    if lib.join("wine64").exists() && lib.join("wineserver").exists() {
        return Some((lib.join("wine64"), lib.join("wineserver")));
    }
    ["wine64", "wine"].into_iter().find(|w| on_path(w)).filter(|_| on_path("wineserver")).map(|w| (w.into(), "wineserver".into()))
}

impl Wine {
    /// Creates the prefix if it is not there, and puts the stand-in DLL in it.
    fn boot(&self) -> Result<(), String> {
        let system32 = self.prefix.join("drive_c/windows/system32");
        if !system32.join("kernel32.dll").exists() {
            let _ = std::fs::remove_dir_all(&self.prefix);
            let _session = self.session();
            let mut c = self.command("wineboot");
            c.arg("--init").env_remove("DISPLAY");
            let out = x11::run(c, Duration::from_secs(300))?;
            if !out.status.success() || !system32.join("kernel32.dll").exists() {
                return Err(format!("wineboot failed to make {}: {} {}", self.prefix.display(), out.status, out.stderr.trim()));
            }
        }
        let dll = system32.join("bcryptprimitives.dll");
        if !dll.exists() {
            let dir = self.prefix.join("stand-in");
            std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            std::fs::write(dir.join("prng.c"), PRNG_C).map_err(|e| e.to_string())?;
            std::fs::write(dir.join("prng.def"), PRNG_DEF).map_err(|e| e.to_string())?;
            let mut cc = Command::new(MINGW_CC);
            cc.current_dir(&dir).args(["-shared", "-O2", "-o", "bcryptprimitives.dll", "prng.c", "prng.def", "-ladvapi32"]);
            let out = x11::run(cc, Duration::from_secs(120))?;
            if !out.status.success() {
                return Err(format!("{MINGW_CC} could not build the stand-in bcryptprimitives.dll: {}", out.stderr.trim()));
            }
            std::fs::copy(dir.join("bcryptprimitives.dll"), &dll).map_err(|e| format!("{}: {e}", dll.display()))?;
        }
        Ok(())
    }

    /// `program` (a Windows program: a path or a name in the prefix) set to
    /// run in the prefix, quietly, without a display unless one is given.
    pub fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut c = Command::new(&self.loader);
        c.arg(program)
            .env("WINEPREFIX", &self.prefix)
            // Wine's own diagnostics off; no dialogs offering to install Mono or Gecko.
            .env("WINEDEBUG", "-all")
            .env("WINEDLLOVERRIDES", "mscoree,mshtml=")
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY");
        c
    }

    /// `raytro.exe` with `args`.
    pub fn raytro(&self, args: &[&str]) -> Command {
        let mut c = self.command(exe());
        c.args(args);
        c
    }

    /// Takes this test's turn and starts a session: every Wine process in
    /// the prefix is ended when it is dropped.
    pub fn session(&self) -> Session<'_> {
        let turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
        let session = Session { wine: self, _turn: turn };
        session.end();
        // Wine's first process in a prefix also starts its services; run a
        // trivial one first, so the program under test starts in a Wine that
        // is up (a raytro.exe started while they came up under load once saw
        // Wine's own page fault).
        let mut up = self.command("cmd");
        up.args(["/c", "exit"]);
        let _ = x11::run(up, Duration::from_secs(60));
        session
    }
}

/// One test's run of Wine; ends every process of the prefix on drop.
pub struct Session<'a> {
    wine: &'a Wine,
    _turn: MutexGuard<'static, ()>,
}

impl Session<'_> {
    fn end(&self) {
        let mut kill = Command::new(&self.wine.server);
        kill.arg("-k").env("WINEPREFIX", &self.wine.prefix);
        let _ = x11::run(kill, Duration::from_secs(30));
        let mut wait = Command::new(&self.wine.server);
        wait.arg("-w").env("WINEPREFIX", &self.wine.prefix);
        let _ = x11::run(wait, Duration::from_secs(30));
    }
}

impl Drop for Session<'_> {
    fn drop(&mut self) {
        self.end();
    }
}
