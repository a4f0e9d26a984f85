//! Stage 2 — instanced meshes: the bottom level of a two-level acceleration structure.
//!
//! | type | per | holds |
//! |---|---|---|
//! | [`MeshBlas`] | mesh (and material group) | the shared [`Mesh`], which of its triangles belong to the group, and a BVH over them in the mesh's own space |
//! | [`MeshInstance`] | placement | an `Arc` of the [`MeshBlas`] (8 bytes); the placement's transform is the [`super::Primitive`]'s |
//!
//! The scene's accelerator sees one item per placement, and a ray that reaches one is moved
//! into the mesh's space (by the primitive's transform) and traced through the shared
//! BVH. A mesh placed `n` times so costs one copy of its vertices and of its BVH, plus `n`
//! primitives: the memory of one copy (tested from the structures' sizes). A mesh with
//! several materials is split into one group per material, so each primitive keeps one
//! material and shading needs no per-face lookup.
//!
//! The hit's `part` is the index of the triangle in the mesh, so surface data is exactly
//! that of a [`super::MeshTriangle`] on the same triangle. Work inside the bottom level is
//! not added to the caller's [`crate::accel::TraversalStats`] (shape tests have no
//! counters): the intersection-test heatmap counts one test per instance reached.

use super::mesh::{intersect_triangle, surface_of_triangle};
use super::{Mesh, MeshAttributes, ShapeHit, Surface};
use crate::accel::{Accel, AccelKind, BlockTriangle, TraversalStats};
use crate::math::{Aabb, Ray};
use std::sync::Arc;

/// A BVH over some triangles of a shared mesh, in the mesh's own space.
#[derive(Clone, Debug)]
pub struct MeshBlas {
    pub mesh: Arc<Mesh>,
    /// Indices into `mesh.triangles`: the items of `accel`.
    pub triangles: Vec<u32>,
    accel: Accel,
    bounds: Aabb,
}

impl MeshBlas {
    /// Builds the BVH over `triangles` (indices into `mesh.triangles`). Precondition: the
    /// mesh passed [`Mesh::check`] and the indices are in range.
    pub fn new(mesh: Arc<Mesh>, triangles: Vec<u32>) -> MeshBlas {
        let boxes: Vec<Aabb> = triangles
            .iter()
            .map(|&i| Aabb::from_points(mesh.corners(i as usize)))
            .collect();
        let bounds = boxes.iter().fold(Aabb::EMPTY, |a, &b| a.union(b));
        // Every item is a triangle in the mesh's space, tested by `intersect_triangle`:
        // the wide BVH keeps them all in its triangle blocks.
        let blocks: Vec<Option<BlockTriangle>> = triangles
            .iter()
            .map(|&i| Some(BlockTriangle::from_corners(mesh.corners(i as usize))))
            .collect();
        MeshBlas {
            accel: Accel::build_with_triangles(AccelKind::Bvh, &boxes, &blocks),
            mesh,
            triangles,
            bounds,
        }
    }

    /// Bytes of heap memory this level holds besides the mesh: the triangle list and BVH.
    pub fn memory_bytes(&self) -> usize {
        self.triangles.capacity() * std::mem::size_of::<u32>() + self.accel.memory_bytes()
    }

    pub fn bounds(&self) -> Aabb {
        self.bounds
    }
}

/// One placement of a [`MeshBlas`] (see the module docs).
#[derive(Clone, Debug)]
pub struct MeshInstance {
    pub blas: Arc<MeshBlas>,
}

impl PartialEq for MeshInstance {
    /// Instances are equal when they share the same bottom level.
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.blas, &other.blas)
    }
}

impl MeshInstance {
    pub fn new(blas: Arc<MeshBlas>) -> Self {
        Self { blas }
    }

    /// The closest triangle hit, in the mesh's space; `part` is the triangle's index.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<ShapeHit> {
        let b = &*self.blas;
        let mut best = None;
        let mut scratch = TraversalStats::default();
        let c = b.accel.closest(ray, t_max, &mut scratch, |item, t_max| {
            let tri = b.triangles[item as usize];
            let hit = intersect_triangle(&b.mesh, tri, ray, t_max)?;
            best = Some(ShapeHit { part: tri, ..hit });
            Some(hit.t)
        });
        if let Some(h) = c.triangle {
            let part = b.triangles[h.item as usize];
            best = Some(ShapeHit {
                part,
                ..ShapeHit::barycentric(c.t, h.u, h.v)
            });
        }
        best
    }

    pub fn surface(&self, ray: &Ray, hit: &ShapeHit) -> Surface {
        self.surface_full(ray, hit).0
    }

    pub fn surface_full(&self, ray: &Ray, hit: &ShapeHit) -> (Surface, MeshAttributes) {
        surface_of_triangle(&self.blas.mesh, hit.part, ray, hit)
    }

    pub fn bounds(&self) -> Aabb {
        self.blas.bounds
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::MeshTriangle;
    use crate::math::{Rng, Vec3};

    /// A bumpy 8 × 8 grid of quads (128 triangles).
    fn grid() -> Mesh {
        let n = 8u32;
        let mut m = Mesh::default();
        for j in 0..=n {
            for i in 0..=n {
                let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
                m.positions
                    .push(Vec3::new(x, y, (x * 7.0).sin() * (y * 5.0).cos() * 0.2));
            }
        }
        for j in 0..n {
            for i in 0..n {
                let a = j * (n + 1) + i;
                m.triangles.push([a, a + 1, a + n + 2]);
                m.triangles.push([a, a + n + 2, a + n + 1]);
            }
        }
        m
    }

    #[test]
    fn the_bottom_level_finds_the_same_hit_as_every_triangle_tested() {
        let mesh = Arc::new(grid());
        mesh.check().unwrap();
        let all: Vec<u32> = (0..mesh.triangle_count() as u32).collect();
        let inst = MeshInstance::new(Arc::new(MeshBlas::new(mesh.clone(), all)));
        let mut rng = Rng::new(7);
        let mut hits = 0;
        for _ in 0..500 {
            let o = Vec3::new(rng.next_f32() * 1.4 - 0.2, rng.next_f32() * 1.4 - 0.2, 2.0);
            let d = Vec3::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, -2.0).normalize();
            let ray = Ray::new(o, d);
            let brute = (0..mesh.triangle_count() as u32)
                .filter_map(|i| {
                    MeshTriangle::new(mesh.clone(), i, None)
                        .intersect(&ray, f32::INFINITY)
                        .map(|h| (i, h.t))
                })
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let got = inst.intersect(&ray, f32::INFINITY);
            assert_eq!(got.map(|h| (h.part, h.t)), brute, "ray {ray:?}");
            if let (Some(h), Some((i, _))) = (got, brute) {
                hits += 1;
                let tri = MeshTriangle::new(mesh.clone(), i, None);
                let th = tri.intersect(&ray, f32::INFINITY).unwrap();
                assert_eq!(inst.surface_full(&ray, &h), tri.surface_full(&ray, &th));
            }
        }
        assert!(hits > 200, "{hits}");
    }

    #[test]
    fn a_group_holds_only_its_triangles() {
        let mesh = Arc::new(grid());
        // Only the odd triangles: a ray through the centre of an even one misses.
        let odd: Vec<u32> = (0..mesh.triangle_count() as u32)
            .filter(|i| i % 2 == 1)
            .collect();
        let inst = MeshInstance::new(Arc::new(MeshBlas::new(mesh.clone(), odd)));
        let c = mesh.corners(0);
        let centre = (c[0] + c[1] + c[2]) / 3.0;
        let ray = Ray::new(centre + Vec3::Z * 2.0, Vec3::NEG_Z);
        assert!(inst.intersect(&ray, f32::INFINITY).is_none());
        let c = mesh.corners(1);
        let centre = (c[0] + c[1] + c[2]) / 3.0;
        let ray = Ray::new(centre + Vec3::Z * 2.0, Vec3::NEG_Z);
        assert_eq!(inst.intersect(&ray, f32::INFINITY).unwrap().part, 1);
    }
}
