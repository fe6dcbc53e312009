//! Eight-lane floats for packet tracing, in structure-of-arrays form.
//!
//! The tracer is written once, generic over [`Real`], and instantiated per
//! instruction set: [`Avx`] (one 256-bit register, chosen at run time on CPUs
//! with AVX2), [`Sse`] (two 128-bit registers, the x86-64 baseline) and
//! [`Portable`] (plain arrays, any target). All three do the same IEEE
//! operations in the same order and never fuse a multiply with an add, so they
//! produce bit-identical images: the instruction set changes speed, never pixels.

use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Rays per packet.
pub const LANES: usize = 8;

/// A lane mask: one boolean per lane.
pub trait Mask: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    /// Bit `i` is set when lane `i` is true.
    fn bits(self) -> u32;
    #[inline(always)]
    fn any(self) -> bool {
        self.bits() != 0
    }
    #[inline(always)]
    fn all(self) -> bool {
        self.bits() == (1 << LANES) - 1
    }
}

/// Eight `f32` lanes with the operations the tracer needs.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    type M: Mask;
    fn splat(x: f32) -> Self;
    fn from_array(a: [f32; LANES]) -> Self;
    fn to_array(self) -> [f32; LANES];
    fn sqrt(self) -> Self;
    /// `self < o ? self : o`, lane-wise (the SSE `minps` rule, also for NaN).
    fn min(self, o: Self) -> Self;
    /// `self > o ? self : o`, lane-wise.
    fn max(self, o: Self) -> Self;
    fn lt(self, o: Self) -> Self::M;
    fn le(self, o: Self) -> Self::M;
    fn eq(self, o: Self) -> Self::M;
    /// `m ? a : b`, lane-wise.
    fn select(m: Self::M, a: Self, b: Self) -> Self;
    fn abs(self) -> Self;
    /// Floor, exact for |x| < 2^31 (callers clamp their arguments to that range).
    fn floor(self) -> Self;
    /// Reinterprets the bits as `i32`, adds `k` truncated to an integer, and back:
    /// moves a float by `k` units in the last place (Ray Tracing Gems, ch. 6).
    fn add_ulps(self, k: Self) -> Self;
    /// The bits read as an `i32`, converted to float (for exponent extraction).
    fn bits_as_value(self) -> Self;
    /// Integral `self` converted to `i32`, the bits read as a float.
    fn value_as_bits(self) -> Self;
    /// The hash step [`mix_u32`] on the bit patterns of `self` and `v`, lane
    /// by lane: signatures hashed in the vector, not lane by lane.
    fn mix_bits(self, v: Self) -> Self;

    #[inline(always)]
    fn gt(self, o: Self) -> Self::M {
        o.lt(self)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Self::M {
        o.le(self)
    }
    /// Lane `i` holds `f(i)`.
    #[inline(always)]
    fn gather(f: impl FnMut(usize) -> f32) -> Self {
        Self::from_array(core::array::from_fn(f))
    }
    /// Lane `i` holds `i`.
    #[inline(always)]
    fn lane_index() -> Self {
        Self::from_array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    }
    /// `1 / self` as a true division (no approximate reciprocal: keeps ISAs identical).
    #[inline(always)]
    fn recip(self) -> Self {
        Self::splat(1.0) / self
    }
}

/// Multiplier and offset of [`mix_u32`].
const MIX_MUL: u32 = 0x9e37_79b1;
const MIX_ADD: u32 = 0x7f4a_7c15;

/// Order-dependent hash step for the id and detail signatures (add,
/// multiply and xor-shift, so that no two small inputs cancel).
#[inline(always)]
pub fn mix_u32(h: u32, v: u32) -> u32 {
    let x = (h ^ v).wrapping_add(MIX_ADD).wrapping_mul(MIX_MUL);
    x ^ x >> 15
}

/// Floor by truncation, the same formula on every instruction set.
#[inline(always)]
fn floor_scalar(x: f32) -> f32 {
    let t = (x as i32) as f32;
    if t > x { t - 1.0 } else { t }
}

/// `2^y`, relative error under 2e-5; 0 below `2^-126`.
#[inline(always)]
pub fn exp2<R: Real>(y: R) -> R {
    let y = y.max(R::splat(-126.0)).min(R::splat(127.0));
    let n = y.floor();
    // 2^f = e^z with z = f ln 2 in [0, ln 2): Taylor to z^6.
    let z = (y - n) * R::splat(core::f32::consts::LN_2);
    let mut p = R::splat(1.0 / 720.0);
    for c in [1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0] {
        p = p * z + R::splat(c);
    }
    let scale = ((n + R::splat(127.0)) * R::splat((1 << 23) as f32)).value_as_bits();
    R::select(y.gt(R::splat(-126.0)), p * scale, R::splat(0.0))
}

/// `log2(x)` for normal positive `x`, absolute error under 3e-5.
#[inline(always)]
pub fn log2<R: Real>(x: R) -> R {
    // Exponent from the bits; the mantissa m in [1, 2) (or just below 1 or at
    // 2 where the float conversion rounds: the series covers both).
    let e = (x.bits_as_value() * R::splat(1.0 / (1 << 23) as f32)).floor() - R::splat(127.0);
    let m = x * ((R::splat(127.0) - e) * R::splat((1 << 23) as f32)).value_as_bits();
    // log2 m = 2/ln2 · atanh t, t = (m-1)/(m+1) in [0, 1/3].
    let t = (m - R::splat(1.0)) / (m + R::splat(1.0));
    let t2 = t * t;
    let mut s = R::splat(1.0 / 9.0);
    for c in [1.0 / 7.0, 1.0 / 5.0, 1.0 / 3.0, 1.0] {
        s = s * t2 + R::splat(c);
    }
    e + s * t * R::splat(2.0 / core::f32::consts::LN_2)
}

/// `base^exponent` for `base` in [0, 1] and `exponent >= 1` (the Phong
/// term); 0 where `base` is 0 or the result is below `2^-126`.
#[inline(always)]
pub fn pow01<R: Real>(base: R, exponent: R) -> R {
    let positive = base.gt(R::splat(f32::MIN_POSITIVE));
    let x = R::select(positive, base, R::splat(1.0));
    R::select(positive, exp2(exponent * log2(x)), R::splat(0.0))
}

/// Scalar `x^y` for `x > 0` through [`exp2`] and [`log2`] (relative error
/// about 3e-5·|y·log2 x|): small, and needs no libm `powf`.
pub fn powf(x: f32, y: f32) -> f32 {
    exp2(Portable::splat(y) * log2(Portable::splat(x))).0[0]
}

// ---------------------------------------------------------------- portable

/// Eight lanes as a plain array; the reference implementation and the fallback
/// on targets without x86 SIMD.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Portable(pub [f32; LANES]);

/// Mask of [`Portable`]: a bit per lane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bits(u32);

impl BitAnd for Bits {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        Bits(self.0 & o.0)
    }
}
impl BitOr for Bits {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        Bits(self.0 | o.0)
    }
}
impl Not for Bits {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        Bits(!self.0 & ((1 << LANES) - 1))
    }
}
impl Mask for Bits {
    #[inline(always)]
    fn bits(self) -> u32 {
        self.0
    }
}

impl Portable {
    #[inline(always)]
    fn map(self, f: impl Fn(f32) -> f32) -> Self {
        Portable(self.0.map(f))
    }
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f32, f32) -> f32) -> Self {
        Portable(core::array::from_fn(|i| f(self.0[i], o.0[i])))
    }
    #[inline(always)]
    fn test(self, o: Self, f: impl Fn(f32, f32) -> bool) -> Bits {
        let mut b = 0;
        for i in 0..LANES {
            b |= (f(self.0[i], o.0[i]) as u32) << i;
        }
        Bits(b)
    }
}

macro_rules! portable_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for Portable {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}
portable_op!(Add, add, +);
portable_op!(Sub, sub, -);
portable_op!(Mul, mul, *);
portable_op!(Div, div, /);

impl Neg for Portable {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl Real for Portable {
    type M = Bits;
    #[inline(always)]
    fn splat(x: f32) -> Self {
        Portable([x; LANES])
    }
    #[inline(always)]
    fn from_array(a: [f32; LANES]) -> Self {
        Portable(a)
    }
    #[inline(always)]
    fn to_array(self) -> [f32; LANES] {
        self.0
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(libm::sqrtf)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.zip(o, |a, b| if a < b { a } else { b })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.zip(o, |a, b| if a > b { a } else { b })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Bits {
        self.test(o, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> Bits {
        self.test(o, |a, b| a <= b)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Bits {
        self.test(o, |a, b| a == b)
    }
    #[inline(always)]
    fn select(m: Bits, a: Self, b: Self) -> Self {
        Portable(core::array::from_fn(|i| if m.0 >> i & 1 != 0 { a.0[i] } else { b.0[i] }))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(|a| f32::from_bits(a.to_bits() & 0x7fff_ffff))
    }
    #[inline(always)]
    fn floor(self) -> Self {
        self.map(floor_scalar)
    }
    #[inline(always)]
    fn add_ulps(self, k: Self) -> Self {
        self.zip(k, |a, k| f32::from_bits((a.to_bits() as i32).wrapping_add(k as i32) as u32))
    }
    #[inline(always)]
    fn bits_as_value(self) -> Self {
        self.map(|a| a.to_bits() as i32 as f32)
    }
    #[inline(always)]
    fn value_as_bits(self) -> Self {
        self.map(|a| f32::from_bits(a as i32 as u32))
    }
    #[inline(always)]
    fn mix_bits(self, v: Self) -> Self {
        self.zip(v, |h, v| f32::from_bits(mix_u32(h.to_bits(), v.to_bits())))
    }
}

// ---------------------------------------------------------------- x86-64

#[cfg(target_arch = "x86_64")]
pub use x86::{Avx, AvxMask, Sse, SseMask};

/// The lanes every CPU of the target has, for lane code outside the
/// dispatched tracer (the textured fill): SSE2 on x86-64.
#[cfg(target_arch = "x86_64")]
pub type Baseline = Sse;
#[cfg(not(target_arch = "x86_64"))]
pub type Baseline = Portable;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;
    use core::arch::x86_64::*;

    /// Eight lanes in two SSE registers (SSE2 is part of every x86-64 CPU).
    #[derive(Clone, Copy)]
    pub struct Sse([__m128; 2]);
    /// Mask of [`Sse`]: all-ones lanes are true.
    #[derive(Clone, Copy)]
    pub struct SseMask([__m128; 2]);

    macro_rules! sse2 {
        ($a:expr, $b:expr, $f:ident) => {
            [$f($a[0], $b[0]), $f($a[1], $b[1])]
        };
    }

    impl BitAnd for SseMask {
        type Output = Self;
        #[inline(always)]
        fn bitand(self, o: Self) -> Self {
            unsafe { SseMask(sse2!(self.0, o.0, _mm_and_ps)) }
        }
    }
    impl BitOr for SseMask {
        type Output = Self;
        #[inline(always)]
        fn bitor(self, o: Self) -> Self {
            unsafe { SseMask(sse2!(self.0, o.0, _mm_or_ps)) }
        }
    }
    impl Not for SseMask {
        type Output = Self;
        #[inline(always)]
        fn not(self) -> Self {
            unsafe {
                let ones = _mm_castsi128_ps(_mm_set1_epi32(-1));
                SseMask([_mm_xor_ps(self.0[0], ones), _mm_xor_ps(self.0[1], ones)])
            }
        }
    }
    impl Mask for SseMask {
        #[inline(always)]
        fn bits(self) -> u32 {
            unsafe { (_mm_movemask_ps(self.0[0]) | _mm_movemask_ps(self.0[1]) << 4) as u32 }
        }
    }

    macro_rules! sse_op {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl $tr for Sse {
                type Output = Self;
                #[inline(always)]
                fn $f(self, o: Self) -> Self {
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
            unsafe { Sse([_mm_set1_ps(x); 2]) }
        }
        #[inline(always)]
        fn from_array(a: [f32; LANES]) -> Self {
            unsafe { Sse([_mm_loadu_ps(a.as_ptr()), _mm_loadu_ps(a.as_ptr().add(4))]) }
        }
        #[inline(always)]
        fn to_array(self) -> [f32; LANES] {
            let mut a = [0.0; LANES];
            unsafe {
                _mm_storeu_ps(a.as_mut_ptr(), self.0[0]);
                _mm_storeu_ps(a.as_mut_ptr().add(4), self.0[1]);
            }
            a
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            unsafe { Sse([_mm_sqrt_ps(self.0[0]), _mm_sqrt_ps(self.0[1])]) }
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            unsafe { Sse(sse2!(self.0, o.0, _mm_min_ps)) }
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            unsafe { Sse(sse2!(self.0, o.0, _mm_max_ps)) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> SseMask {
            unsafe { SseMask(sse2!(self.0, o.0, _mm_cmplt_ps)) }
        }
        #[inline(always)]
        fn le(self, o: Self) -> SseMask {
            unsafe { SseMask(sse2!(self.0, o.0, _mm_cmple_ps)) }
        }
        #[inline(always)]
        fn eq(self, o: Self) -> SseMask {
            unsafe { SseMask(sse2!(self.0, o.0, _mm_cmpeq_ps)) }
        }
        #[inline(always)]
        fn select(m: SseMask, a: Self, b: Self) -> Self {
            unsafe {
                let pick = |m, a, b| _mm_or_ps(_mm_and_ps(m, a), _mm_andnot_ps(m, b));
                Sse([pick(m.0[0], a.0[0], b.0[0]), pick(m.0[1], a.0[1], b.0[1])])
            }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            unsafe {
                let mask = _mm_castsi128_ps(_mm_set1_epi32(0x7fff_ffff));
                Sse([_mm_and_ps(self.0[0], mask), _mm_and_ps(self.0[1], mask)])
            }
        }
        #[inline(always)]
        fn floor(self) -> Self {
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
            unsafe {
                let f = |a, k| {
                    _mm_castsi128_ps(_mm_add_epi32(_mm_castps_si128(a), _mm_cvttps_epi32(k)))
                };
                Sse([f(self.0[0], k.0[0]), f(self.0[1], k.0[1])])
            }
        }
        #[inline(always)]
        fn bits_as_value(self) -> Self {
            unsafe { Sse(self.0.map(|a| _mm_cvtepi32_ps(_mm_castps_si128(a)))) }
        }
        /// Built in registers: eight scalar stores read back as vectors
        /// would stall store forwarding.
        #[inline(always)]
        fn gather(mut f: impl FnMut(usize) -> f32) -> Self {
            let v: [f32; LANES] = core::array::from_fn(&mut f);
            unsafe { Sse([_mm_setr_ps(v[0], v[1], v[2], v[3]), _mm_setr_ps(v[4], v[5], v[6], v[7])]) }
        }
        #[inline(always)]
        fn value_as_bits(self) -> Self {
            unsafe { Sse(self.0.map(|a| _mm_castsi128_ps(_mm_cvttps_epi32(a)))) }
        }
        #[inline(always)]
        fn mix_bits(self, v: Self) -> Self {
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

    /// Eight lanes in one AVX register. Values of this type are only made
    /// inside code that [`crate::Isa::Avx2`] or [`crate::Isa::Avx512`] dispatch reached after checking
    /// the CPU, which is what makes the `unsafe` intrinsic calls sound.
    #[derive(Clone, Copy)]
    pub struct Avx(__m256);
    /// Mask of [`Avx`]: all-ones lanes are true.
    #[derive(Clone, Copy)]
    pub struct AvxMask(__m256);

    impl BitAnd for AvxMask {
        type Output = Self;
        #[inline(always)]
        fn bitand(self, o: Self) -> Self {
            unsafe { AvxMask(_mm256_and_ps(self.0, o.0)) }
        }
    }
    impl BitOr for AvxMask {
        type Output = Self;
        #[inline(always)]
        fn bitor(self, o: Self) -> Self {
            unsafe { AvxMask(_mm256_or_ps(self.0, o.0)) }
        }
    }
    impl Not for AvxMask {
        type Output = Self;
        #[inline(always)]
        fn not(self) -> Self {
            unsafe { AvxMask(_mm256_xor_ps(self.0, _mm256_castsi256_ps(_mm256_set1_epi32(-1)))) }
        }
    }
    impl Mask for AvxMask {
        #[inline(always)]
        fn bits(self) -> u32 {
            unsafe { _mm256_movemask_ps(self.0) as u32 }
        }
    }

    macro_rules! avx_op {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl $tr for Avx {
                type Output = Self;
                #[inline(always)]
                fn $f(self, o: Self) -> Self {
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
            unsafe { Avx(_mm256_xor_ps(self.0, _mm256_set1_ps(-0.0))) }
        }
    }

    impl Real for Avx {
        type M = AvxMask;
        #[inline(always)]
        fn splat(x: f32) -> Self {
            unsafe { Avx(_mm256_set1_ps(x)) }
        }
        #[inline(always)]
        fn from_array(a: [f32; LANES]) -> Self {
            unsafe { Avx(_mm256_loadu_ps(a.as_ptr())) }
        }
        #[inline(always)]
        fn to_array(self) -> [f32; LANES] {
            let mut a = [0.0; LANES];
            unsafe { _mm256_storeu_ps(a.as_mut_ptr(), self.0) };
            a
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            unsafe { Avx(_mm256_sqrt_ps(self.0)) }
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            unsafe { Avx(_mm256_min_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            unsafe { Avx(_mm256_max_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> AvxMask {
            unsafe { AvxMask(_mm256_cmp_ps::<_CMP_LT_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn le(self, o: Self) -> AvxMask {
            unsafe { AvxMask(_mm256_cmp_ps::<_CMP_LE_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn eq(self, o: Self) -> AvxMask {
            unsafe { AvxMask(_mm256_cmp_ps::<_CMP_EQ_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn select(m: AvxMask, a: Self, b: Self) -> Self {
            unsafe { Avx(_mm256_blendv_ps(b.0, a.0, m.0)) }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            unsafe { Avx(_mm256_and_ps(self.0, _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff)))) }
        }
        #[inline(always)]
        fn floor(self) -> Self {
            unsafe {
                let t = _mm256_cvtepi32_ps(_mm256_cvttps_epi32(self.0));
                let gt = _mm256_cmp_ps::<_CMP_GT_OQ>(t, self.0);
                Avx(_mm256_sub_ps(t, _mm256_and_ps(gt, _mm256_set1_ps(1.0))))
            }
        }
        #[inline(always)]
        fn add_ulps(self, k: Self) -> Self {
            unsafe {
                let bits = _mm256_add_epi32(_mm256_castps_si256(self.0), _mm256_cvttps_epi32(k.0));
                Avx(_mm256_castsi256_ps(bits))
            }
        }
        #[inline(always)]
        fn bits_as_value(self) -> Self {
            unsafe { Avx(_mm256_cvtepi32_ps(_mm256_castps_si256(self.0))) }
        }
        /// Built in registers (see [`Sse::gather`]).
        #[inline(always)]
        fn gather(mut f: impl FnMut(usize) -> f32) -> Self {
            let v: [f32; LANES] = core::array::from_fn(&mut f);
            unsafe { Avx(_mm256_setr_ps(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7])) }
        }
        #[inline(always)]
        fn value_as_bits(self) -> Self {
            unsafe { Avx(_mm256_castsi256_ps(_mm256_cvttps_epi32(self.0))) }
        }
        #[inline(always)]
        fn mix_bits(self, v: Self) -> Self {
            unsafe {
                let x = _mm256_xor_si256(_mm256_castps_si256(self.0), _mm256_castps_si256(v.0));
                let x = _mm256_mullo_epi32(_mm256_add_epi32(x, _mm256_set1_epi32(MIX_ADD as i32)), _mm256_set1_epi32(MIX_MUL as i32));
                Avx(_mm256_castsi256_ps(_mm256_xor_si256(x, _mm256_srli_epi32(x, 15))))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lanes() -> [f32; LANES] {
        [-2.5, -1.0, -0.0, 0.0, 0.25, 1.0, 3.75, 1e6]
    }

    /// Every ISA must agree with `Portable` bit for bit on every operation.
    fn agree<R: Real>() {
        let a = lanes();
        let b = [1.0, -1.0, 2.0, -0.0, 0.5, 1.0, -3.0, 7.0];
        let (pa, pb) = (Portable(a), Portable(b));
        let (ra, rb) = (R::from_array(a), R::from_array(b));
        let same = |p: Portable, r: R, what: &str| {
            let (p, r) = (p.to_array(), r.to_array());
            for i in 0..LANES {
                // NaN payloads may differ (x86 makes negative NaNs); NaN is NaN.
                let same = p[i].to_bits() == r[i].to_bits() || (p[i].is_nan() && r[i].is_nan());
                assert!(same, "{what} lane {i}: {} ({:#x}) vs {} ({:#x})", p[i], p[i].to_bits(), r[i], r[i].to_bits());
            }
        };
        same(pa + pb, ra + rb, "add");
        same(pa - pb, ra - rb, "sub");
        same(pa * pb, ra * rb, "mul");
        same(pa / pb, ra / rb, "div");
        same(-pa, -ra, "neg");
        same(pa.abs().sqrt(), ra.abs().sqrt(), "sqrt");
        same(pa.min(pb), ra.min(rb), "min");
        same(pa.max(pb), ra.max(rb), "max");
        same(pa.floor(), ra.floor(), "floor");
        same(pa.add_ulps(Portable::splat(3.0)), ra.add_ulps(R::splat(3.0)), "ulps");
        same(pa.bits_as_value(), ra.bits_as_value(), "bits_as_value");
        same(pa.floor().value_as_bits(), ra.floor().value_as_bits(), "value_as_bits");
        let (pb01, rb01) = (Portable(b.map(|x| x.abs() / 7.0)), R::from_array(b.map(|x| x.abs() / 7.0)));
        same(pow01(pb01, Portable::splat(37.5)), pow01(rb01, R::splat(37.5)), "pow01");
        assert_eq!(pa.lt(pb).bits(), ra.lt(rb).bits());
        assert_eq!(pa.le(pb).bits(), ra.le(rb).bits());
        assert_eq!(pa.eq(pb).bits(), ra.eq(rb).bits());
        assert_eq!((!pa.lt(pb)).bits(), (!ra.lt(rb)).bits());
        same(Portable::select(pa.lt(pb), pa, pb), R::select(ra.lt(rb), ra, rb), "select");
        // Hashing works on bit patterns, NaNs included: compared bit for bit.
        let h = [0, 1, 0x811c_9dc5, u32::MAX, 0x8000_0000, 12345, 0x7fc0_0001, 0xdead_beef];
        let v = [7, 0, 0xffff_0000, 1, 0x7f80_0000, 54321, 2, 0x0bad_f00d];
        let expected: [u32; LANES] = core::array::from_fn(|i| mix_u32(h[i], v[i]));
        let (ph, pv) = (Portable(h.map(f32::from_bits)), Portable(v.map(f32::from_bits)));
        let (rh, rv) = (R::from_array(h.map(f32::from_bits)), R::from_array(v.map(f32::from_bits)));
        assert_eq!(ph.mix_bits(pv).to_array().map(f32::to_bits), expected, "portable mix_bits");
        assert_eq!(rh.mix_bits(rv).to_array().map(f32::to_bits), expected, "mix_bits");
    }

    #[test]
    fn floor_matches_libm_in_range() {
        let f = Portable(lanes()).floor().to_array();
        for (x, y) in lanes().iter().zip(f) {
            assert_eq!(libm::floorf(*x), y, "floor({x})");
        }
    }

    #[test]
    fn pow_log_exp_accuracy() {
        for i in 1..=2000 {
            let x = i as f32 / 2000.0;
            let l = log2(Portable::splat(x)).0[0];
            assert!((l - libm::log2f(x)).abs() < 3e-5, "log2({x}) = {l}, libm {}", libm::log2f(x));
            for h in [1.0, 7.0, 30.0, 120.0, 255.0] {
                let p = pow01(Portable::splat(x), Portable::splat(h)).0[0];
                let want = libm::powf(x, h);
                // Relative error grows with the exponent: |h · Δlog2| · ln 2.
                assert!((p - want).abs() <= want * 3e-5 * h + 1e-30, "{x}^{h} = {p}, libm {want}");
            }
        }
        for y in [-130.0, -126.5, -20.25, -1.0, 0.0, 0.5, 3.75, 20.0] {
            let e = exp2(Portable::splat(y)).0[0];
            let want = if y <= -126.0 { 0.0 } else { libm::exp2f(y) };
            assert!((e - want).abs() <= want * 2e-5, "2^{y} = {e}, libm {want}");
        }
        assert_eq!(pow01(Portable::splat(0.0), Portable::splat(10.0)).0[0], 0.0);
        assert_eq!(pow01(Portable::splat(1.0), Portable::splat(10.0)).0[0], 1.0);
    }

    #[test]
    fn portable_masks() {
        let m = Portable::lane_index().lt(Portable::splat(3.0));
        assert_eq!(m.bits(), 0b111);
        assert!(m.any() && !m.all() && (!m).bits() == 0b1111_1000);
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn sse_agrees_with_portable() {
        agree::<Sse>();
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_agrees_with_portable() {
        if crate::Isa::Avx2.supported() {
            #[target_feature(enable = "avx2")]
            unsafe fn run() {
                agree::<Avx>();
            }
            unsafe { run() }
        } else {
            eprintln!("SKIPPED: this CPU has no AVX2");
        }
        // The same code compiled for AVX-512 (other registers, mask compares).
        if crate::Isa::Avx512.supported() {
            #[target_feature(enable = "avx2,avx512f,avx512dq,avx512bw,avx512vl")]
            unsafe fn run512() {
                agree::<Avx>();
            }
            unsafe { run512() }
        } else {
            eprintln!("SKIPPED: this CPU has no AVX-512");
        }
    }
}
