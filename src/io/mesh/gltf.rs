//! Stage 8 — glTF 2.0 (`.gltf` with `.bin` files or data URIs, and binary `.glb`). The
//! `gltf` crate parses and validates the JSON; the GLB container and every accessor are
//! read here, with each byte range checked first (the crate's readers index without
//! checking and can panic on hostile offsets or counts).
//!
//! | glTF | mapped to |
//! |---|---|
//! | scene (the default one, else the first) and its node tree | one part per (node, mesh), placed by the product of TRS/matrix transforms down the tree; a mesh used by several nodes is loaded once and shared |
//! | primitive modes triangles / strip / fan | triangles (strips and fans unrolled); points and lines skipped with a warning |
//! | `POSITION`, `NORMAL`, `TEXCOORD_0`, `COLOR_0`, indices | positions, normals, uv (flipped to `v` up), linear vertex colours, triangles |
//! | `baseColorFactor`, `baseColorTexture` | surface colour O, image texture (sRGB) times the factor |
//! | `metallicFactor` m, `roughnessFactor` r | `diffuse` = 1 − m; `specular` = 0.04 + 0.96·m; `shininess` = 2/α² − 2 with α = r² (1–10000); `reflection` = m·(1 − r)² (approximated: Phong has no microfacets) |
//! | `emissiveFactor` (× `KHR_materials_emissive_strength`) | `emission`: added to the surface's colour (an emissive texture is not read: with one, the emission is dropped with a warning) |
//! | `KHR_texture_transform` on the base colour texture | offset, rotation and scale applied to the uv before the lookup |
//! | `KHR_materials_transmission` | `transmission` (`k_t`), `diffuse` scaled by 1 − k_t |
//! | `KHR_materials_volume` (thickness > 0) with `KHR_materials_ior` | refraction by `ior` (1.5 by default); without a volume a transmissive surface is thin-walled: `ior` = 1, rays pass straight through |
//! | `alphaMode` BLEND | `transmission` at least 1 − alpha (thin-walled) |
//! | `KHR_lights_punctual` | point and spot lights: point lights at the node, `color · intensity` (candela) with quadratic falloff; spots lose their cone; directional lights become a point light far along −direction without falloff |
//! | the first camera met in the node tree | perspective camera (`yfov`, aspect); orthographic cameras are ignored with a warning |
//! | no material | the renderer's default material (glTF's default, fully metallic, would be black under Phong) |
//!
//! Not read, each with one warning line for the file: skins (meshes are drawn in their
//! bind pose), morph targets, animations, `TEXCOORD_1` and higher, texture maps other
//! than the base colour, and extensions other than those above (clearcoat, sheen, …).
//! A file that *requires* an extension not read here (Draco compression, quantized
//! positions) is refused with that reason first. Sparse accessors are an error; samplers
//! are not read (textures always repeat with bilinear filtering). Zero-area triangles are
//! dropped and counted in one warning for the whole file.

use super::{AssetPart, MeshFileError, MeshOptions, Result, finish_parts};
use crate::camera::CameraDesc;
use crate::geometry::Mesh;
use crate::geometry::Repairs;
use crate::io::access::{self, Limit};
use crate::math::{Aabb, Color, Transform, Vec3};
use crate::shading::{Falloff, Light, Material, Pattern, PointLight, Texture};
use base64::Engine;
use glam::{Affine2, Affine3A, Mat2, Mat4, Vec2};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::{Mode, Semantic};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// Deepest node nesting followed; deeper (or cyclic) hierarchies are an error.
const MAX_DEPTH: usize = 64;
/// Most node visits: a node listed as a child many times over can multiply visits.
const MAX_VISITS: usize = 1 << 20;
/// Most mesh placements (node visits that place a mesh): each is an instance with its own
/// transform and bounds, so a node graph that multiplies them is refused here rather than
/// by the memory limit.
pub const MAX_PLACEMENTS: usize = 1 << 16;

/// A light of the asset, in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct AssetLight {
    pub kind: AssetLightKind,
    pub position: Vec3,
    /// Unit direction the light shines in (directional and spot lights).
    pub direction: Vec3,
    /// `color · intensity`.
    pub color: Color,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AssetLightKind {
    Point,
    Spot,
    Directional,
}

impl AssetLight {
    /// The renderer's light: see the module table. `bounds` places directional lights.
    pub fn into_light(self, bounds: Aabb) -> Light {
        match self.kind {
            AssetLightKind::Point | AssetLightKind::Spot => Light::Point(PointLight {
                position: self.position,
                color: self.color,
                falloff: Falloff::Quadratic,
            }),
            AssetLightKind::Directional => {
                let r = (bounds.extent().length() * 0.5).max(1e-3);
                Light::point(bounds.center() - self.direction * (1000.0 * r), self.color)
            }
        }
    }
}

/// What a glTF file holds for the renderer.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfAsset {
    pub parts: Vec<AssetPart>,
    /// The first camera and its aspect ratio, if it gives one.
    pub camera: Option<(CameraDesc, Option<f32>)>,
    pub lights: Vec<AssetLight>,
    pub warnings: Vec<String>,
    /// Cameras the file defines (the first one met in the node tree is used).
    pub cameras: usize,
    /// The file's materials by name (`material N` for unnamed ones), in file order.
    pub material_names: Vec<String>,
}

/// The extensions read (see the module table); a file may use others, with a warning,
/// but not require them.
const READ_EXTENSIONS: [&str; 6] = [
    "KHR_lights_punctual",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_volume",
    "KHR_materials_emissive_strength",
    "KHR_texture_transform",
];

/// What a well-known extension that is not read does, for messages.
fn extension_what(ext: &str) -> Option<&'static str> {
    Some(match ext {
        "KHR_draco_mesh_compression" => "Draco-compressed meshes",
        "EXT_meshopt_compression" => "meshopt-compressed buffers",
        "KHR_mesh_quantization" => "quantized vertex attributes",
        "KHR_materials_clearcoat" => "clearcoat layers",
        "KHR_materials_sheen" => "sheen",
        "KHR_materials_specular" => "specular colour and strength",
        "KHR_materials_iridescence" => "iridescence",
        "KHR_materials_anisotropy" => "anisotropic highlights",
        "KHR_materials_unlit" => "unlit materials",
        "KHR_materials_pbrSpecularGlossiness" => "specular-glossiness materials",
        "KHR_materials_variants" => "material variants",
        "KHR_texture_basisu" => "Basis Universal textures",
        "EXT_texture_webp" => "WebP textures",
        "MSFT_texture_dds" => "DDS textures",
        "EXT_mesh_gpu_instancing" => "GPU instancing",
        _ => return None,
    })
}

/// One warning line per feature of the file that the loader does not read.
fn ignored_features(path: &Path, root: &gltf::json::Root) -> Vec<String> {
    let p = path.display();
    let mut out = Vec::new();
    for ext in &root.extensions_used {
        if !READ_EXTENSIONS.contains(&ext.as_str()) {
            let what = extension_what(ext).map_or(String::new(), |w| format!(" ({w})"));
            out.push(format!(
                "{p}: the glTF extension {ext}{what} is not supported and was ignored"
            ));
        }
    }
    let plural =
        |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
    if !root.skins.is_empty() {
        out.push(format!(
            "{p}: {} ignored: skinned meshes are drawn in their bind pose",
            plural(root.skins.len(), "skin", "skins")
        ));
    }
    let morphed = root
        .meshes
        .iter()
        .flat_map(|m| &m.primitives)
        .filter(|p| p.targets.as_ref().is_some_and(|t| !t.is_empty()))
        .count();
    if morphed > 0 {
        out.push(format!(
            "{p}: morph targets of {} ignored: drawn in their base shape",
            plural(morphed, "primitive", "primitives")
        ));
    }
    if !root.animations.is_empty() {
        out.push(format!(
            "{p}: {} ignored: drawn as posed in the file",
            plural(root.animations.len(), "animation", "animations")
        ));
    }
    let second_uv = root.meshes.iter().flat_map(|m| &m.primitives).any(|prim| {
        prim.attributes.keys().any(|k| {
            matches!(k, gltf::json::validation::Checked::Valid(Semantic::TexCoords(n)) if *n > 0)
        })
    });
    let texture_uses_second_uv = root.materials.iter().any(|m| {
        let base = m.pbr_metallic_roughness.base_color_texture.as_ref();
        base.is_some_and(|t| t.tex_coord != 0)
    });
    if second_uv || texture_uses_second_uv {
        out.push(format!(
            "{p}: second uv sets (TEXCOORD_1 and up) are not read: textures use TEXCOORD_0"
        ));
    }
    let maps: Vec<&str> = [
        (
            "normal",
            root.materials.iter().any(|m| m.normal_texture.is_some()),
        ),
        (
            "occlusion",
            root.materials.iter().any(|m| m.occlusion_texture.is_some()),
        ),
        (
            "metallic-roughness",
            root.materials.iter().any(|m| {
                m.pbr_metallic_roughness
                    .metallic_roughness_texture
                    .is_some()
            }),
        ),
        (
            "emissive",
            root.materials.iter().any(|m| m.emissive_texture.is_some()),
        ),
    ]
    .into_iter()
    .filter(|(_, used)| *used)
    .map(|(name, _)| name)
    .collect();
    if !maps.is_empty() {
        out.push(format!(
            "{p}: {} texture maps are not read (only the base colour texture is){}",
            maps.join(", "),
            if maps.contains(&"emissive") {
                "; materials with an emissive texture do not glow"
            } else {
                ""
            }
        ));
    }
    out
}

/// The crate's validation errors, the first in full and the rest counted (a broken
/// reference is often reported by every accessor that follows it).
fn validation_message(e: gltf::Error) -> String {
    match e {
        gltf::Error::Validation(list) if !list.is_empty() => {
            let (path, first) = &list[0];
            let more = match list.len() - 1 {
                0 => String::new(),
                1 => " (and 1 more problem)".into(),
                n => format!(" (and {n} more problems)"),
            };
            format!("invalid glTF: {path}: {first}{more}")
        }
        e => format!("invalid glTF: {e}"),
    }
}

/// Loads a `.gltf` or `.glb` file.
pub fn load(path: &Path, options: MeshOptions) -> Result<GltfAsset> {
    let bytes = super::read_file(path)?;
    parse(path, &bytes, options)
}

/// Parses glTF bytes; `path` names the file and anchors relative URIs.
pub fn parse(path: &Path, bytes: &[u8], options: MeshOptions) -> Result<GltfAsset> {
    let err = |m: String| MeshFileError::new(path, m);
    let (json, blob) = if bytes.starts_with(b"glTF") {
        split_glb(path, bytes)?
    } else {
        (bytes, None)
    };
    let root: gltf::json::Root =
        gltf::json::deserialize::from_slice(json).map_err(|e| err(format!("invalid glTF: {e}")))?;
    // A required extension not read here is the real cause of whatever else fails
    // (Draco-compressed accessors have no buffer views, for one): say it first.
    if let Some(ext) = root
        .extensions_required
        .iter()
        .find(|e| !READ_EXTENSIONS.contains(&e.as_str()))
    {
        return Err(err(format!(
            "the file requires the glTF extension {ext}{}, which is not supported",
            extension_what(ext).map_or(String::new(), |w| format!(" ({w})"))
        )));
    }
    let mut warnings = ignored_features(path, &root);
    // The crate's validation indexes the POSITION accessor before checking the index
    // exists (gltf-json 1.4.1, mesh.rs): check it first so a bad index is an error.
    for (mi, mesh) in root.meshes.iter().enumerate() {
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            let position = gltf::json::validation::Checked::Valid(Semantic::Positions);
            if let Some(i) = prim.attributes.get(&position)
                && i.value() >= root.accessors.len()
            {
                return Err(err(format!(
                    "invalid glTF: mesh {mi} primitive {pi}: POSITION accessor {} does not exist",
                    i.value()
                )));
            }
        }
    }
    let doc = gltf::Document::from_json(root).map_err(|e| err(validation_message(e)))?;
    let buffers = load_buffers(path, &doc, blob)?;
    let buffers: Vec<&[u8]> = buffers.iter().map(|b| &b[..]).collect();

    let mut loader = Loader {
        path,
        doc: &doc,
        buffers: &buffers,
        options,
        warnings: Vec::new(),
        meshes: HashMap::new(),
        materials: HashMap::new(),
        textures: HashMap::new(),
        visits: 0,
        repairs: Repairs::default(),
        repaired_meshes: 0,
        refused: None,
        asset: GltfAsset {
            parts: Vec::new(),
            camera: None,
            lights: Vec::new(),
            warnings: Vec::new(),
            cameras: doc.cameras().len(),
            material_names: doc
                .materials()
                .map(|m| {
                    m.name().map_or_else(
                        || format!("material {}", m.index().unwrap_or(0)),
                        str::to_string,
                    )
                })
                .collect(),
        },
    };
    let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(scene) => scene.nodes().collect(),
        None => {
            // No scene: every node that is nobody's child.
            let mut child = vec![false; doc.nodes().len()];
            for n in doc.nodes() {
                for c in n.children() {
                    child[c.index()] = true;
                }
            }
            doc.nodes().filter(|n| !child[n.index()]).collect()
        }
    };
    for node in roots {
        loader.visit(&node, Affine3A::IDENTITY, 0)?;
    }
    if let Some(e) = loader.refused {
        return Err(err(e));
    }
    let r = loader.repairs;
    if !r.is_empty() {
        let meshes = loader.repaired_meshes;
        for line in r.describe() {
            loader.warnings.push(format!(
                "{}: {line} in {meshes} mesh{}",
                path.display(),
                if meshes == 1 { "" } else { "es" }
            ));
        }
    }
    let mut asset = loader.asset;
    warnings.append(&mut loader.warnings);
    asset.warnings = warnings;
    if asset.parts.is_empty() {
        return Err(err("the file has no triangle meshes".into()));
    }
    Ok(asset)
}

/// The bytes of every buffer, read here rather than by the `gltf` crate (whose import
/// panics on some URIs and reads any path): the GLB's BIN chunk, data URIs, and files
/// that [`referenced_file`] allows. Each must hold at least its `byteLength`.
fn load_buffers<'a>(
    path: &Path,
    doc: &gltf::Document,
    blob: Option<&'a [u8]>,
) -> Result<Vec<std::borrow::Cow<'a, [u8]>>> {
    use std::borrow::Cow;
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let e = |m: String| MeshFileError::new(path, format!("buffer {}: {m}", buffer.index()));
        let data: Cow<[u8]> = match buffer.source() {
            gltf::buffer::Source::Bin => Cow::Borrowed(
                blob.ok_or_else(|| e("refers to the GLB's BIN chunk, which is absent".into()))?,
            ),
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                Cow::Owned(data_uri(uri).ok_or_else(|| e("its data URI cannot be decoded".into()))?)
            }
            gltf::buffer::Source::Uri(uri) => {
                let file = referenced_file(path, uri).map_err(e)?;
                Cow::Owned(
                    access::read_input(&file, Limit::Mesh)
                        .map_err(|m| e(format!("cannot read `{}`: {m}", file.display())))?,
                )
            }
        };
        if data.len() < buffer.length() {
            return Err(e(format!(
                "holds {} bytes, less than its byteLength {}",
                data.len(),
                buffer.length()
            )));
        }
        out.push(data);
    }
    Ok(out)
}

/// The file a (non-data) URI in glTF file `path` names: a relative reference, percent-
/// decoded, inside the folders [`access::resolve_reference`] allows. URIs with a scheme
/// (`file:`, `http:`) and absolute paths are refused.
fn referenced_file(path: &Path, uri: &str) -> std::result::Result<std::path::PathBuf, String> {
    let scheme = uri.split_once(':').is_some_and(|(s, _)| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
    });
    if scheme {
        return Err(format!(
            "URI `{}` has a scheme: only relative file names and data URIs are read",
            printable(uri)
        ));
    }
    let decoded = percent_decode_bytes(uri);
    let name = match String::from_utf8(decoded) {
        Ok(s) => s,
        Err(_) => {
            return Err(format!(
                "URI `{}` does not decode to a UTF-8 file name",
                printable(uri)
            ));
        }
    };
    if name.contains('\0') {
        return Err(format!("URI `{}` holds a NUL byte", printable(uri)));
    }
    access::resolve_reference(path, Path::new(&name))
}

/// `s` shortened to 80 characters with control characters escaped, for messages.
fn printable(s: &str) -> String {
    let mut out: String = s.chars().take(80).flat_map(char::escape_debug).collect();
    if s.chars().count() > 80 {
        out.push('…');
    }
    out
}

/// Splits a GLB container into its JSON and BIN chunks, checking every length.
fn split_glb<'a>(path: &Path, b: &'a [u8]) -> Result<(&'a [u8], Option<&'a [u8]>)> {
    let at = |pos: usize, m: &str| MeshFileError::at_byte(path, pos as u64, m);
    let u32_at = |pos: usize| -> Option<usize> {
        b.get(pos..pos + 4)
            .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]) as usize)
    };
    let version = u32_at(4).ok_or_else(|| at(0, "GLB header is truncated"))?;
    if version != 2 {
        return Err(at(
            4,
            &format!("GLB version {version} (only 2 is supported)"),
        ));
    }
    let total = u32_at(8).ok_or_else(|| at(8, "GLB header is truncated"))?;
    if total > b.len() {
        return Err(at(
            8,
            &format!(
                "GLB header claims {total} bytes, the file has {} (truncated)",
                b.len()
            ),
        ));
    }
    let b = &b[..total];
    let mut pos = 12;
    let mut json = None;
    let mut bin = None;
    while pos + 8 <= b.len() {
        let len = u32_at(pos).ok_or_else(|| at(pos, "truncated chunk header"))?;
        let kind = &b[pos + 4..pos + 8];
        let start = pos + 8;
        let end = start
            .checked_add(len)
            .filter(|&e| e <= b.len())
            .ok_or_else(|| {
                at(
                    pos,
                    &format!("chunk of {len} bytes runs past the end of the file"),
                )
            })?;
        match kind {
            b"JSON" if json.is_none() => json = Some(&b[start..end]),
            b"BIN\0" if bin.is_none() => bin = Some(&b[start..end]),
            _ => {} // unknown chunks are skipped, as the specification says
        }
        pos = end;
    }
    let json = json.ok_or_else(|| at(12, "GLB has no JSON chunk"))?;
    Ok((json, bin))
}

struct Loader<'p, 'b> {
    path: &'p Path,
    doc: &'b gltf::Document,
    buffers: &'b [&'b [u8]],
    options: MeshOptions,
    warnings: Vec<String>,
    /// Each glTF mesh loaded once (`None`: it had no triangles).
    meshes: HashMap<usize, Option<Arc<Mesh>>>,
    materials: HashMap<Option<usize>, Material>,
    textures: HashMap<usize, Option<Arc<Texture>>>,
    visits: usize,
    /// Repairs of all meshes together, and how many meshes needed any.
    repairs: Repairs,
    repaired_meshes: usize,
    /// The first image URI outside the folders references may reach: the load's error.
    refused: Option<String>,
    asset: GltfAsset,
}

impl<'b> Loader<'_, 'b> {
    fn err(&self, m: impl Into<String>) -> MeshFileError {
        MeshFileError::new(self.path, m)
    }

    fn visit(&mut self, node: &gltf::Node, parent: Affine3A, depth: usize) -> Result<()> {
        self.visits += 1;
        if depth > MAX_DEPTH || self.visits > MAX_VISITS {
            return Err(self.err(format!(
                "node hierarchy deeper than {MAX_DEPTH} levels or over {MAX_VISITS} node visits (a cycle?)"
            )));
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        let world = parent * Affine3A::from_mat4(local);
        if !world.is_finite() {
            return Err(self.err(format!("node {} has a non-finite transform", node.index())));
        }
        if let Some(mesh) = node.mesh()
            && let Some(m) = self.mesh(&mesh)?
        {
            let transform = if world == Affine3A::IDENTITY {
                None
            } else {
                Some(Transform::new(world).ok_or_else(|| {
                    self.err(format!("node {} has a singular transform", node.index()))
                })?)
            };
            if self.asset.parts.len() >= MAX_PLACEMENTS {
                return Err(self.err(format!(
                    "the node tree places meshes over {MAX_PLACEMENTS} times (node {} is reached by many paths?)",
                    node.index()
                )));
            }
            self.asset.parts.push(AssetPart {
                name: node.name().or(mesh.name()).map(str::to_string),
                mesh: m,
                transform,
            });
        }
        if let Some(cam) = node.camera()
            && self.asset.camera.is_none()
        {
            match cam.projection() {
                gltf::camera::Projection::Perspective(p) => {
                    let position = world.transform_point3(Vec3::ZERO);
                    let forward = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
                    let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
                    let fov = p.yfov().to_degrees();
                    if forward != Vec3::ZERO && up != Vec3::ZERO && fov > 0.0 && fov < 180.0 {
                        let desc = CameraDesc {
                            position,
                            look_at: position + forward,
                            up,
                            fov_degrees: fov,
                        };
                        self.asset.camera = Some((desc, p.aspect_ratio()));
                    } else {
                        self.warnings.push(format!(
                            "{}: camera {} is degenerate and was ignored",
                            self.path.display(),
                            cam.index()
                        ));
                    }
                }
                gltf::camera::Projection::Orthographic(_) => self.warnings.push(format!(
                    "{}: orthographic camera {} ignored (only perspective cameras are supported)",
                    self.path.display(),
                    cam.index()
                )),
            }
        }
        if let Some(light) = node.light() {
            use gltf::khr_lights_punctual::Kind;
            let kind = match light.kind() {
                Kind::Point => AssetLightKind::Point,
                Kind::Spot { .. } => AssetLightKind::Spot,
                Kind::Directional => AssetLightKind::Directional,
            };
            let color = Color::from_array(light.color()) * light.intensity();
            if color.is_finite() && color.min_element() >= 0.0 {
                self.asset.lights.push(AssetLight {
                    kind,
                    position: world.transform_point3(Vec3::ZERO),
                    direction: world
                        .transform_vector3(Vec3::NEG_Z)
                        .normalize_or(Vec3::NEG_Z),
                    color,
                });
            }
        }
        for child in node.children() {
            self.visit(&child, world, depth + 1)?;
        }
        Ok(())
    }

    /// The triangles of every primitive of `mesh`, as one mesh with per-face materials.
    fn mesh(&mut self, mesh: &gltf::Mesh) -> Result<Option<Arc<Mesh>>> {
        if let Some(m) = self.meshes.get(&mesh.index()) {
            return Ok(m.clone());
        }
        let mut out = Mesh::default();
        let mut material_slot: HashMap<Option<usize>, u32> = HashMap::new();
        let (mut has_n, mut has_uv, mut has_c) = (false, false, false);
        let mut parts = Vec::new();
        for prim in mesh.primitives() {
            let what = format!("mesh {} primitive {}", mesh.index(), prim.index());
            let mode = prim.mode();
            if matches!(
                mode,
                Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
            ) {
                self.warnings.push(format!(
                    "{}: {what} is made of points or lines and was skipped",
                    self.path.display()
                ));
                continue;
            }
            let pos = prim
                .get(&Semantic::Positions)
                .ok_or_else(|| self.err(format!("{what} has no POSITION")))?;
            let positions = self.read(&pos, &what, 3, true)?;
            let n = positions.len() / 3;
            let normals = match prim.get(&Semantic::Normals) {
                Some(a) => Some(self.read_n(&a, &what, 3, n)?),
                None => None,
            };
            let uvs = match prim.get(&Semantic::TexCoords(0)) {
                Some(a) => Some(self.read_n(&a, &what, 2, n)?),
                None => None,
            };
            let colors = match prim.get(&Semantic::Colors(0)) {
                Some(a) => {
                    let dims = match a.dimensions() {
                        Dimensions::Vec4 => 4,
                        _ => 3,
                    };
                    Some((self.read_n(&a, &what, dims, n)?, dims))
                }
                None => None,
            };
            let indices: Vec<u32> = match prim.indices() {
                Some(a) => {
                    let raw = self.read(&a, &what, 1, false)?;
                    let mut v = Vec::with_capacity(raw.len());
                    for (k, &x) in raw.iter().enumerate() {
                        if !(x >= 0.0 && (x as usize) < n) {
                            return Err(self.err(format!(
                                "{what}: index {k} is {x}, but there are only {n} vertices"
                            )));
                        }
                        v.push(x as u32);
                    }
                    v
                }
                None => (0..n as u32).collect(),
            };
            let tris = unroll(mode, &indices);
            let leftover = match mode {
                Mode::Triangles => indices.len() % 3,
                _ => 0,
            };
            if leftover > 0 {
                self.warnings.push(format!(
                    "{}: {what} has {} indices, not a multiple of 3: the last {leftover} were ignored",
                    self.path.display(),
                    indices.len()
                ));
            }
            has_n |= normals.is_some();
            has_uv |= uvs.is_some();
            has_c |= colors.is_some();
            let mat = prim.material().index();
            let next = material_slot.len() as u32;
            let slot = *material_slot.entry(mat).or_insert(next);
            parts.push((positions, normals, uvs, colors, tris, slot));
        }
        for (positions, normals, uvs, colors, tris, slot) in parts {
            let base = out.positions.len() as u32;
            let n = positions.len() / 3;
            out.positions.extend(
                positions
                    .chunks_exact(3)
                    .map(|c| Vec3::new(c[0], c[1], c[2])),
            );
            if has_n {
                match normals {
                    Some(v) => out
                        .normals
                        .extend(v.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2]))),
                    None => out.normals.extend(std::iter::repeat_n(Vec3::ZERO, n)),
                }
            }
            if has_uv {
                match uvs {
                    // glTF's v runs down the image; the sampler's runs up.
                    Some(v) => out
                        .uvs
                        .extend(v.chunks_exact(2).map(|c| Vec2::new(c[0], 1.0 - c[1]))),
                    None => out.uvs.extend(std::iter::repeat_n(Vec2::ZERO, n)),
                }
            }
            if has_c {
                match colors {
                    Some((v, d)) => out
                        .colors
                        .extend(v.chunks_exact(d).map(|c| Color::new(c[0], c[1], c[2]))),
                    None => out.colors.extend(std::iter::repeat_n(Color::ONE, n)),
                }
            }
            out.face_materials
                .extend(std::iter::repeat_n(slot, tris.len()));
            out.triangles
                .extend(tris.iter().map(|t| t.map(|i| i + base)));
            if out.positions.len() > u32::MAX as usize / 2 {
                return Err(self.err("mesh has too many vertices"));
            }
        }
        let mut slots: Vec<(Option<usize>, u32)> = material_slot.into_iter().collect();
        slots.sort_by_key(|s| s.1);
        for (index, _) in slots {
            let m = self.material(index);
            out.materials.push(m);
        }
        let (result, r) = finish_parts(self.path, out, self.options)?;
        if !r.is_empty() {
            self.repaired_meshes += 1;
            self.repairs.non_finite_faces += r.non_finite_faces;
            self.repairs.degenerate_faces += r.degenerate_faces;
            self.repairs.bad_attributes += r.bad_attributes;
        }
        let result = result.map(Arc::new);
        self.meshes.insert(mesh.index(), result.clone());
        Ok(result)
    }

    fn read_n(&self, a: &gltf::Accessor, what: &str, dims: usize, n: usize) -> Result<Vec<f32>> {
        let v = self.read(a, what, dims, true)?;
        if v.len() != n * dims {
            return Err(self.err(format!(
                "{what}: accessor {} has {} elements, POSITION has {n}",
                a.index(),
                v.len() / dims
            )));
        }
        Ok(v)
    }

    /// Reads an accessor of `dims` components as floats, every byte range checked.
    /// Normalized integers are scaled as the specification says.
    fn read(&self, a: &gltf::Accessor, what: &str, dims: usize, float: bool) -> Result<Vec<f32>> {
        let e = |m: String| self.err(format!("{what}: accessor {}: {m}", a.index()));
        if a.sparse().is_some() {
            return Err(e("sparse accessors are not supported".into()));
        }
        let comps = match a.dimensions() {
            Dimensions::Scalar => 1,
            Dimensions::Vec2 => 2,
            Dimensions::Vec3 => 3,
            Dimensions::Vec4 => 4,
            _ => 0,
        };
        if comps != dims {
            return Err(e(format!(
                "has {comps} components per element, expected {dims}"
            )));
        }
        let ty = a.data_type();
        let size = match ty {
            DataType::I8 | DataType::U8 => 1,
            DataType::I16 | DataType::U16 => 2,
            DataType::U32 | DataType::F32 => 4,
        };
        if float && !(ty == DataType::F32 || a.normalized()) {
            return Err(e("must be float or normalized integers".into()));
        }
        let view = a.view().ok_or_else(|| e("has no buffer view".into()))?;
        let buffer = self
            .buffers
            .get(view.buffer().index())
            .ok_or_else(|| e("refers to a missing buffer".into()))?;
        let elem = size * comps;
        let stride = view.stride().unwrap_or(elem);
        if stride < elem {
            return Err(e(format!(
                "stride {stride} is smaller than an element ({elem})"
            )));
        }
        let count = a.count();
        let view_end = view
            .offset()
            .checked_add(view.length())
            .filter(|&end| end <= buffer.len())
            .ok_or_else(|| e("buffer view runs past the end of its buffer".into()))?;
        let bytes = &buffer[view.offset()..view_end];
        let needed = if count == 0 {
            Some(0)
        } else {
            (count - 1)
                .checked_mul(stride)
                .and_then(|x| x.checked_add(elem))
                .and_then(|x| x.checked_add(a.offset()))
        };
        if needed.is_none_or(|n| n > bytes.len()) {
            return Err(e(format!(
                "{count} elements do not fit in a buffer view of {} bytes (truncated?)",
                bytes.len()
            )));
        }
        let norm = a.normalized() && ty != DataType::F32;
        let mut out = Vec::with_capacity(count * comps);
        for i in 0..count {
            let start = a.offset() + i * stride;
            for c in 0..comps {
                let b = &bytes[start + c * size..start + (c + 1) * size];
                let v = match ty {
                    DataType::I8 => {
                        let x = b[0] as i8 as f32;
                        if norm { (x / 127.0).max(-1.0) } else { x }
                    }
                    DataType::U8 => {
                        let x = b[0] as f32;
                        if norm { x / 255.0 } else { x }
                    }
                    DataType::I16 => {
                        let x = i16::from_le_bytes([b[0], b[1]]) as f32;
                        if norm { (x / 32767.0).max(-1.0) } else { x }
                    }
                    DataType::U16 => {
                        let x = u16::from_le_bytes([b[0], b[1]]) as f32;
                        if norm { x / 65535.0 } else { x }
                    }
                    // Index values above 2^24 lose precision in f32; meshes that large
                    // are refused elsewhere long before.
                    DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
                    DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                };
                out.push(v);
            }
        }
        Ok(out)
    }

    /// The Whitted material for glTF material `index` (see the module table).
    fn material(&mut self, index: Option<usize>) -> Material {
        if let Some(m) = self.materials.get(&index) {
            return m.clone();
        }
        let m = index.and_then(|i| self.doc_material(i)).unwrap_or_default();
        self.materials.insert(index, m.clone());
        m
    }

    fn doc_material(&mut self, index: usize) -> Option<Material> {
        let doc = self.doc;
        let mat = doc.materials().nth(index)?;
        let pbr = mat.pbr_metallic_roughness();
        let transmission = mat.transmission().map_or(0.0, |t| t.transmission_factor());
        let volume = mat.volume().is_some_and(|v| v.thickness_factor() > 0.0);
        let factor = pbr.base_color_factor();
        let mut m = map_material(
            factor,
            pbr.metallic_factor(),
            pbr.roughness_factor(),
            transmission,
            volume,
            mat.ior(),
            mat.alpha_mode() == gltf::material::AlphaMode::Blend,
        );
        let emission =
            Color::from_array(mat.emissive_factor()) * mat.emissive_strength().unwrap_or(1.0);
        if mat.emissive_texture().is_none() && emission.is_finite() {
            m.emission = emission.max(Color::ZERO);
        }
        if let Some(info) = pbr.base_color_texture() {
            let image = info.texture().source();
            if let Some(t) = self.texture(&image) {
                m.pattern = Pattern::texture(t, m.pattern.colors[0]);
                m.pattern.uv_transform = info
                    .texture_transform()
                    .map(|t| uv_transform(t.offset().into(), t.rotation(), t.scale().into()));
            }
        }
        Some(m)
    }

    /// Decodes image `image` once; failures are warnings (the plain colour is kept).
    fn texture(&mut self, image: &gltf::Image) -> Option<Arc<Texture>> {
        if let Some(t) = self.textures.get(&image.index()) {
            return t.clone();
        }
        let name = format!("{} image {}", self.path.display(), image.index());
        let bytes: std::result::Result<Vec<u8>, String> = match image.source() {
            gltf::image::Source::View { view, .. } => self
                .buffers
                .get(view.buffer().index())
                .and_then(|b| {
                    let end = view.offset().checked_add(view.length())?;
                    b.get(view.offset()..end)
                })
                .map(<[u8]>::to_vec)
                .ok_or_else(|| "its buffer view runs past the end of the buffer".to_string()),
            gltf::image::Source::Uri { uri, .. } if uri.starts_with("data:") => {
                data_uri(uri).ok_or_else(|| "its data URI cannot be decoded".to_string())
            }
            gltf::image::Source::Uri { uri, .. } => match referenced_file(self.path, uri) {
                Ok(file) => access::read_input(&file, Limit::Image)
                    .map_err(|e| format!("cannot read {}: {e}", file.display())),
                // A missing image is a warning, as in OBJ; one not to be read, an error.
                Err(e) if e.starts_with("cannot read") => Err(e),
                Err(e) => {
                    self.refused
                        .get_or_insert(format!("image {}: {e}", image.index()));
                    Err(e)
                }
            },
        };
        let t = match bytes.map(|b| Texture::decode(&b, &name).map_err(|e| e.to_string())) {
            Ok(Ok(t)) => Some(Arc::new(t)),
            Ok(Err(m)) | Err(m) => {
                self.warnings
                    .push(format!("{name}: {m}; using the plain colour instead"));
                None
            }
        };
        self.textures.insert(image.index(), t.clone());
        t
    }
}

/// `KHR_texture_transform` (`T · R · S` on glTF's uv, whose v runs down the image) as a
/// transform of this renderer's uv, whose v runs up: `F · T · R · S · F` with
/// `F(u, v) = (u, 1 − v)`.
pub fn uv_transform(offset: Vec2, rotation: f32, scale: Vec2) -> Affine2 {
    let (s, c) = rotation.sin_cos();
    // The extension's rotation matrix, by columns: (cos, sin), (−sin, cos).
    let trs = Affine2::from_mat2_translation(
        Mat2::from_cols(Vec2::new(c, s), Vec2::new(-s, c)) * Mat2::from_diagonal(scale),
        offset,
    );
    let flip = Affine2::from_mat2_translation(Mat2::from_diagonal(Vec2::new(1.0, -1.0)), Vec2::Y);
    flip * trs * flip
}

/// Triangles from a primitive's index list by its mode (strips alternate winding so every
/// triangle keeps the orientation of the first).
fn unroll(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::TriangleStrip => (2..idx.len())
            .map(|k| {
                if k % 2 == 0 {
                    [idx[k - 2], idx[k - 1], idx[k]]
                } else {
                    [idx[k - 1], idx[k - 2], idx[k]]
                }
            })
            .collect(),
        Mode::TriangleFan => (2..idx.len())
            .map(|k| [idx[0], idx[k - 1], idx[k]])
            .collect(),
        _ => idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
    }
}

/// Maps a glTF material (see the module table).
pub fn map_material(
    base_color: [f32; 4],
    metallic: f32,
    roughness: f32,
    transmission: f32,
    volume: bool,
    ior: Option<f32>,
    blend: bool,
) -> Material {
    let m = metallic.clamp(0.0, 1.0);
    let r = roughness.clamp(0.0, 1.0);
    let alpha = (r * r).max(1e-3);
    let mut k_t = transmission.clamp(0.0, 1.0);
    if blend {
        k_t = k_t.max(1.0 - base_color[3].clamp(0.0, 1.0));
    }
    Material {
        pattern: Pattern::solid(
            Color::new(base_color[0], base_color[1], base_color[2]).max(Color::ZERO),
        ),
        ambient: 0.1,
        diffuse: (1.0 - m) * (1.0 - k_t),
        specular: 0.04 + 0.96 * m,
        shininess: (2.0 / (alpha * alpha) - 2.0).clamp(1.0, 10000.0),
        reflection: m * (1.0 - r) * (1.0 - r),
        transmission: k_t,
        ior: if volume && k_t > 0.0 {
            ior.filter(|i| i.is_finite() && *i > 0.0 && *i <= 1000.0)
                .unwrap_or(1.5)
        } else {
            1.0
        },
        ..Material::default()
    }
}

/// Decodes a data URI's payload (`data:[mime][;base64],payload`).
pub(crate) fn data_uri(uri: &str) -> Option<Vec<u8>> {
    let rest = uri.strip_prefix("data:")?;
    let (meta, payload) = rest.split_once(',')?;
    if meta.ends_with(";base64") {
        base64::engine::general_purpose::STANDARD
            .decode(payload.trim())
            .ok()
    } else {
        Some(percent_decode(payload).into_bytes())
    }
}

/// `%20` and friends in a relative URI.
fn percent_decode(s: &str) -> String {
    String::from_utf8_lossy(&percent_decode_bytes(s)).into_owned()
}

/// [`percent_decode`] to raw bytes.
fn percent_decode_bytes(s: &str) -> Vec<u8> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    out
}

/// Writes a GLB of positions and triangles with `u32` indices (for tests and the load
/// benchmark).
pub fn write_glb(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<u8> {
    let mut bin = Vec::with_capacity(positions.len() * 12 + triangles.len() * 12);
    for p in positions {
        for c in p.to_array() {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    let pos_len = bin.len();
    for t in triangles {
        for i in t {
            bin.extend_from_slice(&i.to_le_bytes());
        }
    }
    let b = Aabb::from_points(positions.iter().copied());
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "buffers": [{{"byteLength": {}}}],
 "bufferViews": [{{"buffer": 0, "byteLength": {pos_len}}}, {{"buffer": 0, "byteOffset": {pos_len}, "byteLength": {}}}],
 "accessors": [{{"bufferView": 0, "componentType": 5126, "count": {}, "type": "VEC3", "min": [{}, {}, {}], "max": [{}, {}, {}]}},
               {{"bufferView": 1, "componentType": 5125, "count": {}, "type": "SCALAR"}}],
 "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1}}]}}],
 "nodes": [{{"mesh": 0}}], "scenes": [{{"nodes": [0]}}], "scene": 0}}"#,
        bin.len(),
        triangles.len() * 12,
        positions.len(),
        b.min.x,
        b.min.y,
        b.min.z,
        b.max.x,
        b.max.y,
        b.max.z,
        triangles.len() * 3
    );
    let mut j = json.into_bytes();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}
