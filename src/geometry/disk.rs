//! Flat disk, one-sided in geometry but visible from both sides.
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `center` | [x, y, z] | required | centre |
//! | `normal` | [x, y, z] non-zero | required | facing direction (normalised on load) |
//! | `radius` | number > 0 | required | radius |
//!
//! Patterns on a disk are evaluated in its own frame (normal along y), so rings are
//! concentric and checkers lie flat whatever way the disk faces.

use super::{Shape, ShapeHit, Surface, disk_bounds, orthonormal_basis};
use crate::math::{Aabb, Ray, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Disk {
    pub center: Vec3,
    pub normal: Vec3,
    pub radius: f32,
    tangent: Vec3,
    bitangent: Vec3,
}

impl Disk {
    /// Preconditions: `normal` non-zero (normalised here), `radius > 0`.
    pub fn new(center: Vec3, normal: Vec3, radius: f32) -> Self {
        debug_assert!(normal.length_squared() > 0.0 && radius > 0.0);
        let normal = normal.normalize();
        let (tangent, bitangent) = orthonormal_basis(normal);
        Self {
            center,
            normal,
            radius,
            tangent,
            bitangent,
        }
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<ShapeHit> {
        let denom = ray.dir.dot(self.normal);
        if denom == 0.0 {
            return None;
        }
        let t = (self.center - ray.origin).dot(self.normal) / denom;
        if !(t > 0.0 && t < t_max) {
            return None;
        }
        let r = ray.at(t) - self.center;
        let r = r - self.normal * r.dot(self.normal);
        (r.length_squared() <= self.radius * self.radius).then(|| ShapeHit::at(t))
    }

    pub fn surface(&self, ray: &Ray, hit: &ShapeHit) -> Surface {
        let r = ray.at(hit.t) - self.center;
        let r = r - self.normal * r.dot(self.normal);
        Surface {
            point: self.center + r,
            normal: self.normal,
            shading_normal: self.normal,
            pattern_point: Vec3::new(r.dot(self.tangent), 0.0, r.dot(self.bitangent)),
        }
    }

    pub fn bounds(&self) -> Aabb {
        disk_bounds(self.center, self.normal, self.radius)
    }
}

impl From<Disk> for Shape {
    fn from(s: Disk) -> Shape {
        Shape::Disk(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inside_and_outside_the_rim() {
        let d = Disk::new(Vec3::new(0.0, 0.0, 4.0), Vec3::NEG_Z, 1.0);
        let hit = d.intersect(&Ray::new(Vec3::new(0.5, 0.5, 0.0), Vec3::Z), f32::INFINITY);
        assert!((hit.unwrap().t - 4.0).abs() < 1e-6);
        assert!(
            d.intersect(&Ray::new(Vec3::new(0.8, 0.8, 0.0), Vec3::Z), f32::INFINITY)
                .is_none()
        );
        // Seen from behind as well.
        assert!(
            d.intersect(
                &Ray::new(Vec3::new(0.0, 0.0, 9.0), Vec3::NEG_Z),
                f32::INFINITY
            )
            .is_some()
        );
    }

    #[test]
    fn pattern_point_lies_in_the_disk_frame() {
        let d = Disk::new(Vec3::new(0.0, 0.0, 4.0), Vec3::NEG_Z, 1.0);
        let ray = Ray::new(Vec3::new(0.6, 0.0, 0.0), Vec3::Z);
        let s = d.surface(&ray, &d.intersect(&ray, f32::INFINITY).unwrap());
        assert!((s.pattern_point.length() - 0.6).abs() < 1e-6);
        assert_eq!(s.pattern_point.y, 0.0);
    }
}
