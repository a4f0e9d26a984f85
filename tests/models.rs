//! Models rendered on their own and read leniently: the presentable default scene around
//! a model (framing camera, ground plane, key and fill lights, a few samples), what
//! `info` reports, one warning per glTF feature that is not read, texture transforms and
//! emission, and real files other tools open (a PLY header with a bare text line). The
//! files are written by the tests themselves.

use std::path::{Path, PathBuf};
use std::process::Command;
use whitted::io::mesh::{MeshOptions, gltf, ply};
use whitted::io::model::{ModelSetup, StudioLights, load_asset, scene_from_model};
use whitted::prelude::*;

/// A fresh directory for one test's files.
fn dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("whitted-models-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(d: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let p = d.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// One triangle in ASCII PLY, with `extra` lines inserted after the format line.
fn triangle_ply(extra: &str) -> String {
    format!(
        "ply\nformat ascii 1.0\n{extra}element vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"
    )
}

/// Blender 2.47 wrote its banner as a bare header line (Debian's assimp-testmodels
/// `PLY/Wuson.ply`): it is read as a comment with a warning naming the line. A word close
/// to a keyword (a misspelt `property`) still stops the load, since skipping it would
/// misread the data.
#[test]
fn a_bare_text_line_in_a_ply_header_is_a_warning() {
    let d = dir("ply-banner");
    let p = write(
        &d,
        "banner.ply",
        triangle_ply("Created by Blender3D 247 - www.blender.org, source file: \n"),
    );
    let l = ply::load(&p, MeshOptions::default()).unwrap();
    assert_eq!(l.mesh.triangles, vec![[0, 1, 2]]);
    assert_eq!(l.warnings.len(), 1, "{:?}", l.warnings);
    assert!(
        l.warnings[0].ends_with(
            "banner.ply:3: `Created by Blender3D 247 - www.blender.org, source file:` is not a PLY header line; read as a comment"
        ),
        "{}",
        l.warnings[0]
    );
    let p = write(
        &d,
        "typo.ply",
        triangle_ply("").replace("property float y", "propery float y"),
    );
    let e = ply::load(&p, MeshOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("typo.ply:5: cannot read header line `propery float y`"),
        "{e}"
    );
}

/// The real file, where the system has it.
#[test]
fn wuson_ply_opens() {
    let p = Path::new("/usr/share/assimp/models/PLY/Wuson.ply");
    if !p.exists() {
        eprintln!(
            "skipped: {} is not installed (assimp-testmodels)",
            p.display()
        );
        return;
    }
    let l = ply::load(p, MeshOptions::default()).unwrap();
    // Its header: 11,184 vertices and 3,732 faces.
    assert_eq!(l.mesh.positions.len(), 11184);
    assert_eq!(l.mesh.triangles.len(), 3732);
    assert!(
        l.warnings
            .iter()
            .any(|w| w.contains(":3: `Created by Blender3D"))
    );
}

// ---- glTF: a quad in the unit square of z = 0, written by hand ---------------------------

/// A glTF with one quad (positions, uv, u16 indices, in a data URI). `primitive` is
/// spliced into the primitive (after its attributes), `top` into the top-level object.
fn quad_gltf(primitive: &str, top: &str) -> String {
    let positions: [[f32; 3]; 4] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let uvs: [[f32; 2]; 4] = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let mut bin = Vec::new();
    for p in positions {
        for c in p {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    for uv in uvs {
        for c in uv {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::Engine::encode(&base64::engine::general_purpose::STANDARD, &bin)
    );
    format!(
        r#"{{"asset": {{"version": "2.0"}},
 "buffers": [{{"byteLength": {len}, "uri": "{uri}"}}],
 "bufferViews": [{{"buffer": 0, "byteLength": 48}}, {{"buffer": 0, "byteOffset": 48, "byteLength": 32}}, {{"buffer": 0, "byteOffset": 80, "byteLength": 12}}],
 "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
               {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"}},
               {{"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}}],
 "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "indices": 2{primitive}}}]}}],
 "nodes": [{{"mesh": 0}}], "scenes": [{{"nodes": [0]}}], "scene": 0{top}}}"#,
        len = bin.len()
    )
}

fn warnings_of(d: &Path, name: &str, json: String) -> Vec<String> {
    let p = write(d, name, json);
    gltf::load(&p, MeshOptions::default()).unwrap().warnings
}

/// One warning line per feature that is not read, naming the file; none for a file that
/// uses only what is read.
#[test]
fn gltf_features_not_read_are_one_warning_each() {
    let d = dir("gltf-ignored");
    assert_eq!(
        warnings_of(&d, "plain.gltf", quad_gltf("", "")),
        Vec::<String>::new()
    );
    let top = r#",
 "extensionsUsed": ["KHR_materials_clearcoat", "KHR_texture_transform", "KHR_draco_mesh_compression"],
 "skins": [{"joints": [0]}],
 "animations": [{"channels": [], "samplers": []}, {"channels": [], "samplers": []}]"#;
    // Morph targets and a second uv set on the primitive.
    let prim = r#", "targets": [{"POSITION": 0}]"#;
    let w = warnings_of(
        &d,
        "busy.gltf",
        quad_gltf(prim, top).replace(
            r#""TEXCOORD_0": 1}"#,
            r#""TEXCOORD_0": 1, "TEXCOORD_1": 1}"#,
        ),
    );
    let f = d.join("busy.gltf").display().to_string();
    assert_eq!(
        w,
        vec![
            format!(
                "{f}: the glTF extension KHR_materials_clearcoat (clearcoat layers) is not supported and was ignored"
            ),
            format!(
                "{f}: the glTF extension KHR_draco_mesh_compression (Draco-compressed meshes) is not supported and was ignored"
            ),
            format!("{f}: 1 skin ignored: skinned meshes are drawn in their bind pose"),
            format!("{f}: morph targets of 1 primitive ignored: drawn in their base shape"),
            format!("{f}: 2 animations ignored: drawn as posed in the file"),
            format!(
                "{f}: second uv sets (TEXCOORD_1 and up) are not read: textures use TEXCOORD_0"
            ),
        ]
    );
}

/// A required extension that is not read is the error, stated first and once; an invalid
/// file's error names its first problem and counts the rest, with one "invalid glTF".
#[test]
fn gltf_errors_state_the_cause_first_and_once() {
    let d = dir("gltf-errors");
    let draco = quad_gltf(
        "",
        r#", "extensionsUsed": ["KHR_draco_mesh_compression"], "extensionsRequired": ["KHR_draco_mesh_compression"]"#,
    );
    let p = write(&d, "draco.gltf", draco);
    let e = gltf::load(&p, MeshOptions::default())
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        format!(
            "{}: the file requires the glTF extension KHR_draco_mesh_compression (Draco-compressed meshes), which is not supported",
            p.display()
        )
    );
    // Three accessors naming a buffer view that does not exist.
    let broken = quad_gltf("", "")
        .replace(r#""bufferView": 1,"#, r#""bufferView": 7,"#)
        .replace(r#""bufferView": 2,"#, r#""bufferView": 8,"#)
        .replace(r#""bufferView": 0,"#, r#""bufferView": 9,"#);
    let p = write(&d, "broken.gltf", broken);
    let e = gltf::load(&p, MeshOptions::default())
        .unwrap_err()
        .to_string();
    assert_eq!(e.matches("invalid glTF").count(), 1, "{e}");
    assert!(
        e.starts_with(&format!(
            "{}: invalid glTF: accessors[0].bufferView",
            p.display()
        )),
        "{e}"
    );
    assert!(e.contains(" more problem"), "{e}");
}

/// Degenerate triangles in several meshes: one warning for the whole file.
#[test]
fn gltf_degenerate_triangles_are_one_summary_line() {
    let d = dir("gltf-degenerate");
    // Two meshes on the same accessors, each drawn by a node.
    let json = quad_gltf("", "")
        .replace(
            r#""meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2}]}]"#,
            r#""meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 2}]}, {"primitives": [{"attributes": {"POSITION": 0}, "indices": 2}]}]"#,
        )
        .replace(
            r#""nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]"#,
            r#""nodes": [{"mesh": 0}, {"mesh": 1}], "scenes": [{"nodes": [0, 1]}]"#,
        );
    // Indices 0 1 1 (zero area) and 0 2 3.
    let json = json.replace(&index_uri_of(&json), &index_uri(&[0, 1, 1, 0, 2, 3]));
    let p = write(&d, "flat.gltf", json);
    let a = gltf::load(&p, MeshOptions::default()).unwrap();
    assert_eq!(a.parts.len(), 2);
    assert_eq!(
        a.warnings,
        vec![format!(
            "{}: skipped 2 degenerate (zero-area) triangle(s) in 2 meshes",
            p.display()
        )]
    );
}

/// The data URI of `quad_gltf`'s buffer.
fn index_uri_of(json: &str) -> String {
    let start = json.find("data:").unwrap();
    let end = start + json[start..].find('"').unwrap();
    json[start..end].to_string()
}

/// `quad_gltf`'s buffer with other u16 indices.
fn index_uri(indices: &[u16; 6]) -> String {
    let uri = index_uri_of(&quad_gltf("", ""));
    let b64 = uri.split_once(',').unwrap().1;
    let mut bin = base64::Engine::decode(&base64::engine::general_purpose::STANDARD, b64).unwrap();
    for (k, i) in indices.iter().enumerate() {
        bin[80 + 2 * k..82 + 2 * k].copy_from_slice(&i.to_le_bytes());
    }
    format!(
        "data:application/octet-stream;base64,{}",
        base64::Engine::encode(&base64::engine::general_purpose::STANDARD, &bin)
    )
}

/// `KHR_texture_transform` in this renderer's uv (v up): `F·T·R·S·F`, F(u, v) = (u, 1 − v).
#[test]
fn texture_transform_maps_uv_as_the_extension_says() {
    use glam::Vec2;
    let close = |a: Vec2, b: Vec2| (a - b).abs().max_element() < 1e-6;
    // Offset (0.5, 0): glTF (0, 1), which is (0, 0) here, goes to glTF (0.5, 1): (0.5, 0).
    let t = gltf::uv_transform(Vec2::new(0.5, 0.0), 0.0, Vec2::ONE);
    assert!(close(t.transform_point2(Vec2::ZERO), Vec2::new(0.5, 0.0)));
    // Offset (0, 0.25) moves glTF v down the image: here v goes from 0.5 to 0.25.
    let t = gltf::uv_transform(Vec2::new(0.0, 0.25), 0.0, Vec2::ONE);
    assert!(close(
        t.transform_point2(Vec2::new(0.3, 0.5)),
        Vec2::new(0.3, 0.25)
    ));
    // Scale 2: glTF (0.25, 0.25) → (0.5, 0.5); here (0.25, 0.75) → (0.5, 0.5).
    let t = gltf::uv_transform(Vec2::ZERO, 0.0, Vec2::splat(2.0));
    assert!(close(
        t.transform_point2(Vec2::new(0.25, 0.75)),
        Vec2::new(0.5, 0.5)
    ));
    // Rotation 90°: the matrix's columns (cos, sin), (−sin, cos) take glTF (1, 0) to
    // (0, 1); here (1, 1) → (0, 0).
    let t = gltf::uv_transform(Vec2::ZERO, std::f32::consts::FRAC_PI_2, Vec2::ONE);
    assert!(close(
        t.transform_point2(Vec2::new(1.0, 1.0)),
        Vec2::new(0.0, 0.0)
    ));
}

/// A file's texture transform reaches the material's pattern; its emissive factor (times
/// `KHR_materials_emissive_strength`) the material's emission, which shows in the render.
#[test]
fn gltf_texture_transform_and_emission_are_read() {
    let d = dir("gltf-emissive");
    // A 1×1 PNG texture.
    let png = {
        let img = image::RgbImage::from_pixel(1, 1, image::Rgb([255, 255, 255]));
        let mut c = std::io::Cursor::new(Vec::new());
        img.write_to(&mut c, image::ImageFormat::Png).unwrap();
        c.into_inner()
    };
    write(&d, "white.png", png);
    let top = r#",
 "extensionsUsed": ["KHR_texture_transform", "KHR_materials_emissive_strength"],
 "images": [{"uri": "white.png"}], "textures": [{"source": 0}],
 "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0,
     "extensions": {"KHR_texture_transform": {"offset": [0.5, 0], "scale": [2, 2]}}}},
   "emissiveFactor": [1.0, 0.5, 0.0],
   "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}}}]"#;
    let p = write(&d, "glow.gltf", quad_gltf(r#", "material": 0"#, top));
    let a = gltf::load(&p, MeshOptions::default()).unwrap();
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    let m = &a.parts[0].mesh.materials[0];
    assert_eq!(m.emission, Color::new(2.0, 1.0, 0.0));
    assert_eq!(
        m.pattern.uv_transform,
        Some(gltf::uv_transform(
            glam::Vec2::new(0.5, 0.0),
            0.0,
            glam::Vec2::splat(2.0)
        ))
    );
    // Rendered with no lights, no ground, looking at the quad's front: each pixel on it
    // is ambient k_a·O·I_a (0.1 · white · 1, the glTF mapping's k_a) plus the emission.
    let setup = ModelSetup {
        ground: false,
        studio_lights: StudioLights::Never,
        frame: true,
        samples: 1,
    };
    let mut desc = scene_from_model(&p, &setup).unwrap();
    desc.render.width = 9;
    desc.render.height = 9;
    let out = render(&Scene::build(desc).unwrap(), &RenderOptions::default());
    let centre = out.image.get(4, 4);
    assert!(
        (centre - Color::new(2.1, 1.1, 0.1)).abs().max_element() < 1e-5,
        "{centre}"
    );
}

/// A model alone: framed, on a ground plane just under it, lit by key and fill lights,
/// 4 samples; each of those can be turned off.
#[test]
fn a_model_alone_gets_ground_lights_and_samples() {
    let d = dir("alone");
    // The one triangle of `triangle_ply`, y from 0 to 1.
    let p = write(&d, "t.ply", triangle_ply(""));
    let desc = scene_from_model(&p, &ModelSetup::default()).unwrap();
    assert_eq!(desc.render.samples, 4);
    assert_eq!(desc.lights.len(), 2, "key and fill");
    assert_eq!(desc.objects.len(), 1, "the ground");
    let Shape::Plane(ground) = &desc.objects[0].shape else {
        panic!("the ground is a plane: {:?}", desc.objects[0].shape)
    };
    assert_eq!(ground.normal, Vec3::Y);
    // Bounding radius √2/2 (the box is 1 × 1 × 0): a thousandth of it below y = 0.
    let r = 2f32.sqrt() / 2.0;
    assert!(
        (ground.point.y + 1e-3 * r).abs() < 1e-7,
        "{}",
        ground.point.y
    );
    // Checker squares: 10^⌊log10(0.4 r)⌋ = 0.1.
    let m = &desc.materials[desc.objects[0].material];
    assert!((m.pattern.size - 0.1).abs() < 1e-6);
    // Key brighter than fill, both about three radii from the centre (0.5, 0.5, 0).
    let (Light::Point(key), Light::Point(fill)) = (&desc.lights[0], &desc.lights[1]);
    assert!(key.color.x > fill.color.x);
    let c = Vec3::new(0.5, 0.5, 0.0);
    assert!(((key.position - c).length() - 3.0 * r).abs() < 1e-4);
    assert!(key.position.y > c.y && key.position.y > fill.position.y);
    let bare = ModelSetup {
        ground: false,
        studio_lights: StudioLights::Never,
        frame: false,
        samples: 2,
    };
    let desc = scene_from_model(&p, &bare).unwrap();
    assert!(desc.objects.is_empty() && desc.lights.is_empty());
    assert_eq!(desc.render.samples, 2);
    // The render shows the ground: the bottom row is not the background.
    let mut desc = scene_from_model(&p, &ModelSetup::default()).unwrap();
    desc.render.width = 16;
    desc.render.height = 12;
    let out = render(&Scene::build(desc).unwrap(), &RenderOptions::default());
    assert_ne!(out.image.get(8, 11), whitted::io::model::MODEL_BACKGROUND);
}

/// A glTF's own light keeps the studio lights away unless asked for.
#[test]
fn a_model_with_its_own_light_is_lit_by_it() {
    let d = dir("own-light");
    let top = r#",
 "extensionsUsed": ["KHR_lights_punctual"],
 "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 3}]}},
 "nodes": [{"mesh": 0}, {"extensions": {"KHR_lights_punctual": {"light": 0}}, "translation": [0, 2, 2]}],
 "scenes": [{"nodes": [0, 1]}]"#;
    let json = quad_gltf("", top).replace(
        r#""nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0"#,
        r#""scene": 0"#,
    );
    let p = write(&d, "lit.gltf", json);
    let own = scene_from_model(&p, &ModelSetup::default()).unwrap();
    assert_eq!(own.lights.len(), 1);
    let always = ModelSetup {
        studio_lights: StudioLights::Always,
        ..ModelSetup::default()
    };
    assert_eq!(scene_from_model(&p, &always).unwrap().lights.len(), 3);
    let a = load_asset(&p).unwrap();
    assert_eq!(
        (a.triangles(), a.meshes(), a.lights.len(), a.cameras),
        (2, 1, 1, 0)
    );
}

fn whitted(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_whitted"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// `whitted info`: what the file holds, warnings included.
#[test]
fn info_prints_what_a_model_holds() {
    let d = dir("info");
    let top = r#",
 "extensionsUsed": ["KHR_materials_sheen"],
 "materials": [{"name": "paint"}, {}]"#;
    write(&d, "m.gltf", quad_gltf(r#", "material": 0"#, top));
    let out = whitted(&["info", "m.gltf"], &d);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let expected = "\
m.gltf: glTF 2.0
triangles: 2 in 1 mesh
bounds:    (0.0000, 0.0000, 0.0000) to (1.0000, 1.0000, 0.0000), size (1.0000, 1.0000, 0.0000)
materials: 2 materials: paint, material 1
cameras:   none (rendering frames the model)
lights:    none (rendering adds a key and a fill light)
warning: m.gltf: the glTF extension KHR_materials_sheen (sheen) is not supported and was ignored
";
    assert_eq!(text, expected);
    write(&d, "t.ply", triangle_ply("Created by hand\n"));
    let out = whitted(&["info", "t.ply"], &d);
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        text.starts_with("t.ply: PLY\ntriangles: 1 in 1 mesh\n"),
        "{text}"
    );
    assert!(text.contains("materials: 0 materials\n"), "{text}");
    assert!(
        text.contains("warning: t.ply:3: `Created by hand` is not a PLY header line"),
        "{text}"
    );
}

/// The model flags are refused for scene files, and accepted for models.
#[test]
fn model_flags_are_for_models() {
    let d = dir("flags");
    write(&d, "t.ply", triangle_ply(""));
    write(&d, "s.toml", "[render]\nwidth = 4\nheight = 3\n");
    let bad = whitted(&["render", "s.toml", "--no-ground", "-o", "s.png"], &d);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--no-ground is for model files"));
    let ok = whitted(
        &[
            "render",
            "t.ply",
            "--no-ground",
            "--studio-lights",
            "never",
            "--reframe",
            "--width",
            "8",
            "--height",
            "6",
            "-o",
            "t.png",
        ],
        &d,
    );
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert!(String::from_utf8_lossy(&ok.stderr).contains("rendered 8x6 at 4 spp"));
}
