//! A model file rendered on its own (`whitted render model.glb`): a scene made around it
//! that shows it well, and a summary of what the file holds (`whitted info`).
//!
//! | part | default | override ([`ModelSetup`]; flags of `whitted render`) |
//! |---|---|---|
//! | camera | the file's first perspective camera, else one framing the bounding sphere from the front (+z) and a little above | `frame`: always frame (`--reframe`) |
//! | ground | a plane just under the model's lowest point, a light grey checker whose squares are a power of ten near a fifth of the model's size | `ground: false` (`--no-ground`) |
//! | lights | the file's lights; without any, a key light (above, left of the camera) and a dimmer fill light (right, lower) | `studio_lights`: `Always`, `Never` (`--studio-lights always\|never`) |
//! | samples | 4 per pixel (stratified) | `samples` (`--samples`) |
//! | background | a dark blue-grey | |
//!
//! The model is taken to be y-up, as glTF specifies and most OBJ and PLY files are.

use super::mesh::{
    AssetPart, MeshFileError, MeshFormat, MeshOptions, Result, framing_camera, gltf, load_mesh,
};
use crate::camera::CameraDesc;
use crate::geometry::Plane;
use crate::math::{Aabb, Color, Vec3};
use crate::scene::{MeshObjectDesc, ObjectDesc, SceneDesc};
use crate::shading::{Light, Material, Pattern, PatternKind};
use std::path::Path;
use std::sync::Arc;

/// When the key and fill lights are added.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StudioLights {
    /// Only for a model that brings no lights of its own.
    #[default]
    Auto,
    /// Beside the model's own lights too.
    Always,
    /// Never: a model without lights is lit by the ambient term alone.
    Never,
}

impl std::str::FromStr for StudioLights {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "auto" => Ok(StudioLights::Auto),
            "always" => Ok(StudioLights::Always),
            "never" => Ok(StudioLights::Never),
            _ => Err(format!("`{s}`: expected auto, always or never")),
        }
    }
}

/// How the scene around a model is made (see the module table).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ModelSetup {
    pub ground: bool,
    pub studio_lights: StudioLights,
    /// Frame the model even when the file has a camera.
    pub frame: bool,
    pub samples: u32,
}

impl Default for ModelSetup {
    fn default() -> Self {
        Self {
            ground: true,
            studio_lights: StudioLights::Auto,
            frame: false,
            samples: 4,
        }
    }
}

/// The background behind a model.
pub const MODEL_BACKGROUND: Color = Color::new(0.16, 0.18, 0.22);

/// What a model file holds, as loaded.
#[derive(Clone, Debug)]
pub struct Asset {
    pub format: MeshFormat,
    pub parts: Vec<AssetPart>,
    /// The file's first perspective camera and its aspect ratio, if any.
    pub camera: Option<(CameraDesc, Option<f32>)>,
    pub lights: Vec<gltf::AssetLight>,
    /// Cameras the file defines.
    pub cameras: usize,
    /// Material names (glTF), or `material N`; empty for formats without a table.
    pub material_names: Vec<String>,
    pub warnings: Vec<String>,
}

impl Asset {
    /// The world bounds of every part.
    pub fn bounds(&self) -> Aabb {
        self.parts.iter().fold(Aabb::EMPTY, |b, p| {
            let pb = p.mesh.bounds();
            b.union(match &p.transform {
                Some(t) => pb.transformed(&t.world_from_object),
                None => pb,
            })
        })
    }

    /// Triangles drawn: each placement of a shared mesh counts.
    pub fn triangles(&self) -> usize {
        self.parts.iter().map(|p| p.mesh.triangles.len()).sum()
    }

    /// Distinct meshes (a mesh placed by several nodes counts once).
    pub fn meshes(&self) -> usize {
        let mut seen: Vec<*const crate::geometry::Mesh> = Vec::new();
        for p in &self.parts {
            let ptr = Arc::as_ptr(&p.mesh);
            if !seen.contains(&ptr) {
                seen.push(ptr);
            }
        }
        seen.len()
    }

    /// Materials of the meshes: the file's table where it has one, else the number of
    /// distinct materials the meshes carry (OBJ's MTL).
    pub fn materials(&self) -> usize {
        if !self.material_names.is_empty() {
            return self.material_names.len();
        }
        let mut seen: Vec<&Material> = Vec::new();
        for p in &self.parts {
            for m in &p.mesh.materials {
                if !seen.contains(&m) {
                    seen.push(m);
                }
            }
        }
        seen.len()
    }
}

/// Loads a model file (`.obj`, `.ply`, `.gltf`, `.glb`).
pub fn load_asset(path: &Path) -> Result<Asset> {
    let format = MeshFormat::from_path(path).ok_or_else(|| {
        MeshFileError::new(
            path,
            "unknown mesh format (expected a .obj, .ply, .gltf or .glb file)",
        )
    })?;
    if format == MeshFormat::Gltf {
        let a = gltf::load(path, MeshOptions::default())?;
        return Ok(Asset {
            format,
            parts: a.parts,
            camera: a.camera,
            lights: a.lights,
            cameras: a.cameras,
            material_names: a.material_names,
            warnings: a.warnings,
        });
    }
    let l = load_mesh(path, MeshOptions::default())?;
    Ok(Asset {
        format,
        parts: vec![AssetPart {
            name: path.file_stem().map(|s| s.to_string_lossy().into_owned()),
            mesh: Arc::new(l.mesh),
            transform: None,
        }],
        camera: None,
        lights: Vec::new(),
        cameras: 0,
        material_names: Vec::new(),
        warnings: l.warnings,
    })
}

/// The scene around the model in `path` (see the module table).
pub fn scene_from_model(path: &Path, setup: &ModelSetup) -> Result<SceneDesc> {
    scene_around(load_asset(path)?, path, setup)
}

/// The scene around an asset already loaded.
pub fn scene_around(asset: Asset, path: &Path, setup: &ModelSetup) -> Result<SceneDesc> {
    let bounds = asset.bounds();
    if bounds.is_empty() || !bounds.is_finite() {
        return Err(MeshFileError::new(path, "the file has no finite geometry"));
    }
    let mut desc = SceneDesc::default();
    desc.render.background = MODEL_BACKGROUND;
    desc.render.samples = setup.samples.max(1);
    desc.warnings = asset.warnings;
    for p in &asset.parts {
        // A mesh placed by several nodes is kept as one copy (instances).
        let uses = asset
            .parts
            .iter()
            .filter(|q| Arc::ptr_eq(&q.mesh, &p.mesh))
            .count();
        desc.meshes.push(MeshObjectDesc {
            name: p.name.clone(),
            mesh: p.mesh.clone(),
            transform: p.transform,
            material: None,
            shared: uses > 1,
            motion: None,
        });
    }
    let (camera, aspect) = match asset.camera {
        Some((c, aspect)) if !setup.frame => (c, aspect),
        _ => (framing_camera(bounds), None),
    };
    if let Some(a) = aspect.filter(|a| a.is_finite() && *a > 0.05 && *a < 20.0) {
        desc.render.height = ((desc.render.width as f32 / a).round() as u32).max(1);
    }
    let own = asset.lights.len();
    desc.lights = asset
        .lights
        .into_iter()
        .map(|l| l.into_light(bounds))
        .collect();
    let studio = match setup.studio_lights {
        StudioLights::Auto => own == 0,
        StudioLights::Always => true,
        StudioLights::Never => false,
    };
    if studio {
        desc.lights.extend(studio_lights(&camera, bounds));
    }
    if setup.ground {
        let (plane, material) = ground(bounds);
        let m = desc.add_material(material);
        desc.objects.push(ObjectDesc {
            name: Some("ground".into()),
            shape: plane.into(),
            transform: None,
            material: m,
        });
    }
    desc.camera = camera;
    Ok(desc)
}

/// The radius of the bounding sphere of `bounds` (at least a hair).
fn radius(bounds: Aabb) -> f32 {
    (bounds.extent().length() * 0.5).max(1e-6)
}

/// The key light (white, 0.8, above and left of the camera, a little in front of the
/// model) and the fill light (0.35, right of the camera and lower), both at about three
/// radii from the centre.
pub fn studio_lights(cam: &CameraDesc, bounds: Aabb) -> [Light; 2] {
    let r = radius(bounds);
    let c = bounds.center();
    let back = (cam.position - cam.look_at).normalize_or(Vec3::Z);
    let right = cam.up.cross(back).normalize_or(Vec3::X);
    let up = back.cross(right).normalize_or(Vec3::Y);
    let at = |x: f32, y: f32, z: f32| c + (right * x + up * y + back * z).normalize() * (3.0 * r);
    [
        Light::point(at(-1.0, 1.2, 0.8), Color::splat(0.8)),
        Light::point(at(1.0, 0.3, 0.9), Color::splat(0.35)),
    ]
}

/// The ground: a plane a thousandth of the model's radius under its lowest point (so the
/// model's flat bottom, if it has one, does not coincide with it), a grey checker of
/// squares a power of ten in size.
pub fn ground(bounds: Aabb) -> (Plane, Material) {
    let r = radius(bounds);
    let y = bounds.min.y - 1e-3 * r;
    let cell = 10f32.powf((0.4 * r).log10().floor());
    let pattern = Pattern::new(
        PatternKind::Checker,
        [Color::splat(0.75), Color::splat(0.55)],
        cell,
    );
    let material = Material {
        pattern,
        diffuse: 0.8,
        specular: 0.1,
        shininess: 20.0,
        reflection: 0.1,
        ..Material::default()
    };
    (Plane::new(Vec3::new(0.0, y, 0.0), Vec3::Y), material)
}
