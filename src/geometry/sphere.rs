//! Sphere.
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `center` | [x, y, z] | required | centre |
//! | `radius` | number > 0 | required | radius |
//!
//! The lecture's quadratic `α t² + β t + γ = 0` with `α = D·D`, `β = 2 D·(r₀ − R₀)`,
//! `γ = |r₀ − R₀|² − q²`, in the half-`β` form with the discriminant computed as
//! `α (q² − |f − (f·D/α) D|²)` (Ray Tracing Gems ch. 7) so that it stays accurate far away.
//! Nearest positive root; a tangent ray misses; a ray from inside hits the far side.

use super::{Shape, ShapeHit, Surface, nearest_root};
use crate::math::{Aabb, Ray, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
}

impl Sphere {
    /// Precondition: `radius > 0`.
    pub fn new(center: Vec3, radius: f32) -> Self {
        debug_assert!(radius > 0.0);
        Self { center, radius }
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<ShapeHit> {
        let f = ray.origin - self.center;
        let a = ray.dir.length_squared();
        let b = f.dot(ray.dir);
        let c = f.length_squared() - self.radius * self.radius;
        let l = f - ray.dir * (b / a);
        let disc = a * (self.radius * self.radius - l.length_squared());
        if disc <= 0.0 {
            return None;
        }
        let q = -(b + disc.sqrt().copysign(b));
        let (t0, t1) = (q / a, c / q);
        let (t0, t1) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
        nearest_root(t0, t1, t_max).map(ShapeHit::at)
    }

    pub fn surface(&self, ray: &Ray, hit: &ShapeHit) -> Surface {
        let p = ray.at(hit.t) - self.center;
        let n = p / p.length();
        Surface::flat(self.center + n * self.radius, n)
    }

    pub fn bounds(&self) -> Aabb {
        Aabb::new(
            self.center - Vec3::splat(self.radius),
            self.center + Vec3::splat(self.radius),
        )
    }
}

impl From<Sphere> for Shape {
    fn from(s: Sphere) -> Shape {
        Shape::Sphere(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Sphere {
        Sphere::new(Vec3::ZERO, 1.0)
    }

    #[test]
    fn hits_front_at_hand_computed_t() {
        let ray = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
        let hit = unit().intersect(&ray, f32::INFINITY).unwrap();
        assert!((hit.t - 4.0).abs() < 1e-6);
        let s = unit().surface(&ray, &hit);
        assert!((s.normal - Vec3::NEG_Z).length() < 1e-6);
        assert!((s.point - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6);
    }

    #[test]
    fn off_centre_ray_matches_quadratic() {
        // Origin (0.5, 0, -5), dir +z: hits where z = -sqrt(1 - 0.25).
        let ray = Ray::new(Vec3::new(0.5, 0.0, -5.0), Vec3::Z);
        let hit = unit().intersect(&ray, f32::INFINITY).unwrap();
        assert!((hit.t - (5.0 - 0.75f32.sqrt())).abs() < 1e-5);
    }

    #[test]
    fn tangent_is_a_miss() {
        let ray = Ray::new(Vec3::new(1.0, 0.0, -5.0), Vec3::Z);
        assert!(unit().intersect(&ray, f32::INFINITY).is_none());
    }

    #[test]
    fn inside_hits_far_side() {
        let ray = Ray::new(Vec3::new(0.0, 0.0, 0.5), Vec3::Z);
        let hit = unit().intersect(&ray, f32::INFINITY).unwrap();
        assert!((hit.t - 0.5).abs() < 1e-6);
        // The outward normal points along the ray: the integrator flips it.
        assert!(unit().surface(&ray, &hit).normal.z > 0.99);
    }

    #[test]
    fn behind_and_beyond_t_max_miss() {
        let behind = Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::Z);
        assert!(unit().intersect(&behind, f32::INFINITY).is_none());
        let ahead = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
        assert!(unit().intersect(&ahead, 3.9).is_none());
    }

    #[test]
    fn far_away_ray_stays_accurate() {
        let ray = Ray::new(Vec3::new(0.0, 0.0, -1e5), Vec3::Z);
        let hit = unit().intersect(&ray, f32::INFINITY).unwrap();
        let s = unit().surface(&ray, &hit);
        assert!((s.point.length() - 1.0).abs() < 1e-6);
    }
}
