//! `octree`: Stage 3, the lecture's adaptive octree — a cell holding too many items is cut
//! into eight at its centre, and again, so that cells are small where items crowd and
//! large where space is empty (Glassner, "Space Subdivision for Fast Ray Tracing", IEEE
//! CG&A 1984). Traversal is the parametric one of Revelles, Ureña & Lastra, "An
//! Efficient Parametric Algorithm for Octree Traversal" (WSCG 2000): a node's children are
//! visited front to back by the parameters at which the ray crosses its three mid-planes,
//! without a box test per child.
//!
//! | parameter | value | meaning |
//! |---|---|---|
//! | leaf size | ≤ 4 items | a node with more is split (if depth allows and it pays) |
//! | split cost | 2 + Σ area(child)/area(cell) · items(child) < items | a split must lower the expected tests per ray (surface-area argument); see `split_pays` |
//! | depth limit | 12 | root is depth 0; cells at least 1/4096 of the scene per axis |
//! | no progress | leaf | a split is abandoned when two or more children would each hold all the node's items (coincident or straddling items), or when the children would hold more than 4× its items |
//! | reference budget | 16·N + 1024 | item references in all leaves, shared among children by their item counts; a node whose children would exceed its share stays a leaf |
//! | padding | as `grid` | item boxes grow by 1e-5 of the scene's size before insertion |
//! | stop | first leaf whose exit lies beyond the best hit | hits beyond the current leaf are kept but do not end the walk |
//! | dedupe | 64-slot set on the stack, up to 48 items | an item in several leaves is tested once per ray (after 48 distinct items, repeats are tested again, which is harmless: a retest cannot beat its own hit) |
//!
//! Children of a node at depth `d` lie at its centre ± the half-size of depth `d + 1`,
//! computed by the same function in the build and in traversal, so both agree on every
//! mid-plane to the bit.

use super::grid::padding;
use super::{AccelKind, Accelerator, BlockTriangle, Closest, TraversalStats};
use crate::math::{Aabb, Ray, Vec3};

const MAX_LEAF: usize = 4;
const MAX_DEPTH: usize = 12;
/// Children may hold at most this many times their parent's item references.
const DUPLICATION: usize = 4;
/// Item references allowed in all leaves, per item (plus 1024), shared out by items.
const BUDGET_PER_ITEM: usize = 16;
/// Cost of the cell steps a split adds, in units of one item test (see [`split_pays`]).
const SPLIT_STEP_COST: f32 = 2.0;
/// Each level pushes at most three siblings.
const STACK: usize = 3 * MAX_DEPTH + 2;
/// Marks an inner node's `count`.
const INNER: u32 = u32::MAX;

/// One node, 8 bytes: for an inner node (`count == INNER`) the index of the first of its
/// eight adjacent children, in octant order (bit 0: high x, bit 1: high y, bit 2: high
/// z); for a leaf a range `first..first + count` of `items`. Its box is implicit.
#[derive(Clone, Copy, Debug)]
struct Node {
    first: u32,
    count: u32,
}

const _: () = assert!(std::mem::size_of::<Node>() == 8);

#[derive(Clone, Debug)]
pub struct Octree {
    root: Aabb,
    /// Half-size of the cells of each depth.
    halves: [Vec3; MAX_DEPTH + 2],
    nodes: Vec<Node>,
    items: Vec<u32>,
}

/// A node still to visit, with the ray's parameter interval inside it: 28 bytes.
#[derive(Clone, Copy, Debug, Default)]
struct Entry {
    node: u32,
    depth: u32,
    t0: f32,
    t1: f32,
    center: Vec3,
}

impl Octree {
    pub fn build(bounds: &[Aabb]) -> Self {
        let scene = bounds.iter().fold(Aabb::EMPTY, |a, &b| a.union(b));
        let mut tree = Self {
            root: Aabb::EMPTY,
            halves: [Vec3::ZERO; MAX_DEPTH + 2],
            nodes: vec![],
            items: vec![],
        };
        if bounds.is_empty() {
            return tree;
        }
        let pad = padding(&scene);
        tree.root = Aabb {
            min: scene.min - pad,
            max: scene.max + pad,
        };
        tree.halves[0] = tree.root.extent() * 0.5;
        for d in 1..tree.halves.len() {
            tree.halves[d] = tree.halves[d - 1] * 0.5;
        }
        let boxes: Vec<Aabb> = bounds
            .iter()
            .map(|b| Aabb {
                min: b.min - pad,
                max: b.max + pad,
            })
            .collect();
        let mut builder = Builder {
            boxes: &boxes,
            tree: &mut tree,
        };
        builder.tree.nodes.push(Node { first: 0, count: 0 });
        let root = builder.tree.root;
        builder.split(
            0,
            root,
            root.center(),
            0,
            (0..bounds.len() as u32).collect(),
            BUDGET_PER_ITEM * bounds.len() + 1024,
        );
        tree
    }

    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The children of `e` the ray crosses, in ray order (one to four), each with its
    /// parameter interval: the ray starts in the octant its point at `e.t0` lies in and
    /// flips one octant bit at each mid-plane crossed before `e.t1`.
    #[inline]
    fn children(&self, e: &Entry, ray: &Ray, inv: Vec3, out: &mut [Entry; 4]) -> usize {
        let first = self.nodes[e.node as usize].first;
        let half = self.halves[e.depth as usize + 1];
        let mut t_mid = [f32::INFINITY; 3];
        let mut octant = 0usize;
        for a in 0..3 {
            let d = ray.dir[a];
            let high = if d == 0.0 {
                ray.origin[a] >= e.center[a]
            } else {
                t_mid[a] = (e.center[a] - ray.origin[a]) * inv[a];
                if d > 0.0 {
                    e.t0 >= t_mid[a]
                } else {
                    e.t0 < t_mid[a]
                }
            };
            octant |= (high as usize) << a;
        }
        let mut axes = [0usize, 1, 2];
        axes.sort_unstable_by(|&a, &b| t_mid[a].total_cmp(&t_mid[b]));
        let mut n = 0;
        let mut t_start = e.t0;
        let mut push = |octant: usize, t0: f32, t1: f32, n: &mut usize| {
            out[*n] = Entry {
                node: first + octant as u32,
                depth: e.depth + 1,
                t0,
                t1,
                center: child_center(e.center, half, octant),
            };
            *n += 1;
        };
        for a in axes {
            let t = t_mid[a];
            if t > e.t0 && t < e.t1 {
                push(octant, t_start, t, &mut n);
                octant ^= 1 << a;
                t_start = t;
            }
        }
        push(octant, t_start, e.t1, &mut n);
        n
    }

    /// The root entry of a query over `[0, t_max]`, or `None` if the ray misses.
    #[inline]
    fn root_entry(&self, ray: &Ray, inv: Vec3, t_max: f32) -> Option<Entry> {
        if self.nodes.is_empty() {
            return None;
        }
        let (t0, t1) = self.root.hit_interval(ray, inv, 0.0, t_max)?;
        Some(Entry {
            node: 0,
            depth: 0,
            t0,
            t1,
            center: self.root.center(),
        })
    }

    /// Visits leaves front to back, calling `leaf(entry, items)` until it returns true.
    #[inline]
    fn walk(
        &self,
        ray: &Ray,
        t_max: f32,
        stats: &mut TraversalStats,
        mut leaf: impl FnMut(&Entry, &[u32], &mut TraversalStats) -> bool,
    ) {
        let inv = ray.dir.recip();
        let Some(mut cur) = self.root_entry(ray, inv, t_max) else {
            return;
        };
        let mut stack = [Entry::default(); STACK];
        let mut sp = 0usize;
        let mut kids = [Entry::default(); 4];
        loop {
            stats.nodes += 1;
            let n = self.nodes[cur.node as usize];
            if n.count == INNER {
                let k = self.children(&cur, ray, inv, &mut kids);
                for e in kids[1..k].iter().rev() {
                    stack[sp] = *e;
                    sp += 1;
                }
                cur = kids[0];
                continue;
            }
            let items = &self.items[n.first as usize..(n.first + n.count) as usize];
            if leaf(&cur, items, stats) || sp == 0 {
                return;
            }
            sp -= 1;
            cur = stack[sp];
        }
    }
}

impl Accelerator for Octree {
    const KIND: AccelKind = AccelKind::Octree;

    fn build_over(bounds: &[Aabb], _: &[Option<BlockTriangle>]) -> Self {
        Self::build(bounds)
    }

    fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.nodes.len() * std::mem::size_of::<Node>()
            + self.items.len() * 4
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
        let mut tested = TestedSet::new();
        self.walk(ray, t_max, stats, |e, items, stats| {
            for &item in items {
                if tested.insert(item) {
                    stats.primitive_tests += 1;
                    if let Some(t) = test(item, t_max) {
                        t_max = t;
                    }
                }
            }
            // The best hit lies in this leaf (or before it): later leaves lie beyond.
            t_max <= e.t1
        });
        Closest::of_callback(t_max)
    }

    #[inline]
    fn any<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, mut test: F) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        let mut tested = TestedSet::new();
        let mut found = false;
        self.walk(ray, t_max, stats, |_, items, stats| {
            for &item in items {
                if tested.insert(item) {
                    stats.primitive_tests += 1;
                    if test(item, t_max) {
                        found = true;
                        return true;
                    }
                }
            }
            false
        });
        found
    }
}

/// Centre of child `octant` of a node centred at `center`, whose children have half-size
/// `half`. The build and the traversal both call this, so mid-planes agree exactly.
#[inline]
fn child_center(center: Vec3, half: Vec3, octant: usize) -> Vec3 {
    Vec3::new(
        if octant & 1 != 0 {
            center.x + half.x
        } else {
            center.x - half.x
        },
        if octant & 2 != 0 {
            center.y + half.y
        } else {
            center.y - half.y
        },
        if octant & 4 != 0 {
            center.z + half.z
        } else {
            center.z - half.z
        },
    )
}

struct Builder<'a> {
    /// Padded item boxes.
    boxes: &'a [Aabb],
    tree: &'a mut Octree,
}

impl Builder<'_> {
    /// Fills node `index`, whose cell is `cell` split at `center`, for `items`, with at
    /// most `budget` item references in the leaves below it.
    fn split(
        &mut self,
        index: usize,
        cell: Aabb,
        center: Vec3,
        depth: usize,
        items: Vec<u32>,
        budget: usize,
    ) {
        if items.len() > MAX_LEAF && depth < MAX_DEPTH {
            // One pass over the items. Every item overlaps `cell` (the root holds every
            // box, and a child only items that overlap it), so an item overlaps a child
            // exactly when, on each axis, it reaches the child's side of the mid-plane:
            // `min ≤ centre` for the low half, `max ≥ centre` for the high one.
            let mut lists: [Vec<u32>; 8] = Default::default();
            for &i in &items {
                let b = &self.boxes[i as usize];
                let low = b.min.cmple(center).bitmask();
                let high = b.max.cmpge(center).bitmask();
                for (octant, list) in lists.iter_mut().enumerate() {
                    let o = octant as u32;
                    // Axes where the octant is on the high side need `high`, others `low`.
                    if (o & !high) | (!o & 7 & !low) == 0 {
                        list.push(i);
                    }
                }
            }
            let total: usize = lists.iter().map(Vec::len).sum();
            // Items that all fall into one child only shrink the cell around them, which
            // costs no duplication; items that all straddle a plane (coincident ones)
            // would be copied into several children without ever separating.
            let non_empty = lists.iter().filter(|l| !l.is_empty()).count();
            let progress =
                non_empty == 1 || lists.iter().any(|l| !l.is_empty() && l.len() < items.len());
            if progress
                && total <= DUPLICATION * items.len()
                && total <= budget
                && split_pays(cell, center, &lists, items.len())
            {
                let first = self.tree.nodes.len();
                self.tree.nodes.extend([Node { first: 0, count: 0 }; 8]);
                self.tree.nodes[index] = Node {
                    first: first as u32,
                    count: INNER,
                };
                let half = self.tree.halves[depth + 1];
                for (octant, list) in lists.into_iter().enumerate() {
                    // Each child gets its share of the budget by its items (at least
                    // its own items, since `total <= budget`), so that running out
                    // stops the splits evenly instead of leaving the last-built part
                    // of the tree as huge leaves.
                    let share = (budget as u64 * list.len() as u64 / total.max(1) as u64) as usize;
                    self.split(
                        first + octant,
                        child_cell(cell, center, octant),
                        child_center(center, half, octant),
                        depth + 1,
                        list,
                        share,
                    );
                }
                return;
            }
        }
        self.tree.nodes[index] = Node {
            first: self.tree.items.len() as u32,
            count: items.len() as u32,
        };
        self.tree.items.extend(items);
    }
}

/// Whether cutting `cell` into its octants lowers the expected cost of a ray that enters
/// it (the surface-area argument of MacDonald & Booth, applied to octree cells): a leaf
/// costs one test per item; a split costs a few cell steps plus, for each child, its
/// items weighted by the chance that a ray through the cell crosses the child (area
/// ratio). Without it, a leaf size below a mesh's vertex valence (six triangles meet at a
/// vertex) makes every cell around every vertex split down to the depth limit, each level
/// copying the same triangles: 16 references per triangle on a 51k-triangle torus, the
/// reference budget spent, and leaves of thousands of items where it ran out.
fn split_pays(cell: Aabb, center: Vec3, lists: &[Vec<u32>; 8], items: usize) -> bool {
    let area = cell.half_area();
    if area.is_nan() || area <= 0.0 {
        return false;
    }
    let expected: f32 = lists
        .iter()
        .enumerate()
        .map(|(octant, l)| child_cell(cell, center, octant).half_area() / area * l.len() as f32)
        .sum();
    SPLIT_STEP_COST + expected < items as f32
}

/// The part of `cell` on the `octant` side of the mid-planes through `center`.
fn child_cell(cell: Aabb, center: Vec3, octant: usize) -> Aabb {
    let mut c = cell;
    for a in 0..3 {
        if octant & (1 << a) != 0 {
            c.min[a] = center[a];
        } else {
            c.max[a] = center[a];
        }
    }
    c
}

/// Items already tested by one query: open addressing in 64 slots on the stack.
struct TestedSet {
    slots: [u32; 64],
    len: u32,
}

impl TestedSet {
    const EMPTY: u32 = u32::MAX;
    /// Beyond this many entries the set stops recording (keeps probes short).
    const CAPACITY: u32 = 48;

    #[inline]
    fn new() -> Self {
        Self {
            slots: [Self::EMPTY; 64],
            len: 0,
        }
    }

    /// True if `item` should be tested: not seen before (or the set is full).
    #[inline]
    fn insert(&mut self, item: u32) -> bool {
        if self.len >= Self::CAPACITY {
            return !self.slots.contains(&item);
        }
        let mut h = (item.wrapping_mul(0x9E37_79B1) >> 26) as usize;
        loop {
            match self.slots[h] {
                Self::EMPTY => {
                    self.slots[h] = item;
                    self.len += 1;
                    return true;
                }
                s if s == item => return false,
                _ => h = (h + 1) & 63,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(c: Vec3, h: f32) -> Aabb {
        Aabb::new(c - Vec3::splat(h), c + Vec3::splat(h))
    }

    #[test]
    fn subdivides_only_where_items_crowd() {
        // Eight small boxes packed in one corner of [0, 8]³ (marked by two big corner
        // boxes) and nothing elsewhere: the root splits, only the crowded octant splits
        // again, and the rest stay single leaves.
        let mut boxes = vec![cube(Vec3::ZERO, 0.01), cube(Vec3::splat(8.0), 0.01)];
        for i in 0..8 {
            let c = Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32) + 0.5;
            boxes.push(cube(c, 0.25));
        }
        let tree = Octree::build(&boxes);
        // Root split (8 children); octant 0 (10 − 1 = 9 items, in [0, 4]³) splits at 2;
        // its octant 0 (9 items in [0, 2]³) splits at 1, giving single-item leaves.
        assert_eq!(tree.node_count(), 1 + 8 + 8 + 8);
        assert_eq!(tree.nodes[0].count, INNER);
        assert_eq!(tree.nodes[7 + 1].count, 1); // the far corner box alone
    }

    #[test]
    fn a_closed_mesh_keeps_small_leaves_and_few_references() {
        // The 51,200-triangle torus of `whitted bench`. Six triangles meet at every
        // vertex, more than the leaf size, so "split above 4 items" cut the cells round
        // every vertex down to the depth limit; the one global reference budget ran out
        // part way through the depth-first build, and the rest of the tree stayed leaves
        // of up to 6,888 triangles (3,765 tests per ray).
        let (nu, nv) = (160u32, 160u32);
        let p = |i: u32, j: u32| {
            let u = (i % nu) as f32 / nu as f32 * std::f32::consts::TAU;
            let v = (j % nv) as f32 / nv as f32 * std::f32::consts::TAU;
            let r = 1.0 + 0.08 * (7.0 * u).sin() * (5.0 * v).cos();
            Vec3::new(
                (3.0 + r * v.cos()) * u.cos(),
                r * v.sin(),
                (3.0 + r * v.cos()) * u.sin(),
            )
        };
        let mut boxes = vec![];
        for i in 0..nu {
            for j in 0..nv {
                boxes.push(Aabb::from_points([p(i, j), p(i + 1, j), p(i + 1, j + 1)]));
                boxes.push(Aabb::from_points([p(i, j), p(i + 1, j + 1), p(i, j + 1)]));
            }
        }
        let tree = Octree::build(&boxes);
        let largest = tree
            .nodes
            .iter()
            .filter(|n| n.count != INNER)
            .map(|n| n.count)
            .max()
            .unwrap();
        let per_item = tree.items.len() as f64 / boxes.len() as f64;
        assert!(largest <= 32, "largest leaf {largest}");
        assert!(
            per_item < 0.75 * BUDGET_PER_ITEM as f64,
            "{per_item} refs/item"
        );
        // Every triangle is still in some leaf.
        let mut seen = vec![false; boxes.len()];
        tree.items.iter().for_each(|&i| seen[i as usize] = true);
        assert!(seen.iter().all(|&s| s));
    }

    #[test]
    fn every_leaf_holds_exactly_the_items_overlapping_its_cell() {
        let mut rng = crate::math::Rng::new(17);
        let mut f = |lo: f32, hi: f32| lo + (hi - lo) * rng.next_f32();
        let boxes: Vec<Aabb> = (0..3000)
            .map(|_| {
                let c = Vec3::new(f(-8.0, 8.0), f(-2.0, 2.0), f(-8.0, 8.0));
                let h = Vec3::new(f(0.0, 0.4), f(0.0, 0.4), f(0.0, 0.4));
                Aabb::new(c - h, c + h)
            })
            .collect();
        let tree = Octree::build(&boxes);
        let scene = boxes.iter().fold(Aabb::EMPTY, |a, &b| a.union(b));
        let pad = padding(&scene);
        let padded: Vec<Aabb> = boxes
            .iter()
            .map(|b| Aabb::new(b.min - pad, b.max + pad))
            .collect();
        // Walk the tree with each node's cell; a leaf's items, in order, must be every
        // item whose padded box overlaps its cell (overlapping a cell implies overlapping
        // all its ancestors, so no split may lose or add one).
        let mut leaves = 0;
        let mut todo = vec![(0usize, tree.root, tree.root.center(), 0usize)];
        while let Some((index, cell, center, depth)) = todo.pop() {
            let n = tree.nodes[index];
            if n.count == INNER {
                let half = tree.halves[depth + 1];
                for octant in 0..8 {
                    todo.push((
                        n.first as usize + octant,
                        child_cell(cell, center, octant),
                        child_center(center, half, octant),
                        depth + 1,
                    ));
                }
                continue;
            }
            leaves += 1;
            let want: Vec<u32> = (0..boxes.len() as u32)
                .filter(|&i| {
                    let b = &padded[i as usize];
                    b.min.cmple(cell.max).all() && b.max.cmpge(cell.min).all()
                })
                .collect();
            assert_eq!(
                &tree.items[n.first as usize..(n.first + n.count) as usize],
                &want[..]
            );
        }
        assert!(leaves > 100, "{leaves} leaves");
    }

    #[test]
    fn coincident_items_do_not_explode() {
        let boxes = vec![cube(Vec3::ONE, 0.5); 100];
        let tree = Octree::build(&boxes);
        assert_eq!(tree.node_count(), 1);
        assert_eq!(tree.items.len(), 100);
    }

    #[test]
    fn children_in_ray_order_with_their_intervals() {
        let boxes: Vec<Aabb> = (0..8)
            .map(|i| {
                let c = Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32);
                cube(c * 2.0 + 1.0, 0.5)
            })
            .collect();
        let tree = Octree::build(&boxes);
        assert_eq!(tree.node_count(), 9);
        // From (−1, 0.6, 0.6) along x: the root box is [0.5, 3.5]³ padded; the ray
        // enters octant 0 at t = 1.5 and crosses x = 2 at t = 3 into octant 1.
        let ray = Ray::new(Vec3::new(-1.0, 0.6, 0.6), Vec3::X);
        let inv = ray.dir.recip();
        let root = tree.root_entry(&ray, inv, f32::INFINITY).unwrap();
        let mut kids = [Entry::default(); 4];
        let n = tree.children(&root, &ray, inv, &mut kids);
        assert_eq!(n, 2);
        assert_eq!((kids[0].node, kids[1].node), (1, 2));
        assert!((kids[0].t0 - 1.5).abs() < 1e-3 && (kids[0].t1 - 3.0).abs() < 1e-5);
        assert!(kids[1].t0 == kids[0].t1 && (kids[1].t1 - 4.5).abs() < 1e-3);
        // A diagonal ray through the centre crosses all three planes at once: the
        // sorted crossings still give a connected run of octants from 0 to 7.
        let diag = Ray::new(Vec3::ZERO, Vec3::ONE.normalize());
        let inv = diag.dir.recip();
        let root = tree.root_entry(&diag, inv, f32::INFINITY).unwrap();
        let n = tree.children(&root, &diag, inv, &mut kids);
        assert_eq!(kids[0].node, 1);
        assert_eq!(kids[n - 1].node, 8);
    }

    #[test]
    fn closest_stops_in_the_leaf_of_the_hit_and_tests_once() {
        // Four boxes on the x axis, a long one straddling the mid-plane x = 4.
        let boxes = vec![
            cube(Vec3::new(1.0, 1.0, 1.0), 0.5),
            Aabb::new(Vec3::new(2.0, 0.5, 0.5), Vec3::new(6.0, 1.5, 1.5)),
            cube(Vec3::new(7.0, 1.0, 1.0), 0.5),
            cube(Vec3::new(7.0, 7.0, 7.0), 0.5),
            cube(Vec3::new(1.0, 7.0, 7.0), 0.5),
        ];
        let tree = Octree::build(&boxes);
        let ray = Ray::new(Vec3::new(-1.0, 1.0, 1.0), Vec3::X);
        // Root split at x = 4: the low-x leaf holds items 0 and 1 (t ∈ [1.5, 5]), the
        // high-x leaf items 1 and 2 (t ∈ [5, 8.5]).
        let run = |t_hit: f32| {
            let mut counts = [0; 5];
            let mut stats = TraversalStats::default();
            let t = tree
                .closest(&ray, f32::INFINITY, &mut stats, |i, t_max| {
                    counts[i as usize] += 1;
                    (i == 1 && t_hit < t_max).then_some(t_hit)
                })
                .t;
            (t, counts, stats.nodes)
        };
        // Item 1 hit at its near end x = 2 (t = 3), inside the first leaf: the walk
        // stops there and item 2 is never tested.
        assert_eq!(run(3.0), (3.0, [1, 1, 0, 0, 0], 2));
        // Hit at its far end x = 6 (t = 7), in the second leaf: the walk goes on, tests
        // item 2 there but not item 1 again, and stops.
        assert_eq!(run(7.0), (7.0, [1, 1, 1, 0, 0], 3));
        let mut stats = TraversalStats::default();
        assert!(tree.any(&ray, 100.0, &mut stats, |i, _| i == 2));
        assert!(!tree.any(&ray, 100.0, &mut stats, |i, _| i == 3));
        assert!(!Octree::build(&[]).any(&ray, 1.0, &mut stats, |_, _| true));
    }

    #[test]
    fn tested_set_is_exact_until_full() {
        let mut s = TestedSet::new();
        for i in 0..48u32 {
            assert!(s.insert(i * 64));
            assert!(!s.insert(i * 64));
        }
        // Full: old entries are still recognised, new ones always tested.
        assert!(!s.insert(0));
        assert!(s.insert(1_000_000));
        assert!(s.insert(1_000_000));
    }
}
