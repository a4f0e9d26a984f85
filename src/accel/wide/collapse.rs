//! Collapsing the binary SAH tree into eight-wide nodes, by the surface area heuristic
//! (Ylitie, Karras, Laine, "Efficient Incoherent Ray Traversal on GPUs Through Compressed
//! Wide BVHs", HPG 2017, §4.1).
//!
//! A wide node's children are a *cut* of the binary subtree below it: up to eight binary
//! nodes that together cover it. Which cut is a choice. Opening the largest child first
//! (Wald et al. 2008; what this file replaced) fills the upper nodes and leaves the
//! bottom ones nearly empty: on bunny_sub2 it made 2,878 nodes, 1,321 of them with only
//! two children, both leaves, each a whole node visit for two leaf tests. Here a dynamic
//! programme over the binary tree picks, for every wide node, the cut of least SAH cost:
//!
//! - `forest(n, i)`: the least cost of covering binary node `n`'s subtree with at most
//!   `i` slots: `n` itself in one slot, or `forest(left, k) + forest(right, i − k)`;
//! - `slot(n)`: the cost of `n` in one slot: a leaf's test cost (`leaf_cost`), or for an
//!   inner node one wide node test plus its best cut of eight,
//!   `area(n)·TRAVERSAL_COST + min_k forest(left, k) + forest(right, 8 − k)`.
//!
//! Costs are in node-test units weighted by half surface area (the chance that a ray
//! through the root reaches the node). Leaves are the binary tree's leaves, unchanged:
//! only the nodes above them change, so the leaves' costs are the same in every cut and
//! the choice of cuts minimises the nodes' area alone; the leaves' costs decide the
//! order of a node's children (cheapest subtree first).

use super::{EMPTY_SLOT, LEAF_BIT, Node8, WIDTH};
use crate::accel::sah::{BNode, TRAVERSAL_COST};

/// The collapsed tree: nodes (the root is node 0), leaves as ranges of `items`, and the
/// items (the input indices in leaf order). Items with non-finite bounds are left out.
pub(super) struct Collapsed {
    pub nodes: Vec<Node8>,
    pub leaves: Vec<(u32, u32)>,
    pub items: Vec<u32>,
}

/// The programme's answer for one binary node: `forest[i]` for `i` slots (index 0
/// unused) and how it was reached: `cut[i] = 0` for the node in one slot, else the slots
/// given to the left child.
struct Plan {
    forest: [f32; WIDTH + 1],
    cut: [u8; WIDTH + 1],
    /// For an inner node, the left child's slots in its own wide node's best cut.
    open: u8,
    /// Plans of the two children (indices in the plan table), for inner nodes.
    kids: [u32; 2],
}

/// Collapses `root` into `out.nodes` (node 0 is the root); `leaf_cost(first, count)` is
/// the SAH cost of testing a leaf's items, in node-test units. Pushes the leaves to
/// `out.leaves` as it emits them: depth first, each node's children cheapest first.
pub(super) fn collapse(root: &BNode, out: &mut Collapsed, leaf_cost: &impl Fn(u32, u32) -> f32) {
    let mut plans = Vec::new();
    let top = plan(root, &mut plans, leaf_cost);
    out.nodes.push(Node8::EMPTY);
    match root {
        BNode::Leaf { .. } => {
            let r = emit_slot(root, top, &plans, out);
            out.nodes[0].set(0, root.bounds(), r);
        }
        BNode::Inner { .. } => emit_node(root, top, 0, &plans, out),
    }
}

/// Computes the plans of `node`'s subtree (children first) and returns `node`'s index.
fn plan(node: &BNode, plans: &mut Vec<Plan>, leaf_cost: &impl Fn(u32, u32) -> f32) -> u32 {
    let p = match node {
        BNode::Leaf {
            bounds,
            first,
            count,
        } => {
            let c = bounds.half_area() * leaf_cost(*first, *count);
            Plan {
                forest: [c; WIDTH + 1],
                cut: [0; WIDTH + 1],
                open: 0,
                kids: [u32::MAX; 2],
            }
        }
        BNode::Inner { bounds, children } => {
            let l = plan(&children[0], plans, leaf_cost);
            let r = plan(&children[1], plans, leaf_cost);
            let (lf, rf) = (&plans[l as usize].forest, &plans[r as usize].forest);
            // The best split of `i` slots between the two children, for `i` in 2..=8.
            let split = |i: usize| {
                (1..i)
                    .map(|k| (lf[k] + rf[i - k], k as u8))
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .expect("i >= 2")
            };
            let (open_cost, open) = split(WIDTH);
            let one = bounds.half_area() * TRAVERSAL_COST + open_cost;
            let mut forest = [one; WIDTH + 1];
            let mut cut = [0u8; WIDTH + 1];
            for i in 2..=WIDTH {
                let (c, k) = split(i);
                // Never worse than with fewer slots: `forest` only falls as `i` grows.
                let (best, best_cut) = if forest[i - 1] <= c {
                    (forest[i - 1], cut[i - 1])
                } else {
                    (c, k)
                };
                forest[i] = best;
                cut[i] = best_cut;
            }
            Plan {
                forest,
                cut,
                open,
                kids: [l, r],
            }
        }
    };
    plans.push(p);
    plans.len() as u32 - 1
}

/// The binary nodes that plan `p` (of `node`) puts in at most `slots` slots, left to right.
fn cut_of<'a>(
    node: &'a BNode,
    p: u32,
    slots: usize,
    plans: &[Plan],
    out: &mut Vec<(&'a BNode, u32)>,
) {
    let plan = &plans[p as usize];
    let k = plan.cut[slots] as usize;
    match node {
        BNode::Inner { children, .. } if k > 0 => {
            cut_of(&children[0], plan.kids[0], k, plans, out);
            cut_of(&children[1], plan.kids[1], slots - k, plans, out);
        }
        _ => out.push((node, p)),
    }
}

/// Fills wide node `index` from inner binary node `node` (plan `p`) by its best cut, the
/// children in order of their cost.
fn emit_node(node: &BNode, p: u32, index: usize, plans: &[Plan], out: &mut Collapsed) {
    let BNode::Inner { children, .. } = node else {
        unreachable!("emit_node takes an inner node")
    };
    let plan = &plans[p as usize];
    let k = plan.open as usize;
    let mut slots = Vec::with_capacity(WIDTH);
    cut_of(&children[0], plan.kids[0], k, plans, &mut slots);
    cut_of(&children[1], plan.kids[1], WIDTH - k, plans, &mut slots);
    debug_assert!((2..=WIDTH).contains(&slots.len()));
    // Cheapest subtree first: any-hit walks enter the hit children in slot order (closest
    // hits sort by distance), and a cheap child that might block the ray is worth trying
    // before a dear one. bunny_sub2 shadow rays, any hit: 6.66 nodes and 2.36 blocks a ray,
    // against 8.73 and 3.49 in the binary tree's order and 7.04 and 2.55 smallest box first.
    slots.sort_by(|a, b| plans[a.1 as usize].forest[1].total_cmp(&plans[b.1 as usize].forest[1]));
    for (slot, (child, cp)) in slots.into_iter().enumerate() {
        let r = emit_slot(child, cp, plans, out);
        out.nodes[index].set(slot, child.bounds(), r);
    }
    debug_assert!(out.nodes[index].child.iter().any(|&c| c != EMPTY_SLOT));
}

/// The child reference for binary node `node` in one slot: a leaf as is, an inner node
/// as a new wide node.
fn emit_slot(node: &BNode, p: u32, plans: &[Plan], out: &mut Collapsed) -> u32 {
    match node {
        BNode::Leaf { first, count, .. } => {
            out.leaves.push((*first, *count));
            LEAF_BIT | (out.leaves.len() as u32 - 1)
        }
        BNode::Inner { .. } => {
            let index = out.nodes.len();
            out.nodes.push(Node8::EMPTY);
            emit_node(node, p, index, plans, out);
            index as u32
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Aabb, Vec3};
    use std::collections::HashMap;

    /// A binary tree over `boxes` (leaf `i` covers item `i`), split at the middle index.
    fn tree(boxes: &[Aabb], first: usize) -> BNode {
        if boxes.len() == 1 {
            return BNode::Leaf {
                bounds: boxes[0],
                first: first as u32,
                count: 1,
            };
        }
        let mid = boxes.len() / 2;
        let bounds = boxes.iter().fold(Aabb::EMPTY, |a, b| a.union(*b));
        BNode::Inner {
            bounds,
            children: Box::new([tree(&boxes[..mid], first), tree(&boxes[mid..], first + mid)]),
        }
    }

    /// Every cut of `n`'s subtree into exactly `k` nodes, left to right.
    fn cuts(n: &BNode, k: usize) -> Vec<Vec<&BNode>> {
        match n {
            _ if k == 1 => vec![vec![n]],
            BNode::Leaf { .. } => vec![],
            BNode::Inner { children, .. } => {
                let mut all = Vec::new();
                for a in 1..k {
                    for l in cuts(&children[0], a) {
                        for r in cuts(&children[1], k - a) {
                            all.push([l.clone(), r].concat());
                        }
                    }
                }
                all
            }
        }
    }

    /// The least SAH cost of `n` in one slot, by trying every cut (leaves cost 1 a unit
    /// of area): the reference for the dynamic programme.
    fn brute(n: &BNode, memo: &mut HashMap<*const BNode, f32>) -> f32 {
        if let Some(&c) = memo.get(&(n as *const BNode)) {
            return c;
        }
        let c = match n {
            BNode::Leaf { bounds, .. } => bounds.half_area(),
            BNode::Inner { bounds, children } => {
                let mut best = f32::INFINITY;
                for total in 2..=WIDTH {
                    for a in 1..total {
                        for l in cuts(&children[0], a) {
                            for r in cuts(&children[1], total - a) {
                                let c: f32 = l.iter().chain(&r).map(|s| brute(s, memo)).sum();
                                best = best.min(c);
                            }
                        }
                    }
                }
                bounds.half_area() * TRAVERSAL_COST + best
            }
        };
        memo.insert(n as *const BNode, c);
        c
    }

    /// The SAH cost of the collapsed tree's node `i`, from the boxes it stores.
    fn cost_of(c: &Collapsed, i: usize) -> f32 {
        let n = &c.nodes[i];
        let mut own = Aabb::EMPTY;
        let mut below = 0.0;
        for s in 0..WIDTH {
            if n.child[s] == EMPTY_SLOT {
                continue;
            }
            let b = Aabb {
                min: Vec3::new(n.bounds[0][s], n.bounds[2][s], n.bounds[4][s]),
                max: Vec3::new(n.bounds[1][s], n.bounds[3][s], n.bounds[5][s]),
            };
            own = own.union(b);
            below += if n.child[s] & LEAF_BIT != 0 {
                b.half_area()
            } else {
                cost_of(c, n.child[s] as usize)
            };
        }
        own.half_area() * TRAVERSAL_COST + below
    }

    fn collapsed(root: &BNode) -> Collapsed {
        let mut out = Collapsed {
            nodes: Vec::new(),
            leaves: Vec::new(),
            items: Vec::new(),
        };
        collapse(root, &mut out, &|_, _| 1.0);
        out
    }

    /// Unit cubes on a line, two apart, and boxes of varied sizes: the collapsed tree's
    /// cost is the least over all cuts, every leaf appears once, and no node is a lone
    /// child's wrapper.
    #[test]
    fn the_collapse_is_the_cheapest_cut() {
        let line: Vec<Aabb> = (0..16)
            .map(|i| {
                let x = 2.0 * i as f32;
                Aabb::new(Vec3::new(x, 0.0, 0.0), Vec3::new(x + 1.0, 1.0, 1.0))
            })
            .collect();
        let varied: Vec<Aabb> = (0..23)
            .map(|i| {
                let f = i as f32;
                let s = 0.2 + ((i * 7) % 5) as f32;
                let o = Vec3::new(3.0 * f, (i % 4) as f32 * 2.0, ((i * 3) % 7) as f32);
                Aabb::new(o, o + Vec3::new(s, 1.0 + (i % 3) as f32, 0.5 * s))
            })
            .collect();
        for boxes in [&line, &varied] {
            let root = tree(boxes, 0);
            let best = brute(&root, &mut HashMap::new());
            let c = collapsed(&root);
            let got = cost_of(&c, 0);
            // The stored boxes are padded by about 1e-5 relative.
            assert!((got - best).abs() <= 2e-3 * best, "{got} against {best}");
            let mut leaves: Vec<u32> = c.leaves.iter().map(|&(f, _)| f).collect();
            leaves.sort_unstable();
            assert_eq!(leaves, (0..boxes.len() as u32).collect::<Vec<_>>());
            for n in &c.nodes {
                assert!(n.child.iter().filter(|&&r| r != EMPTY_SLOT).count() >= 2);
            }
        }
        // The line by hand (a leaf costs 3, a pair node's box 7, four's 15, eight's 31,
        // the root's 63): one half as a node over its eight leaves (31 + 8·3), a quarter
        // as its four leaves (4·3), and a pair node (7 + 2·3) and two leaves: 63 + 55 +
        // 12 + 19 = 149, in three nodes. Opening the largest child first gives the root
        // over eight pair nodes: 63 + 8·(7 + 2·3) = 167, in nine.
        let c = collapsed(&tree(&line, 0));
        assert!((cost_of(&c, 0) - 149.0).abs() < 0.5, "{}", cost_of(&c, 0));
        assert_eq!(c.nodes.len(), 3);
    }
}
