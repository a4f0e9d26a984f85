//! The fast frame path (`whitted::render::fast`) against the scalar reference (`render` at
//! one sample per pixel): the same image within float rounding, the same ray counts, on
//! every example scene, on the AVX-512, AVX2 and portable lanes, through brute force and
//! through the accelerator.

use std::path::Path;
use std::sync::Arc;
use whitted::prelude::*;
use whitted::render::fast::{CameraFrame, FastRenderer, Frame, LaneKind, View};
use whitted::render::{RayStats, RenderPath, render};

/// Every lane kind; one this CPU lacks runs as the widest narrower kind it has.
const ALL_LANES: [LaneKind; 3] = [LaneKind::Avx512, LaneKind::Avx2, LaneKind::Portable];

/// Largest difference per channel still counted as float rounding: the wavefront makes
/// the same rays and hit decisions, but sums each pixel's ray tree as `Σ (Π k)·I_local`
/// where the recursion nests `I_local + k·I_child`, which rounds differently by a few ulps
/// of the pixel's radiance (≤ ~1e-6 at depth 10); 1e-3 (a quarter of an 8-bit step) leaves
/// room for the rare pixel whose shadow or refraction decision those ulps tip.
const TOLERANCE: f32 = 1e-3;

/// `render` held to the scalar recursion.
const REFERENCE: RenderOptions = RenderOptions {
    threads: None,
    progress: None,
    cancel: None,
    tile: None,
    reference: true,
};

fn scene_at(desc: &SceneDesc, width: u32, height: u32) -> (SceneDesc, Arc<Scene>) {
    let mut desc = desc.clone();
    desc.render.width = width;
    desc.render.height = height;
    desc.render.samples = 1;
    let scene = Scene::build(desc.clone()).expect("scene builds");
    (desc, Arc::new(scene))
}

fn load(name: &str) -> SceneDesc {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    load_scene_file(&path).expect("example scene loads")
}

/// Pixels differing by more than the tolerance, and the largest difference.
fn compare(a: &Image, b: &Image) -> (usize, f32) {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut bad = 0;
    let mut worst = 0.0f32;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        let d = (*p - *q).abs().max_element();
        worst = worst.max(d);
        if d.is_nan() || d > TOLERANCE {
            bad += 1;
        }
    }
    (bad, worst)
}

fn rays_only(s: RayStats) -> [u64; 4] {
    [s.primary, s.shadow, s.reflected, s.refracted]
}

/// Renders `desc` both ways with `lanes`, asserting the images and ray counts agree.
fn check(name: &str, desc: &SceneDesc, width: u32, height: u32, lanes: LaneKind) {
    let (desc, scene) = scene_at(desc, width, height);
    let reference = render(&scene, &REFERENCE);
    let fast = FastRenderer::new(scene.clone()).with_lanes(lanes);
    let mut image = Image::new(1, 1);
    let stats = fast
        .render(&Frame::new(desc.camera.clone(), width, height), &mut image)
        .expect("camera is valid");
    let (bad, worst) = compare(&reference.image, &image);
    let allowed = (width * height) as usize / 500; // silhouette pixels, at most 0.2 %
    assert!(
        bad <= allowed,
        "{name} ({:?}): {bad} pixels differ by more than {TOLERANCE} (worst {worst})",
        fast.lanes()
    );
    assert_eq!(
        rays_only(stats.rays),
        rays_only(reference.stats),
        "{name}: ray counts (primary, shadow, reflected, refracted)"
    );
    // Not exactly 0: the light is summed in another order (Σ Πk·I against nested I + k·I).
    assert!(worst < TOLERANCE, "{name}: worst difference {worst}");
}

#[test]
fn example_scenes_match_the_reference_on_every_lane_kind() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("scenes/ exists")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert!(names.iter().any(|n| n == "lecture.toml"));
    for name in &names {
        let desc = load(name);
        for lanes in ALL_LANES {
            check(name, &desc, 96, 54, lanes);
        }
    }
}

#[test]
fn lecture_scene_matches_at_a_wider_size() {
    check(
        "lecture.toml",
        &load("lecture.toml"),
        240,
        135,
        LaneKind::Avx2,
    );
}

/// More primitives than brute force takes: the wide BVH's packets and streams.
#[test]
fn large_scene_goes_through_the_accelerator_and_matches() {
    let mut desc = load("lecture.toml");
    let glass = desc.add_material(Material {
        transmission: 0.8,
        ior: 1.3,
        reflection: 0.1,
        ..Material::colored(Color::new(0.9, 0.9, 1.0))
    });
    for i in 0..60 {
        let (x, z) = ((i % 10) as f32 * 0.6 - 3.0, (i / 10) as f32 * 0.6 - 1.0);
        desc.add_object(Sphere::new(Vec3::new(x, 0.2, z), 0.2), glass);
    }
    let (_, scene) = scene_at(&desc, 8, 8);
    assert!(!FastRenderer::new(scene).brute_force());
    check("60 glass spheres", &desc, 80, 45, LaneKind::Avx2);
}

/// A transformed sphere and cylinder have no SIMD kernel: lane by lane inside brute force.
#[test]
fn transformed_shapes_fall_back_lane_by_lane_and_match() {
    let mut desc = load("lecture.toml");
    let red = desc.add_material(Material::colored(Color::new(0.9, 0.2, 0.1)));
    desc.objects.push(ObjectDesc {
        name: None,
        shape: Sphere::new(Vec3::ZERO, 0.5).into(),
        transform: Transform::new(glam::Affine3A::from_scale_rotation_translation(
            Vec3::new(1.0, 0.5, 1.5),
            glam::Quat::from_rotation_y(0.4),
            Vec3::new(-1.5, 1.8, -2.0),
        )),
        material: red,
    });
    check("scaled sphere", &desc, 96, 54, LaneKind::Avx2);
}

#[test]
fn frame_camera_rays_are_the_scene_cameras_bit_for_bit() {
    let desc = load("lecture.toml");
    for (w, h) in [(1920, 1080), (37, 11)] {
        let (desc, scene) = scene_at(&desc, w, h);
        let frame = CameraFrame::new(&desc.camera, w, h).unwrap();
        for (i, j) in [(0, 0), (w - 1, h - 1), (w / 3, h / 2)] {
            for (sx, sy) in [(0.5, 0.5), (0.1, 0.9)] {
                assert_eq!(frame.ray(i, j, sx, sy), scene.camera.ray(i, j, sx, sy));
            }
        }
    }
}

#[test]
fn jittered_frames_are_the_camera_rays_at_that_offset() {
    // One pixel looking at a far plane: the normal view is (0.5, 1, 0.5) wherever the sample.
    let mut desc = SceneDesc::default();
    let grey = desc.add_material(Material::colored(Color::splat(0.5)));
    desc.add_object(Plane::new(Vec3::new(0.0, -1.0, 0.0), Vec3::Y), grey);
    desc.camera = CameraDesc {
        position: Vec3::ZERO,
        look_at: Vec3::new(0.0, -1.0, 1.0),
        up: Vec3::Y,
        fov_degrees: 30.0,
    };
    let (desc, scene) = scene_at(&desc, 4, 4);
    let fast = FastRenderer::new(scene);
    let mut frame = Frame::new(desc.camera.clone(), 4, 4);
    frame.view = View::Normals;
    frame.jitter = (0.1, 0.9);
    let mut image = Image::new(4, 4);
    fast.render(&frame, &mut image).unwrap();
    assert!((image.get(2, 2) - Color::new(0.5, 1.0, 0.5)).length() < 1e-6);
    // Depth: the centre ray meets the plane at t = √2 with view distance √2.
    frame.view = View::Depth;
    frame.jitter = (0.0, 0.0);
    fast.render(&frame, &mut image).unwrap();
    assert!(
        (image.get(2, 2).x - 0.5).abs() < 1e-5,
        "{:?}",
        image.get(2, 2)
    );
}

#[test]
fn bad_camera_is_an_error_not_a_panic() {
    let desc = load("lecture.toml");
    let (mut desc, scene) = scene_at(&desc, 16, 9);
    desc.camera.look_at = desc.camera.position;
    let fast = FastRenderer::new(scene);
    let mut image = Image::new(1, 1);
    assert!(
        fast.render(&Frame::new(desc.camera, 16, 9), &mut image)
            .is_err()
    );
}

/// Packets skip primitives outside cones from the eye and from each light. Put the eye
/// inside one primitive's bounding ball, a light inside another's and right beside a
/// third, and objects at the image's edges: culling must change nothing.
#[test]
fn culling_by_cones_changes_nothing_at_awkward_eyes_and_lights() {
    let mut desc = load("lecture.toml");
    let red = desc.add_material(Material::colored(Color::new(0.9, 0.2, 0.1)));
    let mirror = desc.add_material(Material {
        reflection: 0.7,
        ..Material::colored(Color::splat(0.6))
    });
    // A big box the eye sits inside the bounding ball of (but outside the box).
    desc.add_object(
        Cuboid::new(Vec3::new(-0.5, 1.0, -7.0), Vec3::new(0.5, 1.4, -6.0)),
        red,
    );
    // A light inside a cylinder's bounding ball, just above its top cap.
    desc.add_object(
        Cylinder::new(
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 2.0, 0.0),
            0.3,
            true,
        ),
        mirror,
    );
    desc.lights
        .push(Light::point(Vec3::new(2.0, 2.05, 0.0), Color::splat(0.4)));
    // Small spheres hugging the image's corners, far and near.
    for (x, y, z, r) in [
        (-3.9, 3.2, 1.0, 0.3),
        (3.9, 3.2, 1.0, 0.3),
        (-1.9, -0.2, -5.0, 0.05),
        (1.9, -0.2, -5.0, 0.05),
    ] {
        desc.add_object(Sphere::new(Vec3::new(x, y, z), r), mirror);
    }
    let (_, scene) = scene_at(&desc, 8, 8);
    assert!(FastRenderer::new(scene).brute_force());
    for lanes in ALL_LANES {
        check("awkward culling", &desc, 128, 72, lanes);
    }
    // The eye inside a sphere's bounding ball and inside glass: every cone gives up there.
    desc.camera.position = Vec3::new(-0.6, 0.75, -1.0);
    desc.camera.look_at = Vec3::new(1.2, 1.0, 1.5);
    check("eye inside the glass", &desc, 96, 54, LaneKind::Avx2);
}

/// The lane kinds do the same IEEE operations in the same order: their frames agree bit
/// for bit, not just within rounding (each kind this CPU lacks runs as a narrower one).
#[test]
fn every_lane_kind_gives_the_same_bits() {
    let (desc, scene) = scene_at(&load("lecture.toml"), 160, 90);
    let frame = |lanes| {
        let fast = FastRenderer::new(scene.clone()).with_lanes(lanes);
        let mut image = Image::new(1, 1);
        let stats = fast
            .render(&Frame::new(desc.camera.clone(), 160, 90), &mut image)
            .unwrap();
        (image.pixels, rays_only(stats.rays))
    };
    let portable = frame(LaneKind::Portable);
    for lanes in [LaneKind::Avx512, LaneKind::Avx2] {
        let (pixels, rays) = frame(lanes);
        assert_eq!(rays, portable.1, "{lanes:?}: ray counts");
        let same = pixels
            .iter()
            .zip(&portable.0)
            .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits));
        assert!(same, "{lanes:?} differs from the portable lanes");
    }
}

/// The library's `render` (and so `whitted render`) takes the wavefront for every example
/// scene the kernels model, at the scene's own sampler, samples (capped at 4 to keep the
/// test fast) and lens, and gives the reference's image within rounding and its ray
/// counts; a scene they do not model falls back to the very same recursion.
#[test]
fn render_takes_the_wavefront_on_every_example_scene_it_models_and_matches() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("scenes/ exists")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    let mut wavefront = Vec::new();
    for name in &names {
        let mut desc = load(name);
        desc.render.width = 96;
        desc.render.height = 54;
        desc.render.samples = desc.render.samples.min(4);
        let scene = Scene::build(desc).expect("scene builds");
        let fast = render(&scene, &RenderOptions::default());
        let reference = render(&scene, &REFERENCE);
        assert_eq!(reference.path, RenderPath::Reference);
        match whitted::render::fast::why_not(&scene) {
            None => {
                assert_eq!(fast.path, RenderPath::Wavefront, "{name}");
                wavefront.push(name.as_str());
                let (bad, worst) = compare(&reference.image, &fast.image);
                assert!(
                    bad <= 96 * 54 / 500,
                    "{name}: {bad} pixels differ by more than {TOLERANCE} (worst {worst})"
                );
                assert_eq!(
                    rays_only(fast.stats),
                    rays_only(reference.stats),
                    "{name}: ray counts (primary, shadow, reflected, refracted)"
                );
            }
            Some(why) => {
                assert_eq!(fast.path, RenderPath::Fallback(why), "{name}");
                assert_eq!(fast.image, reference.image, "{name}: the same recursion");
                assert_eq!(fast.stats, reference.stats, "{name}");
            }
        }
    }
    // The lecture scene at 4 spp and the thin lens at least; the list grows as the
    // kernels learn more (`render::fast::why_not`).
    for name in [
        "lecture.toml",
        "depth_of_field.toml",
        "mirrors.toml",
        "glass.toml",
    ] {
        assert!(
            wavefront.contains(&name),
            "{name} not on the wavefront: {wavefront:?}"
        );
    }
}

/// The wavefront's image does not depend on the thread count: each strip's pixels and
/// their samples are made from the pixel's coordinates and the seed alone.
#[test]
fn render_on_the_wavefront_is_the_same_bits_on_any_thread_count() {
    for name in ["lecture.toml", "depth_of_field.toml"] {
        let mut desc = load(name);
        desc.render.width = 61;
        desc.render.height = 37;
        desc.render.samples = 3;
        let scene = Scene::build(desc).expect("scene builds");
        let run = |threads| {
            render(
                &scene,
                &RenderOptions {
                    threads: Some(threads),
                    ..Default::default()
                },
            )
        };
        let one = run(1);
        assert_eq!(one.path, RenderPath::Wavefront);
        assert_eq!(one.stats.primary, 61 * 37 * 3);
        for threads in [2, 3] {
            let other = run(threads);
            let same = one
                .image
                .pixels
                .iter()
                .zip(&other.image.pixels)
                .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits));
            assert!(same, "{name}: 1 and {threads} threads differ");
            assert_eq!(rays_only(one.stats), rays_only(other.stats));
        }
    }
}

/// Cancelled before it starts, the wavefront renders nothing and says so.
#[test]
fn a_cancelled_wavefront_render_is_incomplete() {
    let (_, scene) = scene_at(&load("lecture.toml"), 64, 36);
    let cancel = std::sync::atomic::AtomicBool::new(true);
    let out = render(
        &scene,
        &RenderOptions {
            cancel: Some(&cancel),
            ..Default::default()
        },
    );
    assert_eq!(out.path, RenderPath::Wavefront);
    assert!(!out.complete);
    assert_eq!(out.stats.primary, 0);
    assert!(out.image.pixels.iter().all(|p| *p == Color::ZERO));
}

/// The wavefront reports progress in pixels, after each strip of 8 rows: 40 × 20 is
/// strips of 320, 320 and 160 pixels, the last call at all 800.
#[test]
fn wavefront_progress_counts_pixels_by_strips() {
    let (_, scene) = scene_at(&load("lecture.toml"), 40, 20);
    let seen = std::sync::Mutex::new(Vec::new());
    let progress = |done: usize, total: usize| seen.lock().unwrap().push((done, total));
    let out = render(
        &scene,
        &RenderOptions {
            threads: Some(1),
            progress: Some(&progress),
            ..Default::default()
        },
    );
    assert_eq!(out.path, RenderPath::Wavefront);
    let seen = seen.into_inner().unwrap();
    assert_eq!(seen, vec![(320, 800), (640, 800), (800, 800)]);
}

/// A glass box standing flush on a checkered floor.
const FLUSH: &str = r#"
[render]
max_depth = 6
[camera]
position = [0.0, 2.0, -5.0]
look_at = [0.0, 0.5, 0.0]
fov = 40
[materials.glass]
color = [1.0, 1.0, 1.0]
ambient = 0.0
diffuse = 0.0
specular = 0.5
reflection = 0.05
transmission = 0.9
ior = 1.5
[[lights]]
type = "point"
position = [-4.0, 7.0, -5.0]
color = [1, 1, 1]
[[objects]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
material = { pattern = { type = "checker", colors = [[0.95, 0.95, 0.95], [0.1, 0.3, 0.6]], size = 0.5 }, specular = 0.0 }
[[objects]]
type = "box"
min = [-1.0, 0.0, -0.5]
max = [1.0, 1.0, 0.5]
material = "glass"
"#;

/// Coincident surfaces: where the closest hit is the glass and the floor lies within
/// `COINCIDENT` of it, both renderers take the floor (`Scene::intersect`'s rule). Without
/// the rule in the wavefront, 2,384 of 320×180 pixels of this scene differed, by up to 0.085.
#[test]
fn glass_flush_on_the_floor_resolves_as_the_reference() {
    let desc = parse_scene(FLUSH, Path::new("flush.toml")).expect("scene parses");
    for lanes in ALL_LANES {
        check("glass box flush on the floor", &desc, 160, 90, lanes);
    }
}

// ---- every feature on the wavefront ----
//
// Each test renders a scene that uses one feature through `render` twice, on the
// wavefront and with `reference`, and holds them to the same `TOLERANCE` as above (the
// wavefront sums a pixel's ray tree in another order, a few ulps of its radiance, and
// 1e-3 leaves room for the rare pixel whose hit or shadow decision those ulps tip, at
// most 0.2 % of the pixels) and to the same ray counts by kind. Where the feature's
// arithmetic is the reference's own code called lane by lane (light samples, Fresnel,
// Beer–Lambert, transparent shadows, moving objects), the rays are the same bits.

/// `desc` at `width`×`height` and `samples` a pixel, through both paths: they must agree.
fn wavefront_agrees(
    name: &str,
    mut desc: SceneDesc,
    (width, height): (u32, u32),
    samples: u32,
) -> (RenderOutput, RenderOutput) {
    desc.render.width = width;
    desc.render.height = height;
    desc.render.samples = samples;
    let scene = Scene::build(desc).expect("scene builds");
    assert_eq!(whitted::render::fast::why_not(&scene), None, "{name}");
    let fast = render(&scene, &RenderOptions::default());
    let reference = render(&scene, &REFERENCE);
    assert_eq!(fast.path, RenderPath::Wavefront, "{name}");
    let (bad, worst) = compare(&reference.image, &fast.image);
    assert!(
        bad <= (width * height) as usize / 500,
        "{name}: {bad} pixels differ by more than {TOLERANCE} (worst {worst})"
    );
    assert_eq!(
        rays_only(fast.stats),
        rays_only(reference.stats),
        "{name}: ray counts (primary, shadow, reflected, refracted)"
    );
    (fast, reference)
}

/// The mean of an image's channels, to see that a feature changed the picture.
fn mean(image: &Image) -> f32 {
    let sum: f32 = image.pixels.iter().map(|p| p.x + p.y + p.z).sum();
    sum / (3 * image.pixels.len()) as f32
}

#[test]
fn emission_on_the_wavefront_matches() {
    let mut desc = load("lecture.toml");
    let before = {
        let (fast, _) = wavefront_agrees("lecture", desc.clone(), (64, 36), 1);
        mean(&fast.image)
    };
    for m in &mut desc.materials {
        m.emission = Color::new(0.3, 0.1, 0.0);
    }
    let (fast, _) = wavefront_agrees("emissive lecture", desc, (64, 36), 1);
    assert!(mean(&fast.image) > before + 0.05, "emission adds light");
}

#[test]
fn fresnel_absorption_and_transparent_shadows_match() {
    // Exact Fresnel and Schlick's, absorbing glass, transparent shadows (the scene's own).
    let desc = load("fresnel_glass.toml");
    wavefront_agrees("fresnel_glass", desc.clone(), (96, 54), 2);
    // Opaque shadows, and every Fresnel material as Schlick's.
    let mut opaque = desc.clone();
    opaque.render.transparent_shadows = false;
    for m in &mut opaque.materials {
        if m.fresnel != whitted::shading::FresnelMode::Off {
            m.fresnel = whitted::shading::FresnelMode::Schlick;
        }
    }
    wavefront_agrees(
        "fresnel_glass, Schlick, opaque shadows",
        opaque,
        (96, 54),
        1,
    );
    // Nested glass with transparent shadows.
    let mut glass = load("glass.toml");
    glass.render.transparent_shadows = true;
    wavefront_agrees("glass, transparent shadows", glass, (96, 54), 1);
}

#[test]
fn spot_directional_and_area_lights_match() {
    // Three area lights (16 samples each), a spot and a directional light.
    let desc = load("soft_lights.toml");
    wavefront_agrees("soft_lights", desc.clone(), (96, 54), 1);
    // The area lights seen by camera and mirror rays.
    let mut seen = desc;
    for l in &mut seen.extended_lights {
        if let whitted::shading::ExtendedLight::Area(a) = l {
            a.visible = true;
        }
    }
    wavefront_agrees("soft_lights, visible", seen, (96, 54), 2);
}

#[test]
fn filters_match_and_regions_merge_exactly() {
    use whitted::sampling::{Filter, FilterKind};
    // Mitchell of radius 2 over Sobol samples (the scene's own), and a Gaussian.
    let desc = load("antialiasing.toml");
    wavefront_agrees("antialiasing", desc.clone(), (80, 45), 4);
    let mut gauss = load("lecture.toml");
    gauss.render.filter = Filter::new(FilterKind::Gaussian, 1.5);
    let (whole, _) = wavefront_agrees("lecture, gaussian", gauss.clone(), (70, 41), 2);
    // A region is the whole image's pixels bit for bit: the splats from outside it that
    // land inside are traced too.
    gauss.render.width = 70;
    gauss.render.height = 41;
    gauss.render.samples = 2;
    let scene = Scene::build(gauss).expect("scene builds");
    let region = (13, 9, 50, 30);
    let part = whitted::render::render_region(&scene, &RenderOptions::default(), region);
    assert_eq!(part.path, RenderPath::Wavefront);
    for y in 0..21 {
        for x in 0..37 {
            let (a, b) = (part.image.get(x, y), whole.image.get(x + 13, y + 9));
            assert_eq!(
                a.to_array().map(f32::to_bits),
                b.to_array().map(f32::to_bits)
            );
        }
    }
}

#[test]
fn adaptive_sampling_matches_with_the_box_and_a_filter() {
    let desc = load("adaptive.toml");
    let (fast, reference) = wavefront_agrees("adaptive", desc.clone(), (64, 36), 1);
    let (a, b) = (
        fast.adaptive.expect("counts"),
        reference.adaptive.expect("counts"),
    );
    assert_eq!(a, b, "the same squares subdivided");
    assert!(a.traced < a.uniform, "adaptivity saves rays");
    let mut tent = desc;
    tent.render.filter = whitted::sampling::Filter::new(whitted::sampling::FilterKind::Tent, 1.0);
    let (fast, reference) = wavefront_agrees("adaptive, tent", tent, (64, 36), 1);
    assert_eq!(fast.adaptive, reference.adaptive);
}

#[test]
fn moving_objects_and_a_moving_camera_match() {
    // Translating and keyframed objects (the scene's own), and a camera that moves.
    wavefront_agrees("motion_blur", load("motion_blur.toml"), (64, 36), 4);
    wavefront_agrees("camera_motion", load("camera_motion.toml"), (64, 36), 4);
}

/// A smooth mesh with vertex normals, uvs and colours on the floor, under a reflective
/// material so reflected rays meet the floor and the mesh too: the wavefront computes these
/// surfaces in lanes (corners and attributes gathered, the scalar arithmetic in lanes) and
/// must agree with the reference. The sphere is coarse so that the shading normals differ
/// from the facets' and the shadow-terminator offset moves the shadow rays' starts.
#[test]
fn mesh_surfaces_in_lanes_match_the_reference() {
    let (rings, segments) = (9u32, 14u32);
    let mut mesh = whitted::geometry::Mesh::default();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            let n = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            mesh.positions.push(Vec3::new(0.0, 1.0, 0.0) + n);
            mesh.normals.push(n);
            mesh.uvs.push(glam::Vec2::new(
                s as f32 / segments as f32,
                r as f32 / rings as f32,
            ));
            mesh.colors
                .push(Color::new(0.5 + 0.5 * n.x, 0.6, 0.5 - 0.4 * n.y));
        }
    }
    let row = segments + 1;
    for r in 0..rings {
        for s in 0..segments {
            let (a, b) = (r * row + s, (r + 1) * row + s);
            // None with two corners on a pole.
            if r > 0 {
                mesh.triangles.push([a, b, a + 1]);
            }
            if r + 1 < rings {
                mesh.triangles.push([a + 1, b, b + 1]);
            }
        }
    }
    let mut desc = SceneDesc {
        camera: CameraDesc {
            position: Vec3::new(0.5, 2.5, -4.5),
            look_at: Vec3::new(0.0, 0.8, 0.0),
            up: Vec3::Y,
            fov_degrees: 45.0,
        },
        ..SceneDesc::default()
    };
    desc.lights
        .push(Light::point(Vec3::new(3.0, 5.0, -3.0), Color::ONE));
    let shiny = desc.add_material(Material {
        specular: 0.6,
        shininess: 30.0,
        reflection: 0.3,
        ..Material::colored(Color::ONE)
    });
    let floor = desc.add_material(Material {
        reflection: 0.2,
        ..Material::colored(Color::new(0.6, 0.6, 0.6))
    });
    desc.add_object(Plane::new(Vec3::ZERO, Vec3::Y), floor);
    desc.add_mesh(Arc::new(mesh), Some(shiny));
    desc.render.max_depth = 3;
    let (fast, _) = wavefront_agrees("a smooth coloured mesh", desc, (120, 90), 1);
    assert!(fast.stats.reflected > 0, "no reflected rays");
}
