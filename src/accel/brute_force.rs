//! `none`: every ray against every item. The reference every other accelerator is
//! checked against, and the lecture's starting point.

use super::TraversalStats;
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

    pub fn closest<F>(
        &self,
        _ray: &Ray,
        mut t_max: f32,
        stats: &mut TraversalStats,
        mut test: F,
    ) -> f32
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        for item in 0..self.count {
            stats.primitive_tests += 1;
            if let Some(t) = test(item, t_max) {
                t_max = t;
            }
        }
        t_max
    }

    pub fn any<F>(&self, _ray: &Ray, t_max: f32, stats: &mut TraversalStats, mut test: F) -> bool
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

    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
    }
}
