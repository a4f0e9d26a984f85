//! The image the renderer fills: linear RGB floats, row 0 at the top.

use crate::math::Color;

#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Color>,
}

impl Image {
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            pixels: vec![Color::ZERO; width as usize * height as usize],
        }
    }

    #[inline]
    pub fn get(&self, x: u32, y: u32) -> Color {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    #[inline]
    pub fn set(&mut self, x: u32, y: u32, c: Color) {
        let w = self.width as usize;
        self.pixels[y as usize * w + x as usize] = c;
    }

    /// 8-bit sRGB-encoded RGB, clamped to [0, 1] first. In parallel: a `powf` per
    /// channel made it a third of a 1080p lecture render's wall time on one thread.
    pub fn to_srgb8(&self) -> Vec<u8> {
        use rayon::prelude::*;
        const PIXELS: usize = 16 * 1024;
        let mut out = vec![0u8; self.pixels.len() * 3];
        out.par_chunks_mut(3 * PIXELS)
            .zip(self.pixels.par_chunks(PIXELS))
            .for_each(|(bytes, pixels)| {
                for (rgb, c) in bytes.chunks_exact_mut(3).zip(pixels) {
                    for (b, v) in rgb.iter_mut().zip(c.to_array()) {
                        *b = encode_srgb(v);
                    }
                }
            });
        out
    }
}

/// Linear → sRGB transfer, clamped, rounded to 8 bits.
#[inline]
pub fn encode_srgb(linear: f32) -> u8 {
    let v = if linear.is_nan() {
        0.0
    } else {
        linear.clamp(0.0, 1.0)
    };
    let s = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// sRGB 8-bit → linear.
pub fn decode_srgb(v: u8) -> f32 {
    srgb_to_linear(v as f32 / 255.0)
}

/// The sRGB transfer function inverted, for values in [0, 1].
pub fn srgb_to_linear(s: f32) -> f32 {
    if s <= 0.04045 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trip_and_clamp() {
        assert_eq!(encode_srgb(0.0), 0);
        assert_eq!(encode_srgb(1.0), 255);
        assert_eq!(encode_srgb(7.0), 255);
        assert_eq!(encode_srgb(-1.0), 0);
        assert_eq!(encode_srgb(0.5), 188); // 0.5 linear is 73.5 % in sRGB
        for v in 0..=255u8 {
            assert_eq!(encode_srgb(decode_srgb(v)), v);
        }
    }
}
