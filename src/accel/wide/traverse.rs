//! The wide BVH's traversal loops, generic over the lanes and over what a leaf does.
//! Everything here is `#[inline(always)]` so that it is compiled into the AVX2 (or
//! portable) entry point that calls it.

use super::lanes::Lanes;
use super::{LEAF_BIT, Node8, STACK, safe_recip};
use crate::math::Vec3;
use std::mem::MaybeUninit;

/// `1 + 2·γ(3)` (Pharr, Jakob, Humphreys, *PBRT* 3rd ed., §3.9.2): scaling the slab test's
/// exit distance by this makes it conservative under float rounding.
pub(super) const ROBUST: f32 =
    1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// A ray prepared for node tests: origin and reciprocal direction in all lanes, and for
/// each axis which box row is the near plane (by the direction's sign), so the test needs
/// no min/max per slab.
pub(super) struct RayLanes<L: Lanes> {
    pub o: [L::F; 3],
    pub d: [L::F; 3],
    inv: [L::F; 3],
    near: [usize; 3],
    pub t_min: f32,
}

/// A node test: which of a node's eight children to enter, and lower bounds of their
/// entry distances (for the nearest-first order and for culling behind a hit).
pub(super) trait NodeTest<L: Lanes> {
    fn hit(&self, l: L, n: &Node8, t_max: f32) -> (u32, [f32; 8]);
}

impl<L: Lanes> RayLanes<L> {
    #[inline(always)]
    pub fn new(l: L, origin: Vec3, dir: Vec3, t_min: f32) -> Self {
        let inv = safe_recip(dir);
        Self {
            o: [l.splat(origin.x), l.splat(origin.y), l.splat(origin.z)],
            d: [l.splat(dir.x), l.splat(dir.y), l.splat(dir.z)],
            inv: [l.splat(inv.x), l.splat(inv.y), l.splat(inv.z)],
            near: [
                (inv.x < 0.0) as usize,
                (inv.y < 0.0) as usize,
                (inv.z < 0.0) as usize,
            ],
            t_min,
        }
    }
}

impl<L: Lanes> NodeTest<L> for RayLanes<L> {
    /// Slab test of the eight children: the mask of those entered within
    /// `[t_min, t_max]`, and their entry distances.
    #[inline(always)]
    fn hit(&self, l: L, n: &Node8, t_max: f32) -> (u32, [f32; 8]) {
        let slab = |axis: usize, row: usize| {
            l.mul(
                l.sub(l.load(&n.bounds[2 * axis + row]), self.o[axis]),
                self.inv[axis],
            )
        };
        let [nx, ny, nz] = self.near;
        let t0 = l.max(
            l.max(slab(0, nx), slab(1, ny)),
            l.max(slab(2, nz), l.splat(self.t_min)),
        );
        let t1 = l.min(
            l.mul(
                l.min(l.min(slab(0, 1 - nx), slab(1, 1 - ny)), slab(2, 1 - nz)),
                l.splat(ROBUST),
            ),
            l.splat(t_max),
        );
        (l.le(t0, t1), l.store(t0))
    }
}

/// An uninitialised stack: only entries below the stack pointer, which were written, are
/// read (see the `SAFETY` notes at each read).
type Stack = [MaybeUninit<(u32, f32)>; STACK];

/// Closest hit: `leaf(index, &mut t_max)` tests one leaf's items and narrows `t_max`.
#[inline(always)]
pub(super) fn closest_core<L: Lanes, T: NodeTest<L>, F: FnMut(u32, &mut f32)>(
    l: L,
    nodes: &[Node8],
    ray: &T,
    t_max: &mut f32,
    visited: &mut u64,
    mut leaf: F,
) {
    let mut stack: Stack = [MaybeUninit::uninit(); STACK];
    let mut sp = 0usize;
    let mut cur = 0u32;
    loop {
        if cur & LEAF_BIT == 0 {
            let n = &nodes[cur as usize];
            *visited += 1;
            let (mut mask, tn) = ray.hit(l, n, *t_max);
            if mask != 0 {
                let first = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if mask == 0 {
                    cur = n.child[first];
                    continue;
                }
                // Two or more: sort by entry distance (insertion sort, at most eight),
                // push all but the nearest far-to-near, go on with the nearest.
                let mut hits = [(0u32, 0f32); 8];
                hits[0] = (n.child[first], tn[first]);
                let mut k = 1;
                while mask != 0 {
                    let i = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    let e = (n.child[i], tn[i]);
                    let mut j = k;
                    while j > 0 && hits[j - 1].1 < e.1 {
                        hits[j] = hits[j - 1];
                        j -= 1;
                    }
                    hits[j] = e;
                    k += 1;
                }
                for &h in &hits[..k - 1] {
                    stack[sp] = MaybeUninit::new(h);
                    sp += 1;
                }
                cur = hits[k - 1].0;
                continue;
            }
        } else {
            leaf(cur & !LEAF_BIT, t_max);
        }
        // Pop the nearest waiting child that the closest hit so far does not hide.
        loop {
            if sp == 0 {
                return;
            }
            sp -= 1;
            // SAFETY: entries `0..sp` (before the decrement) were all written by the
            // pushes above; `sp` only counts written entries.
            let (r, t) = unsafe { stack[sp].assume_init() };
            if t <= *t_max {
                cur = r;
                break;
            }
        }
    }
}

/// Any hit: `leaf(index)` is true when one of the leaf's items blocks the ray.
#[inline(always)]
pub(super) fn any_core<L: Lanes, T: NodeTest<L>, F: FnMut(u32) -> bool>(
    l: L,
    nodes: &[Node8],
    ray: &T,
    t_max: f32,
    visited: &mut u64,
    mut leaf: F,
) -> bool {
    let mut stack: [MaybeUninit<u32>; STACK] = [MaybeUninit::uninit(); STACK];
    let mut sp = 0usize;
    let mut cur = 0u32;
    loop {
        if cur & LEAF_BIT == 0 {
            let n = &nodes[cur as usize];
            *visited += 1;
            let (mut mask, _) = ray.hit(l, n, t_max);
            if mask != 0 {
                cur = n.child[mask.trailing_zeros() as usize];
                mask &= mask - 1;
                while mask != 0 {
                    stack[sp] = MaybeUninit::new(n.child[mask.trailing_zeros() as usize]);
                    sp += 1;
                    mask &= mask - 1;
                }
                continue;
            }
        } else if leaf(cur & !LEAF_BIT) {
            return true;
        }
        if sp == 0 {
            return false;
        }
        sp -= 1;
        // SAFETY: entries below the old `sp` were all written by the pushes above.
        cur = unsafe { stack[sp].assume_init() };
    }
}
