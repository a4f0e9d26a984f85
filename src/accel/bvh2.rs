//! `bvh2`: a binary bounding volume hierarchy, the binary tree of the SAH builder
//! (`sah.rs`, shared with the wide `bvh`) stored as a flat array in depth-first order
//! and walked near child first with scalar slab tests (`binary.rs`, shared with
//! `sphere-tree`). The simple reference the wide `bvh` (`wide/`) is compared with,
//! besides `none`.
//!
//! | parameter | value | meaning |
//! |---|---|---|
//! | leaf size | ≤ 4 items | the SAH decides below that (items count one test each) |
//! | node | 32 bytes | padded box, then two children or a range of items |

use super::AccelKind;
use super::binary::{Node, Tree, Volume, tree_accelerator};
use super::sah::{self, BNode};
use crate::math::{Aabb, Ray, Vec3};

const MAX_LEAF: usize = 4;

/// A node's box, as two corners (so that a node is 32 bytes).
#[derive(Clone, Copy, Debug)]
#[repr(C)]
struct Slab {
    min: [f32; 3],
    max: [f32; 3],
}

const _: () = assert!(std::mem::size_of::<Node<Slab>>() == 32);

/// A ray and its reciprocal direction, for the slab tests of one query.
struct SlabRay {
    ray: Ray,
    inv: Vec3,
}

impl Volume for Slab {
    type Query = SlabRay;
    const COUNT_POPPED: bool = false;

    #[inline]
    fn query(ray: &Ray) -> SlabRay {
        SlabRay {
            ray: *ray,
            inv: ray.dir.recip(),
        }
    }

    #[inline]
    fn enter(&self, q: &SlabRay, t_max: f32) -> Option<f32> {
        let b = Aabb {
            min: Vec3::from_array(self.min),
            max: Vec3::from_array(self.max),
        };
        b.hit_interval(&q.ray, q.inv, 0.0, t_max).map(|(t0, _)| t0)
    }
}

#[derive(Clone, Debug)]
pub struct Bvh2 {
    tree: Tree<Slab>,
}

impl Bvh2 {
    pub fn build(bounds: &[Aabb]) -> Self {
        let built = sah::build(bounds, MAX_LEAF, |_| false);
        let mut nodes = Vec::new();
        if let Some(root) = &built.root {
            nodes.reserve(2 * bounds.len());
            nodes.push(node(root.bounds(), 0, 0));
            flatten(root, 0, &mut nodes);
        }
        Self {
            tree: Tree {
                nodes,
                items: built.items(),
            },
        }
    }

    pub fn node_count(&self) -> usize {
        self.tree.nodes.len()
    }
}

tree_accelerator!(Bvh2, AccelKind::Bvh2);

/// A node over box `b` (padded, so that rounding in the slab test cannot lose a surface
/// lying on a face).
fn node(b: Aabb, first: u32, count: u32) -> Node<Slab> {
    let b = b.padded();
    Node {
        volume: Slab {
            min: b.min.to_array(),
            max: b.max.to_array(),
        },
        first,
        count,
    }
}

/// Fills node `index` from `b`, its children (adjacent) after every node already there.
fn flatten(b: &BNode, index: usize, nodes: &mut Vec<Node<Slab>>) {
    match b {
        BNode::Leaf {
            bounds,
            first,
            count,
        } => nodes[index] = node(*bounds, *first, *count),
        BNode::Inner { bounds, children } => {
            let first = nodes.len();
            nodes[index] = node(*bounds, first as u32, 0);
            nodes.extend([nodes[index]; 2]);
            flatten(&children[0], first, nodes);
            flatten(&children[1], first + 1, nodes);
        }
    }
}
