//! `spheres`: Stage 3, the lecture's first speed-up — a bounding sphere around every item,
//! tested before the item, as in Whitted, "An Improved Illumination Model for Shaded
//! Display" (CACM 1980), where each object carries a sphere that a ray must hit before
//! the object is tested. Still one test per item and ray, but a cheap one.
//!
//! | parameter | value | meaning |
//! |---|---|---|
//! | sphere | centre of the item's box, half its diagonal | the smallest sphere around the box |
//! | padding | relative 1e-5 plus 2e-6 of the coordinates | rounding in the test never misses an item |
//! | order | item order | same order as `none`; no sorting |
//!
//! [`BoundingSphere`] is shared with `sphere-tree`.

use super::{AccelKind, Accelerator, BlockTriangle, Closest, TraversalStats};
use crate::math::{Aabb, Ray, Vec3};

/// A sphere known to contain some items, 16 bytes: centre then radius (padded at build).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub(crate) struct BoundingSphere {
    pub center: Vec3,
    pub radius: f32,
}

const _: () = assert!(std::mem::size_of::<BoundingSphere>() == 16);

/// What every sphere test of one ray shares, computed once per query.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SphereRay {
    origin: Vec3,
    dir: Vec3,
    /// `1 / |dir|²`, the closest-approach parameter's scale.
    inv_len2: f32,
    /// `1 / |dir|`, to turn a radius into a ray parameter.
    inv_len: f32,
    /// Rounding allowance from the size of the origin's coordinates.
    slack: f32,
}

impl SphereRay {
    #[inline]
    pub fn new(ray: &Ray) -> Self {
        let len2 = ray.dir.length_squared();
        Self {
            origin: ray.origin,
            dir: ray.dir,
            inv_len2: 1.0 / len2,
            inv_len: 1.0 / len2.sqrt(),
            slack: 2e-6 * ray.origin.abs().max_element(),
        }
    }
}

impl BoundingSphere {
    /// The sphere of `center` that contains every box in `boxes`: its radius reaches the
    /// farthest corner of each. Centred on a box's centre, that is half its diagonal.
    pub fn enclosing(center: Vec3, boxes: impl IntoIterator<Item = Aabb>) -> Self {
        let r2 = boxes
            .into_iter()
            .map(|b| {
                (b.min - center)
                    .abs()
                    .max((b.max - center).abs())
                    .length_squared()
            })
            .fold(0.0f32, f32::max);
        let r = r2.sqrt();
        // Padding: the radius and centre carry rounding from the corner distances.
        let radius = r * (1.0 + 1e-5) + 2e-6 * center.abs().max_element() + f32::MIN_POSITIVE;
        Self { center, radius }
    }

    /// The sphere around one box.
    pub fn of_box(b: Aabb) -> Self {
        Self::enclosing(b.center(), [b])
    }

    /// Whether the segment `t ∈ [0, t_max]` of the ray meets the sphere; if so, a lower
    /// bound of the parameter at which it enters (0 when the origin is inside). Never
    /// misses: it tests the distance from the centre to the closest point of the segment
    /// against the radius grown by a rounding allowance.
    #[inline]
    pub fn hit(&self, ray: &SphereRay, t_max: f32) -> Option<f32> {
        let oc = self.center - ray.origin;
        let tc = oc.dot(ray.dir) * ray.inv_len2;
        // Not `clamp`: it panics on a NaN bound, and a NaN here must just mean "no".
        let t = tc.max(0.0).min(t_max);
        let d2 = (ray.dir * t - oc).length_squared();
        let r = self.radius + ray.slack + 2e-6 * oc.abs().max_element();
        if d2 <= r * r {
            Some((tc - r * ray.inv_len).max(0.0))
        } else {
            None
        }
    }
}

#[derive(Clone, Debug)]
pub struct Spheres {
    spheres: Vec<BoundingSphere>,
}

impl Spheres {
    pub fn build(bounds: &[Aabb]) -> Self {
        Self {
            spheres: bounds.iter().map(|&b| BoundingSphere::of_box(b)).collect(),
        }
    }
}

impl Accelerator for Spheres {
    const KIND: AccelKind = AccelKind::Spheres;

    fn build_over(bounds: &[Aabb], _: &[Option<BlockTriangle>]) -> Self {
        Self::build(bounds)
    }

    #[inline]
    fn closest<F>(
        &self,
        ray: &Ray,
        mut t_max: f32,
        stats: &mut TraversalStats,
        mut test: F,
    ) -> Closest
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        let sr = SphereRay::new(ray);
        for (item, s) in self.spheres.iter().enumerate() {
            stats.nodes += 1;
            if s.hit(&sr, t_max).is_some() {
                stats.primitive_tests += 1;
                if let Some(t) = test(item as u32, t_max) {
                    t_max = t;
                }
            }
        }
        Closest::of_callback(t_max)
    }

    #[inline]
    fn any<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, mut test: F) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        let sr = SphereRay::new(ray);
        for (item, s) in self.spheres.iter().enumerate() {
            stats.nodes += 1;
            if s.hit(&sr, t_max).is_some() {
                stats.primitive_tests += 1;
                if test(item as u32, t_max) {
                    return true;
                }
            }
        }
        false
    }

    fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>() + self.spheres.len() * std::mem::size_of::<BoundingSphere>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box_at(c: Vec3) -> Aabb {
        Aabb::new(c - Vec3::ONE, c + Vec3::ONE)
    }

    #[test]
    fn sphere_of_a_box_reaches_its_corners() {
        let s = BoundingSphere::of_box(Aabb::new(Vec3::ZERO, Vec3::new(2.0, 4.0, 4.0)));
        assert_eq!(s.center, Vec3::new(1.0, 2.0, 2.0));
        // Half the diagonal of a 2 × 4 × 4 box: sqrt(1 + 4 + 4) = 3.
        assert!((s.radius - 3.0).abs() < 1e-4 && s.radius >= 3.0);
    }

    #[test]
    fn segment_test_bounds_and_entry() {
        let s = BoundingSphere {
            center: Vec3::new(0.0, 0.0, 10.0),
            radius: 1.0,
        };
        let ray = Ray::new(Vec3::ZERO, Vec3::Z);
        let sr = SphereRay::new(&ray);
        // Enters at t = 9 (a lower bound, within rounding).
        let t = s.hit(&sr, f32::INFINITY).unwrap();
        assert!((t - 9.0).abs() < 1e-4 && t <= 9.0);
        // The segment ends before the sphere.
        assert_eq!(s.hit(&sr, 8.5), None);
        assert!(s.hit(&sr, 9.5).is_some());
        // Behind the origin.
        let back = SphereRay::new(&Ray::new(Vec3::ZERO, -Vec3::Z));
        assert_eq!(s.hit(&back, f32::INFINITY), None);
        // Passing at distance 1.01 misses, at 0.99 hits; origin inside gives 0.
        let side = |x: f32| SphereRay::new(&Ray::new(Vec3::new(x, 0.0, 0.0), Vec3::Z));
        assert_eq!(s.hit(&side(1.01), f32::INFINITY), None);
        assert!(s.hit(&side(0.99), f32::INFINITY).is_some());
        let inside = SphereRay::new(&Ray::new(Vec3::new(0.0, 0.5, 10.0), Vec3::X));
        assert_eq!(s.hit(&inside, f32::INFINITY), Some(0.0));
        // A non-unit direction scales the parameter: entry at t = 4.5.
        let fast = SphereRay::new(&Ray::new(Vec3::ZERO, Vec3::Z * 2.0));
        assert!((s.hit(&fast, f32::INFINITY).unwrap() - 4.5).abs() < 1e-4);
    }

    #[test]
    fn only_items_whose_sphere_is_hit_are_tested() {
        let bounds = [
            unit_box_at(Vec3::new(0.0, 0.0, 5.0)),
            unit_box_at(Vec3::new(10.0, 0.0, 5.0)),
            unit_box_at(Vec3::new(0.0, 0.0, 20.0)),
        ];
        let acc = Spheres::build(&bounds);
        let ray = Ray::new(Vec3::ZERO, Vec3::Z);
        let mut stats = TraversalStats::default();
        let mut tested = vec![];
        let t = acc
            .closest(&ray, f32::INFINITY, &mut stats, |i, t_max| {
                tested.push(i);
                let t = [4.0, 4.0, 19.0][i as usize];
                (t < t_max).then_some(t)
            })
            .t;
        assert_eq!(t, 4.0);
        // Item 2's sphere starts at 20 − √3 > 4 once item 0 has narrowed t_max.
        assert_eq!(tested, vec![0]);
        assert_eq!(
            stats,
            TraversalStats {
                nodes: 3,
                primitive_tests: 1
            }
        );
        let mut stats = TraversalStats::default();
        assert!(acc.any(&ray, 30.0, &mut stats, |i, _| i == 2));
        assert_eq!(stats.primitive_tests, 2);
        assert!(!acc.any(&ray, 3.0, &mut stats, |_, _| true));
    }
}
