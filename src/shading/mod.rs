//! Stage 5 — what colour a hit point sends back: materials and their patterns, lights,
//! the Phong model, and the optics of mirrors and glass.

mod light;
mod material;
pub mod optics;
mod pattern;
mod phong;
mod texture;

pub use light::{
    AreaLight, AreaShape, DirectionalLight, ExtendedLight, Falloff, Light, LightSample, PointLight,
    SpotLight, orthonormal_basis,
};
pub use material::{FresnelMode, Material};
pub use pattern::{Pattern, PatternKind};
pub use phong::{PhongTerms, phong_light};
pub use texture::{MAX_TEXELS, Texture, TextureError, srgb_to_linear};
