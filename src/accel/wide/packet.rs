//! Coherent packets for [`super::TriangleBvh`]: up to [`PACKET`] rays that share their
//! origin (within a small tolerance) and the signs of their direction, such as
//! neighbouring camera rays, walk the tree together. A node is tested once for the
//! whole packet with interval arithmetic over the rays' origins and reciprocal
//! directions (Wald, Boulos, Shirley, "Ray Tracing Deformable Scenes Using Dynamic
//! Bounding Volume Hierarchies", 2007): the bound is conservative, so every node any ray
//! of the packet enters is visited. At a leaf each ray tests the leaf's box and then its
//! block of triangles on its own, so the hits are those of single rays.
//! Incoherent packets are traced ray by ray.

use super::lanes::Lanes;
use super::traverse::{NodeTest, ROBUST};
use super::{Node8, safe_recip};
use crate::math::Vec3;

/// Rays a packet holds at most.
pub const PACKET: usize = 16;

/// The packet's intervals in all lanes: origin `[o_lo, o_hi]` and reciprocal direction
/// `[i_lo, i_hi]` per axis (the direction signs are shared, so the reciprocal is
/// monotone over the packet).
pub(super) struct PacketLanes<L: Lanes> {
    o_lo: [L::F; 3],
    o_hi: [L::F; 3],
    i_lo: [L::F; 3],
    i_hi: [L::F; 3],
    near: [usize; 3],
    t_min: f32,
}

/// The packet's bounds, or `None` when the rays are not coherent enough for a packet
/// to pay: their direction signs differ, their origins differ by more than
/// `origin_tolerance`, or their directions spread by more than about 3°.
#[inline(always)]
pub(super) fn packet_bounds<L: Lanes>(
    l: L,
    origins: &[Vec3],
    dirs: &[Vec3],
    t_min: f32,
    origin_tolerance: f32,
) -> Option<PacketLanes<L>> {
    let sign = |d: Vec3| (d.x < 0.0) as u8 | ((d.y < 0.0) as u8) << 1 | ((d.z < 0.0) as u8) << 2;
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
    let v = |p: Vec3| [l.splat(p.x), l.splat(p.y), l.splat(p.z)];
    Some(PacketLanes {
        o_lo: v(o_lo),
        o_hi: v(o_hi),
        i_lo: v(i_lo),
        i_hi: v(i_hi),
        near: [
            (s0 & 1) as usize,
            ((s0 >> 1) & 1) as usize,
            ((s0 >> 2) & 1) as usize,
        ],
        t_min,
    })
}

impl<L: Lanes> NodeTest<L> for PacketLanes<L> {
    /// The children some ray of the packet may enter within `[t_min, t_max]` (`t_max`:
    /// the largest of the packet's rays), with a lower bound of their entry distances.
    #[inline(always)]
    fn hit(&self, l: L, n: &Node8, t_max: f32) -> (u32, [f32; 8]) {
        // The slab distance (p − o)·inv over o ∈ [o_lo, o_hi], inv ∈ [i_lo, i_hi]: its
        // range is spanned by the four corner products (rounding is monotone, so the
        // rounded corners bound every ray's rounded value).
        let range = |axis: usize, row: usize| {
            let p = l.load(&n.bounds[2 * axis + row]);
            let a = l.sub(p, self.o_hi[axis]);
            let b = l.sub(p, self.o_lo[axis]);
            let (c, d) = (self.i_lo[axis], self.i_hi[axis]);
            let (ac, ad, bc, bd) = (l.mul(a, c), l.mul(a, d), l.mul(b, c), l.mul(b, d));
            (
                l.min(l.min(ac, ad), l.min(bc, bd)),
                l.max(l.max(ac, ad), l.max(bc, bd)),
            )
        };
        let [nx, ny, nz] = self.near;
        let t0 = l.max(
            l.max(range(0, nx).0, range(1, ny).0),
            l.max(range(2, nz).0, l.splat(self.t_min)),
        );
        let t1 = l.min(
            l.mul(
                l.min(
                    l.min(range(0, 1 - nx).1, range(1, 1 - ny).1),
                    range(2, 1 - nz).1,
                ),
                l.splat(ROBUST),
            ),
            l.splat(t_max),
        );
        (l.le(t0, t1), l.store(t0))
    }
}

/// One ray's slab test against a leaf's box (`[min x, max x, min y, …]`), the scalar
/// form of the node test: whether the ray enters it within `[t_min, t_max]`.
#[inline(always)]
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
