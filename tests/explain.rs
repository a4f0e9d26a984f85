//! `whitted explain` and the AOV pass: ray trees of hand-built scenes against trees
//! computed by hand (node count, kinds, weights, totals), tree totals against the
//! renderer's pixels for every pixel of every example scene, the JSON against the schema
//! in docs/explain.md, DOT through Graphviz where installed, the SVG's projection, and the
//! AOV images' values and encodings.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use whitted::inspect::aov::{Aov, AovKind, LEGEND_ROWS, render_aovs, write_aov};
use whitted::inspect::explain::{
    Explanation, RayNode, Verdict, explain_pixel, to_dot, to_json, to_svg, to_text,
};
use whitted::prelude::*;
use whitted::render::renderer::render_pixel;
use whitted::render::{RayKind, RayStats, Whitted};

/// A change that breaks a JSON tree, named for the failure message.
type Mutation = fn(&mut Value);

const BACKGROUND: Color = Color::new(0.2, 0.4, 0.6);

fn close(a: Color, b: Color, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol
}

fn assert_close(a: Color, b: Color, what: &str) {
    assert!(close(a, b, 1e-5), "{what}: {a} != {b}");
}

/// A square image looking down +z from (0, 0, −5) at the origin; its centre pixel's ray
/// is the view axis.
fn looking_at_origin(size: u32) -> SceneDesc {
    let mut d = SceneDesc::default();
    d.render.width = size;
    d.render.height = size;
    d.render.background = BACKGROUND;
    d.camera = CameraDesc {
        position: Vec3::new(0.0, 0.0, -5.0),
        look_at: Vec3::ZERO,
        ..CameraDesc::default()
    };
    d
}

fn named(d: &mut SceneDesc, shape: impl Into<Shape>, material: usize, name: &str) {
    d.add_object(shape, material);
    if let Some(o) = d.objects.last_mut() {
        o.name = Some(name.to_string());
    }
}

fn explain(desc: SceneDesc, x: u32, y: u32) -> (Scene, Explanation) {
    let scene = Scene::build(desc).expect("scene builds");
    let e = explain_pixel(&scene, x, y).expect("pixel inside");
    (scene, e)
}

/// Matte-and-shiny sphere lit from the eye: N = L = V = R, so N·L = R·V = 1.
fn lit_sphere(size: u32) -> SceneDesc {
    let mut d = looking_at_origin(size);
    let m = d.add_material(Material {
        ambient: 0.1,
        diffuse: 0.9,
        specular: 0.5,
        shininess: 10.0,
        ..Material::colored(Color::new(0.8, 0.4, 0.2))
    });
    named(&mut d, Sphere::new(Vec3::ZERO, 1.0), m, "ball");
    d.lights
        .push(Light::point(Vec3::new(0.0, 0.0, -5.0), Color::ONE));
    d
}

#[test]
fn lit_sphere_tree_is_one_node_with_phong_split() {
    let (_, e) = explain(lit_sphere(3), 1, 1);
    let n = &e.root;
    assert_eq!(n.count(), 1);
    assert_eq!(n.kind, RayKind::Primary);
    assert_eq!((n.depth, n.weight), (0, 1.0));
    assert!((n.dir - Vec3::Z).length() < 1e-6);
    let h = n.hit.as_ref().expect("hits the sphere");
    assert!((h.t - 4.0).abs() < 1e-5, "t = {}", h.t);
    assert!((h.normal - Vec3::NEG_Z).length() < 1e-5);
    assert_eq!((h.object, h.material, h.shape), (0, 0, "sphere"));
    assert_eq!(h.object_name.as_deref(), Some("ball"));
    assert!(h.entering);
    assert_eq!((h.ior_from, h.ior_to), (1.0, 1.0));
    // k_a·O·I_a = 0.1·(0.8, 0.4, 0.2).
    assert_close(n.ambient, Color::new(0.08, 0.04, 0.02), "ambient");
    assert_eq!(n.lights.len(), 1);
    let l = &n.lights[0];
    assert_eq!(l.verdict, Verdict::Visible);
    let s = l.shadow_ray.as_ref().expect("a shadow ray");
    assert!((s.distance - 4.0).abs() < 1e-4 && s.blocker.is_none());
    // k_d·O·(N·L) = 0.9·O; k_spec·(R·V)^n = 0.5.
    assert_close(l.terms.diffuse, Color::new(0.72, 0.36, 0.18), "diffuse");
    assert_close(l.terms.specular, Color::splat(0.5), "specular");
    assert_close(n.total, Color::new(1.3, 0.9, 0.7), "total");
    assert_eq!(n.phong(), n.total);
    assert_eq!(e.stats.shadow, 1);
}

/// A pure mirror sphere (k_s = 0.5, no Phong terms) lit from behind.
fn mirror(size: u32, max_depth: u32) -> SceneDesc {
    let mut d = looking_at_origin(size);
    d.render.max_depth = max_depth;
    let m = d.add_material(Material {
        ambient: 0.0,
        diffuse: 0.0,
        specular: 0.0,
        reflection: 0.5,
        ..Material::default()
    });
    named(&mut d, Sphere::new(Vec3::ZERO, 1.0), m, "mirror");
    d.lights
        .push(Light::point(Vec3::new(0.0, 0.0, 5.0), Color::ONE));
    d
}

#[test]
fn mirror_tree_has_a_reflected_child_weighted_by_k_s() {
    let (_, e) = explain(mirror(3, 5), 1, 1);
    let root = &e.root;
    assert_eq!(root.count(), 2);
    // The light is behind the sphere: listed, but no shadow ray is cast.
    assert_eq!(root.lights[0].verdict, Verdict::Behind);
    assert!(root.lights[0].shadow_ray.is_none());
    assert_eq!(root.shadow_rays(), 0);
    let child = &root.children[0];
    assert_eq!(
        (child.kind, child.depth, child.weight),
        (RayKind::Reflected, 1, 0.5)
    );
    // Straight back towards the eye, where nothing is: the background.
    assert!((child.dir - Vec3::NEG_Z).length() < 1e-5);
    assert!(child.hit.is_none());
    assert_eq!(child.total, BACKGROUND);
    assert_close(child.contribution(), Color::new(0.1, 0.2, 0.3), "k_s·I_r");
    assert_close(root.total, Color::new(0.1, 0.2, 0.3), "total");
    assert_eq!((e.stats.reflected, e.stats.refracted), (1, 0));
}

#[test]
fn depth_limit_cuts_the_reflected_ray() {
    let (_, e) = explain(mirror(3, 0), 1, 1);
    assert_eq!(e.root.count(), 1);
    assert_eq!(e.root.cut_off.len(), 1);
    assert_eq!(e.root.cut_off[0].kind, RayKind::Reflected);
    assert_eq!(e.root.cut_off[0].weight, 0.5);
    assert_eq!(e.root.total, Color::ZERO);
}

/// An invisible glass ball (k_t = 1, index 1.5) on the view axis.
fn glass(max_depth: u32) -> SceneDesc {
    let mut d = looking_at_origin(3);
    d.render.max_depth = max_depth;
    let m = d.add_material(Material {
        ambient: 0.0,
        diffuse: 0.0,
        specular: 0.0,
        transmission: 1.0,
        ior: 1.5,
        ..Material::default()
    });
    named(&mut d, Sphere::new(Vec3::ZERO, 1.0), m, "glass");
    d
}

#[test]
fn glass_tree_goes_in_and_out_with_the_indices_of_both_sides() {
    let (_, e) = explain(glass(5), 1, 1);
    let nodes = e.root.walk();
    let kinds: Vec<_> = nodes.iter().map(|n| (n.kind, n.depth, n.weight)).collect();
    assert_eq!(
        kinds,
        [
            (RayKind::Primary, 0, 1.0),
            (RayKind::Refracted, 1, 1.0),
            (RayKind::Refracted, 2, 1.0)
        ]
    );
    let front = nodes[0].hit.as_ref().unwrap();
    assert!(front.entering && (front.t - 4.0).abs() < 1e-5);
    assert_eq!((front.ior_from, front.ior_to), (1.0, 1.5));
    // Normal incidence: straight through to the back at z = 1, seen from inside.
    let back = nodes[1].hit.as_ref().unwrap();
    assert!(!back.entering && (back.t - 2.0).abs() < 1e-4);
    assert!((back.point - Vec3::Z).length() < 1e-4);
    assert_eq!((back.ior_from, back.ior_to), (1.5, 1.0));
    assert!(nodes[2].hit.is_none());
    assert_close(e.root.total, BACKGROUND, "k_t·k_t·background");

    // With max depth 1 the ray leaving the ball is not traced: black.
    let (_, e) = explain(glass(1), 1, 1);
    assert_eq!(e.root.count(), 2);
    assert_eq!(e.root.children[0].cut_off[0].kind, RayKind::Refracted);
    assert_eq!(e.root.total, Color::ZERO);
}

/// The eye inside a big glass ball, off-centre, looking along +x: the ray meets the wall
/// at cos θ = √19/10 = 0.436 (64°), beyond the critical angle asin(1/1.5) = 41.8°.
fn total_internal_reflection() -> SceneDesc {
    let mut d = SceneDesc::default();
    d.render.width = 1;
    d.render.height = 1;
    d.render.max_depth = 2;
    d.camera = CameraDesc {
        position: Vec3::new(0.0, 9.0, 0.0),
        look_at: Vec3::new(1.0, 9.0, 0.0),
        ..CameraDesc::default()
    };
    let m = d.add_material(Material {
        ambient: 0.1,
        diffuse: 0.0,
        specular: 0.0,
        transmission: 1.0,
        ior: 1.5,
        ..Material::default()
    });
    named(&mut d, Sphere::new(Vec3::ZERO, 10.0), m, "tank");
    d
}

#[test]
fn total_internal_reflection_gives_k_t_to_the_mirror_ray() {
    let (_, e) = explain(total_internal_reflection(), 0, 0);
    let nodes = e.root.walk();
    let kinds: Vec<_> = nodes.iter().map(|n| (n.kind, n.depth, n.weight)).collect();
    let tir = RayKind::TotalInternalReflection;
    assert_eq!(
        kinds,
        [(RayKind::Primary, 0, 1.0), (tir, 1, 1.0), (tir, 2, 1.0)]
    );
    let h = nodes[0].hit.as_ref().unwrap();
    assert!((h.t - 19f32.sqrt()).abs() < 1e-4, "t = {}", h.t);
    assert!(!h.entering);
    assert_eq!((h.ior_from, h.ior_to), (1.5, 1.0));
    // R = D − 2(D·N)N with D = x, N = (√19, 9, 0)/10: (1 − 0.38, −0.18·√19, 0).
    let r = Vec3::new(0.62, -0.18 * 19f32.sqrt(), 0.0);
    assert!((nodes[1].dir - r).length() < 1e-4, "{}", nodes[1].dir);
    // A chord keeps its angle: the deepest ray would reflect again, past max depth.
    assert_eq!(nodes[2].cut_off.len(), 1);
    assert_eq!(nodes[2].cut_off[0].kind, tir);
    // Ambient 0.1 at each of three nodes, each weighted 1.
    let totals: Vec<f32> = nodes.iter().map(|n| n.total.x).collect();
    for (t, want) in totals.iter().zip([0.3, 0.2, 0.1]) {
        assert!((t - want).abs() < 1e-6, "{totals:?}");
    }
    assert_eq!((e.stats.reflected, e.stats.refracted), (2, 0));
}

/// A floor under a ball: light 0 straight above the floor point is blocked by the ball,
/// light 1 at 45° is not.
fn shadowed_floor(size: u32) -> SceneDesc {
    let mut d = SceneDesc::default();
    d.render.width = size;
    d.render.height = size;
    d.camera = CameraDesc {
        position: Vec3::new(0.0, 1.0, -5.0),
        look_at: Vec3::ZERO,
        ..CameraDesc::default()
    };
    let floor = d.add_material(Material {
        ambient: 0.2,
        diffuse: 1.0,
        specular: 0.0,
        ..Material::colored(Color::splat(0.5))
    });
    let ball = d.add_material(Material::default());
    named(&mut d, Plane::new(Vec3::ZERO, Vec3::Y), floor, "floor");
    named(
        &mut d,
        Sphere::new(Vec3::new(0.0, 5.0, 0.0), 1.0),
        ball,
        "ball",
    );
    d.lights
        .push(Light::point(Vec3::new(0.0, 10.0, 0.0), Color::ONE));
    d.lights
        .push(Light::point(Vec3::new(0.0, 10.0, -10.0), Color::ONE));
    d
}

#[test]
fn shadow_rays_name_their_blocker() {
    let (_, e) = explain(shadowed_floor(1), 0, 0);
    let n = &e.root;
    let h = n.hit.as_ref().unwrap();
    assert_eq!(h.object_name.as_deref(), Some("floor"));
    assert_eq!((h.object, h.shape), (0, "plane"));
    assert!((h.t - 26f32.sqrt()).abs() < 1e-4);
    let blocked = &n.lights[0];
    assert_eq!(blocked.verdict, Verdict::Blocked);
    let b = blocked
        .shadow_ray
        .as_ref()
        .unwrap()
        .blocker
        .as_ref()
        .unwrap();
    assert_eq!((b.object, b.material, b.shape), (1, 1, "sphere"));
    assert_eq!(b.object_name.as_deref(), Some("ball"));
    assert!(
        (b.t - 4.0).abs() < 1e-4,
        "the ball's bottom is 4 above the floor"
    );
    assert_eq!(blocked.terms.total(), Color::ZERO);
    // Light 1: N·L = cos 45°, diffuse = I_L·O·k_d·N·L = 0.5·0.7071.
    let lit = &n.lights[1];
    assert_eq!(lit.verdict, Verdict::Visible);
    let diffuse = 0.5 * 0.5f32.sqrt();
    assert_close(lit.terms.diffuse, Color::splat(diffuse), "diffuse");
    assert_close(n.total, Color::splat(0.1 + diffuse), "ambient + light 1");
    assert_eq!(e.stats.shadow, 2);

    let text = to_text(&e);
    assert!(
        text.contains("light 0: blocked by \"ball\" (object 1, sphere, material 1) at t = "),
        "{text}"
    );
    assert!(text.contains("light 1: visible"), "{text}");
    assert!(
        text.contains("hit \"floor\" (object 0, plane, material 0) at t = 5.0990, from outside")
    );
}

#[test]
fn a_pixel_outside_the_image_is_an_error() {
    let scene = Scene::build(lit_sphere(3)).unwrap();
    let err = explain_pixel(&scene, 3, 0).unwrap_err();
    assert_eq!(err.to_string(), "pixel (3, 0) is outside the 3x3 image");
    assert!(explain_pixel(&scene, 0, 7).is_err());
}

// ---------------------------------------------------------------------------------------
// Same code path as the renderer

fn scene_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("scenes/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    files
}

fn small(path: &Path, width: u32, height: u32, samples: u32) -> Scene {
    let mut desc = load_scene_file(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    desc.render.width = width;
    desc.render.height = height;
    desc.render.samples = samples;
    Scene::build(desc).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn bits(c: Color) -> [u32; 3] {
    c.to_array().map(f32::to_bits)
}

/// Each node's total is its Phong term plus its children's weighted totals, summed in
/// the integrator's order: bit for bit.
fn assert_recomposes(n: &RayNode, what: &str) {
    if n.hit.is_some() {
        let sum = n
            .children
            .iter()
            .fold(n.phong(), |c, child| c + child.contribution());
        // Inside an absorbing object the whole radiance is attenuated on the way.
        let sum = n.absorbed.map_or(sum, |t| sum * t);
        assert_eq!(
            bits(sum),
            bits(n.total),
            "{what}: node at depth {}",
            n.depth
        );
    }
    for c in &n.children {
        assert_recomposes(c, what);
    }
}

/// `render` held to the scalar recursion, whose rays explain and the AOVs retrace.
const REFERENCE: RenderOptions = RenderOptions {
    threads: None,
    progress: None,
    cancel: None,
    tile: None,
    reference: true,
};

#[test]
fn tree_totals_equal_rendered_pixels_in_every_example_scene() {
    let mut pixels = 0;
    for path in scene_files() {
        let scene = small(&path, 40, 24, 1);
        // A pixel made of several rays by design (a filter wider than the pixel, adaptive
        // corners) is not one ray tree; those scenes are checked in tests/distribution.rs.
        if !scene.settings.filter.is_pixel_box() || scene.settings.adaptive.is_some() {
            continue;
        }
        // The scalar recursion, which explain retraces bit for bit (the wavefront agrees
        // with it within rounding: tests/fast.rs).
        let image = render(&scene, &REFERENCE).image;
        let integrator = Whitted::new(&scene);
        for y in 0..24 {
            for x in 0..40 {
                let what = format!("{} pixel ({x}, {y})", path.display());
                let e = explain_pixel(&scene, x, y).unwrap();
                assert_eq!(bits(e.color()), bits(image.get(x, y)), "{what}");
                // The renderer's own per-pixel function costs exactly what the tree shows.
                let mut stats = RayStats::default();
                let c = render_pixel(&scene, &integrator, x, y, &mut stats);
                assert_eq!(bits(c), bits(e.color()), "{what}");
                assert_eq!(stats, e.stats, "{what}");
                assert_eq!(e.root.count() as u64, 1 + stats.reflected + stats.refracted);
                assert_eq!(e.root.shadow_rays() as u64, stats.shadow, "{what}");
                assert_recomposes(&e.root, &what);
                pixels += 1;
            }
        }
    }
    assert!(pixels >= 3 * 40 * 24);
}

#[test]
fn trees_agree_across_accelerators() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml");
    let reference = small(&path, 16, 9, 1).with_accel(AccelKind::None);
    for kind in AccelKind::ALL {
        let scene = small(&path, 16, 9, 1).with_accel(kind);
        for (x, y) in [(8, 4), (3, 7), (12, 5), (0, 0)] {
            let a = explain_pixel(&reference, x, y).unwrap();
            let b = explain_pixel(&scene, x, y).unwrap();
            assert_eq!(a.root, b.root, "{kind} at ({x}, {y})");
        }
    }
}

// ---------------------------------------------------------------------------------------
// JSON against the documented schema

fn schema() -> Value {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/explain.md"))
            .expect("docs/explain.md");
    let start = doc.find("```json\n").expect("a json block") + "```json\n".len();
    let len = doc[start..].find("```").expect("closed block");
    serde_json::from_str(&doc[start..start + len]).expect("the schema is JSON")
}

const KEYWORDS: [&str; 16] = [
    "$schema",
    "title",
    "description",
    "type",
    "required",
    "additionalProperties",
    "properties",
    "$defs",
    "$ref",
    "const",
    "enum",
    "anyOf",
    "items",
    "minItems",
    "maxItems",
    "minimum",
];

/// A JSON Schema validator for the keywords docs/explain.md uses; any other keyword
/// fails the test rather than being ignored.
fn validate(root: &Value, schema: &Value, v: &Value, at: &str) -> Result<(), String> {
    let s = schema
        .as_object()
        .ok_or_else(|| format!("{at}: schema is not an object"))?;
    if let Some(k) = s.keys().find(|k| !KEYWORDS.contains(&k.as_str())) {
        panic!("the test's validator does not know the schema keyword `{k}`");
    }
    if let Some(r) = s.get("$ref").and_then(Value::as_str) {
        let name = r.strip_prefix("#/$defs/").expect("local $ref");
        let target = root["$defs"].get(name).expect("$ref target exists");
        validate(root, target, v, at)?;
    }
    if let Some(c) = s.get("const")
        && v != c
    {
        return Err(format!("{at}: {v} is not {c}"));
    }
    if let Some(e) = s.get("enum").and_then(Value::as_array)
        && !e.contains(v)
    {
        return Err(format!("{at}: {v} is not one of {e:?}"));
    }
    if let Some(any) = s.get("anyOf").and_then(Value::as_array)
        && !any.iter().any(|a| validate(root, a, v, at).is_ok())
    {
        return Err(format!("{at}: {v} matches no alternative"));
    }
    if let Some(t) = s.get("type") {
        let types: Vec<&str> = match t {
            Value::String(t) => vec![t.as_str()],
            Value::Array(ts) => ts.iter().filter_map(Value::as_str).collect(),
            _ => panic!("bad type keyword"),
        };
        let ok = types.iter().any(|t| match *t {
            "object" => v.is_object(),
            "array" => v.is_array(),
            "string" => v.is_string(),
            "number" => v.is_number(),
            "integer" => v.is_u64() || v.is_i64(),
            "boolean" => v.is_boolean(),
            "null" => v.is_null(),
            other => panic!("unknown type {other}"),
        });
        if !ok {
            return Err(format!("{at}: {v} is not {types:?}"));
        }
    }
    if let (Some(min), Some(x)) = (s.get("minimum").and_then(Value::as_f64), v.as_f64())
        && x < min
    {
        return Err(format!("{at}: {x} < {min}"));
    }
    if let Value::Array(items) = v {
        let n = items.len() as u64;
        if s.get("minItems")
            .and_then(Value::as_u64)
            .is_some_and(|m| n < m)
            || s.get("maxItems")
                .and_then(Value::as_u64)
                .is_some_and(|m| n > m)
        {
            return Err(format!("{at}: {n} items"));
        }
        if let Some(item) = s.get("items") {
            for (k, x) in items.iter().enumerate() {
                validate(root, item, x, &format!("{at}[{k}]"))?;
            }
        }
    }
    if let Value::Object(map) = v {
        for r in s
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let r = r.as_str().unwrap();
            if !map.contains_key(r) {
                return Err(format!("{at}: missing `{r}`"));
            }
        }
        let props = s.get("properties").and_then(Value::as_object);
        for (k, x) in map {
            match props.and_then(|p| p.get(k)) {
                Some(p) => validate(root, p, x, &format!("{at}.{k}"))?,
                None if s.get("additionalProperties") == Some(&Value::Bool(false)) => {
                    return Err(format!("{at}: unexpected `{k}`"));
                }
                None => {}
            }
        }
    }
    Ok(())
}

/// Equal documents, numbers compared after narrowing to the renderer's f32.
fn same_to_f32(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            x.as_f64().map(|v| v as f32) == y.as_f64().map(|v| v as f32)
        }
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same_to_f32(p, q))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len()
                && x.iter()
                    .all(|(k, p)| y.get(k).is_some_and(|q| same_to_f32(p, q)))
        }
        _ => a == b,
    }
}

#[test]
fn a_ray_that_sees_a_visible_area_light_says_which() {
    use whitted::shading::{AreaLight, AreaShape, ExtendedLight, Falloff};
    let mut d = SceneDesc::default();
    d.render.width = 5;
    d.render.height = 5;
    d.camera = CameraDesc {
        position: Vec3::ZERO,
        look_at: Vec3::Z,
        up: Vec3::Y,
        fov_degrees: 20.0,
    };
    d.lights
        .push(Light::point(Vec3::new(0.0, 5.0, 0.0), Color::ONE));
    d.extended_lights.push(ExtendedLight::Area(AreaLight {
        shape: AreaShape::Disk {
            center: Vec3::new(0.0, 0.0, 4.0),
            normal: Vec3::NEG_Z,
            radius: 1.0,
        },
        color: Color::new(1.0, 0.5, 0.25),
        samples: 1,
        falloff: Falloff::None,
        visible: true,
    }));
    let e = explain_pixel(&Scene::build(d).unwrap(), 2, 2).unwrap();
    let v = to_json(&e);
    let schema = schema();
    validate(&schema, &schema, &v, "$").unwrap_or_else(|m| panic!("{m}\n{v:#}"));
    // Light 1: numbered after the point light.
    assert_eq!(v["tree"]["light_seen"], 1);
    assert!(v["tree"]["hit"].is_null());
    assert_eq!(e.color(), Color::new(1.0, 0.5, 0.25));
    assert!(to_text(&e).contains("sees light 1"), "{}", to_text(&e));
}

#[test]
fn json_matches_the_documented_schema() {
    let schema = schema();
    let mut trees = vec![
        explain(lit_sphere(3), 1, 1).1,
        explain(mirror(3, 5), 1, 1).1,
        explain(mirror(3, 0), 1, 1).1,
        explain(glass(5), 1, 1).1,
        explain(total_internal_reflection(), 0, 0).1,
        explain(shadowed_floor(1), 0, 0).1,
    ];
    for path in scene_files() {
        let scene = small(&path, 32, 18, 1);
        for (x, y) in [(16, 9), (5, 14), (26, 6)] {
            trees.push(explain_pixel(&scene, x, y).unwrap());
        }
    }
    for e in &trees {
        let v = to_json(e);
        validate(&schema, &schema, &v, "$").unwrap_or_else(|m| panic!("{m}\n{v:#}"));
        // Serialised and read back: the same document, to f32 precision.
        let text = serde_json::to_string(&v).unwrap();
        assert!(
            same_to_f32(&serde_json::from_str(&text).unwrap(), &v),
            "{text}"
        );
    }
    // The numbers are the tree's.
    let e = &trees[5];
    let v = to_json(e);
    assert_eq!(v["tree"]["lights"][0]["verdict"], "blocked");
    assert_eq!(
        v["tree"]["lights"][0]["shadow_ray"]["blocker"]["object_name"],
        "ball"
    );
    assert_eq!(v["tree"]["hit"]["shape"], "plane");
    assert_eq!(v["color"][0].as_f64(), Some(e.color().x as f64));
    let tir = to_json(&trees[4]);
    assert_eq!(
        tir["tree"]["children"][0]["kind"],
        "total-internal-reflection"
    );
    assert_eq!(
        tir["tree"]["children"][0]["children"][0]["cut_off"][0]["weight"],
        1.0
    );
}

#[test]
fn the_schema_check_rejects_what_it_should() {
    let schema = schema();
    let good = to_json(&explain(shadowed_floor(1), 0, 0).1);
    assert!(validate(&schema, &schema, &good, "$").is_ok());
    let mutations: [(&str, Mutation); 5] = [
        ("missing total", |v| {
            v["tree"].as_object_mut().unwrap().remove("total");
        }),
        ("bad verdict", |v| {
            v["tree"]["lights"][0]["verdict"] = "maybe".into()
        }),
        ("extra key", |v| v["tree"]["hit"]["colour"] = 1.into()),
        ("short vector", |v| {
            v["color"] = serde_json::json!([1.0, 2.0])
        }),
        ("negative depth", |v| v["tree"]["depth"] = (-1).into()),
    ];
    for (what, mutate) in mutations {
        let mut bad = good.clone();
        mutate(&mut bad);
        assert!(validate(&schema, &schema, &bad, "$").is_err(), "{what}");
    }
}

// ---------------------------------------------------------------------------------------
// DOT and SVG

fn graphviz_parses(dot: &str) -> Option<bool> {
    use std::io::Write;
    let mut child = Command::new("dot")
        .arg("-Tsvg")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .ok()?;
    child.stdin.take()?.write_all(dot.as_bytes()).ok()?;
    Some(child.wait_with_output().ok()?.status.success())
}

#[test]
fn dot_has_a_node_per_ray_and_parses_with_graphviz() {
    let (_, floor) = explain(shadowed_floor(1), 0, 0);
    let (_, glass) = explain(glass(5), 1, 1);
    let mut odd = shadowed_floor(1);
    odd.objects[1].name = Some("say \"hi\" \\ {x}\nnow".into());
    let (_, odd) = explain(odd, 0, 0);
    let floor_dot = to_dot(&floor);
    assert!(floor_dot.starts_with("digraph ray_tree {\n") && floor_dot.ends_with("}\n"));
    // One ray and its two shadow rays: two dashed edges, no ray edge.
    assert_eq!(floor_dot.matches(" -> ").count(), 2);
    assert_eq!(
        floor_dot.matches("style=dashed, color=firebrick]").count(),
        1
    );
    assert!(floor_dot.contains("blocked by \\\"ball\\\""));
    // Three rays in a chain: two edges labelled with k_t.
    let glass_dot = to_dot(&glass);
    assert_eq!(glass_dot.matches(" -> ").count(), 2);
    assert_eq!(glass_dot.matches("k_t·I_t = 1.000 × ").count(), 2);
    for (what, dot) in [
        ("floor", floor_dot),
        ("glass", glass_dot),
        ("odd", to_dot(&odd)),
    ] {
        match graphviz_parses(&dot) {
            Some(ok) => assert!(ok, "dot rejects the {what} graph:\n{dot}"),
            None => eprintln!("Graphviz `dot` not installed: skipping the parse of {what}"),
        }
    }
}

#[test]
fn svg_projects_the_tree_onto_the_image() {
    let (scene, e) = explain(shadowed_floor(9), 4, 4);
    let backdrop = render(&scene, &RenderOptions::default()).image;
    let svg = to_svg(&e, &scene, Some(&backdrop));
    assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"9\" height=\"9\""));
    assert!(svg.trim_end().ends_with("</svg>"));
    // PNG signature, base64.
    assert!(svg.contains("href=\"data:image/png;base64,iVBORw0KGgo"));
    // The primary hit projects back onto the centre of its pixel.
    assert!(
        svg.contains("<circle cx=\"4.50\" cy=\"4.50\" r=\"3\""),
        "{svg}"
    );
    // Two shadow rays, one blocked (red) and one reaching its light (yellow).
    assert_eq!(svg.matches("<line ").count(), 2);
    assert_eq!(
        svg.matches("stroke=\"#ff4d4d\" stroke-dasharray").count(),
        1
    );
    assert_eq!(
        svg.matches("stroke=\"#ffe066\" stroke-dasharray").count(),
        1
    );
    // The blocked one goes straight up the image from the hit: x stays 4.5.
    let blocked = svg
        .lines()
        .find(|l| l.contains("#ff4d4d\" stroke-dasharray"))
        .unwrap();
    assert!(
        blocked.contains("x1=\"4.50\" y1=\"4.50\" x2=\"4.50\""),
        "{blocked}"
    );

    // A mirror's reflected ray is drawn (blue); no backdrop: a plain rectangle.
    let (scene, e) = explain(mirror(9, 5), 5, 4);
    assert_eq!(e.root.count(), 2);
    let svg = to_svg(&e, &scene, None);
    assert!(svg.contains("<rect ") && !svg.contains("data:image"));
    assert_eq!(svg.matches("<line ").count(), 1);
    assert!(svg.contains("stroke=\"#4da6ff\""));
}

// ---------------------------------------------------------------------------------------
// AOVs

fn aov(scene: &Scene, kind: AovKind) -> Aov {
    render_aovs(scene, &[kind]).remove(0)
}

#[test]
fn first_hit_aovs_have_hand_computed_values() {
    let scene = Scene::build(lit_sphere(3)).unwrap();
    let all = render_aovs(&scene, &AovKind::ALL);
    let get = |k: AovKind, x, y| all.iter().find(|a| a.kind == k).unwrap().raw.get(x, y);
    assert!((get(AovKind::Depth, 1, 1).x - 4.0).abs() < 1e-5);
    assert!(get(AovKind::Depth, 0, 0).x.is_infinite(), "corner misses");
    assert!((get(AovKind::Normal, 1, 1) - Vec3::NEG_Z).length() < 1e-5);
    assert_eq!(get(AovKind::Normal, 0, 0), Vec3::ZERO);
    assert_eq!(get(AovKind::Albedo, 1, 1), Color::new(0.8, 0.4, 0.2));
    assert_eq!(get(AovKind::ObjectId, 1, 1), Color::splat(0.0));
    assert_eq!(get(AovKind::ObjectId, 0, 0), Color::splat(-1.0));
    assert_eq!(get(AovKind::MaterialId, 1, 1), Color::splat(0.0));
    assert_eq!(get(AovKind::ShadowRays, 1, 1), Color::splat(1.0));
    assert_eq!(get(AovKind::ShadowRays, 0, 0), Color::splat(0.0));
    assert_eq!(get(AovKind::TreeDepth, 1, 1), Color::splat(0.0));
    // Brute force, one sphere: the primary ray and the shadow ray test it once each.
    let brute = Scene::build(lit_sphere(3))
        .unwrap()
        .with_accel(AccelKind::None);
    let tests = aov(&brute, AovKind::Tests);
    assert_eq!(tests.raw.get(1, 1), Color::new(2.0, 0.0, 2.0));
    assert_eq!(tests.raw.get(0, 0), Color::new(1.0, 0.0, 1.0));

    let mirror = Scene::build(mirror(3, 5)).unwrap();
    let depth = aov(&mirror, AovKind::TreeDepth);
    assert_eq!(depth.raw.get(1, 1), Color::splat(1.0));
    assert_eq!(depth.raw.get(0, 0), Color::splat(0.0));
}

#[test]
fn counting_aovs_add_up_to_the_render_counters() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml");
    let scene = small(&path, 24, 14, 4);
    let out = render(&scene, &REFERENCE);
    let aovs = render_aovs(&scene, &[AovKind::Tests, AovKind::ShadowRays]);
    let sum =
        |img: &Image, c: usize| -> u64 { img.pixels.iter().map(|p| p.to_array()[c] as u64).sum() };
    let s = &out.stats;
    assert_eq!(sum(&aovs[0].raw, 0), s.traversal.primitive_tests);
    assert_eq!(sum(&aovs[0].raw, 1), s.traversal.nodes);
    assert_eq!(sum(&aovs[1].raw, 0), s.shadow);
}

#[test]
fn aov_files_hold_the_documented_encodings() {
    let dir = std::env::temp_dir().join(format!("whitted-aov-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = Scene::build(lit_sphere(3)).unwrap();
    let depth = aov(&scene, AovKind::Depth);
    let (png, exr, legend) = write_aov(&depth, &dir).unwrap();
    assert_eq!(png, dir.join("depth.png"));
    assert_eq!(exr, dir.join("depth.exr"));
    assert!(
        legend.starts_with("depth: distance from the eye, viridis from 4 "),
        "{legend}"
    );
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (3, 3 + LEGEND_ROWS));
    // One hit: the whole range is that depth, drawn as the nearest (viridis 1, yellow).
    assert_eq!(img.get_pixel(1, 1).0, [253, 231, 37]);
    assert_eq!(img.get_pixel(0, 0).0, [0, 0, 0]);
    let raw = exr::prelude::read_first_rgba_layer_from_file(
        &exr,
        |res, _| vec![f32::NAN; res.width() * res.height()],
        |px: &mut Vec<f32>, pos, (r, _g, _b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * 3 + pos.x()] = r
        },
    )
    .unwrap();
    let px = &raw.layer_data.channel_data.pixels;
    assert!((px[4] - 4.0).abs() < 1e-5 && px[0].is_infinite());

    let normal = aov(&scene, AovKind::Normal).false_color();
    assert_eq!((normal.width, normal.height), (3, 3));
    // (n + 1)/2 of (0, 0, −1): (0.5, 0.5, 0) → (128, 128, 0).
    assert_eq!(&normal.rgb[12..15], &[128, 128, 0]);
    let ids = aov(&scene, AovKind::ObjectId).false_color();
    assert!(ids.legend.contains("0 #f25555"), "{}", ids.legend);
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------------------------------
// The command

const TINY: &str = r#"
[render]
width = 8
height = 6

[camera]
position = [0, 0, -5]
look_at = [0, 0, 0]

[[lights]]
type = "point"
position = [-3, 3, -3]

[[objects]]
name = "ball"
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "red"

[materials.red]
color = [0.8, 0.1, 0.1]
reflection = 0.3
"#;

fn whitted(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_whitted"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

#[test]
fn explain_command_prints_every_format_and_refuses_bad_pixels() {
    let dir = std::env::temp_dir().join(format!("whitted-explain-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    let ok = whitted(&["explain", "tiny.toml", "--pixel", "4,3"], &dir);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let text = String::from_utf8_lossy(&ok.stdout);
    assert!(text.starts_with("pixel (4, 3) of 8x6"), "{text}");
    assert!(text.contains("hit \"ball\""), "{text}");

    let json = whitted(
        &[
            "explain",
            "tiny.toml",
            "--pixel",
            "4, 3",
            "--format",
            "json",
        ],
        &dir,
    );
    let v: Value = serde_json::from_slice(&json.stdout).expect("JSON on stdout");
    assert_eq!(v["pixel"], serde_json::json!([4, 3]));
    let overridden = whitted(
        &[
            "explain",
            "tiny.toml",
            "--pixel",
            "1,1",
            "--width",
            "2",
            "--height",
            "2",
            "--max-depth",
            "0",
            "--format",
            "json",
        ],
        &dir,
    );
    let v: Value = serde_json::from_slice(&overridden.stdout).unwrap();
    assert_eq!(
        (v["image"].clone(), v["max_depth"].clone()),
        (serde_json::json!([2, 2]), 0.into())
    );

    let svg = whitted(
        &[
            "explain",
            "tiny.toml",
            "--pixel",
            "4,3",
            "--format",
            "svg",
            "-o",
            "rays.svg",
        ],
        &dir,
    );
    assert!(svg.status.success());
    assert!(
        std::fs::read_to_string(dir.join("rays.svg"))
            .unwrap()
            .contains("<svg")
    );
    let dot = whitted(
        &["explain", "tiny.toml", "--pixel", "4,3", "--format", "dot"],
        &dir,
    );
    assert!(String::from_utf8_lossy(&dot.stdout).starts_with("digraph"));

    for bad in ["8,0", "0,6"] {
        let o = whitted(&["explain", "tiny.toml", "--pixel", bad], &dir);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("outside the 8x6 image"));
    }
    for bad in ["4", "a,b", "-1,2", "4,3,2"] {
        let o = whitted(&["explain", "tiny.toml", "--pixel", bad], &dir);
        assert_eq!(o.status.code(), Some(2), "{bad}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn render_writes_aovs_beside_the_image_and_never_over_it() {
    let dir = std::env::temp_dir().join(format!("whitted-aov-cli-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("out")).unwrap();
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    let o = whitted(
        &[
            "render",
            "tiny.toml",
            "-o",
            "out/r.png",
            "--aov",
            "depth",
            "--aov",
            "tests",
            "--aov",
            "depth",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["r.png", "depth.png", "depth.exr", "tests.png", "tests.exr"] {
        assert!(dir.join("out").join(f).is_file(), "{f}");
    }
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("wrote out/depth.png").count(), 1, "{err}");

    let o = whitted(
        &[
            "render",
            "tiny.toml",
            "-o",
            "out/normal.png",
            "--aov",
            "normal",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(!dir.join("out/normal.png").exists());
    let o = whitted(&["render", "tiny.toml", "--aov", "heat"], &dir);
    assert_eq!(o.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).unwrap();
}
