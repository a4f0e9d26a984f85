//! A ray `r(t) = origin + t·dir`, the lecture's parametric form.

use super::Vec3;

/// A ray. `dir` is unit length for rays made by the camera and the integrator; rays moved
/// into an object's space keep their (possibly scaled) direction so that `t` is unchanged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
    /// Time within the shutter interval (0 for a still camera).
    pub time: f32,
}

impl Ray {
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Self {
            origin,
            dir,
            time: 0.0,
        }
    }

    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }

    /// Whether origin, direction and time are all finite. Other rays hit nothing: a NaN
    /// or an infinity makes every shape's test and every box test meaningless, and some
    /// tests would still report a `t` while others would not, so that which object such
    /// a ray "hits" would depend on the accelerator.
    #[inline]
    pub fn is_finite(&self) -> bool {
        finite_zero(self.origin, self.dir) + self.time * 0.0 == 0.0
    }
}

/// Zero when every component of `a` and `b` is finite, NaN otherwise: `x · 0` is ±0 for
/// a finite `x` and NaN for an infinity or a NaN, so one sum tests all six numbers, with
/// no branch for each (a ray's origin and direction, here and in the triangle tree's
/// `TriangleRay::traceable`).
#[inline(always)]
pub fn finite_zero(a: Vec3, b: Vec3) -> f32 {
    let z = a * 0.0 + b * 0.0;
    z.x + z.y + z.z
}
