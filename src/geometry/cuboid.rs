//! Axis-aligned box in object space (rotate it with a `transform`). Called `Cuboid` in code
//! because `Box` is taken; `type = "box"` in scene files.
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `min` | [x, y, z] | required | lowest corner |
//! | `max` | [x, y, z] | required | highest corner; larger than `min` on every axis |

use super::{Shape, ShapeHit, Surface};
use crate::math::{Aabb, Ray, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Cuboid {
    pub min: Vec3,
    pub max: Vec3,
}

impl Cuboid {
    /// Precondition: `min < max` on every axis.
    pub fn new(min: Vec3, max: Vec3) -> Self {
        debug_assert!(min.cmplt(max).all());
        Self { min, max }
    }

    /// The slab test. An axis the ray is parallel to (`dir = ±0`) is decided by the
    /// origin alone: inside the slab (faces included) it constrains nothing, outside it
    /// misses. Without that, a ray lying in a face's plane makes `0 · inf = NaN`, and a
    /// NaN in `min`/`max` drops another axis's limit, reporting hits far off the box.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<ShapeHit> {
        let inv = ray.dir.recip();
        let ta = (self.min - ray.origin) * inv;
        let tb = (self.max - ray.origin) * inv;
        let parallel = ray.dir.cmpeq(Vec3::ZERO);
        let inside = ray.origin.cmpge(self.min) & ray.origin.cmple(self.max);
        let (free, none) = (Vec3::NEG_INFINITY, Vec3::INFINITY);
        let near = Vec3::select(parallel, Vec3::select(inside, free, none), ta.min(tb));
        let far = Vec3::select(parallel, Vec3::select(inside, none, free), ta.max(tb));
        let t0 = near.max_element();
        let t1 = far.min_element();
        if t0 > t1 {
            return None;
        }
        super::nearest_root(t0, t1, t_max).map(ShapeHit::at)
    }

    pub fn surface(&self, ray: &Ray, hit: &ShapeHit) -> Surface {
        let mut p = ray.at(hit.t);
        // The face is the one the point lies closest to, relative to the box's size.
        let size = self.max - self.min;
        let mut best = (f32::INFINITY, 0usize, 0.0f32);
        for axis in 0..3 {
            let to_min = (p[axis] - self.min[axis]).abs() / size[axis];
            let to_max = (p[axis] - self.max[axis]).abs() / size[axis];
            if to_min < best.0 {
                best = (to_min, axis, -1.0);
            }
            if to_max < best.0 {
                best = (to_max, axis, 1.0);
            }
        }
        let (_, axis, sign) = best;
        p[axis] = if sign < 0.0 {
            self.min[axis]
        } else {
            self.max[axis]
        };
        let mut n = Vec3::ZERO;
        n[axis] = sign;
        Surface::flat(p, n)
    }

    pub fn bounds(&self) -> Aabb {
        Aabb::new(self.min, self.max)
    }
}

impl From<Cuboid> for Shape {
    fn from(s: Cuboid) -> Shape {
        Shape::Cuboid(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Cuboid {
        Cuboid::new(Vec3::splat(-1.0), Vec3::splat(1.0))
    }

    #[test]
    fn face_hits_and_normals() {
        let c = cube();
        for (o, d, n) in [
            (Vec3::new(-5.0, 0.2, 0.3), Vec3::X, Vec3::NEG_X),
            (Vec3::new(0.2, 5.0, 0.3), Vec3::NEG_Y, Vec3::Y),
            (Vec3::new(0.2, 0.3, -5.0), Vec3::Z, Vec3::NEG_Z),
        ] {
            let ray = Ray::new(o, d);
            let hit = c.intersect(&ray, f32::INFINITY).unwrap();
            assert!((hit.t - 4.0).abs() < 1e-6);
            assert_eq!(c.surface(&ray, &hit).normal, n);
        }
    }

    #[test]
    fn a_ray_in_a_face_plane_is_decided_by_the_other_axes() {
        // y = max.y exactly, dir.y = 0 (both signs of zero): the y slab constrains nothing.
        let b = Cuboid::new(Vec3::new(-4.0, -2.0, 2.0), Vec3::new(-2.0, 0.0, 4.0));
        for dy in [0.0, -0.0] {
            // Heading away from the box in x: a miss (it used to hit at x = 1.18).
            let away = Ray::new(Vec3::new(1.0, 0.0, 4.2), Vec3::new(0.66, dy, -0.75));
            assert_eq!(b.intersect(&away, f32::INFINITY), None);
            // Along the top face's plane towards it: enters at x = −2, t = 1.
            let along = Ray::new(Vec3::new(-1.0, 0.0, 3.0), Vec3::new(-1.0, dy, 0.0));
            assert_eq!(b.intersect(&along, f32::INFINITY).unwrap().t, 1.0);
            // Parallel and outside the slab: a miss.
            let above = Ray::new(Vec3::new(-1.0, 0.5, 3.0), Vec3::new(-1.0, dy, 0.0));
            assert_eq!(b.intersect(&above, f32::INFINITY), None);
        }
    }

    #[test]
    fn from_inside_hits_the_exit_face() {
        let ray = Ray::new(Vec3::new(0.5, 0.0, 0.0), Vec3::X);
        let c = cube();
        let hit = c.intersect(&ray, f32::INFINITY).unwrap();
        assert!((hit.t - 0.5).abs() < 1e-6);
        assert_eq!(c.surface(&ray, &hit).normal, Vec3::X);
    }

    #[test]
    fn parallel_outside_misses_and_diagonal_hits() {
        let c = cube();
        assert!(
            c.intersect(&Ray::new(Vec3::new(0.0, 2.0, -5.0), Vec3::Z), f32::INFINITY)
                .is_none()
        );
        let d = Vec3::ONE.normalize();
        let hit = c
            .intersect(&Ray::new(Vec3::splat(-3.0), d), f32::INFINITY)
            .unwrap();
        assert!((hit.t - 2.0 * 3f32.sqrt()).abs() < 1e-5);
        assert!(
            c.intersect(&Ray::new(Vec3::splat(3.0), d), f32::INFINITY)
                .is_none()
        );
    }
}
