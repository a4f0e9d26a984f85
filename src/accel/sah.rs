//! The one binary tree builder of the SAH hierarchies (`bvh2`, and the wide `bvh` that
//! collapses it into eight-wide nodes): top-down splits at the plane of least surface
//! area heuristic cost among binned centroids (Wald, "On fast Construction of SAH-based
//! Bounding Volume Hierarchies", 2007), in parallel for large inputs.
//!
//! | parameter | value | meaning |
//! |---|---|---|
//! | bins | 32 per axis | candidate planes at the bins' borders, all three axes at once |
//! | traversal cost | 1 item test | a node visit, for the SAH |
//! | small nodes | ≤ `max_leaf` items: every split of the centroid-sorted items | exact instead of binned; a leaf unless a split costs less |
//! | depth limit | 40 | past it, and where no plane separates the centroids, the median along the widest axis: the depth stays below 40 + 31 |
//! | parallel | subtrees of ≥ 8192 items | built on rayon's pool; the tree does not depend on the threads |
//! | items left out | non-finite or empty boxes | no ray can enter them |
//!
//! Items are counted in the SAH as the accelerator tests them: those in a triangle block
//! (the wide tree's leaves) `max_leaf` to a kernel call, the others one test each.

use crate::math::{Aabb, Vec3};

const BINS: usize = 32;
/// The largest `max_leaf` a build may ask for.
pub(crate) const LEAF_LIMIT: usize = 8;
/// Below this many items a subtree is built on the calling thread.
const PARALLEL_MIN: usize = 8192;
/// Past this depth the builder splits at the median, which bounds the tree's depth (and
/// so the traversal stack) whatever the input.
const SAH_MAX_DEPTH: usize = 40;
/// The deepest a built tree's leaves lie: the SAH's 40 levels, then median splits of at
/// most 2^31 items.
pub(crate) const MAX_DEPTH: usize = SAH_MAX_DEPTH + 31;
/// Cost of visiting a node relative to testing one item, for the SAH.
pub(crate) const TRAVERSAL_COST: f32 = 1.0;
/// Set in a [`PrimRef`]'s id while building when the item is tested through the callback
/// rather than in a triangle block: such leaves are sized by the SAH, not filled up.
const CALLBACK_BIT: u32 = 1 << 31;
/// Cost of testing a leaf's triangle block, relative to one item test (one eight-lane
/// kernel, about the cost of one box test), for the leaf-or-split decision.
const BLOCK_COST: f32 = 1.0;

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
    fn is_callback(&self) -> bool {
        self.id & CALLBACK_BIT != 0
    }
}

/// A node of the binary tree, as built: a leaf is the range `first..first + count` of
/// [`Binary::items`]. Bounds are the items' union, unpadded.
pub(crate) enum BNode {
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
    pub(crate) fn bounds(&self) -> Aabb {
        match self {
            BNode::Leaf { bounds, .. } | BNode::Inner { bounds, .. } => *bounds,
        }
    }
}

/// A built binary tree: its root (`None` when no item has a finite, non-empty box) and
/// the items in leaf order.
pub(crate) struct Binary {
    pub root: Option<BNode>,
    refs: Vec<PrimRef>,
    max_leaf: usize,
}

impl Binary {
    /// The input indices in leaf order.
    pub fn items(&self) -> Vec<u32> {
        self.refs.iter().map(|r| r.id & !CALLBACK_BIT).collect()
    }

    /// The SAH cost of testing the leaf `first..first + count`, in item tests.
    pub fn leaf_cost(&self, first: u32, count: u32) -> f32 {
        let leaf = &self.refs[first as usize..(first + count) as usize];
        let callbacks = leaf.iter().filter(|r| r.is_callback()).count() as u32;
        test_cost([count - callbacks, callbacks], self.max_leaf)
    }
}

/// Builds over `bounds` with leaves of at most `max_leaf` items; `in_block(i)` says
/// whether item `i` will be stored in its leaf's triangle block (a leaf of those is one
/// kernel call, so it is filled up to `max_leaf`).
pub(crate) fn build(bounds: &[Aabb], max_leaf: usize, in_block: impl Fn(usize) -> bool) -> Binary {
    assert!(
        bounds.len() < CALLBACK_BIT as usize,
        "at most 2^31 - 1 items"
    );
    assert!((1..=LEAF_LIMIT).contains(&max_leaf));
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
    let root = (!refs.is_empty()).then(|| Builder { max_leaf }.split(&mut refs, 0, 0));
    Binary {
        root,
        refs,
        max_leaf,
    }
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

#[derive(Clone, Copy)]
struct Builder {
    max_leaf: usize,
}

impl Builder {
    /// Builds the subtree of `refs` (which start at `offset` in the whole array).
    fn split(self, refs: &mut [PrimRef], offset: usize, depth: usize) -> BNode {
        let (bounds, cb) = bounds_of(refs);
        let leaf = |refs: &[PrimRef]| BNode::Leaf {
            bounds,
            first: offset as u32,
            count: refs.len() as u32,
        };
        let n = refs.len();
        if n <= self.max_leaf {
            // A leaf's block is tested as one eight-lane operation, about the cost of one
            // node test: splitting eight or fewer triangles further only adds nodes
            // (counted on the bunny meshes: fewest node and block visits per ray at this
            // threshold). Items tested one by one through the callback cost one test
            // each: the SAH decides.
            let callbacks = refs.iter().filter(|r| r.is_callback()).count();
            if callbacks == 0 || n == 1 || depth >= SAH_MAX_DEPTH {
                return leaf(refs);
            }
            let leaf_cost = callbacks as f32 + if callbacks < n { BLOCK_COST } else { 0.0 };
            return match small_split(refs, bounds.half_area()) {
                Some((cost, mid)) if cost < leaf_cost => {
                    self.inner(refs, mid, offset, depth, bounds)
                }
                _ => leaf(refs),
            };
        }
        let mid = if depth < SAH_MAX_DEPTH {
            find_split(refs, &cb, bounds.half_area(), self.max_leaf)
                .and_then(|s| partition(refs, &cb, &s))
                .unwrap_or_else(|| median_split(refs, &cb))
        } else {
            median_split(refs, &cb)
        };
        self.inner(refs, mid, offset, depth, bounds)
    }

    /// The inner node over `refs` split at `mid`, its children built (in parallel when
    /// big).
    fn inner(
        self,
        refs: &mut [PrimRef],
        mid: usize,
        offset: usize,
        depth: usize,
        bounds: Aabb,
    ) -> BNode {
        let n = refs.len();
        let (left, right) = refs.split_at_mut(mid);
        let (a, b) = if n >= PARALLEL_MIN {
            rayon::join(
                || self.split(left, offset, depth + 1),
                || self.split(right, offset + mid, depth + 1),
            )
        } else {
            (
                self.split(left, offset, depth + 1),
                self.split(right, offset + mid, depth + 1),
            )
        };
        BNode::Inner {
            bounds,
            children: Box::new([a, b]),
        }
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

/// The best SAH split of at most [`LEAF_LIMIT`] items, trying every split of the items
/// sorted by centroid on each axis (cheaper than binning so few): its cost (as
/// [`find_split`]'s) and the left part's length, with `refs` left sorted on that axis.
fn small_split(refs: &mut [PrimRef], parent_area: f32) -> Option<(f32, usize)> {
    let n = refs.len();
    let mut best: Option<(f32, usize, usize)> = None; // cost, axis, left length
    for axis in 0..3 {
        refs.sort_unstable_by(|a, b| a.centroid()[axis].total_cmp(&b.centroid()[axis]));
        let mut right_area = [0.0f32; LEAF_LIMIT];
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
fn find_split(refs: &[PrimRef], cb: &Aabb, parent_area: f32, block: usize) -> Option<Split> {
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
        let kind = r.is_callback() as usize;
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
                + (acc.half_area() * test_cost(c, block) + right_area[k + 1] * test_cost(r, block))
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

/// The SAH's cost of testing `[block items, callback items]`: triangles go `block` to a
/// block, one kernel call each (as Embree counts its blocks of four), so that splits
/// which leave groups of eight cost less than those which leave nine; callback items
/// cost one test each.
/// Measured (`whitted bench rays`, 2 threads, A/B alternated, load ~1.7) against one
/// per triangle: bunny_sub2 leaves of 7.48 triangles instead of 5.85, 51.0 B/triangle
/// instead of 54.0, shadow rays 3-5% faster; bunny_sub4 48.7 B/triangle, 2-4%.
#[inline]
fn test_cost([tri, cb]: [u32; 2], block: usize) -> f32 {
    tri.div_ceil(block as u32) as f32 * BLOCK_COST + cb as f32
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
