//! [`TriangleBvh`]: the wide BVH over a triangle soup with the triangles in the leaves.
//! Each leaf is one packed block of one to eight triangles (40 bytes a triangle, see
//! `block.rs`) tested eight lanes at a time by the kernel the scene's `bvh` accelerator
//! uses for its triangle leaves (so hits are those of the scalar triangle test, bit for
//! bit).
//!
//! A leaf's child reference in its node is the block itself, so reaching a leaf loads no
//! table: `LEAF_BIT | (n − 1) << 28 | first`, where the block holds `n` triangles starting
//! at triangle `first` of the block store (its words at `10 · first`). `first` has 28
//! bits, hence [`MAX_TRIANGLES`]; the empty slot `u32::MAX` would read as `n = 8` at
//! `first = 2^28 − 1`, which no block reaches below that count.

use super::block::{Block, BlockStore, BlockTriangle, Blocks, WORDS, block_hits, pack};
use super::order::{Answer, Scratch, sorting_pays};
use super::packet::{PACKET, PacketRays, packet_bounds};
use super::pages::Pages;
use super::plan::Planner;
use super::rays::{CHUNK, Hit, Tracing, TriangleRay};
use super::traverse::{
    AnyStack, AnyStep, AnyWalk, ClosestWalk, MaskedRows, RayLanes, Stack, Walk, any_core,
    closest_core, new_stack,
};
use super::{EMPTY_SLOT, LEAF_BIT, MAX_LEAF, Node8, build, safe_recip};
use crate::accel::TraversalStats;
use crate::math::{Aabb, Vec3};
use crate::simd::{Cpu, Isa, Kernel, LaneKind, Portable};
use rayon::prelude::*;
use std::sync::{Mutex, OnceLock, PoisonError};
use std::time::Instant;

/// A ray being traced by a batch query: its lanes, its answer so far (a hit; nothing for
/// any-hit, whose walk ends at the first), and where the answer goes.
pub(super) struct Live<L: Isa, S> {
    pub(super) ray: RayLanes<L>,
    pub(super) state: S,
    pub(super) index: usize,
}

impl<L: Isa, S> Live<L, S> {
    #[inline(always)]
    fn new(l: L, rays: &[TriangleRay], index: usize, state: S) -> Self {
        let r = &rays[index];
        Self {
            ray: RayLanes::new(l, r.origin, r.dir, r.t_min),
            state,
            index,
        }
    }
}

/// The loop of a stream ([`TriangleBvh::closest_stream`]): the traceable rays of `rays`
/// are walked [`STREAM`] at a time, one `turn` (a step of its walk) each in turn; `turn`
/// gives a ray's answer when its walk is over, which goes to `out` at the ray's index,
/// and its slot takes the next ray (the others' answers stay as they are). The rays in
/// flight are the first `n` slots, so that the loop tests no slot for a ray: once no
/// ray is left to start, a finished slot is swapped with the last in flight.
#[inline(always)]
pub(super) fn stream<L: Isa, S: Copy, E, A>(
    l: L,
    rays: &[TriangleRay],
    state: S,
    walks: &mut [Walk<'_, E>; STREAM],
    out: &mut [A],
    mut turn: impl FnMut(&mut Live<L, S>, &mut Walk<'_, E>) -> Option<A>,
) {
    if rays.is_empty() {
        return;
    }
    let (mut next, mut n) = (0, 0);
    // Slots past the rays in flight hold the first ray, never walked.
    let mut live: [Live<L, S>; STREAM] = std::array::from_fn(|i| {
        let k = next_traceable(rays, &mut next);
        n += k.is_some() as usize;
        walks[i].restart(k.map_or(0.0, |k| rays[k].t_max));
        Live::new(l, rays, k.unwrap_or(0), state)
    });
    let mut i = 0;
    while n > 0 {
        if i >= n {
            i = 0;
        }
        let (s, walk) = (&mut live[i], &mut walks[i]);
        let Some(answer) = turn(s, walk) else {
            i += 1;
            continue;
        };
        out[s.index] = answer;
        if let Some(k) = next_traceable(rays, &mut next) {
            *s = Live::new(l, rays, k, state);
            walk.restart(rays[k].t_max);
            i += 1;
        } else {
            n -= 1;
            live.swap(i, n);
            walks.swap(i, n);
        }
    }
}

/// The index of the first traceable ray of `rays[*next..]`, with `*next` moved past it.
#[inline(always)]
fn next_traceable(rays: &[TriangleRay], next: &mut usize) -> Option<usize> {
    while let Some(r) = rays.get(*next) {
        *next += 1;
        if r.traceable() {
            return Some(*next - 1);
        }
    }
    None
}

/// Consecutive rays whose directions are closer than about 1.8° (this is the cosine's
/// square) and whose origins lie close together count as coherent (see
/// [`TriangleBvh::closest_batch`]).
const COHERENT_COS2: f32 = 0.999;
/// Pairs of consecutive rays [`TriangleBvh::coherent`] looks at.
const COHERENCE_SAMPLES: usize = 64;

/// A packet's rays in lanes for the leaf-box test, and each ray prepared for the block
/// kernel (once per packet, not at every leaf).
#[inline(always)]
pub(super) fn packet_rays<L: Isa>(
    l: L,
    rays: &[TriangleRay],
    near: [usize; 3],
) -> (PacketRays<L>, [RayLanes<L>; PACKET]) {
    let n = rays.len();
    let mut o = [Vec3::ZERO; PACKET];
    let mut inv = [Vec3::ZERO; PACKET];
    let mut t_min = [0.0f32; PACKET];
    for (k, r) in rays.iter().enumerate() {
        o[k] = r.origin;
        inv[k] = safe_recip(r.dir);
        t_min[k] = r.t_min;
    }
    // A loop, not `array::from_fn`: LLVM left that closure out of line, with calls for
    // the intrinsics in it. Lanes past `n` copy ray 0 and are never used.
    let first = RayLanes::new(l, rays[0].origin, rays[0].dir, rays[0].t_min);
    let mut single = [first; PACKET];
    for (s, r) in single.iter_mut().zip(rays).skip(1) {
        *s = RayLanes::new(l, r.origin, r.dir, r.t_min);
    }
    (
        PacketRays::new(l, &o[..n], &inv[..n], &t_min[..n], near),
        single,
    )
}

/// Rays a thread's batch query walks in turn (see [`TriangleBvh::closest_batch`]). On
/// bunny_sub4 (940k triangles, a 60 MB tree), one thread, closest hits in Mrays/s for 8,
/// 16, 24 and 32 rays: incoherent 3.05, 5.16, 5.14, 4.78; shadow 1.80, 1.86, 2.03, 2.01.
/// On bunny_sub2 (4 MB) it hardly matters: 6.0-6.1 incoherent. With the leaner loop of
/// [`stream`], 32 rays ran 0.86x as fast as 16 on bunny_sub4's incoherent rays (closest
/// and any hit, 2 threads, six pairs), and 24 within the noise (0.97x / 1.09x).
pub const STREAM: usize = 16;

/// How [`TriangleBvh`]'s batch queries trace.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraceOptions {
    /// The portable lanes even where AVX2 is available.
    pub portable: bool,
    /// How the rays are walked (see [`Tracing`]).
    pub tracing: Tracing,
    /// Trace a batch in the given order, even where sorting it would pay (see
    /// [`TriangleBvh::batch_order`]).
    pub keep_order: bool,
}

/// Rays a batch needs before [`TriangleBvh::batch_order`] sorts it.
pub const ORDER_MIN: usize = 8 * CHUNK;

/// How far apart, as a share of the scene's size, the origins of a packet's rays may
/// lie. Shadow rays sorted by `order.rs` lie this close in runs of 16; camera rays
/// share one origin. Measured on the EPYC, bunny_sub2 / bunny_sub4 sorted shadow rays
/// as packets, closest hits in Mrays/s: 1e-3: 4.0 / 3.0; 1e-2: 7.7 / 5.2; 3e-2: 9.2 /
/// 5.3; 1e-1: 9.2 / 4.6.
pub(super) const PACKET_ORIGIN_SPREAD: f32 = 3e-2;

/// Bits of a leaf reference (below the count's three) for its block's first triangle.
const FIRST_BITS: u32 = 28;
const FIRST_MASK: u32 = (1 << FIRST_BITS) - 1;

/// The most triangles a [`TriangleBvh`] holds: its leaf references give a block's first
/// triangle 28 bits (see the module docs).
pub const MAX_TRIANGLES: usize = (1 << FIRST_BITS) - 2;

/// [`TriangleBvh::build`] was given more than [`MAX_TRIANGLES`] triangles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "{0} triangles: the triangle BVH holds at most {MAX_TRIANGLES} (2^28 - 2; a leaf names its first triangle in 28 bits)"
)]
pub struct TooManyTriangles(pub usize);

/// The reference to the leaf block of `n` (1 to 8) triangles starting at `first`.
pub(super) fn leaf_ref(first: u32, n: u32) -> u32 {
    debug_assert!(first <= FIRST_MASK && (1..=8).contains(&n));
    LEAF_BIT | (n - 1) << FIRST_BITS | first
}

/// The block's first triangle and its count, from a leaf reference without its
/// `LEAF_BIT` (as the traversal hands it to the leaf test).
#[inline(always)]
pub(super) fn leaf_block(leaf: u32) -> (usize, usize) {
    (
        (leaf & FIRST_MASK) as usize,
        (leaf >> FIRST_BITS) as usize + 1,
    )
}

/// The tree's arrays as slices, taken once a chunk: reading a [`Pages`] checks its
/// mapping each time, which at every ray and leaf cost 3% more instructions.
#[derive(Clone, Copy)]
pub(super) struct View<'a> {
    nodes: &'a [Node8],
    blocks: Blocks<'a>,
}

/// The block a leaf reference (without its `LEAF_BIT`) names, in `blocks` (taken once
/// per walk, see [`BlockStore::view`]).
#[inline(always)]
fn in_blocks(blocks: Blocks<'_>, leaf: u32) -> Block<'_> {
    let (first, n) = leaf_block(leaf);
    blocks.block(first, n)
}

/// A wide BVH over triangles, with their data in its leaves.
#[derive(Debug)]
pub struct TriangleBvh {
    pub(super) nodes: Pages<Node8>,
    blocks: BlockStore,
    leaves: usize,
    /// Each leaf's padded box, for the packets' per-ray test; made on first use from the
    /// nodes.
    leaf_bounds: OnceLock<LeafBounds>,
    triangles: usize,
    /// How far apart the origins of a packet's rays may lie ([`PACKET_ORIGIN_SPREAD`]
    /// of the scene's size).
    origin_tolerance: f32,
    /// The triangles' bounds, the grid in which a batch sorts its rays' origins.
    bounds: Aabb,
    /// A sorted batch's working memory, kept for the next ([`Scratch`]).
    scratch: Mutex<Scratch>,
    /// The CPU's lanes, found once at build instead of on every batch.
    cpu: Cpu,
}

impl TriangleBvh {
    /// Builds over `triangles` (corners); triangle `i` is reported as index `i`.
    /// Triangles with a non-finite corner are left out (they are never hit). More than
    /// [`MAX_TRIANGLES`] are refused.
    pub fn build(triangles: &[[Vec3; 3]]) -> Result<Self, TooManyTriangles> {
        if triangles.len() > MAX_TRIANGLES {
            return Err(TooManyTriangles(triangles.len()));
        }
        let bounds: Vec<Aabb> = if triangles.len() > 65536 {
            triangles
                .par_iter()
                .map(|t| Aabb::from_points(*t))
                .collect()
        } else {
            triangles.iter().map(|t| Aabb::from_points(*t)).collect()
        };
        let mut c = build::build(&bounds, |_| true);
        // The leaves cover `c.items` in order without overlap, so leaf `(first, count)`
        // takes the store's triangles `first .. first + count`: the blocks lie in the
        // binary tree's order, neighbours in space next to each other.
        for n in &mut c.nodes {
            for r in &mut n.child {
                if *r != EMPTY_SLOT && *r & LEAF_BIT != 0 {
                    let (first, count) = c.leaves[(*r & !LEAF_BIT) as usize];
                    *r = leaf_ref(first, count);
                }
            }
        }
        let mut blocks = BlockStore::zeroed(c.items.len());
        let mut leaves = std::mem::take(&mut c.leaves);
        leaves.sort_unstable_by_key(|&(first, _)| first);
        let mut rest = blocks.words_mut();
        let mut parts = Vec::with_capacity(leaves.len());
        for &(first, count) in &leaves {
            let (part, tail) = std::mem::take(&mut rest).split_at_mut(WORDS * count as usize);
            parts.push((part, first as usize, count as usize));
            rest = tail;
        }
        parts.into_par_iter().for_each(|(out, first, count)| {
            debug_assert!((1..=MAX_LEAF).contains(&count));
            let mut tris = [(0, BlockTriangle::from_corners([Vec3::ZERO; 3])); MAX_LEAF];
            for (t, &id) in tris.iter_mut().zip(&c.items[first..first + count]) {
                *t = (id, BlockTriangle::from_corners(triangles[id as usize]));
            }
            pack(out, &tris[..count]);
        });
        let all = bounds
            .iter()
            .filter(|b| b.is_finite())
            .fold(Aabb::EMPTY, |a, b| a.union(*b));
        Ok(Self {
            nodes: Pages::from_vec(c.nodes),
            blocks,
            leaves: leaves.len(),
            leaf_bounds: OnceLock::new(),
            triangles: triangles.len(),
            bounds: all,
            scratch: Mutex::default(),
            origin_tolerance: if all.is_empty() {
                0.0
            } else {
                PACKET_ORIGIN_SPREAD * all.extent().length()
            },
            cpu: Cpu::at_most(LaneKind::Avx2),
        })
    }

    /// Bytes held: nodes and triangle blocks, and the leaf boxes once packets made them;
    /// not the working memory that a sorted batch keeps for the next (16 bytes a ray).
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node8>()
            + self.blocks.memory_bytes()
            + self.leaf_bounds.get().map_or(0, LeafBounds::memory_bytes)
    }

    /// The leaf boxes for the packets: read off the nodes (a child slot holds exactly its
    /// leaf's padded box) when packets first need them, so single-ray tracing does not
    /// hold them.
    fn leaf_bounds(&self) -> &LeafBounds {
        self.leaf_bounds
            .get_or_init(|| LeafBounds::new(&self.nodes, self.blocks.triangles()))
    }

    /// The arrays, for the walks of one chunk.
    #[inline(always)]
    pub(super) fn view(&self) -> View<'_> {
        View {
            nodes: &self.nodes,
            blocks: self.blocks.view(),
        }
    }

    /// Where the block of a leaf reference (without its `LEAF_BIT`) starts, for the
    /// walks' prefetch: any bits give an address and none is read (see `fetch`).
    #[inline(always)]
    fn leaf_address(&self, leaf: u32) -> *const i8 {
        self.blocks.address(leaf_block(leaf).0)
    }

    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    pub fn leaf_count(&self) -> usize {
        self.leaves
    }

    /// Triangles in the leaves' blocks: those with finite corners.
    pub fn leaf_triangles(&self) -> usize {
        self.blocks.triangles()
    }

    /// Bytes of the leaves' packed blocks (40 a triangle, and 32 of padding).
    pub fn block_bytes(&self) -> usize {
        self.blocks.memory_bytes()
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles
    }

    /// Whether the nodes or the triangle blocks lie on a mapping advised to use 2 MiB
    /// pages (arrays of 2 MiB or more, on Linux: see `pages.rs`); whether the kernel
    /// grants such pages is its choice.
    pub fn huge_pages(&self) -> bool {
        self.nodes.is_mapped() || self.blocks.is_mapped()
    }

    /// Which lanes the SIMD kernels use on this CPU.
    pub fn lanes_name(&self) -> &'static str {
        self.cpu.kind().name()
    }

    /// Closest hits of `rays` into `out` (same length), in parallel over rayon's pool,
    /// each thread taking [`CHUNK`] rays at a time and walking them as `opts.tracing` says.
    /// By default ([`Tracing::Auto`]) a chunk of coherent rays goes in packets and the
    /// others one ray after another or as a stream of rays in turn, whichever the batch's
    /// first chunks ran faster (`plan.rs`); the hits are the same every way.
    /// A large batch of scattered rays that sorting makes coherent (shadow rays towards a
    /// light) is first sorted so that neighbouring rays start near one another and go
    /// the same way ([`Self::batch_order`]); the hits still land in `out` in the order
    /// of `rays`.
    pub fn closest_batch(&self, rays: &[TriangleRay], out: &mut [Hit], opts: TraceOptions) {
        assert_eq!(rays.len(), out.len(), "one hit per ray");
        let plan = Planner::default();
        let trace = |r: &[TriangleRay], o: &mut [Hit]| {
            self.planned(&plan, r, opts, |opts| self.closest_chunk(r, o, opts))
        };
        self.batch(rays, out, opts, trace);
    }

    /// Any-hit answers of `rays` into `out`, in parallel, as [`Self::closest_batch`].
    pub fn any_batch(&self, rays: &[TriangleRay], out: &mut [bool], opts: TraceOptions) {
        assert_eq!(rays.len(), out.len(), "one answer per ray");
        let plan = Planner::default();
        let trace = |r: &[TriangleRay], o: &mut [bool]| {
            self.planned(&plan, r, opts, |opts| self.any_chunk(r, o, opts))
        };
        self.batch(rays, out, opts, trace);
    }

    /// Runs `trace` over `rays` in chunks of [`CHUNK`] on rayon's pool, in the order
    /// [`Self::batch_order`] gives.
    fn batch<T: Answer>(
        &self,
        rays: &[TriangleRay],
        out: &mut [T],
        opts: TraceOptions,
        trace: impl Fn(&[TriangleRay], &mut [T]) + Sync,
    ) {
        if !self.sorts(rays, opts) {
            rays.par_chunks(CHUNK)
                .zip(out.par_chunks_mut(CHUNK))
                .for_each(|(r, o)| trace(r, o));
            return;
        }
        // The kept memory, unless another batch holds it (then this one has its own).
        let mut scratch = self
            .scratch
            .try_lock()
            .map(|mut s| std::mem::take(&mut *s))
            .unwrap_or_default();
        scratch.sort(rays, self.bounds);
        scratch.trace(rays, out, trace);
        *self.scratch.lock().unwrap_or_else(PoisonError::into_inner) = scratch;
    }

    /// Whether a batch query sorts `rays` before tracing them (see [`Self::batch_order`]).
    fn sorts(&self, rays: &[TriangleRay], opts: TraceOptions) -> bool {
        !opts.keep_order
            && self.leaves > 0
            && (ORDER_MIN..=u32::MAX as usize).contains(&rays.len())
            && !self.coherent(rays)
            && sorting_pays(rays, self.bounds)
    }

    /// The order in which a batch query traces `rays`, as indices into them: `None` for
    /// their own order, which it keeps when they are coherent already (neighbours start
    /// together and go the same way, as camera rays do), when there are fewer than
    /// [`ORDER_MIN`], or when `opts.keep_order` says so. Otherwise, when a sample says
    /// that it would make neighbours go the same way (shadow rays towards a light, not
    /// random rays), they are sorted by direction octant and then along a Morton curve
    /// through their origins (`order.rs`), so that rays that start near one another and
    /// go the same way are traced together: their nodes are in the cache, and runs of
    /// them go as packets.
    pub fn batch_order(&self, rays: &[TriangleRay], opts: TraceOptions) -> Option<Vec<u32>> {
        self.sorts(rays, opts).then(|| {
            let mut scratch = Scratch::default();
            scratch.sort(rays, self.bounds);
            scratch.order()
        })
    }

    /// Runs `trace` on a chunk of a batch with its way decided: as [`Self::tracing`]
    /// decides, except that with [`Tracing::Auto`] an incoherent chunk goes the way `plan`
    /// picks, timed for it.
    fn planned(
        &self,
        plan: &Planner,
        rays: &[TriangleRay],
        opts: TraceOptions,
        trace: impl FnOnce(TraceOptions),
    ) {
        let with = |tracing| TraceOptions { tracing, ..opts };
        let decided = self.tracing(rays, opts.tracing);
        if opts.tracing != Tracing::Auto || decided == Tracing::Packets {
            return trace(with(decided));
        }
        let way = plan.next();
        let start = Instant::now();
        trace(with(way));
        plan.record(way, rays.len(), start.elapsed());
    }

    /// Closest hits on the calling thread.
    pub fn closest_chunk(&self, rays: &[TriangleRay], out: &mut [Hit], opts: TraceOptions) {
        self.cpu_for(opts).run(Chunk {
            bvh: self,
            rays,
            out,
            opts,
        });
    }

    /// Any-hit answers on the calling thread.
    pub fn any_chunk(&self, rays: &[TriangleRay], out: &mut [bool], opts: TraceOptions) {
        self.cpu_for(opts).run(Chunk {
            bvh: self,
            rays,
            out,
            opts,
        });
    }

    /// The lanes `opts` asks for: this CPU's, or the portable ones.
    fn cpu_for(&self, opts: TraceOptions) -> Cpu {
        if opts.portable {
            Cpu::PORTABLE
        } else {
            self.cpu
        }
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
        let v = self.view();
        let mut hits = [Hit::MISS; PACKET];
        let mut any = [false; PACKET];
        for rays in rays.chunks(CHUNK) {
            // A stream does each ray's own walk: the work of single rays.
            let packets = self.tracing(rays, opts.tracing) == Tracing::Packets;
            for rays in rays.chunks(PACKET) {
                let n = rays.len();
                if !(packets && self.closest_packet(Portable, v, rays, &mut hits[..n], &mut c)) {
                    for ray in rays {
                        self.closest_one(Portable, v, ray, &mut c);
                    }
                }
                if !(packets && self.any_packet(Portable, v, rays, &mut any[..n], &mut a)) {
                    for ray in rays {
                        self.any_one(Portable, v, ray, &mut a);
                    }
                }
            }
        }
        (c, a)
    }

    /// How a chunk of rays is walked: `tracing`, with [`Tracing::Auto`] decided.
    fn tracing(&self, rays: &[TriangleRay], tracing: Tracing) -> Tracing {
        match tracing {
            Tracing::Auto if self.coherent(rays) => Tracing::Packets,
            Tracing::Auto => Tracing::Stream,
            t => t,
        }
    }

    #[inline(always)]
    fn closest_lanes<L: Isa>(
        &self,
        l: L,
        rays: &[TriangleRay],
        out: &mut [Hit],
        opts: TraceOptions,
    ) {
        let mut unused = TraversalStats::default();
        let v = self.view();
        match self.tracing(rays, opts.tracing) {
            Tracing::Stream => self.closest_stream(l, v, rays, out),
            Tracing::Packets => {
                for (rays, out) in rays.chunks(PACKET).zip(out.chunks_mut(PACKET)) {
                    if !self.closest_packet(l, v, rays, out, &mut unused) {
                        for (ray, o) in rays.iter().zip(out.iter_mut()) {
                            *o = self.closest_one(l, v, ray, &mut unused);
                        }
                    }
                }
            }
            // (`tracing` has decided `Auto`.)
            Tracing::Single | Tracing::Auto => {
                for (ray, o) in rays.iter().zip(out.iter_mut()) {
                    *o = self.closest_one(l, v, ray, &mut unused);
                }
            }
        }
    }

    #[inline(always)]
    fn any_lanes<L: Isa>(&self, l: L, rays: &[TriangleRay], out: &mut [bool], opts: TraceOptions) {
        let mut unused = TraversalStats::default();
        let v = self.view();
        match self.tracing(rays, opts.tracing) {
            Tracing::Stream => self.any_stream(l, v, rays, out),
            Tracing::Packets => {
                for (rays, out) in rays.chunks(PACKET).zip(out.chunks_mut(PACKET)) {
                    if !self.any_packet(l, v, rays, out, &mut unused) {
                        for (ray, o) in rays.iter().zip(out.iter_mut()) {
                            *o = self.any_one(l, v, ray, &mut unused);
                        }
                    }
                }
            }
            // (`tracing` has decided `Auto`.)
            Tracing::Single | Tracing::Auto => {
                for (ray, o) in rays.iter().zip(out.iter_mut()) {
                    *o = self.any_one(l, v, ray, &mut unused);
                }
            }
        }
    }

    /// Whether most rays of `rays` start near the ray before them (within
    /// [`PACKET_ORIGIN_SPREAD`] of the scene) and go almost its way, as neighbouring
    /// camera rays and sorted shadow rays do. Such rays go as packets; a ray of them
    /// also finds the nodes it needs in the cache, fetched by the ray before it, and is
    /// traced faster alone than in a stream, whose bookkeeping then buys nothing.
    /// Judged on [`COHERENCE_SAMPLES`] pairs spread over `rays`, a small cost next to
    /// tracing them.
    pub(super) fn coherent(&self, rays: &[TriangleRay]) -> bool {
        let pairs = rays.len().saturating_sub(1);
        if pairs == 0 {
            return true;
        }
        let step = pairs.div_ceil(COHERENCE_SAMPLES);
        let tol2 = self.origin_tolerance * self.origin_tolerance;
        let (mut close, mut seen) = (0, 0);
        for k in (0..pairs).step_by(step) {
            let (a, b) = (&rays[k], &rays[k + 1]);
            let dot = a.dir.dot(b.dir);
            close += ((a.origin - b.origin).length_squared() <= tol2
                && dot > 0.0
                && dot * dot >= COHERENT_COS2 * a.dir.length_squared() * b.dir.length_squared())
                as usize;
            seen += 1;
        }
        2 * close > seen
    }

    /// Closest hits of `rays`, [`STREAM`] rays at a time in turn: each step of a ray (one
    /// node or one leaf) asks for the memory of its next step before the thread moves on
    /// to the next ray, so that on trees larger than the caches the rays' misses overlap
    /// instead of queueing one after another. Each ray's walk and hit are those of
    /// [`Self::closest_one`].
    #[inline(always)]
    fn closest_stream<L: Isa>(&self, l: L, v: View<'_>, rays: &[TriangleRay], out: &mut [Hit]) {
        out.fill(Hit::MISS);
        if self.leaves == 0 {
            return;
        }
        // The walks stay in place (each holds its stack) and restart for each new ray.
        let mut stacks: [Stack; STREAM] = [new_stack(); STREAM];
        let mut walks = stacks.each_mut().map(|s| ClosestWalk::new(s, 0.0));
        let mut visited = 0u64;
        let blocks = v.blocks;
        stream(l, rays, Hit::MISS, &mut walks, out, |s, walk| {
            let hit = &mut s.state;
            let more = walk.step::<true, _, _>(
                l,
                v.nodes,
                &MaskedRows(&s.ray),
                &mut visited,
                &mut |leaf, t_max| {
                    let b = in_blocks(blocks, leaf);
                    let h = block_hits(l, b, &s.ray, *t_max);
                    h.each_closer(t_max, |i| {
                        *hit = Hit {
                            t: h.t[i],
                            prim: b.id(i),
                        };
                    });
                },
                |leaf| self.leaf_address(leaf),
            );
            (!more).then_some(s.state)
        });
    }

    /// Any-hit answers of `rays`, [`STREAM`] at a time in turn, as [`Self::closest_stream`].
    #[inline(always)]
    fn any_stream<L: Isa>(&self, l: L, v: View<'_>, rays: &[TriangleRay], out: &mut [bool]) {
        out.fill(false);
        if self.leaves == 0 {
            return;
        }
        let mut stacks: [AnyStack; STREAM] = [new_stack(); STREAM];
        let mut walks = stacks.each_mut().map(|s| AnyWalk::new(s, 0.0));
        let mut visited = 0u64;
        let blocks = v.blocks;
        stream(l, rays, (), &mut walks, out, |s, walk| {
            let t_max = walk.t_max;
            let step = walk.step::<true, _, _>(
                l,
                v.nodes,
                &MaskedRows(&s.ray),
                &mut visited,
                &mut |leaf| block_hits(l, in_blocks(blocks, leaf), &s.ray, t_max).mask != 0,
                |leaf| self.leaf_address(leaf),
            );
            (step != AnyStep::More).then_some(step == AnyStep::Blocked)
        });
    }

    /// Traces `rays` (at most [`PACKET`]) as one packet if they are coherent, and says
    /// whether it did.
    #[inline(always)]
    fn closest_packet<L: Isa>(
        &self,
        l: L,
        v: View<'_>,
        rays: &[TriangleRay],
        out: &mut [Hit],
        stats: &mut TraversalStats,
    ) -> bool {
        let Some(p) = self.packet(l, rays) else {
            return false;
        };
        let n = rays.len();
        let (pr, single) = packet_rays(l, rays, p.near());
        // Lanes past the packet's rays have an empty extent.
        let mut t_max = [f32::NEG_INFINITY; PACKET];
        for k in 0..n {
            t_max[k] = rays[k].t_max;
            out[k] = Hit::MISS;
        }
        let mut packet_max = t_max[..n].iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b));
        let bounds = self.leaf_bounds();
        let blocks = v.blocks;
        let tests = &mut stats.primitive_tests;
        // Prefetching: the next node or leaf arrives while the packet's rays test this
        // leaf (bunny_sub4 camera rays 3-9% faster closest hits; single rays 2-8%).
        closest_core::<true, _, _, _>(
            l,
            v.nodes,
            &p,
            &mut packet_max,
            &mut stats.nodes,
            #[inline(always)]
            |leaf, pm| {
                let (b, lb) = (in_blocks(blocks, leaf), bounds.of(leaf));
                let mut enter = pr.enter(l, lb, &t_max);
                let mut closer = false;
                while enter != 0 {
                    let k = enter.trailing_zeros() as usize;
                    enter &= enter - 1;
                    {
                        *tests += 1;
                        let h = block_hits(l, b, &single[k], t_max[k]);
                        h.each_closer(&mut t_max[k], |i| {
                            out[k] = Hit {
                                t: h.t[i],
                                prim: b.id(i),
                            };
                            closer = true;
                        });
                    }
                }
                // The packet's extent shrinks only when a ray's does: most leaves a
                // packet visits give none of its rays a closer hit (bunny_sub4's sorted
                // shadow rays: 76 instructions a ray went to this maximum).
                if closer {
                    *pm = t_max.iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b));
                }
            },
            |leaf| self.leaf_address(leaf),
        );
        true
    }

    /// Any-hit answers for a coherent packet, as [`Self::closest_packet`].
    #[inline(always)]
    fn any_packet<L: Isa>(
        &self,
        l: L,
        v: View<'_>,
        rays: &[TriangleRay],
        out: &mut [bool],
        stats: &mut TraversalStats,
    ) -> bool {
        let Some(p) = self.packet(l, rays) else {
            return false;
        };
        let n = rays.len();
        let (pr, single) = packet_rays(l, rays, p.near());
        // Lanes past the packet's rays, and rays found blocked, have an empty extent.
        let mut t_max = [f32::NEG_INFINITY; PACKET];
        for k in 0..n {
            t_max[k] = rays[k].t_max;
            out[k] = false;
        }
        let packet_max = rays.iter().fold(f32::NEG_INFINITY, |a, r| a.max(r.t_max));
        let mut left = n;
        let bounds = self.leaf_bounds();
        let blocks = v.blocks;
        let tests = &mut stats.primitive_tests;
        any_core::<true, _, _, _>(
            l,
            v.nodes,
            &p,
            packet_max,
            &mut stats.nodes,
            #[inline(always)]
            |leaf| {
                let (b, lb) = (in_blocks(blocks, leaf), bounds.of(leaf));
                let mut enter = pr.enter(l, lb, &t_max);
                while enter != 0 {
                    let k = enter.trailing_zeros() as usize;
                    enter &= enter - 1;
                    *tests += 1;
                    if block_hits(l, b, &single[k], t_max[k]).mask != 0 {
                        out[k] = true;
                        t_max[k] = f32::NEG_INFINITY;
                        left -= 1;
                    }
                }
                left == 0
            },
            |leaf| self.leaf_address(leaf),
        );
        true
    }

    /// The packet test for `rays`, if they are coherent and all have a valid extent.
    #[inline(always)]
    fn packet<L: Isa>(&self, l: L, rays: &[TriangleRay]) -> Option<super::packet::PacketLanes<L>> {
        if rays.len() < 4 || self.leaves == 0 {
            return None;
        }
        let mut origins = [Vec3::ZERO; PACKET];
        let mut dirs = [Vec3::ZERO; PACKET];
        let mut t_min = f32::INFINITY;
        for (k, r) in rays.iter().enumerate() {
            if !r.traceable() {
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
    pub(super) fn closest_one<L: Isa>(
        &self,
        l: L,
        v: View<'_>,
        ray: &TriangleRay,
        stats: &mut TraversalStats,
    ) -> Hit {
        let mut best = Hit::MISS;
        if self.leaves == 0 || !ray.traceable() {
            return best;
        }
        let r = RayLanes::new(l, ray.origin, ray.dir, ray.t_min);
        let blocks = v.blocks;
        let mut t_max = ray.t_max;
        let tests = &mut stats.primitive_tests;
        closest_core::<true, _, _, _>(
            l,
            v.nodes,
            &r,
            &mut t_max,
            &mut stats.nodes,
            #[inline(always)]
            |leaf, t_max| {
                *tests += 1;
                let b = in_blocks(blocks, leaf);
                let h = block_hits(l, b, &r, *t_max);
                h.each_closer(t_max, |i| {
                    best = Hit {
                        t: h.t[i],
                        prim: b.id(i),
                    };
                });
            },
            |leaf| self.leaf_address(leaf),
        );
        best
    }

    #[inline(always)]
    fn any_one<L: Isa>(
        &self,
        l: L,
        v: View<'_>,
        ray: &TriangleRay,
        stats: &mut TraversalStats,
    ) -> bool {
        if self.leaves == 0 || !ray.traceable() {
            return false;
        }
        let r = RayLanes::new(l, ray.origin, ray.dir, ray.t_min);
        let blocks = v.blocks;
        let tests = &mut stats.primitive_tests;
        any_core::<true, _, _, _>(
            l,
            v.nodes,
            &r,
            ray.t_max,
            &mut stats.nodes,
            #[inline(always)]
            |leaf| {
                *tests += 1;
                block_hits(l, in_blocks(blocks, leaf), &r, ray.t_max).mask != 0
            },
            |leaf| self.leaf_address(leaf),
        )
    }
}

/// A batch query of a [`TriangleBvh`] on the calling thread as a [`Kernel`]: closest
/// hits into `[Hit]`, any hits into `[bool]`.
struct Chunk<'a, T> {
    bvh: &'a TriangleBvh,
    rays: &'a [TriangleRay],
    out: &'a mut [T],
    opts: TraceOptions,
}

impl Kernel for Chunk<'_, Hit> {
    type Output = ();
    #[inline(always)]
    fn run<S: Isa>(self, l: S) {
        self.bvh.closest_lanes(l, self.rays, self.out, self.opts);
    }
}

impl Kernel for Chunk<'_, bool> {
    type Output = ();
    #[inline(always)]
    fn run<S: Isa>(self, l: S) {
        self.bvh.any_lanes(l, self.rays, self.out, self.opts);
    }
}

/// The packets' leaf boxes, found from a leaf reference: leaves are named by their block's
/// first triangle, so a bit per triangle marks where blocks start and the box is the
/// rank of that bit (a count per 64 triangles and one popcount). About 24.2 bytes a leaf
/// (4.1 a triangle on the bunnies), held only once packets are used.
#[derive(Clone, Debug)]
struct LeafBounds {
    /// Bit `f % 64` of word `f / 64` is set when a block starts at triangle `f`.
    starts: Vec<u64>,
    /// Blocks starting before triangle `64 · k`.
    before: Vec<u32>,
    /// The padded boxes (`min x, max x, min y, …`) in the order of the blocks' first
    /// triangles.
    boxes: Vec<[f32; 6]>,
}

impl LeafBounds {
    fn new(nodes: &[Node8], triangles: usize) -> Self {
        let mut found = Vec::new();
        for n in nodes {
            for (slot, &c) in n.child.iter().enumerate() {
                if c != EMPTY_SLOT && c & LEAF_BIT != 0 {
                    let b: [f32; 6] = std::array::from_fn(|row| n.bounds[row][slot]);
                    found.push((leaf_block(c & !LEAF_BIT).0, b));
                }
            }
        }
        found.sort_unstable_by_key(|&(first, _)| first);
        let mut starts = vec![0u64; triangles.div_ceil(64)];
        for &(first, _) in &found {
            starts[first / 64] |= 1 << (first % 64);
        }
        let mut before = Vec::with_capacity(starts.len());
        let mut count = 0;
        for w in &starts {
            before.push(count);
            count += w.count_ones();
        }
        Self {
            starts,
            before,
            boxes: found.into_iter().map(|(_, b)| b).collect(),
        }
    }

    /// The box of the leaf `leaf` (a reference without its `LEAF_BIT`).
    #[inline(always)]
    fn of(&self, leaf: u32) -> &[f32; 6] {
        let first = leaf_block(leaf).0;
        let (w, bit) = (first / 64, first % 64);
        let below = self.starts[w] & ((1u64 << bit) - 1);
        &self.boxes[self.before[w] as usize + below.count_ones() as usize]
    }

    fn memory_bytes(&self) -> usize {
        self.starts.len() * 8 + self.before.len() * 4 + self.boxes.len() * 24
    }
}
