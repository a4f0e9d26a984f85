//! Stage 7 (fast path) — the AVX2 lanes: a pair of `__m256` per [`Lanes`] value (sixteen
//! lanes, the packet width of every kind; see [`super::lanes`]).
//!
//! Only reached through [`render_strip_avx2`], which is compiled with AVX2 and FMA enabled
//! and called only after `is_x86_feature_detected!` said both are there; every method is
//! `#[inline(always)]` so that it is compiled inside that function. FMA is enabled for the
//! compiler's benefit but never used explicitly: the fast path must round as the scalar
//! reference does.

#![cfg(target_arch = "x86_64")]

use super::lanes::{Lanes, Mask, N};
use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Lanes 0–7 in `.0`, 8–15 in `.1`.
#[derive(Clone, Copy)]
pub struct Avx2(__m256, __m256);

#[derive(Clone, Copy)]
pub struct Avx2Mask(__m256, __m256);

// SAFETY (for every `unsafe` block in this file): these values exist only inside functions
// running after AVX2 was detected at run time (see `render_strip_avx2`), so the AVX/AVX2
// intrinsics are supported by the CPU; none of them touches memory except the unaligned
// loads and stores of `[f32; 16]` arrays, which are valid for 64 bytes.

/// Applies a two-operand intrinsic to both halves.
macro_rules! both {
    ($ty:ident, $intr:expr, $a:expr, $b:expr) => {{
        let (a, b) = ($a, $b);
        // SAFETY: AVX2 detected before any Avx2 value exists (file comment).
        unsafe { $ty(($intr)(a.0, b.0), ($intr)(a.1, b.1)) }
    }};
}

impl BitAnd for Avx2Mask {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        both!(Avx2Mask, _mm256_and_ps, self, o)
    }
}

impl BitOr for Avx2Mask {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        both!(Avx2Mask, _mm256_or_ps, self, o)
    }
}

impl Not for Avx2Mask {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        // SAFETY: AVX detected before any Avx2 value exists (file comment).
        let ones = unsafe { _mm256_castsi256_ps(_mm256_set1_epi32(-1)) };
        both!(Avx2Mask, _mm256_xor_ps, self, Avx2Mask(ones, ones))
    }
}

impl Mask for Avx2Mask {
    #[inline(always)]
    fn bits(self) -> u32 {
        // SAFETY: AVX detected before any Avx2 value exists (file comment).
        unsafe { _mm256_movemask_ps(self.0) as u32 | (_mm256_movemask_ps(self.1) as u32) << 8 }
    }
    #[inline(always)]
    fn from_bits(bits: u32) -> Self {
        // SAFETY: AVX2 detected before any Avx2 value exists (file comment).
        #[inline(always)]
        unsafe fn half(b: u32) -> __m256 {
            // SAFETY: AVX2 detected before any Avx2 value exists (file comment).
            unsafe {
                let lane_bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
                let b = _mm256_and_si256(_mm256_set1_epi32(b as i32), lane_bit);
                _mm256_castsi256_ps(_mm256_cmpeq_epi32(b, lane_bit))
            }
        }
        // SAFETY: AVX2 detected before any Avx2 value exists (file comment).
        unsafe { Avx2Mask(half(bits & 0xff), half(bits >> 8 & 0xff)) }
    }
    #[inline(always)]
    fn and_not(self, other: Self) -> Self {
        // `andnot(a, b)` is `!a & b`.
        both!(Avx2Mask, _mm256_andnot_ps, other, self)
    }
}

macro_rules! avx_op {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for Avx2 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                both!(Avx2, $intr, self, o)
            }
        }
    };
}
avx_op!(Add, add, _mm256_add_ps);
avx_op!(Sub, sub, _mm256_sub_ps);
avx_op!(Mul, mul, _mm256_mul_ps);
avx_op!(Div, div, _mm256_div_ps);

impl Neg for Avx2 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        both!(Avx2, _mm256_xor_ps, self, Avx2::splat(-0.0))
    }
}

macro_rules! avx_cmp {
    ($f:ident, $pred:ident) => {
        #[inline(always)]
        fn $f(self, o: Self) -> Avx2Mask {
            both!(Avx2Mask, _mm256_cmp_ps::<$pred>, self, o)
        }
    };
}

/// `_mm256_andnot_ps` with the operands the other way round: `a & !b`.
#[inline(always)]
unsafe fn and_not_ps(a: __m256, b: __m256) -> __m256 {
    // SAFETY: AVX detected before any Avx2 value exists (file comment).
    unsafe { _mm256_andnot_ps(b, a) }
}

impl Lanes for Avx2 {
    type Mask = Avx2Mask;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        // SAFETY: AVX detected before any Avx2 value exists (file comment).
        let h = unsafe { _mm256_set1_ps(v) };
        Avx2(h, h)
    }
    #[inline(always)]
    fn from_array(a: [f32; N]) -> Self {
        // SAFETY: AVX detected (file comment); `a` is 64 readable bytes.
        unsafe {
            Avx2(
                _mm256_loadu_ps(a.as_ptr()),
                _mm256_loadu_ps(a.as_ptr().add(8)),
            )
        }
    }
    #[inline(always)]
    fn to_array(self) -> [f32; N] {
        let mut a = [0.0; N];
        // SAFETY: AVX detected (file comment); `a` is 64 writable bytes.
        unsafe {
            _mm256_storeu_ps(a.as_mut_ptr(), self.0);
            _mm256_storeu_ps(a.as_mut_ptr().add(8), self.1);
        }
        a
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        // SAFETY: AVX detected before any Avx2 value exists (file comment).
        unsafe { Avx2(_mm256_sqrt_ps(self.0), _mm256_sqrt_ps(self.1)) }
    }
    #[inline(always)]
    fn floor(self) -> Self {
        // SAFETY: AVX detected before any Avx2 value exists (file comment).
        unsafe { Avx2(_mm256_floor_ps(self.0), _mm256_floor_ps(self.1)) }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        both!(Avx2, and_not_ps, self, Avx2::splat(-0.0))
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        // `minps` returns the second operand unless the first is smaller: glam's min.
        both!(Avx2, _mm256_min_ps, self, o)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        both!(Avx2, _mm256_max_ps, self, o)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        let s = Avx2::splat(-0.0);
        let magnitude = both!(Avx2, and_not_ps, self, s);
        let sign = both!(Avx2, _mm256_and_ps, sign, s);
        both!(Avx2, _mm256_or_ps, magnitude, sign)
    }
    avx_cmp!(lt, _CMP_LT_OQ);
    avx_cmp!(le, _CMP_LE_OQ);
    avx_cmp!(gt, _CMP_GT_OQ);
    avx_cmp!(ge, _CMP_GE_OQ);
    avx_cmp!(ne, _CMP_NEQ_UQ);
    #[inline(always)]
    fn select(m: Avx2Mask, a: Self, b: Self) -> Self {
        // SAFETY: AVX detected before any Avx2 value exists (file comment).
        unsafe {
            Avx2(
                _mm256_blendv_ps(b.0, a.0, m.0),
                _mm256_blendv_ps(b.1, a.1, m.1),
            )
        }
    }
    #[inline(always)]
    fn step_ulps(self, n: Self) -> Self {
        #[inline(always)]
        unsafe fn half(c: __m256, n: __m256) -> __m256 {
            // SAFETY: AVX2 detected before any Avx2 value exists (file comment).
            unsafe {
                // `(256 · n) as i32`: |n| ≤ 1, so truncation never saturates.
                let o = _mm256_cvttps_epi32(_mm256_mul_ps(_mm256_set1_ps(256.0), n));
                let bits = _mm256_castps_si256(c);
                let up = _mm256_add_epi32(bits, o);
                let down = _mm256_sub_epi32(bits, o);
                let negative = _mm256_cmp_ps::<_CMP_LT_OQ>(c, _mm256_setzero_ps());
                _mm256_blendv_ps(_mm256_castsi256_ps(up), _mm256_castsi256_ps(down), negative)
            }
        }
        both!(Avx2, half, self, n)
    }
}

/// Whether this CPU can run the AVX2 path.
pub fn available() -> bool {
    is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
}

/// [`super::kernels::render_strip`] compiled for AVX2.
///
/// # Safety
/// The CPU must support AVX2 and FMA ([`available`]).
#[target_feature(enable = "avx2,fma")]
pub unsafe fn render_strip_avx2(
    job: &super::kernels::StripJob,
    ws: &mut super::kernels::Workspace,
    out: &mut [crate::math::Color],
) -> crate::render::RayStats {
    super::kernels::render_strip::<Avx2>(job, ws, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::fast::lanes::tests::assert_ops_match_portable;

    /// Runs every op on the AVX2 and portable lanes and compares the bits.
    #[test]
    fn every_op_matches_the_portable_lanes() {
        if !available() {
            eprintln!("note: no AVX2 here, AVX2 lanes not tested");
            return;
        }
        #[target_feature(enable = "avx2,fma")]
        fn check() {
            assert_ops_match_portable::<Avx2>();
        }
        // SAFETY: AVX2 and FMA were detected just above.
        unsafe { check() }
    }
}
