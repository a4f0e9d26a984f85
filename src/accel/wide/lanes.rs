//! Eight `f32` lanes, the vocabulary of the wide BVH's kernels: one node test covers the
//! eight children of a node, one triangle test covers a leaf's block of up to eight
//! triangles.
//!
//! [`Portable`] is plain arrays (LLVM turns them into whatever SIMD the target has, SSE2
//! on any x86-64, NEON on aarch64); [`Avx2`] is `__m256`, and exists only as a token that
//! [`Avx2::detect`] hands out after `is_x86_feature_detected!` said yes. Kernels are generic
//! over [`Lanes`] and marked `#[inline(always)]`, so that instantiated inside a
//! `#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt")]` entry point they compile to
//! AVX2 code. (The bit instructions come with every AVX2 CPU, Haswell and Zen on; with
//! BMI1 the walks' lowest-bit searches are `tzcnt`, one cycle, where `bsf` takes several
//! on Zen 1.)
//!
//! There is no fused multiply-add on purpose: the triangle kernel must round as the
//! scalar triangle test does (see `block.rs`).

/// Eight-lane float operations. Comparisons return a bit mask (bit `i` = lane `i`).
pub trait Lanes: Copy {
    type F: Copy;
    fn splat(self, x: f32) -> Self::F;
    fn load(self, p: &[f32; 8]) -> Self::F;
    /// Lanes `i < n` are the floats whose bits are `w[i]`, the others `0.0` (`n` is
    /// clamped to `w.len()` and 8): the words of `w` past `n`, which may be ids or the
    /// next block's (as floats: denormals or NaNs), are cleared as bits and never reach
    /// a float operation.
    fn load_prefix(self, w: &[u32], n: usize) -> Self::F;
    fn store(self, a: Self::F) -> [f32; 8];
    fn add(self, a: Self::F, b: Self::F) -> Self::F;
    fn sub(self, a: Self::F, b: Self::F) -> Self::F;
    fn mul(self, a: Self::F, b: Self::F) -> Self::F;
    fn div(self, a: Self::F, b: Self::F) -> Self::F;
    fn min(self, a: Self::F, b: Self::F) -> Self::F;
    fn max(self, a: Self::F, b: Self::F) -> Self::F;
    fn abs(self, a: Self::F) -> Self::F;
    /// `a` with its sign flipped in the lanes where `s` is negative (or −0).
    fn xor_sign(self, a: Self::F, s: Self::F) -> Self::F;
    fn le(self, a: Self::F, b: Self::F) -> u32;
    fn lt(self, a: Self::F, b: Self::F) -> u32;
    fn ne(self, a: Self::F, b: Self::F) -> u32;
}

// Kernel helpers are functions, not closures (nor `array::map`): LLVM may leave a
// closure out of line, compiled without AVX2, with a call for every intrinsic in it.

/// `p` in all lanes, per axis.
#[inline(always)]
pub fn splat3<L: Lanes>(l: L, p: crate::math::Vec3) -> [L::F; 3] {
    [l.splat(p.x), l.splat(p.y), l.splat(p.z)]
}

/// Three rows of eight.
#[inline(always)]
pub fn load3<L: Lanes>(l: L, r: &[[f32; 8]; 3]) -> [L::F; 3] {
    [l.load(&r[0]), l.load(&r[1]), l.load(&r[2])]
}

/// Plain-array lanes: the fallback on every CPU.
#[derive(Clone, Copy, Debug, Default)]
pub struct Portable;

#[inline(always)]
fn map2(a: [f32; 8], b: [f32; 8], f: impl Fn(f32, f32) -> f32) -> [f32; 8] {
    std::array::from_fn(|i| f(a[i], b[i]))
}

#[inline(always)]
fn mask(a: [f32; 8], b: [f32; 8], f: impl Fn(f32, f32) -> bool) -> u32 {
    let mut m = 0;
    for i in 0..8 {
        m |= (f(a[i], b[i]) as u32) << i;
    }
    m
}

impl Lanes for Portable {
    type F = [f32; 8];
    #[inline(always)]
    fn splat(self, x: f32) -> [f32; 8] {
        [x; 8]
    }
    #[inline(always)]
    fn load(self, p: &[f32; 8]) -> [f32; 8] {
        *p
    }
    #[inline(always)]
    fn load_prefix(self, w: &[u32], n: usize) -> [f32; 8] {
        let n = n.min(w.len());
        match w.first_chunk::<8>() {
            // The words past `n` are zeroed as integers (a select LLVM vectorises),
            // before they are floats.
            Some(w) => std::array::from_fn(|i| f32::from_bits(if i < n { w[i] } else { 0 })),
            None => std::array::from_fn(|i| if i < n { f32::from_bits(w[i]) } else { 0.0 }),
        }
    }
    #[inline(always)]
    fn store(self, a: [f32; 8]) -> [f32; 8] {
        a
    }
    #[inline(always)]
    fn add(self, a: [f32; 8], b: [f32; 8]) -> [f32; 8] {
        map2(a, b, |x, y| x + y)
    }
    #[inline(always)]
    fn sub(self, a: [f32; 8], b: [f32; 8]) -> [f32; 8] {
        map2(a, b, |x, y| x - y)
    }
    #[inline(always)]
    fn mul(self, a: [f32; 8], b: [f32; 8]) -> [f32; 8] {
        map2(a, b, |x, y| x * y)
    }
    #[inline(always)]
    fn div(self, a: [f32; 8], b: [f32; 8]) -> [f32; 8] {
        map2(a, b, |x, y| x / y)
    }
    #[inline(always)]
    fn min(self, a: [f32; 8], b: [f32; 8]) -> [f32; 8] {
        // `x < y ? x : y`, as minps does (not f32::min, which treats NaN differently).
        map2(a, b, |x, y| if x < y { x } else { y })
    }
    #[inline(always)]
    fn max(self, a: [f32; 8], b: [f32; 8]) -> [f32; 8] {
        map2(a, b, |x, y| if x > y { x } else { y })
    }
    #[inline(always)]
    fn abs(self, a: [f32; 8]) -> [f32; 8] {
        a.map(f32::abs)
    }
    #[inline(always)]
    fn xor_sign(self, a: [f32; 8], s: [f32; 8]) -> [f32; 8] {
        map2(a, s, |x, s| {
            f32::from_bits(x.to_bits() ^ (s.to_bits() & 0x8000_0000))
        })
    }
    #[inline(always)]
    fn le(self, a: [f32; 8], b: [f32; 8]) -> u32 {
        mask(a, b, |x, y| x <= y)
    }
    #[inline(always)]
    fn lt(self, a: [f32; 8], b: [f32; 8]) -> u32 {
        mask(a, b, |x, y| x < y)
    }
    #[inline(always)]
    fn ne(self, a: [f32; 8], b: [f32; 8]) -> u32 {
        mask(a, b, |x, y| x != y)
    }
}

#[cfg(target_arch = "x86_64")]
pub use avx2::Avx2;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::Lanes;
    use std::arch::x86_64::*;

    /// Proof that this CPU has AVX2, FMA, BMI1, BMI2 and LZCNT: only [`Avx2::detect`]
    /// makes one.
    #[derive(Clone, Copy, Debug)]
    pub struct Avx2(());

    impl Avx2 {
        /// `Some` when the CPU running us has AVX2, FMA, BMI1, BMI2 and LZCNT.
        pub fn detect() -> Option<Avx2> {
            (is_x86_feature_detected!("avx2")
                && is_x86_feature_detected!("fma")
                && is_x86_feature_detected!("bmi1")
                && is_x86_feature_detected!("bmi2")
                && is_x86_feature_detected!("lzcnt"))
            .then_some(Avx2(()))
        }
    }

    // SAFETY (every method below): an `Avx2` value exists only after `detect` found AVX2
    // and FMA on this CPU, so the intrinsics' target features are present; loads and
    // stores go through `[f32; 8]` references, which are valid for 32 bytes
    // (`loadu`/`storeu` need no alignment), and the masked load reads only the lanes
    // its mask enables, which lie inside its slice.
    impl Lanes for Avx2 {
        type F = __m256;
        #[inline(always)]
        fn splat(self, x: f32) -> __m256 {
            // SAFETY: see the impl.
            unsafe { _mm256_set1_ps(x) }
        }
        #[inline(always)]
        fn load(self, p: &[f32; 8]) -> __m256 {
            // SAFETY: see the impl.
            unsafe { _mm256_loadu_ps(p.as_ptr()) }
        }
        #[inline(always)]
        fn load_prefix(self, w: &[u32], n: usize) -> __m256 {
            let n = n.min(w.len()).min(8) as i32;
            // SAFETY: see the impl. With eight words or more (every row of a block: the
            // store ends in eight zero words), a plain load of `w8`'s 32 bytes, then the
            // lanes past `n` cleared by a bitwise `and` with the mask, which is not a
            // float operation (no denormal or NaN is computed with). Against the masked
            // load (`vmaskmovps`) for every row, this made incoherent rays on a Zen 1
            // EPYC 8-14% faster for closest hits and 13-17% for any hits (bunny_sub1 and
            // sub2, one thread). A shorter `w` takes the masked load: lane `i` is read
            // (its mask's sign bit set) only when `i < n`, and then `w[i]` exists;
            // disabled lanes read nothing (no fault even past the allocation) and are
            // zero. `u32` and `f32` have the same size and alignment.
            unsafe {
                let mask = _mm256_cmpgt_epi32(
                    _mm256_set1_epi32(n),
                    _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
                );
                match w.first_chunk::<8>() {
                    Some(w8) => _mm256_and_ps(
                        _mm256_loadu_ps(w8.as_ptr().cast::<f32>()),
                        _mm256_castsi256_ps(mask),
                    ),
                    None => _mm256_maskload_ps(w.as_ptr().cast::<f32>(), mask),
                }
            }
        }
        #[inline(always)]
        fn store(self, a: __m256) -> [f32; 8] {
            let mut out = [0.0f32; 8];
            // SAFETY: see the impl.
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), a) };
            out
        }
        #[inline(always)]
        fn add(self, a: __m256, b: __m256) -> __m256 {
            // SAFETY: see the impl.
            unsafe { _mm256_add_ps(a, b) }
        }
        #[inline(always)]
        fn sub(self, a: __m256, b: __m256) -> __m256 {
            // SAFETY: see the impl.
            unsafe { _mm256_sub_ps(a, b) }
        }
        #[inline(always)]
        fn mul(self, a: __m256, b: __m256) -> __m256 {
            // SAFETY: see the impl.
            unsafe { _mm256_mul_ps(a, b) }
        }
        #[inline(always)]
        fn div(self, a: __m256, b: __m256) -> __m256 {
            // SAFETY: see the impl.
            unsafe { _mm256_div_ps(a, b) }
        }
        #[inline(always)]
        fn min(self, a: __m256, b: __m256) -> __m256 {
            // SAFETY: see the impl.
            unsafe { _mm256_min_ps(a, b) }
        }
        #[inline(always)]
        fn max(self, a: __m256, b: __m256) -> __m256 {
            // SAFETY: see the impl.
            unsafe { _mm256_max_ps(a, b) }
        }
        #[inline(always)]
        fn abs(self, a: __m256) -> __m256 {
            // SAFETY: see the impl.
            unsafe { _mm256_andnot_ps(_mm256_set1_ps(-0.0), a) }
        }
        #[inline(always)]
        fn xor_sign(self, a: __m256, s: __m256) -> __m256 {
            // SAFETY: see the impl.
            unsafe { _mm256_xor_ps(a, _mm256_and_ps(s, _mm256_set1_ps(-0.0))) }
        }
        #[inline(always)]
        fn le(self, a: __m256, b: __m256) -> u32 {
            // SAFETY: see the impl.
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(a, b)) as u32 }
        }
        #[inline(always)]
        fn lt(self, a: __m256, b: __m256) -> u32 {
            // SAFETY: see the impl.
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(a, b)) as u32 }
        }
        #[inline(always)]
        fn ne(self, a: __m256, b: __m256) -> u32 {
            // SAFETY: see the impl.
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_NEQ_OQ>(a, b)) as u32 }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check<L: Lanes>(l: L) {
        let a = [1.0, -2.0, 3.0, -0.0, 5.0, 6.5, -7.0, 8.0];
        let b = [2.0, -2.0, 1.0, 0.0, -5.0, 6.0, 7.0, 9.0];
        let (va, vb) = (l.load(&a), l.load(&b));
        assert_eq!(l.store(l.add(va, vb))[2], 4.0);
        assert_eq!(l.store(l.sub(va, vb))[4], 10.0);
        assert_eq!(l.store(l.mul(va, vb))[7], 72.0);
        assert_eq!(l.store(l.min(va, vb))[6], -7.0);
        assert_eq!(l.store(l.max(va, vb))[6], 7.0);
        assert_eq!(l.store(l.abs(va))[1], 2.0);
        assert_eq!(l.store(l.xor_sign(va, vb))[4], -5.0);
        assert_eq!(l.store(l.xor_sign(va, vb))[1], 2.0);
        assert_eq!(l.le(va, vb), 0b1100_1011);
        assert_eq!(l.lt(va, vb), 0b1100_0001);
        assert_eq!(l.ne(va, vb), 0b1111_0101);
        assert_eq!(l.store(l.div(l.splat(1.0), l.splat(4.0)))[3], 0.25);
        // Prefix loads (a plain load and a mask from eight words on, a masked load
        // for shorter slices): the words' floats in the first lanes, zeros after,
        // whatever follows the slice (here NaN and denormal bits, which must not leak
        // in).
        let words: Vec<u32> = a
            .iter()
            .map(|x| x.to_bits())
            .chain([f32::NAN.to_bits(), 1, 2, 3, 4, 5, 6, 7])
            .collect();
        for start in 0..=words.len() {
            let w = &words[start..];
            for n in 0..=9 {
                let got = l.store(l.load_prefix(w, n));
                let want: [u32; 8] =
                    std::array::from_fn(|i| if i < n.min(w.len()) { w[i] } else { 0 });
                assert_eq!(got.map(f32::to_bits), want, "start {start}, n = {n}");
            }
        }
    }

    #[test]
    fn portable_lanes_compute_what_they_say() {
        check(Portable);
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_lanes_agree_with_portable() {
        if let Some(l) = Avx2::detect() {
            check(l);
        }
    }
}
