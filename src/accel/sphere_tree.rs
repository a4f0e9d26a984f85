//! `sphere-tree`: Stage 3, the lecture's hierarchy of bounding spheres — a sphere around a
//! group of items is tested before any sphere inside it (Rubin & Whitted, "A
//! 3-dimensional representation for fast rendering of complex scenes", 1980; Weghorst,
//! Hooper & Greenberg, "Improved Computational Methods for Ray Tracing", 1984).
//!
//! | parameter | value | meaning |
//! |---|---|---|
//! | split | median of the box centres along their widest axis | top-down, balanced: depth ⌈log₂(N / leaf)⌉ |
//! | leaf size | ≤ 2 items | items tested in a leaf after its sphere |
//! | node sphere | centre of the node's box, radius to the farthest corner of its items' boxes | never larger than the box's own sphere |
//! | order | nearer child (by sphere entry) first | closest-hit prunes children beyond the best hit |
//! | walk | `binary.rs`, shared with `bvh2` | a stack of 73 entries, enough for any median-split tree |

use super::AccelKind;
use super::binary::{Node, Tree, Volume, tree_accelerator};
use super::spheres::{BoundingSphere, SphereRay};
use crate::math::{Aabb, Ray, Vec3};

const _: () = assert!(std::mem::size_of::<Node<BoundingSphere>>() == 24);

const MAX_LEAF: usize = 2;

impl Volume for BoundingSphere {
    type Query = SphereRay;
    const COUNT_POPPED: bool = true;

    #[inline]
    fn query(ray: &Ray) -> SphereRay {
        SphereRay::new(ray)
    }

    #[inline]
    fn enter(&self, q: &SphereRay, t_max: f32) -> Option<f32> {
        self.hit(q, t_max)
    }
}

#[derive(Clone, Debug)]
pub struct SphereTree {
    tree: Tree<BoundingSphere>,
}

impl SphereTree {
    pub fn build(bounds: &[Aabb]) -> Self {
        let mut items: Vec<u32> = (0..bounds.len() as u32).collect();
        let mut nodes = Vec::with_capacity(bounds.len().max(1) * 2);
        if !bounds.is_empty() {
            let centroids: Vec<Vec3> = bounds.iter().map(|b| b.center()).collect();
            nodes.push(Node {
                volume: BoundingSphere {
                    center: Vec3::ZERO,
                    radius: 0.0,
                },
                first: 0,
                count: 0,
            });
            split(bounds, &centroids, &mut nodes, 0, &mut items, 0);
        }
        Self {
            tree: Tree { nodes, items },
        }
    }
}

tree_accelerator!(SphereTree, AccelKind::SphereTree);

/// Fills node `index` for `items` (the part of the global item array that starts at
/// `offset`), recursing into two children split at the median.
fn split(
    bounds: &[Aabb],
    centroids: &[Vec3],
    nodes: &mut Vec<Node<BoundingSphere>>,
    index: usize,
    items: &mut [u32],
    offset: usize,
) {
    let boxes = items.iter().map(|&i| bounds[i as usize]);
    let node_box = boxes.clone().fold(Aabb::EMPTY, Aabb::union);
    let sphere = BoundingSphere::enclosing(node_box.center(), boxes);
    if items.len() <= MAX_LEAF {
        nodes[index] = Node {
            volume: sphere,
            first: offset as u32,
            count: items.len() as u32,
        };
        return;
    }
    let centroid_box = items
        .iter()
        .fold(Aabb::EMPTY, |b, &i| b.union_point(centroids[i as usize]));
    let axis = centroid_box.extent().max_position();
    let mid = items.len() / 2;
    // Coincident centres still split by position in the list, which bounds the depth.
    items.select_nth_unstable_by(mid, |&a, &b| {
        centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
    });
    let first = nodes.len();
    nodes.push(nodes[index]);
    nodes.push(nodes[index]);
    nodes[index] = Node {
        volume: sphere,
        first: first as u32,
        count: 0,
    };
    let (left, right) = items.split_at_mut(mid);
    split(bounds, centroids, nodes, first, left, offset);
    split(bounds, centroids, nodes, first + 1, right, offset + mid);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::{Accelerator, TraversalStats};

    /// Unit boxes centred at x = 0, 10, 20, …: a row the median split halves.
    fn row(n: usize) -> Vec<Aabb> {
        (0..n)
            .map(|i| {
                let c = Vec3::new(10.0 * i as f32, 0.0, 0.0);
                Aabb::new(c - Vec3::ONE, c + Vec3::ONE)
            })
            .collect()
    }

    #[test]
    fn median_build_is_balanced_and_spheres_hold_their_items() {
        let tree = SphereTree::build(&row(8));
        // 8 items, leaves of 2: 4 leaves, 3 inner nodes.
        assert_eq!(tree.tree.nodes.len(), 7);
        let root = tree.tree.nodes[0].volume;
        // Centre x = 35, farthest corner (−1, ±1, ±1): sqrt(36² + 1 + 1).
        assert!((root.center.x - 35.0).abs() < 1e-5);
        assert!((root.radius - (36.0f32 * 36.0 + 2.0).sqrt()).abs() < 1e-3);
        // Every sphere holds every corner of every item box below it (that is what makes
        // skipping a missed subtree safe; children's spheres need not nest).
        fn items_below(tree: &SphereTree, node: usize, out: &mut Vec<u32>) {
            let n = tree.tree.nodes[node];
            if n.count > 0 {
                out.extend(&tree.tree.items[n.first as usize..(n.first + n.count) as usize]);
            } else {
                items_below(tree, n.first as usize, out);
                items_below(tree, n.first as usize + 1, out);
            }
        }
        let boxes = row(8);
        for (k, n) in tree.tree.nodes.iter().enumerate() {
            let mut below = vec![];
            items_below(&tree, k, &mut below);
            for &i in &below {
                let b = boxes[i as usize];
                for corner in [b.min, b.max, Vec3::new(b.min.x, b.max.y, b.min.z)] {
                    assert!((corner - n.volume.center).length() <= n.volume.radius);
                }
            }
        }
        let mut leaf_items: Vec<u32> = tree
            .tree
            .nodes
            .iter()
            .filter(|n| n.count > 0)
            .flat_map(|n| tree.tree.items[n.first as usize..(n.first + n.count) as usize].to_vec())
            .collect();
        leaf_items.sort();
        assert_eq!(leaf_items, (0..8).collect::<Vec<_>>());
    }

    #[test]
    fn closest_visits_near_side_first_and_prunes_the_rest() {
        let tree = SphereTree::build(&row(8));
        // Along +x from x = −5: item 0 (box from −1) is hit at t = 4.
        let ray = Ray::new(Vec3::new(-5.0, 0.0, 0.0), Vec3::X);
        let mut stats = TraversalStats::default();
        let mut tested = vec![];
        let t = tree
            .closest(&ray, f32::INFINITY, &mut stats, |i, t_max| {
                tested.push(i);
                let t = 4.0 + 10.0 * i as f32;
                (t < t_max).then_some(t)
            })
            .t;
        assert_eq!(t, 4.0);
        // The first leaf holds items 0 and 1; every other subtree starts beyond t = 4.
        tested.sort();
        assert_eq!(tested, vec![0, 1]);
        // Root, its two children, the left's two children, then two popped spheres
        // re-tested and rejected.
        assert_eq!(stats.nodes, 1 + 2 + 2 + 2);
        // A ray beside the row tests nothing.
        let miss = Ray::new(Vec3::new(-5.0, 20.0, 0.0), Vec3::X);
        let mut stats = TraversalStats::default();
        let t = tree
            .closest(&miss, f32::INFINITY, &mut stats, |_, _| Some(0.0))
            .t;
        assert_eq!((t, stats.primitive_tests), (f32::INFINITY, 0));
        // Any-hit finds item 5 only if the segment reaches it.
        let mut stats = TraversalStats::default();
        let item_5 = |i: u32, t_max: f32| i == 5 && 54.0 < t_max;
        assert!(tree.any(&ray, 100.0, &mut stats, item_5));
        assert!(!tree.any(&ray, 50.0, &mut stats, item_5));
        assert!(!SphereTree::build(&[]).any(&ray, 1.0, &mut stats, |_, _| true));
    }
}
