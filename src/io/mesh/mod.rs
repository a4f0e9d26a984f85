//! Stage 8 — triangle meshes from files: Wavefront OBJ + MTL ([`obj`]), PLY ([`ply`]) and
//! glTF 2.0 ([`gltf`]), and whole scenes made from one asset ([`scene_from_asset`]).
//!
//! | format | extensions | what is read |
//! |---|---|---|
//! | OBJ + MTL | `.obj` | `v` (with optional `r g b`), `vt`, `vn`, `f` (polygons fan-triangulated), `g`/`o`, `usemtl`, `mtllib`; MTL as in [`obj`] |
//! | PLY | `.ply` | ASCII and binary (both endiannesses): positions, normals, uv, vertex colours, polygon faces |
//! | glTF 2.0 | `.gltf`, `.glb` | node hierarchy, triangle primitives, normals, uv, colours, materials, textures, lights, camera ([`gltf`]) |
//!
//! Every loader ends in [`finish`]: indices are checked (out of range is an error naming
//! the file and the face), faces that cannot render are dropped and counted in a warning
//! (NaN/infinite corners, zero area, fewer than 3 vertices), and smooth normals are
//! computed or dropped as `smooth` asks. No loader allocates from a count a header
//! claims without first checking that the file holds that much data.

pub mod gltf;
pub mod obj;
pub mod ply;

use crate::camera::CameraDesc;
use crate::geometry::Mesh;
use crate::io::access::{self, Limit};
use crate::math::{Aabb, Color, Transform, Vec3};
use crate::scene::{MeshObjectDesc, SceneDesc};
use crate::shading::{Light, Texture};
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Where in a mesh file a problem is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Location {
    /// 1-based line of a text file (OBJ, MTL, ASCII PLY).
    Line(usize),
    /// Byte offset into a binary file.
    Byte(u64),
}

/// A mesh file that cannot be loaded: the file, where, and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct MeshFileError {
    pub path: PathBuf,
    pub location: Option<Location>,
    pub message: String,
}

impl fmt::Display for MeshFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = self.path.display();
        match self.location {
            Some(Location::Line(l)) => write!(f, "{p}:{l}: {}", self.message),
            Some(Location::Byte(b)) => write!(f, "{p}: at byte {b}: {}", self.message),
            None => write!(f, "{p}: {}", self.message),
        }
    }
}

impl MeshFileError {
    pub fn new(path: &Path, message: impl Into<String>) -> Self {
        Self {
            path: path.to_path_buf(),
            location: None,
            message: message.into(),
        }
    }

    pub fn at_line(path: &Path, line: usize, message: impl Into<String>) -> Self {
        Self {
            location: Some(Location::Line(line)),
            ..Self::new(path, message)
        }
    }

    pub fn at_byte(path: &Path, byte: u64, message: impl Into<String>) -> Self {
        Self {
            location: Some(Location::Byte(byte)),
            ..Self::new(path, message)
        }
    }
}

pub type Result<T> = std::result::Result<T, MeshFileError>;

/// How to post-process a loaded mesh.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MeshOptions {
    /// `Some(true)`: smooth shading, computing vertex normals if the file has none;
    /// `Some(false)`: flat shading, the file's normals dropped; `None`: the file's normals
    /// if it has them, flat otherwise.
    pub smooth: Option<bool>,
}

/// A loaded mesh and what was repaired on the way (one line each, naming the file).
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedMesh {
    pub mesh: Mesh,
    pub warnings: Vec<String>,
}

/// Which loader a path's extension selects.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    Obj,
    Ply,
    Gltf,
}

impl MeshFormat {
    pub fn from_path(path: &Path) -> Option<MeshFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "obj" => MeshFormat::Obj,
            "ply" => MeshFormat::Ply,
            "gltf" | "glb" => MeshFormat::Gltf,
            _ => return None,
        })
    }
}

/// Whether `path` names a mesh asset (by extension) rather than a scene file.
pub fn is_asset_path(path: &Path) -> bool {
    MeshFormat::from_path(path).is_some()
}

fn unknown_format(path: &Path) -> MeshFileError {
    MeshFileError::new(
        path,
        "unknown mesh format (expected a .obj, .ply, .gltf or .glb file)",
    )
}

/// Loads any supported mesh file as one mesh (a glTF scene's parts are merged, with their
/// node transforms baked in).
pub fn load_mesh(path: &Path, options: MeshOptions) -> Result<LoadedMesh> {
    match MeshFormat::from_path(path) {
        Some(MeshFormat::Obj) => obj::load(path, options),
        Some(MeshFormat::Ply) => ply::load(path, options),
        Some(MeshFormat::Gltf) => {
            let asset = gltf::load(path, options)?;
            let mut warnings = asset.warnings;
            let mesh = merge_parts(path, &asset.parts, &mut warnings)?;
            Ok(LoadedMesh { mesh, warnings })
        }
        None => Err(unknown_format(path)),
    }
}

/// Reads a whole mesh file (a regular file within the size limit: [`crate::io::access`]),
/// naming it in the error.
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>> {
    access::read_input(path, Limit::Mesh)
        .map_err(|e| MeshFileError::new(path, format!("cannot read file: {e}")))
}

/// The common last step of every loader (see the module docs). `skipped_small` is the
/// number of faces with fewer than 3 vertices the parser already dropped.
pub(crate) fn finish(
    path: &Path,
    mesh: Mesh,
    skipped_small: usize,
    options: MeshOptions,
    warnings: &mut Vec<String>,
) -> Result<Mesh> {
    let name = path.display().to_string();
    let faces = mesh.triangles.len() + skipped_small;
    let mut repairs = crate::geometry::Repairs::default();
    let repaired = repair_and_shade(path, mesh, options, &mut repairs)?;
    if skipped_small > 0 {
        warnings.push(format!(
            "{name}: skipped {skipped_small} face(s) with fewer than 3 vertices"
        ));
    }
    for line in repairs.describe() {
        warnings.push(format!("{name}: {line}"));
    }
    match repaired {
        Some(m) => Ok(m),
        None => {
            let why = if faces > 0 {
                " (every face was skipped)"
            } else {
                ""
            };
            Err(MeshFileError::new(
                path,
                format!("the file has no triangles{why}"),
            ))
        }
    }
}

/// [`finish`] for one part of a multi-mesh file: a part left without triangles is
/// `None`, not an error, and what was repaired is returned for the caller to add up into
/// one warning for the whole file.
pub(crate) fn finish_parts(
    path: &Path,
    mesh: Mesh,
    options: MeshOptions,
) -> Result<(Option<Mesh>, crate::geometry::Repairs)> {
    let mut repairs = crate::geometry::Repairs::default();
    let mesh = repair_and_shade(path, mesh, options, &mut repairs)?;
    Ok((mesh, repairs))
}

fn repair_and_shade(
    path: &Path,
    mut mesh: Mesh,
    options: MeshOptions,
    repairs: &mut crate::geometry::Repairs,
) -> Result<Option<Mesh>> {
    let n = mesh.positions.len();
    if let Some((face, tri)) = mesh
        .triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
    {
        let index = tri.iter().find(|&&i| i as usize >= n).copied().unwrap_or(0);
        return Err(MeshFileError::new(
            path,
            format!("triangle {face} uses vertex {index}, but the file has only {n} vertices"),
        ));
    }
    *repairs = mesh.repair();
    if mesh.triangles.is_empty() {
        return Ok(None);
    }
    match options.smooth {
        Some(false) => mesh.normals.clear(),
        Some(true) if mesh.normals.is_empty() => mesh.compute_normals(),
        _ => {}
    }
    mesh.check()
        .map_err(|e| MeshFileError::new(path, format!("invalid mesh: {e}")))?;
    Ok(Some(mesh))
}

/// One textures cache per load, so materials sharing an image decode it once. A missing
/// or broken image is a warning and `None` (the material keeps its plain colour); an
/// image outside the folders a reference may reach ([`access::resolve_reference`]) is
/// not read and is kept in `refused`, which the loader turns into its error.
#[derive(Default)]
pub struct TextureCache {
    loaded: HashMap<PathBuf, Option<Arc<Texture>>>,
    pub refused: Option<String>,
}

impl TextureCache {
    /// The image `name` that file `referrer` names (relative to its folder).
    pub fn file(
        &mut self,
        referrer: &Path,
        name: &Path,
        warnings: &mut Vec<String>,
    ) -> Option<Arc<Texture>> {
        let path = match access::resolve_reference(referrer, name) {
            Ok(p) => p,
            Err(e) if e.contains("outside the folders") => {
                self.refused.get_or_insert_with(|| format!("texture {e}"));
                return None;
            }
            Err(e) => {
                warnings.push(format!(
                    "{}: {e}; using the plain colour instead",
                    referrer.display()
                ));
                return None;
            }
        };
        self.loaded
            .entry(path.clone())
            .or_insert_with(|| {
                let name = path.display().to_string();
                let decoded = access::read_input(&path, Limit::Image)
                    .map_err(|e| format!("cannot read texture {name}: {e}"))
                    .and_then(|bytes| Texture::decode(&bytes, &name).map_err(|e| e.to_string()));
                match decoded {
                    Ok(t) => Some(Arc::new(t)),
                    Err(e) => {
                        warnings.push(format!("{e}; using the plain colour instead"));
                        None
                    }
                }
            })
            .clone()
    }
}

/// One mesh of an asset with the transform that places it.
#[derive(Clone, Debug, PartialEq)]
pub struct AssetPart {
    pub name: Option<String>,
    pub mesh: Arc<Mesh>,
    pub transform: Option<Transform>,
}

/// Merges the parts of an asset into one mesh with their transforms baked in; parts share
/// materials by index (the asset's table).
pub(crate) fn merge_parts(
    path: &Path,
    parts: &[AssetPart],
    _warnings: &mut Vec<String>,
) -> Result<Mesh> {
    if parts.is_empty() {
        return Err(MeshFileError::new(path, "the file has no triangle meshes"));
    }
    if parts.len() == 1 && parts[0].transform.is_none() {
        return Ok((*parts[0].mesh).clone());
    }
    let mut out = Mesh::default();
    let any = |f: fn(&Mesh) -> bool| parts.iter().any(|p| f(&p.mesh));
    let (has_n, has_uv, has_c, has_m) = (
        any(|m| !m.normals.is_empty()),
        any(|m| !m.uvs.is_empty()),
        any(|m| !m.colors.is_empty()),
        any(|m| !m.materials.is_empty()),
    );
    for part in parts {
        let m = match &part.transform {
            Some(t) => part.mesh.transformed(t),
            None => (*part.mesh).clone(),
        };
        let base = out.positions.len() as u32;
        let mat_base = out.materials.len() as u32;
        let nv = m.positions.len();
        out.positions.extend(&m.positions);
        fill(&mut out.normals, &m.normals, nv, has_n, Vec3::ZERO);
        fill(&mut out.uvs, &m.uvs, nv, has_uv, glam::Vec2::ZERO);
        fill(&mut out.colors, &m.colors, nv, has_c, Color::ONE);
        out.triangles
            .extend(m.triangles.iter().map(|t| t.map(|i| i + base)));
        if has_m {
            if m.materials.is_empty() {
                out.materials.push(crate::shading::Material::default());
                out.face_materials
                    .extend(std::iter::repeat_n(mat_base, m.triangles.len()));
            } else {
                out.materials.extend(m.materials.iter().cloned());
                match m.face_materials.is_empty() {
                    true => out
                        .face_materials
                        .extend(std::iter::repeat_n(mat_base, m.triangles.len())),
                    false => out
                        .face_materials
                        .extend(m.face_materials.iter().map(|&f| f + mat_base)),
                }
            }
        }
        if out.positions.len() > u32::MAX as usize {
            return Err(MeshFileError::new(path, "more than 2^32 vertices"));
        }
    }
    Ok(out)
}

fn fill<T: Copy>(out: &mut Vec<T>, src: &[T], n: usize, wanted: bool, default: T) {
    if !wanted {
        return;
    }
    if src.is_empty() {
        out.extend(std::iter::repeat_n(default, n));
    } else {
        out.extend_from_slice(src);
    }
}

/// A scene made of one asset (`whitted render model.glb`): its meshes, and its own camera
/// and lights when it has them (glTF), otherwise a camera framing the model from the front
/// (+z, slightly above) and a light above-left of the camera.
pub fn scene_from_asset(path: &Path) -> Result<SceneDesc> {
    let mut desc = SceneDesc::default();
    desc.render.background = Color::splat(0.05);
    let (parts, camera, lights) = match MeshFormat::from_path(path) {
        Some(MeshFormat::Gltf) => {
            let a = gltf::load(path, MeshOptions::default())?;
            desc.warnings = a.warnings;
            (a.parts, a.camera, a.lights)
        }
        Some(_) => {
            let l = load_mesh(path, MeshOptions::default())?;
            desc.warnings = l.warnings;
            let part = AssetPart {
                name: path.file_stem().map(|s| s.to_string_lossy().into_owned()),
                mesh: Arc::new(l.mesh),
                transform: None,
            };
            (vec![part], None, Vec::new())
        }
        None => return Err(unknown_format(path)),
    };
    let mut bounds = Aabb::EMPTY;
    for p in &parts {
        let b = p.mesh.bounds();
        bounds = bounds.union(match &p.transform {
            Some(t) => b.transformed(&t.world_from_object),
            None => b,
        });
    }
    if bounds.is_empty() || !bounds.is_finite() {
        return Err(MeshFileError::new(path, "the file has no finite geometry"));
    }
    // A mesh placed by several nodes is kept as one copy (instances).
    let mut uses: HashMap<*const Mesh, usize> = HashMap::new();
    for p in &parts {
        *uses.entry(Arc::as_ptr(&p.mesh)).or_default() += 1;
    }
    for p in &parts {
        let uses = uses[&Arc::as_ptr(&p.mesh)];
        desc.meshes.push(MeshObjectDesc {
            name: p.name.clone(),
            mesh: p.mesh.clone(),
            transform: p.transform,
            material: None,
            shared: uses > 1,
            motion: None,
        });
    }
    let (cam, aspect) = match camera {
        Some((c, aspect)) => (c, aspect),
        None => (framing_camera(bounds), None),
    };
    if let Some(a) = aspect.filter(|a| a.is_finite() && *a > 0.05 && *a < 20.0) {
        desc.render.height = ((desc.render.width as f32 / a).round() as u32).max(1);
    }
    desc.lights = lights.into_iter().map(|l| l.into_light(bounds)).collect();
    if desc.lights.is_empty() {
        desc.lights.push(default_light(&cam, bounds));
    }
    desc.camera = cam;
    Ok(desc)
}

/// A camera looking at the centre of `bounds` from the front (+z) and a little above,
/// far enough for the bounding sphere to fit the vertical field of view.
pub fn framing_camera(bounds: Aabb) -> CameraDesc {
    let fov = 40.0f32;
    let c = bounds.center();
    let r = (bounds.extent().length() * 0.5).max(1e-6);
    let dist = r / (fov.to_radians() * 0.5).sin() * 1.1;
    let dir = Vec3::new(0.0, 0.35, 1.0).normalize();
    CameraDesc {
        position: c + dir * dist,
        look_at: c,
        up: Vec3::Y,
        fov_degrees: fov,
    }
}

/// A white point light above and to the left of the camera.
fn default_light(cam: &CameraDesc, bounds: Aabb) -> Light {
    let r = (bounds.extent().length() * 0.5).max(1e-6);
    let forward = (cam.look_at - cam.position).normalize();
    let right = forward.cross(cam.up).normalize_or_zero();
    Light::point(cam.position + (cam.up * 1.5 - right) * r * 2.0, Color::ONE)
}
