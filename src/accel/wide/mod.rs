//! `bvh8`: an eight-wide BVH. The binary binned-SAH tree ([`build`]) is collapsed into
//! nodes of up to eight children whose boxes are stored side by side (structure of
//! arrays), so that one SIMD slab test ([`lanes`]) decides all eight children of a node;
//! the children hit are visited nearest first, the others wait on a stack with their entry
//! distance and are dropped when that lies beyond the closest hit found.
//!
//! Two users share the tree and its traversal ([`traverse`]):
//! - [`WideBvh`], the `bvh8` accelerator of the [`super::Accel`] enum, holds item indices
//!   in its leaves and calls the scene back per item, so it takes any mix of shapes;
//! - [`TriangleBvh`] stores each leaf's triangles (at most eight) as one block of
//!   precomputed edges, tested eight at a time: the triangle-only fast path of
//!   `whitted bench rays` (compared with Embree).
//!
//! The lanes are AVX2+FMA when the CPU has them (`is_x86_feature_detected!`, checked once
//! per query or batch), otherwise portable arrays. Both find the same hits; `t` may differ
//! in the last bits, since AVX2 fuses multiply-adds and the portable lanes do not.

mod build;
pub mod lanes;
mod packet;
mod traverse;
mod triangles;

pub use triangles::{Hit, TraceOptions, TriangleBvh, TriangleRay};

use super::TraversalStats;
use crate::math::{Aabb, Ray, Vec3};
use lanes::{Lanes, Portable};
use traverse::{RayLanes, any_core, closest_core};

/// Children per node: one 8-lane test per node.
pub const WIDTH: usize = 8;
/// Largest leaf: one triangle block.
pub const MAX_LEAF: usize = 8;
/// A child reference with this bit set names a leaf (by its index), otherwise a node.
const LEAF_BIT: u32 = 0x8000_0000;
/// The reference of an unused child slot (its box is empty, so it is never entered).
const EMPTY_SLOT: u32 = u32::MAX;
/// Entries of the traversal stack: at most `WIDTH − 1` pushes per level, and the builder
/// bounds the depth at 64 levels (see `build`), so 7 · 64 + 1 fit.
const STACK: usize = 512;

/// One wide node, 224 bytes (seven 32-byte lines): the children's boxes as six rows of
/// eight floats (`min x`, `max x`, `min y`, `max y`, `min z`, `max z`), then the eight
/// child references. Unused slots have an empty box (`min = +inf`, `max = −inf`).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct Node8 {
    bounds: [[f32; WIDTH]; 6],
    child: [u32; WIDTH],
}

const _: () = assert!(std::mem::size_of::<Node8>() == 224);

impl Node8 {
    const EMPTY: Node8 = Node8 {
        bounds: [
            [f32::INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
            [f32::INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
            [f32::INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
        ],
        child: [EMPTY_SLOT; WIDTH],
    };

    /// Puts child `r` with box `b` (padded, so that rounding in the slab test cannot lose
    /// a surface lying on a face) in `slot`.
    fn set(&mut self, slot: usize, b: Aabb, r: u32) {
        let b = b.padded();
        for axis in 0..3 {
            self.bounds[2 * axis][slot] = b.min[axis];
            self.bounds[2 * axis + 1][slot] = b.max[axis];
        }
        self.child[slot] = r;
    }
}

/// The `bvh8` accelerator: a wide BVH whose leaves are ranges of item indices (at most
/// [`MAX_LEAF`]), each tested through the caller's callback.
#[derive(Clone, Debug)]
pub struct WideBvh {
    nodes: Vec<Node8>,
    leaves: Vec<(u32, u32)>,
    items: Vec<u32>,
    /// The CPU's AVX2 token, found once at build instead of on every ray.
    #[cfg(target_arch = "x86_64")]
    avx2: Option<lanes::Avx2>,
}

impl WideBvh {
    pub fn build(bounds: &[Aabb]) -> Self {
        let c = build::build(bounds);
        Self {
            nodes: c.nodes,
            leaves: c.leaves,
            items: c.items,
            #[cfg(target_arch = "x86_64")]
            avx2: lanes::Avx2::detect(),
        }
    }

    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node8>()
            + self.leaves.len() * 8
            + self.items.len() * 4
    }

    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Closest hit, as [`super::Accel::closest`].
    #[inline]
    pub fn closest<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, test: F) -> f32
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        #[cfg(target_arch = "x86_64")]
        if let Some(l) = self.avx2 {
            // SAFETY: `detect` found AVX2 and FMA on this CPU, the features
            // `closest_avx2` is compiled for.
            return unsafe { self.closest_avx2(l, ray, t_max, stats, test) };
        }
        self.closest_with(Portable, ray, t_max, stats, test)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn closest_avx2<F>(
        &self,
        l: lanes::Avx2,
        ray: &Ray,
        t_max: f32,
        stats: &mut TraversalStats,
        test: F,
    ) -> f32
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        self.closest_with(l, ray, t_max, stats, test)
    }

    #[inline(always)]
    fn closest_with<L: Lanes, F>(
        &self,
        l: L,
        ray: &Ray,
        mut t_max: f32,
        stats: &mut TraversalStats,
        mut test: F,
    ) -> f32
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        if self.items.is_empty() {
            return t_max;
        }
        let r = RayLanes::new(l, ray.origin, ray.dir, 0.0);
        let items = &self.items;
        let leaves = &self.leaves;
        closest_core(
            l,
            &self.nodes,
            &r,
            &mut t_max,
            &mut stats.nodes,
            |leaf, t_max| {
                let (first, count) = leaves[leaf as usize];
                for &item in &items[first as usize..(first + count) as usize] {
                    stats.primitive_tests += 1;
                    if let Some(t) = test(item, *t_max) {
                        *t_max = t;
                    }
                }
            },
        );
        t_max
    }

    /// Any hit, as [`super::Accel::any`].
    #[inline]
    pub fn any<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, test: F) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        #[cfg(target_arch = "x86_64")]
        if let Some(l) = self.avx2 {
            // SAFETY: `detect` found AVX2 and FMA, the features `any_avx2` is compiled for.
            return unsafe { self.any_avx2(l, ray, t_max, stats, test) };
        }
        self.any_with(Portable, ray, t_max, stats, test)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn any_avx2<F>(
        &self,
        l: lanes::Avx2,
        ray: &Ray,
        t_max: f32,
        stats: &mut TraversalStats,
        test: F,
    ) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        self.any_with(l, ray, t_max, stats, test)
    }

    #[inline(always)]
    fn any_with<L: Lanes, F>(
        &self,
        l: L,
        ray: &Ray,
        t_max: f32,
        stats: &mut TraversalStats,
        mut test: F,
    ) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        if self.items.is_empty() {
            return false;
        }
        let r = RayLanes::new(l, ray.origin, ray.dir, 0.0);
        let items = &self.items;
        let leaves = &self.leaves;
        any_core(l, &self.nodes, &r, t_max, &mut stats.nodes, |leaf| {
            let (first, count) = leaves[leaf as usize];
            for &item in &items[first as usize..(first + count) as usize] {
                stats.primitive_tests += 1;
                if test(item, t_max) {
                    return true;
                }
            }
            false
        })
    }

    /// The same closest-hit query on the portable lanes, whatever the CPU (for tests
    /// that compare the two kernels).
    pub fn closest_portable<F>(
        &self,
        ray: &Ray,
        t_max: f32,
        stats: &mut TraversalStats,
        test: F,
    ) -> f32
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        self.closest_with(Portable, ray, t_max, stats, test)
    }
}

/// A direction component this small is replaced by ±this before taking its reciprocal:
/// the slab test then never computes `0 · inf`.
const MIN_DIR: f32 = 1e-18;

fn safe_recip(d: Vec3) -> Vec3 {
    Vec3::from_array(d.to_array().map(|c| {
        if c.abs() < MIN_DIR {
            1.0 / MIN_DIR.copysign(c)
        } else {
            1.0 / c
        }
    }))
}

#[cfg(test)]
mod tests;
