//! The wide BVH's traversal loops, generic over the instruction set ([`Isa`]: its eight
//! lanes) and over what a leaf does. Everything here is `#[inline(always)]` so that it is
//! compiled into the entry point ([`crate::simd::Cpu::run`]) that calls it.

use super::{LEAF_BIT, Node8, STACK, WIDTH, safe_recip};
use crate::math::Vec3;
use crate::simd::{Isa, Lanes, Mask, prefetch, splat3};
use std::mem::MaybeUninit;

/// `1 + 2·γ(3)` (Pharr, Jakob, Humphreys, *PBRT* 3rd ed., §3.9.2): scaling the slab test's
/// exit distance by this makes it conservative under float rounding.
pub(super) const ROBUST: f32 =
    1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// A ray prepared for node tests: origin and reciprocal direction in all lanes, and for
/// each axis which box row is the near plane (by the direction's sign), so the test needs
/// no min/max per slab.
#[derive(Clone, Copy)]
pub(super) struct RayLanes<L: Isa> {
    pub o: [L::F8; 3],
    pub d: [L::F8; 3],
    inv: [L::F8; 3],
    /// `inv · ROBUST`, for the far planes (see `hit`).
    inv_far: [L::F8; 3],
    near: [usize; 3],
    pub t_min: f32,
}

/// A node test: which of a node's eight children to enter, and lower bounds of their
/// entry distances (for the nearest-first order and for culling behind a hit).
pub(super) trait NodeTest<L: Isa> {
    fn hit(&self, l: L, n: &Node8, t_max: f32) -> (u32, [f32; 8]);
}

impl<L: Isa> RayLanes<L> {
    #[inline(always)]
    pub fn new(_: L, origin: Vec3, dir: Vec3, t_min: f32) -> Self {
        let inv = safe_recip(dir);
        Self {
            o: splat3(origin),
            d: splat3(dir),
            inv: splat3(inv),
            inv_far: splat3(inv * ROBUST),
            near: [
                (inv.x < 0.0) as usize,
                (inv.y < 0.0) as usize,
                (inv.z < 0.0) as usize,
            ],
            t_min,
        }
    }

    /// The distance to the children's planes of row `row` on `axis`. (A method, not a
    /// closure: LLVM may leave a closure out of line, compiled without AVX2, with a call
    /// for every intrinsic.)
    #[inline(always)]
    fn slab(&self, n: &Node8, axis: usize, row: usize, inv: &[L::F8; 3]) -> L::F8 {
        (L::F8::from_array(n.bounds[2 * axis + row]) - self.o[axis]) * inv[axis]
    }
}

impl<L: Isa> NodeTest<L> for RayLanes<L> {
    /// Slab test of the eight children: the mask of those entered within
    /// `[t_min, t_max]`, and their entry distances.
    #[inline(always)]
    fn hit(&self, _: L, n: &Node8, t_max: f32) -> (u32, [f32; 8]) {
        self.hit_rows(n, t_max, self.near)
    }
}

/// A ray whose near rows are read masked to one bit, so that the compiler sees them in
/// range and checks nothing: for streams, which read them from memory at every step.
pub(super) struct MaskedRows<'r, L: Isa>(pub &'r RayLanes<L>);

impl<L: Isa> NodeTest<L> for MaskedRows<'_, L> {
    #[inline(always)]
    fn hit(&self, _: L, n: &Node8, t_max: f32) -> (u32, [f32; 8]) {
        let [x, y, z] = self.0.near;
        debug_assert!(x < 2 && y < 2 && z < 2);
        self.0.hit_rows(n, t_max, [x & 1, y & 1, z & 1])
    }
}

impl<L: Isa> RayLanes<L> {
    /// The slab test with the near row of each axis given (`near`, 0 or 1 each).
    #[inline(always)]
    fn hit_rows(&self, n: &Node8, t_max: f32, near: [usize; 3]) -> (u32, [f32; 8]) {
        let [nx, ny, nz] = near;
        let (inv, far) = (&self.inv, &self.inv_far);
        let t0 = (self.slab(n, 0, nx, inv).max(self.slab(n, 1, ny, inv)))
            .max(self.slab(n, 2, nz, inv).max(L::F8::splat(self.t_min)));
        // The exits are scaled by ROBUST through the reciprocal (`inv_far`), not after
        // the minimum: one multiplication fewer on the way to the mask, which the next
        // step waits for. With the reciprocal's rounding that is four roundings against
        // ROBUST's `1 + 6ε`, still an upper bound: `(1 − ε)^4 · (1 + 6ε) > 1`.
        let t1 = (self
            .slab(n, 0, 1 - nx, far)
            .min(self.slab(n, 1, 1 - ny, far)))
        .min(self.slab(n, 2, 1 - nz, far))
        .min(L::F8::splat(t_max));
        (t0.le(t1).bits(), t0.to_array())
    }
}

/// A closest-hit walk's stack: waiting children and their entry distances. It starts
/// uninitialised ([`new_stack`]); only entries below the stack pointer, which were written,
/// are read (see the `SAFETY` notes at each read). The walks borrow their stacks: a stack
/// inside the walk was zeroed (4 KB) at every ray, since LLVM merges the walk's zeroed
/// fields and the undefined stack into one `memset`.
pub(super) type Stack = [MaybeUninit<(u32, f32)>; STACK];
/// An any-hit walk's stack, as [`Stack`].
pub(super) type AnyStack = [MaybeUninit<u32>; STACK];

/// A stack with nothing written.
#[inline(always)]
pub(super) fn new_stack<T: Copy>() -> [MaybeUninit<T>; STACK] {
    [MaybeUninit::uninit(); STACK]
}

/// One ray's traversal as a state that can be resumed: `step` does one node visit or one
/// leaf and says whether there is more to do. The single-ray queries run one walk to its
/// end; the batch queries of `triangles.rs` step several walks in turn, so that the cache
/// misses of different rays overlap (one ray's next node is always a load that waits on
/// the node before it). `E` is what the stack holds: a child and its entry distance for
/// closest hits ([`ClosestWalk`]), a child for any hit ([`AnyWalk`]).
pub(super) struct Walk<'s, E> {
    stack: &'s mut [MaybeUninit<E>; STACK],
    sp: usize,
    cur: u32,
    /// The closest hit so far, or for any hit the ray's extent (the extent to start with).
    pub t_max: f32,
}

/// A closest-hit walk, on a [`Stack`].
pub(super) type ClosestWalk<'s> = Walk<'s, (u32, f32)>;
/// An any-hit walk, on an [`AnyStack`].
pub(super) type AnyWalk<'s> = Walk<'s, u32>;

impl<'s, E> Walk<'s, E> {
    /// A walk from the root, for hits closer than `t_max`, on `stack`.
    #[inline(always)]
    pub fn new(stack: &'s mut [MaybeUninit<E>; STACK], t_max: f32) -> Self {
        Self {
            stack,
            sp: 0,
            cur: 0,
            t_max,
        }
    }

    /// Starts over from the root, for a new ray (the stack stays where it is).
    #[inline(always)]
    pub fn restart(&mut self, t_max: f32) {
        self.sp = 0;
        self.cur = 0;
        self.t_max = t_max;
    }
}

impl ClosestWalk<'_> {
    /// One node or leaf: `leaf(index, &mut t_max)` tests a leaf's items and narrows
    /// `t_max`. With `PREFETCH`, the node or leaf visited next is asked from memory now
    /// (a leaf's is at `leaf_at(index)`), to be there when this walk's turn comes again.
    /// False when the walk is over.
    #[inline(always)]
    pub fn step<const PREFETCH: bool, L: Isa, T: NodeTest<L>>(
        &mut self,
        l: L,
        nodes: &[Node8],
        ray: &T,
        visited: &mut u64,
        leaf: &mut impl FnMut(u32, &mut f32),
        leaf_at: impl Fn(u32) -> *const i8,
    ) -> bool {
        if self.cur & LEAF_BIT == 0 {
            let n = &nodes[self.cur as usize];
            *visited += 1;
            let (mut mask, tn) = ray.hit(l, n, self.t_max);
            if mask != 0 {
                let first = mask.trailing_zeros() as usize;
                // With one or two children the highest is the second (or the first):
                // one bit search, where the choice between the next bit and `first`
                // compiled to a `bsf` and a `cmove` (2-4% faster closest hits on
                // bunny_sub2 incoherent rays). LLVM emits it as `bsr`, not `lzcnt`: it
                // knows the mask is not zero.
                let second = 31 - mask.leading_zeros() as usize;
                mask &= mask - 1;
                if mask & mask.wrapping_sub(1) == 0 {
                    // One or two, the commonest cases, without a branch between them
                    // (it mispredicted about five times a ray): the nearer is taken by a
                    // select, and the farther is written to the stack and kept only if
                    // there is one (with one child, `second = first` and that child is
                    // written above the top, never read). Ties go to `second`, as in
                    // the sort below.
                    // Both children's references are read before the comparison, so
                    // that the next node's address waits on a select, not on a load
                    // after it (bunny_sub2 incoherent rays, 2 threads: closest hits
                    // 4-7% faster, in both orders of an A/B).
                    // `select_unpredictable`: LLVM would be free to branch instead.
                    let (c1, c2) = (n.child[first], n.child[second]);
                    let (t1, t2) = (tn[first], tn[second]);
                    let nearer_first = t1 < t2;
                    let near = std::hint::select_unpredictable(nearer_first, c1, c2);
                    let far = std::hint::select_unpredictable(nearer_first, c2, c1);
                    let t_far = std::hint::select_unpredictable(nearer_first, t2, t1);
                    self.stack[self.sp] = MaybeUninit::new((far, t_far));
                    self.sp += (mask != 0) as usize;
                    // With one child this asks for it twice: cheaper than a branch.
                    fetch::<PREFETCH>(nodes, far, &leaf_at);
                    self.cur = near;
                    fetch::<PREFETCH>(nodes, self.cur, &leaf_at);
                    return true;
                }
                // More: sort by entry distance (insertion sort, at most eight),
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
                    self.stack[self.sp] = MaybeUninit::new(h);
                    self.sp += 1;
                }
                // The nearest of those waiting is likely next: ask for it too (closest
                // hits on bunny_sub2 incoherent rays 1-12% faster; for any-hit walks
                // the same gained nothing).
                fetch::<PREFETCH>(nodes, hits[k - 2].0, &leaf_at);
                self.cur = hits[k - 1].0;
                fetch::<PREFETCH>(nodes, self.cur, &leaf_at);
                return true;
            }
        } else {
            leaf(self.cur & !LEAF_BIT, &mut self.t_max);
        }
        // Pop the nearest waiting child that the closest hit so far does not hide.
        loop {
            if self.sp == 0 {
                return false;
            }
            self.sp -= 1;
            // SAFETY: entries `0..sp` (before the decrement) were all written by the
            // pushes above; `sp` only counts written entries.
            let (r, t) = unsafe { self.stack[self.sp].assume_init() };
            if t <= self.t_max {
                self.cur = r;
                fetch::<PREFETCH>(nodes, r, &leaf_at);
                return true;
            }
        }
    }
}

/// Closest hit: `leaf(index, &mut t_max)` tests one leaf's items and narrows `t_max`.
/// With `PREFETCH`, each step asks for the next node or leaf (at `leaf_at(index)`) as
/// [`ClosestWalk::step`] does, so that it arrives while the current leaf is tested.
#[inline(always)]
pub(super) fn closest_core<
    const PREFETCH: bool,
    L: Isa,
    T: NodeTest<L>,
    F: FnMut(u32, &mut f32),
>(
    l: L,
    nodes: &[Node8],
    ray: &T,
    t_max: &mut f32,
    visited: &mut u64,
    mut leaf: F,
    leaf_at: impl Fn(u32) -> *const i8,
) {
    let mut stack = new_stack();
    let mut w = ClosestWalk::new(&mut stack, *t_max);
    while w.step::<PREFETCH, _, _>(l, nodes, ray, visited, &mut leaf, &leaf_at) {}
    *t_max = w.t_max;
}

/// Where an [`AnyWalk`] stands after a step.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(super) enum AnyStep {
    More,
    Blocked,
    Clear,
}

impl AnyWalk<'_> {
    /// One node or leaf, as [`ClosestWalk::step`]; `leaf(index)` is true when one of the
    /// leaf's items blocks the ray.
    #[inline(always)]
    pub fn step<const PREFETCH: bool, L: Isa, T: NodeTest<L>>(
        &mut self,
        l: L,
        nodes: &[Node8],
        ray: &T,
        visited: &mut u64,
        leaf: &mut impl FnMut(u32) -> bool,
        leaf_at: impl Fn(u32) -> *const i8,
    ) -> AnyStep {
        if self.cur & LEAF_BIT == 0 {
            let n = &nodes[self.cur as usize];
            *visited += 1;
            let (mut mask, _) = ray.hit(l, n, self.t_max);
            if mask != 0 {
                self.cur = n.child[mask.trailing_zeros() as usize];
                fetch::<PREFETCH>(nodes, self.cur, &leaf_at);
                mask &= mask - 1;
                // The others are pushed last slot first, so they are popped in slot order
                // (the builder puts the cheapest children first). Every slot is written
                // and the pointer moves only past those hit: a loop over the mask's bits
                // mispredicted about five times a ray. The entries written past the new
                // pointer are never read (the stack has room for them, see `STACK`).
                // Written through a window of eight, so that one bounds check covers
                // all eight writes: `k` counts at most seven bits.
                let w = &mut self.stack[self.sp..self.sp + WIDTH];
                let mut k = 0;
                for i in (0..WIDTH).rev() {
                    w[k] = MaybeUninit::new(n.child[i]);
                    k += (mask >> i) as usize & 1;
                }
                self.sp += k;
                return AnyStep::More;
            }
        } else if leaf(self.cur & !LEAF_BIT) {
            return AnyStep::Blocked;
        }
        if self.sp == 0 {
            return AnyStep::Clear;
        }
        self.sp -= 1;
        // SAFETY: entries below the old `sp` were all written by the pushes above.
        self.cur = unsafe { self.stack[self.sp].assume_init() };
        fetch::<PREFETCH>(nodes, self.cur, &leaf_at);
        AnyStep::More
    }
}

/// Any hit: `leaf(index)` is true when one of the leaf's items blocks the ray; with
/// `PREFETCH` as [`closest_core`].
#[inline(always)]
pub(super) fn any_core<const PREFETCH: bool, L: Isa, T: NodeTest<L>, F: FnMut(u32) -> bool>(
    l: L,
    nodes: &[Node8],
    ray: &T,
    t_max: f32,
    visited: &mut u64,
    mut leaf: F,
    leaf_at: impl Fn(u32) -> *const i8,
) -> bool {
    let mut stack = new_stack();
    let mut w = AnyWalk::new(&mut stack, t_max);
    loop {
        match w.step::<PREFETCH, _, _>(l, nodes, ray, visited, &mut leaf, &leaf_at) {
            AnyStep::More => {}
            AnyStep::Blocked => return true,
            AnyStep::Clear => return false,
        }
    }
}

/// With `PREFETCH`, asks for the node or leaf that child reference `r` names, for a
/// walk's next step: `leaf_at(index)` is the address of a leaf's first byte. Without a
/// branch on which of the two `r` is: the choice mispredicted as often as the walk's own
/// node-or-leaf test, about seven times a ray (cachegrind, bunny_sub1 shadow rays).
/// Both addresses are computed and one is kept by a mask; neither is dereferenced, so
/// the one computed from the wrong kind of reference does no harm.
#[inline(always)]
fn fetch<const PREFETCH: bool>(nodes: &[Node8], r: u32, leaf_at: &impl Fn(u32) -> *const i8) {
    if PREFETCH {
        let node = nodes
            .as_ptr()
            .cast::<i8>()
            .wrapping_add((r as usize).wrapping_mul(size_of::<Node8>()));
        let leaf = leaf_at(r & !LEAF_BIT);
        let is_leaf = ((r >> 31) as usize).wrapping_neg();
        let p = ((leaf as usize & is_leaf) | (node as usize & !is_leaf)) as *const i8;
        // A node's 224 bytes or a block's at most 320, from wherever in a line they start.
        for k in 0..6 {
            prefetch(p.wrapping_add(64 * k));
        }
    }
}
