//! Layer 1 — one SIMD vocabulary: `f32` lanes of a fixed width with the scalar code's
//! arithmetic, an implementation per instruction set, and the one place the CPU is asked
//! which it has. Embree's `common/simd` is the model: [`Lanes`] is `vfloat<N>` (its width
//! is [`Lanes::N`]), [`Isa`] names one instruction set's vectors at each width the kernels
//! use ([`Isa::F8`], [`Isa::F16`]), and kernels are generic over the lanes, written once.
//!
//! - [`Portable`]: plain arrays ([`portable::Floats`]), which the compiler turns into SSE2
//!   or NEON; runs everywhere.
//! - `Avx2` (`avx2.rs`): eight lanes in one `__m256`, sixteen in a pair.
//! - `Avx512` (`avx512.rs`): sixteen lanes in one `__m512`, masks in `__mmask16`; eight
//!   are AVX2's.
//!
//! A kernel is a [`Kernel`]: [`Cpu::run`] calls it with the [`Isa`] this CPU was found to
//! have, inside a `#[target_feature]` entry point, so that the kernel's
//! `#[inline(always)]` code compiles to that instruction set. The x86 instruction sets'
//! types are private to this module: a kernel reaches them only through `run`, which only
//! a [`Cpu`] (made after detection) calls, so no AVX instruction runs on a CPU without it.
//!
//! Every operation is the IEEE operation the scalar reference performs (no fused
//! multiply-add, no approximate reciprocals), so a kernel that repeats the scalar code's
//! arithmetic in the same order gives bit-identical results on every kind. `min` and
//! `max` follow glam's `if a < b { a } else { b }`, which is also what `minps`/`maxps` do.
//!
//! Kernel helpers are functions, not closures (nor `array::map`): LLVM may leave a closure
//! out of line, compiled without the entry point's features, with a call for every
//! intrinsic in it.

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
pub mod portable;
#[cfg(test)]
mod tests;

pub use portable::Portable;

use crate::math::Vec3;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// A lane mask of [`Mask::N`] lanes: one bit per lane in [`Mask::bits`].
pub trait Mask: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    /// Lanes.
    const N: usize;
    /// Bit `i` is lane `i`; bits from `N` on are zero.
    fn bits(self) -> u32;
    /// Lane `i` set where bit `i` is (bits from `N` on are ignored).
    fn from_bits(bits: u32) -> Self;
    #[inline(always)]
    fn any(self) -> bool {
        self.bits() != 0
    }
    #[inline(always)]
    fn all(self) -> bool {
        self.bits() == ((1u64 << Self::N) - 1) as u32
    }
    /// Lanes in `self` but not in `other`.
    #[inline(always)]
    fn and_not(self, other: Self) -> Self {
        self & !other
    }
}

/// [`Lanes::N`] f32 lanes with the scalar reference's arithmetic (`vfloat<N>`).
pub trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Lanes per vector.
    const N: usize;
    /// `[f32; N]`.
    type Array: Copy + AsRef<[f32]> + AsMut<[f32]>;
    type Mask: Mask;
    fn splat(v: f32) -> Self;
    fn from_array(a: Self::Array) -> Self;
    fn to_array(self) -> Self::Array;
    /// Lanes `i < n` are the floats whose bits are `w[i]`, the others `0.0` (`n` is
    /// clamped to `w.len()` and `N`): the words of `w` past `n`, which may be ids or the
    /// next block's (as floats: denormals or NaNs), are cleared as bits and never reach a
    /// float operation.
    #[inline(always)]
    fn load_prefix(w: &[u32], n: usize) -> Self {
        let mut a = Self::zero().to_array();
        for (x, &b) in a.as_mut().iter_mut().zip(&w[..n.min(w.len())]) {
            *x = f32::from_bits(b);
        }
        Self::from_array(a)
    }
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

/// Eight lanes: the wide BVH's node and triangle-block tests.
pub trait Lanes8: Lanes<Array = [f32; 8]> {}
impl<L: Lanes<Array = [f32; 8]>> Lanes8 for L {}

/// Sixteen lanes: the fast frame path's packets.
pub trait Lanes16: Lanes<Array = [f32; 16]> {}
impl<L: Lanes<Array = [f32; 16]>> Lanes16 for L {}

/// One instruction set's lanes at each width the kernels use (Embree's ISA namespaces).
/// A value is a token: for the x86 kinds only [`Cpu::run`] hands one to a kernel.
pub trait Isa: Copy {
    const KIND: LaneKind;
    type F8: Lanes8;
    type F16: Lanes16;
}

/// Code generic over the instruction set, run by [`Cpu::run`]. Its `run` must be
/// `#[inline(always)]`, and so must everything it calls that computes in lanes, so that
/// it is compiled inside the entry point with that set's features.
pub trait Kernel {
    type Output;
    fn run<S: Isa>(self, isa: S) -> Self::Output;
}

/// Which lanes kernels run in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum LaneKind {
    /// Plain arrays (SSE2 or NEON by the compiler): runs everywhere.
    Portable,
    /// AVX2 registers, where the CPU has AVX2, FMA, BMI1, BMI2 and LZCNT (every AVX2
    /// CPU, Haswell and Zen on; BMI1 makes the walks' lowest-bit searches `tzcnt`).
    Avx2,
    /// AVX-512 registers for sixteen lanes (AVX2 for eight), where the CPU also has
    /// AVX-512F.
    Avx512,
}

impl LaneKind {
    /// Narrowest first.
    pub const ALL: [LaneKind; 3] = [LaneKind::Portable, LaneKind::Avx2, LaneKind::Avx512];

    /// The widest kind this CPU runs.
    pub fn best() -> LaneKind {
        Cpu::best().kind()
    }

    /// Whether this CPU runs this kind.
    pub fn available(self) -> bool {
        match self {
            LaneKind::Portable => true,
            #[cfg(target_arch = "x86_64")]
            LaneKind::Avx2 => avx2::available(),
            #[cfg(target_arch = "x86_64")]
            LaneKind::Avx512 => avx512::available(),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            LaneKind::Portable => "portable",
            LaneKind::Avx2 => "avx2",
            LaneKind::Avx512 => "avx512",
        }
    }
}

/// A [`LaneKind`] this CPU runs: only [`Cpu::best`], [`Cpu::new`] and [`Cpu::at_most`],
/// which ask the CPU, make one, so [`Cpu::run`] may enter that kind's code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cpu(LaneKind);

impl Cpu {
    /// The portable lanes, on any CPU.
    pub const PORTABLE: Cpu = Cpu(LaneKind::Portable);

    /// The widest kind this CPU runs.
    pub fn best() -> Cpu {
        Cpu::at_most(LaneKind::Avx512)
    }

    /// `kind`, if this CPU runs it.
    pub fn new(kind: LaneKind) -> Option<Cpu> {
        kind.available().then_some(Cpu(kind))
    }

    /// `kind` if this CPU runs it, else the widest narrower kind it runs.
    pub fn at_most(kind: LaneKind) -> Cpu {
        LaneKind::ALL
            .into_iter()
            .rev()
            .filter(|&k| k <= kind)
            .find_map(Cpu::new)
            .unwrap_or(Cpu::PORTABLE)
    }

    pub fn kind(self) -> LaneKind {
        self.0
    }

    /// `kernel` on this kind's lanes.
    #[inline(always)]
    pub fn run<K: Kernel>(self, kernel: K) -> K::Output {
        match self.0 {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: a `Cpu` holds `Avx512` only after `avx512::available()` said this
            // CPU has every feature `avx512::run` is compiled with.
            LaneKind::Avx512 => unsafe { avx512::run(kernel) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: likewise `Avx2` only after `avx2::available()`.
            LaneKind::Avx2 => unsafe { avx2::run(kernel) },
            _ => kernel.run(Portable),
        }
    }
}

/// `p` in all lanes, per axis.
#[inline(always)]
pub fn splat3<L: Lanes>(p: Vec3) -> [L; 3] {
    [L::splat(p.x), L::splat(p.y), L::splat(p.z)]
}

/// Three rows of lanes.
#[inline(always)]
pub fn load3<L: Lanes>(r: &[L::Array; 3]) -> [L; 3] {
    [
        L::from_array(r[0]),
        L::from_array(r[1]),
        L::from_array(r[2]),
    ]
}

/// Asks for the cache line holding `p` (nothing on other architectures).
#[inline(always)]
pub(crate) fn prefetch(p: *const i8) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        // SAFETY: SSE is part of x86-64, so `prefetcht0` exists on every CPU this code
        // runs on; a prefetch reads nothing architecturally and never faults, whatever
        // the address.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(p) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// Three lanes of vectors: `L::N` `Vec3`s, one per lane.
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
    pub fn splat(v: Vec3) -> Self {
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
    pub fn lane(self, i: usize) -> Vec3 {
        Vec3::new(
            self.x.to_array().as_ref()[i],
            self.y.to_array().as_ref()[i],
            self.z.to_array().as_ref()[i],
        )
    }
    #[inline(always)]
    pub fn from_arrays(a: &[L::Array; 3]) -> Self {
        V3::new(
            L::from_array(a[0]),
            L::from_array(a[1]),
            L::from_array(a[2]),
        )
    }
    #[inline(always)]
    pub fn to_arrays(self) -> [L::Array; 3] {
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

/// [`crate::math::offset_origin`] on `L::N` points: the same integer and near-zero
/// steps, the latter relative to the scene's `scale`.
#[inline(always)]
pub fn offset_origin<L: Lanes>(p: V3<L>, n: V3<L>, scale: f32) -> V3<L> {
    let n = n.normalize();
    let near = L::splat(1.0 / 32.0 * scale);
    let step = L::splat(1.0 / 65536.0 * scale);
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
