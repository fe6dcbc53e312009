//! Eight lanes in one 256-bit AVX register, for CPUs with AVX2 (and the same
//! code compiled for AVX-512 by [`crate::Isa::run`]).

use super::{Mask, Real, LANES, MIX_ADD, MIX_MUL};
use core::arch::x86_64::*;
use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Eight lanes in one AVX register. Its operations, constructors included,
/// are safe to call but run AVX2 instructions, so the type is crate-private:
/// only the AVX2 and AVX-512 arms of [`crate::Isa::run`] name it, after
/// checking the CPU (and the tests, which check too). Every `Avx` therefore
/// exists on a CPU with AVX2, which is what the `SAFETY:` comments rely on.
#[derive(Clone, Copy)]
pub(crate) struct Avx(__m256);
/// Mask of [`Avx`]: all-ones lanes are true. Made only by comparing `Avx`
/// values, so it too exists only where the CPU has AVX2.
#[derive(Clone, Copy)]
pub(crate) struct AvxMask(__m256);

impl BitAnd for AvxMask {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        // SAFETY: an `AvxMask` exists only where the CPU has AVX2 (see [`AvxMask`]).
        unsafe { AvxMask(_mm256_and_ps(self.0, o.0)) }
    }
}
impl BitOr for AvxMask {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        // SAFETY: an `AvxMask` exists only where the CPU has AVX2 (see [`AvxMask`]).
        unsafe { AvxMask(_mm256_or_ps(self.0, o.0)) }
    }
}
impl Not for AvxMask {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        // SAFETY: an `AvxMask` exists only where the CPU has AVX2 (see [`AvxMask`]).
        unsafe { AvxMask(_mm256_xor_ps(self.0, _mm256_castsi256_ps(_mm256_set1_epi32(-1)))) }
    }
}
impl Mask for AvxMask {
    #[inline(always)]
    fn bits(self) -> u32 {
        // SAFETY: an `AvxMask` exists only where the CPU has AVX2 (see [`AvxMask`]).
        unsafe { _mm256_movemask_ps(self.0) as u32 }
    }
}

macro_rules! avx_op {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for Avx {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
                unsafe { Avx($intr(self.0, o.0)) }
            }
        }
    };
}
avx_op!(Add, add, _mm256_add_ps);
avx_op!(Sub, sub, _mm256_sub_ps);
avx_op!(Mul, mul, _mm256_mul_ps);
avx_op!(Div, div, _mm256_div_ps);

impl Neg for Avx {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe { Avx(_mm256_xor_ps(self.0, _mm256_set1_ps(-0.0))) }
    }
}

impl Real for Avx {
    type M = AvxMask;
    #[inline(always)]
    fn splat(x: f32) -> Self {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe { Avx(_mm256_set1_ps(x)) }
    }
    #[inline(always)]
    fn from_array(a: [f32; LANES]) -> Self {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]);
        // the unaligned load reads the eight floats of `a`.
        unsafe { Avx(_mm256_loadu_ps(a.as_ptr())) }
    }
    #[inline(always)]
    fn to_array(self) -> [f32; LANES] {
        let mut a = [0.0; LANES];
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]);
        // the unaligned store writes the eight floats of `a`.
        unsafe { _mm256_storeu_ps(a.as_mut_ptr(), self.0) };
        a
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe { Avx(_mm256_sqrt_ps(self.0)) }
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe { Avx(_mm256_min_ps(self.0, o.0)) }
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe { Avx(_mm256_max_ps(self.0, o.0)) }
    }
    #[inline(always)]
    fn lt(self, o: Self) -> AvxMask {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe { AvxMask(_mm256_cmp_ps::<_CMP_LT_OQ>(self.0, o.0)) }
    }
    #[inline(always)]
    fn le(self, o: Self) -> AvxMask {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe { AvxMask(_mm256_cmp_ps::<_CMP_LE_OQ>(self.0, o.0)) }
    }
    #[inline(always)]
    fn eq(self, o: Self) -> AvxMask {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe { AvxMask(_mm256_cmp_ps::<_CMP_EQ_OQ>(self.0, o.0)) }
    }
    #[inline(always)]
    fn select(m: AvxMask, a: Self, b: Self) -> Self {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe { Avx(_mm256_blendv_ps(b.0, a.0, m.0)) }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe { Avx(_mm256_and_ps(self.0, _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff)))) }
    }
    #[inline(always)]
    fn floor(self) -> Self {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe {
            let t = _mm256_cvtepi32_ps(_mm256_cvttps_epi32(self.0));
            let gt = _mm256_cmp_ps::<_CMP_GT_OQ>(t, self.0);
            Avx(_mm256_sub_ps(t, _mm256_and_ps(gt, _mm256_set1_ps(1.0))))
        }
    }
    #[inline(always)]
    fn add_ulps(self, k: Self) -> Self {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe {
            let bits = _mm256_add_epi32(_mm256_castps_si256(self.0), _mm256_cvttps_epi32(k.0));
            Avx(_mm256_castsi256_ps(bits))
        }
    }
    #[inline(always)]
    fn bits_as_value(self) -> Self {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe { Avx(_mm256_cvtepi32_ps(_mm256_castps_si256(self.0))) }
    }
    /// Built in registers (see [`Sse::gather`]).
    #[inline(always)]
    fn gather(mut f: impl FnMut(usize) -> f32) -> Self {
        let v: [f32; LANES] = core::array::from_fn(&mut f);
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe { Avx(_mm256_setr_ps(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7])) }
    }
    #[inline(always)]
    fn value_as_bits(self) -> Self {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe { Avx(_mm256_castsi256_ps(_mm256_cvttps_epi32(self.0))) }
    }
    #[inline(always)]
    fn mix_bits(self, v: Self) -> Self {
        // SAFETY: an `Avx` exists only where the CPU has AVX2 (see [`Avx`]).
        unsafe {
            let x = _mm256_xor_si256(_mm256_castps_si256(self.0), _mm256_castps_si256(v.0));
            let x = _mm256_mullo_epi32(_mm256_add_epi32(x, _mm256_set1_epi32(MIX_ADD as i32)), _mm256_set1_epi32(MIX_MUL as i32));
            Avx(_mm256_castsi256_ps(_mm256_xor_si256(x, _mm256_srli_epi32(x, 15))))
        }
    }
}
