//! The AVX2 lanes: eight in one `__m256` ([`F8`]), sixteen in a pair of them ([`F16`]).
//!
//! Private to `simd`: a kernel gets them only as [`Avx2`]'s types from [`run`] (the
//! eight lanes also as `Avx512`'s), which is compiled with AVX2, FMA, BMI1, BMI2 and LZCNT
//! and called only after [`available`] said the CPU has them; every method is `#[inline(always)]` so that it is compiled inside
//! that function. FMA is enabled for the compiler's benefit but never used explicitly:
//! the kernels must round as the scalar reference does.

use super::{Isa, Kernel, LaneKind, Lanes, Mask};
use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

// SAFETY (for every `unsafe` block in this file): values of these types exist only
// inside kernels that `run` (or `avx512::run`, whose CPU test includes this one's) called,
// after `available()` found AVX2, FMA, BMI1, BMI2 and LZCNT on this CPU (no code outside
// `simd` can name the types), so the intrinsics' target
// features are present; none of them touches memory except the unaligned loads and
// stores of `[f32; 8]` and `[f32; 16]` arrays, which are valid for 32 and 64 bytes, and the masked load of
// `load_prefix` (see there).

/// Whether this CPU has AVX2, FMA, BMI1, BMI2 and LZCNT.
pub(super) fn available() -> bool {
    is_x86_feature_detected!("avx2")
        && is_x86_feature_detected!("fma")
        && is_x86_feature_detected!("bmi1")
        && is_x86_feature_detected!("bmi2")
        && is_x86_feature_detected!("lzcnt")
}

/// `kernel` on the AVX2 lanes.
///
/// # Safety
/// The CPU must have AVX2, FMA, BMI1, BMI2 and LZCNT ([`available`]).
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt")]
pub(super) unsafe fn run<K: Kernel>(kernel: K) -> K::Output {
    kernel.run(Avx2(()))
}

/// The AVX2 instruction set; only [`run`] makes one.
#[derive(Clone, Copy, Debug)]
pub(super) struct Avx2(());

impl Isa for Avx2 {
    const KIND: LaneKind = LaneKind::Avx2;
    type F8 = F8;
    type F16 = F16;
}

/// Eight lanes.
#[derive(Clone, Copy)]
pub(super) struct F8(__m256);

/// Eight lanes' mask: all bits set in a lane that is on.
#[derive(Clone, Copy)]
pub(super) struct M8(__m256);

/// Sixteen lanes: 0–7 in `.0`, 8–15 in `.1`.
#[derive(Clone, Copy)]
pub(super) struct F16(F8, F8);

#[derive(Clone, Copy)]
pub(super) struct M16(M8, M8);

impl BitAnd for M8 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        // SAFETY: see the file comment.
        M8(unsafe { _mm256_and_ps(self.0, o.0) })
    }
}

impl BitOr for M8 {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        // SAFETY: see the file comment.
        M8(unsafe { _mm256_or_ps(self.0, o.0) })
    }
}

impl Not for M8 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        // SAFETY: see the file comment.
        M8(unsafe { _mm256_xor_ps(self.0, _mm256_castsi256_ps(_mm256_set1_epi32(-1))) })
    }
}

impl Mask for M8 {
    const N: usize = 8;
    #[inline(always)]
    fn bits(self) -> u32 {
        // SAFETY: see the file comment.
        unsafe { _mm256_movemask_ps(self.0) as u32 }
    }
    #[inline(always)]
    fn from_bits(bits: u32) -> Self {
        // SAFETY: see the file comment.
        unsafe {
            let lane_bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
            let b = _mm256_and_si256(_mm256_set1_epi32(bits as i32), lane_bit);
            M8(_mm256_castsi256_ps(_mm256_cmpeq_epi32(b, lane_bit)))
        }
    }
    #[inline(always)]
    fn and_not(self, other: Self) -> Self {
        // `andnot(a, b)` is `!a & b`.
        // SAFETY: see the file comment.
        M8(unsafe { _mm256_andnot_ps(other.0, self.0) })
    }
}

macro_rules! op8 {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for F8 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                // SAFETY: see the file comment.
                F8(unsafe { $intr(self.0, o.0) })
            }
        }
    };
}
op8!(Add, add, _mm256_add_ps);
op8!(Sub, sub, _mm256_sub_ps);
op8!(Mul, mul, _mm256_mul_ps);
op8!(Div, div, _mm256_div_ps);

impl Neg for F8 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: see the file comment.
        F8(unsafe { _mm256_xor_ps(self.0, _mm256_set1_ps(-0.0)) })
    }
}

macro_rules! cmp8 {
    ($f:ident, $pred:ident) => {
        #[inline(always)]
        fn $f(self, o: Self) -> M8 {
            // SAFETY: see the file comment.
            M8(unsafe { _mm256_cmp_ps::<$pred>(self.0, o.0) })
        }
    };
}

impl Lanes for F8 {
    const N: usize = 8;
    type Array = [f32; 8];
    type Mask = M8;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        // SAFETY: see the file comment.
        F8(unsafe { _mm256_set1_ps(v) })
    }
    #[inline(always)]
    fn from_array(a: [f32; 8]) -> Self {
        // SAFETY: see the file comment; `a` is 32 readable bytes.
        F8(unsafe { _mm256_loadu_ps(a.as_ptr()) })
    }
    #[inline(always)]
    fn to_array(self) -> [f32; 8] {
        let mut a = [0.0; 8];
        // SAFETY: see the file comment; `a` is 32 writable bytes.
        unsafe { _mm256_storeu_ps(a.as_mut_ptr(), self.0) };
        a
    }
    #[inline(always)]
    fn load_prefix(w: &[u32], n: usize) -> Self {
        let n = n.min(w.len()).min(8) as i32;
        // SAFETY: see the file comment. With eight words or more (every row of a wide
        // BVH block: the store ends in eight zero words), a plain load of `w8`'s 32 bytes,
        // then the lanes past `n` cleared by a bitwise `and` with the mask, which is not
        // a float operation (no denormal or NaN is computed with). Against the masked
        // load (`vmaskmovps`) for every row, this made incoherent rays on a Zen 1 EPYC
        // 8-14% faster for closest hits and 13-17% for any hits (bunny_sub1 and sub2,
        // one thread). A shorter `w` takes the masked load: lane `i` is read (its mask's
        // sign bit set) only when `i < n`, and then `w[i]` exists; disabled lanes read
        // nothing (no fault even past the allocation) and are zero. `u32` and `f32` have
        // the same size and alignment.
        unsafe {
            let mask = _mm256_cmpgt_epi32(
                _mm256_set1_epi32(n),
                _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
            );
            F8(match w.first_chunk::<8>() {
                Some(w8) => _mm256_and_ps(
                    _mm256_loadu_ps(w8.as_ptr().cast::<f32>()),
                    _mm256_castsi256_ps(mask),
                ),
                None => _mm256_maskload_ps(w.as_ptr().cast::<f32>(), mask),
            })
        }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        // SAFETY: see the file comment.
        F8(unsafe { _mm256_sqrt_ps(self.0) })
    }
    #[inline(always)]
    fn floor(self) -> Self {
        // SAFETY: see the file comment.
        F8(unsafe { _mm256_floor_ps(self.0) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: see the file comment.
        F8(unsafe { _mm256_andnot_ps(_mm256_set1_ps(-0.0), self.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        // `minps` returns the second operand unless the first is smaller: glam's min.
        // SAFETY: see the file comment.
        F8(unsafe { _mm256_min_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        // SAFETY: see the file comment.
        F8(unsafe { _mm256_max_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        // SAFETY: see the file comment.
        unsafe {
            let s = _mm256_set1_ps(-0.0);
            let magnitude = _mm256_andnot_ps(s, self.0);
            F8(_mm256_or_ps(magnitude, _mm256_and_ps(sign.0, s)))
        }
    }
    cmp8!(lt, _CMP_LT_OQ);
    cmp8!(le, _CMP_LE_OQ);
    cmp8!(gt, _CMP_GT_OQ);
    cmp8!(ge, _CMP_GE_OQ);
    cmp8!(ne, _CMP_NEQ_UQ);
    #[inline(always)]
    fn select(m: M8, a: Self, b: Self) -> Self {
        // SAFETY: see the file comment.
        F8(unsafe { _mm256_blendv_ps(b.0, a.0, m.0) })
    }
    #[inline(always)]
    fn step_ulps(self, n: Self) -> Self {
        // SAFETY: see the file comment.
        unsafe {
            // `(256 · n) as i32`: |n| ≤ 1, so truncation never saturates.
            let o = _mm256_cvttps_epi32(_mm256_mul_ps(_mm256_set1_ps(256.0), n.0));
            let bits = _mm256_castps_si256(self.0);
            let up = _mm256_add_epi32(bits, o);
            let down = _mm256_sub_epi32(bits, o);
            let negative = _mm256_cmp_ps::<_CMP_LT_OQ>(self.0, _mm256_setzero_ps());
            F8(_mm256_blendv_ps(
                _mm256_castsi256_ps(up),
                _mm256_castsi256_ps(down),
                negative,
            ))
        }
    }
}

// Sixteen lanes: each operation on both halves.

impl BitAnd for M16 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        M16(self.0 & o.0, self.1 & o.1)
    }
}

impl BitOr for M16 {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        M16(self.0 | o.0, self.1 | o.1)
    }
}

impl Not for M16 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        M16(!self.0, !self.1)
    }
}

impl Mask for M16 {
    const N: usize = 16;
    #[inline(always)]
    fn bits(self) -> u32 {
        self.0.bits() | self.1.bits() << 8
    }
    #[inline(always)]
    fn from_bits(bits: u32) -> Self {
        M16(M8::from_bits(bits & 0xff), M8::from_bits(bits >> 8 & 0xff))
    }
    #[inline(always)]
    fn and_not(self, other: Self) -> Self {
        M16(self.0.and_not(other.0), self.1.and_not(other.1))
    }
}

macro_rules! op16 {
    ($tr:ident, $f:ident) => {
        impl $tr for F16 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                F16(self.0.$f(o.0), self.1.$f(o.1))
            }
        }
    };
}
op16!(Add, add);
op16!(Sub, sub);
op16!(Mul, mul);
op16!(Div, div);

impl Neg for F16 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        F16(-self.0, -self.1)
    }
}

macro_rules! cmp16 {
    ($f:ident) => {
        #[inline(always)]
        fn $f(self, o: Self) -> M16 {
            M16(self.0.$f(o.0), self.1.$f(o.1))
        }
    };
}

impl Lanes for F16 {
    const N: usize = 16;
    type Array = [f32; 16];
    type Mask = M16;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        let h = F8::splat(v);
        F16(h, h)
    }
    #[inline(always)]
    fn from_array(a: [f32; 16]) -> Self {
        // SAFETY: see the file comment; `a` is 64 readable bytes.
        unsafe {
            F16(
                F8(_mm256_loadu_ps(a.as_ptr())),
                F8(_mm256_loadu_ps(a.as_ptr().add(8))),
            )
        }
    }
    #[inline(always)]
    fn to_array(self) -> [f32; 16] {
        let mut a = [0.0; 16];
        // SAFETY: see the file comment; `a` is 64 writable bytes.
        unsafe {
            _mm256_storeu_ps(a.as_mut_ptr(), (self.0).0);
            _mm256_storeu_ps(a.as_mut_ptr().add(8), (self.1).0);
        }
        a
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F16(self.0.sqrt(), self.1.sqrt())
    }
    #[inline(always)]
    fn floor(self) -> Self {
        F16(self.0.floor(), self.1.floor())
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F16(self.0.abs(), self.1.abs())
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        F16(self.0.min(o.0), self.1.min(o.1))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F16(self.0.max(o.0), self.1.max(o.1))
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        F16(self.0.copysign(sign.0), self.1.copysign(sign.1))
    }
    cmp16!(lt);
    cmp16!(le);
    cmp16!(gt);
    cmp16!(ge);
    cmp16!(ne);
    #[inline(always)]
    fn select(m: M16, a: Self, b: Self) -> Self {
        F16(F8::select(m.0, a.0, b.0), F8::select(m.1, a.1, b.1))
    }
    #[inline(always)]
    fn step_ulps(self, n: Self) -> Self {
        F16(self.0.step_ulps(n.0), self.1.step_ulps(n.1))
    }
}
