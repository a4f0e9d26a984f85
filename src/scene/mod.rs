//! Stage 4 — the scene: what every loader produces ([`SceneDesc`], plain data anyone can
//! build in code) and what the renderer consumes ([`Scene`]: validated, with primitives
//! laid out and an accelerator built over them).

pub mod animation;
mod builtin;
mod desc;
mod packet;
pub(crate) use packet::Entering;

pub use builtin::default_scene_toml;
pub use desc::{MeshObjectDesc, MovingObjectDesc, ObjectDesc, RenderSettings, SceneDesc};

use crate::accel::{Accel, AccelKind, TraversalStats};
use crate::camera::{Camera, CameraError};
use crate::geometry::{Mesh, MeshBlas, MeshError, MeshInstance, MeshTriangle, Primitive, Shape};
use crate::interaction::SurfaceInteraction;
use crate::math::{Aabb, Color, Motion, Ray, Transform, Vec3};
use crate::sampling::sampler::Dims;
use crate::shading::{ExtendedLight, Light, Material};
use animation::{FramePlacement, Placements};
use std::collections::HashMap;
use std::sync::Arc;

/// Why a [`SceneDesc`] cannot become a [`Scene`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildError {
    #[error("{0}")]
    Camera(CameraError),
    #[error("object {object} refers to material {material}, but there are only {count}")]
    MissingMaterial {
        object: usize,
        material: usize,
        count: usize,
    },
    #[error("object {object} has non-finite bounds (a NaN or infinite coordinate)")]
    NonFinite { object: usize },
    #[error("mesh {mesh}{} is invalid: {error}", name.as_deref().map(|n| format!(" `{n}`")).unwrap_or_default())]
    InvalidMesh {
        mesh: usize,
        name: Option<String>,
        error: MeshError,
    },
    #[error("image of {width}x{height} pixels is too large")]
    ImageTooLarge { width: u32, height: u32 },
    #[error("moving object {object} cannot be placed (a singular transform at some time)")]
    BadMotion { object: usize },
    #[error("moving object {object} is unbounded (a plane cannot move)")]
    UnboundedMotion { object: usize },
}

/// Two surfaces closer than this many times the scene's scale along a ray are one place
/// (see [`Scene::intersect`]): a little above the rounding of hit points and below the
/// offset given to secondary rays' origins.
pub const COINCIDENT: f32 = 1.0 / 65536.0;

/// The largest coordinate magnitude among the bounded objects, the camera and the planes'
/// points: rounding errors of hit points scale with it.
/// Where the coincident rule must look beside a hit on one primitive.
#[derive(Clone, Debug)]
enum Near {
    /// Opaque, or no opaque surface comes within the margin: never.
    Never,
    /// Only where the hit point lies in one of these reaches of opaque neighbours.
    Within(Box<[Reach]>),
    /// Always (an unbounded glass surface, or more pairs than the table examines).
    Always,
}

/// Where an opaque neighbour may come within the margin of a point: its box grown by the
/// margin, or the slab of a plane `|(p − point) · normal| ≤ margin`.
#[derive(Clone, Copy, Debug)]
enum Reach {
    Box(Aabb),
    Slab {
        point: Vec3,
        normal: Vec3,
        margin: f32,
    },
}

impl Reach {
    #[inline]
    fn holds(&self, p: Vec3) -> bool {
        match *self {
            Reach::Box(b) => b.min.cmple(p).all() && p.cmple(b.max).all(),
            Reach::Slab {
                point,
                normal,
                margin,
            } => (p - point).dot(normal).abs() <= margin,
        }
    }
}

/// Per primitive of `prims`: where an opaque primitive may come within `margin` of it, if
/// it is transparent (their boxes, the transparent one grown by `margin`, overlap, or a
/// plane passes within `margin` of that box). `boxes[i]` bounds item `i` over the shutter;
/// the primitives past them are the unbounded ones. A hit elsewhere cannot have an opaque
/// surface within the rule's stretch, so the rule skips it. Pairs beyond a budget are not
/// examined: every transparent primitive is then [`Near::Always`] (the rule's query is
/// always right, only slower).
fn coincidence_table(
    prims: &[Primitive],
    boxes: &[Aabb],
    materials: &[Material],
    margin: f32,
) -> Vec<Near> {
    let transparent = |p: &Primitive| {
        materials
            .get(p.material as usize)
            .is_some_and(Material::is_transparent)
    };
    let flags: Vec<bool> = prims.iter().map(transparent).collect();
    let glass = flags.iter().filter(|&&t| t).count();
    let all = |t: &bool| if *t { Near::Always } else { Near::Never };
    if glass == 0 || glass * (prims.len() - glass) > 1 << 22 {
        return flags.iter().map(all).collect();
    }
    let grow = |b: &Aabb| {
        Aabb {
            min: b.min - Vec3::splat(margin),
            max: b.max + Vec3::splat(margin),
        }
        .padded()
    };
    let opaque: Vec<usize> = (0..prims.len()).filter(|&i| !flags[i]).collect();
    (0..prims.len())
        .map(|i| {
            let Some(b) = boxes.get(i).filter(|_| flags[i]) else {
                // Opaque, or an unbounded transparent surface: the rule as it is.
                return all(&flags[i]);
            };
            let grown = grow(b);
            let mut reach = Vec::new();
            for &o in &opaque {
                match (boxes.get(o), &prims[o]) {
                    (Some(ob), _) => {
                        if ob.min.cmple(grown.max).all() && grown.min.cmple(ob.max).all() {
                            reach.push(Reach::Box(grow(ob)));
                        }
                    }
                    (
                        None,
                        Primitive {
                            shape: crate::geometry::Shape::Plane(pl),
                            transform: None,
                            ..
                        },
                    ) => {
                        // Near unless the whole box lies beyond `margin` on one side.
                        let r = (grown.extent() * 0.5).dot(pl.normal.abs());
                        if (grown.center() - pl.point).dot(pl.normal).abs() <= r + margin {
                            // Twice the margin: the hit point's own rounding.
                            reach.push(Reach::Slab {
                                point: pl.point,
                                normal: pl.normal,
                                margin: 2.0 * margin,
                            });
                        }
                    }
                    _ => return Near::Always,
                }
            }
            if reach.is_empty() {
                Near::Never
            } else {
                Near::Within(reach.into_boxed_slice())
            }
        })
        .collect()
}

fn spawn_scale(bounds: &Aabb, camera: &crate::camera::CameraDesc, planes: &[Primitive]) -> f32 {
    let mut s = camera
        .position
        .abs()
        .max_element()
        .max(camera.look_at.abs().max_element());
    if !bounds.is_empty() {
        s = s
            .max(bounds.min.abs().max_element())
            .max(bounds.max.abs().max_element());
    }
    for p in planes {
        if let Shape::Plane(plane) = &p.shape {
            let point = p
                .transform
                .as_ref()
                .map_or(plane.point, |t| t.point_to_world(plane.point));
            s = s.max(point.abs().max_element());
        }
    }
    if s.is_finite() && s > 0.0 { s } else { 1.0 }
}

/// The scene's accelerator over the item boxes `bounds`, told which of the still items
/// (`still`, the first ones) are plain triangles, tested in blocks by the wide BVH. Moving
/// items follow and are never blocks: they are tested at the ray's time.
fn build_accel(kind: AccelKind, still: &[Primitive], bounds: &[Aabb]) -> Accel {
    let triangles: Vec<_> = still.iter().map(Primitive::block_triangle).collect();
    Accel::build_with_triangles(kind, bounds, &triangles)
}

/// Largest image the renderer allocates: 2^28 pixels (3 GiB of float RGB).
pub const MAX_PIXELS: u64 = 1 << 28;

/// Places each mesh object. A mesh used once becomes one primitive per triangle (its
/// transform baked into a copy of the vertices), all with the object's id. A shared mesh
/// (`MeshObjectDesc::shared`: instanced) becomes one [`MeshInstance`] primitive per
/// placement and material group, over a bottom-level BVH built once per mesh and group:
/// the two-level structure of `geometry::instance`. A moving mesh, or one a sequence
/// animates (`animated` says which object ids), is placed the same two-level way, into
/// `moving` with its motion, whatever `shared` says. A mesh's own materials are appended
/// to `materials` once per distinct mesh.
fn place_meshes(
    meshes: Vec<MeshObjectDesc>,
    materials: &mut Vec<Material>,
    object_names: &mut Vec<Option<String>>,
    out: &mut Vec<Primitive>,
    moving: &mut Vec<(Primitive, Option<Motion>)>,
    animated: &dyn Fn(u32) -> bool,
) -> Result<(), BuildError> {
    // Per distinct mesh (by pointer): checked once, its materials' offset in the table.
    let mut seen: Vec<(*const Mesh, u32)> = Vec::new();
    // Bottom levels of each shared mesh, built when first placed.
    let mut levels: HashMap<*const Mesh, Levels> = HashMap::new();
    for (k, obj) in meshes.into_iter().enumerate() {
        let object = object_names.len() as u32;
        if let Some(m) = obj.material.filter(|&m| m >= materials.len()) {
            return Err(BuildError::MissingMaterial {
                object: object as usize,
                material: m,
                count: materials.len(),
            });
        }
        let key = Arc::as_ptr(&obj.mesh);
        let base = match seen.iter().find(|s| s.0 == key) {
            Some(&(_, base)) => base,
            None => {
                obj.mesh.check().map_err(|error| BuildError::InvalidMesh {
                    mesh: k,
                    name: obj.name.clone(),
                    error,
                })?;
                let base = materials.len() as u32;
                if obj.material.is_none() {
                    if obj.mesh.materials.is_empty() {
                        materials.push(Material::default());
                    } else {
                        materials.extend(obj.mesh.materials.iter().cloned());
                    }
                }
                seen.push((key, base));
                base
            }
        };
        object_names.push(obj.name);
        let transform = obj.transform.filter(|t| !t.is_identity());
        let moves = obj.motion.is_some() || animated(object);
        if obj.shared || moves {
            let levels = levels.entry(key).or_default();
            let groups: Vec<(u32, Arc<MeshBlas>)> = if obj.material.is_some()
                || obj.mesh.face_materials.is_empty()
            {
                let all = levels.whole.get_or_insert_with(|| {
                    let all = (0..obj.mesh.triangles.len() as u32).collect();
                    Arc::new(MeshBlas::new(obj.mesh.clone(), all))
                });
                vec![(obj.material.map_or(base, |m| m as u32), all.clone())]
            } else {
                levels
                    .by_material
                    .get_or_insert_with(|| {
                        material_groups(&obj.mesh)
                            .into_iter()
                            .map(|(m, tris)| (m, Arc::new(MeshBlas::new(obj.mesh.clone(), tris))))
                            .collect()
                    })
                    .iter()
                    .map(|(m, blas)| (base + m, blas.clone()))
                    .collect()
            };
            for (material, blas) in groups {
                if blas.triangles.is_empty() {
                    continue;
                }
                let prim = Primitive {
                    shape: Shape::MeshInstance(MeshInstance::new(blas)),
                    transform: transform.map(Box::new),
                    material,
                    object,
                };
                if prim.bounds().is_some_and(|b| !b.is_finite()) {
                    return Err(BuildError::NonFinite {
                        object: object as usize,
                    });
                }
                if moves {
                    moving.push((prim, obj.motion.clone()));
                } else {
                    out.push(prim);
                }
            }
            continue;
        }
        let mesh = match transform {
            None => obj.mesh,
            Some(t) => Arc::new(obj.mesh.transformed(&t)),
        };
        out.reserve(mesh.triangles.len());
        for i in 0..mesh.triangles.len() {
            let material = match obj.material {
                Some(m) => m as u32,
                None => base + mesh.face_materials.get(i).copied().unwrap_or(0),
            };
            let prim = Primitive {
                shape: Shape::MeshTriangle(MeshTriangle::new(mesh.clone(), i as u32, None)),
                transform: None,
                material,
                object,
            };
            if prim.bounds().is_some_and(|b| !b.is_finite()) {
                return Err(BuildError::NonFinite {
                    object: object as usize,
                });
            }
            out.push(prim);
        }
    }
    Ok(())
}

/// A primitive that moves: tested at the ray's time, after its bounds over the shutter.
/// Its placement at shutter time `t` is `motion(t) · frame(t) · transform`.
#[derive(Debug, Clone)]
pub struct Moving {
    /// The object's own `motion` over the shutter, if it has one.
    pub motion: Option<Motion>,
    /// An animated object's placement in the sequence's current frame
    /// ([`animation::Sequence`]), if it is one.
    pub frame: Option<FramePlacement>,
    /// `world_from_object` while it is the same over the whole shutter (an animated
    /// object without motion blur): inverted once a frame, not once a ray.
    fixed: Option<Transform>,
    /// World bounds over the whole shutter (in a sequence, the current frame's).
    pub bounds: Aabb,
}

impl Moving {
    /// The placement at shutter time `t`, before the object's own transform; `None`
    /// where an animated placement is singular.
    #[inline]
    pub fn affine_at(&self, t: f32) -> Option<glam::Affine3A> {
        Some(match (&self.motion, &self.frame) {
            (Some(m), None) => m.affine_at(t),
            (None, Some(f)) => f.affine_at(t)?,
            (Some(m), Some(f)) => m.affine_at(t) * f.affine_at(t)?,
            (None, None) => glam::Affine3A::IDENTITY,
        })
    }

    /// `world_from_object` over the whole shutter, when it does not change (an animated
    /// object in a frame without motion blur, and no `motion` of its own).
    #[inline]
    pub fn fixed(&self) -> Option<&Transform> {
        self.fixed.as_ref()
    }

    /// `world_from_object` at shutter time `t` for an object whose own transform is
    /// `base`; `None` where it is singular.
    #[inline]
    pub fn transform_at(&self, t: f32, base: Option<&Transform>) -> Option<Transform> {
        if let Some(f) = self.fixed {
            return Some(f);
        }
        let m = self.affine_at(t)?;
        Transform::new(match base {
            None => m,
            Some(b) => m * b.world_from_object,
        })
    }
}

/// Lays out the moving objects as primitives (shape and own transform; the motion apart)
/// with their bounds over the shutter: first the moving meshes and animated shapes
/// `placed` already, then the moving shapes of `moving` (their object ids numbered from
/// `object_names.len()`). An object a sequence animates is bounded over the whole
/// sequence (`Placements::sweep`), then over its own motion.
fn place_moving(
    placed: Vec<(Primitive, Option<Motion>)>,
    moving: Vec<MovingObjectDesc>,
    materials: usize,
    object_names: &mut Vec<Option<String>>,
    shutter: [f32; 2],
    placements: Option<&Placements>,
) -> Result<(Vec<Primitive>, Vec<Moving>), BuildError> {
    let mut prims = Vec::with_capacity(placed.len() + moving.len());
    let mut out = Vec::with_capacity(prims.capacity());
    for m in moving {
        let object = object_names.len();
        if m.object.material >= materials {
            return Err(BuildError::MissingMaterial {
                object,
                material: m.object.material,
                count: materials,
            });
        }
        object_names.push(m.object.name);
        let prim = Primitive {
            shape: m.object.shape,
            transform: m
                .object
                .transform
                .filter(|t| !t.is_identity())
                .map(Box::new),
            material: m.object.material as u32,
            object: object as u32,
        };
        prims.push((prim, Some(m.motion)));
    }
    for (prim, motion) in placed.into_iter().chain(prims) {
        let object = prim.object as usize;
        let local = prim
            .shape
            .bounds()
            .ok_or(BuildError::UnboundedMotion { object })?;
        let base = prim.transform.as_deref();
        let base_affine = base.map_or(glam::Affine3A::IDENTITY, |t| t.world_from_object);
        let swept = placements.and_then(|p| p.sweep(prim.object, local, &base_affine));
        let bounds = match (&motion, swept) {
            (Some(m), None) => m.bounds(local, &base_affine, shutter),
            (Some(m), Some(b)) => m.bounds(b, &glam::Affine3A::IDENTITY, shutter),
            (None, Some(b)) => b,
            (None, None) => local.transformed(&base_affine),
        };
        if !bounds.is_finite() {
            return Err(BuildError::NonFinite { object });
        }
        // Every placement must be invertible; checking the keys and the ends is enough
        // for scales that do not pass through zero (scales interpolate linearly).
        if let Some(m) = &motion {
            for t in [shutter[0], shutter[1]] {
                m.transform_at(t, base)
                    .ok_or(BuildError::BadMotion { object })?;
            }
        }
        out.push((
            prim,
            Moving {
                motion,
                frame: None,
                fixed: None,
                bounds: bounds.padded(),
            },
        ));
    }
    Ok(out.into_iter().unzip())
}

/// The accelerator's item boxes: each still primitive's bounds, then each moving one's
/// bounds over the shutter (`items` ends with the moving primitives, in `moving` order).
fn item_bounds(items: &[Primitive], moving: &[Moving]) -> Vec<Aabb> {
    let still = items.len() - moving.len();
    items[..still]
        .iter()
        .map(|p| p.bounds().expect("accelerator items are bounded"))
        .chain(moving.iter().map(|m| m.bounds))
        .collect()
}

/// σ per object id from the material of the object's first primitive; empty if no
/// material absorbs.
fn absorption_table(
    prims: &[Primitive],
    materials: &[Material],
    objects: usize,
) -> Vec<Option<Color>> {
    if materials.iter().all(|m| m.absorption == Vec3::ZERO) {
        return Vec::new();
    }
    let mut t: Vec<Option<Option<Color>>> = vec![None; objects];
    for p in prims {
        let slot = &mut t[p.object as usize];
        if slot.is_none() {
            let m = &materials[p.material as usize];
            *slot =
                Some((m.absorption != Vec3::ZERO && m.is_transparent()).then_some(m.absorption));
        }
    }
    t.into_iter().map(Option::flatten).collect()
}

/// The bottom levels of one shared mesh: over all its triangles (for placements with one
/// material), and one per face material (for placements using the mesh's materials).
#[derive(Default)]
struct Levels {
    whole: Option<Arc<MeshBlas>>,
    by_material: Option<Vec<(u32, Arc<MeshBlas>)>>,
}

/// The triangles of `mesh` grouped by face material, in material order.
fn material_groups(mesh: &Mesh) -> Vec<(u32, Vec<u32>)> {
    let mut groups: std::collections::BTreeMap<u32, Vec<u32>> = Default::default();
    for (i, &m) in mesh.face_materials.iter().enumerate() {
        groups.entry(m).or_default().push(i as u32);
    }
    groups.into_iter().collect()
}

/// A scene ready to render. The accelerator's items come first: still primitives with
/// bounds (`0..moving_start`), then moving ones (`moving_start..items`), each an item with
/// its bounds over the whole shutter, tested at the ray's time in its placement at that
/// time. Unbounded ones (planes) follow and are tested against every ray. The leaf
/// callback dispatches on the index only when something moves: a still scene runs the
/// same callback as before motion existed.
#[derive(Debug, Clone)]
pub struct Scene {
    pub settings: RenderSettings,
    pub camera: Camera,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    /// Spot, directional and area lights, numbered after `lights` in events.
    pub extended_lights: Vec<ExtendedLight>,
    pub primitives: Vec<Primitive>,
    /// Object names (or `None`), indexed by [`Primitive::object`].
    pub object_names: Vec<Option<String>>,
    /// End of the accelerator's items (still ones, then moving ones); planes follow.
    items: usize,
    /// First moving item.
    moving_start: usize,
    moving: Vec<Moving>,
    /// Beer–Lambert σ per object id (`None`: clear); empty when nothing absorbs.
    absorption: Vec<Option<Color>>,
    /// Indices into `extended_lights` of the area lights rays can see.
    visible_lights: Vec<usize>,
    dims: Dims,
    accel: Accel,
    bounds: Aabb,
    /// `bounds` padded: the box a ray must cross to meet an accelerator item (the batched
    /// queries skip the accelerator for the rays that miss it).
    root: Aabb,
    /// Per primitive: where an opaque surface may come within [`COINCIDENT`] of it, if it
    /// is transparent (`coincidence_table`); only hits there pay the rule's second query.
    near_opaque: Vec<Near>,
    spawn_scale: f32,
}

impl Scene {
    /// Validates `desc` and builds the accelerator `desc.render.accel` names.
    pub fn build(desc: SceneDesc) -> Result<Scene, BuildError> {
        Scene::build_with(desc, None)
    }

    /// [`Scene::build`] for a sequence whose `placements` move objects from frame to
    /// frame: those objects become moving items bounded over the whole sequence, so that
    /// the accelerator is built once; [`Scene::place_frame`] places them for each frame.
    /// Every animated object must be bounded (not a plane).
    pub(crate) fn build_animated(
        desc: SceneDesc,
        placements: &Placements,
    ) -> Result<Scene, BuildError> {
        Scene::build_with(desc, Some(placements))
    }

    fn build_with(desc: SceneDesc, placements: Option<&Placements>) -> Result<Scene, BuildError> {
        let animated = |object: u32| placements.is_some_and(|p| p.moves(object));
        let r = &desc.render;
        if r.width as u64 * r.height as u64 > MAX_PIXELS {
            return Err(BuildError::ImageTooLarge {
                width: r.width,
                height: r.height,
            });
        }
        let camera = Camera::with_optics(&desc.camera, &desc.optics, r.width, r.height)
            .map_err(BuildError::Camera)?;
        let mut bounded = Vec::new();
        let mut unbounded = Vec::new();
        // Shapes a sequence animates: moving items, with their own object ids.
        let mut moving_placed = Vec::new();
        let mut object_names = Vec::with_capacity(desc.objects.len());
        for (index, obj) in desc.objects.into_iter().enumerate() {
            if obj.material >= desc.materials.len() {
                return Err(BuildError::MissingMaterial {
                    object: index,
                    material: obj.material,
                    count: desc.materials.len(),
                });
            }
            object_names.push(obj.name);
            let prim = Primitive {
                shape: obj.shape,
                transform: obj.transform.filter(|t| !t.is_identity()).map(Box::new),
                material: obj.material as u32,
                object: index as u32,
            };
            match prim.bounds() {
                Some(b) if !b.is_finite() => return Err(BuildError::NonFinite { object: index }),
                Some(_) if animated(index as u32) => moving_placed.push((prim, None)),
                Some(_) => bounded.push(prim),
                None if animated(index as u32) => {
                    return Err(BuildError::UnboundedMotion { object: index });
                }
                None => unbounded.push(prim),
            }
        }
        let mut materials = desc.materials;
        let mut moving_meshes = Vec::new();
        place_meshes(
            desc.meshes,
            &mut materials,
            &mut object_names,
            &mut bounded,
            &mut moving_meshes,
            &animated,
        )?;
        moving_meshes.extend(moving_placed);
        let moving_start = bounded.len();
        let (moving_prims, moving) = place_moving(
            moving_meshes,
            desc.moving,
            materials.len(),
            &mut object_names,
            desc.optics.shutter,
            placements,
        )?;
        bounded.extend(moving_prims);
        let items = bounded.len();
        let bounds = item_bounds(&bounded, &moving);
        let accel = build_accel(desc.render.accel, &bounded[..moving_start], &bounds);
        let all = bounds.iter().fold(Aabb::EMPTY, |a, &b| a.union(b));
        let spawn_scale = spawn_scale(&all, &desc.camera, &unbounded);
        bounded.extend(unbounded);
        let absorption = absorption_table(&bounded, &materials, object_names.len());
        let margin = 2.0 * COINCIDENT * spawn_scale;
        let near_opaque = coincidence_table(&bounded, &bounds, &materials, margin);
        let dims = Dims {
            lens: camera.has_lens(),
            time: camera.is_moving()
                || moving.iter().any(|m| m.motion.is_some())
                || placements.is_some_and(Placements::blurs),
        };
        let visible_lights = desc
            .extended_lights
            .iter()
            .enumerate()
            .filter(|(_, l)| matches!(l, ExtendedLight::Area(a) if a.visible))
            .map(|(k, _)| k)
            .collect();
        Ok(Scene {
            settings: desc.render,
            camera,
            materials,
            lights: desc.lights,
            extended_lights: desc.extended_lights,
            primitives: bounded,
            object_names,
            items,
            moving_start,
            moving,
            absorption,
            visible_lights,
            dims,
            accel,
            bounds: all,
            root: if all.is_empty() { all } else { all.padded() },
            near_opaque,
            spawn_scale,
        })
    }

    /// Which sample dimensions beyond the film the camera and the scene need.
    #[inline]
    pub fn sample_dims(&self) -> Dims {
        self.dims
    }

    /// Whether anything (an object or the camera) moves during the shutter.
    pub fn has_motion(&self) -> bool {
        self.dims.time
    }

    /// The moving primitives' motions and shutter bounds, in primitive order from
    /// [`Scene::moving_start`].
    pub fn moving(&self) -> &[Moving] {
        &self.moving
    }

    /// Index of the first moving primitive; the moving ones are
    /// `moving_start()..moving_start() + moving().len()`, the last items of the accelerator.
    pub fn moving_start(&self) -> usize {
        self.moving_start
    }

    /// The box a ray must cross to meet an accelerator item (the items' bounds, padded);
    /// empty when there are none.
    #[inline]
    pub(crate) fn root(&self) -> Aabb {
        self.root
    }

    /// Places the moving items of object `object` (a sequence's animated object) by
    /// `frame` for the current frame: its bounds over `shutter` (tighter than the
    /// sequence's box the accelerator holds), and its transform once when it does not
    /// change over the shutter.
    pub(crate) fn place_frame(&mut self, object: u32, frame: &FramePlacement, shutter: [f32; 2]) {
        for k in self.moving_start..self.items {
            let p = &self.primitives[k];
            if p.object != object {
                continue;
            }
            let base = p.transform.as_deref();
            let base_affine = base.map_or(glam::Affine3A::IDENTITY, |t| t.world_from_object);
            let local = p.shape.bounds().expect("moving items are bounded");
            let m = &mut self.moving[k - self.moving_start];
            let b = frame.bounds(local, &base_affine, shutter);
            m.bounds = match &m.motion {
                Some(motion) => motion.bounds(b, &glam::Affine3A::IDENTITY, shutter),
                None => b,
            }
            .padded();
            m.frame = Some(frame.clone());
            m.fixed = None;
            if let (None, FramePlacement::Fixed(a)) = (&m.motion, frame) {
                m.fixed = Transform::new(*a * base_affine);
            }
        }
    }

    /// The closest visible area light on the ray with `0 < t < t_max`: its index in
    /// `extended_lights`, its colour and `t`. `None` at once when no light is visible.
    #[inline]
    pub fn light_seen(&self, ray: &Ray, t_max: f32) -> Option<(usize, Color, f32)> {
        if self.visible_lights.is_empty() {
            return None;
        }
        let mut best = None;
        let mut t_max = t_max;
        for &k in &self.visible_lights {
            if let ExtendedLight::Area(a) = &self.extended_lights[k]
                && let Some(t) = a.intersect(ray, t_max)
            {
                t_max = t;
                best = Some((k, a.color, t));
            }
        }
        best
    }

    /// Beer–Lambert σ inside object `object`, if it absorbs.
    #[inline]
    pub fn absorption_of(&self, object: u32) -> Option<Color> {
        self.absorption.get(object as usize).copied().flatten()
    }

    /// The scene's typical coordinate magnitude, for [`crate::math::offset_origin`].
    pub fn spawn_scale(&self) -> f32 {
        self.spawn_scale
    }

    /// Rebuilds the accelerator as `kind`, keeping everything else.
    pub fn with_accel(mut self, kind: AccelKind) -> Scene {
        let bounds = item_bounds(&self.primitives[..self.items], &self.moving);
        self.accel = build_accel(kind, &self.primitives[..self.moving_start], &bounds);
        self.settings.accel = kind;
        self
    }

    pub fn accel(&self) -> &Accel {
        &self.accel
    }

    /// Bounds of everything bounded (planes excluded).
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// The closest hit with `0 < t < t_max`; none for a ray that is not finite
    /// ([`Ray::is_finite`]), whatever the accelerator.
    ///
    /// Coincident surfaces: where a transparent surface is the closest hit and an opaque
    /// one lies within [`COINCIDENT`] × the scene's scale of it along the ray (a glass
    /// box standing flush on a floor), the opaque one is the hit. Which of two surfaces
    /// at one place comes first would otherwise be decided by rounding, pixel by pixel:
    /// speckle. Rays inside the glass then see the floor through it, rather than leaving
    /// the glass at the floor and missing the floor under them.
    #[inline]
    pub fn intersect(
        &self,
        ray: &Ray,
        t_max: f32,
        stats: &mut TraversalStats,
    ) -> Option<SurfaceInteraction> {
        let hit = self.nearest(ray, t_max, stats, |_| true)?;
        if !self.may_meet_opaque(hit.primitive, ray.at(hit.t)) {
            return Some(hit);
        }
        Some(self.opaque_beside(ray, &hit, t_max, stats).unwrap_or(hit))
    }

    /// Whether primitive `i` is transparent with an opaque surface that may come within
    /// [`COINCIDENT`] of it: the only ones for which the rule looks beside a hit.
    #[inline]
    pub(crate) fn near_opaque(&self, i: u32) -> bool {
        !matches!(self.near_opaque.get(i as usize), None | Some(Near::Never))
    }

    /// Whether a hit on primitive `i` at `p` may have an opaque surface within
    /// [`COINCIDENT`] of it (false means the rule has nothing to find there).
    #[inline]
    fn may_meet_opaque(&self, i: u32, p: Vec3) -> bool {
        match self.near_opaque.get(i as usize) {
            None | Some(Near::Never) => false,
            Some(Near::Always) => true,
            Some(Near::Within(reach)) => reach.iter().any(|r| r.holds(p)),
        }
    }

    /// Whether primitive `i`'s material is transparent.
    #[inline]
    fn is_transparent(&self, i: u32) -> bool {
        let m = self.primitives[i as usize].material as usize;
        self.materials.get(m).is_some_and(Material::is_transparent)
    }

    /// An opaque surface within [`COINCIDENT`] × the scene's scale of the transparent hit
    /// `hit` of `ray` ([`Scene::coincident_hit`]), as a surface.
    #[cold]
    fn opaque_beside(
        &self,
        ray: &Ray,
        hit: &SurfaceInteraction,
        t_max: f32,
        stats: &mut TraversalStats,
    ) -> Option<SurfaceInteraction> {
        let (i, h) = self.opaque_near(ray, hit.t, t_max, stats)?;
        Some(self.interaction_of(ray, i, &h))
    }

    /// The rule of [`Scene::intersect`] for coincident surfaces, for a caller that found
    /// the closest hit itself (the wavefront): when that hit, at `t` along `ray`, is on
    /// the transparent primitive `prim`, the opaque primitive and its hit (`t` along
    /// `ray`) that take its place; `None` when `prim` is opaque or nothing opaque is near.
    #[inline]
    pub fn coincident_hit(
        &self,
        ray: &Ray,
        prim: u32,
        t: f32,
        t_max: f32,
        stats: &mut TraversalStats,
    ) -> Option<(u32, crate::geometry::ShapeHit)> {
        if !self.may_meet_opaque(prim, ray.at(t)) {
            return None;
        }
        self.opaque_near(ray, t, t_max, stats)
    }

    /// The closest opaque surface of the stretch `t ± COINCIDENT × scale` of `ray`, looked
    /// for forwards and then backwards (the wide BVH tests mesh triangles in blocks,
    /// whatever their material, so a transparent triangle of a block can hide one side of
    /// the stretch); its hit's `t` is along `ray`.
    #[cold]
    fn opaque_near(
        &self,
        ray: &Ray,
        t: f32,
        t_max: f32,
        stats: &mut TraversalStats,
    ) -> Option<(u32, crate::geometry::ShapeHit)> {
        let d = COINCIDENT * self.spawn_scale / ray.dir.length();
        let (start, end) = ((t - d).max(0.0), (t + d).min(t_max));
        if !(d.is_finite() && end > start) {
            return None;
        }
        let opaque = |i: u32| !self.is_transparent(i);
        let forward = Ray {
            origin: ray.at(start),
            ..*ray
        };
        if let Some((i, h)) = self.nearest_hit(&forward, end - start, stats, opaque)
            && opaque(i)
        {
            return Some((
                i,
                crate::geometry::ShapeHit {
                    t: start + h.t,
                    ..h
                },
            ));
        }
        let backward = Ray {
            origin: ray.at(end),
            dir: -ray.dir,
            time: ray.time,
        };
        let (i, h) = self.nearest_hit(&backward, end - start, stats, opaque)?;
        opaque(i).then_some((i, crate::geometry::ShapeHit { t: end - h.t, ..h }))
    }

    /// The closest hit among the items `keep` accepts (triangles the wide BVH tests in
    /// blocks are not asked), as [`Scene::intersect`] without its rule for coincident
    /// surfaces.
    #[inline]
    fn nearest(
        &self,
        ray: &Ray,
        t_max: f32,
        stats: &mut TraversalStats,
        keep: impl Fn(u32) -> bool,
    ) -> Option<SurfaceInteraction> {
        let (i, hit) = self.nearest_hit(ray, t_max, stats, keep)?;
        Some(self.interaction_of(ray, i, &hit))
    }

    /// [`Scene::nearest`]'s primitive and shape hit, before the surface is made.
    #[inline]
    fn nearest_hit(
        &self,
        ray: &Ray,
        t_max: f32,
        stats: &mut TraversalStats,
        keep: impl Fn(u32) -> bool,
    ) -> Option<(u32, crate::geometry::ShapeHit)> {
        let mut best = None;
        let prims = &self.primitives;
        let c = if self.moving.is_empty() {
            self.accel.closest(ray, t_max, stats, |i, t_max| {
                if !keep(i) {
                    return None;
                }
                let hit = prims[i as usize].intersect(ray, t_max)?;
                best = Some((i, hit));
                Some(hit.t)
            })
        } else {
            let start = self.moving_start;
            self.accel.closest(ray, t_max, stats, |i, t_max| {
                if !keep(i) {
                    return None;
                }
                let k = i as usize;
                if k < start {
                    let hit = prims[k].intersect(ray, t_max)?;
                    best = Some((i, hit));
                    return Some(hit.t);
                }
                let hit = self.intersect_moving(k, ray, t_max)?;
                best = Some((i, hit));
                Some(hit.t)
            })
        };
        if let Some(h) = c.triangle {
            // Found by a triangle block: the scalar test's own t, u, v.
            best = Some((
                h.item,
                crate::geometry::ShapeHit::barycentric(c.t, h.u, h.v),
            ));
        }
        let mut t_max = c.t;
        for (i, p) in prims.iter().enumerate().skip(self.items) {
            if !keep(i as u32) {
                continue;
            }
            stats.primitive_tests += 1;
            if let Some(hit) = p.intersect(ray, t_max) {
                t_max = hit.t;
                best = Some((i as u32, hit));
            }
        }
        let (i, hit) = best?;
        // Checked once something was hit, off the way to the first test: before the
        // walk, the check made the default scene's render 3.5% slower.
        if !ray.is_finite() {
            return None;
        }
        Some((i, hit))
    }

    /// The surface of primitive `i` at `hit` along `ray` (a moving item in its placement
    /// at the ray's time): the second phase of a two-phase hit
    /// ([`Scene::intersect_packet`]).
    #[inline]
    pub fn interaction_of(
        &self,
        ray: &Ray,
        i: u32,
        hit: &crate::geometry::ShapeHit,
    ) -> SurfaceInteraction {
        let prims = &self.primitives;
        let k = i as usize;
        if (self.moving_start..self.items).contains(&k) {
            // The closest hit is a moving item: its placement at the ray's time, once.
            let m = &self.moving[k - self.moving_start];
            let tf = m.transform_at(ray.time, prims[k].transform.as_deref());
            if let Some(tf) = tf {
                return prims[k].interaction_with(ray, hit, i, Some(&tf));
            }
        }
        prims[k].interaction(ray, hit, i)
    }

    /// Moving item `i` at the ray's time: its shutter bounds first (cheap, and not every
    /// accelerator tests an item's box before calling back), then the shape in its
    /// placement at that time. A velocity only shifts the ray back by `v·t` (then the
    /// item's own transform, if any): no matrix inverse; keyframes invert the placement.
    #[inline]
    fn intersect_moving(
        &self,
        i: usize,
        ray: &Ray,
        t_max: f32,
    ) -> Option<crate::geometry::ShapeHit> {
        let m = &self.moving[i - self.moving_start];
        m.bounds.hit_interval(ray, ray.dir.recip(), 0.0, t_max)?;
        let p = &self.primitives[i];
        let local = match (&m.motion, &m.frame) {
            (Some(Motion::Velocity(v)), None) => {
                let shifted = Ray {
                    origin: ray.origin - *v * ray.time,
                    ..*ray
                };
                match p.transform.as_deref() {
                    None => shifted,
                    Some(base) => base.ray_to_object(&shifted),
                }
            }
            _ => m
                .transform_at(ray.time, p.transform.as_deref())?
                .ray_to_object(ray),
        };
        p.shape.intersect(&local, t_max)
    }

    /// Whether anything lies on the ray with `0 < t < t_max`; nothing does on a ray that
    /// is not finite ([`Ray::is_finite`]).
    #[inline]
    pub fn occluded(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats) -> bool {
        // Checked only for a blocked ray, as in `intersect`.
        self.finds_blocker(ray, t_max, stats) && ray.is_finite()
    }

    /// [`Scene::occluded`] before the finiteness check.
    #[inline]
    fn finds_blocker(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats) -> bool {
        let prims = &self.primitives;
        for p in &prims[self.items..] {
            stats.primitive_tests += 1;
            if p.intersect(ray, t_max).is_some() {
                return true;
            }
        }
        if self.moving.is_empty() {
            return self.accel.any(ray, t_max, stats, |i, t_max| {
                prims[i as usize].intersect(ray, t_max).is_some()
            });
        }
        let start = self.moving_start;
        self.accel.any(ray, t_max, stats, |i, t_max| {
            let k = i as usize;
            if k < start {
                prims[k].intersect(ray, t_max).is_some()
            } else {
                self.intersect_moving(k, ray, t_max).is_some()
            }
        })
    }

    /// Bytes the scene's geometry holds: the primitives (with their boxed transforms),
    /// each distinct mesh and bottom-level BVH once however many primitives share it, and
    /// the accelerator. Materials, lights and textures are not counted.
    pub fn geometry_bytes(&self) -> usize {
        use std::mem::size_of;
        let mut meshes: Vec<*const Mesh> = Vec::new();
        let mut blases: Vec<*const MeshBlas> = Vec::new();
        let mut bytes = self.primitives.capacity() * size_of::<Primitive>();
        for p in &self.primitives {
            if p.transform.is_some() {
                bytes += size_of::<crate::math::Transform>();
            }
            let mesh = match &p.shape {
                Shape::MeshTriangle(t) => &t.mesh,
                Shape::MeshInstance(i) => {
                    if !blases.contains(&Arc::as_ptr(&i.blas)) {
                        blases.push(Arc::as_ptr(&i.blas));
                        bytes += i.blas.memory_bytes();
                    }
                    &i.blas.mesh
                }
                _ => continue,
            };
            if !meshes.contains(&Arc::as_ptr(mesh)) {
                meshes.push(Arc::as_ptr(mesh));
                bytes += mesh.memory_bytes();
            }
        }
        bytes + self.accel.memory_bytes()
    }

    pub fn material_of(&self, hit: &SurfaceInteraction) -> &Material {
        &self.materials[self.primitives[hit.primitive as usize].material as usize]
    }

    pub fn shape_of(&self, hit: &SurfaceInteraction) -> &Shape {
        &self.primitives[hit.primitive as usize].shape
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A glass sphere floating over a floor, a glass box flush on it, and a glass sphere
    /// resting in a matte cube's corner: which of them the coincident rule must examine.
    #[test]
    fn only_glass_that_an_opaque_surface_reaches_is_near_opaque() {
        let text = r#"
[camera]
position = [0.0, 2.0, -5.0]
look_at = [0.0, 0.5, 0.0]
[materials.glass]
transmission = 0.9
ior = 1.5
[[lights]]
type = "point"
position = [0.0, 5.0, -5.0]
[[objects]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
[[objects]]
type = "sphere"
center = [-2.0, 1.5, 0.0]
radius = 0.5
material = "glass"
[[objects]]
type = "box"
min = [-0.5, 0.0, -0.5]
max = [0.5, 1.0, 0.5]
material = "glass"
[[objects]]
type = "box"
min = [1.0, 3.0, 0.0]
max = [2.0, 4.0, 1.0]
[[objects]]
type = "sphere"
center = [2.5, 4.5, 1.5]
radius = 0.5
material = "glass"
"#;
        let desc = crate::io::scene_file::parse_scene(text, std::path::Path::new("t.toml"))
            .expect("scene parses");
        let scene = Scene::build(desc).expect("scene builds");
        let near = |object: u32| {
            let i = scene.primitives.iter().position(|p| p.object == object);
            scene.near_opaque(i.expect("the object has a primitive") as u32)
        };
        assert!(!near(0), "an opaque plane is not glass");
        assert!(!near(1), "the floating sphere: the floor is 1 below it");
        assert!(near(2), "the box stands on the floor");
        assert!(!near(3), "an opaque box is not glass");
        assert!(near(4), "the sphere's box touches the cube's corner");
    }
}
