//! Coherent packets for [`super::TriangleBvh`]: up to [`PACKET`] rays whose origins lie
//! close together and that share the signs of their direction, such as neighbouring
//! camera rays or sorted shadow rays (`order.rs`), walk the tree together. A node is tested once for the
//! whole packet with interval arithmetic over the rays' origins and reciprocal
//! directions (Wald, Boulos, Shirley, "Ray Tracing Deformable Scenes Using Dynamic
//! Bounding Volume Hierarchies", 2007): the bound is conservative, so every node any ray
//! of the packet enters is visited. At a leaf the packet's rays test the leaf's box eight
//! at a time ([`PacketRays`]), and those that enter it test its block of triangles on
//! their own, so the hits are those of single rays.
//! Incoherent packets are traced ray by ray.

use super::traverse::{NodeTest, ROBUST};
use super::{Node8, safe_recip};
use crate::math::Vec3;
use crate::simd::{Isa, Lanes, Mask, load3, splat3};

/// Rays a packet holds at most.
pub const PACKET: usize = 16;

/// The packet's intervals in all lanes: origin `[o_lo, o_hi]` and reciprocal direction
/// `[i_lo, i_hi]` per axis (the direction signs are shared, so the reciprocal is
/// monotone over the packet).
pub(super) struct PacketLanes<L: Isa> {
    o_lo: [L::F8; 3],
    o_hi: [L::F8; 3],
    i_lo: [L::F8; 3],
    i_hi: [L::F8; 3],
    near: [usize; 3],
    t_min: f32,
}

/// The packet's bounds, or `None` when the rays are not coherent enough for a packet
/// to pay: their direction signs differ, their origins differ by more than
/// `origin_tolerance`, or their directions spread by more than about 3°.
#[inline(always)]
pub(super) fn packet_bounds<L: Isa>(
    _: L,
    origins: &[Vec3],
    dirs: &[Vec3],
    t_min: f32,
    origin_tolerance: f32,
) -> Option<PacketLanes<L>> {
    // The sign bit, as the reciprocal's sign (`safe_recip` keeps the sign of a −0).
    let sign = |d: Vec3| {
        d.x.is_sign_negative() as u8
            | (d.y.is_sign_negative() as u8) << 1
            | (d.z.is_sign_negative() as u8) << 2
    };
    let s0 = sign(dirs[0]);
    let (mut o_lo, mut o_hi) = (origins[0], origins[0]);
    let (mut d_lo, mut d_hi) = (dirs[0], dirs[0]);
    for (o, d) in origins.iter().zip(dirs).skip(1) {
        if sign(*d) != s0 {
            return None;
        }
        o_lo = o_lo.min(*o);
        o_hi = o_hi.max(*o);
        d_lo = d_lo.min(*d);
        d_hi = d_hi.max(*d);
    }
    // NaN directions or origins fail these comparisons too, and go the single-ray way.
    let spread = (o_hi - o_lo).max_element();
    let d_spread = (d_hi - d_lo).max_element();
    if !(spread <= origin_tolerance && d_spread <= 0.05) {
        return None;
    }
    // Per axis the reciprocal of a same-signed interval is the interval of reciprocals.
    let (a, b) = (safe_recip(d_lo), safe_recip(d_hi));
    let (i_lo, i_hi) = (a.min(b), a.max(b));
    Some(PacketLanes {
        o_lo: splat3(o_lo),
        o_hi: splat3(o_hi),
        i_lo: splat3(i_lo),
        i_hi: splat3(i_hi),
        near: [
            (s0 & 1) as usize,
            ((s0 >> 1) & 1) as usize,
            ((s0 >> 2) & 1) as usize,
        ],
        t_min,
    })
}

impl<L: Isa> NodeTest<L> for PacketLanes<L> {
    /// The children some ray of the packet may enter within `[t_min, t_max]` (`t_max`:
    /// the largest of the packet's rays), with a lower bound of their entry distances.
    #[inline(always)]
    fn hit(&self, _: L, n: &Node8, t_max: f32) -> (u32, [f32; 8]) {
        let [nx, ny, nz] = self.near;
        let t0 = (self.range(n, 0, nx).0.max(self.range(n, 1, ny).0))
            .max(self.range(n, 2, nz).0.max(L::F8::splat(self.t_min)));
        let t1 = ((self.range(n, 0, 1 - nx).1.min(self.range(n, 1, 1 - ny).1))
            .min(self.range(n, 2, 1 - nz).1)
            * L::F8::splat(ROBUST))
        .min(L::F8::splat(t_max));
        (t0.le(t1).bits(), t0.to_array())
    }
}

/// One ray's slab test against a leaf's box (`[min x, max x, min y, …]`), the scalar
/// form of the node test: whether the ray enters it within `[t_min, t_max]`. The
/// reference that [`PacketRays::enter`] is tested against.
#[cfg(test)]
pub(super) fn ray_enters(b: &[f32; 6], o: Vec3, inv: Vec3, t_min: f32, t_max: f32) -> bool {
    let mut t0 = t_min;
    let mut t1 = t_max;
    for a in 0..3 {
        let ta = (b[2 * a] - o[a]) * inv[a];
        let tb = (b[2 * a + 1] - o[a]) * inv[a];
        let (near, far) = if inv[a] < 0.0 { (tb, ta) } else { (ta, tb) };
        t0 = if near > t0 { near } else { t0 };
        let far = far * ROBUST;
        t1 = if far < t1 { far } else { t1 };
    }
    t0 <= t1
}

impl<L: Isa> PacketLanes<L> {
    /// The range of the slab distance `(p − o)·inv` to the children's planes `p` of row
    /// `row` on `axis`, over `o ∈ [o_lo, o_hi]` and `inv ∈ [i_lo, i_hi]`: it is spanned by
    /// the four corner products (rounding is monotone, so the rounded corners bound
    /// every ray's rounded value). A function, not a closure in `hit`: LLVM left the
    /// closure out of line, and the intrinsics in it became calls.
    #[inline(always)]
    fn range(&self, n: &Node8, axis: usize, row: usize) -> (L::F8, L::F8) {
        let p = L::F8::from_array(n.bounds[2 * axis + row]);
        let a = p - self.o_hi[axis];
        let b = p - self.o_lo[axis];
        let (c, d) = (self.i_lo[axis], self.i_hi[axis]);
        let (ac, ad, bc, bd) = (a * c, a * d, b * c, b * d);
        (ac.min(ad).min(bc.min(bd)), ac.max(ad).max(bc.max(bd)))
    }

    /// Per axis, which row of a box is the near plane for every ray of the packet.
    #[inline(always)]
    pub fn near(&self) -> [usize; 3] {
        self.near
    }
}

/// A packet's rays in lanes, two rows of eight, to test a leaf's box against eight
/// rays at once ([`PacketRays::enter`]). Lanes past the packet's rays never enter.
pub(super) struct PacketRays<L: Isa> {
    o: [[L::F8; 3]; 2],
    inv: [[L::F8; 3]; 2],
    t_min: [L::F8; 2],
    near: [usize; 3],
}

impl<L: Isa> PacketRays<L> {
    /// The rays `origins[k]`, `inv[k]` (reciprocal directions), `t_min[k]`, all with the
    /// direction signs that `near` says (those of the packet).
    #[inline(always)]
    pub fn new(_: L, origins: &[Vec3], inv: &[Vec3], t_min: &[f32], near: [usize; 3]) -> Self {
        let n = origins.len();
        debug_assert!(n <= PACKET && inv.len() == n && t_min.len() == n);
        let mut o = [[[0.0f32; 8]; 3]; 2];
        let mut i = [[[0.0f32; 8]; 3]; 2];
        let mut t = [[f32::INFINITY; 8]; 2];
        for k in 0..n {
            let (h, lane) = (k / 8, k % 8);
            for a in 0..3 {
                o[h][a][lane] = origins[k][a];
                i[h][a][lane] = inv[k][a];
            }
            t[h][lane] = t_min[k];
        }
        Self {
            o: [load3(&o[0]), load3(&o[1])],
            inv: [load3(&i[0]), load3(&i[1])],
            t_min: [L::F8::from_array(t[0]), L::F8::from_array(t[1])],
            near,
        }
    }

    /// Bit `k`: ray `k` may enter the box `b` (`[min x, max x, min y, …]`) within
    /// `[t_min[k], t_max[k]]`. The same float operations as [`ray_enters`], lane by lane:
    /// the same answers.
    #[inline(always)]
    pub fn enter(&self, _: L, b: &[f32; 6], t_max: &[f32; PACKET]) -> u32 {
        let mut mask = 0;
        for h in 0..2 {
            let tm: &[f32; 8] = t_max[8 * h..8 * h + 8].try_into().expect("8 lanes");
            let (mut t0, mut t1) = (self.t_min[h], L::F8::from_array(*tm));
            for a in 0..3 {
                let (o, inv) = (self.o[h][a], self.inv[h][a]);
                let (rn, rf) = (self.near[a], 1 - self.near[a]);
                let near = (L::F8::splat(b[2 * a + rn]) - o) * inv;
                let far = (L::F8::splat(b[2 * a + rf]) - o) * inv;
                // `near > t0 ? near : t0` and `far < t1 ? far : t1`, as `ray_enters`.
                t0 = near.max(t0);
                t1 = (far * L::F8::splat(ROBUST)).min(t1);
            }
            mask |= t0.le(t1).bits() << (8 * h);
        }
        mask
    }
}
