//! Eight lanes in two 128-bit SSE registers: SSE2 is part of every x86-64
//! CPU, so these are the lanes the 64 KiB build and the fallback arm of
//! [`crate::Isa::run`] use.

use super::{Mask, Real, LANES, MIX_ADD, MIX_MUL};
use core::arch::x86_64::*;
use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Eight lanes in two SSE registers (SSE2 is part of every x86-64 CPU).
#[derive(Clone, Copy)]
pub(crate) struct Sse([__m128; 2]);
/// Mask of [`Sse`]: all-ones lanes are true.
#[derive(Clone, Copy)]
pub(crate) struct SseMask([__m128; 2]);

macro_rules! sse2 {
    ($a:expr, $b:expr, $f:ident) => {
        [$f($a[0], $b[0]), $f($a[1], $b[1])]
    };
}

impl BitAnd for SseMask {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe { SseMask(sse2!(self.0, o.0, _mm_and_ps)) }
    }
}
impl BitOr for SseMask {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe { SseMask(sse2!(self.0, o.0, _mm_or_ps)) }
    }
}
impl Not for SseMask {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe {
            let ones = _mm_castsi128_ps(_mm_set1_epi32(-1));
            SseMask([_mm_xor_ps(self.0[0], ones), _mm_xor_ps(self.0[1], ones)])
        }
    }
}
impl Mask for SseMask {
    #[inline(always)]
    fn bits(self) -> u32 {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe { (_mm_movemask_ps(self.0[0]) | _mm_movemask_ps(self.0[1]) << 4) as u32 }
    }
}

macro_rules! sse_op {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for Sse {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                // SAFETY: SSE2 is part of every x86-64 CPU.
                unsafe { Sse(sse2!(self.0, o.0, $intr)) }
            }
        }
    };
}
sse_op!(Add, add, _mm_add_ps);
sse_op!(Sub, sub, _mm_sub_ps);
sse_op!(Mul, mul, _mm_mul_ps);
sse_op!(Div, div, _mm_div_ps);

impl Neg for Sse {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe {
            let sign = _mm_set1_ps(-0.0);
            Sse([_mm_xor_ps(self.0[0], sign), _mm_xor_ps(self.0[1], sign)])
        }
    }
}

impl Real for Sse {
    type M = SseMask;
    #[inline(always)]
    fn splat(x: f32) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe { Sse([_mm_set1_ps(x); 2]) }
    }
    #[inline(always)]
    fn from_array(a: [f32; LANES]) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU; the two unaligned loads
        // read floats 0..4 and 4..8 of the eight in `a`.
        unsafe { Sse([_mm_loadu_ps(a.as_ptr()), _mm_loadu_ps(a.as_ptr().add(4))]) }
    }
    #[inline(always)]
    fn to_array(self) -> [f32; LANES] {
        let mut a = [0.0; LANES];
        // SAFETY: SSE2 is part of every x86-64 CPU; the two unaligned stores
        // write floats 0..4 and 4..8 of the eight in `a`.
        unsafe {
            _mm_storeu_ps(a.as_mut_ptr(), self.0[0]);
            _mm_storeu_ps(a.as_mut_ptr().add(4), self.0[1]);
        }
        a
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe { Sse([_mm_sqrt_ps(self.0[0]), _mm_sqrt_ps(self.0[1])]) }
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe { Sse(sse2!(self.0, o.0, _mm_min_ps)) }
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe { Sse(sse2!(self.0, o.0, _mm_max_ps)) }
    }
    #[inline(always)]
    fn lt(self, o: Self) -> SseMask {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe { SseMask(sse2!(self.0, o.0, _mm_cmplt_ps)) }
    }
    #[inline(always)]
    fn le(self, o: Self) -> SseMask {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe { SseMask(sse2!(self.0, o.0, _mm_cmple_ps)) }
    }
    #[inline(always)]
    fn eq(self, o: Self) -> SseMask {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe { SseMask(sse2!(self.0, o.0, _mm_cmpeq_ps)) }
    }
    #[inline(always)]
    fn select(m: SseMask, a: Self, b: Self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe {
            let pick = |m, a, b| _mm_or_ps(_mm_and_ps(m, a), _mm_andnot_ps(m, b));
            Sse([pick(m.0[0], a.0[0], b.0[0]), pick(m.0[1], a.0[1], b.0[1])])
        }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe {
            let mask = _mm_castsi128_ps(_mm_set1_epi32(0x7fff_ffff));
            Sse([_mm_and_ps(self.0[0], mask), _mm_and_ps(self.0[1], mask)])
        }
    }
    #[inline(always)]
    fn floor(self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe {
            let one = _mm_set1_ps(1.0);
            let f = |x| {
                let t = _mm_cvtepi32_ps(_mm_cvttps_epi32(x));
                _mm_sub_ps(t, _mm_and_ps(_mm_cmpgt_ps(t, x), one))
            };
            Sse([f(self.0[0]), f(self.0[1])])
        }
    }
    #[inline(always)]
    fn add_ulps(self, k: Self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe {
            let f = |a, k| {
                _mm_castsi128_ps(_mm_add_epi32(_mm_castps_si128(a), _mm_cvttps_epi32(k)))
            };
            Sse([f(self.0[0], k.0[0]), f(self.0[1], k.0[1])])
        }
    }
    #[inline(always)]
    fn bits_as_value(self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe { Sse(self.0.map(|a| _mm_cvtepi32_ps(_mm_castps_si128(a)))) }
    }
    /// Built in registers: eight scalar stores read back as vectors
    /// would stall store forwarding.
    #[inline(always)]
    fn gather(mut f: impl FnMut(usize) -> f32) -> Self {
        let v: [f32; LANES] = core::array::from_fn(&mut f);
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe { Sse([_mm_setr_ps(v[0], v[1], v[2], v[3]), _mm_setr_ps(v[4], v[5], v[6], v[7])]) }
    }
    #[inline(always)]
    fn value_as_bits(self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe { Sse(self.0.map(|a| _mm_castsi128_ps(_mm_cvttps_epi32(a)))) }
    }
    #[inline(always)]
    fn mix_bits(self, v: Self) -> Self {
        // SAFETY: SSE2 is part of every x86-64 CPU.
        unsafe {
            let f = |h: __m128, v: __m128| {
                let x = _mm_add_epi32(_mm_xor_si128(_mm_castps_si128(h), _mm_castps_si128(v)), _mm_set1_epi32(MIX_ADD as i32));
                // SSE2 has no 32-bit multiply: even and odd lanes apart.
                let k = _mm_set1_epi32(MIX_MUL as i32);
                let even = _mm_mul_epu32(x, k);
                let odd = _mm_mul_epu32(_mm_srli_epi64(x, 32), k);
                let x = _mm_unpacklo_epi32(_mm_shuffle_epi32(even, 0b00_00_10_00), _mm_shuffle_epi32(odd, 0b00_00_10_00));
                _mm_castsi128_ps(_mm_xor_si128(x, _mm_srli_epi32(x, 15)))
            };
            Sse([f(self.0[0], v.0[0]), f(self.0[1], v.0[1])])
        }
    }
}
