//! Stage 2 — indexed triangle meshes: the shared vertex data every loader (OBJ, PLY, glTF)
//! fills in, and [`MeshTriangle`], the shape one triangle of a mesh becomes in the scene.
//!
//! | field | per | meaning |
//! |---|---|---|
//! | `positions` | vertex | corners, in the mesh's own space |
//! | `normals` | vertex, or empty | shading normals, interpolated (smooth shading) |
//! | `uvs` | vertex, or empty | texture coordinates, `v` up (OBJ's convention; glTF's is flipped on load) |
//! | `colors` | vertex, or empty | linear RGB, multiplied into the surface colour |
//! | `triangles` | face | three vertex indices, counter-clockwise seen from outside |
//! | `face_materials` | face, or empty | index into `materials` |
//! | `materials` | — | the file's materials (may be empty: the object's material is used) |
//!
//! A mesh is shared (`Arc<Mesh>`): every triangle primitive of a mesh object points at it,
//! and all of them carry the object's id, so the refraction index stack sees a closed mesh
//! as one medium. Invariants (checked by [`Mesh::check`], which every loader runs):
//! indices in range, attribute arrays empty or one per vertex, finite positions on every
//! referenced vertex, no zero-area triangle.
//!
//! Smooth shading on coarse meshes darkens the lit side near the shadow terminator (the
//! shadow ray starts on the flat triangle, below the smooth surface it is shaded as). The
//! fix of Hanika ("Hacking the Shadow Terminator", Ray Tracing Gems II, 2021) moves the
//! shadow-ray origin onto the curved surface the vertex normals describe; see
//! [`MeshAttributes::shadow_point`].

use super::{ShapeHit, Surface};
use crate::math::{Aabb, Color, Ray, Transform, Vec3};
use crate::shading::Material;
use glam::{Affine3A, Vec2};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Arc;

/// An indexed triangle mesh. See the module table for the fields.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    pub colors: Vec<Color>,
    pub triangles: Vec<[u32; 3]>,
    pub face_materials: Vec<u32>,
    pub materials: Vec<Material>,
    /// When the positions were baked into world space by a transform: that transform's
    /// inverse, so patterns are still evaluated in the file's own space (they move with
    /// the object, as on analytic shapes).
    pub pattern_from_mesh: Option<Affine3A>,
}

/// What [`Mesh::repair`] dropped or fixed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Repairs {
    /// Triangles with a corner at a NaN or infinite position.
    pub non_finite_faces: usize,
    /// Triangles of zero (or non-finite) area: they cannot be hit and have no normal.
    pub degenerate_faces: usize,
    /// Vertex normals, uvs or colours that were NaN/infinite and were replaced.
    pub bad_attributes: usize,
}

impl Repairs {
    pub fn is_empty(&self) -> bool {
        *self == Repairs::default()
    }

    /// One line per kind of repair, for warnings.
    pub fn describe(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.non_finite_faces > 0 {
            out.push(format!(
                "skipped {} face(s) with a NaN or infinite vertex coordinate",
                self.non_finite_faces
            ));
        }
        if self.degenerate_faces > 0 {
            out.push(format!(
                "skipped {} degenerate (zero-area) triangle(s)",
                self.degenerate_faces
            ));
        }
        if self.bad_attributes > 0 {
            out.push(format!(
                "replaced {} NaN or infinite vertex normal/uv/colour value(s)",
                self.bad_attributes
            ));
        }
        out
    }
}

/// Why a [`Mesh`] breaks its invariants (loaders turn these into file errors).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MeshError {
    #[error("triangle {face} uses vertex {index}, but there are only {count} vertices")]
    IndexOutOfRange {
        face: usize,
        index: u32,
        count: usize,
    },
    #[error("{what} has {len} entries, expected 0 or one per vertex ({count})")]
    AttributeLength {
        what: &'static str,
        len: usize,
        count: usize,
    },
    #[error("face_materials has {len} entries for {count} triangles")]
    FaceMaterialLength { len: usize, count: usize },
    #[error("triangle {face} uses material {index}, but the mesh has {count}")]
    MaterialOutOfRange {
        face: usize,
        index: u32,
        count: usize,
    },
    #[error("triangle {face} has a non-finite corner or zero area (run Mesh::repair)")]
    BadTriangle { face: usize },
    #[error("more than 2^32 - 1 vertices or triangles")]
    TooLarge,
}

impl Mesh {
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// The corners of triangle `i`.
    #[inline]
    pub fn corners(&self, i: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[i];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Bounds of the referenced vertices.
    pub fn bounds(&self) -> Aabb {
        (0..self.triangles.len()).fold(Aabb::EMPTY, |b, i| {
            self.corners(i).into_iter().fold(b, Aabb::union_point)
        })
    }

    /// Bytes of heap memory the mesh holds (its arrays; materials counted by size only).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.positions.capacity() * size_of::<Vec3>()
            + self.normals.capacity() * size_of::<Vec3>()
            + self.uvs.capacity() * size_of::<Vec2>()
            + self.colors.capacity() * size_of::<Color>()
            + self.triangles.capacity() * size_of::<[u32; 3]>()
            + self.face_materials.capacity() * size_of::<u32>()
            + self.materials.capacity() * size_of::<Material>()
    }

    /// Checks the invariants listed in the module docs.
    pub fn check(&self) -> Result<(), MeshError> {
        let n = self.positions.len();
        if n > u32::MAX as usize || self.triangles.len() > u32::MAX as usize {
            return Err(MeshError::TooLarge);
        }
        for (what, len) in [
            ("normals", self.normals.len()),
            ("uvs", self.uvs.len()),
            ("colors", self.colors.len()),
        ] {
            if len != 0 && len != n {
                return Err(MeshError::AttributeLength {
                    what,
                    len,
                    count: n,
                });
            }
        }
        if !self.face_materials.is_empty() && self.face_materials.len() != self.triangles.len() {
            return Err(MeshError::FaceMaterialLength {
                len: self.face_materials.len(),
                count: self.triangles.len(),
            });
        }
        // In parallel (a million-triangle file checks in a few milliseconds); the first
        // bad face in file order is the one reported, as a sequential scan would.
        let bad = self
            .triangles
            .par_iter()
            .enumerate()
            .find_first(|(face, tri)| {
                tri.iter().any(|&i| i as usize >= n) || !renderable(&self.corners(*face))
            });
        if let Some((face, tri)) = bad {
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(MeshError::IndexOutOfRange {
                    face,
                    index,
                    count: n,
                });
            }
            return Err(MeshError::BadTriangle { face });
        }
        for (face, &index) in self.face_materials.iter().enumerate() {
            if index as usize >= self.materials.len() {
                return Err(MeshError::MaterialOutOfRange {
                    face,
                    index,
                    count: self.materials.len(),
                });
            }
        }
        Ok(())
    }

    /// Drops triangles that cannot be rendered (a non-finite corner, zero area) and
    /// replaces non-finite attributes (normals by zero, which shading treats as "use the
    /// geometric normal"; uvs and colours by 0 and 1). Precondition: indices are in range.
    pub fn repair(&mut self) -> Repairs {
        let mut r = Repairs::default();
        let has_materials = !self.face_materials.is_empty();
        // The verdicts in parallel (0 keep, 1 non-finite, 2 degenerate), then one
        // sequential pass that compacts in order.
        let verdict: Vec<u8> = (0..self.triangles.len())
            .into_par_iter()
            .map(|i| {
                let c = self.corners(i);
                if !c.iter().all(|p| p.is_finite()) {
                    1
                } else if !renderable(&c) {
                    2
                } else {
                    0
                }
            })
            .collect();
        let mut keep = 0;
        for (i, &v) in verdict.iter().enumerate() {
            match v {
                1 => r.non_finite_faces += 1,
                2 => r.degenerate_faces += 1,
                _ => {}
            }
            if v != 0 {
                continue;
            }
            self.triangles[keep] = self.triangles[i];
            if has_materials {
                self.face_materials[keep] = self.face_materials[i];
            }
            keep += 1;
        }
        self.triangles.truncate(keep);
        if has_materials {
            self.face_materials.truncate(keep);
        }
        for n in &mut self.normals {
            if !n.is_finite() {
                *n = Vec3::ZERO;
                r.bad_attributes += 1;
            }
        }
        for uv in &mut self.uvs {
            if !uv.is_finite() {
                *uv = Vec2::ZERO;
                r.bad_attributes += 1;
            }
        }
        for c in &mut self.colors {
            if !c.is_finite() {
                *c = Color::ONE;
                r.bad_attributes += 1;
            }
            *c = c.max(Color::ZERO);
        }
        r
    }

    /// Smooth vertex normals: at each position, the area-weighted average of the normals
    /// of the triangles around it. Vertices at the same position (split by the file at a
    /// uv seam) are welded for this, so seams do not show as creases.
    pub fn compute_normals(&mut self) {
        let mut weld: HashMap<[u32; 3], u32> = HashMap::with_capacity(self.positions.len());
        let slot: Vec<u32> = self
            .positions
            .iter()
            .map(|p| {
                let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
                let next = weld.len() as u32;
                *weld.entry(key).or_insert(next)
            })
            .collect();
        let mut sum = vec![Vec3::ZERO; weld.len()];
        for i in 0..self.triangles.len() {
            let c = self.corners(i);
            // The cross product's length is twice the area: larger faces weigh more.
            let n = (c[1] - c[0]).cross(c[2] - c[0]);
            for &v in &self.triangles[i] {
                sum[slot[v as usize] as usize] += n;
            }
        }
        self.normals = slot
            .iter()
            .map(|&s| sum[s as usize].normalize_or_zero())
            .collect();
    }

    /// Bakes `world_from_object` into the positions and normals (one copy of the mesh,
    /// traced without a per-ray transform). Patterns keep using the file's space.
    pub fn transformed(&self, t: &Transform) -> Mesh {
        let mut m = self.clone();
        for p in &mut m.positions {
            *p = t.point_to_world(*p);
        }
        for n in &mut m.normals {
            if *n != Vec3::ZERO {
                *n = t.normal_to_world(*n);
            }
        }
        // A mirroring transform turns the winding inside out; swap two corners so that
        // "outside" stays where it was.
        if t.world_from_object.matrix3.determinant() < 0.0 {
            for tri in &mut m.triangles {
                tri.swap(1, 2);
            }
        }
        m.pattern_from_mesh = Some(match self.pattern_from_mesh {
            Some(p) => p * t.object_from_world,
            None => t.object_from_world,
        });
        m
    }
}

/// Twice the area of a triangle; zero for degenerate ones, NaN for non-finite corners.
#[inline]
pub fn double_area(c: &[Vec3; 3]) -> f32 {
    (c[1] - c[0]).cross(c[2] - c[0]).length()
}

/// Whether a triangle can be hit and has a normal: finite, non-zero area.
#[inline]
fn renderable(c: &[Vec3; 3]) -> bool {
    let a = double_area(c);
    a > 0.0 && a.is_finite()
}

/// Per-hit data only meshes have (see [`MeshTriangle::surface_full`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshAttributes {
    pub uv: Vec2,
    /// Interpolated vertex colour, or white.
    pub color: Color,
    /// Where shadow rays start: the hit point moved onto the smooth surface of the vertex
    /// normals (Hanika 2021) when the ray arrives on their side, else the hit point.
    pub shadow_point: Vec3,
}

impl MeshAttributes {
    /// What a shape without uvs or colours reports.
    pub fn plain(point: Vec3) -> Self {
        Self {
            uv: Vec2::ZERO,
            color: Color::ONE,
            shadow_point: point,
        }
    }
}

/// One triangle of a shared [`Mesh`]: 24 bytes (pointer, optional instance transform,
/// index), so a mesh's triangles cost little beyond the mesh itself.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshTriangle {
    pub mesh: Arc<Mesh>,
    /// `world_from_object` of an instance sharing the mesh; `None` when the mesh is already
    /// in world space. Rays are moved into the mesh's space per test.
    pub placement: Option<Arc<Transform>>,
    pub index: u32,
}

impl MeshTriangle {
    /// Precondition: `index < mesh.triangle_count()` and the mesh passed [`Mesh::check`].
    pub fn new(mesh: Arc<Mesh>, index: u32, placement: Option<Arc<Transform>>) -> Self {
        debug_assert!((index as usize) < mesh.triangles.len());
        Self {
            mesh,
            placement,
            index,
        }
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<ShapeHit> {
        match &self.placement {
            None => self.intersect_local(ray, t_max),
            Some(tf) => self.intersect_local(&tf.ray_to_object(ray), t_max),
        }
    }

    #[inline]
    fn intersect_local(&self, ray: &Ray, t_max: f32) -> Option<ShapeHit> {
        intersect_triangle(&self.mesh, self.index, ray, t_max)
    }

    /// Surface data in world space.
    pub fn surface(&self, ray: &Ray, hit: &ShapeHit) -> Surface {
        self.surface_full(ray, hit).0
    }

    /// Surface data and the mesh-only attributes, in world space.
    pub fn surface_full(&self, ray: &Ray, hit: &ShapeHit) -> (Surface, MeshAttributes) {
        match &self.placement {
            None => self.surface_local(ray, hit),
            Some(tf) => {
                let (s, a) = self.surface_local(&tf.ray_to_object(ray), hit);
                let surface = Surface {
                    point: tf.point_to_world(s.point),
                    normal: tf.normal_to_world(s.normal),
                    shading_normal: tf.normal_to_world(s.shading_normal),
                    pattern_point: s.pattern_point,
                };
                let attributes = MeshAttributes {
                    shadow_point: tf.point_to_world(a.shadow_point),
                    ..a
                };
                (surface, attributes)
            }
        }
    }

    fn surface_local(&self, ray: &Ray, hit: &ShapeHit) -> (Surface, MeshAttributes) {
        surface_of_triangle(&self.mesh, self.index, ray, hit)
    }

    pub fn bounds(&self) -> Aabb {
        let b = Aabb::from_points(self.mesh.corners(self.index as usize));
        match &self.placement {
            None => b,
            Some(tf) => b.transformed(&tf.world_from_object),
        }
    }
}

/// Möller–Trumbore, two-sided, as [`super::Triangle`], against triangle `index` of `mesh`
/// in the mesh's own space (`part` of the hit is 0).
#[inline]
pub fn intersect_triangle(mesh: &Mesh, index: u32, ray: &Ray, t_max: f32) -> Option<ShapeHit> {
    let [p0, p1, p2] = mesh.corners(index as usize);
    let (e1, e2) = (p1 - p0, p2 - p0);
    let p = ray.dir.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let inv_det = 1.0 / det;
    let s = ray.origin - p0;
    let u = s.dot(p) * inv_det;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = ray.dir.dot(q) * inv_det;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv_det;
    (t > 0.0 && t < t_max).then_some(ShapeHit { t, u, v, part: 0 })
}

/// Surface data and mesh attributes of a hit on triangle `index` of `mesh`, in the mesh's
/// own space (`ray` in that space too).
pub fn surface_of_triangle(
    m: &Mesh,
    index: u32,
    ray: &Ray,
    hit: &ShapeHit,
) -> (Surface, MeshAttributes) {
    let tri = m.triangles[index as usize];
    let [i0, i1, i2] = tri.map(|i| i as usize);
    let c = m.corners(index as usize);
    let (u, v) = (hit.u, hit.v);
    let w = 1.0 - u - v;
    // From barycentrics, not o + t·d: the error is then relative to the vertices.
    let point = c[0] + (c[1] - c[0]) * u + (c[2] - c[0]) * v;
    let mut normal = (c[1] - c[0]).cross(c[2] - c[0]).normalize();
    let mut shading_normal = normal;
    let mut shadow_point = point;
    if !m.normals.is_empty() {
        let n = [m.normals[i0], m.normals[i1], m.normals[i2]];
        // "Outside" is where the modeller's normals point, as for a lone triangle.
        if normal.dot(n[0] + n[1] + n[2]) < 0.0 {
            normal = -normal;
        }
        shading_normal = (n[0] * w + n[1] * u + n[2] * v).normalize_or(normal);
        if ray.dir.dot(normal) < 0.0 {
            shadow_point = terminator_point(point, &c, &n, [w, u, v]);
        }
    }
    let uv = if m.uvs.is_empty() {
        Vec2::new(u, v)
    } else {
        m.uvs[i0] * w + m.uvs[i1] * u + m.uvs[i2] * v
    };
    let color = if m.colors.is_empty() {
        Color::ONE
    } else {
        m.colors[i0] * w + m.colors[i1] * u + m.colors[i2] * v
    };
    let pattern_point = match &m.pattern_from_mesh {
        Some(f) => f.transform_point3(point),
        None => point,
    };
    (
        Surface {
            point,
            normal,
            shading_normal,
            pattern_point,
        },
        MeshAttributes {
            uv,
            color,
            shadow_point,
        },
    )
}

/// Hanika's shadow-terminator offset: project `p` onto the tangent plane of each corner
/// (only where `p` lies below it, so flat and concave parts are left alone) and blend the
/// projections with the barycentrics. Zero normals (repaired ones) do not move the point.
#[inline]
fn terminator_point(p: Vec3, c: &[Vec3; 3], n: &[Vec3; 3], b: [f32; 3]) -> Vec3 {
    let mut shift = Vec3::ZERO;
    for k in 0..3 {
        let nk = n[k].normalize_or_zero();
        let below = (p - c[k]).dot(nk).min(0.0);
        shift -= nk * (below * b[k]);
    }
    p + shift
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unit square in z = 0 as two triangles, facing +z.
    fn quad() -> Mesh {
        Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            uvs: vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            ..Mesh::default()
        }
    }

    #[test]
    fn hit_uv_and_bounds() {
        let m = Arc::new(quad());
        m.check().unwrap();
        assert_eq!(m.bounds(), Aabb::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0)));
        let t = MeshTriangle::new(m.clone(), 1, None);
        let ray = Ray::new(Vec3::new(0.25, 0.75, 2.0), Vec3::NEG_Z);
        let hit = t.intersect(&ray, f32::INFINITY).unwrap();
        assert!((hit.t - 2.0).abs() < 1e-6);
        let (s, a) = t.surface_full(&ray, &hit);
        assert!((s.point - Vec3::new(0.25, 0.75, 0.0)).length() < 1e-6);
        assert_eq!(s.normal, Vec3::Z);
        // uv follows position on this square.
        assert!((a.uv - Vec2::new(0.25, 0.75)).length() < 1e-6);
        assert_eq!(a.color, Color::ONE);
        // The other triangle is missed by the same ray.
        let t0 = MeshTriangle::new(m, 0, None);
        assert!(t0.intersect(&ray, f32::INFINITY).is_none());
    }

    #[test]
    fn repair_drops_nan_and_degenerate_faces_and_keeps_materials_aligned() {
        let mut m = quad();
        m.positions.push(Vec3::new(f32::NAN, 0.0, 0.0)); // 4
        m.positions.push(Vec3::new(2.0, 0.0, 0.0)); // 5: collinear with 0 and 1
        m.triangles = vec![[0, 1, 4], [0, 1, 5], [0, 2, 3], [0, 1, 2]];
        m.face_materials = vec![0, 1, 2, 3];
        m.materials = vec![Material::default(); 4];
        m.uvs.extend([Vec2::new(f32::INFINITY, 0.0), Vec2::ZERO]);
        assert_eq!(m.check(), Err(MeshError::BadTriangle { face: 0 }));
        let r = m.repair();
        assert_eq!(
            r,
            Repairs {
                non_finite_faces: 1,
                degenerate_faces: 1,
                bad_attributes: 1
            }
        );
        assert_eq!(m.triangles, vec![[0, 2, 3], [0, 1, 2]]);
        assert_eq!(m.face_materials, vec![2, 3]);
        m.check().unwrap();
    }

    #[test]
    fn check_reports_out_of_range_index() {
        let mut m = quad();
        m.triangles.push([0, 1, 9]);
        assert_eq!(
            m.check(),
            Err(MeshError::IndexOutOfRange {
                face: 2,
                index: 9,
                count: 4
            })
        );
    }

    #[test]
    fn computed_normals_weld_split_vertices() {
        // A tent: two faces meeting at the ridge x = 0, with the ridge vertices duplicated
        // (as a file does at a uv seam). Faces tilt ±45° about z; the ridge normal is +y.
        let mut m = Mesh {
            positions: vec![
                Vec3::new(-1.0, 0.0, 0.0),
                Vec3::new(0.0, 1.0, 1.0),
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0), // duplicate of 2
                Vec3::new(0.0, 1.0, 1.0), // duplicate of 1
                Vec3::new(1.0, 0.0, 0.0),
            ],
            triangles: vec![[0, 1, 2], [3, 4, 5]],
            ..Mesh::default()
        };
        m.compute_normals();
        let left = Vec3::new(-1.0, 1.0, 0.0).normalize();
        assert!((m.normals[0] - left).length() < 1e-6, "{:?}", m.normals[0]);
        for i in 1..5 {
            assert!(
                (m.normals[i] - Vec3::Y).length() < 1e-6,
                "{i}: {:?}",
                m.normals[i]
            );
        }
    }

    #[test]
    fn terminator_point_lifts_onto_the_smooth_surface() {
        // A flat triangle whose vertex normals splay outwards (a coarse sphere patch):
        // the centroid rises above the flat face; normals equal to the face's leave it.
        let c = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let splay = [
            Vec3::new(-1.0, -1.0, 1.0).normalize(),
            Vec3::new(1.0, 0.0, 1.0).normalize(),
            Vec3::new(0.0, 1.0, 1.0).normalize(),
        ];
        let p = Vec3::new(1.0 / 3.0, 1.0 / 3.0, 0.0);
        let b = [1.0 / 3.0; 3];
        let q = terminator_point(p, &c, &splay, b);
        assert!(q.z > 0.0, "{q:?}");
        // Corner 1's normal (1,0,1)/√2: (p − c1)·n = (−2/3)/√2, so corner 1 lifts by
        // b·(2/3)/√2 along n; by symmetry corner 2 the same, corner 0 not at all
        // ((p − c0)·n0 = −(2/3)/√3 < 0 too). Sum the three by hand:
        let s2 = 2f32.sqrt();
        let s3 = 3f32.sqrt();
        let lift = |n: Vec3, d: f32| n * (-(d) / 3.0);
        let expect = p
            + lift(splay[0], -(2.0 / 3.0) / s3)
            + lift(splay[1], -(2.0 / 3.0) / s2)
            + lift(splay[2], -(2.0 / 3.0) / s2);
        assert!((q - expect).length() < 1e-6, "{q:?} vs {expect:?}");
        let flat = [Vec3::Z; 3];
        assert_eq!(terminator_point(p, &c, &flat, b), p);
    }

    #[test]
    fn baking_a_mirror_transform_keeps_outside_out() {
        let m = quad();
        let t = Transform::new(Affine3A::from_scale(Vec3::new(-1.0, 1.0, 1.0))).unwrap();
        let w = m.transformed(&t);
        let c = w.corners(0);
        let n = (c[1] - c[0]).cross(c[2] - c[0]).normalize();
        assert_eq!(n, Vec3::Z);
        assert_eq!(c[0], Vec3::ZERO);
        assert!(w.pattern_from_mesh.is_some());
    }

    #[test]
    fn instance_placement_moves_hits() {
        let m = Arc::new(quad());
        let tf = Arc::new(Transform::translate(Vec3::new(10.0, 0.0, 0.0)));
        let t = MeshTriangle::new(m, 0, Some(tf));
        let ray = Ray::new(Vec3::new(10.75, 0.25, 1.0), Vec3::NEG_Z);
        let hit = t.intersect(&ray, f32::INFINITY).unwrap();
        let (s, a) = t.surface_full(&ray, &hit);
        assert!((s.point - Vec3::new(10.75, 0.25, 0.0)).length() < 1e-5);
        assert_eq!(a.shadow_point, s.point);
        assert_eq!(
            t.bounds(),
            Aabb::new(Vec3::new(10.0, 0.0, 0.0), Vec3::new(11.0, 1.0, 0.0))
        );
    }
}
