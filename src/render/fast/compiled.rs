//! Stage 4 → 7 (fast path) — the scene's primitives laid out for the SIMD kernels.
//!
//! A small scene (at most [`BRUTE_FORCE_MAX`] primitives) is traced by testing every
//! primitive against sixteen rays at once: with a handful of objects that beats any tree,
//! and it needs no ray coherence, so reflected and refracted rays run as fast as primary
//! ones. Spheres, planes, boxes (placed by any transform) and cylinders have SIMD
//! kernels; any other primitive is tested lane by lane with its own scalar code. Larger
//! scenes go through the scene's batched queries (packets and streams of the wide BVH).

use crate::geometry::{Primitive, Shape};
use crate::math::Vec3;
use crate::scene::Scene;
use crate::shading::{ExtendedLight, Material};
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

/// A ball around a primitive, padded so that float rounding never leaves part of the
/// primitive outside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ball {
    pub center: Vec3,
    pub radius: f32,
}

/// Relative padding of every bounding ball, and the slack of a cone's cosine: far more than
/// the few ulps by which the kernels' dot products can be off, so culling stays conservative.
const BALL_PAD: f32 = 1e-2;
const COS_SLACK: f32 = 1e-4;

/// The directions from one apex (the eye, or a light) that can meet a ball: a unit ray
/// direction `d` from the apex toward the ball satisfies `d · axis ≥ cos` whenever the ray
/// meets it. Packets of rays sharing the apex skip a primitive when no lane is inside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    pub axis: Vec3,
    pub cos: f32,
}

impl Cone {
    /// The cone from `apex` around `ball`; `None` when the apex is inside the ball (or the
    /// numbers are not finite), where no cone bounds the directions.
    pub fn toward(apex: Vec3, ball: Ball) -> Option<Cone> {
        let to = ball.center - apex;
        let distance = to.length();
        if !(distance.is_finite() && ball.radius.is_finite()) || distance <= ball.radius * 1.01 {
            return None;
        }
        let sin = ball.radius / distance;
        Some(Cone {
            axis: to / distance,
            cos: (1.0 - sin * sin).max(0.0).sqrt() - COS_SLACK,
        })
    }

    /// The same cone for rays travelling *toward* the apex (shadow rays to a light): a ray
    /// from a point with unit direction `d` to the apex can cross the ball only if
    /// `d · axis ≥ cos` (its reversal leaves the apex inside the cone).
    pub fn reversed(self) -> Cone {
        Cone {
            axis: -self.axis,
            cos: self.cos,
        }
    }
}

/// The scene's primitives for the kernels, in the scene's order (index = primitive id).
#[derive(Clone, Debug)]
pub struct Compiled {
    pub shapes: Vec<FastShape>,
    /// With `brute_force`, the scene's primitives as the kernels test them: a moving item
    /// whose placement is the same over the whole shutter (an animated object in a frame
    /// without motion blur) carries that placement as its transform.
    pub placed: Vec<Primitive>,
    /// True: test every primitive (small scene); false: the scene's batched queries.
    pub brute_force: bool,
    /// The primitives outside the accelerator (planes), tested against every ray.
    pub unbounded: Vec<u32>,
    /// Each of `unbounded` with its point and normal where it is a plane without a
    /// transform (the plane kernel tests it), else `None` (tested lane by lane).
    pub planes: Vec<(u32, Option<(Vec3, Vec3)>)>,
    /// A bounding ball per primitive of `shapes`; `None` for unbounded ones.
    pub balls: Vec<Option<Ball>>,
    /// Per light (the scene's order), per primitive: the reversed cone of shadow rays to
    /// that light that can be blocked by the primitive (`None`: always test).
    pub light_cones: Vec<Vec<Option<Cone>>>,
    /// The same per extended light (`Scene::extended_lights`): a spot's cones from its
    /// position; none for directional and area lights (their rays do not share an end).
    pub extended_cones: Vec<Vec<Option<Cone>>>,
    /// Which material and light features the scene uses, so the kernels skip the others.
    pub features: Features,
    /// Why the kernels cannot render this scene (a feature they do not model), if so:
    /// [`super::FastRenderer`] then renders its frames with the scalar renderer.
    pub unsupported: Option<&'static str>,
}

/// The features beyond the lecture's Whitted model a scene uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Features {
    /// A material emits light of its own.
    pub emission: bool,
    /// A material's reflectance follows Fresnel's equations (or Schlick's).
    pub fresnel: bool,
    /// A transparent object absorbs (Beer–Lambert).
    pub absorption: bool,
    /// A material is transparent.
    pub transparent: bool,
    /// An area light is seen by camera, reflected and refracted rays.
    pub visible_lights: bool,
}

impl Features {
    pub fn of(scene: &Scene) -> Features {
        use crate::shading::FresnelMode;
        let m = &scene.materials;
        Features {
            emission: m.iter().any(|m| m.emission != Vec3::ZERO),
            fresnel: m.iter().any(|m| m.fresnel != FresnelMode::Off),
            absorption: m.iter().any(|m| m.absorption != Vec3::ZERO),
            transparent: m.iter().any(Material::is_transparent),
            visible_lights: scene
                .extended_lights
                .iter()
                .any(|l| matches!(l, ExtendedLight::Area(a) if a.visible)),
        }
    }
}

/// What in `scene` the kernels do not model, if anything: nothing (every light, material,
/// filter, sampler, lens, adaptive sampling and motion); kept as the place where a feature
/// added to the scene format waits until the kernels render it.
pub fn unsupported(_scene: &Scene) -> Option<&'static str> {
    None
}

impl Compiled {
    pub fn new(scene: &Scene) -> Compiled {
        // Primitives that move within the shutter are intersected at each ray's time by
        // the scene itself; one placed for the whole frame is a still primitive here.
        let fixed: Option<Vec<_>> = scene.moving().iter().map(|m| m.fixed()).collect();
        let brute_force = scene.primitives.len() <= BRUTE_FORCE_MAX && fixed.is_some();
        let placed: Vec<Primitive> = if brute_force {
            let start = scene.moving_start();
            let fixed = fixed.unwrap_or_default();
            (scene.primitives.iter().enumerate())
                .map(
                    |(k, p)| match k.checked_sub(start).and_then(|j| fixed.get(j)) {
                        Some(tf) => Primitive {
                            transform: Some(Box::new(**tf)),
                            ..p.clone()
                        },
                        None => p.clone(),
                    },
                )
                .collect()
        } else {
            Vec::new()
        };
        let shapes = placed.iter().map(fast_shape).collect();
        let unbounded: Vec<u32> = (0..scene.primitives.len() as u32)
            .filter(|&k| scene.primitives[k as usize].bounds().is_none())
            .collect();
        let balls: Vec<Option<Ball>> = placed.iter().map(ball_of).collect();
        let light_cones = scene
            .lights
            .iter()
            .map(|light| {
                let crate::shading::Light::Point(l) = light;
                balls
                    .iter()
                    .map(|b| {
                        b.and_then(|b| Cone::toward(l.position, b))
                            .map(Cone::reversed)
                    })
                    .collect()
            })
            .collect();
        let extended_cones = scene
            .extended_lights
            .iter()
            .map(|light| {
                balls
                    .iter()
                    .map(|b| match (light, b) {
                        (ExtendedLight::Spot(s), Some(b)) => {
                            Cone::toward(s.position, *b).map(Cone::reversed)
                        }
                        _ => None,
                    })
                    .collect()
            })
            .collect();
        let planes = unbounded
            .iter()
            .map(|&k| match &scene.primitives[k as usize] {
                Primitive {
                    shape: Shape::Plane(p),
                    transform: None,
                    ..
                } => (k, Some((p.point, p.normal))),
                _ => (k, None),
            })
            .collect();
        Compiled {
            shapes,
            placed,
            planes,
            brute_force,
            unbounded,
            balls,
            light_cones,
            extended_cones,
            features: Features::of(scene),
            unsupported: unsupported(scene),
        }
    }

    /// Fills `out` (one slot per primitive) with the cones from the eye at `eye`.
    pub fn eye_cones(&self, eye: Vec3, out: &mut [Option<Cone>; BRUTE_FORCE_MAX]) {
        for (slot, ball) in out.iter_mut().zip(&self.balls) {
            *slot = ball.and_then(|b| Cone::toward(eye, b));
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

/// A padded ball around `p`: the sphere itself, else around its world bounds.
fn ball_of(p: &Primitive) -> Option<Ball> {
    let (center, radius) = match (&p.shape, &p.transform) {
        (Shape::Sphere(s), None) => (s.center, s.radius),
        _ => {
            let b = p.bounds()?;
            ((b.min + b.max) * 0.5, (b.max - b.min).length() * 0.5)
        }
    };
    let radius = radius * (1.0 + BALL_PAD) + center.abs().max_element() * f32::EPSILON * 4.0;
    (center.is_finite() && radius.is_finite()).then_some(Ball { center, radius })
}

fn fast_shape(p: &Primitive) -> FastShape {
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
