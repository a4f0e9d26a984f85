//! Stage 2 — what rays hit. One file per shape, each opening with its parameter table; the
//! closed set of shapes is the [`Shape`] enum, matched once per primitive test.
//!
//! Intersection is two-phase (as in Mitsuba): [`Shape::intersect`] finds only the
//! parameter `t` and a few numbers the shape needs later ([`ShapeHit`]); the full surface
//! data ([`Surface`]) is computed by [`Shape::surface`] for the closest hit alone.

mod cone;
mod cuboid;
mod cylinder;
mod disk;
mod instance;
mod mesh;
mod plane;
mod primitive;
mod sphere;
mod triangle;

pub use cone::Cone;
pub use cuboid::Cuboid;
pub use cylinder::Cylinder;
pub use disk::Disk;
pub use instance::{MeshBlas, MeshInstance};
pub use mesh::{
    Mesh, MeshAttributes, MeshError, MeshTriangle, Repairs, double_area, intersect_triangle,
    surface_of_triangle,
};
pub use plane::Plane;
pub use primitive::Primitive;
pub use sphere::Sphere;
pub use triangle::Triangle;

use crate::math::{Aabb, Ray, Vec3};

/// The cheap result of an intersection test: the ray parameter and shape-specific data
/// (barycentrics for triangles, which part was hit for cylinders and cones).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeHit {
    pub t: f32,
    pub u: f32,
    pub v: f32,
    pub part: u32,
}

impl ShapeHit {
    pub fn at(t: f32) -> Self {
        Self {
            t,
            u: 0.0,
            v: 0.0,
            part: 0,
        }
    }
    /// A triangle's hit at `t` with barycentrics `u`, `v` (as the triangle tests return).
    pub fn barycentric(t: f32, u: f32, v: f32) -> Self {
        Self { t, u, v, part: 0 }
    }
    pub fn part(t: f32, part: u32) -> Self {
        Self {
            t,
            u: 0.0,
            v: 0.0,
            part,
        }
    }
}

/// Surface data at a hit, in the shape's own space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// The hit point, re-projected onto the surface to cut the rounding error of `o + t·d`.
    pub point: Vec3,
    /// Unit geometric normal pointing out of the solid (or along the winding for triangles).
    pub normal: Vec3,
    /// Unit normal used for shading (interpolated vertex normals), same side as `normal`.
    pub shading_normal: Vec3,
    /// Where patterns are evaluated: usually `point`; disks use their own frame.
    pub pattern_point: Vec3,
}

impl Surface {
    pub fn flat(point: Vec3, normal: Vec3) -> Self {
        Self {
            point,
            normal,
            shading_normal: normal,
            pattern_point: point,
        }
    }
}

/// Every built-in shape, in its own (object) space.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Sphere(Sphere),
    Plane(Plane),
    Cuboid(Cuboid),
    Cylinder(Cylinder),
    Cone(Cone),
    Disk(Disk),
    Triangle(Triangle),
    /// One triangle of a shared [`Mesh`].
    MeshTriangle(MeshTriangle),
    /// A placement of a shared mesh with its own BVH (two-level instancing).
    MeshInstance(MeshInstance),
}

impl Shape {
    /// The nearest hit with `0 < t < t_max`, if any.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<ShapeHit> {
        match self {
            Shape::Sphere(s) => s.intersect(ray, t_max),
            Shape::Plane(s) => s.intersect(ray, t_max),
            Shape::Cuboid(s) => s.intersect(ray, t_max),
            Shape::Cylinder(s) => s.intersect(ray, t_max),
            Shape::Cone(s) => s.intersect(ray, t_max),
            Shape::Disk(s) => s.intersect(ray, t_max),
            Shape::Triangle(s) => s.intersect(ray, t_max),
            Shape::MeshTriangle(s) => s.intersect(ray, t_max),
            Shape::MeshInstance(s) => s.intersect(ray, t_max),
        }
    }

    /// Surface data for a hit returned by [`Shape::intersect`] on the same ray.
    pub fn surface(&self, ray: &Ray, hit: &ShapeHit) -> Surface {
        match self {
            Shape::Sphere(s) => s.surface(ray, hit),
            Shape::Plane(s) => s.surface(ray, hit),
            Shape::Cuboid(s) => s.surface(ray, hit),
            Shape::Cylinder(s) => s.surface(ray, hit),
            Shape::Cone(s) => s.surface(ray, hit),
            Shape::Disk(s) => s.surface(ray, hit),
            Shape::Triangle(s) => s.surface(ray, hit),
            Shape::MeshTriangle(s) => s.surface(ray, hit),
            Shape::MeshInstance(s) => s.surface(ray, hit),
        }
    }

    /// Object-space bounds; `None` for unbounded shapes (planes), which accelerators keep
    /// outside their structures.
    pub fn bounds(&self) -> Option<Aabb> {
        match self {
            Shape::Sphere(s) => Some(s.bounds()),
            Shape::Plane(_) => None,
            Shape::Cuboid(s) => Some(s.bounds()),
            Shape::Cylinder(s) => Some(s.bounds()),
            Shape::Cone(s) => Some(s.bounds()),
            Shape::Disk(s) => Some(s.bounds()),
            Shape::Triangle(s) => Some(s.bounds()),
            Shape::MeshTriangle(s) => Some(s.bounds()),
            Shape::MeshInstance(s) => Some(s.bounds()),
        }
    }

    /// The scene-file name of the shape.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Sphere(_) => "sphere",
            Shape::Plane(_) => "plane",
            Shape::Cuboid(_) => "box",
            Shape::Cylinder(_) => "cylinder",
            Shape::Cone(_) => "cone",
            Shape::Disk(_) => "disk",
            Shape::Triangle(_) => "triangle",
            Shape::MeshTriangle(_) | Shape::MeshInstance(_) => "mesh",
        }
    }

    /// [`Shape::surface`] plus the uv, vertex colour and shadow-ray origin that meshes
    /// carry (other shapes: uv 0, white, the hit point).
    pub fn surface_full(&self, ray: &Ray, hit: &ShapeHit) -> (Surface, MeshAttributes) {
        match self {
            Shape::MeshTriangle(s) => s.surface_full(ray, hit),
            Shape::MeshInstance(s) => s.surface_full(ray, hit),
            other => {
                let s = other.surface(ray, hit);
                (s, MeshAttributes::plain(s.point))
            }
        }
    }
}

/// Roots of `a·t² + 2·b·t + c = 0` in increasing order, computed without cancellation.
/// A double root (tangent ray) counts as no root, as in the lecture.
#[inline]
pub(crate) fn solve_quadratic_half_b(a: f32, b: f32, c: f32) -> Option<(f32, f32)> {
    let disc = b * b - a * c;
    if disc <= 0.0 || a == 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let q = -(b + sq.copysign(b));
    let (t0, t1) = (q / a, c / q);
    Some(if t0 <= t1 { (t0, t1) } else { (t1, t0) })
}

/// The nearest of two sorted roots inside `(0, t_max)`.
#[inline]
pub(crate) fn nearest_root(t0: f32, t1: f32, t_max: f32) -> Option<f32> {
    if t0 > 0.0 && t0 < t_max {
        Some(t0)
    } else if t1 > 0.0 && t1 < t_max {
        Some(t1)
    } else {
        None
    }
}

/// Bounds of a disk with centre `c`, unit normal `n` and radius `r`.
pub(crate) fn disk_bounds(c: Vec3, n: Vec3, r: f32) -> Aabb {
    let e = (Vec3::ONE - n * n).max(Vec3::ZERO);
    let e = Vec3::new(e.x.sqrt(), e.y.sqrt(), e.z.sqrt()) * r;
    Aabb::new(c - e, c + e)
}

/// Two unit vectors that make a right-handed frame with the unit vector `n`
/// (Duff et al., "Building an Orthonormal Basis, Revisited", 2017).
pub(crate) fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}
