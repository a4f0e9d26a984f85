//! Axis-aligned bounding boxes: the bounds every accelerator is built from.

use super::{Ray, Vec3};

/// An axis-aligned box. The empty box has `min = +inf`, `max = -inf`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::INFINITY,
        max: Vec3::NEG_INFINITY,
    };

    pub fn new(a: Vec3, b: Vec3) -> Self {
        Self {
            min: a.min(b),
            max: a.max(b),
        }
    }

    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        points
            .into_iter()
            .fold(Self::EMPTY, |b, p| b.union_point(p))
    }

    pub fn union(self, o: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    pub fn union_point(self, p: Vec3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    pub fn is_finite(&self) -> bool {
        self.min.is_finite() && self.max.is_finite()
    }

    pub fn extent(&self) -> Vec3 {
        (self.max - self.min).max(Vec3::ZERO)
    }

    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// Half the surface area (the SAH only needs ratios).
    pub fn half_area(&self) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let e = self.extent();
        e.x * e.y + e.y * e.z + e.z * e.x
    }

    /// Grows the box by a relative margin so that boxes of flat shapes have volume and
    /// rounding in the slab test cannot miss a surface lying on a face.
    pub fn padded(self) -> Aabb {
        let pad = (self.extent() + self.min.abs().max(self.max.abs())) * 1e-5 + Vec3::splat(1e-12);
        Aabb {
            min: self.min - pad,
            max: self.max + pad,
        }
    }

    /// Slab test: the parameter interval `[t0, t1]` of the ray inside the box, clipped to
    /// `[t_min, t_max]`, or `None`. `inv_dir` is `1 / ray.dir` component-wise.
    #[inline]
    pub fn hit_interval(
        &self,
        ray: &Ray,
        inv_dir: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, f32)> {
        let t_a = (self.min - ray.origin) * inv_dir;
        let t_b = (self.max - ray.origin) * inv_dir;
        // min/max of glam propagate the non-NaN operand, so a 0·inf NaN on an axis the ray
        // runs along (origin on the slab) does not reject the box.
        let t_near = t_a.min(t_b).max_element().max(t_min);
        let t_far = t_a.max(t_b).min_element().min(t_max);
        (t_near <= t_far).then_some((t_near, t_far))
    }

    /// Transforms the eight corners and bounds them.
    pub fn transformed(&self, m: &glam::Affine3A) -> Aabb {
        let mut out = Aabb::EMPTY;
        for i in 0..8 {
            let c = Vec3::new(
                if i & 1 == 0 { self.min.x } else { self.max.x },
                if i & 2 == 0 { self.min.y } else { self.max.y },
                if i & 4 == 0 { self.min.z } else { self.max.z },
            );
            out = out.union_point(m.transform_point3(c));
        }
        out
    }
}
