//! # whitted — a Whitted-style ray tracer
//!
//! The data flow, one module per stage:
//!
//! 1. [`camera`] turns a pixel and a sample offset into a primary [`math::Ray`];
//! 2. [`accel`] finds which [`geometry`] primitive the ray hits first (the scene's
//!    [`scene::Scene::intersect`]);
//! 3. [`shading`] computes the Phong term at the hit, with a shadow ray per light;
//! 4. [`render::integrator`] recurses into the reflected and refracted rays
//!    (`I = I_Phong + k_s·I_r + k_t·I_t`) up to the depth limit;
//! 5. [`render::renderer`] averages samples into an [`sampling::Image`] over parallel tiles,
//!    and [`io`] writes it out.
//!
//! ```
//! use whitted::prelude::*;
//!
//! let mut desc = SceneDesc::default();
//! desc.render.width = 32;
//! desc.render.height = 24;
//! let red = desc.add_material(Material::colored(Color::new(0.8, 0.1, 0.1)));
//! desc.add_object(Sphere::new(Vec3::ZERO, 1.0), red);
//! desc.lights.push(Light::point(Vec3::new(-3.0, 3.0, -3.0), Color::ONE));
//! let scene = Scene::build(desc).unwrap();
//! let out = render(&scene, &RenderOptions::default());
//! assert_eq!(out.image.pixels.len(), 32 * 24);
//! ```

pub mod accel;
pub mod bench;
pub mod camera;
pub mod farm;
pub mod geometry;
pub mod inspect;
pub mod interaction;
pub mod io;
pub mod math;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod shading;
pub mod simd;

/// The types most programs need.
pub mod prelude {
    pub use crate::accel::AccelKind;
    pub use crate::camera::CameraDesc;
    pub use crate::geometry::{Cone, Cuboid, Cylinder, Disk, Plane, Shape, Sphere, Triangle};
    pub use crate::io::{load_scene_file, parse_scene, write_image};
    pub use crate::math::{Color, Ray, Transform, Vec3};
    pub use crate::render::{RenderOptions, RenderOutput, render};
    pub use crate::sampling::Image;
    pub use crate::scene::{ObjectDesc, RenderSettings, Scene, SceneDesc};
    pub use crate::shading::{Light, Material, Pattern, PatternKind};
}
