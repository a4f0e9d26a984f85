//! Stage 0 — the vocabulary every later stage speaks: vectors, rays, boxes, transforms,
//! robust ray spawning and deterministic random numbers.

mod aabb;
mod motion;
mod offset;
mod ray;
mod rng;
mod transform;

pub use aabb::Aabb;
pub use glam::Vec3;
pub use motion::{Keyframe, Motion};
pub use offset::offset_origin;
pub use ray::{Ray, finite_zero};
pub use rng::Rng;
pub use transform::Transform;

/// Linear RGB radiance or reflectance. Components are not clamped.
pub type Color = Vec3;
