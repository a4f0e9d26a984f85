//! What the triangle tree's batch queries take and give, below both the tree
//! (`triangles.rs`) and the ray sorter (`order.rs`): a ray as `whitted bench rays` reads
//! it, a closest hit, how the rays are walked, and how many a thread takes at a time.

use crate::math::{Vec3, finite_zero};

/// A ray as `whitted bench rays` reads it: hits count for `t_min < t < t_max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleRay {
    pub origin: Vec3,
    pub dir: Vec3,
    pub t_min: f32,
    pub t_max: f32,
}

impl TriangleRay {
    /// Whether the ray can hit anything: a finite origin and direction and an extent
    /// `t_min < t_max` (not NaN). Other rays miss. The slab test needs this: a NaN in
    /// it (from a NaN, or from `inf − inf` or `inf · 0` with an infinite origin or
    /// direction) would let the ray into every child, even the empty slots of a node.
    #[inline(always)]
    pub fn traceable(&self) -> bool {
        // The same test as `Ray::is_finite`; `<` is false for a NaN extent.
        finite_zero(self.origin, self.dir) == 0.0 && self.t_min < self.t_max
    }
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

/// Rays a batch query hands a thread at a time.
pub const CHUNK: usize = 1024;

/// How a batch's rays are walked through the tree (the hits are the same every way).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Tracing {
    /// Per chunk of [`CHUNK`] rays: [`Tracing::Packets`] when the chunk is coherent (most
    /// neighbours start together and go almost the same way, as camera rays do), else,
    /// in a batch query, [`Tracing::Single`] or [`Tracing::Stream`], whichever its first
    /// chunks ran faster (see `plan.rs`); a lone chunk (`TriangleBvh::closest_chunk`)
    /// goes as a stream.
    #[default]
    Auto,
    /// Every ray on its own, one after another.
    Single,
    /// Runs of `PACKET` rays as packets (`packet.rs`) where they are coherent, the
    /// others one by one.
    Packets,
    /// `STREAM` rays at a time in turn (`triangles.rs`), each asking for its next node
    /// before the next ray's step, so that their cache misses overlap.
    Stream,
}
