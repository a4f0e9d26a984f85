//! [`TriangleBvh`]: the wide BVH over a triangle soup with the triangles in the leaves.
//! Each leaf is one [`TriBlock`] of up to eight triangles (corner and two edges, as
//! structure of arrays) tested eight at a time by Möller–Trumbore without a division
//! until some lane passes the edge tests.

use super::lanes::{Lanes, Portable};
use super::traverse::{RayLanes, any_core, closest_core};
use super::{MAX_LEAF, Node8, build};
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

/// A wide BVH over triangles, with their data in its leaves.
#[derive(Clone, Debug)]
pub struct TriangleBvh {
    nodes: Vec<Node8>,
    blocks: Vec<TriBlock>,
    triangles: usize,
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
        Self {
            nodes: c.nodes,
            blocks,
            triangles: triangles.len(),
        }
    }

    /// Bytes held: nodes and triangle blocks.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node8>()
            + self.blocks.len() * std::mem::size_of::<TriBlock>()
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
    pub fn closest_batch(&self, rays: &[TriangleRay], out: &mut [Hit], portable: bool) {
        assert_eq!(rays.len(), out.len(), "one hit per ray");
        const CHUNK: usize = 1024;
        rays.par_chunks(CHUNK)
            .zip(out.par_chunks_mut(CHUNK))
            .for_each(|(r, o)| self.closest_chunk(r, o, portable));
    }

    /// Any-hit answers of `rays` into `out`, in parallel.
    pub fn any_batch(&self, rays: &[TriangleRay], out: &mut [bool], portable: bool) {
        assert_eq!(rays.len(), out.len(), "one answer per ray");
        const CHUNK: usize = 1024;
        rays.par_chunks(CHUNK)
            .zip(out.par_chunks_mut(CHUNK))
            .for_each(|(r, o)| self.any_chunk(r, o, portable));
    }

    /// Closest hits on the calling thread.
    pub fn closest_chunk(&self, rays: &[TriangleRay], out: &mut [Hit], portable: bool) {
        #[cfg(target_arch = "x86_64")]
        if !portable && let Some(l) = super::lanes::Avx2::detect() {
            // SAFETY: `detect` found AVX2 and FMA, the features `closest_avx2` is built for.
            unsafe { self.closest_avx2(l, rays, out) };
            return;
        }
        let _ = portable;
        self.closest_lanes(Portable, rays, out);
    }

    /// Any-hit answers on the calling thread.
    pub fn any_chunk(&self, rays: &[TriangleRay], out: &mut [bool], portable: bool) {
        #[cfg(target_arch = "x86_64")]
        if !portable && let Some(l) = super::lanes::Avx2::detect() {
            // SAFETY: `detect` found AVX2 and FMA, the features `any_avx2` is built for.
            unsafe { self.any_avx2(l, rays, out) };
            return;
        }
        let _ = portable;
        self.any_lanes(Portable, rays, out);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn closest_avx2(&self, l: super::lanes::Avx2, rays: &[TriangleRay], out: &mut [Hit]) {
        self.closest_lanes(l, rays, out);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn any_avx2(&self, l: super::lanes::Avx2, rays: &[TriangleRay], out: &mut [bool]) {
        self.any_lanes(l, rays, out);
    }

    /// Nodes visited and leaf blocks tested by `rays` (closest hit, then any hit), on
    /// the portable lanes: the work per ray, which does not depend on timing noise.
    pub fn count_work(&self, rays: &[TriangleRay]) -> (TraversalStats, TraversalStats) {
        let (mut c, mut a) = (TraversalStats::default(), TraversalStats::default());
        for ray in rays {
            self.closest_one(Portable, ray, &mut c);
            self.any_one(Portable, ray, &mut a);
        }
        (c, a)
    }

    #[inline(always)]
    fn closest_lanes<L: Lanes>(&self, l: L, rays: &[TriangleRay], out: &mut [Hit]) {
        let mut unused = TraversalStats::default();
        for (ray, hit) in rays.iter().zip(out.iter_mut()) {
            *hit = self.closest_one(l, ray, &mut unused);
        }
    }

    #[inline(always)]
    fn any_lanes<L: Lanes>(&self, l: L, rays: &[TriangleRay], out: &mut [bool]) {
        let mut unused = TraversalStats::default();
        for (ray, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.any_one(l, ray, &mut unused);
        }
    }

    #[inline(always)]
    fn closest_one<L: Lanes>(&self, l: L, ray: &TriangleRay, stats: &mut TraversalStats) -> Hit {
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
