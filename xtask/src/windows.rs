//! `cargo xtask windows`: the player for Windows, `raytro.exe`, cross-built
//! with the x86_64-pc-windows-gnu target and MinGW-w64's linker into
//! `target/x86_64-pc-windows-gnu/release/`. The two things it needs besides
//! cargo are checked first, so a missing one is one line saying how to get it.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The Rust target of the Windows build.
pub const TARGET: &str = "x86_64-pc-windows-gnu";
/// The linker that target calls by default.
const LINKER: &str = "x86_64-w64-mingw32-gcc";

/// Where the build leaves `raytro.exe`.
pub fn exe(root: &Path) -> PathBuf {
    root.join("target").join(TARGET).join("release/raytro.exe")
}

/// Builds `raytro.exe` (release); its path.
pub fn build(root: &Path) -> Result<PathBuf, String> {
    check_tools()?;
    let status = super::cargo()
        .current_dir(root)
        .args(["build", "--release", "--bin", "raytro", "--target", TARGET])
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err("building raytro.exe failed".into());
    }
    let exe = exe(root);
    let size = std::fs::metadata(&exe).map_err(|e| format!("{}: {e}", exe.display()))?.len();
    println!("{}: {size} bytes", exe.strip_prefix(root).unwrap_or(&exe).display());
    Ok(exe)
}

/// The Rust target and the MinGW linker, or a line saying how to install
/// the one missing.
fn check_tools() -> Result<(), String> {
    // Without rustup the toolchain may still carry the target: cargo says so if not.
    if let Ok(out) = Command::new("rustup").args(["target", "list", "--installed"]).output() {
        let installed = String::from_utf8_lossy(&out.stdout);
        if out.status.success() && !installed.lines().any(|l| l.trim() == TARGET) {
            return Err(format!("the Rust target {TARGET} is not installed: rustup target add {TARGET}"));
        }
    }
    if Command::new(LINKER).arg("--version").output().is_err() {
        return Err(format!("{LINKER} is not installed (Debian and Ubuntu: apt-get install gcc-mingw-w64-x86-64)"));
    }
    Ok(())
}
