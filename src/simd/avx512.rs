//! The AVX-512 lanes: sixteen in one `__m512` ([`F16`]), masks in `__mmask16` registers
//! (compares and blends need no vector of all-ones lanes); eight lanes are AVX2's.
//!
//! Private to `simd`: a kernel gets them only as [`Avx512`]'s types from [`run`], which
//! is compiled with AVX-512F (and AVX2's features) and called only after [`available`]
//! said the CPU has them; every method is `#[inline(always)]` so that it is compiled
//! inside that function. No fused multiply-add is used explicitly (and Rust never
//! contracts `a * b + c`): the kernels must round as the scalar reference does.

use super::{Isa, Kernel, LaneKind, Lanes, Mask};
use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

// SAFETY (for every `unsafe` block in this file): values of these types exist only
// inside kernels that `run` called, after `available()` found AVX-512F and AVX2's
// features on this CPU (no other code can name the types), so the AVX-512F intrinsics are
// supported; none of them touches memory except the unaligned loads and stores of
// `[f32; 16]` arrays, which are valid for 64 bytes.

/// Whether this CPU has AVX-512F and everything [`super::LaneKind::Avx2`] needs.
pub(super) fn available() -> bool {
    is_x86_feature_detected!("avx512f") && super::avx2::available()
}

/// `kernel` on the AVX-512 lanes.
///
/// # Safety
/// The CPU must have AVX-512F, AVX2, FMA, BMI1, BMI2 and LZCNT ([`available`]).
#[target_feature(enable = "avx512f,avx2,fma,bmi1,bmi2,lzcnt")]
pub(super) unsafe fn run<K: Kernel>(kernel: K) -> K::Output {
    kernel.run(Avx512(()))
}

/// The AVX-512 instruction set; only [`run`] makes one.
#[derive(Clone, Copy, Debug)]
pub(super) struct Avx512(());

impl Isa for Avx512 {
    const KIND: LaneKind = LaneKind::Avx512;
    type F8 = super::avx2::F8;
    type F16 = F16;
}

/// Sixteen lanes.
#[derive(Clone, Copy)]
pub(super) struct F16(__m512);

/// Bit `i` is lane `i`.
#[derive(Clone, Copy)]
pub(super) struct M16(__mmask16);

impl BitAnd for M16 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        M16(self.0 & o.0)
    }
}

impl BitOr for M16 {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        M16(self.0 | o.0)
    }
}

impl Not for M16 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        M16(!self.0)
    }
}

impl Mask for M16 {
    const N: usize = 16;
    #[inline(always)]
    fn bits(self) -> u32 {
        self.0 as u32
    }
    #[inline(always)]
    fn from_bits(bits: u32) -> Self {
        M16(bits as u16)
    }
}

macro_rules! avx_op {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for F16 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                // SAFETY: see the file comment.
                F16(unsafe { $intr(self.0, o.0) })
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
    // SAFETY: see the file comment.
    unsafe { _mm512_set1_epi32(i32::MIN) }
}

impl Neg for F16 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: see the file comment.
        unsafe {
            let v = _mm512_castps_si512(self.0);
            F16(_mm512_castsi512_ps(_mm512_xor_si512(v, sign_bits())))
        }
    }
}

macro_rules! avx_cmp {
    ($f:ident, $pred:ident) => {
        #[inline(always)]
        fn $f(self, o: Self) -> M16 {
            // SAFETY: see the file comment.
            M16(unsafe { _mm512_cmp_ps_mask::<$pred>(self.0, o.0) })
        }
    };
}

impl Lanes for F16 {
    const N: usize = 16;
    type Array = [f32; 16];
    type Mask = M16;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        // SAFETY: see the file comment.
        F16(unsafe { _mm512_set1_ps(v) })
    }
    #[inline(always)]
    fn from_array(a: [f32; 16]) -> Self {
        // SAFETY: see the file comment; `a` is 64 readable bytes.
        F16(unsafe { _mm512_loadu_ps(a.as_ptr()) })
    }
    #[inline(always)]
    fn to_array(self) -> [f32; 16] {
        let mut a = [0.0; 16];
        // SAFETY: see the file comment; `a` is 64 writable bytes.
        unsafe { _mm512_storeu_ps(a.as_mut_ptr(), self.0) };
        a
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        // SAFETY: see the file comment.
        F16(unsafe { _mm512_sqrt_ps(self.0) })
    }
    #[inline(always)]
    fn floor(self) -> Self {
        // SAFETY: see the file comment.
        F16(unsafe {
            _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(self.0)
        })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: see the file comment.
        F16(unsafe { _mm512_abs_ps(self.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        // `vminps` returns the second operand unless the first is smaller: glam's min.
        // SAFETY: see the file comment.
        F16(unsafe { _mm512_min_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        // SAFETY: see the file comment.
        F16(unsafe { _mm512_max_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        // SAFETY: see the file comment.
        unsafe {
            let s = sign_bits();
            let magnitude = _mm512_andnot_si512(s, _mm512_castps_si512(self.0));
            let sign = _mm512_and_si512(s, _mm512_castps_si512(sign.0));
            F16(_mm512_castsi512_ps(_mm512_or_si512(magnitude, sign)))
        }
    }
    avx_cmp!(lt, _CMP_LT_OQ);
    avx_cmp!(le, _CMP_LE_OQ);
    avx_cmp!(gt, _CMP_GT_OQ);
    avx_cmp!(ge, _CMP_GE_OQ);
    avx_cmp!(ne, _CMP_NEQ_UQ);
    #[inline(always)]
    fn select(m: M16, a: Self, b: Self) -> Self {
        // `mask_blend(k, b, a)` takes `a` where `k` is set.
        // SAFETY: see the file comment.
        F16(unsafe { _mm512_mask_blend_ps(m.0, b.0, a.0) })
    }
    #[inline(always)]
    fn step_ulps(self, n: Self) -> Self {
        // SAFETY: see the file comment.
        unsafe {
            // `(256 · n) as i32`: |n| ≤ 1, so truncation never saturates.
            let o = _mm512_cvttps_epi32(_mm512_mul_ps(_mm512_set1_ps(256.0), n.0));
            let bits = _mm512_castps_si512(self.0);
            let up = _mm512_add_epi32(bits, o);
            let down = _mm512_sub_epi32(bits, o);
            let negative = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(self.0, _mm512_setzero_ps());
            F16(_mm512_castsi512_ps(_mm512_mask_blend_epi32(
                negative, up, down,
            )))
        }
    }
}
