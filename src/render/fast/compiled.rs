//! Stage 4 → 7 (fast path) — the scene's primitives laid out for the SIMD kernels.
//!
//! A small scene (at most [`BRUTE_FORCE_MAX`] primitives) is traced by testing every
//! primitive against eight rays at once: with a handful of objects that beats any tree,
//! and it needs no ray coherence, so reflected and refracted rays run as fast as primary
//! ones. Spheres, planes, boxes (placed by any transform) and cylinders have SIMD
//! kernels; any other primitive is tested lane by lane with its own scalar code. Larger
//! scenes go through the scene's accelerator, one lane at a time.

use crate::geometry::Shape;
use crate::math::Vec3;
use crate::scene::Scene;
use glam::{Affine3A, Mat3, Mat3A};

/// Scenes with more primitives than this use the accelerator instead of brute force.
pub const BRUTE_FORCE_MAX: usize = 48;

/// An affine map as the columns glam multiplies with: `x·c0 + y·c1 + z·c2 (+ c3)`.
#[derive(Clone, Copy, Debug)]
pub struct Columns {
    pub c: [Vec3; 4],
}

impl Columns {
    fn affine(a: &Affine3A) -> Self {
        Columns {
            c: [
                a.matrix3.x_axis.into(),
                a.matrix3.y_axis.into(),
                a.matrix3.z_axis.into(),
                a.translation.into(),
            ],
        }
    }
    fn linear(m: &Mat3A) -> Self {
        Columns {
            c: [
                m.x_axis.into(),
                m.y_axis.into(),
                m.z_axis.into(),
                Vec3::ZERO,
            ],
        }
    }
}

/// A box's placement: to object space for the test, back to world for the surface.
#[derive(Clone, Copy, Debug)]
pub struct Placement {
    pub object_from_world: Columns,
    pub world_from_object: Columns,
    /// The inverse transpose, for normals.
    pub normal_to_world: Columns,
}

/// One primitive as the kernels see it.
#[derive(Clone, Copy, Debug)]
pub enum FastShape {
    Sphere {
        center: Vec3,
        radius: f32,
    },
    Plane {
        point: Vec3,
        normal: Vec3,
    },
    Cuboid {
        min: Vec3,
        max: Vec3,
        placement: Option<Placement>,
    },
    Cylinder {
        base: Vec3,
        axis: Vec3,
        radius: f32,
        height: f32,
        capped: bool,
    },
    /// Tested and shaded lane by lane through [`crate::geometry::Primitive`].
    Scalar,
}

/// The scene's primitives for the kernels, in the scene's order (index = primitive id).
#[derive(Clone, Debug)]
pub struct Compiled {
    pub shapes: Vec<FastShape>,
    /// True: test every primitive (small scene); false: use the scene's accelerator.
    pub brute_force: bool,
    /// The primitives outside the accelerator (planes), tested against every ray.
    pub unbounded: Vec<u32>,
}

impl Compiled {
    pub fn new(scene: &Scene) -> Compiled {
        let brute_force = scene.primitives.len() <= BRUTE_FORCE_MAX;
        let shapes = if brute_force {
            scene.primitives.iter().map(fast_shape).collect()
        } else {
            Vec::new()
        };
        let unbounded = (0..scene.primitives.len() as u32)
            .filter(|&k| scene.primitives[k as usize].bounds().is_none())
            .collect();
        Compiled {
            shapes,
            brute_force,
            unbounded,
        }
    }

    /// How many primitives run through a SIMD kernel (the rest go lane by lane).
    pub fn simd_count(&self) -> usize {
        self.shapes
            .iter()
            .filter(|s| !matches!(s, FastShape::Scalar))
            .count()
    }
}

fn fast_shape(p: &crate::geometry::Primitive) -> FastShape {
    let placement = p.transform.as_ref().map(|tf| {
        let m = Mat3::from(tf.object_from_world.matrix3).transpose();
        Placement {
            object_from_world: Columns::affine(&tf.object_from_world),
            world_from_object: Columns::affine(&tf.world_from_object),
            // Exactly as `Transform::new` builds its private normal matrix.
            normal_to_world: Columns::linear(&Mat3A::from(m)),
        }
    });
    match (&p.shape, placement) {
        (Shape::Sphere(s), None) => FastShape::Sphere {
            center: s.center,
            radius: s.radius,
        },
        (Shape::Plane(s), None) => FastShape::Plane {
            point: s.point,
            normal: s.normal,
        },
        (Shape::Cuboid(s), placement) => FastShape::Cuboid {
            min: s.min,
            max: s.max,
            placement,
        },
        (Shape::Cylinder(c), None) => {
            // The cylinder keeps its axis and height private; they are recomputed here
            // with the constructor's arithmetic.
            let height = (c.top - c.base).length();
            FastShape::Cylinder {
                base: c.base,
                axis: (c.top - c.base) / height,
                radius: c.radius,
                height,
                capped: c.capped,
            }
        }
        _ => FastShape::Scalar,
    }
}
