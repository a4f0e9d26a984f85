//! Building the wide BVH: the binary SAH tree of [`crate::accel::sah`], collapsed into
//! eight-wide nodes by the SAH (`collapse.rs`).

pub(super) use super::collapse::Collapsed;
use super::collapse::collapse;
use super::{MAX_LEAF, Node8};
use crate::accel::sah;
use crate::math::Aabb;

/// Builds over `bounds`; `in_block(i)` says whether item `i` will be stored in its leaf's
/// triangle block (a leaf of those is one kernel call, so it is filled up to eight).
/// Items with non-finite or empty bounds are left out.
pub(super) fn build(bounds: &[Aabb], in_block: impl Fn(usize) -> bool) -> Collapsed {
    let tree = sah::build(bounds, MAX_LEAF, in_block);
    let mut out = Collapsed {
        nodes: Vec::new(),
        leaves: Vec::new(),
        items: tree.items(),
    };
    match &tree.root {
        None => out.nodes.push(Node8::EMPTY),
        Some(root) => collapse(root, &mut out, &|first, count| tree.leaf_cost(first, count)),
    }
    out
}
