//! A leaf's triangles as one block of eight lanes, and the one kernel that tests a ray
//! against all of them: used by the scene's `bvh` accelerator ([`super::WideBvh`]) for its
//! triangle leaves and by the triangle-only [`super::TriangleBvh`].
//!
//! The kernel is Möller–Trumbore with exactly the float operations of the scalar test
//! ([`crate::geometry::intersect_triangle`], which `Triangle` and `MeshTriangle` use): the
//! same products and differences in the same order, no fused multiply-add, the division
//! `1 / det` first and `u`, `v`, `t` as products with it, and the same comparisons
//! (NaN-aware, as the scalar `if`s are). IEEE operations round the same in every lane as
//! in scalar code, so each lane's `t`, `u` and `v` are bit for bit the scalar ones, on
//! AVX2 and portable lanes alike: renders do not depend on the accelerator.

use super::lanes::Lanes;
use super::traverse::RayLanes;
use crate::math::Vec3;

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

/// Up to eight triangles, 320 bytes: `v0`, `e1`, `e2` as rows of eight lanes, then the
/// triangles' ids (what the owner reports: an item or an input index). Unused lanes have
/// zero edges (`det = 0`: never hit) and id `u32::MAX`.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub(super) struct TriBlock {
    v0: [[f32; 8]; 3],
    e1: [[f32; 8]; 3],
    e2: [[f32; 8]; 3],
    pub ids: [u32; 8],
}

const _: () = assert!(std::mem::size_of::<TriBlock>() == 320);

impl TriBlock {
    /// A block of `tris` (at most eight) with their ids, in lane order.
    pub fn new(tris: impl IntoIterator<Item = (u32, BlockTriangle)>) -> Self {
        let mut b = TriBlock {
            v0: [[0.0; 8]; 3],
            e1: [[0.0; 8]; 3],
            e2: [[0.0; 8]; 3],
            ids: [u32::MAX; 8],
        };
        for (lane, (id, t)) in tris.into_iter().enumerate() {
            assert!(lane < 8, "a block holds at most eight triangles");
            for a in 0..3 {
                b.v0[a][lane] = t.v0[a];
                b.e1[a][lane] = t.e1[a];
                b.e2[a][lane] = t.e2[a];
            }
            b.ids[lane] = id;
        }
        b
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

/// The ray against the block's eight triangles: lane `i` is hit when the scalar test
/// would hit triangle `i` with `r.t_min < t < t_max`, and then `t`, `u`, `v` are the
/// scalar test's values (see the module docs).
#[inline(always)]
pub(super) fn block_hits<L: Lanes>(l: L, b: &TriBlock, r: &RayLanes<L>, t_max: f32) -> BlockHits {
    let [dx, dy, dz] = r.d;
    let e1 = [l.load(&b.e1[0]), l.load(&b.e1[1]), l.load(&b.e1[2])];
    let e2 = [l.load(&b.e2[0]), l.load(&b.e2[1]), l.load(&b.e2[2])];
    // `x·y − z·w`, never fused.
    let det2 = |x, y, z, w| l.sub(l.mul(x, y), l.mul(z, w));
    // `(a·b + c·d) + e·f`, never fused: glam's `dot`.
    let dot = |a: [L::F; 3], b: [L::F; 3]| {
        l.add(
            l.add(l.mul(a[0], b[0]), l.mul(a[1], b[1])),
            l.mul(a[2], b[2]),
        )
    };
    // p = d × e2 (glam's `cross`: `self.y·rhs.z − rhs.y·self.z`, …)
    let p = [
        det2(dy, e2[2], e2[1], dz),
        det2(dz, e2[0], e2[2], dx),
        det2(dx, e2[1], e2[0], dy),
    ];
    let det = dot(e1, p);
    let inv = l.div(l.splat(1.0), det);
    let s = [
        l.sub(r.o[0], l.load(&b.v0[0])),
        l.sub(r.o[1], l.load(&b.v0[1])),
        l.sub(r.o[2], l.load(&b.v0[2])),
    ];
    let u = l.mul(dot(s, p), inv);
    let (zero, one) = (l.splat(0.0), l.splat(1.0));
    // `det != 0` and `0 <= u <= 1` (false for NaN, as `RangeInclusive::contains`).
    let mut mask = l.ne(det, zero) & l.le(zero, u) & l.le(u, one);
    if mask == 0 {
        return BlockHits {
            mask,
            t: [0.0; 8],
            u: [0.0; 8],
            v: [0.0; 8],
        };
    }
    // q = s × e1
    let q = [
        det2(s[1], e1[2], e1[1], s[2]),
        det2(s[2], e1[0], e1[2], s[0]),
        det2(s[0], e1[1], e1[0], s[1]),
    ];
    let v = l.mul(dot(r.d, q), inv);
    // The scalar test rejects `v < 0 || u + v > 1`: a NaN `v` is not rejected there.
    mask &= !(l.lt(v, zero) | l.lt(one, l.add(u, v)));
    let t = l.mul(dot(e2, q), inv);
    mask &= l.lt(l.splat(r.t_min), t) & l.lt(t, l.splat(t_max));
    BlockHits {
        mask: mask & 0xff,
        t: l.store(t),
        u: l.store(u),
        v: l.store(v),
    }
}
