//! Whole renders of tiny scenes whose pixel values were computed by hand, and the
//! renderer's guarantees (determinism across thread counts, example scenes).

use whitted::prelude::*;
use whitted::render::{MediumStack, RayStats, Whitted};

/// A 1×1 image looking down +z from the origin: its single ray is the view axis.
fn one_pixel(max_depth: u32) -> SceneDesc {
    let mut d = SceneDesc::default();
    d.render.width = 1;
    d.render.height = 1;
    d.render.max_depth = max_depth;
    d.camera = CameraDesc {
        position: Vec3::ZERO,
        look_at: Vec3::Z,
        up: Vec3::Y,
        fov_degrees: 30.0,
    };
    d
}

fn pixel(desc: SceneDesc) -> Color {
    let scene = Scene::build(desc).expect("scene builds");
    render(&scene, &RenderOptions::default()).image.get(0, 0)
}

fn close(a: Color, b: Color) -> bool {
    (a - b).abs().max_element() < 1e-5
}

fn matte(color: Color, specular: f32) -> Material {
    Material {
        specular,
        ..Material::colored(color)
    }
}

fn invisible_glass(ior: f32) -> Material {
    Material {
        ambient: 0.0,
        diffuse: 0.0,
        specular: 0.0,
        transmission: 1.0,
        ior,
        ..Material::default()
    }
}

#[test]
fn phong_at_normal_incidence() {
    // Sphere at z = 5, r = 1: hit at (0,0,4), N = -z, light at the eye: N·L = 1, R = N, R·V = 1.
    // I = k_a·O·I_a + I_L (k_d·O·1 + k_s·1) = 0.1·0.5 + (0.9·0.5 + 0.9) = 1.4
    let mut d = one_pixel(0);
    let m = d.add_material(matte(Color::splat(0.5), 0.9));
    d.add_object(Sphere::new(Vec3::new(0.0, 0.0, 5.0), 1.0), m);
    d.lights.push(Light::point(Vec3::ZERO, Color::ONE));
    assert!(close(pixel(d), Color::splat(1.4)));
}

#[test]
fn phong_at_an_angle_with_coloured_light() {
    // Plane z = 4 facing the eye; light at (0, 4, 0): L = normalize(0, 4, -4), N·L = cos 45°.
    // V = -z; R = 2(N·L)N - L = (0, -1, -1)/√2, R·V = 1/√2.
    let mut d = one_pixel(0);
    let m = d.add_material(Material {
        shininess: 2.0,
        specular: 0.5,
        diffuse: 0.8,
        ambient: 0.2,
        ..Material::colored(Color::new(1.0, 0.5, 0.0))
    });
    d.add_object(Plane::new(Vec3::new(0.0, 0.0, 4.0), Vec3::NEG_Z), m);
    d.lights.push(Light::point(
        Vec3::new(0.0, 4.0, 0.0),
        Color::new(1.0, 1.0, 0.5),
    ));
    d.render.ambient = Color::new(0.5, 0.5, 0.5);
    let c = 0.5f32.sqrt();
    let o = Color::new(1.0, 0.5, 0.0);
    let il = Color::new(1.0, 1.0, 0.5);
    let expect = 0.2 * o * 0.5 + il * (0.8 * o * c + Color::splat(0.5 * c * c));
    assert!(close(pixel(d), expect), "{:?} vs {expect:?}", "");
}

#[test]
fn shadowed_points_get_ambient_only() {
    // Floor at z = 4 (facing the eye), a small sphere between it and the light.
    let mut d = one_pixel(0);
    let floor = d.add_material(matte(Color::ONE, 0.0));
    d.add_object(Plane::new(Vec3::new(0.0, 0.0, 4.0), Vec3::NEG_Z), floor);
    d.lights
        .push(Light::point(Vec3::new(0.0, 3.0, 0.0), Color::ONE));
    let lit = pixel(d.clone());
    let blocker = d.add_material(Material::default());
    d.add_object(Sphere::new(Vec3::new(0.0, 1.5, 2.0), 0.2), blocker);
    assert!(close(pixel(d), Color::splat(0.1)));
    assert!(lit.x > 0.5);
}

#[test]
fn light_behind_the_surface_contributes_nothing() {
    let mut d = one_pixel(0);
    let m = d.add_material(matte(Color::ONE, 0.9));
    d.add_object(Plane::new(Vec3::new(0.0, 0.0, 4.0), Vec3::NEG_Z), m);
    d.lights
        .push(Light::point(Vec3::new(0.0, 0.0, 10.0), Color::ONE));
    assert!(close(pixel(d), Color::splat(0.1)));
}

#[test]
fn mirror_returns_weighted_background_and_respects_the_depth_limit() {
    // A perfect mirror with no Phong terms, facing the eye: the ray comes back to the
    // background. I = 0 + k_s · background.
    let mirror = Material {
        ambient: 0.0,
        diffuse: 0.0,
        specular: 0.0,
        reflection: 0.75,
        ..Material::default()
    };
    let bg = Color::new(0.2, 0.4, 0.8);
    let build = |depth| {
        let mut d = one_pixel(depth);
        d.render.background = bg;
        let m = d.add_material(mirror.clone());
        d.add_object(Plane::new(Vec3::new(0.0, 0.0, 4.0), Vec3::NEG_Z), m);
        d
    };
    assert!(close(pixel(build(1)), bg * 0.75));
    // Depth 0: the reflected ray would be depth 1 > max_depth and contributes black.
    assert!(close(pixel(build(0)), Color::ZERO));
}

#[test]
fn two_mirrors_geometric_series_is_cut_at_max_depth() {
    // The eye sits between two parallel mirrors (z = -2 behind, z = 4 ahead) with ambient
    // k_a = 1, O = 1, I_a = 1 and k_s = 0.5: each bounce adds 0.5^k, up to max_depth.
    for max_depth in 0..5u32 {
        let mut d = one_pixel(max_depth);
        let m = d.add_material(Material {
            ambient: 1.0,
            diffuse: 0.0,
            specular: 0.0,
            reflection: 0.5,
            ..Material::default()
        });
        d.add_object(Plane::new(Vec3::new(0.0, 0.0, 4.0), Vec3::NEG_Z), m);
        d.add_object(Plane::new(Vec3::new(0.0, 0.0, -2.0), Vec3::Z), m);
        let expect: f32 = (0..=max_depth).map(|k| 0.5f32.powi(k as i32)).sum();
        assert!(close(pixel(d), Color::splat(expect)), "depth {max_depth}");
    }
}

#[test]
fn glass_passes_the_axis_ray_straight_through() {
    let bg = Color::new(0.3, 0.6, 0.9);
    let mut d = one_pixel(4);
    d.render.background = bg;
    let g = d.add_material(Material {
        transmission: 0.8,
        ..invisible_glass(1.5)
    });
    d.add_object(Sphere::new(Vec3::new(0.0, 0.0, 5.0), 1.0), g);
    // In and out: two refractions, k_t² = 0.64.
    assert!(close(pixel(d), bg * 0.64));
}

#[test]
fn total_internal_reflection_traps_the_ray() {
    // The eye inside a glass sphere (the stack does not know it: leaving uses the sphere's
    // own index). Looking along +z from height y: the incidence angle is asin(y).
    let render_from = |y: f32| {
        let mut d = one_pixel(6);
        d.camera.position = Vec3::new(0.0, y, 0.0);
        d.camera.look_at = Vec3::new(0.0, y, 1.0);
        d.render.background = Color::ONE;
        let g = d.add_material(invisible_glass(1.5));
        d.add_object(Sphere::new(Vec3::ZERO, 1.0), g);
        pixel(d)
    };
    // asin(0.3) = 17° < 41.8°: refracted out to the background, weight k_t = 1.
    assert!(close(render_from(0.3), Color::ONE));
    // asin(0.9) = 64° > 41.8°: every bounce is total internal reflection; the chord keeps
    // its angle, so the ray never leaves and the depth limit ends it in black.
    assert!(close(render_from(0.9), Color::ZERO));
}

#[test]
fn nested_glass_of_equal_index_does_not_bend() {
    // A ball of index 1.5 inside a ball of index 1.5: with the index stack, the inner
    // surfaces separate equal media and change nothing.
    let build = |with_inner: bool| {
        let mut d = SceneDesc::default();
        d.render.width = 24;
        d.render.height = 24;
        d.render.max_depth = 6;
        d.camera.position = Vec3::new(0.0, 0.0, -5.0);
        d.camera.fov_degrees = 40.0;
        let checker = d.add_material(Material {
            ambient: 1.0,
            diffuse: 0.0,
            specular: 0.0,
            pattern: Pattern::new(PatternKind::Checker, [Color::ONE, Color::ZERO], 0.5),
            ..Material::default()
        });
        d.add_object(Plane::new(Vec3::new(0.0, 0.0, 3.0), Vec3::NEG_Z), checker);
        let g = d.add_material(invisible_glass(1.5));
        d.add_object(Sphere::new(Vec3::ZERO, 1.5), g);
        if with_inner {
            let g2 = d.add_material(invisible_glass(1.5));
            d.add_object(Sphere::new(Vec3::new(0.2, 0.1, 0.0), 0.7), g2);
        }
        render(&Scene::build(d).unwrap(), &RenderOptions::default()).image
    };
    let (a, b) = (build(false), build(true));
    let worst = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f32::max);
    // Rays cross the inner surfaces with η = 1, so they continue in (almost) the same
    // line; only rounding differs, which flips at most a checker edge pixel or two.
    let differing = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(p, q)| (**p - **q).abs().max_element() > 1e-3)
        .count();
    assert!(differing <= 3, "{differing} pixels differ (worst {worst})");
}

#[test]
fn same_image_for_any_thread_count() {
    let mut desc = parse_scene(
        include_str!("../scenes/default.toml"),
        "default.toml".as_ref(),
    )
    .unwrap();
    desc.render.width = 64;
    desc.render.height = 36;
    desc.render.samples = 4;
    let scene = Scene::build(desc).unwrap();
    let one = render(
        &scene,
        &RenderOptions {
            threads: Some(1),
            ..Default::default()
        },
    );
    let two = render(
        &scene,
        &RenderOptions {
            threads: Some(2),
            ..Default::default()
        },
    );
    assert!(one.complete && two.complete);
    assert_eq!(one.image, two.image);
    assert_eq!(one.stats, two.stats);
    assert_eq!(one.stats.primary, 64 * 36 * 4);
}

/// Progress is counted in pixels: every call's count grows by whole tiles' pixels (16 × 16,
/// the edge ones clipped), and the last one is the image's 40 × 20 pixels (the scalar
/// recursion's tiles; the wavefront reports whole strips of 8 rows, tests/fast.rs).
#[test]
fn progress_counts_pixels() {
    let mut desc = one_pixel(1);
    desc.render.width = 40;
    desc.render.height = 20;
    let scene = Scene::build(desc).unwrap();
    let seen = std::sync::Mutex::new(Vec::new());
    let progress = |done: usize, total: usize| seen.lock().unwrap().push((done, total));
    let out = render(
        &scene,
        &RenderOptions {
            threads: Some(1),
            progress: Some(&progress),
            reference: true,
            ..Default::default()
        },
    );
    assert!(out.complete);
    let seen = seen.into_inner().unwrap();
    // 3 × 2 tiles: widths 16, 16, 8 and heights 16, 4.
    assert_eq!(seen.len(), 6);
    assert!(seen.iter().all(|&(_, total)| total == 800));
    let mut done: Vec<usize> = seen.iter().map(|s| s.0).collect();
    done.sort_unstable();
    assert_eq!(done.last(), Some(&800));
    let mut steps: Vec<usize> = std::iter::once(done[0])
        .chain(done.windows(2).map(|w| w[1] - w[0]))
        .collect();
    steps.sort_unstable();
    assert_eq!(steps, [32, 64, 64, 128, 256, 256]);
}

#[test]
fn every_example_scene_renders() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let mut desc = load_scene_file(&path).unwrap_or_else(|e| panic!("{e}"));
        desc.render.width = 48;
        desc.render.height = 27;
        desc.render.samples = 1;
        let scene = Scene::build(desc).unwrap();
        let out = render(&scene, &RenderOptions::default());
        let lit = out
            .image
            .pixels
            .iter()
            .filter(|p| p.max_element() > 0.02)
            .count();
        assert!(
            out.image.pixels.iter().all(|p| p.is_finite()),
            "{}",
            path.display()
        );
        assert!(
            lit > out.image.pixels.len() / 2,
            "{} is mostly black",
            path.display()
        );
        count += 1;
    }
    assert!(count >= 3);
}

#[test]
fn samples_average_to_the_pixel_and_count_rays() {
    // 4 stratified samples of a uniform background average to the background.
    let mut d = one_pixel(2);
    d.render.samples = 4;
    d.render.background = Color::new(0.25, 0.5, 1.0);
    let scene = Scene::build(d).unwrap();
    let out = render(&scene, &RenderOptions::default());
    assert!(close(out.image.get(0, 0), Color::new(0.25, 0.5, 1.0)));
    assert_eq!(out.stats.primary, 4);
    // The integrator alone, for a ray that misses.
    let mut stats = RayStats::default();
    let c = Whitted::new(&scene).trace(
        &Ray::new(Vec3::ZERO, Vec3::Z),
        0,
        &MediumStack::default(),
        &mut stats,
    );
    assert!(close(c, Color::new(0.25, 0.5, 1.0)));
}

/// The default scene scaled about the origin by `k` (camera, lights, objects).
fn scaled_default(k: f32) -> Scene {
    let mut desc = parse_scene(
        include_str!("../scenes/default.toml"),
        "default.toml".as_ref(),
    )
    .unwrap();
    desc.render.width = 96;
    desc.render.height = 54;
    desc.render.samples = 1;
    desc.camera.position *= k;
    desc.camera.look_at *= k;
    for l in &mut desc.lights {
        let Light::Point(p) = l;
        p.position *= k;
    }
    let scale = Transform::new(glam::Affine3A::from_scale(Vec3::splat(k))).unwrap();
    for o in &mut desc.objects {
        o.transform = Some(match o.transform {
            None => scale,
            Some(t) => t.then(&scale).unwrap(),
        });
    }
    Scene::build(desc).unwrap()
}

#[test]
fn secondary_rays_are_robust_at_any_scale() {
    // Shadow acne, self-hits and leaks all depend on an epsilon's size relative to the
    // scene; with ULP-based spawning the same scene at 1e-3 and 1e4 gives the same image.
    let reference = render(&scaled_default(1.0), &RenderOptions::default()).image;
    for k in [1e-3f32, 1e4] {
        let img = render(&scaled_default(k), &RenderOptions::default()).image;
        let differing = reference
            .pixels
            .iter()
            .zip(&img.pixels)
            .filter(|(a, b)| (**a - **b).abs().max_element() > 0.02)
            .count();
        // Rounding moves a few silhouette or checker-edge pixels; acne would darken
        // whole regions.
        assert!(
            differing * 100 < reference.pixels.len(),
            "scale {k}: {differing} pixels differ"
        );
    }
}

#[test]
fn thin_walls_block_light() {
    // A 1e-4 thick slab between the light and the floor shadows it: no light leaks.
    let mut d = one_pixel(0);
    let floor = d.add_material(matte(Color::ONE, 0.0));
    d.add_object(Plane::new(Vec3::new(0.0, 0.0, 4.0), Vec3::NEG_Z), floor);
    d.lights
        .push(Light::point(Vec3::new(0.0, 0.0, 1.0), Color::ONE));
    let wall = d.add_material(Material::default());
    d.add_object(
        Cuboid::new(Vec3::new(-1.0, -1.0, 2.0), Vec3::new(1.0, 1.0, 2.0001)),
        wall,
    );
    // The eye sits in front of the wall, so move it behind: look at the floor from the side.
    d.camera.position = Vec3::new(0.0, 0.0, 3.0);
    d.camera.look_at = Vec3::new(0.0, 0.0, 4.0);
    assert!(close(pixel(d), Color::splat(0.1)));
}

#[test]
fn cancelled_render_keeps_what_it_has() {
    let scene = scaled_default(1.0);
    let cancel = std::sync::atomic::AtomicBool::new(true);
    let out = render(
        &scene,
        &RenderOptions {
            cancel: Some(&cancel),
            ..Default::default()
        },
    );
    assert!(!out.complete);
    assert_eq!(out.image.pixels.len(), 96 * 54);
}
