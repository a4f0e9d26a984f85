//! Stage 7 (fast path) — sixteen f32 lanes, the unit the fast frame path computes in.
//!
//! The kernels in [`super::kernels`] are written once, generic over [`Lanes`], and
//! monomorphised three times: for [`Portable`] (plain arrays, which the compiler turns into
//! SSE2 or NEON), and, where the CPU has them, for one AVX-512 register
//! ([`super::avx512`]) or a pair of AVX2 registers ([`super::avx2`]), each called through
//! a `#[target_feature]` entry point after runtime detection. Sixteen lanes everywhere keep
//! one packet shape (and one set of kernels) for every kind.
//!
//! Every operation is the IEEE operation the scalar reference performs (no fused
//! multiply-add, no approximate reciprocals), so a kernel that repeats the scalar code's
//! arithmetic in the same order gives bit-identical results. `min` and `max` follow
//! glam's `if a < b { a } else { b }`, which is also what `minps`/`maxps` do.

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Lanes per vector.
pub const N: usize = 16;

/// A lane mask: one bit per lane in [`Mask::bits`].
pub trait Mask: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    fn bits(self) -> u32;
    fn from_bits(bits: u32) -> Self;
    #[inline(always)]
    fn any(self) -> bool {
        self.bits() != 0
    }
    #[inline(always)]
    fn all(self) -> bool {
        self.bits() == (1 << N) - 1
    }
    /// Lanes in `self` but not in `other`.
    #[inline(always)]
    fn and_not(self, other: Self) -> Self {
        self & !other
    }
}

/// Sixteen f32 lanes with the scalar reference's arithmetic.
pub trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    type Mask: Mask;
    fn splat(v: f32) -> Self;
    fn from_array(a: [f32; N]) -> Self;
    fn to_array(self) -> [f32; N];
    fn sqrt(self) -> Self;
    fn floor(self) -> Self;
    fn abs(self) -> Self;
    /// `if self < o { self } else { o }` per lane.
    fn min(self, o: Self) -> Self;
    /// `if self > o { self } else { o }` per lane.
    fn max(self, o: Self) -> Self;
    /// The magnitude of `self` with the sign bit of `sign` (`f32::copysign`).
    fn copysign(self, sign: Self) -> Self;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn gt(self, o: Self) -> Self::Mask;
    fn ge(self, o: Self) -> Self::Mask;
    /// `!=` as Rust has it: true when either is NaN.
    fn ne(self, o: Self) -> Self::Mask;
    /// `if m { a } else { b }` per lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Moves each lane of `self` by `(256 · n) as i32` units in the last place, away from
    /// zero when `n` is positive: the integer step of [`crate::math::offset_origin`].
    fn step_ulps(self, n: Self) -> Self;

    #[inline(always)]
    fn zero() -> Self {
        Self::splat(0.0)
    }
    /// Finite lanes (neither infinite nor NaN).
    #[inline(always)]
    fn is_finite(self) -> Self::Mask {
        self.abs().lt(Self::splat(f32::INFINITY))
    }
}

/// The portable lanes: plain arrays, vectorised by the compiler for the baseline target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Portable(pub [f32; N]);

/// A portable mask: bit `i` is lane `i`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PortableMask(pub u16);

impl BitAnd for PortableMask {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        PortableMask(self.0 & o.0)
    }
}

impl BitOr for PortableMask {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        PortableMask(self.0 | o.0)
    }
}

impl Not for PortableMask {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        PortableMask(!self.0)
    }
}

impl Mask for PortableMask {
    #[inline(always)]
    fn bits(self) -> u32 {
        self.0 as u32
    }
    #[inline(always)]
    fn from_bits(bits: u32) -> Self {
        PortableMask(bits as u16)
    }
}

#[inline(always)]
fn map(a: Portable, f: impl Fn(f32) -> f32) -> Portable {
    Portable(std::array::from_fn(|i| f(a.0[i])))
}

#[inline(always)]
fn zip(a: Portable, b: Portable, f: impl Fn(f32, f32) -> f32) -> Portable {
    Portable(std::array::from_fn(|i| f(a.0[i], b.0[i])))
}

#[inline(always)]
fn test(a: Portable, b: Portable, f: impl Fn(f32, f32) -> bool) -> PortableMask {
    let mut m = 0u16;
    for i in 0..N {
        m |= (f(a.0[i], b.0[i]) as u16) << i;
    }
    PortableMask(m)
}

macro_rules! portable_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for Portable {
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

impl Neg for Portable {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        map(self, |a| -a)
    }
}

impl Lanes for Portable {
    type Mask = PortableMask;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Portable([v; N])
    }
    #[inline(always)]
    fn from_array(a: [f32; N]) -> Self {
        Portable(a)
    }
    #[inline(always)]
    fn to_array(self) -> [f32; N] {
        self.0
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
    fn lt(self, o: Self) -> PortableMask {
        test(self, o, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> PortableMask {
        test(self, o, |a, b| a <= b)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> PortableMask {
        test(self, o, |a, b| a > b)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> PortableMask {
        test(self, o, |a, b| a >= b)
    }
    #[inline(always)]
    fn ne(self, o: Self) -> PortableMask {
        test(self, o, |a, b| a != b)
    }
    #[inline(always)]
    fn select(m: PortableMask, a: Self, b: Self) -> Self {
        Portable(std::array::from_fn(|i| {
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

/// Three lanes of vectors: sixteen `Vec3`s, one per lane.
#[derive(Clone, Copy)]
pub struct V3<L> {
    pub x: L,
    pub y: L,
    pub z: L,
}

impl<L: Lanes> V3<L> {
    #[inline(always)]
    pub fn new(x: L, y: L, z: L) -> Self {
        V3 { x, y, z }
    }
    /// The same vector in every lane.
    #[inline(always)]
    pub fn splat(v: crate::math::Vec3) -> Self {
        V3::new(L::splat(v.x), L::splat(v.y), L::splat(v.z))
    }
    /// `(x·x + y·y) + z·z`, glam's order.
    #[inline(always)]
    pub fn dot(self, o: Self) -> L {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub fn scale(self, s: L) -> Self {
        V3::new(self.x * s, self.y * s, self.z * s)
    }
    #[inline(always)]
    pub fn div_lanes(self, s: L) -> Self {
        V3::new(self.x / s, self.y / s, self.z / s)
    }
    /// glam's `normalize`: times the reciprocal of the length.
    #[inline(always)]
    pub fn normalize(self) -> Self {
        self.scale(L::splat(1.0) / self.dot(self).sqrt())
    }
    /// glam's `normalize_or_zero`.
    #[inline(always)]
    pub fn normalize_or_zero(self) -> Self {
        let rcp = L::splat(1.0) / self.dot(self).sqrt();
        let ok = rcp.is_finite() & rcp.gt(L::zero());
        V3::select(
            ok,
            self.scale(rcp),
            V3::new(L::zero(), L::zero(), L::zero()),
        )
    }
    #[inline(always)]
    pub fn select(m: L::Mask, a: Self, b: Self) -> Self {
        V3::new(
            L::select(m, a.x, b.x),
            L::select(m, a.y, b.y),
            L::select(m, a.z, b.z),
        )
    }
    /// Lane `i` as a `Vec3`.
    #[inline(always)]
    pub fn lane(self, i: usize) -> crate::math::Vec3 {
        crate::math::Vec3::new(
            self.x.to_array()[i],
            self.y.to_array()[i],
            self.z.to_array()[i],
        )
    }
    #[inline(always)]
    pub fn from_arrays(a: &[[f32; N]; 3]) -> Self {
        V3::new(
            L::from_array(a[0]),
            L::from_array(a[1]),
            L::from_array(a[2]),
        )
    }
    #[inline(always)]
    pub fn to_arrays(self) -> [[f32; N]; 3] {
        [self.x.to_array(), self.y.to_array(), self.z.to_array()]
    }
}

impl<L: Lanes> Add for V3<L> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        V3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl<L: Lanes> Sub for V3<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        V3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl<L: Lanes> Mul for V3<L> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        V3::new(self.x * o.x, self.y * o.y, self.z * o.z)
    }
}

impl<L: Lanes> Neg for V3<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        V3::new(-self.x, -self.y, -self.z)
    }
}

/// [`crate::math::offset_origin`] on sixteen points: the same integer and near-zero steps,
/// the latter relative to the scene's `scale`.
#[inline(always)]
pub fn offset_origin<L: Lanes>(p: V3<L>, n: V3<L>, scale: f32) -> V3<L> {
    let n = n.normalize();
    let near = L::splat(1.0 / 32.0 * scale);
    let step = L::splat(1.0 / 65536.0 * scale);
    // A function, not a closure: closures are not `#[inline(always)]`, and one compiled
    // out of line loses the caller's target features (and calls every intrinsic).
    #[inline(always)]
    fn pick<L: Lanes>(c: L, nc: L, near: L, step: L) -> L {
        let moved = c.step_ulps(nc);
        L::select(c.abs().lt(near), c + step * nc, moved)
    }
    V3::new(
        pick(p.x, n.x, near, step),
        pick(p.y, n.y, near, step),
        pick(p.z, n.z, near, step),
    )
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::math::Vec3;

    /// Operands for comparing lane kinds op by op: signs, zeros, infinities, tiny values.
    pub(crate) const SAMPLE_A: [f32; N] = [
        0.5,
        -1.25,
        3.0,
        f32::INFINITY,
        -0.0,
        1e-30,
        7.5,
        -2.5,
        100.25,
        -0.001,
        f32::NEG_INFINITY,
        2.0,
        0.0,
        -7.0,
        1e10,
        0.3,
    ];
    pub(crate) const SAMPLE_B: [f32; N] = [
        2.0, -1.25, -3.5, 1.0, 0.0, 4.0, -7.5, 0.25, -100.25, 0.5, 3.0, 2.0, -0.0, -7.5, 1e-10, 0.3,
    ];

    /// Runs every lane op on `L` and on the portable lanes and compares the bits; each SIMD
    /// kind calls it from inside its own `#[target_feature]` function.
    #[inline(always)]
    pub(crate) fn assert_ops_match_portable<L: Lanes>() {
        let (a, b) = (SAMPLE_A, SAMPLE_B);
        let (pa, pb) = (Portable(a), Portable(b));
        let (xa, xb) = (L::from_array(a), L::from_array(b));
        // Bits, but any NaN as one: the payload of `0 / 0` is the CPU's (or the constant
        // folder's) choice, not arithmetic.
        let bits = |v: [f32; N]| v.map(|x| if x.is_nan() { u32::MAX } else { x.to_bits() });
        let same = |p: Portable, x: L| assert_eq!(bits(p.0), bits(x.to_array()));
        same(pa + pb, xa + xb);
        same(pa - pb, xa - xb);
        same(pa * pb, xa * xb);
        same(pa / pb, xa / xb);
        same(-pa, -xa);
        same(pa.abs().sqrt(), xa.abs().sqrt());
        same(pa.floor(), xa.floor());
        same(pa.min(pb), xa.min(xb));
        same(pa.max(pb), xa.max(xb));
        same(pa.copysign(pb), xa.copysign(xb));
        same(
            pa.step_ulps(Portable::splat(0.7)),
            xa.step_ulps(L::splat(0.7)),
        );
        same(
            pa.step_ulps(Portable::splat(-0.3)),
            xa.step_ulps(L::splat(-0.3)),
        );
        assert_eq!(pa.lt(pb).bits(), xa.lt(xb).bits());
        assert_eq!(pa.le(pb).bits(), xa.le(xb).bits());
        assert_eq!(pa.gt(pb).bits(), xa.gt(xb).bits());
        assert_eq!(pa.ge(pb).bits(), xa.ge(xb).bits());
        assert_eq!(pa.ne(pb).bits(), xa.ne(xb).bits());
        let m = L::Mask::from_bits(0b1100_0011_1010_0110);
        assert_eq!(m.bits(), 0b1100_0011_1010_0110);
        assert_eq!((!m).bits(), 0b0011_1100_0101_1001);
        assert_eq!(
            m.and_not(L::Mask::from_bits(0x0f0f)).bits(),
            0b1100_0000_1010_0000
        );
        same(
            Portable::select(PortableMask(0b1100_0011_1010_0110), pa, pb),
            L::select(m, xa, xb),
        );
    }

    #[test]
    fn offset_matches_the_scalar_function_bit_for_bit() {
        let pts = [
            Vec3::new(0.3, 1.0, -0.7),
            Vec3::new(0.01, -0.02, 1e-5),
            Vec3::new(-300.0, 2.5, 1e4),
            Vec3::new(1.0, 0.0, -0.0),
        ];
        let n = Vec3::new(0.2, -1.0, 0.1);
        let lanes = |f: fn(Vec3) -> f32| Portable(std::array::from_fn(|i| f(pts[i % pts.len()])));
        let p = V3::new(lanes(|v| v.x), lanes(|v| v.y), lanes(|v| v.z));
        for scale in [1.0, 1e-3, 250.0] {
            let q = offset_origin(p, V3::<Portable>::splat(n), scale);
            for i in 0..N {
                let want = crate::math::offset_origin(pts[i % pts.len()], n, scale);
                let got = q.lane(i).to_array().map(f32::to_bits);
                assert_eq!(got, want.to_array().map(f32::to_bits), "scale {scale}");
            }
        }
    }

    #[test]
    fn masks_and_select() {
        let mut v = [9.0; N];
        v[..8].copy_from_slice(&[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, f32::NAN]);
        v[N - 1] = -1.0;
        let a = Portable::from_array(v);
        let m = a.lt(Portable::splat(3.0));
        assert_eq!(m.bits(), 0b0000_0111 | 1 << (N - 1));
        assert_eq!(a.ne(a).bits(), 0b1000_0000);
        let s = Portable::select(m, Portable::splat(-1.0), a);
        assert_eq!(s.0[..4], [-1.0, -1.0, -1.0, 3.0]);
        assert!(!m.all() && m.any() && PortableMask::from_bits((1 << N) - 1).all());
        assert!(!PortableMask::from_bits((1 << N) - 2).all());
    }
}
