//! [`TriangleBvh`]: the wide BVH over a triangle soup with the triangles in the leaves.
//! Each leaf is one [`TriBlock`] of up to eight triangles (corner and two edges, as
//! structure of arrays) tested eight at a time by Möller–Trumbore without a division
//! until some lane passes the edge tests.

use super::lanes::{Lanes, Portable};
use super::packet::{PACKET, packet_bounds, ray_enters};
use super::traverse::{RayLanes, any_core, closest_core};
use super::{MAX_LEAF, Node8, build, safe_recip};
use crate::accel::TraversalStats;
use crate::math::{Aabb, Vec3};
use rayon::prelude::*;

/// One leaf's triangles, 320 bytes: `v0`, `e1 = v1 − v0`, `e2 = v2 − v0` as rows of eight
/// lanes, then the triangles' indices. Unused lanes have zero edges (never hit).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
struct TriBlock {
    v0: [[f32; 8]; 3],
    e1: [[f32; 8]; 3],
    e2: [[f32; 8]; 3],
    ids: [u32; 8],
}

const _: () = assert!(std::mem::size_of::<TriBlock>() == 320);

/// A ray as `whitted bench rays` reads it: hits count for `t_min < t < t_max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleRay {
    pub origin: Vec3,
    pub dir: Vec3,
    pub t_min: f32,
    pub t_max: f32,
}

/// A closest hit: the triangle's index in the input and `t`; a miss is `t = inf` and
/// index `u32::MAX`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub prim: u32,
}

impl Hit {
    pub const MISS: Hit = Hit {
        t: f32::INFINITY,
        prim: u32::MAX,
    };
}

/// How [`TriangleBvh`]'s batch queries trace.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraceOptions {
    /// The portable lanes even where AVX2 is available.
    pub portable: bool,
    /// Runs of [`PACKET`] coherent rays as packets (see `packet.rs`); others one by one.
    pub packets: bool,
}

/// A wide BVH over triangles, with their data in its leaves.
#[derive(Clone, Debug)]
pub struct TriangleBvh {
    nodes: Vec<Node8>,
    blocks: Vec<TriBlock>,
    /// Each leaf's padded box (`min x, max x, min y, …`), for the packets' per-ray test.
    leaf_bounds: Vec<[f32; 6]>,
    triangles: usize,
    /// Origins closer than this count as one for a packet (1e-3 of the scene's size).
    origin_tolerance: f32,
}

impl TriangleBvh {
    /// Builds over `triangles` (corners); triangle `i` is reported as index `i`.
    /// Triangles with a non-finite corner are left out (they are never hit).
    pub fn build(triangles: &[[Vec3; 3]]) -> Self {
        let bounds: Vec<Aabb> = if triangles.len() > 65536 {
            triangles
                .par_iter()
                .map(|t| Aabb::from_points(*t))
                .collect()
        } else {
            triangles.iter().map(|t| Aabb::from_points(*t)).collect()
        };
        let c = build::build(&bounds);
        let blocks: Vec<TriBlock> = c
            .leaves
            .par_iter()
            .map(|&(first, count)| {
                debug_assert!(count as usize <= MAX_LEAF);
                let mut b = TriBlock {
                    v0: [[0.0; 8]; 3],
                    e1: [[0.0; 8]; 3],
                    e2: [[0.0; 8]; 3],
                    ids: [u32::MAX; 8],
                };
                for (lane, &id) in c.items[first as usize..(first + count) as usize]
                    .iter()
                    .enumerate()
                {
                    let [v0, v1, v2] = triangles[id as usize];
                    let (e1, e2) = (v1 - v0, v2 - v0);
                    for a in 0..3 {
                        b.v0[a][lane] = v0[a];
                        b.e1[a][lane] = e1[a];
                        b.e2[a][lane] = e2[a];
                    }
                    b.ids[lane] = id;
                }
                b
            })
            .collect();
        let leaf_bounds = c
            .leaves
            .iter()
            .map(|&(first, count)| {
                let b = c.items[first as usize..(first + count) as usize]
                    .iter()
                    .fold(Aabb::EMPTY, |b, &i| b.union(bounds[i as usize]))
                    .padded();
                [b.min.x, b.max.x, b.min.y, b.max.y, b.min.z, b.max.z]
            })
            .collect();
        let all = bounds
            .iter()
            .filter(|b| b.is_finite())
            .fold(Aabb::EMPTY, |a, b| a.union(*b));
        Self {
            nodes: c.nodes,
            blocks,
            leaf_bounds,
            triangles: triangles.len(),
            origin_tolerance: if all.is_empty() {
                0.0
            } else {
                1e-3 * all.extent().length()
            },
        }
    }

    /// Bytes held: nodes and triangle blocks.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node8>()
            + self.blocks.len() * std::mem::size_of::<TriBlock>()
            + self.leaf_bounds.len() * 24
    }

    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    pub fn leaf_count(&self) -> usize {
        self.blocks.len()
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles
    }

    /// Which lanes the SIMD kernels use on this CPU.
    pub fn lanes_name() -> &'static str {
        #[cfg(target_arch = "x86_64")]
        if super::lanes::Avx2::detect().is_some() {
            return "avx2";
        }
        "portable"
    }

    /// Closest hits of `rays` into `out` (same length), in parallel over rayon's pool.
    pub fn closest_batch(&self, rays: &[TriangleRay], out: &mut [Hit], opts: TraceOptions) {
        assert_eq!(rays.len(), out.len(), "one hit per ray");
        const CHUNK: usize = 1024;
        rays.par_chunks(CHUNK)
            .zip(out.par_chunks_mut(CHUNK))
            .for_each(|(r, o)| self.closest_chunk(r, o, opts));
    }

    /// Any-hit answers of `rays` into `out`, in parallel.
    pub fn any_batch(&self, rays: &[TriangleRay], out: &mut [bool], opts: TraceOptions) {
        assert_eq!(rays.len(), out.len(), "one answer per ray");
        const CHUNK: usize = 1024;
        rays.par_chunks(CHUNK)
            .zip(out.par_chunks_mut(CHUNK))
            .for_each(|(r, o)| self.any_chunk(r, o, opts));
    }

    /// Closest hits on the calling thread.
    pub fn closest_chunk(&self, rays: &[TriangleRay], out: &mut [Hit], opts: TraceOptions) {
        #[cfg(target_arch = "x86_64")]
        if !opts.portable
            && let Some(l) = super::lanes::Avx2::detect()
        {
            // SAFETY: `detect` found AVX2 and FMA, the features `closest_avx2` is built for.
            unsafe { self.closest_avx2(l, rays, out, opts.packets) };
            return;
        }
        self.closest_lanes(Portable, rays, out, opts.packets);
    }

    /// Any-hit answers on the calling thread.
    pub fn any_chunk(&self, rays: &[TriangleRay], out: &mut [bool], opts: TraceOptions) {
        #[cfg(target_arch = "x86_64")]
        if !opts.portable
            && let Some(l) = super::lanes::Avx2::detect()
        {
            // SAFETY: `detect` found AVX2 and FMA, the features `any_avx2` is built for.
            unsafe { self.any_avx2(l, rays, out, opts.packets) };
            return;
        }
        self.any_lanes(Portable, rays, out, opts.packets);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn closest_avx2(
        &self,
        l: super::lanes::Avx2,
        rays: &[TriangleRay],
        out: &mut [Hit],
        packets: bool,
    ) {
        self.closest_lanes(l, rays, out, packets);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn any_avx2(
        &self,
        l: super::lanes::Avx2,
        rays: &[TriangleRay],
        out: &mut [bool],
        packets: bool,
    ) {
        self.any_lanes(l, rays, out, packets);
    }

    /// Nodes visited and leaf blocks tested by `rays` (closest hit, then any hit), on
    /// the portable lanes, in packets where the rays allow as the batches do: the work,
    /// which does not depend on timing noise. A packet's node visit counts once.
    pub fn count_work(
        &self,
        rays: &[TriangleRay],
        opts: TraceOptions,
    ) -> (TraversalStats, TraversalStats) {
        let (mut c, mut a) = (TraversalStats::default(), TraversalStats::default());
        let mut hits = [Hit::MISS; PACKET];
        let mut any = [false; PACKET];
        for rays in rays.chunks(PACKET) {
            let n = rays.len();
            if !(opts.packets && self.closest_packet(Portable, rays, &mut hits[..n], &mut c)) {
                for ray in rays {
                    self.closest_one(Portable, ray, &mut c);
                }
            }
            if !(opts.packets && self.any_packet(Portable, rays, &mut any[..n], &mut a)) {
                for ray in rays {
                    self.any_one(Portable, ray, &mut a);
                }
            }
        }
        (c, a)
    }

    #[inline(always)]
    fn closest_lanes<L: Lanes>(&self, l: L, rays: &[TriangleRay], out: &mut [Hit], packets: bool) {
        let mut unused = TraversalStats::default();
        for (rays, out) in rays.chunks(PACKET).zip(out.chunks_mut(PACKET)) {
            if !(packets && self.closest_packet(l, rays, out, &mut unused)) {
                for (ray, hit) in rays.iter().zip(out.iter_mut()) {
                    *hit = self.closest_one(l, ray, &mut unused);
                }
            }
        }
    }

    #[inline(always)]
    fn any_lanes<L: Lanes>(&self, l: L, rays: &[TriangleRay], out: &mut [bool], packets: bool) {
        let mut unused = TraversalStats::default();
        for (rays, out) in rays.chunks(PACKET).zip(out.chunks_mut(PACKET)) {
            if !(packets && self.any_packet(l, rays, out, &mut unused)) {
                for (ray, o) in rays.iter().zip(out.iter_mut()) {
                    *o = self.any_one(l, ray, &mut unused);
                }
            }
        }
    }

    /// Traces `rays` (at most [`PACKET`]) as one packet if they are coherent, and says
    /// whether it did.
    #[inline(always)]
    fn closest_packet<L: Lanes>(
        &self,
        l: L,
        rays: &[TriangleRay],
        out: &mut [Hit],
        stats: &mut TraversalStats,
    ) -> bool {
        let Some(p) = self.packet(l, rays) else {
            return false;
        };
        let n = rays.len();
        let mut o = [Vec3::ZERO; PACKET];
        let mut inv = [Vec3::ZERO; PACKET];
        let mut t_max = [0.0f32; PACKET];
        for k in 0..n {
            o[k] = rays[k].origin;
            inv[k] = safe_recip(rays[k].dir);
            t_max[k] = rays[k].t_max;
            out[k] = Hit::MISS;
        }
        let mut packet_max = t_max[..n].iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b));
        let blocks = &self.blocks;
        let bounds = &self.leaf_bounds;
        let tests = &mut stats.primitive_tests;
        closest_core(
            l,
            &self.nodes,
            &p,
            &mut packet_max,
            &mut stats.nodes,
            |leaf, pm| {
                let (b, lb) = (&blocks[leaf as usize], &bounds[leaf as usize]);
                let mut m = f32::NEG_INFINITY;
                for k in 0..n {
                    let ray = &rays[k];
                    if ray_enters(lb, o[k], inv[k], ray.t_min, t_max[k]) {
                        *tests += 1;
                        let r = RayLanes::new(l, ray.origin, ray.dir, ray.t_min);
                        let (mut mask, t) = block_hits(l, b, &r, t_max[k]);
                        while mask != 0 {
                            let i = mask.trailing_zeros() as usize;
                            mask &= mask - 1;
                            if t[i] < t_max[k] {
                                t_max[k] = t[i];
                                out[k] = Hit {
                                    t: t[i],
                                    prim: b.ids[i],
                                };
                            }
                        }
                    }
                    m = m.max(t_max[k]);
                }
                *pm = m;
            },
        );
        true
    }

    /// Any-hit answers for a coherent packet, as [`Self::closest_packet`].
    #[inline(always)]
    fn any_packet<L: Lanes>(
        &self,
        l: L,
        rays: &[TriangleRay],
        out: &mut [bool],
        stats: &mut TraversalStats,
    ) -> bool {
        let Some(p) = self.packet(l, rays) else {
            return false;
        };
        let n = rays.len();
        let mut inv = [Vec3::ZERO; PACKET];
        for k in 0..n {
            inv[k] = safe_recip(rays[k].dir);
            out[k] = false;
        }
        let packet_max = rays.iter().fold(f32::NEG_INFINITY, |a, r| a.max(r.t_max));
        let mut left = n;
        let blocks = &self.blocks;
        let bounds = &self.leaf_bounds;
        let tests = &mut stats.primitive_tests;
        any_core(l, &self.nodes, &p, packet_max, &mut stats.nodes, |leaf| {
            let (b, lb) = (&blocks[leaf as usize], &bounds[leaf as usize]);
            for k in 0..n {
                let ray = &rays[k];
                if !out[k] && ray_enters(lb, ray.origin, inv[k], ray.t_min, ray.t_max) {
                    *tests += 1;
                    let r = RayLanes::new(l, ray.origin, ray.dir, ray.t_min);
                    if block_hits(l, b, &r, ray.t_max).0 != 0 {
                        out[k] = true;
                        left -= 1;
                    }
                }
            }
            left == 0
        });
        true
    }

    /// The packet test for `rays`, if they are coherent and all have a valid extent.
    #[inline(always)]
    fn packet<L: Lanes>(
        &self,
        l: L,
        rays: &[TriangleRay],
    ) -> Option<super::packet::PacketLanes<L>> {
        if rays.len() < 4 || self.blocks.is_empty() {
            return None;
        }
        let mut origins = [Vec3::ZERO; PACKET];
        let mut dirs = [Vec3::ZERO; PACKET];
        let mut t_min = f32::INFINITY;
        for (k, r) in rays.iter().enumerate() {
            if r.t_min.partial_cmp(&r.t_max) != Some(std::cmp::Ordering::Less) {
                return None;
            }
            origins[k] = r.origin;
            dirs[k] = r.dir;
            t_min = t_min.min(r.t_min);
        }
        let n = rays.len();
        packet_bounds(l, &origins[..n], &dirs[..n], t_min, self.origin_tolerance)
    }

    #[inline(always)]
    pub(super) fn closest_one<L: Lanes>(
        &self,
        l: L,
        ray: &TriangleRay,
        stats: &mut TraversalStats,
    ) -> Hit {
        let mut best = Hit::MISS;
        if self.blocks.is_empty()
            || ray.t_min.partial_cmp(&ray.t_max) != Some(std::cmp::Ordering::Less)
        {
            return best;
        }
        let r = RayLanes::new(l, ray.origin, ray.dir, ray.t_min);
        let mut t_max = ray.t_max;
        let blocks = &self.blocks;
        let tests = &mut stats.primitive_tests;
        closest_core(
            l,
            &self.nodes,
            &r,
            &mut t_max,
            &mut stats.nodes,
            |leaf, t_max| {
                *tests += 1;
                let b = &blocks[leaf as usize];
                let (mut mask, t) = block_hits(l, b, &r, *t_max);
                while mask != 0 {
                    let i = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if t[i] < *t_max {
                        *t_max = t[i];
                        best = Hit {
                            t: t[i],
                            prim: b.ids[i],
                        };
                    }
                }
            },
        );
        best
    }

    #[inline(always)]
    fn any_one<L: Lanes>(&self, l: L, ray: &TriangleRay, stats: &mut TraversalStats) -> bool {
        if self.blocks.is_empty()
            || ray.t_min.partial_cmp(&ray.t_max) != Some(std::cmp::Ordering::Less)
        {
            return false;
        }
        let r = RayLanes::new(l, ray.origin, ray.dir, ray.t_min);
        let blocks = &self.blocks;
        let tests = &mut stats.primitive_tests;
        any_core(l, &self.nodes, &r, ray.t_max, &mut stats.nodes, |leaf| {
            *tests += 1;
            block_hits(l, &blocks[leaf as usize], &r, ray.t_max).0 != 0
        })
    }
}

/// Möller–Trumbore on eight triangles. The barycentric tests are done on the
/// undivided quantities with the determinant's sign folded in (as Embree does), so the
/// division happens only for blocks where some lane is inside its triangle. Returns the
/// mask of lanes hit with `t_min < t < t_max` and the lanes' `t`.
#[inline(always)]
fn block_hits<L: Lanes>(l: L, b: &TriBlock, r: &RayLanes<L>, t_max: f32) -> (u32, [f32; 8]) {
    let [dx, dy, dz] = r.d;
    let e1 = [l.load(&b.e1[0]), l.load(&b.e1[1]), l.load(&b.e1[2])];
    let e2 = [l.load(&b.e2[0]), l.load(&b.e2[1]), l.load(&b.e2[2])];
    // p = d × e2
    let px = l.mul_sub(dy, e2[2], l.mul(dz, e2[1]));
    let py = l.mul_sub(dz, e2[0], l.mul(dx, e2[2]));
    let pz = l.mul_sub(dx, e2[1], l.mul(dy, e2[0]));
    let det = l.mul_add(e1[0], px, l.mul_add(e1[1], py, l.mul(e1[2], pz)));
    // s = o − v0
    let sx = l.sub(r.o[0], l.load(&b.v0[0]));
    let sy = l.sub(r.o[1], l.load(&b.v0[1]));
    let sz = l.sub(r.o[2], l.load(&b.v0[2]));
    let u = l.xor_sign(l.mul_add(sx, px, l.mul_add(sy, py, l.mul(sz, pz))), det);
    // q = s × e1
    let qx = l.mul_sub(sy, e1[2], l.mul(sz, e1[1]));
    let qy = l.mul_sub(sz, e1[0], l.mul(sx, e1[2]));
    let qz = l.mul_sub(sx, e1[1], l.mul(sy, e1[0]));
    let v = l.xor_sign(l.mul_add(dx, qx, l.mul_add(dy, qy, l.mul(dz, qz))), det);
    let adet = l.abs(det);
    let zero = l.splat(0.0);
    let inside = l.ne(det, zero) & l.le(zero, u) & l.le(zero, v) & l.le(l.add(u, v), adet);
    if inside == 0 {
        return (0, [0.0; 8]);
    }
    let tt = l.xor_sign(
        l.mul_add(e2[0], qx, l.mul_add(e2[1], qy, l.mul(e2[2], qz))),
        det,
    );
    let t = l.div(tt, adet);
    let mask = inside & l.lt(l.splat(r.t_min), t) & l.lt(t, l.splat(t_max));
    (mask, l.store(t))
}
