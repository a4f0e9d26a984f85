//! Stage 7 (fast path) — the AVX-512 lanes: one `__m512` per [`Lanes`] value, masks in
//! `__mmask16` registers (compares and blends need no vector of all-ones lanes).
//!
//! Only reached through [`render_strip_avx512`], which is compiled with AVX-512F enabled
//! and called only after `is_x86_feature_detected!` said it is there; every method is
//! `#[inline(always)]` so that it is compiled inside that function. No fused multiply-add
//! is used explicitly (and Rust never contracts `a * b + c`): the fast path must round as
//! the scalar reference does.

#![cfg(target_arch = "x86_64")]

use super::lanes::{Lanes, Mask, N};
use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

#[derive(Clone, Copy)]
pub struct Avx512(__m512);

/// Bit `i` is lane `i`.
#[derive(Clone, Copy)]
pub struct Avx512Mask(__mmask16);

// SAFETY (for every `unsafe` block in this file): these values exist only inside functions
// running after AVX-512F was detected at run time (see `render_strip_avx512`), so the
// AVX-512F intrinsics are supported by the CPU; none of them touches memory except the
// unaligned loads and stores of `[f32; 16]` arrays, which are valid for 64 bytes.

impl BitAnd for Avx512Mask {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        Avx512Mask(self.0 & o.0)
    }
}

impl BitOr for Avx512Mask {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        Avx512Mask(self.0 | o.0)
    }
}

impl Not for Avx512Mask {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        Avx512Mask(!self.0)
    }
}

impl Mask for Avx512Mask {
    #[inline(always)]
    fn bits(self) -> u32 {
        self.0 as u32
    }
    #[inline(always)]
    fn from_bits(bits: u32) -> Self {
        Avx512Mask(bits as u16)
    }
}

macro_rules! avx_op {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for Avx512 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                // SAFETY: AVX-512F detected before any Avx512 value exists (file comment).
                Avx512(unsafe { $intr(self.0, o.0) })
            }
        }
    };
}
avx_op!(Add, add, _mm512_add_ps);
avx_op!(Sub, sub, _mm512_sub_ps);
avx_op!(Mul, mul, _mm512_mul_ps);
avx_op!(Div, div, _mm512_div_ps);

/// The sign bit of every lane.
#[inline(always)]
unsafe fn sign_bits() -> __m512i {
    // SAFETY: AVX-512F detected before any Avx512 value exists (file comment).
    unsafe { _mm512_set1_epi32(i32::MIN) }
}

impl Neg for Avx512 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: AVX-512F detected before any Avx512 value exists (file comment).
        unsafe {
            let v = _mm512_castps_si512(self.0);
            Avx512(_mm512_castsi512_ps(_mm512_xor_si512(v, sign_bits())))
        }
    }
}

macro_rules! avx_cmp {
    ($f:ident, $pred:ident) => {
        #[inline(always)]
        fn $f(self, o: Self) -> Avx512Mask {
            // SAFETY: AVX-512F detected before any Avx512 value exists (file comment).
            Avx512Mask(unsafe { _mm512_cmp_ps_mask::<$pred>(self.0, o.0) })
        }
    };
}

impl Lanes for Avx512 {
    type Mask = Avx512Mask;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        // SAFETY: AVX-512F detected before any Avx512 value exists (file comment).
        Avx512(unsafe { _mm512_set1_ps(v) })
    }
    #[inline(always)]
    fn from_array(a: [f32; N]) -> Self {
        // SAFETY: AVX-512F detected (file comment); `a` is 64 readable bytes.
        Avx512(unsafe { _mm512_loadu_ps(a.as_ptr()) })
    }
    #[inline(always)]
    fn to_array(self) -> [f32; N] {
        let mut a = [0.0; N];
        // SAFETY: AVX-512F detected (file comment); `a` is 64 writable bytes.
        unsafe { _mm512_storeu_ps(a.as_mut_ptr(), self.0) };
        a
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        // SAFETY: AVX-512F detected before any Avx512 value exists (file comment).
        Avx512(unsafe { _mm512_sqrt_ps(self.0) })
    }
    #[inline(always)]
    fn floor(self) -> Self {
        // SAFETY: AVX-512F detected before any Avx512 value exists (file comment).
        Avx512(unsafe {
            _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(self.0)
        })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: AVX-512F detected before any Avx512 value exists (file comment).
        Avx512(unsafe { _mm512_abs_ps(self.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        // `vminps` returns the second operand unless the first is smaller: glam's min.
        // SAFETY: AVX-512F detected before any Avx512 value exists (file comment).
        Avx512(unsafe { _mm512_min_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        // SAFETY: AVX-512F detected before any Avx512 value exists (file comment).
        Avx512(unsafe { _mm512_max_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        // SAFETY: AVX-512F detected before any Avx512 value exists (file comment).
        unsafe {
            let s = sign_bits();
            let magnitude = _mm512_andnot_si512(s, _mm512_castps_si512(self.0));
            let sign = _mm512_and_si512(s, _mm512_castps_si512(sign.0));
            Avx512(_mm512_castsi512_ps(_mm512_or_si512(magnitude, sign)))
        }
    }
    avx_cmp!(lt, _CMP_LT_OQ);
    avx_cmp!(le, _CMP_LE_OQ);
    avx_cmp!(gt, _CMP_GT_OQ);
    avx_cmp!(ge, _CMP_GE_OQ);
    avx_cmp!(ne, _CMP_NEQ_UQ);
    #[inline(always)]
    fn select(m: Avx512Mask, a: Self, b: Self) -> Self {
        // `mask_blend(k, b, a)` takes `a` where `k` is set.
        // SAFETY: AVX-512F detected before any Avx512 value exists (file comment).
        Avx512(unsafe { _mm512_mask_blend_ps(m.0, b.0, a.0) })
    }
    #[inline(always)]
    fn step_ulps(self, n: Self) -> Self {
        // SAFETY: AVX-512F detected before any Avx512 value exists (file comment).
        unsafe {
            // `(256 · n) as i32`: |n| ≤ 1, so truncation never saturates.
            let o = _mm512_cvttps_epi32(_mm512_mul_ps(_mm512_set1_ps(256.0), n.0));
            let bits = _mm512_castps_si512(self.0);
            let up = _mm512_add_epi32(bits, o);
            let down = _mm512_sub_epi32(bits, o);
            let negative = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(self.0, _mm512_setzero_ps());
            Avx512(_mm512_castsi512_ps(_mm512_mask_blend_epi32(
                negative, up, down,
            )))
        }
    }
}

/// Whether this CPU can run the AVX-512 path.
pub fn available() -> bool {
    is_x86_feature_detected!("avx512f")
        && is_x86_feature_detected!("avx2")
        && is_x86_feature_detected!("fma")
}

/// [`super::kernels::render_strip`] compiled for AVX-512.
///
/// # Safety
/// The CPU must support AVX-512F ([`available`]).
#[target_feature(enable = "avx512f,avx2,fma")]
pub unsafe fn render_strip_avx512(
    job: &super::kernels::StripJob,
    ws: &mut super::kernels::Workspace,
    out: &mut [crate::math::Color],
) -> crate::render::RayStats {
    super::kernels::render_strip::<Avx512>(job, ws, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::fast::lanes::tests::assert_ops_match_portable;

    /// Runs every op on the AVX-512 and portable lanes and compares the bits.
    #[test]
    fn every_op_matches_the_portable_lanes() {
        if !available() {
            eprintln!("note: no AVX-512 here, AVX-512 lanes not tested");
            return;
        }
        #[target_feature(enable = "avx512f,avx2,fma")]
        fn check() {
            assert_ops_match_portable::<Avx512>();
        }
        // SAFETY: AVX-512F, AVX2 and FMA were detected just above.
        unsafe { check() }
    }
}
