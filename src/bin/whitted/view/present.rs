//! From the accumulated linear image to the window's pixels: mean of the samples, sRGB
//! encoding through a table (a `powf` per channel would cost more than a fast frame), and
//! nearest-neighbour upscaling of a reduced-resolution frame to the window, rows in
//! parallel.

use rayon::prelude::*;
use whitted::math::Color;
use whitted::sampling::film::encode_srgb;

/// Entries of the linear → sRGB table over [0, 1]. Fine enough that the table agrees with
/// [`encode_srgb`] to within one level everywhere (tested).
const LUT_SIZE: usize = 1 << 14;

/// Linear [0, 1] → 8-bit sRGB by table.
pub struct SrgbTable {
    table: Vec<u8>,
}

impl Default for SrgbTable {
    fn default() -> Self {
        let table = (0..LUT_SIZE)
            .map(|i| encode_srgb(i as f32 / (LUT_SIZE - 1) as f32))
            .collect();
        SrgbTable { table }
    }
}

impl SrgbTable {
    #[inline]
    pub fn encode(&self, linear: f32) -> u8 {
        // NaN and negatives go to 0 (`as` saturates and maps NaN to 0), above 1 to 255.
        let i = (linear * (LUT_SIZE - 1) as f32 + 0.5) as usize;
        self.table[i.min(LUT_SIZE - 1)]
    }

    /// `0x00RRGGBB`, softbuffer's pixel format.
    #[inline]
    pub fn pixel(&self, c: Color) -> u32 {
        (self.encode(c.x) as u32) << 16 | (self.encode(c.y) as u32) << 8 | self.encode(c.z) as u32
    }
}

/// Writes the mean of `sum` (`src_w × src_h` sums of `samples` images) into `dst`
/// (`dst_w × dst_h`, row-major `0x00RRGGBB`), scaled by nearest neighbour. A reduced
/// frame is encoded once into `scratch` and then only copied, so upscaling costs memory
/// traffic, not a table look-up per window pixel.
pub fn blit(
    table: &SrgbTable,
    sum: &[Color],
    (src_w, src_h): (u32, u32),
    samples: u32,
    dst: &mut [u32],
    (dst_w, dst_h): (u32, u32),
    scratch: &mut Vec<u32>,
) {
    debug_assert_eq!(sum.len(), src_w as usize * src_h as usize);
    debug_assert_eq!(dst.len(), dst_w as usize * dst_h as usize);
    if src_w == 0 || src_h == 0 || dst_w == 0 {
        dst.fill(0);
        return;
    }
    let k = 1.0 / samples.max(1) as f32;
    let encode = |out: &mut [u32], rows: &[Color]| {
        for (d, s) in out.iter_mut().zip(rows) {
            *d = table.pixel(*s * k);
        }
    };
    let row = src_w as usize;
    if (src_w, src_h) == (dst_w, dst_h) {
        dst.par_chunks_mut(row)
            .zip(sum.par_chunks(row))
            .for_each(|(d, s)| encode(d, s));
        return;
    }
    scratch.clear();
    scratch.resize(sum.len(), 0);
    scratch
        .par_chunks_mut(row)
        .zip(sum.par_chunks(row))
        .for_each(|(d, s)| encode(d, s));
    let encoded = &scratch[..];
    // Source column of each destination column (pixel centres mapped).
    let columns: Vec<usize> = (0..dst_w)
        .map(|x| ((x as u64 * src_w as u64 + src_w as u64 / 2) / dst_w as u64) as usize)
        .map(|c| c.min(row - 1))
        .collect();
    dst.par_chunks_mut(dst_w as usize)
        .enumerate()
        .for_each(|(y, out)| {
            let sy = ((y as u64 * src_h as u64 + src_h as u64 / 2) / dst_h.max(1) as u64)
                .min(src_h as u64 - 1) as usize;
            let src = &encoded[sy * row..(sy + 1) * row];
            for (d, &c) in out.iter_mut().zip(&columns) {
                *d = src[c];
            }
        });
}

/// `0x00RRGGBB` pixels → RGB bytes (for saving what the window shows).
pub fn to_rgb8(pixels: &[u32]) -> Vec<u8> {
    pixels
        .iter()
        .flat_map(|&p| [(p >> 16) as u8, (p >> 8) as u8, p as u8])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_agrees_with_encode_srgb_within_one_level() {
        let t = SrgbTable::default();
        for i in 0..=100_000 {
            let v = i as f32 / 100_000.0;
            let d = t.encode(v) as i32 - encode_srgb(v) as i32;
            assert!(d.abs() <= 1, "{v}: {} vs {}", t.encode(v), encode_srgb(v));
        }
        assert_eq!(t.encode(-1.0), 0);
        assert_eq!(t.encode(f32::NAN), 0);
        assert_eq!(t.encode(7.0), 255);
        assert_eq!(t.encode(1.0), 255);
        assert_eq!(t.pixel(Color::new(1.0, 0.0, 1.0)), 0x00ff_00ff);
    }

    #[test]
    fn blit_averages_and_upscales_by_nearest_neighbour() {
        let t = SrgbTable::default();
        // 2 × 1 source, sums of 4 samples: mean 1.0 (white) and 0.0 (black).
        let sum = [Color::splat(4.0), Color::ZERO];
        let mut dst = vec![7u32; 4 * 2];
        blit(&t, &sum, (2, 1), 4, &mut dst, (4, 2), &mut Vec::new());
        let w = 0x00ff_ffff;
        assert_eq!(dst, vec![w, w, 0, 0, w, w, 0, 0]);
        // Same size: a straight copy.
        let mut one = vec![0u32; 2];
        blit(&t, &sum, (2, 1), 4, &mut one, (2, 1), &mut Vec::new());
        assert_eq!(one, vec![w, 0]);
        assert_eq!(to_rgb8(&[0x0012_3456]), vec![0x12, 0x34, 0x56]);
    }

    #[test]
    fn blit_downscale_picks_centres() {
        let t = SrgbTable::default();
        // 4 source columns onto 2: columns 1 and 3 (the centres of each pair, rounded up).
        let sum = [Color::ZERO, Color::ONE, Color::ZERO, Color::ONE];
        let mut dst = vec![0u32; 2];
        blit(&t, &sum, (4, 1), 1, &mut dst, (2, 1), &mut Vec::new());
        assert_eq!(dst, vec![0x00ff_ffff, 0x00ff_ffff]);
    }
}
