//! Stage 8 — getting scenes in and images out: the TOML scene reader with located errors,
//! and the image writers (atomic: a file is either complete or not written).

pub mod access;
pub mod exr_parts;
pub mod image_out;
pub mod load;
pub mod mesh;
pub mod model;
pub mod scene_file;

pub use image_out::{ImageFormat, WriteError, write_image};
pub use load::{LoadError, load, load_default, load_with};
pub use scene_file::{SceneFileError, load_scene_file, parse_scene};
