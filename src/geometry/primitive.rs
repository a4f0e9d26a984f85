//! A primitive is a shape placed in the world: shape, optional transform, material and the
//! object it belongs to (a mesh's triangles share one object, so refraction's index stack
//! sees a closed mesh as one medium).

use super::{Shape, ShapeHit};
use crate::accel::BlockTriangle;
use crate::interaction::SurfaceInteraction;
use crate::math::{Aabb, Ray, Transform};

#[derive(Clone, Debug, PartialEq)]
pub struct Primitive {
    pub shape: Shape,
    /// `None` for shapes given directly in world space (the common, faster case).
    pub transform: Option<Box<Transform>>,
    /// Index into the scene's material table.
    pub material: u32,
    /// Index of the scene object this primitive belongs to.
    pub object: u32,
}

impl Primitive {
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<ShapeHit> {
        match &self.transform {
            None => self.shape.intersect(ray, t_max),
            Some(tf) => self.shape.intersect(&tf.ray_to_object(ray), t_max),
        }
    }

    /// Full surface data for a hit this primitive returned for `ray`.
    pub fn interaction(&self, ray: &Ray, hit: &ShapeHit, index: u32) -> SurfaceInteraction {
        self.interaction_with(ray, hit, index, self.transform.as_deref())
    }

    /// [`Primitive::interaction`] with the shape placed by `transform` instead of its own
    /// (a moving primitive's placement at the ray's time).
    pub fn interaction_with(
        &self,
        ray: &Ray,
        hit: &ShapeHit,
        index: u32,
        transform: Option<&Transform>,
    ) -> SurfaceInteraction {
        match transform {
            None => {
                let (s, a) = self.shape.surface_full(ray, hit);
                SurfaceInteraction {
                    t: hit.t,
                    point: s.point,
                    normal: s.normal,
                    shading_normal: s.shading_normal,
                    pattern_point: s.pattern_point,
                    uv: a.uv,
                    color: a.color,
                    shadow_point: a.shadow_point,
                    primitive: index,
                }
            }
            Some(tf) => {
                let local = tf.ray_to_object(ray);
                let (s, a) = self.shape.surface_full(&local, hit);
                SurfaceInteraction {
                    t: hit.t,
                    point: tf.point_to_world(s.point),
                    normal: tf.normal_to_world(s.normal),
                    shading_normal: tf.normal_to_world(s.shading_normal),
                    pattern_point: s.pattern_point,
                    uv: a.uv,
                    color: a.color,
                    shadow_point: tf.point_to_world(a.shadow_point),
                    primitive: index,
                }
            }
        }
    }

    /// This primitive as the wide BVH's triangle blocks test it, when its own test is
    /// exactly the scalar triangle test in world space: a triangle or a mesh triangle,
    /// with no transform and no instance placement. `None` for everything else.
    pub fn block_triangle(&self) -> Option<BlockTriangle> {
        if self.transform.is_some() {
            return None;
        }
        match &self.shape {
            Shape::Triangle(t) => Some(BlockTriangle {
                v0: t.v0,
                e1: t.e1,
                e2: t.e2,
            }),
            Shape::MeshTriangle(t) if t.placement.is_none() => Some(BlockTriangle::from_corners(
                t.mesh.corners(t.index as usize),
            )),
            _ => None,
        }
    }

    /// World-space bounds, or `None` for unbounded shapes.
    pub fn bounds(&self) -> Option<Aabb> {
        let b = self.shape.bounds()?;
        Some(match &self.transform {
            None => b,
            Some(tf) => b.transformed(&tf.world_from_object),
        })
    }
}
