//! Building the wide BVH: a binary tree by the binned surface area heuristic (Wald 2007),
//! built in parallel for large inputs, then collapsed into eight-wide nodes by the SAH
//! (`collapse.rs`).

use super::{MAX_LEAF, Node8, collapse};
use crate::math::{Aabb, Vec3};

const BINS: usize = 32;
/// Below this many items a subtree is built on the calling thread.
const PARALLEL_MIN: usize = 8192;
/// Past this depth the builder splits at the median, which bounds the tree's depth (and
/// so the traversal stack) whatever the input.
const SAH_MAX_DEPTH: usize = 40;
/// Cost of visiting a node relative to testing one item, for the SAH.
pub(super) const TRAVERSAL_COST: f32 = 1.0;

/// An item's box and its index, moved around as one 32-byte record while partitioning
/// (cheaper than chasing an index into a separate bounds array).
#[derive(Clone, Copy, Debug)]
struct PrimRef {
    min: Vec3,
    id: u32,
    max: Vec3,
}

impl PrimRef {
    #[inline]
    fn centroid(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
    fn aabb(&self) -> Aabb {
        Aabb {
            min: self.min,
            max: self.max,
        }
    }
}

/// The binary tree, as built.
pub(super) enum BNode {
    Leaf {
        bounds: Aabb,
        first: u32,
        count: u32,
    },
    Inner {
        bounds: Aabb,
        children: Box<[BNode; 2]>,
    },
}

impl BNode {
    pub(super) fn bounds(&self) -> Aabb {
        match self {
            BNode::Leaf { bounds, .. } | BNode::Inner { bounds, .. } => *bounds,
        }
    }
}

/// The collapsed tree: nodes (the root is node 0), leaves as ranges of `items`, and the
/// items (the input indices in leaf order). Items with non-finite bounds are left out.
pub(super) struct Collapsed {
    pub nodes: Vec<Node8>,
    pub leaves: Vec<(u32, u32)>,
    pub items: Vec<u32>,
}

/// Set in a [`PrimRef`]'s id while building when the item is tested through the callback
/// rather than in a triangle block: such leaves are sized by the SAH, not filled to eight.
const CALLBACK_BIT: u32 = 1 << 31;
/// Cost of testing a leaf's triangle block, relative to one item test (one eight-lane
/// kernel, about the cost of one box test), for the leaf-or-split decision.
const BLOCK_COST: f32 = 1.0;

/// Builds over `bounds`; `in_block(i)` says whether item `i` will be stored in its leaf's
/// triangle block (a leaf of those is one kernel call, so it is filled up to eight).
pub(super) fn build(bounds: &[Aabb], in_block: impl Fn(usize) -> bool) -> Collapsed {
    assert!(
        bounds.len() < CALLBACK_BIT as usize,
        "at most 2^31 - 1 items"
    );
    let mut refs: Vec<PrimRef> = bounds
        .iter()
        .enumerate()
        .filter(|(_, b)| b.is_finite() && !b.is_empty())
        .map(|(i, b)| PrimRef {
            min: b.min,
            id: i as u32 | if in_block(i) { 0 } else { CALLBACK_BIT },
            max: b.max,
        })
        .collect();
    let mut out = Collapsed {
        nodes: Vec::new(),
        leaves: Vec::new(),
        items: Vec::new(),
    };
    if refs.is_empty() {
        out.nodes.push(Node8::EMPTY);
        return out;
    }
    let root = split(&mut refs, 0, 0);
    out.items = refs.iter().map(|r| r.id & !CALLBACK_BIT).collect();
    let leaf_cost = |first: u32, count: u32| {
        let leaf = &refs[first as usize..(first + count) as usize];
        let callbacks = leaf.iter().filter(|r| r.id & CALLBACK_BIT != 0).count() as u32;
        test_cost([count - callbacks, callbacks])
    };
    collapse::collapse(&root, &mut out, &leaf_cost);
    out
}

fn bounds_of(refs: &[PrimRef]) -> (Aabb, Aabb) {
    let mut b = Aabb::EMPTY;
    let mut c = Aabb::EMPTY;
    for r in refs {
        b = b.union(r.aabb());
        c = c.union_point(r.centroid());
    }
    (b, c)
}

/// Builds the subtree of `refs` (which start at `offset` in the whole array).
fn split(refs: &mut [PrimRef], offset: usize, depth: usize) -> BNode {
    let (bounds, cb) = bounds_of(refs);
    let leaf = |refs: &[PrimRef]| BNode::Leaf {
        bounds,
        first: offset as u32,
        count: refs.len() as u32,
    };
    let n = refs.len();
    if n <= MAX_LEAF {
        // A leaf's block is tested as one eight-lane operation, about the cost of one node
        // test: splitting eight or fewer triangles further only adds nodes (counted on the
        // bunny meshes: fewest node and block visits per ray at this threshold). Items
        // tested one by one through the callback cost one test each: the SAH decides.
        let callbacks = refs.iter().filter(|r| r.id & CALLBACK_BIT != 0).count();
        if callbacks == 0 || n == 1 || depth >= SAH_MAX_DEPTH {
            return leaf(refs);
        }
        let leaf_cost = callbacks as f32 + if callbacks < n { BLOCK_COST } else { 0.0 };
        return match small_split(refs, bounds.half_area()) {
            Some((cost, mid)) if cost < leaf_cost => inner(refs, mid, offset, depth, bounds),
            _ => leaf(refs),
        };
    }
    let mid = if depth < SAH_MAX_DEPTH {
        find_split(refs, &cb, bounds.half_area())
            .and_then(|s| partition(refs, &cb, &s))
            .unwrap_or_else(|| median_split(refs, &cb))
    } else {
        median_split(refs, &cb)
    };
    inner(refs, mid, offset, depth, bounds)
}

/// The inner node over `refs` split at `mid`, its children built (in parallel when big).
fn inner(refs: &mut [PrimRef], mid: usize, offset: usize, depth: usize, bounds: Aabb) -> BNode {
    let n = refs.len();
    let (left, right) = refs.split_at_mut(mid);
    let (a, b) = if n >= PARALLEL_MIN {
        rayon::join(
            || split(left, offset, depth + 1),
            || split(right, offset + mid, depth + 1),
        )
    } else {
        (
            split(left, offset, depth + 1),
            split(right, offset + mid, depth + 1),
        )
    };
    BNode::Inner {
        bounds,
        children: Box::new([a, b]),
    }
}

fn median_split(refs: &mut [PrimRef], cb: &Aabb) -> usize {
    let axis = cb.extent().max_position();
    let mid = refs.len() / 2;
    refs.select_nth_unstable_by(mid, |a, b| {
        a.centroid()[axis].total_cmp(&b.centroid()[axis])
    });
    mid
}

/// The best SAH split of at most [`MAX_LEAF`] items, trying every split of the items
/// sorted by centroid on each axis (cheaper than binning so few): its cost (as
/// [`find_split`]'s) and the left part's length, with `refs` left sorted on that axis.
fn small_split(refs: &mut [PrimRef], parent_area: f32) -> Option<(f32, usize)> {
    let n = refs.len();
    let mut best: Option<(f32, usize, usize)> = None; // cost, axis, left length
    for axis in 0..3 {
        refs.sort_unstable_by(|a, b| a.centroid()[axis].total_cmp(&b.centroid()[axis]));
        let mut right_area = [0.0f32; MAX_LEAF];
        let mut acc = Aabb::EMPTY;
        for k in (1..n).rev() {
            acc = acc.union(refs[k].aabb());
            right_area[k] = acc.half_area();
        }
        let mut acc = Aabb::EMPTY;
        for k in 1..n {
            acc = acc.union(refs[k - 1].aabb());
            let cost = TRAVERSAL_COST
                + (acc.half_area() * k as f32 + right_area[k] * (n - k) as f32)
                    / parent_area.max(f32::MIN_POSITIVE);
            if best.is_none_or(|(b, _, _)| cost < b) {
                best = Some((cost, axis, k));
            }
        }
    }
    let (cost, axis, mid) = best?;
    refs.sort_unstable_by(|a, b| a.centroid()[axis].total_cmp(&b.centroid()[axis]));
    Some((cost, mid))
}

/// A binned SAH plane: its cost (in item tests, items counted one each) and where it is.
struct Split {
    cost: f32,
    axis: usize,
    /// The last bin of the left side.
    bin: usize,
    scale: f32,
}

/// The best binned SAH plane for `refs`, or `None` when no plane separates the
/// centroids (all coincide).
fn find_split(refs: &[PrimRef], cb: &Aabb, parent_area: f32) -> Option<Split> {
    let extent = cb.extent();
    let mut bin_box = [[Aabb::EMPTY; BINS]; 3];
    // Per bin: items in triangle blocks, and callback items.
    let mut bin_count = [[[0u32; 2]; BINS]; 3];
    let scale = Vec3::from_array(std::array::from_fn(|a| {
        if extent[a] > 0.0 {
            BINS as f32 * (1.0 - 1e-6) / extent[a]
        } else {
            0.0
        }
    }));
    for r in refs.iter() {
        let b = ((r.centroid() - cb.min) * scale)
            .as_uvec3()
            .min(glam::UVec3::splat(BINS as u32 - 1));
        let kind = (r.id & CALLBACK_BIT != 0) as usize;
        for a in 0..3 {
            let k = b[a] as usize;
            bin_box[a][k] = bin_box[a][k].union(r.aabb());
            bin_count[a][k][kind] += 1;
        }
    }
    let mut best: Option<Split> = None;
    for a in 0..3 {
        if extent[a] <= 0.0 {
            continue;
        }
        let mut right_area = [0.0f32; BINS];
        let mut right_count = [[0u32; 2]; BINS];
        let (mut acc, mut c) = (Aabb::EMPTY, [0, 0]);
        for k in (1..BINS).rev() {
            acc = acc.union(bin_box[a][k]);
            c = [c[0] + bin_count[a][k][0], c[1] + bin_count[a][k][1]];
            right_area[k] = acc.half_area();
            right_count[k] = c;
        }
        let (mut acc, mut c) = (Aabb::EMPTY, [0, 0]);
        for k in 0..BINS - 1 {
            acc = acc.union(bin_box[a][k]);
            c = [c[0] + bin_count[a][k][0], c[1] + bin_count[a][k][1]];
            let r = right_count[k + 1];
            if c[0] + c[1] == 0 || r[0] + r[1] == 0 {
                continue;
            }
            let cost = TRAVERSAL_COST
                + (acc.half_area() * test_cost(c) + right_area[k + 1] * test_cost(r))
                    / parent_area.max(f32::MIN_POSITIVE);
            if best.as_ref().is_none_or(|b| cost < b.cost) {
                best = Some(Split {
                    cost,
                    axis: a,
                    bin: k,
                    scale: scale[a],
                });
            }
        }
    }
    best
}

/// The SAH's cost of testing `[block items, callback items]`: triangles go eight to a
/// block, one kernel call each (as Embree counts its blocks of four), so that splits
/// which leave groups of eight cost less than those which leave nine; callback items
/// cost one test each.
/// Measured (`whitted bench rays`, 2 threads, A/B alternated, load ~1.7) against one
/// per triangle: bunny_sub2 leaves of 7.48 triangles instead of 5.85, 51.0 B/triangle
/// instead of 54.0, shadow rays 3-5% faster; bunny_sub4 48.7 B/triangle, 2-4%.
#[inline]
fn test_cost([tri, cb]: [u32; 2]) -> f32 {
    tri.div_ceil(MAX_LEAF as u32) as f32 * BLOCK_COST + cb as f32
}

/// Partitions `refs` at `split` and returns the left part's length, or `None` when one
/// side would be empty.
fn partition(refs: &mut [PrimRef], cb: &Aabb, split: &Split) -> Option<usize> {
    let n = refs.len();
    let (lo, s, axis, bin) = (cb.min[split.axis], split.scale, split.axis, split.bin);
    let left_of = |r: &PrimRef| ((((r.centroid()[axis] - lo) * s) as usize).min(BINS - 1)) <= bin;
    let mut i = 0;
    let mut j = n;
    while i < j {
        if left_of(&refs[i]) {
            i += 1;
        } else {
            j -= 1;
            refs.swap(i, j);
        }
    }
    (i > 0 && i < n).then_some(i)
}
