//! The hit record between the stages: what geometry reports about the closest hit and
//! what shading reads. It has a module of its own so that shapes and materials both
//! depend on it and not on each other.

use crate::math::{Color, Vec3};
use glam::Vec2;

/// Surface data at the closest hit, in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceInteraction {
    pub t: f32,
    pub point: Vec3,
    /// Unit geometric normal pointing out of the solid (not yet turned towards the ray).
    pub normal: Vec3,
    /// Unit shading normal, on the same side as `normal`.
    pub shading_normal: Vec3,
    /// Object-space point at which patterns are evaluated.
    pub pattern_point: Vec3,
    /// Texture coordinates (meshes; 0 elsewhere).
    pub uv: Vec2,
    /// Interpolated vertex colour, multiplied into the surface colour (white elsewhere).
    pub color: Color,
    /// Where shadow rays start (before the offset along the normal): `point`, or on smooth
    /// meshes the point lifted onto the smooth surface against the shadow terminator.
    pub shadow_point: Vec3,
    pub primitive: u32,
}
