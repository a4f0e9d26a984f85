//! Stage 3 — which primitive does a ray hit first? Accelerators answer that without
//! testing every primitive, as the lecture's "speed improvement" slides ask.
//!
//! An accelerator knows nothing of what it stores: it is built from one bounding box per
//! item and calls back into the scene to test an item against the ray (the leaf callback
//! of tray_rust). The one exception is the default `bvh` ([`WideBvh`]): told which items
//! are plain triangles, it stores and tests those itself, eight at a time, with a kernel
//! that computes exactly what the scalar triangle test does. Each accelerator implements
//! [`Accelerator`]; the closed set of them is the [`Accel`] enum, matched once per ray;
//! traversal inside is monomorphised over the callback. The SAH hierarchies share one
//! builder (`sah.rs`: `bvh2` stores its binary tree, `bvh` collapses it eight-wide), and
//! the binary ones one walk (`binary.rs`: `bvh2` over boxes, `sphere-tree` over spheres).
//! Every structure's memory is linear in the item count however the items overlap (the
//! grid and octree cap their item references at 16 an item plus 1024).
//!
//! Every accelerator is checked against [`BruteForce`], the reference (see `tests/`).

mod binary;
mod brute_force;
mod bvh2;
mod grid;
mod octree;
mod sah;
mod sphere_tree;
mod spheres;
pub mod wide;

pub use brute_force::BruteForce;
pub use bvh2::Bvh2;
pub use grid::Grid;
pub use octree::Octree;
pub use sphere_tree::SphereTree;
pub use spheres::Spheres;
pub use wide::{BlockTriangle, TriangleBvh, WideBvh};

use crate::math::{Aabb, Ray};
use std::fmt;
use std::str::FromStr;

/// Counters one ray query adds to; summed per tile, never shared between threads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraversalStats {
    /// Nodes or cells visited (bounding-volume tests).
    pub nodes: u64,
    /// Primitive intersection tests (leaf callbacks).
    pub primitive_tests: u64,
}

impl std::ops::AddAssign for TraversalStats {
    fn add_assign(&mut self, o: Self) {
        self.nodes += o.nodes;
        self.primitive_tests += o.primitive_tests;
    }
}

/// What [`Accel::closest`] found: the closest hit's `t` (the `t_max` it was given when
/// nothing was hit) and, when that hit is a triangle the accelerator tested itself (the
/// wide BVH's triangle blocks), the item and its barycentrics. With `triangle: None` the
/// closest hit is the last one the callback reported.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closest {
    pub t: f32,
    pub triangle: Option<TriangleHit>,
}

impl Closest {
    /// The result of an accelerator that tests every item through the callback.
    #[inline]
    fn of_callback(t: f32) -> Closest {
        Closest { t, triangle: None }
    }
}

/// A hit found in a triangle block: the item, and `u`, `v` exactly as the scalar triangle
/// test computes them (its `t` is [`Closest::t`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    pub item: u32,
    pub u: f32,
    pub v: f32,
}

/// Which accelerator to build: the `--accel` flag and `[render] accel` key.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum AccelKind {
    /// Every ray against every primitive: the lecture's starting point and the reference.
    None,
    /// A bounding sphere per primitive, tested before it.
    Spheres,
    /// A hierarchy of bounding spheres, parents tested before children.
    SphereTree,
    /// A uniform grid walked cell by cell (3D-DDA).
    Grid,
    /// An adaptive octree walked front to back.
    Octree,
    /// Surface-area-heuristic bounding volume hierarchy, binary, with scalar slab tests:
    /// the simple reference the wide one is checked and measured against.
    Bvh2,
    /// The default: the SAH tree collapsed into eight-wide nodes tested with SIMD (AVX2
    /// when the CPU has it, found at run time), nearest child first, and an early-exit
    /// any-hit query; plain triangles are stored in its leaves as packed blocks of up to
    /// eight tested together. `bvh8` is accepted as another name for it.
    #[default]
    Bvh,
}

impl AccelKind {
    pub const ALL: [AccelKind; 7] = [
        AccelKind::None,
        AccelKind::Spheres,
        AccelKind::SphereTree,
        AccelKind::Grid,
        AccelKind::Octree,
        AccelKind::Bvh2,
        AccelKind::Bvh,
    ];

    pub fn name(self) -> &'static str {
        match self {
            AccelKind::None => "none",
            AccelKind::Spheres => "spheres",
            AccelKind::SphereTree => "sphere-tree",
            AccelKind::Grid => "grid",
            AccelKind::Octree => "octree",
            AccelKind::Bvh2 => "bvh2",
            AccelKind::Bvh => "bvh",
        }
    }
}

impl fmt::Display for AccelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for AccelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "bvh8" {
            // Its name before the wide tree became the default `bvh`.
            return Ok(AccelKind::Bvh);
        }
        AccelKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = AccelKind::ALL.iter().map(|k| k.name()).collect();
                format!(
                    "unknown accelerator `{s}` (expected one of: {})",
                    names.join(", ")
                )
            })
    }
}

/// What every accelerator does: it is built from one box per item, and finds a ray's
/// closest hit or any hit through the caller's test of one item. Adding an accelerator
/// is implementing this trait and naming the type once in the list that makes the
/// [`Accel`] enum.
pub trait Accelerator: Sized {
    /// Its name for `--accel` and `[render] accel`.
    const KIND: AccelKind;

    /// Builds over items `0..bounds.len()`, told which are plain triangles (see
    /// [`Accel::build_with_triangles`]; only the wide BVH uses that).
    fn build_over(bounds: &[Aabb], triangles: &[Option<BlockTriangle>]) -> Self;

    /// Closest hit, as [`Accel::closest`].
    fn closest<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, test: F) -> Closest
    where
        F: FnMut(u32, f32) -> Option<f32>;

    /// Any hit, as [`Accel::any`].
    fn any<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, test: F) -> bool
    where
        F: FnMut(u32, f32) -> bool;

    /// Bytes of memory the structure itself holds (not the primitives).
    fn memory_bytes(&self) -> usize;
}

/// The closed set of accelerators: the [`Accel`] enum with one variant per
/// [`Accelerator`], and its dispatch, one `match` per query.
macro_rules! accelerators {
    ($($variant:ident($ty:ty)),* $(,)?) => {
        /// A built accelerator over items `0..bounds.len()`.
        #[derive(Clone, Debug)]
        pub enum Accel {
            $($variant($ty)),*
        }

        impl Accel {
            /// [`Accel::build`], told which items are plain triangles (`triangles[i]`, as
            /// for [`WideBvh::build_with_triangles`]; the list may be shorter than
            /// `bounds`). The wide BVH tests those itself, eight at a time; the others
            /// ignore the list.
            pub fn build_with_triangles(
                kind: AccelKind,
                bounds: &[Aabb],
                triangles: &[Option<BlockTriangle>],
            ) -> Accel {
                $(if kind == <$ty>::KIND {
                    return Accel::$variant(<$ty>::build_over(bounds, triangles));
                })*
                unreachable!("every kind is in the list")
            }

            pub fn kind(&self) -> AccelKind {
                match self {
                    $(Accel::$variant(_) => <$ty>::KIND),*
                }
            }

            /// Closest hit. `test(item, t_max)` intersects one item and returns its hit
            /// parameter if it is below `t_max`; the caller's closure keeps whatever else
            /// it needs. The accelerator narrows `t_max` to each hit it is told of. Items
            /// built as triangles (see [`Accel::build_with_triangles`]) may be tested
            /// without the callback: the result then names the winner (see [`Closest`]).
            #[inline]
            pub fn closest<F>(
                &self,
                ray: &Ray,
                t_max: f32,
                stats: &mut TraversalStats,
                test: F,
            ) -> Closest
            where
                F: FnMut(u32, f32) -> Option<f32>,
            {
                match self {
                    $(Accel::$variant(a) => a.closest(ray, t_max, stats, test)),*
                }
            }

            /// Any hit: stops at the first item for which `test(item, t_max)` is true.
            #[inline]
            pub fn any<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, test: F) -> bool
            where
                F: FnMut(u32, f32) -> bool,
            {
                match self {
                    $(Accel::$variant(a) => a.any(ray, t_max, stats, test)),*
                }
            }

            /// Bytes of memory the structure itself holds (not the primitives).
            pub fn memory_bytes(&self) -> usize {
                match self {
                    $(Accel::$variant(a) => a.memory_bytes()),*
                }
            }
        }
    };
}

accelerators! {
    BruteForce(BruteForce),
    Spheres(Spheres),
    SphereTree(SphereTree),
    Grid(Grid),
    Octree(Octree),
    Bvh2(Bvh2),
    Bvh(WideBvh),
}

impl Accel {
    /// The one factory: builds the structure `kind` names over the items' bounds.
    pub fn build(kind: AccelKind, bounds: &[Aabb]) -> Accel {
        Accel::build_with_triangles(kind, bounds, &[])
    }

    /// Closest hits of up to [`wide::PACKET`] rays at once (each with `t_min = 0`), one
    /// [`Closest`] each: the wide BVH walks them as `tracing` says
    /// ([`WideBvh::closest_packet`]: coherent packets, streams), the others ray by ray.
    /// `test(item, lanes, t_max)` tests an item against the rays of the mask `lanes`,
    /// narrows their `t_max` to its hits and returns the mask of those it narrowed.
    pub fn closest_packet<F>(
        &self,
        rays: &[wide::TriangleRay],
        tracing: wide::Tracing,
        out: &mut [Closest],
        stats: &mut TraversalStats,
        mut test: F,
    ) where
        F: FnMut(u32, u32, &mut [f32; wide::PACKET]) -> u32,
    {
        if let Accel::Bvh(w) = self {
            return w.closest_packet(rays, tracing, out, stats, test);
        }
        assert!(rays.len() <= wide::PACKET && out.len() == rays.len());
        for (k, (r, o)) in rays.iter().zip(out.iter_mut()).enumerate() {
            *o = wide::closest_lane(self, k, r, stats, &mut test);
        }
    }

    /// Any-hit answers of up to [`wide::PACKET`] rays (bit `k`: `rays[k]` is blocked),
    /// walked as [`Accel::closest_packet`]; `test(item, lanes, t_max)` returns the rays
    /// of `lanes` that the item blocks.
    pub fn any_packet<F>(
        &self,
        rays: &[wide::TriangleRay],
        tracing: wide::Tracing,
        stats: &mut TraversalStats,
        mut test: F,
    ) -> u32
    where
        F: FnMut(u32, u32, &[f32; wide::PACKET]) -> u32,
    {
        if let Accel::Bvh(w) = self {
            return w.any_packet(rays, tracing, stats, test);
        }
        assert!(rays.len() <= wide::PACKET);
        let mut blocked = 0;
        for (k, r) in rays.iter().enumerate() {
            blocked |= (wide::any_lane(self, k, r, stats, &mut test) as u32) << k;
        }
        blocked
    }
}

impl wide::OneRay for Accel {
    #[inline(always)]
    fn one_closest<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, test: F) -> Closest
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        self.closest(ray, t_max, stats, test)
    }
    #[inline(always)]
    fn one_any<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, test: F) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        self.any(ray, t_max, stats, test)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_the_default_is_the_wide_bvh_and_bvh8_is_its_old_name() {
        for k in AccelKind::ALL {
            assert_eq!(k.name().parse::<AccelKind>(), Ok(k));
        }
        assert_eq!("bvh8".parse::<AccelKind>(), Ok(AccelKind::Bvh));
        assert_eq!(AccelKind::default(), AccelKind::Bvh);
        assert!(matches!(
            Accel::build(AccelKind::default(), &[]),
            Accel::Bvh(_)
        ));
        assert!(matches!(Accel::build(AccelKind::Bvh2, &[]), Accel::Bvh2(_)));
        let e = "kdtree".parse::<AccelKind>().unwrap_err();
        assert!(
            e.contains("`kdtree`") && e.ends_with("octree, bvh2, bvh)"),
            "{e}"
        );
    }
}
