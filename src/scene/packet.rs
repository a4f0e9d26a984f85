//! The scene's batched queries: up to [`PACKET`] rays at once through the accelerator's
//! batched walks ([`crate::accel::Accel::closest_packet`]: coherent packets and streams
//! through the wide BVH), with the scene's own tests for what the accelerator hands back
//! (shapes, instances, moving items at each ray's time) and for the planes outside it.
//! Each ray's answer is the single-ray query's ([`Scene::intersect`],
//! [`Scene::occluded`]).

use super::Scene;
use crate::accel::TraversalStats;
use crate::accel::wide::{PACKET, Tracing, TriangleRay};
use crate::geometry::ShapeHit;
use crate::math::{Ray, Vec3};

/// The next float above `t > 0` (`f32::next_up`, which needs Rust 1.86); infinity stays.
#[inline]
fn next_up(t: f32) -> f32 {
    debug_assert!(t > 0.0);
    if t.is_finite() {
        f32::from_bits(t.to_bits() + 1)
    } else {
        t
    }
}

/// The lanes of a mask, lowest first.
#[inline]
fn bits(mut mask: u32) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let k = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            k
        })
    })
}

impl Scene {
    /// The closest hits of `rays` (at most [`PACKET`]; ray `k` with `0 < t < t_max[k]`)
    /// into `out`: the primitive and its [`ShapeHit`], or `None`. Each is
    /// [`Scene::intersect`]'s hit for that ray (the same primitive, bit for bit the same
    /// `t`, but for exact ties between primitives), the rule for coincident surfaces
    /// included; the surface data is the caller's to compute (two-phase hits).
    /// `tracing` says how the accelerator walks them (a packet where they are coherent,
    /// else a stream, by default).
    pub fn intersect_packet(
        &self,
        rays: &[Ray],
        t_max: &[f32],
        tracing: Tracing,
        out: &mut [Option<(u32, ShapeHit)>],
        stats: &mut TraversalStats,
    ) {
        let n = rays.len();
        assert!(n <= PACKET && t_max.len() == n && out.len() == n);
        let prims = &self.primitives;
        let mut best: [Option<(u32, ShapeHit)>; PACKET] = [None; PACKET];
        // The planes first, each ray's closest of them bounding its walk: a ray that meets
        // the floor before the bounded items' box does not enter the accelerator. The walk
        // reaches one ulp past the plane, so that the accelerator's item wins an exact tie
        // as in `Scene::intersect` (which tests the planes after it, strictly closer).
        let mut reach = [0.0f32; PACKET];
        for k in 0..n {
            let mut t = t_max[k];
            for (i, p) in prims.iter().enumerate().skip(self.items) {
                stats.primitive_tests += 1;
                if let Some(hit) = p.intersect(&rays[k], t) {
                    t = hit.t;
                    best[k] = Some((i as u32, hit));
                }
            }
            reach[k] = if best[k].is_some() { next_up(t) } else { t };
        }
        // The rays whose reach crosses the items' box, side by side for the accelerator.
        let e = self.entering(rays, &reach[..n]);
        self.closest_entering(rays, &e, tracing, &mut best, stats);
        self.settle(rays, t_max, &best[..n], out, stats);
    }

    /// The accelerator's closest hits of the rays `e` names (of `rays`, each within its
    /// reach), each into `best` of its ray where it is closer than what `best` holds:
    /// the middle of [`Scene::intersect_packet`], for a caller that tested the planes
    /// and culled by the items' box itself (the wavefront, in lanes).
    pub(crate) fn closest_entering(
        &self,
        rays: &[Ray],
        e: &Entering,
        tracing: Tracing,
        best: &mut [Option<(u32, ShapeHit)>; PACKET],
        stats: &mut TraversalStats,
    ) {
        let prims = &self.primitives;
        let Entering { index, tr, n: left } = e;
        let left = *left;
        if left > 0 {
            let mut found = [crate::accel::Closest {
                t: 0.0,
                triangle: None,
            }; PACKET];
            let mut near: [Option<(u32, ShapeHit)>; PACKET] = [None; PACKET];
            let start = self.moving_start;
            self.accel.closest_packet(
                &tr[..left],
                tracing,
                &mut found[..left],
                stats,
                |item, lanes, tm| {
                    let mut closer = 0;
                    let i = item as usize;
                    for j in bits(lanes) {
                        let hit = if i < start {
                            prims[i].intersect(&rays[index[j]], tm[j])
                        } else {
                            self.intersect_moving(i, &rays[index[j]], tm[j])
                        };
                        if let Some(h) = hit {
                            tm[j] = h.t;
                            near[j] = Some((item, h));
                            closer |= 1 << j;
                        }
                    }
                    closer
                },
            );
            for j in 0..left {
                let c = found[j];
                if let Some(h) = c.triangle {
                    // Found by a triangle block: the scalar test's own t, u, v.
                    near[j] = Some((h.item, ShapeHit::barycentric(c.t, h.u, h.v)));
                }
                if near[j].is_some() {
                    best[index[j]] = near[j];
                }
            }
        }
    }

    /// The closest hits `best` of `rays` as [`Scene::intersect`] answers them: none for a
    /// ray that is not finite, and the rule for coincident surfaces.
    pub(crate) fn settle(
        &self,
        rays: &[Ray],
        t_max: &[f32],
        best: &[Option<(u32, ShapeHit)>],
        out: &mut [Option<(u32, ShapeHit)>],
        stats: &mut TraversalStats,
    ) {
        for k in 0..rays.len() {
            let ray = &rays[k];
            out[k] = match best[k] {
                Some(_) if !ray.is_finite() => None,
                Some((i, hit)) if self.near_opaque(i) => Some(
                    self.coincident_hit(ray, i, hit.t, t_max[k], stats)
                        .unwrap_or((i, hit)),
                ),
                b => b,
            };
        }
    }

    /// The rays of `rays` whose stretch `(0, reach[k])` crosses the box of the
    /// accelerator's items (padded, so rounding cannot drop a ray that hits an item), side
    /// by side with their reach, for the accelerator.
    #[inline]
    fn entering(&self, rays: &[Ray], reach: &[f32]) -> Entering {
        let mut e = Entering::new();
        for (k, (ray, &t)) in rays.iter().zip(reach).enumerate() {
            if t > 0.0
                && self
                    .root
                    .hit_interval(ray, ray.dir.recip(), 0.0, t)
                    .is_some()
            {
                e.push(k, ray, t);
            }
        }
        e
    }
}

/// [`Scene::entering`]'s answer: the first `n` of `tr` are the rays that enter the items'
/// box as the accelerator takes them (with their reach as `t_max`); `index` says which
/// of the packet's rays each is (the callbacks read that ray, not a copy).
pub(crate) struct Entering {
    index: [usize; PACKET],
    tr: [TriangleRay; PACKET],
    n: usize,
}

impl Entering {
    pub(crate) fn new() -> Entering {
        Entering {
            index: [0; PACKET],
            tr: [TriangleRay {
                origin: Vec3::ZERO,
                dir: Vec3::ZERO,
                t_min: 0.0,
                t_max: f32::NEG_INFINITY,
            }; PACKET],
            n: 0,
        }
    }

    /// Ray `k` of the packet, `(0, reach)` of it, enters the accelerator.
    #[inline]
    pub(crate) fn push(&mut self, k: usize, ray: &Ray, reach: f32) {
        self.index[self.n] = k;
        self.tr[self.n] = TriangleRay {
            origin: ray.origin,
            dir: ray.dir,
            t_min: 0.0,
            t_max: reach,
        };
        self.n += 1;
    }
}

impl Scene {
    /// Which of `rays` (at most [`PACKET`]; ray `k` with `0 < t < t_max[k]`) something
    /// blocks: bit `k` set as [`Scene::occluded`] answers for `rays[k]`.
    pub fn occluded_packet(
        &self,
        rays: &[Ray],
        t_max: &[f32],
        tracing: Tracing,
        stats: &mut TraversalStats,
    ) -> u32 {
        let n = rays.len();
        assert!(n <= PACKET && t_max.len() == n);
        let prims = &self.primitives;
        let mut blocked = 0u32;
        for (k, ray) in rays.iter().enumerate() {
            for p in &prims[self.items..] {
                stats.primitive_tests += 1;
                if p.intersect(ray, t_max[k]).is_some() {
                    blocked |= 1 << k;
                    break;
                }
            }
        }
        // The rays left whose stretch crosses the items' box, side by side for the
        // accelerator (a blocked ray's reach is empty).
        let mut reach = [0.0f32; PACKET];
        for k in 0..n {
            reach[k] = if blocked >> k & 1 == 0 { t_max[k] } else { 0.0 };
        }
        let e = self.entering(rays, &reach[..n]);
        blocked |= self.any_entering(rays, &e, tracing, stats);
        // Checked only for blocked rays, as in `occluded`.
        self.finite_blocked(rays, blocked)
    }

    /// Which rays `e` names (of `rays`, each within its reach) something in the
    /// accelerator blocks, as bits of their index in `rays`: the middle of
    /// [`Scene::occluded_packet`], for a caller that tested the planes and culled by the
    /// items' box itself.
    pub(crate) fn any_entering(
        &self,
        rays: &[Ray],
        e: &Entering,
        tracing: Tracing,
        stats: &mut TraversalStats,
    ) -> u32 {
        let prims = &self.primitives;
        let Entering { index, tr, n: left } = e;
        let left = *left;
        let mut blocked = 0u32;
        if left > 0 {
            let start = self.moving_start;
            let b = self
                .accel
                .any_packet(&tr[..left], tracing, stats, |item, lanes, tm| {
                    let i = item as usize;
                    let mut hit = 0;
                    for j in bits(lanes) {
                        let blocks = if i < start {
                            prims[i].intersect(&rays[index[j]], tm[j]).is_some()
                        } else {
                            self.intersect_moving(i, &rays[index[j]], tm[j]).is_some()
                        };
                        hit |= (blocks as u32) << j;
                    }
                    hit
                });
            for j in bits(b) {
                blocked |= 1 << index[j];
            }
        }
        blocked
    }

    /// `blocked` less the rays of `rays` that are not finite (nothing blocks them, as in
    /// [`Scene::occluded`], which checks only blocked rays).
    pub(crate) fn finite_blocked(&self, rays: &[Ray], mut blocked: u32) -> u32 {
        for k in bits(blocked) {
            if !rays[k].is_finite() {
                blocked &= !(1 << k);
            }
        }
        blocked
    }
}
