//! `bvh2`: a binary bounding volume hierarchy built with the surface area heuristic over
//! binned centroids (Wald, "On fast Construction of SAH-based Bounding Volume
//! Hierarchies", 2007), stored as a flat array in depth-first order and traversed
//! near child first with a small stack and scalar slab tests. The simple reference the
//! wide `bvh` (`wide/`) is compared with, besides `none`.

use super::TraversalStats;
use crate::math::{Aabb, Ray, Vec3};

/// One node, 32 bytes: bounds, then either the index of the first of two adjacent children
/// (`count == 0`) or a range `first..first + count` of `items`.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
struct Node {
    min: [f32; 3],
    first: u32,
    max: [f32; 3],
    count: u32,
}

const _: () = assert!(std::mem::size_of::<Node>() == 32);

const BINS: usize = 16;
const MAX_LEAF: usize = 4;
/// Cost of a node visit relative to one primitive test, for the SAH.
const TRAVERSAL_COST: f32 = 1.0;
const STACK: usize = 64;

#[derive(Clone, Debug)]
pub struct Bvh2 {
    nodes: Vec<Node>,
    items: Vec<u32>,
}

impl Bvh2 {
    pub fn build(bounds: &[Aabb]) -> Self {
        let mut items: Vec<u32> = (0..bounds.len() as u32).collect();
        let centroids: Vec<Vec3> = bounds.iter().map(|b| b.center()).collect();
        let mut nodes = Vec::with_capacity(bounds.len().max(1) * 2);
        nodes.push(Node::leaf(Aabb::EMPTY, 0, 0));
        if !bounds.is_empty() {
            let mut builder = Builder {
                bounds,
                centroids: &centroids,
                nodes: &mut nodes,
            };
            builder.split(0, &mut items, 0);
        }
        Self { nodes, items }
    }

    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>() + self.items.len() * 4
    }

    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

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
        if self.items.is_empty() {
            return t_max; // the root is an empty leaf only then; count 0 would read as inner
        }
        let inv = ray.dir.recip();
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut node = 0u32;
        stats.nodes += 1;
        if self.nodes[0].hit(ray, inv, t_max).is_none() {
            return t_max;
        }
        loop {
            let n = &self.nodes[node as usize];
            if n.count > 0 {
                for &item in &self.items[n.first as usize..(n.first + n.count) as usize] {
                    stats.primitive_tests += 1;
                    if let Some(t) = test(item, t_max) {
                        t_max = t;
                    }
                }
            } else {
                let (a, b) = (n.first, n.first + 1);
                stats.nodes += 2;
                let ta = self.nodes[a as usize].hit(ray, inv, t_max);
                let tb = self.nodes[b as usize].hit(ray, inv, t_max);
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
            // Pop, skipping nodes whose entry lies beyond the current closest hit.
            loop {
                if sp == 0 {
                    return t_max;
                }
                sp -= 1;
                node = stack[sp];
                if self.nodes[node as usize].hit(ray, inv, t_max).is_some() {
                    break;
                }
            }
        }
    }

    #[inline]
    pub fn any<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, mut test: F) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        if self.items.is_empty() {
            return false;
        }
        let inv = ray.dir.recip();
        let mut stack = [0u32; STACK];
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let n = &self.nodes[stack[sp] as usize];
            stats.nodes += 1;
            if n.hit(ray, inv, t_max).is_none() {
                continue;
            }
            if n.count > 0 {
                for &item in &self.items[n.first as usize..(n.first + n.count) as usize] {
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

impl Node {
    fn leaf(b: Aabb, first: u32, count: u32) -> Self {
        Self {
            min: b.min.to_array(),
            first,
            max: b.max.to_array(),
            count,
        }
    }

    #[inline]
    fn hit(&self, ray: &Ray, inv: Vec3, t_max: f32) -> Option<f32> {
        let b = Aabb {
            min: Vec3::from_array(self.min),
            max: Vec3::from_array(self.max),
        };
        b.hit_interval(ray, inv, 0.0, t_max).map(|(t0, _)| t0)
    }
}

struct Builder<'a> {
    bounds: &'a [Aabb],
    centroids: &'a [Vec3],
    nodes: &'a mut Vec<Node>,
}

impl Builder<'_> {
    /// Fills node `index` for `items` (a slice of the global item array starting at
    /// `offset`), recursing into children.
    fn split(&mut self, index: usize, items: &mut [u32], offset: usize) {
        let bounds = items
            .iter()
            .fold(Aabb::EMPTY, |b, &i| b.union(self.bounds[i as usize]))
            .padded();
        let leaf = Node::leaf(bounds, offset as u32, items.len() as u32);
        if items.len() <= 1 {
            self.nodes[index] = leaf;
            return;
        }
        let centroid_bounds = items.iter().fold(Aabb::EMPTY, |b, &i| {
            b.union_point(self.centroids[i as usize])
        });
        let mid = match self.best_split(items, &centroid_bounds, bounds.half_area()) {
            Some(mid) => mid,
            None if items.len() <= MAX_LEAF => {
                self.nodes[index] = leaf;
                return;
            }
            // SAH prefers a leaf but it would be too big, or all centroids coincide:
            // split in the middle of the list along the widest axis.
            None => {
                let axis = centroid_bounds.extent().max_position();
                items.sort_unstable_by(|&a, &b| {
                    self.centroids[a as usize][axis].total_cmp(&self.centroids[b as usize][axis])
                });
                items.len() / 2
            }
        };
        let first = self.nodes.len();
        self.nodes.push(leaf);
        self.nodes.push(leaf);
        self.nodes[index] = Node {
            count: 0,
            first: first as u32,
            ..leaf
        };
        let (left, right) = items.split_at_mut(mid);
        self.split(first, left, offset);
        self.split(first + 1, right, offset + mid);
    }

    /// Partitions `items` at the best binned SAH plane and returns the split point, or
    /// `None` if no split beats a leaf.
    fn best_split(&self, items: &mut [u32], cb: &Aabb, parent_area: f32) -> Option<usize> {
        let extent = cb.extent();
        let leaf_cost = items.len() as f32;
        let mut best: Option<(f32, usize, usize)> = None; // cost, axis, bin
        for axis in 0..3 {
            if extent[axis] <= 0.0 {
                continue;
            }
            let scale = BINS as f32 / extent[axis];
            let bin_of = |i: u32| {
                (((self.centroids[i as usize][axis] - cb.min[axis]) * scale) as usize).min(BINS - 1)
            };
            let mut bin_box = [Aabb::EMPTY; BINS];
            let mut bin_count = [0usize; BINS];
            for &i in items.iter() {
                let b = bin_of(i);
                bin_box[b] = bin_box[b].union(self.bounds[i as usize]);
                bin_count[b] += 1;
            }
            // Sweep from the right to get the cost of every right side.
            let mut right_area = [0.0f32; BINS];
            let mut right_count = [0usize; BINS];
            let (mut acc, mut n) = (Aabb::EMPTY, 0);
            for b in (1..BINS).rev() {
                acc = acc.union(bin_box[b]);
                n += bin_count[b];
                right_area[b] = acc.half_area();
                right_count[b] = n;
            }
            let (mut acc, mut n) = (Aabb::EMPTY, 0);
            for b in 0..BINS - 1 {
                acc = acc.union(bin_box[b]);
                n += bin_count[b];
                if n == 0 || right_count[b + 1] == 0 {
                    continue;
                }
                let cost = TRAVERSAL_COST
                    + (acc.half_area() * n as f32 + right_area[b + 1] * right_count[b + 1] as f32)
                        / parent_area.max(f32::MIN_POSITIVE);
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, b));
                }
            }
        }
        let (cost, axis, bin) = best?;
        if cost >= leaf_cost && items.len() <= MAX_LEAF {
            return None;
        }
        let scale = BINS as f32 / extent[axis];
        let mut mid = 0;
        for k in 0..items.len() {
            let i = items[k];
            let b = (((self.centroids[i as usize][axis] - cb.min[axis]) * scale) as usize)
                .min(BINS - 1);
            if b <= bin {
                items.swap(k, mid);
                mid += 1;
            }
        }
        (mid > 0 && mid < items.len()).then_some(mid)
    }
}
