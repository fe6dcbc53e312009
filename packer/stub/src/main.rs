//! Self-extracting front of the 64 KiB executable.
//!
//! The packed intro is baked in at build time (see build.rs). At start the
//! stub decodes it (the context-mixing model of cm.rs, its tables in the
//! bss) into a zeroed buffer, undoes the branch filter, writes the
//! ELF into an anonymous in-memory file (`memfd_create`) and replaces itself
//! with it through `execveat(fd, "", argv, envp, AT_EMPTY_PATH)`: arguments,
//! environment and the exit status pass straight through, and nothing is
//! written to disk or left behind. No libc: raw x86-64 Linux system calls.
#![no_std]
#![no_main]

mod calls;
mod cm;

use core::arch::{asm, global_asm};
use core::mem::MaybeUninit;

include!(concat!(env!("OUT_DIR"), "/payload.rs"));

/// The model trusts its indices here (see `cm::at`): they are in range by
/// construction, and checks would cost code.
const CHECKED: bool = false;

/// The unpacked intro: bss, so it costs no file bytes.
static mut UNPACKED: [u8; UNPACKED_LEN] = [0; UNPACKED_LEN];
/// The model's counters and state: bss too, zero pages until touched.
/// The counters are reached at random, so they are aligned for huge pages
/// (fewer page faults and TLB misses: the unpacking takes ~half the time).
static mut SLOTS: Huge = Huge([0; PARAMS.slots()]);
#[repr(C, align(2097152))]
struct Huge([u32; PARAMS.slots()]);
static mut MODEL: MaybeUninit<cm::Model<'static>> = MaybeUninit::uninit();

const WRITE: usize = 1;
const EXIT_GROUP: usize = 231;
const MADVISE: usize = 28;
const MADV_HUGEPAGE: usize = 14;
const MEMFD_CREATE: usize = 319;
const EXECVEAT: usize = 322;
const MFD_CLOEXEC: usize = 1;
/// Asks for an executable memfd where `vm.memfd_noexec` would seal it
/// (Linux 6.3+); older kernels reject the flag, so it is retried without.
const MFD_EXEC: usize = 0x10;
const AT_EMPTY_PATH: usize = 0x1000;
/// The memfd's name (shown in /proc/PID/exe); its NUL doubles as the "" path.
const NAME: &[u8] = b"raytro-64k\0";
const FAILED: &[u8] = b"raytro-64k: cannot unpack and run the intro\n";

// The kernel enters with the stack pointer at argc, argv..., 0, envp..., 0.
global_asm!(
    ".globl _start",
    "_start:",
    "mov rdi, rsp",
    "call {start}",
    start = sym start,
);

unsafe fn syscall(nr: usize, a: usize, b: usize, c: usize, d: usize, e: usize) -> isize {
    let ret;
    // SAFETY: the caller passes arguments valid for system call `nr`.
    unsafe {
        asm!("syscall", inlateout("rax") nr as isize => ret, in("rdi") a, in("rsi") b, in("rdx") c,
             in("r10") d, in("r8") e, lateout("rcx") _, lateout("r11") _, options(nostack));
    }
    ret
}

unsafe extern "C" fn start(stack: *const usize) -> ! {
    let (out, slots, model) = (&raw mut UNPACKED, &raw mut SLOTS, &raw mut MODEL);
    // SAFETY: single-threaded; the statics are used only here, and the
    // stack layout is the one the kernel hands every new process.
    unsafe {
        let (out, slots) = (&mut *out, &mut (*slots).0);
        // A hint: without it (THP off) the pages are small, nothing else.
        syscall(MADVISE, slots.as_ptr() as usize, size_of_val(slots), MADV_HUGEPAGE, 0, 0);
        cm::decode(&PACKED, out, cm::Model::init(&mut *model, PARAMS, slots));
        if let Some((start, end)) = BRANCHES {
            calls::decode(&mut out[start..end]);
        }
        let name = NAME.as_ptr() as usize;
        let mut fd = syscall(MEMFD_CREATE, name, MFD_CLOEXEC | MFD_EXEC, 0, 0, 0);
        if fd < 0 {
            fd = syscall(MEMFD_CREATE, name, MFD_CLOEXEC, 0, 0, 0);
        }
        if fd >= 0 && write_all(fd as usize, out) {
            let argv = stack.add(1);
            let envp = argv.add(*stack + 1);
            let empty = name + NAME.len() - 1;
            syscall(EXECVEAT, fd as usize, empty, argv as usize, envp as usize, AT_EMPTY_PATH);
        }
        syscall(WRITE, 2, FAILED.as_ptr() as usize, FAILED.len(), 0, 0);
        syscall(EXIT_GROUP, 1, 0, 0, 0, 0);
        core::hint::unreachable_unchecked()
    }
}

fn write_all(fd: usize, mut data: &[u8]) -> bool {
    while !data.is_empty() {
        // SAFETY: `data` is a live buffer of that length.
        let n = unsafe { syscall(WRITE, fd, data.as_ptr() as usize, data.len(), 0, 0) };
        if n <= 0 {
            return false;
        }
        data = &data[n as usize..];
    }
    true
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // Unreachable for a stream the packer verified; exit quietly if not.
    // SAFETY: exit_group takes no pointers.
    unsafe { syscall(EXIT_GROUP, 1, 0, 0, 0, 0) };
    loop {}
}
