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

/// The accelerator's view of `rays` (at most [`PACKET`]), each with its extent.
#[inline]
fn packet_rays(rays: &[Ray], t_max: &[f32]) -> [TriangleRay; PACKET] {
    let mut out = [TriangleRay {
        origin: Vec3::ZERO,
        dir: Vec3::ZERO,
        t_min: 0.0,
        t_max: f32::NEG_INFINITY,
    }; PACKET];
    for ((o, r), &t) in out.iter_mut().zip(rays).zip(t_max) {
        *o = TriangleRay {
            origin: r.origin,
            dir: r.dir,
            t_min: 0.0,
            t_max: t,
        };
    }
    out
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
        let tr = packet_rays(rays, t_max);
        let mut best: [Option<(u32, ShapeHit)>; PACKET] = [None; PACKET];
        let mut found = [crate::accel::Closest {
            t: 0.0,
            triangle: None,
        }; PACKET];
        let prims = &self.primitives;
        let start = self.moving_start;
        self.accel.closest_packet(
            &tr[..n],
            tracing,
            &mut found[..n],
            stats,
            |item, lanes, tm| {
                let mut closer = 0;
                let i = item as usize;
                for k in bits(lanes) {
                    let hit = if i < start {
                        prims[i].intersect(&rays[k], tm[k])
                    } else {
                        self.intersect_moving(i, &rays[k], tm[k])
                    };
                    if let Some(h) = hit {
                        tm[k] = h.t;
                        best[k] = Some((item, h));
                        closer |= 1 << k;
                    }
                }
                closer
            },
        );
        for k in 0..n {
            let c = found[k];
            if let Some(h) = c.triangle {
                // Found by a triangle block: the scalar test's own t, u, v.
                best[k] = Some((h.item, ShapeHit::barycentric(c.t, h.u, h.v)));
            }
            let ray = &rays[k];
            let mut t = c.t;
            for (i, p) in prims.iter().enumerate().skip(self.items) {
                stats.primitive_tests += 1;
                if let Some(hit) = p.intersect(ray, t) {
                    t = hit.t;
                    best[k] = Some((i as u32, hit));
                }
            }
            out[k] = match best[k] {
                Some(_) if !ray.is_finite() => None,
                Some((i, hit)) if self.is_transparent(i) => Some(
                    self.coincident_hit(ray, i, hit.t, t_max[k], stats)
                        .unwrap_or((i, hit)),
                ),
                b => b,
            };
        }
    }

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
        // The rays left, side by side, for the accelerator.
        let mut index = [0usize; PACKET];
        let mut left = 0;
        for k in 0..n {
            if blocked >> k & 1 == 0 {
                index[left] = k;
                left += 1;
            }
        }
        if left > 0 {
            let mut r = [Ray::new(Vec3::ZERO, Vec3::ZERO); PACKET];
            let mut tm = [0.0f32; PACKET];
            for j in 0..left {
                r[j] = rays[index[j]];
                tm[j] = t_max[index[j]];
            }
            let tr = packet_rays(&r[..left], &tm[..left]);
            let start = self.moving_start;
            let r = &r;
            let b = self
                .accel
                .any_packet(&tr[..left], tracing, stats, |item, lanes, tm| {
                    let i = item as usize;
                    let mut hit = 0;
                    for j in bits(lanes) {
                        let blocks = if i < start {
                            prims[i].intersect(&r[j], tm[j]).is_some()
                        } else {
                            self.intersect_moving(i, &r[j], tm[j]).is_some()
                        };
                        hit |= (blocks as u32) << j;
                    }
                    hit
                });
            for j in bits(b) {
                blocked |= 1 << index[j];
            }
        }
        // Checked only for blocked rays, as in `occluded`.
        for k in bits(blocked) {
            if !rays[k].is_finite() {
                blocked &= !(1 << k);
            }
        }
        blocked
    }
}
