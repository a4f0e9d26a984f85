//! Meshes from files: OBJ/MTL, PLY (ASCII, binary LE/BE) and glTF (.gltf, .glb, data URIs).
//! Known small files with hand-computed counts, bounds and materials; the same model in
//! the three formats rendering alike; textures the right way up; instancing sharing one
//! copy; hostile files giving errors or counted repairs, never panics (including random
//! and truncated bytes, property-based). The files are written by the tests themselves.

use base64::Engine;
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use whitted::geometry::{Mesh, Shape};
use whitted::io::mesh::{MeshOptions, gltf, load_mesh, obj, ply, scene_from_asset};
use whitted::io::parse_scene;
use whitted::math::{Aabb, Color, Vec3};
use whitted::prelude::*;

/// A fresh directory for one test's files.
fn dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("whitted-meshes-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(d: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let p = d.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).abs().max_element() < 1e-5
}

// ---- the octahedron: the same model in every format --------------------------------------

/// Vertices ±x, ±y, ±z; faces counter-clockwise seen from outside.
fn octahedron() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let v = vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
    let mut f = Vec::new();
    for sx in [0u32, 1] {
        for sy in [2u32, 3] {
            for sz in [4u32, 5] {
                // (+x, +y, +z) winds outwards; each mirrored axis flips the winding.
                if (sx + sy + sz) % 2 == 0 {
                    f.push([sx, sy, sz]);
                } else {
                    f.push([sx, sz, sy]);
                }
            }
        }
    }
    (v, f)
}

fn octahedron_obj() -> String {
    let (v, f) = octahedron();
    let mut s = String::from("# octahedron\no octa\n");
    for p in &v {
        s += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    for t in &f {
        s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

fn octahedron_ply_ascii() -> String {
    let (v, f) = octahedron();
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        v.len(),
        f.len()
    );
    for p in &v {
        s += &format!("{} {} {}\n", p.x, p.y, p.z);
    }
    for t in &f {
        s += &format!("3 {} {} {}\n", t[0], t[1], t[2]);
    }
    s
}

/// A minimal glTF: one mesh (positions, optional uvs, u16 indices) under `nodes_json`.
struct GltfBuild {
    json: String,
    bin: Vec<u8>,
}

fn gltf_build(
    positions: &[Vec3],
    uvs: Option<&[[f32; 2]]>,
    indices: &[u32],
    extra_json: &str,
    buffer_uri: Option<&str>,
) -> GltfBuild {
    let mut bin = Vec::new();
    for p in positions {
        for c in p.to_array() {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    let pos_len = bin.len();
    let uv_off = bin.len();
    if let Some(uv) = uvs {
        for t in uv {
            for c in t {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    let uv_len = bin.len() - uv_off;
    let idx_off = bin.len();
    for &i in indices {
        bin.extend_from_slice(&(i as u16).to_le_bytes());
    }
    let idx_len = bin.len() - idx_off;
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let b = Aabb::from_points(positions.iter().copied());
    let uri = match buffer_uri {
        Some(u) => format!(r#""uri": "{u}","#),
        None => String::new(),
    };
    let (uv_attr, uv_view, uv_acc) = if uvs.is_some() {
        (
            r#", "TEXCOORD_0": 2"#.to_string(),
            format!(r#", {{"buffer": 0, "byteOffset": {uv_off}, "byteLength": {uv_len}}}"#),
            format!(
                r#", {{"bufferView": 2, "componentType": 5126, "count": {}, "type": "VEC2"}}"#,
                positions.len()
            ),
        )
    } else {
        Default::default()
    };
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "buffers": [{{{uri} "byteLength": {blen}}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": {pos_len}}},
    {{"buffer": 0, "byteOffset": {idx_off}, "byteLength": {idx_len}}}{uv_view}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": {n}, "type": "VEC3",
      "min": [{minx}, {miny}, {minz}], "max": [{maxx}, {maxy}, {maxz}]}},
    {{"bufferView": 1, "componentType": 5123, "count": {ni}, "type": "SCALAR"}}{uv_acc}
  ],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0{uv_attr}}}, "indices": 1 MATERIAL}}]}}]
  {extra_json}
}}"#,
        blen = bin.len(),
        n = positions.len(),
        ni = indices.len(),
        minx = b.min.x,
        miny = b.min.y,
        minz = b.min.z,
        maxx = b.max.x,
        maxy = b.max.y,
        maxz = b.max.z,
    );
    GltfBuild { json, bin }
}

fn data_uri(bytes: &[u8]) -> String {
    format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}

/// The GLB container around a JSON text and a BIN chunk.
fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

fn octahedron_gltf(buffer_uri: Option<&str>) -> GltfBuild {
    let (v, f) = octahedron();
    let idx: Vec<u32> = f.iter().flatten().copied().collect();
    let mut g = gltf_build(
        &v,
        None,
        &idx,
        r#", "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0"#,
        buffer_uri,
    );
    g.json = g.json.replace(" MATERIAL", "");
    g
}

fn render_mesh(mesh: Mesh, material: Material) -> Image {
    let mut desc = SceneDesc::default();
    desc.render.width = 40;
    desc.render.height = 30;
    desc.camera = CameraDesc {
        position: Vec3::new(1.2, 1.5, 4.0),
        look_at: Vec3::ZERO,
        up: Vec3::Y,
        fov_degrees: 40.0,
    };
    desc.lights
        .push(Light::point(Vec3::new(-3.0, 4.0, 5.0), Color::ONE));
    let m = desc.add_material(material);
    desc.add_mesh(Arc::new(mesh), Some(m));
    let scene = Scene::build(desc).unwrap();
    render(&scene, &RenderOptions::default()).image
}

#[test]
fn octahedron_loads_the_same_from_obj_ply_gltf_and_glb() {
    let d = dir("octa");
    let obj = write(&d, "octa.obj", octahedron_obj());
    let ply = write(&d, "octa.ply", octahedron_ply_ascii());
    let g = octahedron_gltf(None);
    let glb_path = write(&d, "octa.glb", glb(&g.json, &g.bin));
    let ext = octahedron_gltf(Some("octa.bin"));
    write(&d, "octa.bin", &ext.bin);
    let gltf_path = write(&d, "octa.gltf", &ext.json);
    let uri = octahedron_gltf(Some(&data_uri(&g.bin)));
    let uri_path = write(&d, "octa-embedded.gltf", &uri.json);

    let unit = Aabb::new(Vec3::splat(-1.0), Vec3::splat(1.0));
    let meshes: Vec<Mesh> = [&obj, &ply, &glb_path, &gltf_path, &uri_path]
        .iter()
        .map(|p| {
            let l = load_mesh(p, MeshOptions::default()).unwrap();
            assert!(l.warnings.is_empty(), "{p:?}: {:?}", l.warnings);
            l.mesh
        })
        .collect();
    for (m, name) in meshes.iter().zip(["obj", "ply", "glb", "gltf", "data uri"]) {
        assert_eq!(m.triangle_count(), 8, "{name}");
        assert_eq!(m.vertex_count(), 6, "{name}");
        assert_eq!(m.bounds(), unit, "{name}");
        assert!(
            m.normals.is_empty(),
            "{name}: flat by default without normals"
        );
    }
    // Primitive i is the i-th triangle of the file in every format.
    let (_, f) = octahedron();
    assert_eq!(meshes[1].triangles, f);
    assert_eq!(meshes[2].triangles, f);

    let mat = Material::colored(Color::new(0.8, 0.6, 0.3));
    let images: Vec<Image> = meshes
        .into_iter()
        .map(|m| render_mesh(m, mat.clone()))
        .collect();
    let lit = images[0]
        .pixels
        .iter()
        .filter(|c| c.max_element() > 0.0)
        .count();
    // Its silhouette, a diamond of area about 2 in a view about 3.2 × 4.3 across, covers
    // roughly 15 % of the 1200 pixels.
    assert!(
        (100..400).contains(&lit),
        "the octahedron should cover part of the frame ({lit} pixels)"
    );
    for (k, img) in images.iter().enumerate().skip(1) {
        let worst = img
            .pixels
            .iter()
            .zip(&images[0].pixels)
            .map(|(a, b)| (*a - *b).abs().max_element())
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-4, "format {k} differs from OBJ by {worst}");
    }
}

// ---- OBJ + MTL ------------------------------------------------------------------------------

const MTL: &str = "\
# three materials
newmtl red
Ka 0.2 0.2 0.2
Kd 0.8 0.1 0.1
Ks 0.5 0.5 0.5
Ns 50
illum 2

newmtl mirror
Kd 0.1 0.1 0.1
Ks 0.9 0.6 0.9
Ns 300
illum 3

newmtl glass
Kd 0 0 0
Ks 0.1 0.1 0.1
Tf 0.9 0.8 0.7
Ni 1.5
illum 7

newmtl veil
Kd 1 1 1
d 0.25
illum 1
";

#[test]
fn obj_with_mtl_polygons_groups_and_relative_indices() {
    let d = dir("obj");
    write(&d, "m.mtl", MTL);
    // A pentagon (fan: 3 triangles) in group a with `red`; a quad written with negative
    // indices and v/vt/vn corners in group b with `glass`; a triangle with `veil`.
    let text = "\
mtllib m.mtl
g a
usemtl red
v 0 0 0
v 2 0 0
v 3 1 0
v 1 2 0
v -1 1 0
f 1 2 3 4 5
g b
usemtl glass
v 0 0 -1
v 1 0 -1
v 1 1 -1
v 0 1 -1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
f -4/-4/1 -3/-3/1 -2/-2/1 -1/-1/1
usemtl veil
f 1 2 4
";
    let p = write(&d, "m.obj", text);
    let l = obj::load(&p, MeshOptions::default()).unwrap();
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    let m = &l.mesh;
    assert_eq!(m.triangle_count(), 3 + 2 + 1);
    assert_eq!(
        m.bounds(),
        Aabb::new(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(3.0, 2.0, 0.0))
    );
    // Fan order (0, k, k+1) of the pentagon.
    assert_eq!(&m.triangles[..3], &[[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
    // The materials the faces name, in MTL order: red, mirror, glass, veil.
    assert_eq!(m.materials.len(), 4);
    assert_eq!(m.face_materials, vec![0, 0, 0, 2, 2, 3]);
    let red = &m.materials[0];
    assert_eq!(red.pattern.colors[0], Color::new(0.8, 0.1, 0.1));
    assert!((red.ambient - 0.2).abs() < 1e-6);
    assert_eq!((red.diffuse, red.specular, red.shininess), (1.0, 0.5, 50.0));
    assert_eq!((red.reflection, red.transmission), (0.0, 0.0));
    let mirror = &m.materials[1];
    assert!(
        (mirror.reflection - 0.8).abs() < 1e-6,
        "illum 3: k_s = mean Ks"
    );
    assert_eq!(mirror.transmission, 0.0);
    let glass = &m.materials[2];
    assert!(
        (glass.transmission - 0.8).abs() < 1e-6,
        "illum 7: k_t = mean Tf"
    );
    assert!((glass.reflection - 0.1).abs() < 1e-6);
    assert_eq!(glass.ior, 1.5);
    let veil = &m.materials[3];
    assert_eq!(
        (veil.transmission, veil.ior, veil.specular),
        (0.75, 1.0, 0.0)
    );
    // The quad's corners carry uv and normals; the pentagon's corners have none (zero).
    assert_eq!(m.uvs.len(), m.vertex_count());
    let quad_first = m.triangles[3][0] as usize;
    assert_eq!(m.positions[quad_first], Vec3::new(0.0, 0.0, -1.0));
    assert_eq!(m.normals[quad_first], Vec3::Z);
    assert_eq!(m.normals[0], Vec3::ZERO);
}

#[test]
fn mtl_illum_0_to_10_map_as_documented() {
    // One material per illum model, all with the same values: Ka 0.3, Kd (0.6, 0.4, 0.2),
    // Ks 0.5, Ns 40, Ni 1.4, Tf 0.7 and, for the see-through check, d 0.8.
    let mut text = String::new();
    for illum in 0..=10 {
        text += &format!(
            "newmtl m{illum}\nKa 0.3 0.3 0.3\nKd 0.6 0.4 0.2\nKs 0.5 0.5 0.5\nNs 40\nNi 1.4\nTf 0.7 0.7 0.7\nd 0.8\nillum {illum}\n"
        );
    }
    let mut textures = whitted::io::mesh::TextureCache::default();
    let mut warnings = Vec::new();
    let mats = obj::parse_mtl(
        Path::new("t.mtl"),
        text.as_bytes(),
        &mut textures,
        &mut warnings,
    );
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(mats.len(), 11);
    // (ambient, diffuse, specular, reflection, transmission, ior) per illum.
    let expect: [(f32, f32, f32, f32, f32, f32); 11] = [
        (1.0, 0.0, 0.0, 0.0, 0.2, 1.0), // 0: flat colour; d still makes it see-through
        (0.3, 1.0, 0.0, 0.0, 0.2, 1.0), // 1: diffuse only
        (0.3, 1.0, 0.5, 0.0, 0.2, 1.0), // 2: Phong
        (0.3, 1.0, 0.5, 0.5, 0.2, 1.0), // 3: + mirror (k_s = Ks)
        (0.3, 1.0, 0.5, 0.5, 0.7, 1.4), // 4: + glass: k_t = Tf, refracting by Ni
        (0.3, 1.0, 0.5, 0.5, 0.2, 1.0), // 5: as 3
        (0.3, 1.0, 0.5, 0.5, 0.7, 1.4), // 6: as 4
        (0.3, 1.0, 0.5, 0.5, 0.7, 1.4), // 7: as 4
        (0.3, 1.0, 0.5, 0.5, 0.2, 1.0), // 8: as 3
        (0.3, 1.0, 0.5, 0.5, 0.7, 1.4), // 9: as 4
        (0.3, 1.0, 0.5, 0.0, 0.2, 1.0), // 10: read as 2
    ];
    for (illum, ((name, m), e)) in mats.iter().zip(expect).enumerate() {
        assert_eq!(name, &format!("m{illum}"));
        let got = (
            m.ambient,
            m.diffuse,
            m.specular,
            m.reflection,
            m.transmission,
            m.ior,
        );
        let close = |a: f32, b: f32| (a - b).abs() < 1e-6;
        assert!(
            close(got.0, e.0)
                && close(got.1, e.1)
                && close(got.2, e.2)
                && close(got.3, e.3)
                && close(got.4, e.4)
                && close(got.5, e.5),
            "illum {illum}: got {got:?}, expected {e:?}"
        );
        assert_eq!(
            m.pattern.colors[0],
            Color::new(0.6, 0.4, 0.2),
            "illum {illum}"
        );
        assert_eq!(m.shininess, 40.0);
    }
    // Tr is the complement of d; without Tf, glass takes 1 - d.
    let mats = obj::parse_mtl(
        Path::new("t.mtl"),
        b"newmtl a\nTr 0.25\nillum 2\nnewmtl b\nd 0.4\nillum 7\nNi 1.3\n",
        &mut textures,
        &mut warnings,
    );
    assert!((mats[0].1.transmission - 0.25).abs() < 1e-6);
    assert!((mats[1].1.transmission - 0.6).abs() < 1e-6);
    assert_eq!(mats[1].1.ior, 1.3);
}

#[test]
fn obj_smooth_computes_normals_and_flat_drops_them() {
    let d = dir("smooth");
    let p = write(&d, "o.obj", octahedron_obj());
    let smooth = load_mesh(&p, MeshOptions { smooth: Some(true) })
        .unwrap()
        .mesh;
    // The vertex +x touches four faces with normals (1, ±1, ±1)/√3: their sum is +x; and
    // so for every vertex (OBJ lays vertices out in the order faces first use them).
    assert_eq!(smooth.normals.len(), 6);
    for (p, n) in smooth.positions.iter().zip(&smooth.normals) {
        assert!(close(*n, *p), "normal {n:?} at {p:?}");
    }
    let mut with_n = octahedron_obj();
    with_n += "vn 0 1 0\nf 1//1 3//1 5//1\n";
    let p2 = write(&d, "n.obj", with_n);
    let flat = load_mesh(
        &p2,
        MeshOptions {
            smooth: Some(false),
        },
    )
    .unwrap()
    .mesh;
    assert!(flat.normals.is_empty());
    let auto = load_mesh(&p2, MeshOptions::default()).unwrap().mesh;
    assert_eq!(auto.normals.len(), auto.vertex_count());
}

#[test]
fn obj_hostile_files_give_located_errors_or_counted_repairs() {
    let d = dir("obj-hostile");
    let err = |name: &str, text: &str| -> String {
        let p = write(&d, name, text);
        load_mesh(&p, MeshOptions::default())
            .unwrap_err()
            .to_string()
    };
    let e = err("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    assert!(
        e.contains("range.obj:4:") && e.contains("out of range"),
        "{e}"
    );
    let e = err("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
    assert!(e.contains("zero.obj:4:"), "{e}");
    let e = err("rel.obj", "v 0 0 0\nf -1 -2 -99999999999999\n");
    assert!(
        e.contains("rel.obj:2:") && e.contains("out of range"),
        "{e}"
    );
    let e = err("num.obj", "v 0 zero 0\n");
    assert!(e.contains("num.obj:1:") && e.contains("zero"), "{e}");
    let e = err("empty.obj", "# nothing\n");
    assert!(e.contains("empty.obj") && e.contains("no triangles"), "{e}");
    let e = err("none.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n");
    assert!(e.contains("every face was skipped"), "{e}");
    let e = load_mesh(&d.join("missing.obj"), MeshOptions::default()).unwrap_err();
    assert!(e.to_string().contains("missing.obj") && e.to_string().contains("cannot read"));

    // Repairs: a NaN vertex, a zero-area face and a two-vertex face are skipped and counted;
    // a missing .mtl and a missing texture are warnings.
    write(
        &d,
        "tex.mtl",
        "newmtl t\nKd 1 1 1\nmap_Kd -s 1 1 1 nowhere.png\n",
    );
    let text = "mtllib gone.mtl tex.mtl\nusemtl t\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 0\nv 2 0 0\n\
                f 1 2 3\nf 1 2 4\nf 1 2 5\nf 1 2\n";
    let p = write(&d, "repair.obj", text);
    let l = load_mesh(&p, MeshOptions::default()).unwrap();
    assert_eq!(l.mesh.triangle_count(), 1);
    let all = l.warnings.join("\n");
    assert!(all.contains("gone.mtl"), "{all}");
    assert!(all.contains("nowhere.png"), "{all}");
    assert!(
        all.contains("skipped 1 face(s) with fewer than 3 vertices"),
        "{all}"
    );
    assert!(all.contains("skipped 1 face(s) with a NaN"), "{all}");
    assert!(all.contains("skipped 1 degenerate"), "{all}");
    // The texture is missing: the material keeps its plain colour.
    assert_eq!(l.mesh.materials[0].pattern.texture, None);
}

// ---- PLY ----------------------------------------------------------------------------------

/// A quad and a triangle with normals, uv and colours, written in any of the PLY formats;
/// the vertex properties use three different types on purpose.
fn rich_ply(format: &str) -> Vec<u8> {
    let header = format!(
        "ply\nformat {format} 1.0\ncomment made by the tests\nelement vertex 5\n\
         property double x\nproperty float y\nproperty float z\n\
         property float nx\nproperty float ny\nproperty float nz\n\
         property float u\nproperty float v\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\n\
         element face 3\nproperty list uchar int vertex_indices\n\
         element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n"
    );
    let verts: [([f64; 8], [u8; 3]); 5] = [
        ([0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0], [255, 0, 0]),
        ([2.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0], [0, 255, 0]),
        ([2.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0], [0, 0, 255]),
        ([0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0], [128, 128, 128]),
        ([1.0, 3.0, -2.0, 0.0, 0.0, 1.0, 0.5, 0.5], [255, 255, 255]),
    ];
    let faces: [&[i32]; 3] = [&[0, 1, 2, 3], &[3, 2, 4], &[0, 1]];
    let mut out = header.into_bytes();
    if format == "ascii" {
        for (v, c) in verts {
            let line: Vec<String> = v.iter().map(|x| x.to_string()).collect();
            out.extend(format!("{} {} {} {}\n", line.join(" "), c[0], c[1], c[2]).bytes());
        }
        for f in faces {
            let idx: Vec<String> = f.iter().map(|i| i.to_string()).collect();
            out.extend(format!("{} {}\n", f.len(), idx.join(" ")).bytes());
        }
        out.extend(b"0 1\n");
    } else {
        let be = format == "binary_big_endian";
        macro_rules! put {
            ($x:expr) => {
                if be {
                    out.extend_from_slice(&$x.to_be_bytes())
                } else {
                    out.extend_from_slice(&$x.to_le_bytes())
                }
            };
        }
        for (v, c) in verts {
            put!(v[0]);
            for &x in &v[1..] {
                put!(x as f32);
            }
            out.extend_from_slice(&c);
        }
        for f in faces {
            out.push(f.len() as u8);
            for &i in f {
                put!(i);
            }
        }
        put!(0i32);
        put!(1i32);
    }
    out
}

#[test]
fn ply_ascii_and_binary_both_endiannesses_read_the_same() {
    let d = dir("ply");
    let mut meshes = Vec::new();
    for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
        let p = write(&d, &format!("{format}.ply"), rich_ply(format));
        let l = ply::load(&p, MeshOptions::default()).unwrap();
        // The two-vertex face is skipped and counted.
        assert_eq!(l.warnings.len(), 1, "{format}: {:?}", l.warnings);
        assert!(l.warnings[0].contains("skipped 1 face(s) with fewer than 3"));
        let m = l.mesh;
        assert_eq!(m.triangle_count(), 3, "{format}");
        // Fan triangulation in file order: the quad first.
        assert_eq!(
            m.triangles,
            vec![[0, 1, 2], [0, 2, 3], [3, 2, 4]],
            "{format}"
        );
        assert_eq!(
            m.bounds(),
            Aabb::new(Vec3::new(0.0, 0.0, -2.0), Vec3::new(2.0, 3.0, 0.0))
        );
        assert_eq!(m.normals[4], Vec3::Z);
        assert_eq!(m.uvs[2], glam::Vec2::ONE);
        assert_eq!(m.colors[0], Color::X);
        // uchar 128 is sRGB: linear 0.2158.
        assert!((m.colors[3].x - 0.2158).abs() < 1e-4, "{:?}", m.colors[3]);
        meshes.push(m);
    }
    assert_eq!(meshes[0], meshes[1]);
    assert_eq!(meshes[1], meshes[2]);
}

/// The octahedron as a binary PLY of triangles only (the parallel fast path), with
/// `uchar` counts and `int` indices, in either byte order.
fn octahedron_ply_binary(big: bool) -> Vec<u8> {
    let (v, f) = octahedron();
    let order = if big { "big" } else { "little" };
    let mut out = format!(
        "ply\nformat binary_{order}_endian 1.0\nelement vertex 6\nproperty float x\nproperty float y\nproperty float z\nelement face 8\nproperty list uchar int vertex_indices\nend_header\n"
    )
    .into_bytes();
    for p in &v {
        for c in p.to_array() {
            out.extend_from_slice(&if big {
                c.to_be_bytes()
            } else {
                c.to_le_bytes()
            });
        }
    }
    for t in &f {
        out.push(3);
        for &i in t {
            let i = i as i32;
            out.extend_from_slice(&if big {
                i.to_be_bytes()
            } else {
                i.to_le_bytes()
            });
        }
    }
    out
}

#[test]
fn ply_binary_triangles_take_the_fast_path_and_still_check_every_index() {
    let d = dir("ply-fast");
    let ascii = ply::load(
        &write(&d, "a.ply", octahedron_ply_ascii()),
        MeshOptions::default(),
    )
    .unwrap()
    .mesh;
    let (_, f) = octahedron();
    for big in [false, true] {
        let bytes = octahedron_ply_binary(big);
        let l = ply::load(&write(&d, "b.ply", &bytes), MeshOptions::default()).unwrap();
        assert!(l.warnings.is_empty(), "{:?}", l.warnings);
        assert_eq!(l.mesh, ascii, "big-endian: {big}");
        assert_eq!(l.mesh.triangles, f);
        // A negative index (-2 as int) in the fourth face: the general reader takes over
        // and names the byte and the face.
        let mut neg = bytes.clone();
        let at = neg.len() - 5 * 13 + 1 + 4;
        let v: i32 = -2;
        neg[at..at + 4].copy_from_slice(&if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        });
        let e = ply::load(&write(&d, "neg.ply", &neg), MeshOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("neg.ply: at byte") && e.contains("face 3 has vertex index -2"),
            "{e}"
        );
        // An index past the vertices is refused after parsing, naming the triangle.
        let mut far = bytes.clone();
        let v: i32 = 6;
        far[at..at + 4].copy_from_slice(&if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        });
        let e = ply::load(&write(&d, "far.ply", &far), MeshOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("triangle 3 uses vertex 6") && e.contains("only 6"),
            "{e}"
        );
        // A quad among triangles: the general reader, fan-triangulated.
        let mut quad = bytes.clone();
        let hdr = quad.len() - 8 * 13;
        quad.truncate(hdr);
        let digit = quad
            .windows(14)
            .position(|w| w == b"element face 8")
            .unwrap()
            + 13;
        quad[digit] = b'1';
        quad.push(4);
        for i in [0i32, 2, 1, 3] {
            quad.extend_from_slice(&if big {
                i.to_be_bytes()
            } else {
                i.to_le_bytes()
            });
        }
        let m = ply::load(&write(&d, "quad.ply", &quad), MeshOptions::default())
            .unwrap()
            .mesh;
        assert_eq!(m.triangles, vec![[0, 2, 1], [0, 1, 3]]);
    }
}

#[test]
fn ply_hostile_files_are_refused_with_the_reason() {
    let d = dir("ply-hostile");
    let err = |name: &str, bytes: Vec<u8>| -> String {
        let p = write(&d, name, bytes);
        ply::load(&p, MeshOptions::default())
            .unwrap_err()
            .to_string()
    };
    // Truncated binary data.
    let mut cut = rich_ply("binary_little_endian");
    cut.truncate(cut.len() - 20);
    let e = err("cut.ply", cut);
    assert!(e.contains("cut.ply") && e.contains("truncated"), "{e}");
    // A header claiming four billion vertices in a tiny file: refused before allocating.
    let huge = b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0".to_vec();
    let e = err("huge.ply", huge);
    assert!(e.contains("4000000000") && e.contains("at most 0"), "{e}");
    let huge_ascii = b"ply\nformat ascii 1.0\nelement face 99999999999\nproperty list uchar int vertex_indices\nend_header\n3 0 1 2\n".to_vec();
    let e = err("huge-ascii.ply", huge_ascii);
    assert!(e.contains("99999999999"), "{e}");
    // Indices out of range and negative.
    let range = octahedron_ply_ascii().replace("3 0 2 4\n", "3 0 2 6\n");
    let e = err("range.ply", range.into_bytes());
    assert!(
        e.contains("range.ply") && e.contains("vertex 6") && e.contains("only 6"),
        "{e}"
    );
    let neg = octahedron_ply_ascii().replace("3 0 2 4\n", "3 0 -2 4\n");
    let e = err("neg.ply", neg.into_bytes());
    assert!(e.contains("neg.ply:") && e.contains("-2"), "{e}");
    // No end_header, not PLY at all, a bad type.
    let e = err(
        "open.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\n".to_vec(),
    );
    assert!(e.contains("end_header"), "{e}");
    let e = err("not.ply", b"solid cube\n".to_vec());
    assert!(e.contains("not a PLY file"), "{e}");
    let e = err(
        "type.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n".to_vec(),
    );
    assert!(e.contains("type.ply:4:") && e.contains("quad"), "{e}");
    // NaN coordinates: the faces that use them are skipped and counted.
    let nan = octahedron_ply_ascii().replacen("1 0 0\n", "nan 0 0\n", 1);
    let p = write(&d, "nan.ply", nan);
    let l = ply::load(&p, MeshOptions::default()).unwrap();
    assert_eq!(l.mesh.triangle_count(), 4);
    assert!(
        l.warnings[0].contains("skipped 4 face(s) with a NaN"),
        "{:?}",
        l.warnings
    );
}

// ---- glTF ---------------------------------------------------------------------------------

/// A unit quad in z = 0 (x, y in [0, 1]) under a parent node translated by (10, 0, 0) and a
/// child scaled by 2, with a transmissive material, a point light and a camera.
fn quad_scene_json(bin_uri: &str) -> (String, Vec<u8>) {
    let positions = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
    let uvs = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let extra = r#",
  "extensionsUsed": ["KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume", "KHR_lights_punctual"],
  "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "color": [1, 0.5, 0.25], "intensity": 4}]}},
  "materials": [{
    "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.5},
    "extensions": {
      "KHR_materials_transmission": {"transmissionFactor": 0.75},
      "KHR_materials_ior": {"ior": 1.33},
      "KHR_materials_volume": {"thicknessFactor": 0.1}
    }
  }],
  "cameras": [{"type": "perspective", "perspective": {"yfov": 0.5, "aspectRatio": 2.0, "znear": 0.1}}],
  "nodes": [
    {"translation": [10, 0, 0], "children": [1, 2, 3]},
    {"mesh": 0, "scale": [2, 2, 2]},
    {"camera": 0, "translation": [0, 0, 5]},
    {"extensions": {"KHR_lights_punctual": {"light": 0}}, "translation": [0, 3, 0]}
  ],
  "scenes": [{"nodes": [0]}]"#;
    let g = gltf_build(
        &positions,
        Some(&uvs),
        &[0, 1, 2, 0, 2, 3],
        extra,
        Some(bin_uri),
    );
    (g.json.replace(" MATERIAL", r#", "material": 0"#), g.bin)
}

#[test]
fn gltf_hierarchy_materials_lights_and_camera() {
    let d = dir("gltf");
    let (json, bin) = quad_scene_json("quad.bin");
    write(&d, "quad.bin", &bin);
    let p = write(&d, "quad.gltf", &json);
    let a = gltf::load(&p, MeshOptions::default()).unwrap();
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    assert_eq!(a.parts.len(), 1);
    let part = &a.parts[0];
    assert_eq!(part.mesh.triangle_count(), 2);
    // Parent translation then child scale: x in [10, 12], y in [0, 2].
    let world = part
        .mesh
        .bounds()
        .transformed(&part.transform.unwrap().world_from_object);
    assert!(
        close(world.min, Vec3::new(10.0, 0.0, 0.0)) && close(world.max, Vec3::new(12.0, 2.0, 0.0))
    );
    // uv flipped to v up: glTF (0, 1) at the origin corner is (0, 0) here.
    assert_eq!(part.mesh.uvs[0], glam::Vec2::ZERO);
    let m = &part.mesh.materials[0];
    assert_eq!(m.pattern.colors[0], Color::new(0.5, 0.25, 1.0));
    assert_eq!((m.transmission, m.ior), (0.75, 1.33));
    assert!((m.diffuse - 0.25).abs() < 1e-6, "(1 - metallic)(1 - k_t)");
    assert!((m.specular - 0.04).abs() < 1e-6);
    assert!((m.reflection - 0.0).abs() < 1e-6);
    // roughness 0.5: alpha = 0.25, shininess = 2/alpha^2 - 2 = 30.
    assert!((m.shininess - 30.0).abs() < 1e-3, "{}", m.shininess);
    assert_eq!(a.lights.len(), 1);
    assert!(close(a.lights[0].position, Vec3::new(10.0, 3.0, 0.0)));
    assert!(close(a.lights[0].color, Color::new(4.0, 2.0, 1.0)));
    let (cam, aspect) = a.camera.clone().unwrap();
    assert!(close(cam.position, Vec3::new(10.0, 0.0, 5.0)));
    assert!(close(cam.look_at, Vec3::new(10.0, 0.0, 4.0)));
    assert!((cam.fov_degrees - 0.5f32.to_degrees()).abs() < 1e-4);
    assert_eq!(aspect, Some(2.0));

    // The asset as a whole scene: its camera (aspect 2), its light, one mesh object.
    let desc = scene_from_asset(&p).unwrap();
    assert_eq!((desc.render.width, desc.render.height), (640, 320));
    assert_eq!(desc.meshes.len(), 1);
    assert_eq!(desc.lights.len(), 1);
    let scene = Scene::build(desc).unwrap();
    assert_eq!(scene.primitives.len(), 2);
    // Both triangles belong to one object: one medium for the index stack.
    assert_eq!(scene.primitives[0].object, scene.primitives[1].object);
    assert!(close(scene.bounds().max, Vec3::new(12.0, 2.0, 0.0)));

    // Without the volume extension the surface is thin-walled: no bending.
    let thin = json.replace(
        r#"  "KHR_materials_volume": {"thicknessFactor": 0.1}"#,
        r#"  "KHR_materials_volume": {"thicknessFactor": 0.0}"#,
    );
    let p2 = write(&d, "thin.gltf", thin);
    let a2 = gltf::load(&p2, MeshOptions::default()).unwrap();
    assert_eq!(a2.parts[0].mesh.materials[0].ior, 1.0);
}

#[test]
fn gltf_hostile_files_are_refused_with_the_reason() {
    let d = dir("gltf-hostile");
    let (json, bin) = quad_scene_json("q.bin");
    write(&d, "q.bin", &bin);
    let err = |name: &str, text: String| -> String {
        let p = write(&d, name, text);
        gltf::load(&p, MeshOptions::default())
            .unwrap_err()
            .to_string()
    };
    // An accessor claiming more elements than its view holds.
    let e = err(
        "count.gltf",
        json.replacen(r#""count": 4"#, r#""count": 4000000000"#, 1),
    );
    assert!(e.contains("count.gltf") && e.contains("do not fit"), "{e}");
    // An index beyond the vertices: the u16 index 3 becomes 7 in the buffer.
    let mut bad_bin = bin.clone();
    let idx_off = 4 * 12 + 4 * 8;
    bad_bin[idx_off + 2] = 7;
    write(&d, "bad.bin", &bad_bin);
    let e = err("index.gltf", json.replace("q.bin", "bad.bin"));
    assert!(
        e.contains("index.gltf") && e.contains("only 4 vertices"),
        "{e}"
    );
    // A missing .bin, a node cycle, broken JSON.
    let e = err("nobin.gltf", json.replace("q.bin", "absent.bin"));
    assert!(e.contains("nobin.gltf") && e.contains("buffer"), "{e}");
    let e = err(
        "cycle.gltf",
        json.replace(
            r#"{"mesh": 0, "scale": [2, 2, 2]}"#,
            r#"{"mesh": 0, "children": [0]}"#,
        ),
    );
    assert!(e.contains("cycle.gltf"), "{e}");
    let e = err("broken.gltf", json[..json.len() / 2].to_string());
    assert!(
        e.contains("broken.gltf") && e.contains("invalid glTF"),
        "{e}"
    );
    // A .bin shorter than its declared byteLength.
    write(&d, "short.bin", &bin[..bin.len() - 8]);
    let e = err("short.gltf", json.replace("q.bin", "short.bin"));
    assert!(e.contains("short.gltf") && e.contains("buffer"), "{e}");

    // Repairs with warnings: 5 indices (one triangle and two left over), a NaN corner
    // on the second triangle's own vertex... here vertex 1, used by the first triangle
    // only; a texture file that does not exist.
    let five = json.replacen(
        r#""count": 6, "type": "SCALAR""#,
        r#""count": 5, "type": "SCALAR""#,
        1,
    );
    assert_ne!(five, json);
    let p = write(&d, "five.gltf", five);
    let a = gltf::load(&p, MeshOptions::default()).unwrap();
    assert_eq!(a.parts[0].mesh.triangle_count(), 1);
    assert!(
        a.warnings.iter().any(|w| w.contains("five.gltf")
            && w.contains("has 5 indices")
            && w.contains("last 2")),
        "{:?}",
        a.warnings
    );
    let mut nan_bin = bin.clone();
    nan_bin[12..16].copy_from_slice(&f32::NAN.to_le_bytes());
    write(&d, "nan.bin", &nan_bin);
    let p = write(&d, "nan.gltf", json.replace("q.bin", "nan.bin"));
    let a = gltf::load(&p, MeshOptions::default()).unwrap();
    assert_eq!(a.parts[0].mesh.triangle_count(), 1);
    assert!(
        a.warnings
            .iter()
            .any(|w| w.contains("nan.gltf") && w.contains("skipped 1 face(s) with a NaN")),
        "{:?}",
        a.warnings
    );
    let tex = json
        .replace(
            r#""pbrMetallicRoughness": {"#,
            r#""pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "#,
        )
        .replace(
            r#""materials": ["#,
            r#""images": [{"uri": "no%20such.png"}], "textures": [{"source": 0}], "materials": ["#,
        );
    let p = write(&d, "tex.gltf", tex);
    let a = gltf::load(&p, MeshOptions::default()).unwrap();
    assert!(
        a.warnings
            .iter()
            .any(|w| w.contains("no such.png") && w.contains("plain colour")),
        "{:?}",
        a.warnings
    );
    assert_eq!(a.parts[0].mesh.materials[0].pattern.texture, None);
    assert_eq!(
        a.parts[0].mesh.materials[0].pattern.colors[0],
        Color::new(0.5, 0.25, 1.0)
    );

    // A truncated GLB.
    let g = octahedron_gltf(None);
    let mut b = glb(&g.json, &g.bin);
    b.truncate(b.len() - 10);
    let p = write(&d, "cut.glb", &b);
    let e = gltf::load(&p, MeshOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("cut.glb") && e.contains("truncated"), "{e}");
}

// ---- textures -----------------------------------------------------------------------------

/// 1 × 4 PNG: the top two rows red, the bottom two blue.
fn red_over_blue_png() -> Vec<u8> {
    let mut img = image::RgbImage::new(1, 4);
    for y in 0..4 {
        let c = if y < 2 { [255, 0, 0] } else { [0, 0, 255] };
        img.put_pixel(0, y, image::Rgb(c));
    }
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .unwrap();
    bytes
}

fn render_facing(desc_mesh: Mesh) -> Image {
    let mut desc = SceneDesc::default();
    desc.render.width = 8;
    desc.render.height = 8;
    desc.camera = CameraDesc {
        position: Vec3::new(0.0, 0.0, 3.0),
        look_at: Vec3::ZERO,
        up: Vec3::Y,
        fov_degrees: 30.0,
    };
    desc.lights
        .push(Light::point(Vec3::new(0.0, 0.0, 5.0), Color::ONE));
    desc.add_mesh(Arc::new(desc_mesh), None);
    let scene = Scene::build(desc).unwrap();
    render(&scene, &RenderOptions::default()).image
}

#[test]
fn textures_map_the_right_way_up_in_obj_and_gltf() {
    let d = dir("texture");
    write(&d, "rb.png", red_over_blue_png());
    write(&d, "t.mtl", "newmtl t\nKd 1 1 1\nmap_Kd rb.png\n");
    let obj = "mtllib t.mtl\nusemtl t\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n\
               vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n";
    let p = write(&d, "t.obj", obj);
    let l = load_mesh(&p, MeshOptions::default()).unwrap();
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    let img_obj = render_facing(l.mesh);

    // The same quad in glTF: v runs down the image there, so the bottom corners have v = 1.
    let positions = [
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::ONE.with_z(0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    let uvs = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let png = base64::engine::general_purpose::STANDARD.encode(red_over_blue_png());
    let extra = format!(
        r#", "images": [{{"uri": "data:image/png;base64,{png}"}}], "textures": [{{"source": 0}}],
  "materials": [{{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}, "metallicFactor": 0}}}}],
  "nodes": [{{"mesh": 0}}], "scenes": [{{"nodes": [0]}}]"#
    );
    let mut g = gltf_build(&positions, Some(&uvs), &[0, 1, 2, 0, 2, 3], &extra, None);
    g.json = g.json.replace(" MATERIAL", r#", "material": 0"#);
    let p = write(&d, "t.glb", glb(&g.json, &g.bin));
    let l = load_mesh(&p, MeshOptions::default()).unwrap();
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    let img_gltf = render_facing(l.mesh);

    for (img, name) in [(&img_obj, "obj"), (&img_gltf, "gltf")] {
        let top = img.get(4, 0);
        let bottom = img.get(4, 7);
        assert!(
            top.x > 0.5 && top.z < 0.05,
            "{name}: top row should be red, is {top:?}"
        );
        assert!(
            bottom.z > 0.5 && bottom.x < 0.05,
            "{name}: bottom row should be blue, is {bottom:?}"
        );
    }
}

// ---- scene files: mesh and instance objects -------------------------------------------------

#[test]
fn scene_file_meshes_instances_and_overrides() {
    let d = dir("scene");
    write(&d, "octa.obj", octahedron_obj());
    let scene_text = r#"
[render]
width = 16
height = 12

[camera]
position = [0, 0, 10]
look_at = [0, 0, 0]

[materials.gold]
color = [1.0, 0.8, 0.2]

[[lights]]
type = "point"
position = [0, 5, 10]

[[objects]]
type = "mesh"
name = "octa"
file = "octa.obj"
smooth = true
material = "gold"

[[objects]]
type = "instance"
of = "octa"
transform = { translate = [3, 0, 0] }

[[objects]]
type = "instance"
of = "octa"
transform = [{ scale = 2 }, { translate = [-4, 0, 0] }]
material = { color = [0.1, 0.2, 0.3] }
"#;
    let path = d.join("scene.toml");
    let desc = parse_scene(scene_text, &path).unwrap();
    assert_eq!(desc.meshes.len(), 3);
    assert!(desc.meshes.iter().all(|m| m.shared));
    let scene = Scene::build(desc).unwrap();
    // Two-level: one primitive per placement (the octahedron has one material group),
    // all over one bottom-level BVH of the one mesh.
    assert_eq!(scene.primitives.len(), 3);
    let mut blases = Vec::new();
    for p in &scene.primitives {
        let Shape::MeshInstance(i) = &p.shape else {
            panic!("expected mesh instances, got {}", p.shape.kind())
        };
        blases.push(Arc::as_ptr(&i.blas));
        assert_eq!(i.blas.triangles.len(), 8);
    }
    assert!(
        blases.iter().all(|&b| b == blases[0]),
        "instances must share one level"
    );
    let Shape::MeshInstance(first) = &scene.primitives[0].shape else {
        unreachable!()
    };
    // 6 positions and 6 normals (12 bytes each) and 8 triangles (12 bytes).
    assert_eq!(first.blas.mesh.memory_bytes(), 6 * 12 + 6 * 12 + 8 * 12);
    // Each placement is its own object (medium).
    let objects: Vec<u32> = scene.primitives.iter().map(|p| p.object).collect();
    assert_eq!(objects, vec![0, 1, 2]);
    // Bounds: the first at the origin, the second moved by 3, the third doubled then -4.
    assert!(close(scene.bounds().min, Vec3::new(-6.0, -2.0, -2.0)));
    assert!(close(scene.bounds().max, Vec3::new(4.0, 2.0, 2.0)));
    // Materials: gold for the mesh and the first instance (inherited), the inline one last.
    let gold = Color::new(1.0, 0.8, 0.2);
    let color_of = |k: usize| {
        scene.materials[scene.primitives[k].material as usize]
            .pattern
            .colors[0]
    };
    assert_eq!(color_of(0), gold);
    assert_eq!(color_of(1), gold);
    assert_eq!(color_of(2), Color::new(0.1, 0.2, 0.3));
    let out = render(&scene, &RenderOptions::default());
    assert!(out.image.pixels.iter().any(|c| c.max_element() > 0.3));

    // Errors point at the scene file.
    let bad = scene_text.replace("file = \"octa.obj\"", "file = \"missing.obj\"");
    let e = parse_scene(&bad, &path).unwrap_err().to_string();
    assert!(
        e.contains("scene.toml:") && e.contains("missing.obj"),
        "{e}"
    );
    let bad = scene_text.replacen("of = \"octa\"", "of = \"octo\"", 1);
    let e = parse_scene(&bad, &path).unwrap_err().to_string();
    assert!(
        e.contains("no mesh object named `octo`") && e.contains("did you mean `octa`"),
        "{e}"
    );
}

/// A bumpy `n × n` grid of quads in [0, 1]² with two materials: the left half red, the
/// right half blue.
fn two_material_grid(n: u32) -> Mesh {
    let (positions, triangles) = grid(n);
    let face_materials = triangles
        .iter()
        .map(|t| u32::from(positions[t[0] as usize].x >= 0.5))
        .collect();
    Mesh {
        positions: positions
            .into_iter()
            .map(|p| Vec3::new(p.x, p.y, p.z * 3.0))
            .collect(),
        triangles,
        face_materials,
        materials: vec![
            Material::colored(Color::new(0.9, 0.1, 0.1)),
            Material::colored(Color::new(0.1, 0.1, 0.9)),
        ],
        ..Mesh::default()
    }
}

/// `count` placements of `mesh` on a row, shared (instances) or baked (copies).
fn placements(mesh: &Arc<Mesh>, count: usize, shared: bool) -> Scene {
    let mut desc = SceneDesc::default();
    desc.render.width = 48;
    desc.render.height = 24;
    desc.camera = CameraDesc {
        position: Vec3::new(4.0, 0.5, 6.0),
        look_at: Vec3::new(4.0, 0.5, 0.0),
        up: Vec3::Y,
        fov_degrees: 50.0,
    };
    desc.lights
        .push(Light::point(Vec3::new(2.0, 4.0, 6.0), Color::ONE));
    for k in 0..count {
        desc.meshes.push(whitted::scene::MeshObjectDesc {
            name: Some(format!("copy {k}")),
            mesh: mesh.clone(),
            transform: Some(Transform::translate(Vec3::new(1.25 * k as f32, 0.0, 0.0))),
            material: None,
            shared,
            motion: None,
        });
    }
    Scene::build(desc).unwrap()
}

#[test]
fn instancing_costs_one_copy_and_renders_like_baked_copies() {
    use std::mem::size_of;
    use whitted::scene::Scene;
    let mesh = Arc::new(two_material_grid(40)); // 3,200 triangles
    let one = placements(&mesh, 1, true);
    let many = placements(&mesh, 64, true);
    // Two material groups: two primitives per placement, over two shared bottom levels.
    assert_eq!(one.primitives.len(), 2);
    assert_eq!(many.primitives.len(), 128);
    let mut levels: Vec<*const whitted::geometry::MeshBlas> = Vec::new();
    let mut level_bytes = 0;
    for p in &many.primitives {
        let Shape::MeshInstance(i) = &p.shape else {
            panic!("expected instances")
        };
        assert!(
            Arc::ptr_eq(&i.blas.mesh, &mesh),
            "the mesh itself, not a copy"
        );
        if !levels.contains(&Arc::as_ptr(&i.blas)) {
            levels.push(Arc::as_ptr(&i.blas));
            level_bytes += i.blas.memory_bytes();
        }
    }
    assert_eq!(levels.len(), 2);
    // The groups split the triangles by material, 1,600 each.
    let Shape::MeshInstance(left) = &many.primitives[0].shape else {
        unreachable!()
    };
    assert_eq!(left.blas.triangles.len(), 1600);
    let copy = mesh.memory_bytes() + level_bytes;
    assert!(copy > 100_000, "one copy of mesh and BVH is {copy} bytes");
    // 63 more placements cost their primitives, transforms and top-level nodes only:
    // less than one more copy of the mesh and its BVH would.
    let per_placement = 2 * (size_of::<whitted::geometry::Primitive>() + size_of::<Transform>());
    let extra = many.geometry_bytes() - one.geometry_bytes();
    let top = many.accel().memory_bytes();
    assert!(
        extra <= 63 * per_placement + top + 128 * size_of::<whitted::geometry::Primitive>(),
        "{extra} bytes for 63 placements"
    );
    assert!(extra < copy, "{extra} bytes added, one copy is {copy}");
    // Baked copies cost a copy each.
    let baked = placements(&mesh, 8, false);
    assert_eq!(baked.primitives.len(), 8 * 3200);
    assert!(baked.geometry_bytes() > 8 * mesh.memory_bytes());

    // The same image either way: both top levels agree bit for bit, and instances match
    // baked copies (rays moved into the mesh versus vertices moved out: rounding only).
    let few = placements(&mesh, 6, true);
    let inst = render(&few, &RenderOptions::default()).image;
    let brute = render(
        &Scene::clone(&few).with_accel(AccelKind::None),
        &RenderOptions::default(),
    )
    .image;
    assert_eq!(inst.pixels, brute.pixels);
    let flat = render(&placements(&mesh, 6, false), &RenderOptions::default()).image;
    let red = inst
        .pixels
        .iter()
        .filter(|c| c.x > 0.3 && c.z < 0.2)
        .count();
    let blue = inst
        .pixels
        .iter()
        .filter(|c| c.z > 0.3 && c.x < 0.2)
        .count();
    assert!(red > 25 && blue > 25, "red {red}, blue {blue}");
    let off = inst
        .pixels
        .iter()
        .zip(&flat.pixels)
        .filter(|(a, b)| (**a - **b).abs().max_element() > 1e-3)
        .count();
    assert!(off <= inst.pixels.len() / 200, "{off} pixels differ");
}

#[test]
fn a_transformed_mesh_is_baked_and_a_closed_glass_mesh_is_one_medium() {
    // A glass octahedron scaled by 2 in front of a small red sphere far behind it. A ray
    // near the axis enters one face and leaves by the opposite, parallel one: if all the
    // triangles are one medium it leaves parallel to how it came and hits the sphere. Were
    // each triangle its own object, leaving would not pop the glass off the index stack,
    // the exit would not bend the ray back (1.5 to 1.5), and the ray, turned ~22° by the
    // entry, would miss the sphere.
    let d = dir("glass");
    let p = write(&d, "o.ply", octahedron_ply_ascii());
    let mesh = load_mesh(&p, MeshOptions::default()).unwrap().mesh;
    let mut desc = SceneDesc::default();
    desc.render.width = 8;
    desc.render.height = 8;
    desc.render.background = Color::new(0.0, 1.0, 0.0);
    desc.camera = CameraDesc {
        position: Vec3::new(0.0, 0.0, 10.0),
        look_at: Vec3::ZERO,
        up: Vec3::Y,
        fov_degrees: 5.0,
    };
    let glass = desc.add_material(Material {
        diffuse: 0.0,
        specular: 0.0,
        ambient: 0.0,
        transmission: 1.0,
        ior: 1.5,
        ..Material::default()
    });
    let red = desc.add_material(Material::colored(Color::X));
    desc.add_object(Sphere::new(Vec3::new(0.0, 0.0, -50.0), 1.0), red);
    desc.meshes.push(whitted::scene::MeshObjectDesc {
        name: Some("glass".into()),
        mesh: Arc::new(mesh),
        transform: Some(Transform::new(glam::Affine3A::from_scale(Vec3::splat(2.0))).unwrap()),
        material: Some(glass),
        shared: false,
        motion: None,
    });
    let scene = Scene::build(desc).unwrap();
    // The sphere is primitive 0 (shapes come before meshes).
    let Shape::MeshTriangle(t) = &scene.primitives[1].shape else {
        unreachable!()
    };
    assert!(
        t.placement.is_none(),
        "a plain mesh object is baked, not placed per ray"
    );
    let out = render(&scene, &RenderOptions::default());
    // The sphere seen through the glass: its ambient red (0.1), no green background.
    let c = out.image.get(4, 4);
    assert!(
        (c - Color::new(0.1, 0.0, 0.0)).abs().max_element() < 1e-3,
        "{c:?}"
    );
}

// ---- property-based: no panic on any bytes ----------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn ply_never_panics_on_random_or_truncated_bytes(
        bytes in proptest::collection::vec(any::<u8>(), 0..512),
        cut in 0usize..2000,
        flip in 0usize..2000,
        format in 0usize..3,
    ) {
        let p = Path::new("fuzz.ply");
        let _ = ply::parse(p, &bytes);
        let mut valid = rich_ply(["ascii", "binary_little_endian", "binary_big_endian"][format]);
        let n = valid.len();
        if n > 0 {
            valid[flip % n] ^= 0x5a;
        }
        let _ = ply::parse(p, &valid);
        valid.truncate(cut % (n + 1));
        let _ = ply::parse(p, &valid);
        let mut with_header = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
        with_header.extend_from_slice(&bytes);
        let _ = ply::parse(p, &with_header);
    }

    #[test]
    fn obj_never_panics_on_random_or_mangled_text(
        bytes in proptest::collection::vec(any::<u8>(), 0..512),
        words in proptest::collection::vec(
            prop_oneof![
                Just("v".to_string()), Just("vt".to_string()), Just("vn".to_string()),
                Just("f".to_string()), Just("\n".to_string()), Just("usemtl".to_string()),
                Just("/".to_string()), Just("//".to_string()), Just("nan".to_string()),
                (-20i64..20).prop_map(|i| i.to_string()),
                any::<i64>().prop_map(|i| i.to_string()),
                any::<f32>().prop_map(|f| f.to_string()),
            ],
            0..80,
        ),
    ) {
        let p = Path::new("fuzz.obj");
        let mut libs = |_: &str, _: &mut Vec<String>| Vec::new();
        let mut warnings = Vec::new();
        let _ = obj::parse_obj(p, &bytes, &mut libs, &mut warnings);
        let text = words.join(" ");
        let _ = obj::parse_obj(p, text.as_bytes(), &mut libs, &mut warnings);
    }

    #[test]
    fn mtl_never_panics_on_random_bytes(
        bytes in proptest::collection::vec(any::<u8>(), 0..512),
        words in proptest::collection::vec(
            prop_oneof![
                Just("newmtl".to_string()), Just("Kd".to_string()), Just("Tf".to_string()),
                Just("illum".to_string()), Just("map_Kd".to_string()), Just("-s".to_string()),
                Just("d".to_string()), Just("Tr".to_string()), Just("\n".to_string()),
                any::<f32>().prop_map(|f| f.to_string()),
                any::<i64>().prop_map(|i| i.to_string()),
            ],
            0..60,
        ),
    ) {
        let mut textures = whitted::io::mesh::TextureCache::default();
        let mut warnings = Vec::new();
        let p = Path::new("fuzz.mtl");
        let _ = obj::parse_mtl(p, &bytes, &mut textures, &mut warnings);
        let text = words.join(" ");
        for (_, m) in obj::parse_mtl(p, text.as_bytes(), &mut textures, &mut warnings) {
            // Whatever the input, the mapped weights stay in range.
            prop_assert!((0.0..=1.0).contains(&m.transmission), "{m:?}");
            prop_assert!((0.0..=1.0).contains(&m.reflection), "{m:?}");
            prop_assert!(m.ior > 0.0 && m.ior.is_finite(), "{m:?}");
        }
    }

    #[test]
    fn glb_never_panics_on_truncated_or_flipped_bytes(cut in 0usize..4000, flip in 0usize..4000) {
        let g = octahedron_gltf(None);
        let mut b = glb(&g.json, &g.bin);
        let n = b.len();
        b[flip % n] ^= 0x21;
        let _ = gltf::parse(Path::new("fuzz.glb"), &b, MeshOptions::default());
        b.truncate(cut % (n + 1));
        let _ = gltf::parse(Path::new("fuzz.glb"), &b, MeshOptions::default());
    }
}

// ---- load speed (run with --ignored, in release) --------------------------------------------

/// A grid of `n × n` quads (2·n² triangles) on a gently curved sheet.
fn grid(n: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut v = Vec::with_capacity(((n + 1) * (n + 1)) as usize);
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
            v.push(Vec3::new(x, y, (x * 6.0).sin() * (y * 5.0).cos() * 0.1));
        }
    }
    let mut f = Vec::with_capacity((2 * n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            f.push([a, a + 1, a + n + 2]);
            f.push([a, a + n + 2, a + n + 1]);
        }
    }
    (v, f)
}

#[test]
#[ignore = "benchmark (see also `whitted bench load`): cargo test --release --test meshes -- --ignored --nocapture"]
fn load_speed_of_a_million_triangles() {
    let d = dir("bench");
    let (v, f) = grid(708); // 1,002,528 triangles
    let report = |name: &str, path: &Path| {
        let bytes = std::fs::metadata(path).unwrap().len() as f64;
        let t0 = std::time::Instant::now();
        let l = load_mesh(path, MeshOptions::default()).unwrap();
        let s = t0.elapsed().as_secs_f64();
        assert_eq!(l.mesh.triangle_count(), f.len());
        println!(
            "{name}: {} triangles, {:.1} MB in {:.3} s: {:.0} MB/s, {:.2} M triangles/s",
            f.len(),
            bytes / 1e6,
            s,
            bytes / 1e6 / s,
            f.len() as f64 / 1e6 / s
        );
    };
    let ply_path = write(&d, "big.ply", ply::write_binary_le(&v, &f));
    report("binary PLY", &ply_path);
    let obj_path = write(&d, "big.obj", obj::write_obj(&v, &f));
    report("OBJ", &obj_path);
    let glb_path = write(&d, "big.glb", gltf::write_glb(&v, &f));
    report("GLB", &glb_path);
    let _ = std::fs::remove_dir_all(&d);
}

// ---- `whitted render model.obj|ply|glb` ------------------------------------------------------

#[test]
fn render_command_takes_a_model_file_directly() {
    let d = dir("cli");
    let obj = write(&d, "octa.obj", octahedron_obj());
    let ply = write(&d, "octa.ply", octahedron_ply_ascii());
    let g = octahedron_gltf(None);
    let glb_path = write(&d, "octa.glb", glb(&g.json, &g.bin));
    let mut lit = Vec::new();
    // The background of a model rendered alone, in sRGB.
    let bg = whitted::io::model::MODEL_BACKGROUND
        .to_array()
        .map(whitted::sampling::film::encode_srgb);
    for model in [&obj, &ply, &glb_path] {
        let out = d.join("out.png");
        let _ = std::fs::remove_file(&out);
        // Without the ground plane, so that the corners show the background.
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_whitted"))
            .arg("render")
            .arg(model)
            .args(["--width", "40", "--height", "30", "--no-ground", "-o"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{model:?}: {err}");
        let img = image::open(&out).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (40, 30));
        // Auto-framed: the model covers the centre, the background the corners.
        assert_eq!(img.get_pixel(0, 0).0, bg, "{model:?}");
        let centre = img.get_pixel(20, 15).0;
        assert_ne!(centre, bg, "{model:?}: the model is framed");
        lit.push(img.pixels().filter(|p| p.0 != bg).count());
    }
    // The same model, framed the same way from each format.
    assert!(lit.iter().all(|&n| n == lit[0] && n > 100), "{lit:?}");

    // A broken model: exit 2, the file named, no output written.
    let bad = write(&d, "bad.obj", "v 0 0 0\nf 1 2 3\n");
    let out = d.join("bad.png");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_whitted"))
        .arg("render")
        .arg(&bad)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("bad.obj:2:") && err.contains("out of range"),
        "{err}"
    );
    assert!(!out.exists());
}
