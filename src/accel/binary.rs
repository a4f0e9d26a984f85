//! The walk the binary hierarchies share (`bvh2`'s boxes, `sphere-tree`'s spheres): a
//! flat array of nodes in depth-first order, each either two adjacent children or a
//! range of items, walked near child first with a small stack. What a node's volume is,
//! and how a ray enters it, is the [`Volume`]'s.

use super::TraversalStats;
use crate::math::Ray;

/// A node's bounding volume, tested against a ray's segment `[0, t_max]`.
pub(crate) trait Volume: Copy {
    /// What every test of one ray shares, computed once per query.
    type Query;
    /// Whether closest-hit walks count the re-test of a node popped from the stack in
    /// [`TraversalStats::nodes`] (the any-hit walk always does: it tests nodes only when
    /// it pops them).
    const COUNT_POPPED: bool;
    fn query(ray: &Ray) -> Self::Query;
    /// A lower bound of the parameter at which the segment enters the volume, or `None`
    /// when it misses.
    fn enter(&self, q: &Self::Query, t_max: f32) -> Option<f32>;
}

/// One node: its volume, then either the index of the first of two adjacent children
/// (`count == 0`) or a range `first..first + count` of the tree's items.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub(crate) struct Node<V> {
    pub volume: V,
    pub first: u32,
    pub count: u32,
}

/// Entries of the traversal stack: at most one more a level, and the builders' trees are at
/// most [`super::sah::MAX_DEPTH`] levels deep.
const STACK: usize = super::sah::MAX_DEPTH + 2;

/// `impl Accelerator for $ty` where `$ty` holds a [`Tree`] in its field `tree` and is
/// built by `$ty::build(bounds)`: the queries are the tree's walks.
macro_rules! tree_accelerator {
    ($ty:ty, $kind:expr) => {
        impl $crate::accel::Accelerator for $ty {
            const KIND: $crate::accel::AccelKind = $kind;

            fn build_over(
                bounds: &[$crate::math::Aabb],
                _: &[Option<$crate::accel::BlockTriangle>],
            ) -> Self {
                Self::build(bounds)
            }

            #[inline]
            fn closest<F>(
                &self,
                ray: &$crate::math::Ray,
                t_max: f32,
                stats: &mut $crate::accel::TraversalStats,
                test: F,
            ) -> $crate::accel::Closest
            where
                F: FnMut(u32, f32) -> Option<f32>,
            {
                $crate::accel::Closest::of_callback(self.tree.closest(ray, t_max, stats, test))
            }

            fn memory_bytes(&self) -> usize {
                self.tree.memory_bytes()
            }

            #[inline]
            fn any<F>(
                &self,
                ray: &$crate::math::Ray,
                t_max: f32,
                stats: &mut $crate::accel::TraversalStats,
                test: F,
            ) -> bool
            where
                F: FnMut(u32, f32) -> bool,
            {
                self.tree.any(ray, t_max, stats, test)
            }
        }
    };
}
pub(super) use tree_accelerator;

/// A binary hierarchy: node 0 is the root (no nodes when there are no items); leaves are
/// never empty.
#[derive(Clone, Debug)]
pub(crate) struct Tree<V> {
    pub nodes: Vec<Node<V>>,
    pub items: Vec<u32>,
}

impl<V: Volume> Tree<V> {
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.nodes.len() * std::mem::size_of::<Node<V>>()
            + self.items.len() * 4
    }

    #[inline]
    fn leaf(&self, n: &Node<V>) -> &[u32] {
        &self.items[n.first as usize..(n.first + n.count) as usize]
    }

    /// Closest hit, as [`super::Accel::closest`].
    #[inline]
    pub fn closest<F>(
        &self,
        ray: &Ray,
        mut t_max: f32,
        stats: &mut TraversalStats,
        mut test: F,
    ) -> f32
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        let Some(root) = self.nodes.first() else {
            return t_max;
        };
        let q = V::query(ray);
        stats.nodes += 1;
        if root.volume.enter(&q, t_max).is_none() {
            return t_max;
        }
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut node = 0u32;
        loop {
            let n = &self.nodes[node as usize];
            if n.count > 0 {
                for &item in self.leaf(n) {
                    stats.primitive_tests += 1;
                    if let Some(t) = test(item, t_max) {
                        t_max = t;
                    }
                }
            } else {
                let (a, b) = (n.first, n.first + 1);
                stats.nodes += 2;
                let ta = self.nodes[a as usize].volume.enter(&q, t_max);
                let tb = self.nodes[b as usize].volume.enter(&q, t_max);
                match (ta, tb) {
                    (Some(ta), Some(tb)) => {
                        let (near, far) = if ta <= tb { (a, b) } else { (b, a) };
                        if sp < STACK {
                            stack[sp] = far;
                            sp += 1;
                        }
                        node = near;
                        continue;
                    }
                    (Some(_), None) => {
                        node = a;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = b;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // Pop, re-testing each volume against the narrowed segment.
            loop {
                if sp == 0 {
                    return t_max;
                }
                sp -= 1;
                node = stack[sp];
                stats.nodes += V::COUNT_POPPED as u64;
                if self.nodes[node as usize].volume.enter(&q, t_max).is_some() {
                    break;
                }
            }
        }
    }

    /// Any hit, as [`super::Accel::any`]: children in their stored order.
    #[inline]
    pub fn any<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, mut test: F) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        if self.nodes.is_empty() {
            return false;
        }
        let q = V::query(ray);
        let mut stack = [0u32; STACK];
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let n = &self.nodes[stack[sp] as usize];
            stats.nodes += 1;
            if n.volume.enter(&q, t_max).is_none() {
                continue;
            }
            if n.count > 0 {
                for &item in self.leaf(n) {
                    stats.primitive_tests += 1;
                    if test(item, t_max) {
                        return true;
                    }
                }
            } else if sp + 2 <= STACK {
                stack[sp] = n.first + 1;
                stack[sp + 1] = n.first;
                sp += 2;
            }
        }
        false
    }
}
