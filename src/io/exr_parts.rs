//! OpenEXR files that hold one part of an image: the display window is the whole image,
//! the data window the part's place in it (the standard way EXR stores a crop, which
//! other tools read as such), pixels 32-bit float RGB, linear, exactly as rendered. Text
//! attributes named `whitted.*` record what a merge needs to check that parts belong
//! together.

use super::image_out::{ImageFormat, WriteError, write_atomically};
use crate::sampling::Image;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One part: its pixels, where they go, and its `whitted.*` attributes.
#[derive(Clone, Debug, PartialEq)]
pub struct ImagePart {
    /// The whole image's size (the display window).
    pub full: (u32, u32),
    /// The part's top-left corner in the whole image (the data window's origin).
    pub origin: (u32, u32),
    /// The part's pixels; its size is the data window's.
    pub image: Image,
    /// Attributes without their `whitted.` prefix.
    pub attributes: BTreeMap<String, String>,
}

/// The prefix of the attributes [`ImagePart::attributes`] holds.
pub const PREFIX: &str = "whitted.";

#[derive(Debug, thiserror::Error)]
pub enum PartError {
    #[error("`{path}`: cannot read it as an OpenEXR image part: {message}")]
    Read { path: PathBuf, message: String },
}

/// Encodes `part` as an OpenEXR file in memory.
pub fn encode_part(part: &ImagePart) -> Result<Vec<u8>, WriteError> {
    use exr::meta::attribute::{AttributeValue, IntegerBounds, Text};
    use exr::prelude::*;
    let enc_err = |message: String| WriteError::Encode {
        format: ImageFormat::Exr,
        message,
    };
    let img = &part.image;
    let (w, h) = (img.width as usize, img.height as usize);
    if w == 0 || h == 0 {
        return Err(enc_err("an image part must have at least one pixel".into()));
    }
    let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
        let c = img.get(pos.x() as u32, pos.y() as u32);
        (c.x, c.y, c.z)
    });
    let mut attrs = LayerAttributes {
        layer_position: Vec2(part.origin.0 as i32, part.origin.1 as i32),
        ..LayerAttributes::default()
    };
    for (k, v) in &part.attributes {
        attrs.other.insert(
            Text::from(format!("{PREFIX}{k}").as_str()),
            AttributeValue::Text(Text::from(v.as_str())),
        );
    }
    let layer = Layer::new((w, h), attrs, Encoding::UNCOMPRESSED, channels);
    let mut image = exr::image::Image::from_layer(layer);
    image.attributes.display_window =
        IntegerBounds::from_dimensions((part.full.0 as usize, part.full.1 as usize));
    let mut out = std::io::Cursor::new(Vec::new());
    image
        .write()
        .to_buffered(&mut out)
        .map_err(|e| enc_err(e.to_string()))?;
    Ok(out.into_inner())
}

/// Writes `part` to `path` atomically (temporary file, then rename).
pub fn write_part(path: &Path, part: &ImagePart) -> Result<(), WriteError> {
    write_atomically(path, &encode_part(part)?)
}

/// Reads an image part written by [`write_part`] (or any RGB OpenEXR file: its display
/// window, data window, pixels and `whitted.*` attributes).
pub fn read_part(path: &Path) -> Result<ImagePart, PartError> {
    use exr::meta::attribute::AttributeValue;
    use exr::prelude::*;
    let err = |message: String| PartError::Read {
        path: path.to_path_buf(),
        message,
    };
    let read = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |size: Vec2<usize>, _| crate::sampling::Image::new(size.x() as u32, size.y() as u32),
            |img: &mut crate::sampling::Image, pos: Vec2<usize>, (r, g, b): (f32, f32, f32)| {
                img.set(
                    pos.x() as u32,
                    pos.y() as u32,
                    crate::math::Color::new(r, g, b),
                );
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| err(e.to_string()))?;
    let display = read.attributes.display_window;
    let layer = read.layer_data;
    let pos = layer.attributes.layer_position;
    if display.position != Vec2(0, 0) {
        return Err(err(format!(
            "the display window starts at ({}, {}), not at (0, 0)",
            display.position.x(),
            display.position.y()
        )));
    }
    if pos.x() < 0 || pos.y() < 0 {
        return Err(err(format!(
            "the data window starts at ({}, {}), outside the image",
            pos.x(),
            pos.y()
        )));
    }
    let mut attributes = BTreeMap::new();
    for (k, v) in read
        .attributes
        .other
        .iter()
        .chain(layer.attributes.other.iter())
    {
        let key = k.to_string();
        if let (Some(name), AttributeValue::Text(t)) = (key.strip_prefix(PREFIX), v) {
            attributes.insert(name.to_string(), t.to_string());
        }
    }
    Ok(ImagePart {
        full: (display.size.x() as u32, display.size.y() as u32),
        origin: (pos.x() as u32, pos.y() as u32),
        image: layer.channel_data.pixels,
        attributes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Color;

    #[test]
    fn a_part_round_trips_with_its_window_and_attributes() {
        let mut image = Image::new(3, 2);
        image.set(0, 0, Color::new(0.1, 0.2, 0.3));
        image.set(2, 1, Color::new(7.5, -1.0, 1e-30));
        let part = ImagePart {
            full: (10, 8),
            origin: (4, 6),
            image,
            attributes: BTreeMap::from([
                ("tile".to_string(), "2/4".to_string()),
                ("scene".to_string(), "abc".to_string()),
            ]),
        };
        let dir = std::env::temp_dir().join(format!("whitted_part_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.exr");
        write_part(&path, &part).unwrap();
        let back = read_part(&path).unwrap();
        assert_eq!(back, part);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_file_that_is_not_exr_is_refused_by_name() {
        let dir = std::env::temp_dir().join(format!("whitted_part_bad_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.exr");
        std::fs::write(&path, b"not an exr").unwrap();
        let e = read_part(&path).unwrap_err().to_string();
        assert!(e.contains("bad.exr"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
