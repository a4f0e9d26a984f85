//! Where in a pixel (and on the lens, and in the shutter) the samples go.
//!
//! - **Stratified** (the default): one sample is the pixel centre; N samples a jittered
//!   grid of `nx × ny = N` strata (the factor pair closest to square), one random point in
//!   each, drawn from the pixel's own seeded stream.
//! - **Sobol** (`[render] sampler = "sobol"`): the first N points of the (0, 2)-sequence
//!   (Sobol dimensions 0 and 1), Owen-scrambled per pixel by hashing (Burley 2020). One
//!   sample is still the pixel centre.
//! - **Halton** (`sampler = "halton"`): the first N points of the Halton sequence in bases
//!   2 and 3 (radical inverses of the sample index), scrambled per pixel by a random
//!   permutation of the digits at each digit position (a bijection per digit, so every
//!   elementary interval keeps its share of points). One sample is the pixel centre.
//!
//! The lens position and the shutter time of sample `k` come from separate streams,
//! stratified over the pixel's N samples themselves (a jittered 2D grid for the lens, N
//! 1D strata for the time) and shuffled against the film strata (Kensler's hashed
//! permutation), so every pixel covers the lens and the shutter evenly without tying
//! where a sample lands in the pixel to where it lands on the lens or in time. The film
//! offsets of the stratified sampler are drawn exactly as before these dimensions
//! existed, so a still pinhole scene renders bit for bit as the plain Whitted renderer.

use crate::math::Rng;

/// The strata grid for `n` samples: `nx · ny = n`, `nx ≤ ny`, as square as possible.
pub fn strata(n: u32) -> (u32, u32) {
    let mut nx = (n as f64).sqrt() as u32;
    while nx > 1 && !n.is_multiple_of(nx) {
        nx -= 1;
    }
    let nx = nx.max(1);
    (nx, n / nx)
}

/// Calls `f(sx, sy)` for each of the `n` sample offsets of one pixel.
#[inline]
pub fn for_each_sample(n: u32, rng: &mut Rng, mut f: impl FnMut(f32, f32)) {
    if n <= 1 {
        f(0.5, 0.5);
        return;
    }
    let (nx, ny) = strata(n);
    let (dx, dy) = (1.0 / nx as f32, 1.0 / ny as f32);
    for y in 0..ny {
        for x in 0..nx {
            let sx = (x as f32 + rng.next_f32()) * dx;
            let sy = (y as f32 + rng.next_f32()) * dy;
            f(sx.min(1.0 - f32::EPSILON), sy.min(1.0 - f32::EPSILON));
        }
    }
}

/// Which pattern places the film samples: the `[render] sampler` key.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SamplerKind {
    /// Jittered grid (the default).
    #[default]
    Stratified,
    /// Owen-scrambled Sobol (0, 2)-sequence.
    Sobol,
    /// Halton in bases 2 and 3 with per-digit random permutations.
    Halton,
}

impl SamplerKind {
    pub const NAMES: [&'static str; 3] = ["stratified", "sobol", "halton"];

    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "stratified" => Some(SamplerKind::Stratified),
            "sobol" => Some(SamplerKind::Sobol),
            "halton" => Some(SamplerKind::Halton),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// One camera sample: the offset in the pixel, the point on the unit square that the
/// camera maps onto its lens, and the fraction of the shutter interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSample {
    pub film: (f32, f32),
    pub lens: (f32, f32),
    pub time: f32,
}

/// Which dimensions beyond the film a scene needs (drawing none costs nothing).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Dims {
    pub lens: bool,
    pub time: bool,
}

/// Calls `f` with each of the `n` camera samples of pixel `(x, y)`.
#[inline]
pub fn for_each_camera_sample(
    kind: SamplerKind,
    n: u32,
    (x, y): (u32, u32),
    seed: u64,
    dims: Dims,
    mut f: impl FnMut(CameraSample),
) {
    let n = n.max(1);
    let mut extra = ExtraDims::new(x, y, seed, n, dims);
    match kind {
        SamplerKind::Stratified => {
            let mut rng = Rng::for_pixel(x, y, seed);
            let mut k = 0;
            for_each_sample(n, &mut rng, |sx, sy| {
                f(extra.sample(k, (sx, sy)));
                k += 1;
            });
        }
        SamplerKind::Sobol => {
            if n == 1 {
                f(extra.sample(0, (0.5, 0.5)));
                return;
            }
            let (s0, s1) = (extra.seeds[0], extra.seeds[1]);
            for k in 0..n {
                let sx = to_unit(owen_scramble(k.reverse_bits(), s0));
                let sy = to_unit(owen_scramble(sobol2(k), s1));
                f(extra.sample(k, (sx, sy)));
            }
        }
        SamplerKind::Halton => {
            if n == 1 {
                f(extra.sample(0, (0.5, 0.5)));
                return;
            }
            let (s0, s1) = (extra.seeds[0], extra.seeds[1]);
            for k in 0..n {
                let sx = scrambled_radical_inverse::<2, 24>(k, s0);
                let sy = scrambled_radical_inverse::<3, 16>(k, s1);
                f(extra.sample(k, (sx, sy)));
            }
        }
    }
}

/// The radical inverse of `i` in base `B` (its digits mirrored about the point) with the
/// digit at each of the `DIGITS` positions mapped by its own permutation of `0..B`, chosen
/// by hashing `seed` and the position. `B^-DIGITS` is below f32's resolution, so the
/// digits past the index's own (zeros, permuted) fill the finest stratum at random.
#[inline]
pub fn scrambled_radical_inverse<const B: u32, const DIGITS: u32>(mut i: u32, seed: u32) -> f32 {
    let inv = 1.0 / B as f64;
    let (mut r, mut f) = (0.0f64, inv);
    for d in 0..DIGITS {
        let digit = i % B;
        i /= B;
        let p = seed ^ d.wrapping_mul(0x9e37_79b9);
        r += permute(digit, B, p.wrapping_mul(0x85eb_ca6b) ^ (p >> 13)) as f64 * f;
        f *= inv;
    }
    (r as f32).min(1.0 - f32::EPSILON)
}

/// The lens and time dimensions of one pixel's samples.
struct ExtraDims {
    rng: Rng,
    n: u32,
    dims: Dims,
    /// Per-pixel hash seeds: film x/y scrambles, lens and time permutations.
    seeds: [u32; 4],
}

impl ExtraDims {
    fn new(x: u32, y: u32, seed: u64, n: u32, dims: Dims) -> Self {
        let mut rng = Rng::for_pixel(x, y, seed ^ 0xD1B5_4A32_D192_ED03);
        let seeds = [
            rng.next_u32(),
            rng.next_u32(),
            rng.next_u32(),
            rng.next_u32(),
        ];
        ExtraDims {
            rng,
            n,
            dims,
            seeds,
        }
    }

    #[inline]
    fn sample(&mut self, k: u32, film: (f32, f32)) -> CameraSample {
        let lens = if self.dims.lens {
            // A jittered grid over the lens square, its strata shuffled against the film's.
            let (nx, ny) = strata(self.n);
            let s = permute(k, self.n, self.seeds[2]);
            let (cx, cy) = (s % nx, s / nx);
            (
                ((cx as f32 + self.rng.next_f32()) / nx as f32).min(1.0 - f32::EPSILON),
                ((cy as f32 + self.rng.next_f32()) / ny as f32).min(1.0 - f32::EPSILON),
            )
        } else {
            (0.5, 0.5)
        };
        let time = if self.dims.time {
            let s = permute(k, self.n, self.seeds[3]);
            ((s as f32 + self.rng.next_f32()) / self.n as f32).min(1.0 - f32::EPSILON)
        } else {
            0.0
        };
        CameraSample { film, lens, time }
    }
}

/// `v` (a 32-bit fixed-point fraction) as a float in [0, 1).
#[inline]
fn to_unit(v: u32) -> f32 {
    (v >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// Sobol's second dimension (the first is the bit-reversed index).
#[inline]
pub fn sobol2(mut i: u32) -> u32 {
    let mut r = 0u32;
    let mut v = 1u32 << 31;
    while i != 0 {
        if i & 1 != 0 {
            r ^= v;
        }
        i >>= 1;
        v ^= v >> 1;
    }
    r
}

/// Nested uniform (Owen) scrambling of a 32-bit fraction by hashing (Laine–Karras, with
/// Burley's constants): each bit is flipped by a hash of the bits above it.
#[inline]
pub fn owen_scramble(v: u32, seed: u32) -> u32 {
    let mut x = v.reverse_bits();
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x.reverse_bits()
}

/// A pseudo-random permutation of `0..l` chosen by `p` (Kensler 2013), by cycle walking.
#[inline]
pub fn permute(mut i: u32, l: u32, p: u32) -> u32 {
    if l <= 1 {
        return 0;
    }
    let mut w = l - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    loop {
        i ^= p;
        i = i.wrapping_mul(0xe170_893d);
        i ^= p >> 16;
        i ^= (i & w) >> 4;
        i ^= p >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= p >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | p >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < l {
            break;
        }
    }
    (i.wrapping_add(p)) % l
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strata_cover_the_pixel_once_each() {
        assert_eq!(strata(1), (1, 1));
        assert_eq!(strata(4), (2, 2));
        assert_eq!(strata(6), (2, 3));
        assert_eq!(strata(7), (1, 7));
        let mut rng = Rng::new(9);
        let mut cells = [0; 16];
        for_each_sample(16, &mut rng, |sx, sy| {
            assert!((0.0..1.0).contains(&sx) && (0.0..1.0).contains(&sy));
            cells[(sy * 4.0) as usize * 4 + (sx * 4.0) as usize] += 1;
        });
        assert!(cells.iter().all(|&c| c == 1));
    }

    #[test]
    fn permutations_are_bijections() {
        for l in [1, 2, 3, 7, 16, 100] {
            for p in [0, 1, 0xdead_beef] {
                let mut seen = vec![false; l as usize];
                for i in 0..l {
                    let j = permute(i, l, p) as usize;
                    assert!(!seen[j], "l {l} p {p}");
                    seen[j] = true;
                }
            }
        }
    }

    #[test]
    fn sobol_points_are_a_0_2_net_after_scrambling() {
        // 16 points: each of the 16 cells of every elementary interval shape (1×16, 2×8,
        // 4×4, 8×2, 16×1) holds exactly one point, scrambled or not.
        for seed in [0u32, 12345] {
            let pts: Vec<(f32, f32)> = (0..16u32)
                .map(|k| {
                    (
                        to_unit(owen_scramble(k.reverse_bits(), seed)),
                        to_unit(owen_scramble(sobol2(k), seed.wrapping_mul(7) ^ 99)),
                    )
                })
                .collect();
            for bx in [1u32, 2, 4, 8, 16] {
                let by = 16 / bx;
                let mut cells = [0; 16];
                for &(x, y) in &pts {
                    let c = (y * by as f32) as u32 * bx + (x * bx as f32) as u32;
                    cells[c as usize] += 1;
                }
                assert!(cells.iter().all(|&c| c == 1), "{bx}x{by} seed {seed}");
            }
        }
    }

    #[test]
    fn halton_points_fill_every_2_by_3_stratum_after_scrambling() {
        // The first 36 points: each of the 2^2 × 3^2 boxes of [0,1)² holds one, and each
        // 1D interval of 1/32 (base 2, first 32) and 1/27 (base 3, first 27) one point.
        for seed in [0u32, 0xdead_beef] {
            let pts: Vec<(f32, f32)> = (0..36u32)
                .map(|k| {
                    (
                        scrambled_radical_inverse::<2, 24>(k, seed),
                        scrambled_radical_inverse::<3, 16>(k, seed ^ 77),
                    )
                })
                .collect();
            let mut cells = [0; 36];
            for &(x, y) in &pts {
                assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
                cells[(y * 9.0) as usize * 4 + (x * 4.0) as usize] += 1;
            }
            assert!(cells.iter().all(|&c| c == 1), "seed {seed}: {cells:?}");
            let mut x32 = [0; 32];
            pts[..32]
                .iter()
                .for_each(|p| x32[(p.0 * 32.0) as usize] += 1);
            assert!(x32.iter().all(|&c| c == 1));
            let mut y27 = [0; 27];
            pts[..27]
                .iter()
                .for_each(|p| y27[(p.1 * 27.0) as usize] += 1);
            assert!(y27.iter().all(|&c| c == 1));
        }
        // Unscrambled base 2 would put point 1 at ½; scrambling moves the sequence.
        let a = scrambled_radical_inverse::<2, 24>(1, 1);
        let b = scrambled_radical_inverse::<2, 24>(1, 2);
        assert_ne!(a, b);
    }

    #[test]
    fn lens_and_time_strata_are_covered_once_each() {
        let dims = Dims {
            lens: true,
            time: true,
        };
        for kind in [
            SamplerKind::Stratified,
            SamplerKind::Sobol,
            SamplerKind::Halton,
        ] {
            let mut lens = [0; 16];
            let mut time = [0; 16];
            for_each_camera_sample(kind, 16, (3, 4), 5, dims, |s| {
                lens[(s.lens.1 * 4.0) as usize * 4 + (s.lens.0 * 4.0) as usize] += 1;
                time[(s.time * 16.0) as usize] += 1;
            });
            assert!(lens.iter().all(|&c| c == 1), "{kind:?}");
            assert!(time.iter().all(|&c| c == 1), "{kind:?}");
        }
    }

    #[test]
    fn stratified_film_offsets_are_the_plain_sampler_s() {
        let mut plain = Vec::new();
        let mut rng = Rng::for_pixel(7, 2, 3);
        for_each_sample(9, &mut rng, |sx, sy| plain.push((sx, sy)));
        let mut got = Vec::new();
        let dims = Dims {
            lens: true,
            time: true,
        };
        for_each_camera_sample(SamplerKind::Stratified, 9, (7, 2), 3, dims, |s| {
            got.push(s.film)
        });
        assert_eq!(plain, got);
    }
}
