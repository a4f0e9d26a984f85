//! Stage 4 — the scene: what every loader produces ([`SceneDesc`], plain data anyone can
//! build in code) and what the renderer consumes ([`Scene`]: validated, with primitives
//! laid out and an accelerator built over them).

mod builtin;
mod desc;

pub use builtin::default_scene_toml;
pub use desc::{MeshObjectDesc, ObjectDesc, RenderSettings, SceneDesc};

use crate::accel::{Accel, AccelKind, TraversalStats};
use crate::camera::{Camera, CameraError};
use crate::geometry::{Mesh, MeshError, MeshTriangle, Primitive, Shape, SurfaceInteraction};
use crate::math::{Aabb, Ray};
use crate::shading::{Light, Material};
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
}

/// The largest coordinate magnitude among the bounded objects, the camera and the planes'
/// points: rounding errors of hit points scale with it.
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

/// Largest image the renderer allocates: 2^28 pixels (3 GiB of float RGB).
pub const MAX_PIXELS: u64 = 1 << 28;

/// Expands each mesh object into one primitive per triangle, all with the object's id.
/// A mesh's own materials are appended to `materials` once per distinct mesh.
fn place_meshes(
    meshes: Vec<MeshObjectDesc>,
    materials: &mut Vec<Material>,
    object_names: &mut Vec<Option<String>>,
    out: &mut Vec<Primitive>,
) -> Result<(), BuildError> {
    // Per distinct mesh (by pointer): checked once, its materials' offset in the table.
    let mut seen: Vec<(*const Mesh, u32)> = Vec::new();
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
        let (mesh, placement) = match transform {
            None => (obj.mesh, None),
            Some(t) if obj.shared => (obj.mesh, Some(Arc::new(t))),
            Some(t) => (Arc::new(obj.mesh.transformed(&t)), None),
        };
        out.reserve(mesh.triangles.len());
        for i in 0..mesh.triangles.len() {
            let material = match obj.material {
                Some(m) => m as u32,
                None => base + mesh.face_materials.get(i).copied().unwrap_or(0),
            };
            let prim = Primitive {
                shape: Shape::MeshTriangle(MeshTriangle::new(
                    mesh.clone(),
                    i as u32,
                    placement.clone(),
                )),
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

/// A scene ready to render. Primitives with bounds come first (`0..bounded`, the items of
/// the accelerator); unbounded ones (planes) follow and are tested against every ray.
#[derive(Debug, Clone)]
pub struct Scene {
    pub settings: RenderSettings,
    pub camera: Camera,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    pub primitives: Vec<Primitive>,
    /// Object names (or `None`), indexed by [`Primitive::object`].
    pub object_names: Vec<Option<String>>,
    bounded: usize,
    accel: Accel,
    bounds: Aabb,
    spawn_scale: f32,
}

impl Scene {
    /// Validates `desc` and builds the accelerator `desc.render.accel` names.
    pub fn build(desc: SceneDesc) -> Result<Scene, BuildError> {
        let r = &desc.render;
        if r.width as u64 * r.height as u64 > MAX_PIXELS {
            return Err(BuildError::ImageTooLarge {
                width: r.width,
                height: r.height,
            });
        }
        let camera = Camera::new(&desc.camera, r.width, r.height).map_err(BuildError::Camera)?;
        let mut bounded = Vec::new();
        let mut unbounded = Vec::new();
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
                Some(_) => bounded.push(prim),
                None => unbounded.push(prim),
            }
        }
        let mut materials = desc.materials;
        place_meshes(desc.meshes, &mut materials, &mut object_names, &mut bounded)?;
        let bounds: Vec<Aabb> = bounded.iter().filter_map(Primitive::bounds).collect();
        let accel = Accel::build(desc.render.accel, &bounds);
        let n_bounded = bounded.len();
        let all = bounds.iter().fold(Aabb::EMPTY, |a, &b| a.union(b));
        let spawn_scale = spawn_scale(&all, &desc.camera, &unbounded);
        bounded.extend(unbounded);
        Ok(Scene {
            settings: desc.render,
            camera,
            materials,
            lights: desc.lights,
            primitives: bounded,
            object_names,
            bounded: n_bounded,
            accel,
            bounds: all,
            spawn_scale,
        })
    }

    /// The scene's typical coordinate magnitude, for [`crate::math::offset_origin`].
    pub fn spawn_scale(&self) -> f32 {
        self.spawn_scale
    }

    /// Rebuilds the accelerator as `kind`, keeping everything else.
    pub fn with_accel(mut self, kind: AccelKind) -> Scene {
        let bounds: Vec<Aabb> = self.primitives[..self.bounded]
            .iter()
            .filter_map(Primitive::bounds)
            .collect();
        self.accel = Accel::build(kind, &bounds);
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

    /// The closest hit with `0 < t < t_max`.
    #[inline]
    pub fn intersect(
        &self,
        ray: &Ray,
        t_max: f32,
        stats: &mut TraversalStats,
    ) -> Option<SurfaceInteraction> {
        let mut best = None;
        let prims = &self.primitives;
        let t = self.accel.closest(ray, t_max, stats, |i, t_max| {
            let hit = prims[i as usize].intersect(ray, t_max)?;
            best = Some((i, hit));
            Some(hit.t)
        });
        let mut t_max = t;
        for (i, p) in prims.iter().enumerate().skip(self.bounded) {
            stats.primitive_tests += 1;
            if let Some(hit) = p.intersect(ray, t_max) {
                t_max = hit.t;
                best = Some((i as u32, hit));
            }
        }
        best.map(|(i, hit)| prims[i as usize].interaction(ray, &hit, i))
    }

    /// Whether anything lies on the ray with `0 < t < t_max`.
    #[inline]
    pub fn occluded(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats) -> bool {
        let prims = &self.primitives;
        for p in &prims[self.bounded..] {
            stats.primitive_tests += 1;
            if p.intersect(ray, t_max).is_some() {
                return true;
            }
        }
        self.accel.any(ray, t_max, stats, |i, t_max| {
            prims[i as usize].intersect(ray, t_max).is_some()
        })
    }

    pub fn material_of(&self, hit: &SurfaceInteraction) -> &Material {
        &self.materials[self.primitives[hit.primitive as usize].material as usize]
    }

    pub fn shape_of(&self, hit: &SurfaceInteraction) -> &Shape {
        &self.primitives[hit.primitive as usize].shape
    }
}
