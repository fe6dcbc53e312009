//! The C library, declared by hand: only the calls this build makes, with
//! thin wrappers for output, exit, memory and the clock. No `libc` crate and
//! no std: everything here links against the system's shared libc.

use core::ffi::{c_char, c_int, c_long, c_ulong, c_void};
use core::ops::{Deref, DerefMut};
use core::ptr::null_mut;

#[repr(C)]
pub struct Timespec {
    pub sec: i64,
    pub nsec: i64,
}

pub const RTLD_NOW: c_int = 2;
pub const IPC_PRIVATE: c_int = 0;
pub const IPC_CREAT: c_int = 0o1000;
pub const IPC_RMID: c_int = 0;
const CLOCK_MONOTONIC: c_int = 1;
const TIMER_ABSTIME: c_int = 1;
const SC_NPROCESSORS_ONLN: c_int = 84;
const SYS_FUTEX: c_long = 202;
const FUTEX_WAIT_PRIVATE: c_int = 128;
const FUTEX_WAKE_PRIVATE: c_int = 129;

#[link(name = "c")]
unsafe extern "C" {
    fn write(fd: c_int, buf: *const c_void, n: usize) -> isize;
    #[link_name = "exit"]
    fn c_exit(code: c_int) -> !;
    pub fn abort() -> !;
    fn posix_memalign(out: *mut *mut c_void, align: usize, size: usize) -> c_int;
    fn free(p: *mut c_void);
    pub fn getenv(name: *const c_char) -> *const c_char;
    pub fn getpid() -> c_int;
    fn sysconf(name: c_int) -> c_long;
    fn clock_gettime(clock: c_int, ts: *mut Timespec) -> c_int;
    fn clock_nanosleep(clock: c_int, flags: c_int, at: *const Timespec, left: *mut Timespec) -> c_int;
    fn nanosleep(duration: *const Timespec, left: *mut Timespec) -> c_int;
    fn syscall(n: c_long, ...) -> c_long;
    pub fn pthread_create(
        thread: *mut c_ulong,
        attr: *const c_void,
        start: extern "C" fn(*mut c_void) -> *mut c_void,
        arg: *mut c_void,
    ) -> c_int;
    pub fn dlopen(file: *const c_char, mode: c_int) -> *mut c_void;
    pub fn dlsym(lib: *mut c_void, name: *const c_char) -> *mut c_void;
    pub fn shmget(key: c_int, size: usize, flags: c_int) -> c_int;
    pub fn shmat(id: c_int, addr: *const c_void, flags: c_int) -> *mut c_void;
    pub fn shmdt(addr: *const c_void) -> c_int;
    pub fn shmctl(id: c_int, cmd: c_int, buf: *mut c_void) -> c_int;
}

/// Writes all of `bytes` to file descriptor `fd`; false if it cannot.
pub fn write_all(fd: c_int, mut bytes: &[u8]) -> bool {
    while !bytes.is_empty() {
        // SAFETY: the pointer and length come from a live slice.
        let n = unsafe { write(fd, bytes.as_ptr().cast(), bytes.len()) };
        if n <= 0 {
            return false;
        }
        bytes = &bytes[n as usize..];
    }
    true
}

/// A one-line message in pieces (unused ones empty): no formatting needed.
pub type Message = [&'static [u8]; 4];

/// Writes `raytro-64k: ` and `parts` as one line on stderr, in one write so
/// that it is not interleaved (it is cut at 255 bytes).
pub fn say(parts: &[&[u8]]) {
    let mut line = [0u8; 256];
    let mut n = 0;
    for part in [b"raytro-64k: " as &[u8]].iter().chain(parts) {
        for &b in part.iter() {
            if n < line.len() - 1 {
                line[n] = b;
                n += 1;
            }
        }
    }
    line[n] = b'\n';
    write_all(2, &line[..=n]);
}

/// Says `parts` and exits with `code`.
pub fn fail(code: i32, parts: &[&[u8]]) -> ! {
    say(parts);
    exit(code)
}

pub fn exit(code: i32) -> ! {
    // SAFETY: exit has no preconditions.
    unsafe { c_exit(code) }
}

/// Decimal digits of `n`, written at the end of `buf`.
pub fn decimal(mut n: u32, buf: &mut [u8; 10]) -> &[u8] {
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            return &buf[i..];
        }
    }
}

/// Seconds on the monotonic clock, from an arbitrary origin.
pub fn now() -> f64 {
    now_ns() as f64 * 1e-9
}

/// Nanoseconds on the monotonic clock of [`now`].
pub fn now_ns() -> u64 {
    let mut ts = Timespec { sec: 0, nsec: 0 };
    // SAFETY: `ts` is a valid timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { clock_gettime(CLOCK_MONOTONIC, &mut ts) };
    ts.sec as u64 * 1_000_000_000 + ts.nsec as u64
}

/// Sleeps until `at_ns` on the clock of [`now_ns`]; returns at once if it is past.
pub fn sleep_until(at_ns: u64) {
    let ts = Timespec { sec: (at_ns / 1_000_000_000) as i64, nsec: (at_ns % 1_000_000_000) as i64 };
    // SAFETY: `ts` is a valid timespec; a signal may end the sleep early,
    // which only shows the next frame sooner.
    unsafe { clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, null_mut()) };
}

/// Sleeps for about `seconds` (less if a signal comes).
pub fn sleep(seconds: f64) {
    let sec = seconds as i64;
    let ts = Timespec { sec, nsec: ((seconds - sec as f64) * 1e9) as i64 };
    // SAFETY: a valid timespec; the time left is not wanted.
    unsafe { nanosleep(&ts, null_mut()) };
}

/// Number of online CPUs, at least 1.
pub fn cpus() -> u32 {
    // SAFETY: sysconf has no preconditions.
    (unsafe { sysconf(SC_NPROCESSORS_ONLN) }).clamp(1, 1024) as u32
}

/// Sleeps while `*word == expected` (or until woken; spurious wake-ups happen).
pub fn futex_wait(word: &core::sync::atomic::AtomicU32, expected: u32) {
    // SAFETY: the address is a live, aligned 32-bit atomic.
    unsafe { syscall(SYS_FUTEX, word.as_ptr(), FUTEX_WAIT_PRIVATE, expected, null_mut::<c_void>()) };
}

/// Wakes every thread sleeping on `word`.
pub fn futex_wake(word: &core::sync::atomic::AtomicU32) {
    // SAFETY: as for `futex_wait`.
    unsafe { syscall(SYS_FUTEX, word.as_ptr(), FUTEX_WAKE_PRIVATE, i32::MAX) };
}

/// An array on the C heap, freed on drop. Its values must need no drop of
/// their own (plain data: pixels, scratch memory).
pub struct Mem<T> {
    ptr: *mut T,
    len: usize,
}

impl<T> Mem<T> {
    /// `len` values made by `make` in place, or None when memory is short.
    pub fn new(len: usize, make: impl Fn() -> T) -> Option<Mem<T>> {
        let size = len.checked_mul(size_of::<T>())?;
        let mut p = null_mut();
        // SAFETY: the alignment is a power of two and a multiple of the
        // pointer size, as posix_memalign requires.
        if unsafe { posix_memalign(&mut p, align_of::<T>().max(16), size.max(1)) } != 0 {
            return None;
        }
        let ptr = p.cast::<T>();
        for i in 0..len {
            // SAFETY: `i < len` lies in the fresh allocation.
            unsafe { ptr.add(i).write(make()) };
        }
        Some(Mem { ptr, len })
    }

    pub fn as_mut_ptr(&mut self) -> *mut T {
        self.ptr
    }
}

impl<T> Deref for Mem<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        // SAFETY: `len` initialised values, owned by `self`.
        unsafe { core::slice::from_raw_parts(self.ptr, self.len) }
    }
}

impl<T> DerefMut for Mem<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        // SAFETY: as for `deref`, borrowed mutably through `self`.
        unsafe { core::slice::from_raw_parts_mut(self.ptr, self.len) }
    }
}

impl<T> Drop for Mem<T> {
    fn drop(&mut self) {
        // SAFETY: the pointer came from posix_memalign and is freed once.
        unsafe { free(self.ptr.cast()) }
    }
}

/// Memory is short: nothing sensible is left to do.
pub fn out_of_memory() -> ! {
    fail(1, &[b"out of memory"])
}
