//! Image writers. The format follows the extension:
//!
//! | extension | encoding |
//! |---|---|
//! | `.png` | 8-bit RGB, sRGB-encoded, clamped |
//! | `.ppm` | binary P6, 8-bit, sRGB-encoded, clamped |
//! | `.exr` | OpenEXR, 32-bit float RGB, linear, unclamped |
//! | `.pfm` | Portable Float Map (`PF`), 32-bit float RGB, linear, unclamped |
//!
//! Files are written to a temporary file beside the target and renamed over it, so an
//! existing image is never left half-written.

use crate::sampling::Image;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Png,
    Ppm,
    Exr,
    Pfm,
}

#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("cannot tell the image format of `{0}`: use .png, .ppm, .exr or .pfm")]
    UnknownFormat(PathBuf),
    #[error("cannot encode {format:?} image: {message}")]
    Encode {
        format: ImageFormat,
        message: String,
    },
    #[error("cannot write `{path}`: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl ImageFormat {
    pub fn from_path(path: &Path) -> Result<Self, WriteError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("png") => Ok(ImageFormat::Png),
            Some("ppm") => Ok(ImageFormat::Ppm),
            Some("exr") => Ok(ImageFormat::Exr),
            Some("pfm") => Ok(ImageFormat::Pfm),
            _ => Err(WriteError::UnknownFormat(path.to_path_buf())),
        }
    }
}

/// Encodes `image` in `format` into memory.
pub fn encode(image: &Image, format: ImageFormat) -> Result<Vec<u8>, WriteError> {
    let enc_err = |message: String| WriteError::Encode { format, message };
    match format {
        ImageFormat::Png => {
            let rgb = image::RgbImage::from_raw(image.width, image.height, image.to_srgb8())
                .ok_or_else(|| enc_err("buffer size mismatch".into()))?;
            let mut out = std::io::Cursor::new(Vec::new());
            rgb.write_to(&mut out, image::ImageFormat::Png)
                .map_err(|e| enc_err(e.to_string()))?;
            Ok(out.into_inner())
        }
        ImageFormat::Ppm => {
            let mut out = format!("P6\n{} {}\n255\n", image.width, image.height).into_bytes();
            out.extend(image.to_srgb8());
            Ok(out)
        }
        ImageFormat::Pfm => {
            // Little-endian is a negative scale; rows run bottom to top.
            let mut out = format!("PF\n{} {}\n-1.0\n", image.width, image.height).into_bytes();
            for y in (0..image.height).rev() {
                for x in 0..image.width {
                    for v in image.get(x, y).to_array() {
                        out.extend_from_slice(&v.to_le_bytes());
                    }
                }
            }
            Ok(out)
        }
        ImageFormat::Exr => {
            use exr::prelude::*;
            let (w, h) = (image.width as usize, image.height as usize);
            let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
                let c = image.get(pos.x() as u32, pos.y() as u32);
                (c.x, c.y, c.z)
            });
            let img = exr::image::Image::from_channels((w, h), channels);
            let mut out = std::io::Cursor::new(Vec::new());
            img.write()
                .to_buffered(&mut out)
                .map_err(|e| enc_err(e.to_string()))?;
            Ok(out.into_inner())
        }
    }
}

/// Writes `image` to `path` atomically, in the format its extension names.
pub fn write_image(path: &Path, image: &Image) -> Result<(), WriteError> {
    let format = ImageFormat::from_path(path)?;
    let bytes = encode(image, format)?;
    write_atomically(path, &bytes)
}

/// Writes `bytes` to a temporary file in `path`'s folder, then renames it over `path`.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let io_err = |source| WriteError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io_err)
}
