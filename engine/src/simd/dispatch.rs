//! Run-time choice of the instruction set: [`Isa::detect`] asks the CPU once,
//! [`Isa::run`] instantiates a job over the lanes of the chosen set, inside a
//! function compiled for it. It is the only place that names the AVX lanes.

use super::{Baseline, Real};
#[cfg(all(target_arch = "x86_64", feature = "avx2"))]
use super::avx::Avx;
#[cfg(all(target_arch = "x86_64", feature = "portable"))]
use super::portable::Portable;

/// Work written once over the lane type, for [`Isa::run`]. Its `run` is
/// `#[inline(always)]`, and it keeps vector code out of closures, so that it
/// compiles with the instruction set of the arm it runs in.
pub trait InLanes {
    type Output;
    fn run<R: Real>(self) -> Self::Output;
}

/// Instruction set the tracer runs on. Every choice gives the same pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Isa {
    /// Plain arrays, any CPU.
    Portable,
    /// Two 4-lane SSE registers per packet: every x86-64 CPU.
    Sse2,
    /// One 8-lane AVX register per packet.
    Avx2,
    /// The AVX2 code compiled for AVX-512: still 8 lanes, but with 32
    /// registers instead of 16 (the ray tree's state stops spilling to the
    /// stack) and mask registers for compares. No fused multiply-add, so the
    /// pixels stay those of the other choices.
    Avx512,
}

impl Isa {
    /// The fastest instruction set this CPU and OS support. Asked of the CPU
    /// once: `cpuid` traps to the hypervisor in a virtual machine.
    pub fn detect() -> Isa {
        use core::sync::atomic::{AtomicU8, Ordering};
        static DETECTED: AtomicU8 = AtomicU8::new(0);
        let isa = match DETECTED.load(Ordering::Relaxed) {
            1 => Isa::Portable,
            2 => Isa::Sse2,
            3 => Isa::Avx2,
            4 => Isa::Avx512,
            _ => Self::ask_cpu(),
        };
        DETECTED.store(isa as u8 + 1, Ordering::Relaxed);
        isa
    }

    fn ask_cpu() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            use core::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};
            // SAFETY: cpuid exists on every x86-64 CPU; xgetbv only runs when
            // cpuid reports OSXSAVE, which guarantees the instruction.
            unsafe {
                let leaf1 = __cpuid(1);
                let osxsave = leaf1.ecx & (1 << 27) != 0;
                let avx = leaf1.ecx & (1 << 28) != 0;
                let xcr0 = if osxsave { _xgetbv(0) } else { 0 };
                // The OS saves the YMM state; for AVX-512 also the mask and ZMM state.
                let (ymm_saved, zmm_saved) = (xcr0 & 0x06 == 0x06, xcr0 & 0xe6 == 0xe6);
                let leaf7 = if __cpuid(0).eax >= 7 { __cpuid_count(7, 0).ebx } else { 0 };
                let avx2 = leaf7 & (1 << 5) != 0;
                // F, DQ, BW and VL: the set every AVX-512 CPU has.
                const AVX512: u32 = 1 << 16 | 1 << 17 | 1 << 30 | 1 << 31;
                let avx512 = leaf7 & AVX512 == AVX512;
                match (avx && avx2 && ymm_saved, avx512 && zmm_saved) {
                    (true, true) => Isa::Avx512,
                    (true, false) => Isa::Avx2,
                    _ => Isa::Sse2,
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Isa::Portable
    }

    /// Whether this CPU can run this instruction set.
    pub fn supported(self) -> bool {
        self <= Isa::detect()
    }

    /// Runs `job` in the lanes of this instruction set (AVX2 and AVX-512 only
    /// where the CPU has them). Each arm instantiates the job; the features
    /// keep the 64 KiB build to one (SSE2, which gives the same pixels).
    #[inline(always)]
    pub fn run<J: InLanes>(self, job: J) -> J::Output {
        match self {
            #[cfg(all(target_arch = "x86_64", feature = "avx2"))]
            Isa::Avx2 if self.supported() => {
                #[target_feature(enable = "avx2")]
                unsafe fn avx2<J: InLanes>(job: J) -> J::Output {
                    job.run::<Avx>()
                }
                // SAFETY: the CPU was just checked for AVX2.
                unsafe { avx2(job) }
            }
            #[cfg(all(target_arch = "x86_64", feature = "avx2"))]
            Isa::Avx512 if self.supported() => {
                #[target_feature(enable = "avx2,avx512f,avx512dq,avx512bw,avx512vl")]
                unsafe fn avx512<J: InLanes>(job: J) -> J::Output {
                    job.run::<Avx>()
                }
                // SAFETY: the CPU was just checked for AVX-512 (and so AVX2).
                unsafe { avx512(job) }
            }
            #[cfg(all(target_arch = "x86_64", feature = "portable"))]
            Isa::Portable => job.run::<Portable>(),
            _ => job.run::<Baseline>(),
        }
    }

    /// Lower-case name, for reports.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Sse2 => "sse2",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }
}
