//! The scene reader against the formats' own examples and against bad input.

use super::*;
use crate::geometry::Shape;

fn parse(text: &str) -> std::result::Result<SceneDesc, SceneFileError> {
    parse_scene(text, Path::new("test.toml"))
}

fn err(text: &str) -> SceneFileError {
    parse(text).expect_err("the scene should be refused")
}

const MINIMAL: &str = r#"
[camera]
position = [0, 0, -5]
look_at = [0, 0, 0]
"#;

#[test]
fn example_scenes_load() {
    for (name, text) in [
        ("lecture", include_str!("../../../scenes/lecture.toml")),
        ("shapes", include_str!("../../../scenes/shapes.toml")),
        ("default", include_str!("../../../scenes/default.toml")),
    ] {
        let d = parse(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!d.objects.is_empty(), "{name}");
    }
    let lecture = parse(include_str!("../../../scenes/lecture.toml")).unwrap();
    assert_eq!(
        (
            lecture.render.width,
            lecture.render.height,
            lecture.render.max_depth
        ),
        (1920, 1080, 8)
    );
    assert_eq!(lecture.lights.len(), 2);
    assert_eq!(lecture.objects.len(), 5);
    let glass = &lecture.materials[lecture.objects[2].material];
    assert_eq!((glass.transmission, glass.ior), (0.9, 1.5));
    assert!(lecture.objects[3].transform.is_some());
    assert_eq!(lecture.objects[4].shape.kind(), "cylinder");
}

#[test]
fn material_names_follow_the_file() {
    let d = parse(&format!(
        "{MINIMAL}\n[materials.zinc]\nior = 1.2\n[materials.amber]\nior = 1.7\n\
         [[objects]]\ntype = \"sphere\"\ncenter = [0,0,0]\nradius = 1\nmaterial = \"amber\"\n\
         [[objects]]\ntype = \"sphere\"\ncenter = [3,0,0]\nradius = 1\nmaterial = {{ ior = 2.0 }}\n"
    ))
    .unwrap();
    // File order, not sorted: zinc is material 0.
    assert_eq!(d.material_names, ["zinc", "amber"]);
    assert_eq!(d.material_index("amber"), Some(1));
    assert_eq!(d.objects[0].material, 1);
    assert_eq!(d.materials[1].ior, 1.7);
    // The inline table is the third material and has no name.
    assert_eq!(d.objects[1].material, 2);
    assert_eq!(d.materials[2].ior, 2.0);
    assert_eq!(d.material_name(2), None);
    assert_eq!(d.material_index("chrome"), None);
}

#[test]
fn defaults_apply() {
    let d = parse(&format!(
        "{MINIMAL}\n[[objects]]\ntype = \"sphere\"\ncenter = [0,0,0]\nradius = 1\n"
    ))
    .unwrap();
    assert_eq!(d.render.samples, 1);
    assert_eq!(d.render.ambient, Vec3::ONE);
    assert_eq!(d.camera.up, Vec3::Y);
    let m = &d.materials[d.objects[0].material];
    assert_eq!(
        (m.ambient, m.diffuse, m.specular, m.shininess),
        (0.1, 0.9, 0.9, 200.0)
    );
    assert_eq!((m.reflection, m.transmission, m.ior), (0.0, 0.0, 1.0));
    assert!(matches!(d.objects[0].shape, Shape::Sphere(_)));
}

#[test]
fn unknown_key_is_located_with_a_suggestion() {
    // A misspelt required key is reported as the misspelling, not as a missing key.
    let e = err(&format!(
        "{MINIMAL}\n[[objects]]\ntype = \"sphere\"\ncenter = [0,0,0]\nradus = 1\n"
    ));
    assert_eq!(e.message, "unknown key `radus` in sphere object");
    assert_eq!(e.location, Some((9, 1)), "{e}");
    assert!(
        e.help
            .as_deref()
            .unwrap()
            .starts_with("did you mean `radius`?"),
        "{e}"
    );
    let e = err(&format!(
        "{MINIMAL}\n[[objects]]\ntype = \"sphere\"\ncenter = [0,0,0]\nradius = 1\nradus = 1\n"
    ));
    assert_eq!(e.location, Some((10, 1)), "{e}");
    assert_eq!(e.help.as_deref(), Some("did you mean `radius`?"));
    let e = err("[rendr]\nwidth = 3\n");
    assert_eq!(e.location, Some((1, 2)), "{e}");
    assert_eq!(e.help.as_deref(), Some("did you mean `render`?"));
}

#[test]
fn wrong_types_and_values_are_located() {
    let cases: &[(&str, &str, (usize, usize))] = &[
        ("[render]\nwidth = \"wide\"\n", "must be an integer", (2, 9)),
        ("[render]\nwidth = 0\n", "from 1", (2, 9)),
        ("[render]\nsamples = 0\n", "from 1", (2, 11)),
        (
            "[render]\nwidth = 200000\nheight = 200000\n",
            "too large",
            (2, 9),
        ),
        ("[render]\nbackground = [1, 2]\n", "3 numbers", (2, 14)),
        ("[render]\nambient = [1, nan, 0]\n", "finite", (2, 15)),
        (
            "[render]\naccel = \"kdtree\"\n",
            "unknown accelerator",
            (2, 9),
        ),
        (
            "[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, 0]\n",
            "degenerate camera",
            (3, 11),
        ),
        (
            "[camera]\nposition = [0, 0, 0]\nlook_at = [0, 1, 0]\n",
            "parallel",
            (1, 1),
        ),
        (
            "[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, 1]\nfov = 180\n",
            "between 0 and 180",
            (4, 7),
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1\n",
            "must be > 0",
            (4, 10),
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, inf]\nradius = 1\n",
            "finite",
            (3, 17),
        ),
        (
            "[[objects]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 0, 0]\n",
            "non-zero",
            (4, 10),
        ),
        (
            "[[objects]]\ntype = \"box\"\nmin = [0, 0, 0]\nmax = [1, 0, 1]\n",
            "zero size",
            (4, 7),
        ),
        (
            "[[objects]]\ntype = \"sphear\"\n",
            "unknown object type",
            (2, 8),
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"gold\"\n",
            "unknown material `gold`",
            (5, 12),
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = { ior = 0 }\n",
            "must be > 0",
            (5, 20),
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = { reflection = 1.5 }\n",
            "between 0 and 1",
            (5, 27),
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\ntransform = [{ scale = 0 }]\n",
            "zero",
            (5, 24),
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\ntransform = [{ spin = 3 }]\n",
            "unknown key `spin`",
            (5, 16),
        ),
        (
            "[[lights]]\ntype = \"laser\"\nposition = [0, 0, 0]\n",
            "unknown type",
            (2, 8),
        ),
        (
            "[[lights]]\nposition = [0, 0, 0]\n",
            "missing the required key `type`",
            (1, 1),
        ),
        ("[render\n", "TOML syntax error", (1, 8)),
    ];
    for (text, needle, loc) in cases {
        let e = err(text);
        assert!(
            e.message.contains(needle),
            "{text:?}: expected {needle:?} in {e}"
        );
        assert_eq!(e.location, Some(*loc), "{text:?}: {e}");
        assert!(
            e.to_string()
                .starts_with(&format!("test.toml:{}:{}:", loc.0, loc.1))
        );
    }
}

#[test]
fn transforms_compose_in_the_order_listed() {
    let d = parse(
        "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n\
         transform = [{ translate = [1, 0, 0] }, { rotate = [0, 0, 90] }, { scale = [2, 2, 2] }]\n",
    )
    .unwrap();
    let t = d.objects[0].transform.unwrap();
    // (0,0,0) -> translate (1,0,0) -> rotate 90° about z (0,1,0) -> scale (0,2,0).
    let p = t.point_to_world(Vec3::ZERO);
    assert!((p - Vec3::new(0.0, 2.0, 0.0)).length() < 1e-6, "{p}");
    let m = parse(
        "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n\
         transform = { matrix = [[1, 0, 0, 5], [0, 1, 0, 6], [0, 0, 1, 7], [0, 0, 0, 1]] }\n",
    )
    .unwrap();
    assert_eq!(
        m.objects[0].transform.unwrap().point_to_world(Vec3::ZERO),
        Vec3::new(5.0, 6.0, 7.0)
    );
}

#[test]
fn named_and_inline_materials_and_patterns() {
    let d = parse(
        "[materials.chrome]\ncolor = [0.9, 0.9, 0.9]\nreflection = 0.9\n\
         [[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"chrome\"\n\
         [[objects]]\ntype = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = 1\n\
         material = { pattern = { type = \"rings\", colors = [[1, 1, 1], [0, 0, 0]], size = 0.5 } }\n",
    )
    .unwrap();
    assert_eq!(d.materials[d.objects[0].material].reflection, 0.9);
    let p = &d.materials[d.objects[1].material].pattern;
    assert_eq!((p.kind, p.size), (crate::shading::PatternKind::Rings, 0.5));
    let e = err(
        "[materials.a]\ncolor = [1, 1, 1]\npattern = { type = \"checker\", colors = [[1, 1, 1], [0, 0, 0]] }\n",
    );
    assert!(e.message.contains("both `color` and `pattern`"), "{e}");
}
