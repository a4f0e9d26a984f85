//! Where in a pixel the samples go. One sample: the centre. N samples: a jittered grid of
//! `nx × ny = N` strata (the factor pair closest to square), one random point in each,
//! drawn from the pixel's own seeded stream.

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
}
