//! Sound out through ALSA: `libasound.so.2` is opened with `dlopen` when a
//! device is wanted and the few PCM calls used are resolved into a table, so
//! neither build needs ALSA's headers or `-dev` package, and a machine
//! without the library plays silent. The device is the user's `default` PCM
//! (which PipeWire and PulseAudio also serve), 16-bit stereo, interleaved:
//! the first [`Device`] of the sound writer.

use crate::writer::Device;
use core::ffi::{c_char, c_int, c_long, c_uint, c_ulong, c_void, CStr};
use core::ptr::null_mut;

/// Why there is no sound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SoundError {
    /// `libasound.so.2` (or one of its functions) cannot be loaded.
    NoLibrary,
    /// The default device cannot be opened: the device's reason.
    NoDevice(&'static CStr),
    /// The device refuses 16-bit stereo at the rate asked: its reason.
    Refused(&'static CStr),
    /// Writing failed and could not be recovered: the device's reason.
    Write(&'static CStr),
}

impl SoundError {
    /// What went wrong, in words, and the device's reason (empty if none).
    pub fn parts(&self) -> (&'static str, &'static [u8]) {
        match self {
            SoundError::NoLibrary => ("cannot load libasound.so.2, the ALSA library", b""),
            SoundError::NoDevice(r) => ("cannot open the sound device `default`", r.to_bytes()),
            SoundError::Refused(r) => ("the sound device refuses 16-bit stereo", r.to_bytes()),
            SoundError::Write(r) => ("the sound device failed", r.to_bytes()),
        }
    }
}

#[link(name = "c")]
unsafe extern "C" {
    fn dlopen(file: *const c_char, mode: c_int) -> *mut c_void;
    fn dlsym(lib: *mut c_void, name: *const c_char) -> *mut c_void;
}

const RTLD_NOW: c_int = 2;
// Constants of alsa/pcm.h.
const STREAM_PLAYBACK: c_int = 0;
const FORMAT_S16_LE: c_int = 2;
const ACCESS_RW_INTERLEAVED: c_int = 3;
const EAGAIN: c_long = 11;
/// What a write returns once the device has run dry (an underrun).
const EPIPE: c_long = 32;

/// libasound's error hook. It is variadic in C (`fmt, ...`); the handler
/// below takes only the fixed arguments, which on the System V ABI arrive in
/// the same registers either way, and reads none of them.
type ErrorHandler = unsafe extern "C" fn(*const c_char, c_int, *const c_char, c_int, *const c_char);

/// Declares the table of libasound functions and its loader: `dlopen` the
/// library, `dlsym` every name; None if the library or any symbol is missing.
macro_rules! library {
    ($table:ident = $file:literal { $(fn $name:ident($($arg:ty),*) -> $ret:ty;)* }) => {
        struct $table {
            $($name: unsafe extern "C" fn($($arg),*) -> $ret,)*
        }

        impl $table {
            fn load() -> Option<$table> {
                // SAFETY: a NUL-terminated name; dlopen has no other preconditions.
                let lib = unsafe { dlopen($file.as_ptr(), RTLD_NOW) };
                if lib.is_null() {
                    return None;
                }
                Some($table {
                    // SAFETY: each symbol is the C function of that name in
                    // libasound, whose prototype the table repeats.
                    $($name: unsafe {
                        let f = dlsym(lib, concat!(stringify!($name), "\0").as_ptr().cast());
                        if f.is_null() {
                            return None;
                        }
                        core::mem::transmute::<*mut c_void, unsafe extern "C" fn($($arg),*) -> $ret>(f)
                    },)*
                })
            }
        }
    };
}

library!(Alsa = c"libasound.so.2" {
    fn snd_lib_error_set_handler(Option<ErrorHandler>) -> c_int;
    fn snd_pcm_open(*mut *mut c_void, *const c_char, c_int, c_int) -> c_int;
    fn snd_pcm_set_params(*mut c_void, c_int, c_int, c_uint, c_uint, c_int, c_uint) -> c_int;
    fn snd_pcm_writei(*mut c_void, *const c_void, c_ulong) -> c_long;
    fn snd_pcm_delay(*mut c_void, *mut c_long) -> c_int;
    fn snd_pcm_recover(*mut c_void, c_int, c_int) -> c_int;
    fn snd_pcm_drain(*mut c_void) -> c_int;
    fn snd_pcm_close(*mut c_void) -> c_int;
    fn snd_strerror(c_int) -> *const c_char;
});

/// libasound would print its own diagnostics on stderr; the caller says
/// what matters in one line instead.
unsafe extern "C" fn quiet(_: *const c_char, _: c_int, _: *const c_char, _: c_int, _: *const c_char) {}

/// An open playback device.
pub struct Pcm {
    alsa: Alsa,
    handle: *mut c_void,
    underruns: u32,
}

// SAFETY: the handle is used from one thread at a time (it moves with `Pcm`).
unsafe impl Send for Pcm {}

impl Pcm {
    /// Opens the `default` device for 16-bit stereo at `rate` frames per
    /// second, with about `latency_us` microseconds of buffer.
    pub fn open(rate: u32, latency_us: u32) -> Result<Pcm, SoundError> {
        let alsa = Alsa::load().ok_or(SoundError::NoLibrary)?;
        let mut handle = null_mut();
        // SAFETY: libasound calls with valid pointers; a failed open leaves
        // no handle, a failed setup closes the one it made.
        unsafe {
            (alsa.snd_lib_error_set_handler)(Some(quiet));
            let e = (alsa.snd_pcm_open)(&mut handle, c"default".as_ptr(), STREAM_PLAYBACK, 0);
            if e < 0 {
                return Err(SoundError::NoDevice(reason(&alsa, e)));
            }
            // Resampling allowed: the server or plug layer converts if it must.
            let e = (alsa.snd_pcm_set_params)(handle, FORMAT_S16_LE, ACCESS_RW_INTERLEAVED, 2, rate, 1, latency_us);
            if e < 0 {
                (alsa.snd_pcm_close)(handle);
                return Err(SoundError::Refused(reason(&alsa, e)));
            }
        }
        Ok(Pcm { alsa, handle, underruns: 0 })
    }

    /// Writes all of `frames`, waiting while the device's buffer is full; an
    /// underrun or a suspend is recovered from and writing goes on.
    pub fn write(&mut self, mut frames: &[[i16; 2]]) -> Result<(), SoundError> {
        while !frames.is_empty() {
            // SAFETY: the pointer and count describe live interleaved frames.
            let n = unsafe { (self.alsa.snd_pcm_writei)(self.handle, frames.as_ptr().cast(), frames.len() as c_ulong) };
            if n >= 0 {
                frames = &frames[(n as usize).min(frames.len())..];
            } else if n != -EAGAIN {
                if n == -EPIPE {
                    self.underruns += 1;
                }
                // SAFETY: as above; `silent` = 1 keeps recovery off stderr.
                let e = unsafe { (self.alsa.snd_pcm_recover)(self.handle, n as c_int, 1) };
                if e < 0 {
                    return Err(SoundError::Write(reason(&self.alsa, e)));
                }
            }
        }
        Ok(())
    }

    /// How many times the device has run dry (and been restarted) so far.
    pub fn underruns(&self) -> u32 {
        self.underruns
    }

    /// Frames written but not yet heard (0 when the device cannot say, or
    /// has stopped).
    pub fn delay(&mut self) -> u64 {
        let mut frames: c_long = 0;
        // SAFETY: a valid handle and an out pointer.
        let e = unsafe { (self.alsa.snd_pcm_delay)(self.handle, &mut frames) };
        if e < 0 { 0 } else { frames.max(0) as u64 }
    }

    /// Waits until everything written has been played.
    pub fn drain(&mut self) {
        // SAFETY: a valid handle.
        unsafe { (self.alsa.snd_pcm_drain)(self.handle) };
    }
}

impl Device for Pcm {
    fn write(&mut self, frames: &[[i16; 2]]) -> Result<(), SoundError> {
        Pcm::write(self, frames)
    }
    fn delay(&mut self) -> u64 {
        Pcm::delay(self)
    }
    fn underruns(&self) -> u32 {
        Pcm::underruns(self)
    }
    fn drain(&mut self) {
        Pcm::drain(self)
    }
}

impl Drop for Pcm {
    fn drop(&mut self) {
        // SAFETY: the handle is closed once.
        unsafe { (self.alsa.snd_pcm_close)(self.handle) };
    }
}

/// ALSA's text for error `e` (a static string of libasound's).
fn reason(alsa: &Alsa, e: c_int) -> &'static CStr {
    // SAFETY: snd_strerror returns a static NUL-terminated string (or null).
    unsafe {
        let s = (alsa.snd_strerror)(e);
        if s.is_null() { c"" } else { CStr::from_ptr(s) }
    }
}
