//! Eight-lane floats for packet tracing, in structure-of-arrays form.
//!
//! The tracer is written once, generic over [`Real`], and instantiated per
//! instruction set by [`Isa::run`]: `Avx` (one 256-bit register, chosen at run
//! time on CPUs with AVX2), `Sse` (two 128-bit registers, the x86-64 baseline)
//! and [`Portable`] (plain arrays, any target). All three do the same IEEE
//! operations in the same order and never fuse a multiply with an add, so they
//! produce bit-identical images: the instruction set changes speed, never pixels.
//! The x86 lane types are crate-private and named only by [`Isa::run`], so no
//! vector instruction runs on a CPU that lacks it.

use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

#[cfg(all(target_arch = "x86_64", feature = "avx2"))]
mod avx;
mod dispatch;
mod portable;
#[cfg(target_arch = "x86_64")]
mod sse;
#[cfg(test)]
mod tests;

pub use dispatch::{InLanes, Isa};
pub use portable::{Bits, Portable};
#[cfg(target_arch = "x86_64")]
pub(crate) use sse::Sse;

/// The lanes of [`Isa::run`]'s last arm, which every CPU of the target runs:
/// SSE2 on x86-64 (the only lanes of the 64 KiB build), plain arrays elsewhere.
#[cfg(target_arch = "x86_64")]
pub(crate) type Baseline = Sse;
#[cfg(not(target_arch = "x86_64"))]
pub(crate) type Baseline = Portable;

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
    /// `1 / self` as a true division (no approximate reciprocal: keeps ISAs identical).
    #[inline(always)]
    fn recip(self) -> Self {
        Self::splat(1.0) / self
    }
}

/// Multiplier and offset of [`mix_u32`].
pub(super) const MIX_MUL: u32 = 0x9e37_79b1;
pub(super) const MIX_ADD: u32 = 0x7f4a_7c15;

/// Order-dependent hash step for the id and detail signatures (add,
/// multiply and xor-shift, so that no two small inputs cancel).
#[inline(always)]
pub fn mix_u32(h: u32, v: u32) -> u32 {
    let x = (h ^ v).wrapping_add(MIX_ADD).wrapping_mul(MIX_MUL);
    x ^ x >> 15
}

/// Floor by truncation, the same formula on every instruction set.
#[inline(always)]
pub(super) fn floor_scalar(x: f32) -> f32 {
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
