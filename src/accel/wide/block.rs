//! A leaf's triangles as one packed block of up to eight lanes, and the one kernel that
//! tests a ray against all of them: used by the scene's `bvh` accelerator
//! ([`super::WideBvh`]) for its triangle leaves and by the triangle-only
//! [`super::TriangleBvh`].
//!
//! The kernel is Möller–Trumbore with exactly the float operations of the scalar test
//! ([`crate::geometry::intersect_triangle`], which `Triangle` and `MeshTriangle` use): the
//! same products and differences in the same order, no fused multiply-add, the division
//! `1 / det` first and `u`, `v`, `t` as products with it, and the same comparisons
//! (NaN-aware, as the scalar `if`s are). IEEE operations round the same in every lane as
//! in scalar code, so each lane's `t`, `u` and `v` are bit for bit the scalar ones, on
//! AVX2 and portable lanes alike: renders do not depend on the accelerator.

use super::pages::Pages;
use super::traverse::RayLanes;
use crate::math::Vec3;
use crate::simd::{Isa, Lanes, Mask};

/// A triangle as the block kernel tests it: a corner and the two edges from it, computed
/// as the scalar test computes them (`e1 = v1 − v0`, `e2 = v2 − v0`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockTriangle {
    pub v0: Vec3,
    pub e1: Vec3,
    pub e2: Vec3,
}

impl BlockTriangle {
    pub fn from_corners([v0, v1, v2]: [Vec3; 3]) -> Self {
        Self {
            v0,
            e1: v1 - v0,
            e2: v2 - v0,
        }
    }
}

/// Words (`u32`) a triangle takes in a packed block: its nine floats and its id.
pub(super) const WORDS: usize = 10;
/// Zero words after the last block, so that every row's eight-word window lies in the
/// store (a row of the last block may start two words before its end): the portable
/// lanes read a whole window and zero the words past the row as integers.
const PAD: usize = 8;

/// The packed blocks of all leaves, one flat array of words. A block of `n` triangles
/// (1 to 8) starting at triangle `first` takes the words `10·first .. 10·(first + n)`:
/// nine rows of `n` floats (`v0 x, y, z`, `e1 x, y, z`, `e2 x, y, z`, as bits) and then
/// the `n` ids (what the owner reports: an item or an input index), 40 bytes a triangle
/// whatever the leaf's fill. The kernel reads a row's eight-word window and clears the
/// words past `n` as bits ([`Lanes::load_prefix`]), so the lanes past `n` are zero (zero
/// edges: `det = 0`, never hit) and no id or next block's word is ever fed to a float
/// operation. Eight zero words follow the last block, so that every row's eight-word
/// window lies in the store. A large store lies on huge pages ([`Pages`]).
#[derive(Clone, Debug)]
pub(super) struct BlockStore {
    words: Pages<u32>,
}

impl Default for BlockStore {
    fn default() -> Self {
        Self::zeroed(0)
    }
}

impl BlockStore {
    /// Room for `triangles` triangles, all zero until written by [`pack`].
    pub fn zeroed(triangles: usize) -> Self {
        Self {
            words: Pages::zeroed(WORDS * triangles + PAD),
        }
    }

    /// The blocks packed one after another into `words` by [`push`], as a store.
    pub fn from_packed(mut words: Vec<u32>) -> Self {
        debug_assert!(words.len().is_multiple_of(WORDS));
        words.resize(words.len() + PAD, 0);
        Self {
            words: Pages::from_vec(words),
        }
    }

    /// The blocks' words (without the padding), for filling blocks in place (see
    /// [`pack`]).
    pub fn words_mut(&mut self) -> &mut [u32] {
        let end = self.words.len() - PAD;
        &mut self.words[..end]
    }

    /// The words as a slice, taken once per walk: reading [`Pages`] checks its mapping
    /// each time, which at every leaf cost 3% more instructions.
    #[inline(always)]
    pub fn view(&self) -> Blocks<'_> {
        Blocks { words: &self.words }
    }

    /// The address of the block starting at triangle `first`, for prefetching: computed
    /// without a bounds check, as the prefetch reads nothing (any `first` is harmless).
    #[inline(always)]
    pub fn address(&self, first: usize) -> *const i8 {
        self.words.address(WORDS.wrapping_mul(first))
    }

    /// Triangles held.
    pub fn triangles(&self) -> usize {
        (self.words.len() - PAD) / WORDS
    }

    pub fn memory_bytes(&self) -> usize {
        self.words.len() * 4
    }

    /// Whether the words lie on huge pages ([`Pages::is_mapped`]).
    pub fn is_mapped(&self) -> bool {
        self.words.is_mapped()
    }
}

/// A [`BlockStore`]'s words, borrowed for a walk ([`BlockStore::view`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct Blocks<'a> {
    words: &'a [u32],
}

impl<'a> Blocks<'a> {
    /// The block of `n` triangles starting at triangle `first`.
    #[inline(always)]
    pub fn block(self, first: usize, n: usize) -> Block<'a> {
        Block {
            words: &self.words[WORDS * first..WORDS * (first + n) + PAD],
            n,
        }
    }
}

/// Appends a block of `tris` (1 to 8, in lane order) to the packed words `words` (for
/// [`BlockStore::from_packed`]) and returns its first triangle.
pub(super) fn push(words: &mut Vec<u32>, tris: &[(u32, BlockTriangle)]) -> usize {
    let first = words.len() / WORDS;
    words.resize(words.len() + WORDS * tris.len(), 0);
    pack(&mut words[WORDS * first..], tris);
    first
}

/// Writes `tris` (1 to 8) as one packed block into the first `10 · tris.len()` words of
/// `out`.
pub(super) fn pack(out: &mut [u32], tris: &[(u32, BlockTriangle)]) {
    let n = tris.len();
    assert!((1..=8).contains(&n), "a block holds one to eight triangles");
    for (lane, (id, t)) in tris.iter().enumerate() {
        for a in 0..3 {
            out[a * n + lane] = t.v0[a].to_bits();
            out[(3 + a) * n + lane] = t.e1[a].to_bits();
            out[(6 + a) * n + lane] = t.e2[a].to_bits();
        }
        out[9 * n + lane] = *id;
    }
}

/// One packed block: `n` triangles' rows and ids (see [`BlockStore`]), and the next
/// eight words of the store.
#[derive(Clone, Copy, Debug)]
pub(super) struct Block<'a> {
    words: &'a [u32],
    n: usize,
}

impl Block<'_> {
    /// Row `k` (0-2: `v0`, 3-5: `e1`, 6-8: `e2`), zero past the block's triangles.
    #[inline(always)]
    fn row<L: Lanes>(&self, k: usize) -> L {
        L::load_prefix(&self.words[k * self.n..], self.n)
    }

    /// The id of the triangle in lane `lane`.
    #[inline(always)]
    pub fn id(&self, lane: usize) -> u32 {
        self.words[9 * self.n + lane]
    }
}

/// What [`block_hits`] found: the mask of lanes hit within the ray's extent, and every
/// lane's `t` and barycentrics (meaningful where the mask is set).
pub(super) struct BlockHits {
    pub mask: u32,
    pub t: [f32; 8],
    pub u: [f32; 8],
    pub v: [f32; 8],
}

impl BlockHits {
    /// Narrows `t_max` to each lane hit closer than it, in lane order, calling
    /// `closer(lane)` each time: the last call is the nearest hit (a tie keeps the first
    /// lane, as a loop over the block's triangles would). The answer is written inside
    /// the loop rather than after it: one branch fewer, which single walks mispredicted
    /// (5.83 against 5.68 times a ray, bunny_sub1 incoherent rays).
    #[inline(always)]
    pub fn each_closer(&self, t_max: &mut f32, mut closer: impl FnMut(usize)) {
        let mut mask = self.mask;
        while mask != 0 {
            let i = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            if self.t[i] < *t_max {
                *t_max = self.t[i];
                closer(i);
            }
        }
    }
}

/// `x·y − z·w`, never fused. (Kernel helpers are functions, not closures: LLVM may
/// leave a closure out of line, compiled without AVX2, with a call for every intrinsic.)
#[inline(always)]
fn det2<L: Lanes>(x: L, y: L, z: L, w: L) -> L {
    x * y - z * w
}

/// `(a·b + c·d) + e·f`, never fused: glam's `dot`.
#[inline(always)]
fn dot<L: Lanes>(a: [L; 3], b: [L; 3]) -> L {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The ray against the block's triangles: lane `i` is hit when the scalar test
/// would hit triangle `i` with `r.t_min < t < t_max`, and then `t`, `u`, `v` are the
/// scalar test's values (see the module docs).
#[inline(always)]
pub(super) fn block_hits<L: Isa>(_: L, b: Block<'_>, r: &RayLanes<L>, t_max: f32) -> BlockHits {
    let [dx, dy, dz] = r.d;
    let e1 = [b.row(3), b.row(4), b.row(5)];
    let e2 = [b.row(6), b.row(7), b.row(8)];
    // p = d × e2 (glam's `cross`: `self.y·rhs.z − rhs.y·self.z`, …)
    let p = [
        det2(dy, e2[2], e2[1], dz),
        det2(dz, e2[0], e2[2], dx),
        det2(dx, e2[1], e2[0], dy),
    ];
    let det = dot(e1, p);
    let inv = L::F8::splat(1.0) / det;
    let s = [r.o[0] - b.row(0), r.o[1] - b.row(1), r.o[2] - b.row(2)];
    let u = dot(s, p) * inv;
    let (zero, one) = (L::F8::zero(), L::F8::splat(1.0));
    // `det != 0` and `0 <= u <= 1` (false for NaN, as `RangeInclusive::contains`; a NaN
    // `det` gives a NaN `u`).
    let mut mask = det.ne(zero).bits() & zero.le(u).bits() & u.le(one).bits();
    // No early return when no lane is left here: that branch went either way about as
    // often, and computing `v` and `t` for nothing is cheaper than its mispredictions
    // (2-4% more rays a second on bunny_sub1/sub2, A/B best of 3 rounds).
    // q = s × e1
    let q = [
        det2(s[1], e1[2], e1[1], s[2]),
        det2(s[2], e1[0], e1[2], s[0]),
        det2(s[0], e1[1], e1[0], s[1]),
    ];
    let v = dot(r.d, q) * inv;
    // The scalar test rejects `v < 0 || u + v > 1`: a NaN `v` is not rejected there.
    mask &= !(v.lt(zero).bits() | one.lt(u + v).bits());
    let t = dot(e2, q) * inv;
    mask &= L::F8::splat(r.t_min).lt(t).bits() & t.lt(L::F8::splat(t_max)).bits();
    // Lanes past the block's triangles are never hit: their zero edges give `det = 0`
    // (or NaN for an infinite direction, and then a NaN `u`), so no caller reads an id
    // past the block.
    debug_assert!(mask & 0xff < 1 << b.n);
    BlockHits {
        mask: mask & 0xff,
        t: t.to_array(),
        u: u.to_array(),
        v: v.to_array(),
    }
}
