//! Finite cylinder between two end points, optionally closed by caps.
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `base` | [x, y, z] | required | centre of one end |
//! | `top` | [x, y, z] | required | centre of the other end; differs from `base` |
//! | `radius` | number > 0 | required | radius |
//! | `capped` | bool | `true` | closed by two disks (a solid); open tube otherwise |

use super::{Shape, ShapeHit, Surface, disk_bounds, solve_quadratic_half_b};
use crate::math::{Aabb, Ray, Vec3};

/// Parts reported in [`ShapeHit::part`].
const SIDE: u32 = 0;
const BASE_CAP: u32 = 1;
const TOP_CAP: u32 = 2;

#[derive(Clone, Debug, PartialEq)]
pub struct Cylinder {
    pub base: Vec3,
    pub top: Vec3,
    pub radius: f32,
    pub capped: bool,
    axis: Vec3,
    height: f32,
}

impl Cylinder {
    /// Preconditions: `base != top`, `radius > 0`.
    pub fn new(base: Vec3, top: Vec3, radius: f32, capped: bool) -> Self {
        debug_assert!(base != top && radius > 0.0);
        let height = (top - base).length();
        Self {
            base,
            top,
            radius,
            capped,
            axis: (top - base) / height,
            height,
        }
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<ShapeHit> {
        let q = ray.origin - self.base;
        let (qa, da) = (q.dot(self.axis), ray.dir.dot(self.axis));
        let q_perp = q - self.axis * qa;
        let d_perp = ray.dir - self.axis * da;
        let mut best: Option<ShapeHit> = None;
        let mut t_best = t_max;
        if let Some((t0, t1)) = solve_quadratic_half_b(
            d_perp.length_squared(),
            d_perp.dot(q_perp),
            q_perp.length_squared() - self.radius * self.radius,
        ) {
            for t in [t0, t1] {
                let s = qa + t * da;
                if t > 0.0 && t < t_best && (0.0..=self.height).contains(&s) {
                    best = Some(ShapeHit::part(t, SIDE));
                    t_best = t;
                    break;
                }
            }
        }
        if self.capped && da != 0.0 {
            for (s, part) in [(0.0, BASE_CAP), (self.height, TOP_CAP)] {
                let t = (s - qa) / da;
                if t > 0.0 && t < t_best {
                    let r = q_perp + d_perp * t;
                    if r.length_squared() <= self.radius * self.radius {
                        best = Some(ShapeHit::part(t, part));
                        t_best = t;
                    }
                }
            }
        }
        best
    }

    pub fn surface(&self, ray: &Ray, hit: &ShapeHit) -> Surface {
        let p = ray.at(hit.t) - self.base;
        let s = p.dot(self.axis);
        match hit.part {
            SIDE => {
                let radial = (p - self.axis * s).normalize_or_zero();
                Surface::flat(self.base + self.axis * s + radial * self.radius, radial)
            }
            BASE_CAP => Surface::flat(self.base + (p - self.axis * s), -self.axis),
            _ => Surface::flat(
                self.base + (p - self.axis * s) + self.axis * self.height,
                self.axis,
            ),
        }
    }

    pub fn bounds(&self) -> Aabb {
        disk_bounds(self.base, self.axis, self.radius).union(disk_bounds(
            self.top,
            self.axis,
            self.radius,
        ))
    }
}

impl From<Cylinder> for Shape {
    fn from(s: Cylinder) -> Shape {
        Shape::Cylinder(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn upright(capped: bool) -> Cylinder {
        Cylinder::new(Vec3::ZERO, Vec3::new(0.0, 2.0, 0.0), 1.0, capped)
    }

    #[test]
    fn side_hit_at_hand_computed_t() {
        let c = upright(true);
        let ray = Ray::new(Vec3::new(-5.0, 1.0, 0.0), Vec3::X);
        let hit = c.intersect(&ray, f32::INFINITY).unwrap();
        assert!((hit.t - 4.0).abs() < 1e-6);
        let s = c.surface(&ray, &hit);
        assert!((s.normal - Vec3::NEG_X).length() < 1e-6);
    }

    #[test]
    fn caps_are_hit_only_when_capped() {
        let ray = Ray::new(Vec3::new(0.3, 5.0, 0.2), Vec3::NEG_Y);
        let hit = upright(true).intersect(&ray, f32::INFINITY).unwrap();
        assert!((hit.t - 3.0).abs() < 1e-6);
        assert_eq!(upright(true).surface(&ray, &hit).normal, Vec3::Y);
        // Open tube: the ray runs down the inside, parallel to the wall, and misses.
        assert!(upright(false).intersect(&ray, f32::INFINITY).is_none());
    }

    #[test]
    fn open_tube_is_seen_from_inside() {
        // A slanted ray enters through the open top and hits the inner wall.
        let c = upright(false);
        let ray = Ray::new(
            Vec3::new(0.0, 3.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0).normalize(),
        );
        let hit = c.intersect(&ray, f32::INFINITY).unwrap();
        let p = ray.at(hit.t);
        assert!((p.x - 1.0).abs() < 1e-5 && (p.y - 2.0).abs() < 1e-5);
    }

    #[test]
    fn above_the_ends_misses_the_side() {
        let ray = Ray::new(Vec3::new(-5.0, 2.5, 0.0), Vec3::X);
        assert!(upright(true).intersect(&ray, f32::INFINITY).is_none());
    }

    #[test]
    fn slanted_axis_bounds_contain_the_ends() {
        let c = Cylinder::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), 0.5, true);
        let b = c.bounds();
        assert!(b.min.x <= -0.35 && b.max.x >= 1.35 && b.min.z <= -0.5 && b.max.z >= 0.5);
    }
}
