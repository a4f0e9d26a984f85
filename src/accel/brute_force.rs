//! `none`: every ray against every item. The reference every other accelerator is
//! checked against, and the lecture's starting point.

use super::{AccelKind, Accelerator, BlockTriangle, Closest, TraversalStats};
use crate::math::{Aabb, Ray};

#[derive(Clone, Debug)]
pub struct BruteForce {
    count: u32,
}

impl BruteForce {
    pub fn build(bounds: &[Aabb]) -> Self {
        Self {
            count: bounds.len() as u32,
        }
    }
}

impl Accelerator for BruteForce {
    const KIND: AccelKind = AccelKind::None;

    fn build_over(bounds: &[Aabb], _: &[Option<BlockTriangle>]) -> Self {
        Self::build(bounds)
    }

    #[inline]
    fn closest<F>(
        &self,
        _ray: &Ray,
        mut t_max: f32,
        stats: &mut TraversalStats,
        mut test: F,
    ) -> Closest
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        for item in 0..self.count {
            stats.primitive_tests += 1;
            if let Some(t) = test(item, t_max) {
                t_max = t;
            }
        }
        Closest::of_callback(t_max)
    }

    #[inline]
    fn any<F>(&self, _ray: &Ray, t_max: f32, stats: &mut TraversalStats, mut test: F) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        for item in 0..self.count {
            stats.primitive_tests += 1;
            if test(item, t_max) {
                return true;
            }
        }
        false
    }

    fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
    }
}
