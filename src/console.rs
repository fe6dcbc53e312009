//! The Windows build is a GUI program, so a double click opens no console
//! window; run from a terminal it attaches to that terminal's console, so
//! `raytro.exe render …`, `--help` and errors still print there. Output
//! already redirected (a pipe, a file) is left as it is.

use windows_sys::Win32::Foundation::{GENERIC_READ, GENERIC_WRITE, HANDLE, INVALID_HANDLE_VALUE};
use windows_sys::Win32::Storage::FileSystem::{CreateFileW, FILE_SHARE_READ, FILE_SHARE_WRITE, OPEN_EXISTING};
use windows_sys::Win32::System::Console::{AttachConsole, GetStdHandle, SetStdHandle, ATTACH_PARENT_PROCESS, STD_ERROR_HANDLE, STD_HANDLE, STD_OUTPUT_HANDLE};

/// Attaches to the parent's console, if there is one, and points stdout and
/// stderr at it where they lead nowhere.
pub fn attach() {
    let missing = |which: STD_HANDLE| {
        // SAFETY: GetStdHandle only reads the process's handle table.
        let h = unsafe { GetStdHandle(which) };
        h.is_null() || h == INVALID_HANDLE_VALUE
    };
    let (out, err) = (missing(STD_OUTPUT_HANDLE), missing(STD_ERROR_HANDLE));
    // SAFETY: attaching has no preconditions; it fails when the parent has no console.
    if !(out || err) || unsafe { AttachConsole(ATTACH_PARENT_PROCESS) } == 0 {
        return;
    }
    let name: Vec<u16> = "CONOUT$\0".encode_utf16().collect();
    // SAFETY: a NUL-terminated name; the handle is kept for the process's life.
    let console: HANDLE = unsafe {
        CreateFileW(name.as_ptr(), GENERIC_READ | GENERIC_WRITE, FILE_SHARE_READ | FILE_SHARE_WRITE, std::ptr::null(), OPEN_EXISTING, 0, std::ptr::null_mut())
    };
    if console == INVALID_HANDLE_VALUE {
        return;
    }
    for (which, missing) in [(STD_OUTPUT_HANDLE, out), (STD_ERROR_HANDLE, err)] {
        if missing {
            // SAFETY: a valid handle, set before any other thread exists.
            unsafe { SetStdHandle(which, console) };
        }
    }
}
