//! `bvh8`: an eight-wide BVH. The binary binned-SAH tree ([`build`]) is collapsed into
//! nodes of up to eight children whose boxes are stored side by side (structure of
//! arrays), so that one SIMD slab test (eight [`crate::simd`] lanes) decides all eight children of a node;
//! the children hit are visited nearest first, the others wait on a stack with their entry
//! distance and are dropped when that lies beyond the closest hit found.
//!
//! Leaf triangles are stored as packed blocks of one to eight ([`block`]: 40 bytes a
//! triangle, in one flat array) and tested eight lanes at a time by one kernel that does
//! exactly the scalar triangle test's float operations, so its hits are the scalar ones
//! bit for bit. Two users share the tree, its traversal
//! ([`traverse`]) and the block kernel:
//! - [`WideBvh`], the `bvh8` accelerator of the [`super::Accel`] enum: a leaf keeps its
//!   plain triangles (untransformed `Triangle`s and `MeshTriangle`s, as the scene says) in
//!   a block and its other items as indices, tested through the scene's callback, so it
//!   takes any mix of shapes;
//! - [`TriangleBvh`], over a triangle soup (every leaf one block): the triangle-only path
//!   of `whitted bench rays` (compared with Embree).
//!
//! The lanes are AVX2 when the CPU has it ([`Cpu`], asked once when the tree is built; the
//! eight-wide kernels gain nothing from AVX-512F, so they stop at AVX2), otherwise
//! portable arrays. The block kernel gives the same bits on
//! both; the node test uses no fused operations either, so both visit the same nodes.

mod batch;
mod block;
mod build;
mod collapse;
mod order;
mod packet;
mod pages;
mod plan;
mod rays;
mod traverse;
mod triangles;

pub(crate) use batch::{OneRay, any_lane, closest_lane};
pub use block::BlockTriangle;
pub use packet::PACKET;
pub use rays::{Hit, Tracing, TriangleRay};
pub use triangles::{MAX_TRIANGLES, ORDER_MIN, TooManyTriangles, TraceOptions, TriangleBvh};

use super::{AccelKind, Accelerator, Bvh2, Closest, TraversalStats, TriangleHit};
use crate::math::{Aabb, Ray, Vec3};
use crate::simd::{Cpu, Isa, Kernel, LaneKind, Portable};
use block::{BlockStore, block_hits};
use pages::Pages;
use traverse::{RayLanes, any_core, closest_core};
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

/// Children per node: one 8-lane test per node.
pub const WIDTH: usize = 8;
/// Largest leaf: one triangle block.
pub const MAX_LEAF: usize = 8;
/// A child reference with this bit set names a leaf, otherwise a node (by its index). For
/// [`WideBvh`] the other bits are the leaf's index in its leaf table; for
/// [`TriangleBvh`] they are the leaf's block itself (see `triangles.rs`).
const LEAF_BIT: u32 = 0x8000_0000;
/// The reference of an unused child slot (its box is empty, so it is never entered).
const EMPTY_SLOT: u32 = u32::MAX;
/// Entries of the traversal stack: at most `WIDTH − 1` pushes per level, and the tree is
/// at most 71 levels deep (the builder's SAH stops at depth 40; median splits of fewer
/// than 2^31 items take at most 31 more), so the pushes fill at most 7 · 70 entries, and
/// a node visit that writes all eight slots past them (the any-hit walk) stays in.
const STACK: usize = 512;

/// One wide node, 224 bytes (seven 32-byte lines): the children's boxes as six rows of
/// eight floats (`min x`, `max x`, `min y`, `max y`, `min z`, `max z`), then the eight
/// child references. Unused slots have an empty box (`min = +inf`, `max = −inf`).
#[derive(Clone, Copy, Debug, FromBytes, IntoBytes, Immutable, KnownLayout)]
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

/// A leaf of [`WideBvh`], 16 bytes: its plain triangles as the packed block of `lanes`
/// triangles (none when 0) starting at triangle `block` of the block store, and its other
/// items as the range `first .. first + count` of `items`, tested through the caller's
/// callback.
#[derive(Clone, Copy, Debug)]
struct Leaf {
    first: u32,
    count: u32,
    block: u32,
    lanes: u32,
}

const _: () = assert!(std::mem::size_of::<Leaf>() == 16);

/// The `bvh8` accelerator: a wide BVH whose leaves hold at most [`MAX_LEAF`] items. The
/// items that are plain triangles (given to [`WideBvh::build_with_triangles`]) are stored
/// in the leaf's triangle block and tested eight at a time by the block kernel, which
/// finds exactly the scalar test's hits; the others are tested one by one through the
/// caller's callback.
#[derive(Clone, Debug)]
pub struct WideBvh {
    nodes: Pages<Node8>,
    leaves: Vec<Leaf>,
    items: Vec<u32>,
    blocks: BlockStore,
    /// Leaves with a triangle block.
    block_count: usize,
    /// The CPU's lanes, found once at build instead of on every ray.
    cpu: Cpu,
    /// For at most [`SMALL`] items and no triangle blocks, the binary tree answers instead:
    /// one wide node would hold them all, and its per-ray set-up (ray broadcast to the
    /// lanes, child sort) costs more than the few scalar box tests it saves. On the
    /// built-in six-object scene the whole render ran at 21-23 Mrays/s with the wide tree
    /// against 27 with the binary one.
    small: Option<Box<Bvh2>>,
    /// How far apart the origins of a packet's rays may lie (as for [`TriangleBvh`]).
    origin_tolerance: f32,
    /// Each leaf's box, for the packets' per-ray leaf test ([`batch`]); made from the
    /// nodes when packets first need them.
    leaf_boxes: std::sync::OnceLock<Vec<[f32; 6]>>,
}

/// Up to this many callback items, [`WideBvh`] uses the binary tree (see its `small`).
pub const SMALL: usize = WIDTH;

impl WideBvh {
    /// Over items `0..bounds.len()`, all tested through the callback.
    pub fn build(bounds: &[Aabb]) -> Self {
        Self::build_with_triangles(bounds, &[])
    }

    /// Over items `0..bounds.len()`; item `i` with `triangles[i] = Some(t)` is the plain
    /// triangle `t` (its callback test must be the scalar triangle test of `t`, which
    /// the block kernel reproduces), tested in its leaf's block. Items past
    /// `triangles.len()` and those with `None` go through the callback.
    pub fn build_with_triangles(bounds: &[Aabb], triangles: &[Option<BlockTriangle>]) -> Self {
        let tri = |i: u32| triangles.get(i as usize).copied().flatten();
        let c = build::build(bounds, |i| tri(i as u32).is_some());
        let mut leaves = Vec::with_capacity(c.leaves.len());
        let mut items = Vec::new();
        let mut words = Vec::new();
        let mut block_count = 0;
        for &(first, count) in &c.leaves {
            let mine = &c.items[first as usize..(first + count) as usize];
            let mut tris = [(0, BlockTriangle::from_corners([Vec3::ZERO; 3])); MAX_LEAF];
            let mut lanes = 0;
            for (i, t) in mine.iter().filter_map(|&i| Some((i, tri(i)?))) {
                tris[lanes] = (i, t);
                lanes += 1;
            }
            // The store holds fewer triangles than there are items (`build` refuses
            // 2^31 or more), so its offsets fit.
            let block = if lanes == 0 {
                0
            } else {
                block_count += 1;
                block::push(&mut words, &tris[..lanes]) as u32
            };
            let first = items.len() as u32;
            items.extend(mine.iter().filter(|&&i| tri(i).is_none()));
            leaves.push(Leaf {
                first,
                count: items.len() as u32 - first,
                block,
                lanes: lanes as u32,
            });
        }
        let blocks = BlockStore::from_packed(words);
        let small =
            (bounds.len() <= SMALL && block_count == 0).then(|| Box::new(Bvh2::build(bounds)));
        let all = bounds
            .iter()
            .filter(|b| b.is_finite())
            .fold(Aabb::EMPTY, |a, b| a.union(*b));
        let origin_tolerance = if all.is_empty() {
            0.0
        } else {
            triangles::PACKET_ORIGIN_SPREAD * all.extent().length()
        };
        Self {
            nodes: Pages::from_vec(c.nodes),
            leaves,
            items,
            blocks,
            block_count,
            cpu: Cpu::at_most(LaneKind::Avx2),
            small,
            origin_tolerance,
            leaf_boxes: std::sync::OnceLock::new(),
        }
    }

    /// The leaves' boxes by leaf index, made on first use.
    fn leaf_boxes(&self) -> &[[f32; 6]] {
        self.leaf_boxes
            .get_or_init(|| batch::leaf_boxes(&self.nodes, self.leaves.len()))
    }

    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Triangle blocks (leaves with at least one plain triangle).
    pub fn block_count(&self) -> usize {
        self.block_count
    }

    #[inline(always)]
    fn closest_with<L: Isa, F>(
        &self,
        l: L,
        ray: &Ray,
        mut t_max: f32,
        stats: &mut TraversalStats,
        mut test: F,
    ) -> Closest
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        let mut triangle = None;
        // Not only a miss by definition (`Ray::is_finite`): a NaN in the slab test (from
        // a NaN, or `inf − inf` or `inf · 0`) would let the ray into every child, even a
        // node's empty slots, whose references index past the leaves.
        if self.leaves.is_empty() || !ray.is_finite() {
            return Closest { t: t_max, triangle };
        }
        let r = RayLanes::new(l, ray.origin, ray.dir, 0.0);
        let (items, leaves, blocks) = (&self.items, &self.leaves, self.blocks.view());
        closest_core::<false, _, _, _>(
            l,
            &self.nodes,
            &r,
            &mut t_max,
            &mut stats.nodes,
            #[inline(always)]
            |leaf, t_max| {
                let leaf = leaves[leaf as usize];
                if leaf.lanes != 0 {
                    stats.primitive_tests += leaf.lanes as u64;
                    let b = blocks.block(leaf.block as usize, leaf.lanes as usize);
                    let h = block_hits(l, b, &r, *t_max);
                    h.each_closer(t_max, |i| {
                        triangle = Some(TriangleHit {
                            item: b.id(i),
                            u: h.u[i],
                            v: h.v[i],
                        });
                    });
                }
                for &item in &items[leaf.first as usize..(leaf.first + leaf.count) as usize] {
                    stats.primitive_tests += 1;
                    if let Some(t) = test(item, *t_max) {
                        *t_max = t;
                        triangle = None;
                    }
                }
            },
            |_| std::ptr::null(),
        );
        Closest { t: t_max, triangle }
    }

    #[inline(always)]
    fn any_with<L: Isa, F>(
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
        if self.leaves.is_empty() || !ray.is_finite() {
            return false;
        }
        let r = RayLanes::new(l, ray.origin, ray.dir, 0.0);
        let (items, leaves, blocks) = (&self.items, &self.leaves, self.blocks.view());
        any_core::<false, _, _, _>(
            l,
            &self.nodes,
            &r,
            t_max,
            &mut stats.nodes,
            #[inline(always)]
            |leaf| {
                let leaf = leaves[leaf as usize];
                if leaf.lanes != 0 {
                    stats.primitive_tests += leaf.lanes as u64;
                    let b = blocks.block(leaf.block as usize, leaf.lanes as usize);
                    if block_hits(l, b, &r, t_max).mask != 0 {
                        return true;
                    }
                }
                for &item in &items[leaf.first as usize..(leaf.first + leaf.count) as usize] {
                    stats.primitive_tests += 1;
                    if test(item, t_max) {
                        return true;
                    }
                }
                false
            },
            |_| std::ptr::null(),
        )
    }

    /// The same closest-hit query on the portable lanes, whatever the CPU (for tests
    /// that compare the two kernels).
    pub fn closest_portable<F>(
        &self,
        ray: &Ray,
        t_max: f32,
        stats: &mut TraversalStats,
        test: F,
    ) -> Closest
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        self.closest_with(Portable, ray, t_max, stats, test)
    }

    /// The same any-hit query on the portable lanes, whatever the CPU.
    pub fn any_portable<F>(
        &self,
        ray: &Ray,
        t_max: f32,
        stats: &mut TraversalStats,
        test: F,
    ) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        self.any_with(Portable, ray, t_max, stats, test)
    }
}

impl Accelerator for WideBvh {
    const KIND: AccelKind = AccelKind::Bvh;

    fn build_over(bounds: &[Aabb], triangles: &[Option<BlockTriangle>]) -> Self {
        Self::build_with_triangles(bounds, triangles)
    }

    #[inline]
    fn closest<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, test: F) -> Closest
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        if let Some(b) = &self.small {
            return b.closest(ray, t_max, stats, test);
        }
        self.cpu.run(Query {
            bvh: self,
            ray,
            t_max,
            stats,
            test: Closer(test),
        })
    }

    #[inline]
    fn any<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, test: F) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        if let Some(b) = &self.small {
            return b.any(ray, t_max, stats, test);
        }
        self.cpu.run(Query {
            bvh: self,
            ray,
            t_max,
            stats,
            test: Blocks(test),
        })
    }

    fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node8>()
            + self.leaves.len() * std::mem::size_of::<Leaf>()
            + self.items.len() * 4
            + self.blocks.memory_bytes()
            + self.small.as_ref().map_or(0, |b| b.memory_bytes())
            + self.leaf_boxes.get().map_or(0, |b| b.len() * 24)
    }
}

/// One ray's query of a [`WideBvh`] as a [`Kernel`]: `test` is a [`Closer`] (closest
/// hit) or a [`Blocks`] (any hit).
struct Query<'a, T> {
    bvh: &'a WideBvh,
    ray: &'a Ray,
    t_max: f32,
    stats: &'a mut TraversalStats,
    test: T,
}

/// A closest-hit query's callback test.
struct Closer<F>(F);
/// An any-hit query's callback test.
struct Blocks<F>(F);

impl<F: FnMut(u32, f32) -> Option<f32>> Kernel for Query<'_, Closer<F>> {
    type Output = Closest;
    #[inline(always)]
    fn run<S: Isa>(self, l: S) -> Closest {
        let Query {
            bvh,
            ray,
            t_max,
            stats,
            test,
        } = self;
        bvh.closest_with(l, ray, t_max, stats, test.0)
    }
}

impl<F: FnMut(u32, f32) -> bool> Kernel for Query<'_, Blocks<F>> {
    type Output = bool;
    #[inline(always)]
    fn run<S: Isa>(self, l: S) -> bool {
        let Query {
            bvh,
            ray,
            t_max,
            stats,
            test,
        } = self;
        bvh.any_with(l, ray, t_max, stats, test.0)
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
