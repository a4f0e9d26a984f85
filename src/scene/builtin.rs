//! The built-in default scene: the lecture's scene (checkered floor, mirror and glass
//! spheres, a matte box, a cylinder and a cone under two point lights), kept as a scene
//! file so that it is also an example of the format.

/// The default scene's TOML text (also `scenes/default.toml`).
pub fn default_scene_toml() -> &'static str {
    include_str!("../../scenes/default.toml")
}
