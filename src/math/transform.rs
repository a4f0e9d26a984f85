//! Affine transforms with their inverse and the normal matrix precomputed.

use super::{Ray, Vec3};
use glam::{Affine3A, Mat3, Mat3A};

/// `world_from_object`, its inverse, and the matrix for normals (inverse transpose).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    pub world_from_object: Affine3A,
    pub object_from_world: Affine3A,
    normal_to_world: Mat3A,
}

impl Transform {
    /// Returns `None` when the matrix is not invertible (a zero scale, say).
    pub fn new(world_from_object: Affine3A) -> Option<Self> {
        let det = world_from_object.matrix3.determinant();
        if !det.is_finite() || det.abs() < 1e-12 {
            return None;
        }
        let object_from_world = world_from_object.inverse();
        if !object_from_world.is_finite() {
            return None;
        }
        let normal_to_world = Mat3A::from(Mat3::from(object_from_world.matrix3).transpose());
        Some(Self {
            world_from_object,
            object_from_world,
            normal_to_world,
        })
    }

    pub fn identity() -> Self {
        Self::new(Affine3A::IDENTITY).expect("identity is invertible")
    }

    pub fn translate(v: Vec3) -> Self {
        Self::new(Affine3A::from_translation(v)).expect("translation is invertible")
    }

    /// Then `self`, then `next` (in world order: `next · self`).
    pub fn then(&self, next: &Transform) -> Option<Self> {
        Self::new(next.world_from_object * self.world_from_object)
    }

    /// The ray in object space; its direction is not renormalised, so `t` is unchanged.
    #[inline]
    pub fn ray_to_object(&self, ray: &Ray) -> Ray {
        Ray {
            origin: self.object_from_world.transform_point3(ray.origin),
            dir: self.object_from_world.transform_vector3(ray.dir),
            time: ray.time,
        }
    }

    #[inline]
    pub fn point_to_world(&self, p: Vec3) -> Vec3 {
        self.world_from_object.transform_point3(p)
    }

    /// A normal to world space, normalised.
    #[inline]
    pub fn normal_to_world(&self, n: Vec3) -> Vec3 {
        (self.normal_to_world * n).normalize()
    }

    pub fn is_identity(&self) -> bool {
        self.world_from_object == Affine3A::IDENTITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_stay_perpendicular_under_non_uniform_scale() {
        let t = Transform::new(Affine3A::from_scale(Vec3::new(4.0, 1.0, 1.0))).unwrap();
        // The plane x + y = 0 has normal (1,1,0); scaled by 4 in x it becomes x/4 + y = 0.
        let n = t.normal_to_world(Vec3::new(1.0, 1.0, 0.0));
        let tangent = t
            .world_from_object
            .transform_vector3(Vec3::new(1.0, -1.0, 0.0));
        assert!(n.dot(tangent).abs() < 1e-6);
        assert!((n - Vec3::new(0.25, 1.0, 0.0).normalize()).length() < 1e-6);
    }

    #[test]
    fn singular_matrices_are_refused() {
        assert!(Transform::new(Affine3A::from_scale(Vec3::new(1.0, 0.0, 1.0))).is_none());
    }
}
