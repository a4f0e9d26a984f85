//! Triangle, with optional per-vertex normals for smooth shading.
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `vertices` | 3 × [x, y, z] | required | corners, not collinear |
//! | `normals` | 3 × [x, y, z] | none | vertex normals, interpolated for shading |
//!
//! Möller–Trumbore intersection, two-sided. The geometric normal follows the winding
//! (`(v1 − v0) × (v2 − v0)`) unless vertex normals are given, in which case it is turned
//! to their side, so that "outside" means what the modeller's normals say.

use super::{Shape, ShapeHit, Surface};
use crate::math::{Aabb, Ray, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Triangle {
    pub v0: Vec3,
    pub e1: Vec3,
    pub e2: Vec3,
    /// Unit geometric normal, already turned towards the vertex normals if any.
    normal: Vec3,
    pub normals: Option<Box<[Vec3; 3]>>,
}

impl Triangle {
    /// Precondition: the vertices are not collinear. Vertex normals are normalised here.
    pub fn new(v: [Vec3; 3], normals: Option<[Vec3; 3]>) -> Self {
        let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
        let mut normal = e1.cross(e2).normalize();
        debug_assert!(normal.is_finite(), "degenerate triangle");
        let normals = normals.map(|n| Box::new(n.map(|n| n.normalize())));
        if let Some(n) = &normals
            && normal.dot(n[0] + n[1] + n[2]) < 0.0
        {
            normal = -normal;
        }
        Self {
            v0: v[0],
            e1,
            e2,
            normal,
            normals,
        }
    }

    pub fn vertices(&self) -> [Vec3; 3] {
        [self.v0, self.v0 + self.e1, self.v0 + self.e2]
    }

    /// Twice the area; zero for degenerate triangles.
    pub fn double_area(v: &[Vec3; 3]) -> f32 {
        (v[1] - v[0]).cross(v[2] - v[0]).length()
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<ShapeHit> {
        let p = ray.dir.cross(self.e2);
        let det = self.e1.dot(p);
        if det == 0.0 {
            return None;
        }
        let inv_det = 1.0 / det;
        let s = ray.origin - self.v0;
        let u = s.dot(p) * inv_det;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let q = s.cross(self.e1);
        let v = ray.dir.dot(q) * inv_det;
        if v < 0.0 || u + v > 1.0 {
            return None;
        }
        let t = self.e2.dot(q) * inv_det;
        (t > 0.0 && t < t_max).then_some(ShapeHit { t, u, v, part: 0 })
    }

    pub fn surface(&self, _ray: &Ray, hit: &ShapeHit) -> Surface {
        // From barycentrics, not o + t·d: the error is then relative to the vertices.
        let point = self.v0 + self.e1 * hit.u + self.e2 * hit.v;
        let shading_normal = match &self.normals {
            Some(n) => {
                let w = 1.0 - hit.u - hit.v;
                (n[0] * w + n[1] * hit.u + n[2] * hit.v).normalize_or(self.normal)
            }
            None => self.normal,
        };
        Surface {
            point,
            normal: self.normal,
            shading_normal,
            pattern_point: point,
        }
    }

    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(self.vertices())
    }
}

impl From<Triangle> for Shape {
    fn from(s: Triangle) -> Shape {
        Shape::Triangle(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(normals: Option<[Vec3; 3]>) -> Triangle {
        Triangle::new([Vec3::ZERO, Vec3::X, Vec3::Y], normals)
    }

    #[test]
    fn barycentric_hit() {
        let t = tri(None);
        let ray = Ray::new(Vec3::new(0.25, 0.5, -2.0), Vec3::Z);
        let hit = t.intersect(&ray, f32::INFINITY).unwrap();
        assert!((hit.t - 2.0).abs() < 1e-6);
        assert!((hit.u - 0.25).abs() < 1e-6 && (hit.v - 0.5).abs() < 1e-6);
        let s = t.surface(&ray, &hit);
        assert_eq!(s.normal, Vec3::Z);
        assert!((s.point - Vec3::new(0.25, 0.5, 0.0)).length() < 1e-6);
    }

    #[test]
    fn outside_edges_and_parallel_miss() {
        let t = tri(None);
        assert!(
            t.intersect(&Ray::new(Vec3::new(0.6, 0.6, -1.0), Vec3::Z), f32::INFINITY)
                .is_none()
        );
        assert!(
            t.intersect(
                &Ray::new(Vec3::new(-0.1, 0.5, -1.0), Vec3::Z),
                f32::INFINITY
            )
            .is_none()
        );
        assert!(
            t.intersect(&Ray::new(Vec3::new(0.2, 0.2, 0.0), Vec3::X), f32::INFINITY)
                .is_none()
        );
    }

    #[test]
    fn interpolated_normals_and_orientation() {
        let n = [Vec3::NEG_Z, Vec3::new(1.0, 0.0, -1.0), Vec3::NEG_Z];
        let t = tri(Some(n));
        let ray = Ray::new(Vec3::new(0.5, 0.0, -1.0), Vec3::Z);
        let hit = t.intersect(&ray, f32::INFINITY).unwrap();
        let s = t.surface(&ray, &hit);
        // Winding says +z, the vertex normals say -z: the geometric normal follows them.
        assert_eq!(s.normal, Vec3::NEG_Z);
        let expect = (Vec3::NEG_Z * 0.5 + Vec3::new(1.0, 0.0, -1.0).normalize() * 0.5).normalize();
        assert!((s.shading_normal - expect).length() < 1e-6);
    }
}
