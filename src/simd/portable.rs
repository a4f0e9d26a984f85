//! The portable lanes: plain arrays, vectorised by the compiler for the baseline target
//! (SSE2 on any x86-64, NEON on aarch64). They run everywhere, and are the reference the
//! other kinds are tested against.

use super::{Isa, LaneKind, Lanes, Mask};
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// The portable instruction set: [`Floats`] at every width.
#[derive(Clone, Copy, Debug, Default)]
pub struct Portable;

impl Isa for Portable {
    const KIND: LaneKind = LaneKind::Portable;
    type F8 = Floats<8>;
    type F16 = Floats<16>;
}

/// `N` lanes in an array.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Floats<const N: usize>(pub [f32; N]);

/// A portable mask of `N` lanes: bit `i` is lane `i`, the bits from `N` on are zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BitMask<const N: usize>(u32);

impl<const N: usize> BitMask<N> {
    const ALL: u32 = ((1u64 << N) - 1) as u32;
}

impl<const N: usize> BitAnd for BitMask<N> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        BitMask(self.0 & o.0)
    }
}

impl<const N: usize> BitOr for BitMask<N> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        BitMask(self.0 | o.0)
    }
}

impl<const N: usize> Not for BitMask<N> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        BitMask(!self.0 & Self::ALL)
    }
}

impl<const N: usize> Mask for BitMask<N> {
    const N: usize = N;
    #[inline(always)]
    fn bits(self) -> u32 {
        self.0
    }
    #[inline(always)]
    fn from_bits(bits: u32) -> Self {
        BitMask(bits & Self::ALL)
    }
}

#[inline(always)]
fn map<const N: usize>(a: Floats<N>, f: impl Fn(f32) -> f32) -> Floats<N> {
    Floats(std::array::from_fn(|i| f(a.0[i])))
}

#[inline(always)]
fn zip<const N: usize>(a: Floats<N>, b: Floats<N>, f: impl Fn(f32, f32) -> f32) -> Floats<N> {
    Floats(std::array::from_fn(|i| f(a.0[i], b.0[i])))
}

#[inline(always)]
fn test<const N: usize>(a: Floats<N>, b: Floats<N>, f: impl Fn(f32, f32) -> bool) -> BitMask<N> {
    let mut m = 0u32;
    for i in 0..N {
        m |= (f(a.0[i], b.0[i]) as u32) << i;
    }
    BitMask(m)
}

macro_rules! portable_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for Floats<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                zip(self, o, |a, b| a $op b)
            }
        }
    };
}
portable_op!(Add, add, +);
portable_op!(Sub, sub, -);
portable_op!(Mul, mul, *);
portable_op!(Div, div, /);

impl<const N: usize> Neg for Floats<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        map(self, |a| -a)
    }
}

impl<const N: usize> Lanes for Floats<N> {
    const N: usize = N;
    type Array = [f32; N];
    type Mask = BitMask<N>;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Floats([v; N])
    }
    #[inline(always)]
    fn from_array(a: [f32; N]) -> Self {
        Floats(a)
    }
    #[inline(always)]
    fn to_array(self) -> [f32; N] {
        self.0
    }
    #[inline(always)]
    fn load_prefix(w: &[u32], n: usize) -> Self {
        let n = n.min(w.len());
        Floats(match w.first_chunk::<N>() {
            // The words past `n` are zeroed as integers (a select LLVM vectorises),
            // before they are floats.
            Some(w) => std::array::from_fn(|i| f32::from_bits(if i < n { w[i] } else { 0 })),
            None => std::array::from_fn(|i| if i < n { f32::from_bits(w[i]) } else { 0.0 }),
        })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        map(self, f32::sqrt)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        map(self, f32::floor)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        map(self, f32::abs)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        // `x < y ? x : y`, as minps does (not f32::min, which treats NaN differently).
        zip(self, o, |a, b| if a < b { a } else { b })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        zip(self, o, |a, b| if a > b { a } else { b })
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        zip(self, sign, f32::copysign)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> BitMask<N> {
        test(self, o, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> BitMask<N> {
        test(self, o, |a, b| a <= b)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> BitMask<N> {
        test(self, o, |a, b| a > b)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> BitMask<N> {
        test(self, o, |a, b| a >= b)
    }
    #[inline(always)]
    fn ne(self, o: Self) -> BitMask<N> {
        test(self, o, |a, b| a != b)
    }
    #[inline(always)]
    fn select(m: BitMask<N>, a: Self, b: Self) -> Self {
        Floats(std::array::from_fn(|i| {
            if m.0 >> i & 1 != 0 { a.0[i] } else { b.0[i] }
        }))
    }
    #[inline(always)]
    fn step_ulps(self, n: Self) -> Self {
        zip(self, n, |c, n| {
            let o = (256.0 * n) as i32;
            let bits = c.to_bits() as i32;
            let moved = if c < 0.0 {
                bits.wrapping_sub(o)
            } else {
                bits.wrapping_add(o)
            };
            f32::from_bits(moved as u32)
        })
    }
}
