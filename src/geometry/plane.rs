//! Infinite plane, a half-space: the side opposite the normal is inside, so a plane can
//! refract like any solid.
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `point` | [x, y, z] | required | any point on the plane |
//! | `normal` | [x, y, z] non-zero | required | outward normal (normalised on load) |

use super::{Shape, ShapeHit, Surface};
use crate::math::{Ray, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    pub point: Vec3,
    pub normal: Vec3,
}

impl Plane {
    /// Precondition: `normal` is non-zero; it is normalised here.
    pub fn new(point: Vec3, normal: Vec3) -> Self {
        debug_assert!(normal.length_squared() > 0.0);
        Self {
            point,
            normal: normal.normalize(),
        }
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<ShapeHit> {
        let denom = ray.dir.dot(self.normal);
        if denom == 0.0 {
            return None; // parallel: on or off the plane, never a single point
        }
        let t = (self.point - ray.origin).dot(self.normal) / denom;
        (t > 0.0 && t < t_max).then(|| ShapeHit::at(t))
    }

    pub fn surface(&self, ray: &Ray, hit: &ShapeHit) -> Surface {
        let p = ray.at(hit.t);
        let p = p - self.normal * (p - self.point).dot(self.normal);
        Surface::flat(p, self.normal)
    }
}

impl From<Plane> for Shape {
    fn from(s: Plane) -> Shape {
        Shape::Plane(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_from_above_and_below() {
        let p = Plane::new(Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 2.0, 0.0));
        let down = Ray::new(Vec3::new(3.0, 4.0, 1.0), Vec3::NEG_Y);
        assert!((p.intersect(&down, f32::INFINITY).unwrap().t - 3.0).abs() < 1e-6);
        let up = Ray::new(
            Vec3::new(0.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 1.0).normalize(),
        );
        let hit = p.intersect(&up, f32::INFINITY).unwrap();
        assert!((hit.t - 2.0 * 2f32.sqrt()).abs() < 1e-5);
        let s = p.surface(&up, &hit);
        assert_eq!(s.point.y, 1.0);
        assert_eq!(s.normal, Vec3::Y);
    }

    #[test]
    fn parallel_and_receding_rays_miss() {
        let p = Plane::new(Vec3::ZERO, Vec3::Y);
        assert!(
            p.intersect(&Ray::new(Vec3::Y, Vec3::X), f32::INFINITY)
                .is_none()
        );
        assert!(
            p.intersect(&Ray::new(Vec3::Y, Vec3::Y), f32::INFINITY)
                .is_none()
        );
    }
}
