//! Eight lanes as a plain array: the reference implementation of [`Real`],
//! and the lanes of targets without x86 SIMD.

use super::{floor_scalar, mix_u32, Mask, Real, LANES};
use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Eight lanes as a plain array.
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
