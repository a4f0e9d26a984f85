//! Batched queries of the scene's wide BVH ([`WideBvh::closest_packet`],
//! [`WideBvh::any_packet`]): up to [`PACKET`] rays at once, walked the ways
//! [`super::TriangleBvh`]'s batches walk them (`whitted bench rays`), over the same
//! kernels: a coherent packet (neighbouring camera rays, shadow rays of neighbouring
//! points) walks the tree once with the interval node test of `packet.rs`, its rays
//! testing each leaf's box eight at a time and then the leaf's triangle block on their
//! own; other rays go as a stream, each its own walk, stepped in turn so that their cache
//! misses overlap (`triangles.rs`'s `stream`). A leaf's items that are not block
//! triangles are handed to the caller's callback with the mask of the rays that reach
//! them, so a scene can test an instance or a moving item for several rays at once or
//! lane by lane. Each ray's answer is what [`WideBvh`]'s single-ray query gives: the
//! same closest `t`, from the same item but for exact ties between items.

use super::block::block_hits;
use super::packet::{PACKET, PacketLanes, packet_bounds};
use super::rays::{Tracing, TriangleRay};
use super::traverse::{
    AnyStack, AnyStep, AnyWalk, ClosestWalk, MaskedRows, Stack, any_core, closest_core, new_stack,
};
use super::triangles::{STREAM, packet_rays, stream};
use super::{EMPTY_SLOT, LEAF_BIT, Node8, WideBvh};
use crate::accel::{Accelerator, Closest, TraversalStats, TriangleHit};
use crate::math::{Ray, Vec3};
use crate::simd::{Cpu, Isa, Kernel};

/// The lanes of a mask, lowest first.
#[inline(always)]
fn bits(mut mask: u32) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let k = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            k
        })
    })
}

/// Each leaf's padded box (`min x, max x, min y, …`), by leaf index: what the node slot
/// that names the leaf holds, for the packets' per-ray leaf test.
pub(super) fn leaf_boxes(nodes: &[Node8], leaves: usize) -> Vec<[f32; 6]> {
    let mut boxes = vec![[0.0; 6]; leaves];
    for n in nodes {
        for (slot, &c) in n.child.iter().enumerate() {
            if c != EMPTY_SLOT && c & LEAF_BIT != 0 {
                boxes[(c & !LEAF_BIT) as usize] = std::array::from_fn(|row| n.bounds[row][slot]);
            }
        }
    }
    boxes
}

impl WideBvh {
    /// Closest hits of `rays` (at most [`PACKET`], each with `t_min = 0`) into `out`
    /// (one each), walked as `tracing` says: [`Tracing::Auto`] as one packet when the
    /// rays are coherent, else as a stream; [`Tracing::Packets`] as a packet when
    /// coherent, else one by one; [`Tracing::Stream`]; [`Tracing::Single`]. Each answer
    /// is [`Accelerator::closest`]'s for that ray (`t` is the ray's `t_max` when nothing
    /// is hit; a ray that is not traceable hits nothing). `test(item, lanes, t_max)`
    /// tests a callback item against the rays of the mask `lanes` (bit `k`: `rays[k]`),
    /// narrows their `t_max[k]` to the hits it finds and returns the mask of those it
    /// narrowed; with `triangle: None` a ray's closest hit is the last the callback
    /// reported for it.
    pub fn closest_packet<F>(
        &self,
        rays: &[TriangleRay],
        tracing: Tracing,
        out: &mut [Closest],
        stats: &mut TraversalStats,
        test: F,
    ) where
        F: FnMut(u32, u32, &mut [f32; PACKET]) -> u32,
    {
        self.closest_packet_on(false, rays, tracing, out, stats, test);
    }

    /// Any-hit answers of `rays` as [`Self::closest_packet`] walks them: bit `k` of the
    /// result is set when something lies on `rays[k]` before its `t_max`.
    /// `test(item, lanes, t_max)` returns the rays of `lanes` the item blocks.
    pub fn any_packet<F>(
        &self,
        rays: &[TriangleRay],
        tracing: Tracing,
        stats: &mut TraversalStats,
        test: F,
    ) -> u32
    where
        F: FnMut(u32, u32, &[f32; PACKET]) -> u32,
    {
        self.any_packet_on(false, rays, tracing, stats, test)
    }

    /// [`Self::closest_packet`], on the portable lanes when `portable` (for tests that
    /// compare the lane kinds).
    pub fn closest_packet_on<F>(
        &self,
        portable: bool,
        rays: &[TriangleRay],
        tracing: Tracing,
        out: &mut [Closest],
        stats: &mut TraversalStats,
        mut test: F,
    ) where
        F: FnMut(u32, u32, &mut [f32; PACKET]) -> u32,
    {
        assert!(rays.len() <= PACKET && out.len() == rays.len());
        debug_assert!(rays.iter().all(|r| r.t_min == 0.0));
        for (o, r) in out.iter_mut().zip(rays) {
            *o = Closest {
                t: r.t_max,
                triangle: None,
            };
        }
        if self.leaves.is_empty() {
            return;
        }
        if self.small.is_some() {
            // The binary tree answers (see `small`): ray by ray.
            for (k, (r, o)) in rays.iter().zip(out.iter_mut()).enumerate() {
                *o = closest_lane(self, k, r, stats, &mut test);
            }
            return;
        }
        let cpu = if portable { Cpu::PORTABLE } else { self.cpu };
        cpu.run(ClosestPacket {
            bvh: self,
            rays,
            tracing,
            out,
            stats,
            test: &mut test,
        });
    }

    /// [`Self::any_packet`], on the portable lanes when `portable`.
    pub fn any_packet_on<F>(
        &self,
        portable: bool,
        rays: &[TriangleRay],
        tracing: Tracing,
        stats: &mut TraversalStats,
        mut test: F,
    ) -> u32
    where
        F: FnMut(u32, u32, &[f32; PACKET]) -> u32,
    {
        assert!(rays.len() <= PACKET);
        debug_assert!(rays.iter().all(|r| r.t_min == 0.0));
        if self.leaves.is_empty() {
            return 0;
        }
        if self.small.is_some() {
            let mut blocked = 0;
            for (k, r) in rays.iter().enumerate() {
                blocked |= (any_lane(self, k, r, stats, &mut test) as u32) << k;
            }
            return blocked;
        }
        let cpu = if portable { Cpu::PORTABLE } else { self.cpu };
        cpu.run(AnyPacket {
            bvh: self,
            rays,
            tracing,
            stats,
            test: &mut test,
        })
    }

    /// The packet node test for `rays` when they are coherent (as `TriangleBvh`'s).
    #[inline(always)]
    fn packet_of<L: Isa>(&self, l: L, rays: &[TriangleRay]) -> Option<PacketLanes<L>> {
        if rays.len() < 4 {
            return None;
        }
        let mut origins = [Vec3::ZERO; PACKET];
        let mut dirs = [Vec3::ZERO; PACKET];
        for (k, r) in rays.iter().enumerate() {
            if !r.traceable() {
                return None;
            }
            origins[k] = r.origin;
            dirs[k] = r.dir;
        }
        let n = rays.len();
        packet_bounds(l, &origins[..n], &dirs[..n], 0.0, self.origin_tolerance)
    }

    /// Where leaf `leaf`'s record lies, for the walks' prefetch (any index gives an
    /// address; none is read).
    #[inline(always)]
    fn leaf_record(&self, leaf: u32) -> *const i8 {
        self.leaves.as_ptr().wrapping_add(leaf as usize).cast()
    }

    #[inline(always)]
    fn closest_packet_with<L: Isa, F>(
        &self,
        l: L,
        rays: &[TriangleRay],
        tracing: Tracing,
        out: &mut [Closest],
        stats: &mut TraversalStats,
        test: &mut F,
    ) where
        F: FnMut(u32, u32, &mut [f32; PACKET]) -> u32,
    {
        if matches!(tracing, Tracing::Auto | Tracing::Packets)
            && let Some(p) = self.packet_of(l, rays)
        {
            return self.closest_coherent(l, &p, rays, out, stats, test);
        }
        match tracing {
            Tracing::Single | Tracing::Packets => {
                for (k, (r, o)) in rays.iter().zip(out.iter_mut()).enumerate() {
                    *o = closest_lane(self, k, r, stats, test);
                }
            }
            Tracing::Stream | Tracing::Auto => self.closest_stream(l, rays, out, stats, test),
        }
    }

    #[inline(always)]
    fn any_packet_with<L: Isa, F>(
        &self,
        l: L,
        rays: &[TriangleRay],
        tracing: Tracing,
        stats: &mut TraversalStats,
        test: &mut F,
    ) -> u32
    where
        F: FnMut(u32, u32, &[f32; PACKET]) -> u32,
    {
        if matches!(tracing, Tracing::Auto | Tracing::Packets)
            && let Some(p) = self.packet_of(l, rays)
        {
            return self.any_coherent(l, &p, rays, stats, test);
        }
        match tracing {
            Tracing::Single | Tracing::Packets => {
                let mut blocked = 0;
                for (k, r) in rays.iter().enumerate() {
                    blocked |= (any_lane(self, k, r, stats, test) as u32) << k;
                }
                blocked
            }
            Tracing::Stream | Tracing::Auto => self.any_stream(l, rays, stats, test),
        }
    }

    /// A coherent packet's closest hits (`TriangleBvh::closest_packet`'s walk, with the
    /// leaves' callback items).
    #[inline(always)]
    fn closest_coherent<L: Isa, F>(
        &self,
        l: L,
        p: &PacketLanes<L>,
        rays: &[TriangleRay],
        out: &mut [Closest],
        stats: &mut TraversalStats,
        test: &mut F,
    ) where
        F: FnMut(u32, u32, &mut [f32; PACKET]) -> u32,
    {
        let n = rays.len();
        let (pr, single) = packet_rays(l, rays, p.near());
        // Lanes past the packet's rays have an empty extent.
        let mut t_max = [f32::NEG_INFINITY; PACKET];
        for k in 0..n {
            t_max[k] = rays[k].t_max;
        }
        let mut packet_max = t_max[..n].iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b));
        let boxes = self.leaf_boxes();
        let (items, leaves, blocks) = (&self.items, &self.leaves, self.blocks.view());
        let tests = &mut stats.primitive_tests;
        closest_core::<true, _, _, _>(
            l,
            &self.nodes,
            p,
            &mut packet_max,
            &mut stats.nodes,
            #[inline(always)]
            |leaf, pm| {
                let lf = leaves[leaf as usize];
                let enter = pr.enter(l, &boxes[leaf as usize], &t_max);
                let mut closer = false;
                if lf.lanes != 0 {
                    let b = blocks.block(lf.block as usize, lf.lanes as usize);
                    for k in bits(enter) {
                        *tests += lf.lanes as u64;
                        let h = block_hits(l, b, &single[k], t_max[k]);
                        h.each_closer(&mut t_max[k], |i| {
                            out[k].triangle = Some(TriangleHit {
                                item: b.id(i),
                                u: h.u[i],
                                v: h.v[i],
                            });
                            closer = true;
                        });
                    }
                }
                if enter != 0 {
                    for &item in &items[lf.first as usize..(lf.first + lf.count) as usize] {
                        *tests += enter.count_ones() as u64;
                        let c = test(item, enter, &mut t_max);
                        for k in bits(c) {
                            out[k].triangle = None;
                            closer = true;
                        }
                    }
                }
                if closer {
                    *pm = t_max.iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b));
                }
            },
            |leaf| self.leaf_record(leaf),
        );
        for (o, &t) in out.iter_mut().zip(&t_max) {
            o.t = t;
        }
    }

    /// A coherent packet's any-hit answers, as [`Self::closest_coherent`].
    #[inline(always)]
    fn any_coherent<L: Isa, F>(
        &self,
        l: L,
        p: &PacketLanes<L>,
        rays: &[TriangleRay],
        stats: &mut TraversalStats,
        test: &mut F,
    ) -> u32
    where
        F: FnMut(u32, u32, &[f32; PACKET]) -> u32,
    {
        let n = rays.len();
        let (pr, single) = packet_rays(l, rays, p.near());
        // Lanes past the packet's rays, and rays found blocked, have an empty extent.
        let mut t_max = [f32::NEG_INFINITY; PACKET];
        for k in 0..n {
            t_max[k] = rays[k].t_max;
        }
        let packet_max = rays.iter().fold(f32::NEG_INFINITY, |a, r| a.max(r.t_max));
        let all = (1u32 << n) - 1;
        let mut blocked = 0u32;
        let boxes = self.leaf_boxes();
        let (items, leaves, blocks) = (&self.items, &self.leaves, self.blocks.view());
        let tests = &mut stats.primitive_tests;
        any_core::<true, _, _, _>(
            l,
            &self.nodes,
            p,
            packet_max,
            &mut stats.nodes,
            #[inline(always)]
            |leaf| {
                let lf = leaves[leaf as usize];
                let mut enter = pr.enter(l, &boxes[leaf as usize], &t_max);
                if lf.lanes != 0 {
                    let b = blocks.block(lf.block as usize, lf.lanes as usize);
                    for k in bits(enter) {
                        *tests += lf.lanes as u64;
                        if block_hits(l, b, &single[k], t_max[k]).mask != 0 {
                            blocked |= 1 << k;
                            t_max[k] = f32::NEG_INFINITY;
                        }
                    }
                }
                enter &= !blocked;
                for &item in &items[lf.first as usize..(lf.first + lf.count) as usize] {
                    if enter == 0 {
                        break;
                    }
                    *tests += enter.count_ones() as u64;
                    let b = test(item, enter, &t_max) & enter;
                    for k in bits(b) {
                        t_max[k] = f32::NEG_INFINITY;
                    }
                    blocked |= b;
                    enter &= !b;
                }
                blocked == all
            },
            |leaf| self.leaf_record(leaf),
        );
        blocked
    }

    /// Closest hits of `rays` as a stream, each ray's walk that of the single-ray query.
    #[inline(always)]
    fn closest_stream<L: Isa, F>(
        &self,
        l: L,
        rays: &[TriangleRay],
        out: &mut [Closest],
        stats: &mut TraversalStats,
        test: &mut F,
    ) where
        F: FnMut(u32, u32, &mut [f32; PACKET]) -> u32,
    {
        let mut stacks: [Stack; STREAM] = [new_stack(); STREAM];
        let mut walks = stacks.each_mut().map(|s| ClosestWalk::new(s, 0.0));
        let mut visited = 0u64;
        let (items, leaves, blocks) = (&self.items, &self.leaves, self.blocks.view());
        let nodes: &[Node8] = &self.nodes;
        let tests = &mut stats.primitive_tests;
        let none: Option<TriangleHit> = None;
        stream(l, rays, none, &mut walks, out, |s, walk| {
            let k = s.index;
            let more = walk.step::<true, _, _>(
                l,
                nodes,
                &MaskedRows(&s.ray),
                &mut visited,
                &mut |leaf, t_max| {
                    let lf = leaves[leaf as usize];
                    if lf.lanes != 0 {
                        *tests += lf.lanes as u64;
                        let b = blocks.block(lf.block as usize, lf.lanes as usize);
                        let h = block_hits(l, b, &s.ray, *t_max);
                        h.each_closer(t_max, |i| {
                            s.state = Some(TriangleHit {
                                item: b.id(i),
                                u: h.u[i],
                                v: h.v[i],
                            });
                        });
                    }
                    if lf.count != 0 {
                        let mut tm = [f32::NEG_INFINITY; PACKET];
                        tm[k] = *t_max;
                        for &item in &items[lf.first as usize..(lf.first + lf.count) as usize] {
                            *tests += 1;
                            if test(item, 1 << k, &mut tm) & 1 << k != 0 {
                                s.state = None;
                            }
                        }
                        *t_max = tm[k];
                    }
                },
                |leaf| self.leaf_record(leaf),
            );
            (!more).then_some(Closest {
                t: walk.t_max,
                triangle: s.state,
            })
        });
        stats.nodes += visited;
    }

    /// Any-hit answers of `rays` as a stream.
    #[inline(always)]
    fn any_stream<L: Isa, F>(
        &self,
        l: L,
        rays: &[TriangleRay],
        stats: &mut TraversalStats,
        test: &mut F,
    ) -> u32
    where
        F: FnMut(u32, u32, &[f32; PACKET]) -> u32,
    {
        let mut stacks: [AnyStack; STREAM] = [new_stack(); STREAM];
        let mut walks = stacks.each_mut().map(|s| AnyWalk::new(s, 0.0));
        let mut visited = 0u64;
        let (items, leaves, blocks) = (&self.items, &self.leaves, self.blocks.view());
        let nodes: &[Node8] = &self.nodes;
        let tests = &mut stats.primitive_tests;
        let mut out = [false; PACKET];
        stream(l, rays, (), &mut walks, &mut out, |s, walk| {
            let (k, t_max) = (s.index, walk.t_max);
            let step = walk.step::<true, _, _>(
                l,
                nodes,
                &MaskedRows(&s.ray),
                &mut visited,
                &mut |leaf| {
                    let lf = leaves[leaf as usize];
                    if lf.lanes != 0 {
                        *tests += lf.lanes as u64;
                        let b = blocks.block(lf.block as usize, lf.lanes as usize);
                        if block_hits(l, b, &s.ray, t_max).mask != 0 {
                            return true;
                        }
                    }
                    if lf.count != 0 {
                        let mut tm = [f32::NEG_INFINITY; PACKET];
                        tm[k] = t_max;
                        for &item in &items[lf.first as usize..(lf.first + lf.count) as usize] {
                            *tests += 1;
                            if test(item, 1 << k, &tm) & 1 << k != 0 {
                                return true;
                            }
                        }
                    }
                    false
                },
                |leaf| self.leaf_record(leaf),
            );
            (step != AnyStep::More).then_some(step == AnyStep::Blocked)
        });
        stats.nodes += visited;
        out.iter()
            .enumerate()
            .fold(0, |m, (k, &b)| m | (b as u32) << k)
    }
}

/// [`WideBvh::closest_packet`] on the lanes [`Cpu::run`] picks.
struct ClosestPacket<'a, F> {
    bvh: &'a WideBvh,
    rays: &'a [TriangleRay],
    tracing: Tracing,
    out: &'a mut [Closest],
    stats: &'a mut TraversalStats,
    test: &'a mut F,
}

impl<F: FnMut(u32, u32, &mut [f32; PACKET]) -> u32> Kernel for ClosestPacket<'_, F> {
    type Output = ();
    #[inline(always)]
    fn run<S: Isa>(self, l: S) {
        let b = self.bvh;
        b.closest_packet_with(l, self.rays, self.tracing, self.out, self.stats, self.test);
    }
}

/// [`WideBvh::any_packet`] on the lanes [`Cpu::run`] picks.
struct AnyPacket<'a, F> {
    bvh: &'a WideBvh,
    rays: &'a [TriangleRay],
    tracing: Tracing,
    stats: &'a mut TraversalStats,
    test: &'a mut F,
}

impl<F: FnMut(u32, u32, &[f32; PACKET]) -> u32> Kernel for AnyPacket<'_, F> {
    type Output = u32;
    #[inline(always)]
    fn run<S: Isa>(self, l: S) -> u32 {
        let b = self.bvh;
        b.any_packet_with(l, self.rays, self.tracing, self.stats, self.test)
    }
}

/// The single-ray queries of an accelerator, for answering a batch ray by ray.
pub(crate) trait OneRay {
    fn one_closest<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, test: F) -> Closest
    where
        F: FnMut(u32, f32) -> Option<f32>;
    fn one_any<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, test: F) -> bool
    where
        F: FnMut(u32, f32) -> bool;
}

impl OneRay for WideBvh {
    #[inline(always)]
    fn one_closest<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, test: F) -> Closest
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        Accelerator::closest(self, ray, t_max, stats, test)
    }
    #[inline(always)]
    fn one_any<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, test: F) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        Accelerator::any(self, ray, t_max, stats, test)
    }
}

/// Ray `k`'s closest hit by the single-ray query of `accel`, its items through `test`.
#[inline(always)]
pub(crate) fn closest_lane<A: OneRay, F>(
    accel: &A,
    k: usize,
    r: &TriangleRay,
    stats: &mut TraversalStats,
    test: &mut F,
) -> Closest
where
    F: FnMut(u32, u32, &mut [f32; PACKET]) -> u32,
{
    if !r.traceable() {
        return Closest {
            t: r.t_max,
            triangle: None,
        };
    }
    let mut tm = [f32::NEG_INFINITY; PACKET];
    accel.one_closest(&Ray::new(r.origin, r.dir), r.t_max, stats, |item, t_max| {
        tm[k] = t_max;
        (test(item, 1 << k, &mut tm) & 1 << k != 0).then_some(tm[k])
    })
}

/// Ray `k`'s any-hit answer by the single-ray query of `accel`.
#[inline(always)]
pub(crate) fn any_lane<A: OneRay, F>(
    accel: &A,
    k: usize,
    r: &TriangleRay,
    stats: &mut TraversalStats,
    test: &mut F,
) -> bool
where
    F: FnMut(u32, u32, &[f32; PACKET]) -> u32,
{
    if !r.traceable() {
        return false;
    }
    let mut tm = [f32::NEG_INFINITY; PACKET];
    accel.one_any(&Ray::new(r.origin, r.dir), r.t_max, stats, |item, t_max| {
        tm[k] = t_max;
        test(item, 1 << k, &tm) & 1 << k != 0
    })
}
