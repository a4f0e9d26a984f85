//! Finite cone or truncated cone (frustum) between two end points, optionally capped.
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `base` | [x, y, z] | required | centre of the base end |
//! | `top` | [x, y, z] | required | centre of the top end; differs from `base` |
//! | `base_radius` | number ≥ 0 | required | radius at `base` |
//! | `top_radius` | number ≥ 0 | `0` | radius at `top` (0: a pointed cone); not both 0 |
//! | `capped` | bool | `true` | closed by disks at ends of non-zero radius |
//!
//! The side is `|q⊥|² = (r₀ + k s)²` with `s` the distance along the axis from `base`,
//! `q⊥` the part of `q = p − base` across it and `k = (r₁ − r₀)/h`: a quadratic in `t`.

use super::{Shape, ShapeHit, Surface, disk_bounds};
use crate::math::{Aabb, Ray, Vec3};

const SIDE: u32 = 0;
const BASE_CAP: u32 = 1;
const TOP_CAP: u32 = 2;

#[derive(Clone, Debug, PartialEq)]
pub struct Cone {
    pub base: Vec3,
    pub top: Vec3,
    pub base_radius: f32,
    pub top_radius: f32,
    pub capped: bool,
    axis: Vec3,
    height: f32,
    slope: f32,
}

impl Cone {
    /// Preconditions: `base != top`, radii `>= 0` and not both zero.
    pub fn new(base: Vec3, top: Vec3, base_radius: f32, top_radius: f32, capped: bool) -> Self {
        debug_assert!(base != top && base_radius >= 0.0 && top_radius >= 0.0);
        debug_assert!(base_radius + top_radius > 0.0);
        let height = (top - base).length();
        Self {
            base,
            top,
            base_radius,
            top_radius,
            capped,
            axis: (top - base) / height,
            height,
            slope: (top_radius - base_radius) / height,
        }
    }

    fn radius_at(&self, s: f32) -> f32 {
        self.base_radius + self.slope * s
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<ShapeHit> {
        let q = ray.origin - self.base;
        let (qa, da) = (q.dot(self.axis), ray.dir.dot(self.axis));
        let q_perp = q - self.axis * qa;
        let d_perp = ray.dir - self.axis * da;
        let k = self.slope;
        let w = self.radius_at(qa);
        let a = d_perp.length_squared() - k * k * da * da;
        let b = d_perp.dot(q_perp) - k * da * w;
        let c = q_perp.length_squared() - w * w;
        let mut roots = [f32::NAN; 2];
        if a.abs() < 1e-12 * d_perp.length_squared().max(da * da) {
            // The ray runs parallel to the slant: one root.
            if b != 0.0 {
                roots[0] = -c / (2.0 * b);
            }
        } else {
            let disc = b * b - a * c;
            if disc > 0.0 {
                let sq = disc.sqrt();
                let qq = -(b + sq.copysign(b));
                let (t0, t1) = (qq / a, c / qq);
                roots = if t0 <= t1 { [t0, t1] } else { [t1, t0] };
            }
        }
        let mut best: Option<ShapeHit> = None;
        let mut t_best = t_max;
        for t in roots {
            let s = qa + t * da;
            // `s` within the ends also keeps the radius non-negative: it is linear between
            // two non-negative radii, so the mirrored nappe beyond the apex is excluded.
            if t > 0.0 && t < t_best && (0.0..=self.height).contains(&s) {
                best = Some(ShapeHit::part(t, SIDE));
                t_best = t;
                break;
            }
        }
        if self.capped && da != 0.0 {
            for (s, r, part) in [
                (0.0, self.base_radius, BASE_CAP),
                (self.height, self.top_radius, TOP_CAP),
            ] {
                if r <= 0.0 {
                    continue;
                }
                let t = (s - qa) / da;
                if t > 0.0 && t < t_best && (q_perp + d_perp * t).length_squared() <= r * r {
                    best = Some(ShapeHit::part(t, part));
                    t_best = t;
                }
            }
        }
        best
    }

    pub fn surface(&self, ray: &Ray, hit: &ShapeHit) -> Surface {
        let p = ray.at(hit.t) - self.base;
        let s = p.dot(self.axis);
        let perp = p - self.axis * s;
        match hit.part {
            SIDE => {
                let radial = perp.normalize_or_zero();
                if radial == Vec3::ZERO {
                    return Surface::flat(self.base + p, self.axis); // the apex
                }
                let n = (radial - self.axis * self.slope).normalize();
                Surface::flat(self.base + self.axis * s + radial * self.radius_at(s), n)
            }
            BASE_CAP => Surface::flat(self.base + perp, -self.axis),
            _ => Surface::flat(self.base + perp + self.axis * self.height, self.axis),
        }
    }

    pub fn bounds(&self) -> Aabb {
        disk_bounds(self.base, self.axis, self.base_radius).union(disk_bounds(
            self.top,
            self.axis,
            self.top_radius,
        ))
    }
}

impl From<Cone> for Shape {
    fn from(s: Cone) -> Shape {
        Shape::Cone(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Apex at y = 1 above a unit-radius base at the origin: the side is the 45° cone.
    fn cone() -> Cone {
        Cone::new(Vec3::ZERO, Vec3::Y, 1.0, 0.0, true)
    }

    #[test]
    fn side_hit_and_slanted_normal() {
        let c = cone();
        // At height 0.5 the radius is 0.5.
        let ray = Ray::new(Vec3::new(-5.0, 0.5, 0.0), Vec3::X);
        let hit = c.intersect(&ray, f32::INFINITY).unwrap();
        assert!((hit.t - 4.5).abs() < 1e-5);
        let n = c.surface(&ray, &hit).normal;
        assert!((n - Vec3::new(-1.0, 1.0, 0.0).normalize()).length() < 1e-5);
    }

    #[test]
    fn base_cap_from_below_and_no_mirror_nappe() {
        let c = cone();
        let up = Ray::new(Vec3::new(0.2, -3.0, 0.1), Vec3::Y);
        let hit = c.intersect(&up, f32::INFINITY).unwrap();
        assert!((hit.t - 3.0).abs() < 1e-6);
        assert_eq!(c.surface(&up, &hit).normal, Vec3::NEG_Y);
        // Above the apex lies the mirrored nappe of the infinite cone: not part of it.
        let above = Ray::new(Vec3::new(-5.0, 1.5, 0.0), Vec3::X);
        assert!(c.intersect(&above, f32::INFINITY).is_none());
    }

    #[test]
    fn frustum_radius_is_linear() {
        let c = Cone::new(Vec3::ZERO, Vec3::new(0.0, 2.0, 0.0), 1.0, 0.5, false);
        let ray = Ray::new(Vec3::new(-5.0, 1.0, 0.0), Vec3::X);
        let hit = c.intersect(&ray, f32::INFINITY).unwrap();
        assert!((hit.t - (5.0 - 0.75)).abs() < 1e-5);
    }
}
