//! Stage 5 — image textures: a surface colour looked up by the hit's uv.
//!
//! | property | behaviour |
//! |---|---|
//! | formats | PNG and JPEG (8 or 16 bits, grey or RGB, alpha ignored) |
//! | colour space | sRGB-encoded texels decoded to linear on load (colour maps are sRGB in OBJ/MTL and glTF) |
//! | orientation | `v = 0` is the bottom row of the image, `v = 1` the top (OBJ's convention) |
//! | filtering | bilinear between the four nearest texel centres |
//! | wrapping | repeat: `u` and `v` taken modulo 1, also across the edge when filtering |
//!
//! Texels are stored linear, so filtering averages light, not encoded values.

use crate::math::Color;
pub use crate::sampling::film::srgb_to_linear;
use glam::Vec2;
use std::path::Path;

/// Largest texture accepted, in texels (a 16k × 16k image): bounds memory to 3 GiB even
/// when a file's header claims more.
pub const MAX_TEXELS: u64 = 1 << 28;

/// Why an image cannot become a texture.
#[derive(Debug, thiserror::Error)]
pub enum TextureError {
    #[error("cannot read texture {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("cannot decode texture {path}: {message}")]
    Decode { path: String, message: String },
    #[error("texture {path} is {width}x{height}, larger than {MAX_TEXELS} texels")]
    TooLarge {
        path: String,
        width: u32,
        height: u32,
    },
}

/// A linear RGB image sampled by uv.
#[derive(Clone, PartialEq)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    /// Row-major from the top row, linear RGB.
    pub texels: Vec<Color>,
}

impl std::fmt::Debug for Texture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Texture({}x{})", self.width, self.height)
    }
}

impl Texture {
    /// Precondition: `texels.len() == width * height`, both at least 1.
    pub fn new(width: u32, height: u32, texels: Vec<Color>) -> Self {
        debug_assert!(width > 0 && height > 0);
        debug_assert_eq!(texels.len(), width as usize * height as usize);
        Self {
            width,
            height,
            texels,
        }
    }

    /// Reads a PNG or JPEG file; `name` is how errors name it.
    pub fn load(path: &Path) -> Result<Texture, TextureError> {
        let bytes = std::fs::read(path).map_err(|source| TextureError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::decode(&bytes, &path.display().to_string())
    }

    /// Decodes PNG or JPEG bytes (format from their signature), sRGB to linear.
    pub fn decode(bytes: &[u8], name: &str) -> Result<Texture, TextureError> {
        let decode_err = |e: image::ImageError| TextureError::Decode {
            path: name.to_string(),
            message: e.to_string(),
        };
        let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| TextureError::Decode {
                path: name.to_string(),
                message: e.to_string(),
            })?;
        // Check the claimed size before the decoder allocates for it.
        let (width, height) = reader.into_dimensions().map_err(decode_err)?;
        if width == 0 || height == 0 || width as u64 * height as u64 > MAX_TEXELS {
            return Err(TextureError::TooLarge {
                path: name.to_string(),
                width,
                height,
            });
        }
        let img = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| TextureError::Decode {
                path: name.to_string(),
                message: e.to_string(),
            })?
            .decode()
            .map_err(decode_err)?;
        let texels = if img.color().bytes_per_pixel() / img.color().channel_count() > 1 {
            // 16-bit: decode through a float, not an 8-bit table.
            img.to_rgb16()
                .pixels()
                .map(|p| Color::from_array(p.0.map(|c| srgb_to_linear(c as f32 / 65535.0))))
                .collect()
        } else {
            let table: Vec<f32> = (0..=255u8)
                .map(|c| srgb_to_linear(c as f32 / 255.0))
                .collect();
            img.to_rgb8()
                .pixels()
                .map(|p| Color::from_array(p.0.map(|c| table[c as usize])))
                .collect()
        };
        Ok(Texture::new(img.width(), img.height(), texels))
    }

    #[inline]
    fn texel(&self, x: i64, y: i64) -> Color {
        let x = x.rem_euclid(self.width as i64) as usize;
        let y = y.rem_euclid(self.height as i64) as usize;
        self.texels[y * self.width as usize + x]
    }

    /// Bilinear, repeating sample at `uv` (`v` up). Non-finite uvs give texel (0, 0).
    #[inline]
    pub fn sample(&self, uv: Vec2) -> Color {
        let uv = if uv.is_finite() { uv } else { Vec2::ZERO };
        // Texel centres sit at half-integers; fract keeps huge uvs from losing precision.
        let x = uv.x.rem_euclid(1.0) * self.width as f32 - 0.5;
        let y = (1.0 - uv.y.rem_euclid(1.0)) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let top = self.texel(x0, y0).lerp(self.texel(x0 + 1, y0), fx);
        let bottom = self.texel(x0, y0 + 1).lerp(self.texel(x0 + 1, y0 + 1), fx);
        top.lerp(bottom, fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2×2: top row red, green; bottom row blue, white.
    fn quad() -> Texture {
        Texture::new(2, 2, vec![Color::X, Color::Y, Color::Z, Color::ONE])
    }

    #[test]
    fn texel_centres_and_orientation() {
        let t = quad();
        // v up: (0.25, 0.75) is the centre of the top-left texel.
        assert_eq!(t.sample(Vec2::new(0.25, 0.75)), Color::X);
        assert_eq!(t.sample(Vec2::new(0.75, 0.75)), Color::Y);
        assert_eq!(t.sample(Vec2::new(0.25, 0.25)), Color::Z);
        assert_eq!(t.sample(Vec2::new(0.75, 0.25)), Color::ONE);
    }

    #[test]
    fn bilinear_and_wrapping() {
        let t = quad();
        // Midway between the centres of the four texels: their average.
        let mid = t.sample(Vec2::new(0.5, 0.5));
        assert!((mid - Color::new(0.5, 0.5, 0.5)).length() < 1e-6, "{mid:?}");
        // u = 0 lies between the left and right columns across the edge (wrap).
        let edge = t.sample(Vec2::new(0.0, 0.75));
        assert!(
            (edge - Color::new(0.5, 0.5, 0.0)).length() < 1e-6,
            "{edge:?}"
        );
        // A whole period away is the same point.
        assert_eq!(
            t.sample(Vec2::new(3.25, -0.25)),
            t.sample(Vec2::new(0.25, 0.75))
        );
    }

    #[test]
    fn png_is_decoded_from_srgb() {
        let mut img = image::RgbImage::new(1, 1);
        img.put_pixel(0, 0, image::Rgb([255, 188, 0]));
        let mut bytes = Vec::new();
        img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
        let t = Texture::decode(&bytes, "t.png").unwrap();
        let c = t.sample(Vec2::new(0.5, 0.5));
        // sRGB 188 is linear 0.5029 (encode_srgb(0.5) == 188).
        assert_eq!(c.x, 1.0);
        assert!((c.y - 0.5029).abs() < 1e-3, "{c:?}");
        assert_eq!(c.z, 0.0);
    }

    #[test]
    fn garbage_is_an_error() {
        let e = Texture::decode(b"not an image", "x.png").unwrap_err();
        assert!(e.to_string().contains("x.png"), "{e}");
    }
}
