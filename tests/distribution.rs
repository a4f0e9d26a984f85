//! Distribution ray tracing, checked by statistics and geometry rather than by eye:
//! anti-aliasing error rates, reconstruction filters across tile edges, adaptive
//! supersampling, the thin-lens blur radius, the motion-blur streak length, area-light
//! penumbrae, Fresnel and Beer–Lambert — each against the formula it should obey.

use glam::Quat;
use std::sync::Arc;
use whitted::camera::CameraOptics;
use whitted::geometry::Mesh;
use whitted::math::{Keyframe, Motion};
use whitted::prelude::*;
use whitted::render::integrator::MediumStack;
use whitted::render::renderer::render_pixel;
use whitted::render::{RayStats, Whitted};
use whitted::sampling::filter::{Filter, FilterKind};
use whitted::sampling::sampler::SamplerKind;
use whitted::scene::{MeshObjectDesc, MovingObjectDesc};
use whitted::shading::{AreaLight, AreaShape, ExtendedLight, Falloff, FresnelMode};

/// Radiance exactly 1 wherever it is seen: ambient only, white, under white ambient light.
fn glowing() -> Material {
    Material {
        ambient: 1.0,
        diffuse: 0.0,
        specular: 0.0,
        ..Material::colored(Color::ONE)
    }
}

fn camera(position: Vec3, look_at: Vec3, fov: f32) -> CameraDesc {
    CameraDesc {
        position,
        look_at,
        up: Vec3::Y,
        fov_degrees: fov,
    }
}

// ---------------------------------------------------------------------------------------
// Anti-aliasing

/// A one-pixel image whose pixel a straight edge (at 30°, through its centre) half covers.
fn half_covered(sampler: SamplerKind) -> Scene {
    let mut d = SceneDesc::default();
    d.render.width = 1;
    d.render.height = 1;
    d.render.sampler = sampler;
    d.camera = camera(Vec3::ZERO, Vec3::Z, 10.0);
    let m = d.add_material(glowing());
    let (c, s) = (30f32.to_radians().cos(), 30f32.to_radians().sin());
    let along = Vec3::new(c, s, 0.0) * 100.0;
    let side = Vec3::new(-s, c, 0.0) * 100.0;
    let at = Vec3::new(0.0, 0.0, 10.0);
    d.add_object(Triangle::new([at - along, at + along, at + side], None), m);
    Scene::build(d).unwrap()
}

/// RMS error of the pixel against the true coverage 0.5 over `seeds` seeds, and the mean.
fn coverage_error(scene: &mut Scene, n: u32, seeds: u64) -> (f64, f64) {
    scene.settings.samples = n;
    let (mut sq, mut sum) = (0.0, 0.0);
    for seed in 0..seeds {
        scene.settings.seed = seed;
        let integrator = Whitted::new(scene);
        let v = render_pixel(scene, &integrator, 0, 0, &mut RayStats::default()).x as f64;
        sq += (v - 0.5).powi(2);
        sum += v;
    }
    ((sq / seeds as f64).sqrt(), sum / seeds as f64)
}

#[test]
fn half_covered_pixel_converges_to_one_half_faster_than_random() {
    const SEEDS: u64 = 300;
    for sampler in [
        SamplerKind::Stratified,
        SamplerKind::Sobol,
        SamplerKind::Halton,
    ] {
        let mut scene = half_covered(sampler);
        let mut errors = Vec::new();
        for n in [16u32, 64, 256] {
            let (rms, mean) = coverage_error(&mut scene, n, SEEDS);
            // Independent uniform samples: RMS error √(p(1−p)/N) = 0.5/√N.
            let random = 0.5 / (n as f64).sqrt();
            assert!((mean - 0.5).abs() < 3.0 * random / (SEEDS as f64).sqrt() + 1e-3);
            assert!(
                rms < 0.6 * random,
                "{sampler:?} N {n}: rms {rms} vs random {random}"
            );
            errors.push(rms);
        }
        // An edge crosses ~√N strata, each off by at most 1/N: error ∝ N^(−3/4), against
        // N^(−1/2) for random samples. Over a 16× increase: ≤ 16^(−0.65) ≈ 0.165 (random: 0.25).
        let ratio = errors[2] / errors[0];
        assert!(
            ratio < 0.165,
            "{sampler:?}: error ratio {ratio} ({errors:?})"
        );
    }
}

/// The default scene, small, with a filter.
fn filtered_default(kind: FilterKind, samples: u32) -> Scene {
    let mut d = parse_scene(
        whitted::scene::default_scene_toml(),
        std::path::Path::new("default.toml"),
    )
    .unwrap();
    d.render.width = 37;
    d.render.height = 21;
    d.render.samples = samples;
    d.render.filter = Filter::new(kind, kind.default_radius());
    Scene::build(d).unwrap()
}

#[test]
fn filtered_images_do_not_depend_on_tiles_or_threads() {
    for kind in [FilterKind::Tent, FilterKind::Mitchell, FilterKind::Gaussian] {
        let scene = filtered_default(kind, 4);
        let a = render(
            &scene,
            &RenderOptions {
                threads: Some(1),
                ..Default::default()
            },
        );
        let b = render(
            &scene,
            &RenderOptions {
                threads: Some(3),
                tile: Some(5),
                ..Default::default()
            },
        );
        let c = render(
            &scene,
            &RenderOptions {
                threads: Some(2),
                tile: Some(64),
                ..Default::default()
            },
        );
        assert_eq!(a.image, b.image, "{kind:?}: tiles of 16 and of 5");
        assert_eq!(a.image, c.image, "{kind:?}: tiles of 16 and one tile");
        assert_eq!(a.stats.primary, 37 * 21 * 4);
        // And it is a filtered image, not the box one.
        let plain = render(
            &filtered_default(FilterKind::Box, 4),
            &RenderOptions::default(),
        );
        assert_ne!(a.image, plain.image, "{kind:?}");
    }
}

#[test]
fn a_constant_image_stays_constant_to_the_edges() {
    for kind in [
        FilterKind::Box,
        FilterKind::Tent,
        FilterKind::Gaussian,
        FilterKind::Mitchell,
    ] {
        let mut d = SceneDesc::default();
        d.render.width = 23;
        d.render.height = 19;
        d.render.samples = 3;
        d.render.background = Color::new(0.25, 0.5, 1.0);
        d.render.filter = Filter::new(kind, kind.default_radius() * 1.3);
        let out = render(&Scene::build(d).unwrap(), &RenderOptions::default());
        for p in &out.image.pixels {
            assert!(
                (*p - Color::new(0.25, 0.5, 1.0)).abs().max_element() < 1e-6,
                "{kind:?}: {p}"
            );
        }
    }
}

#[test]
fn a_tent_filter_blends_pixel_centres_by_hand_computed_weights() {
    // One sample per pixel, at the centre; a tent of radius 2 weighs the neighbours'
    // centres (1 pixel away) by ½ and those 2 away by 0. The left half of a 4×1 image
    // sees a glowing wall (1), the right half the background (0).
    let mut d = SceneDesc::default();
    d.render.width = 4;
    d.render.height = 1;
    d.render.filter = Filter::new(FilterKind::Tent, 2.0);
    d.camera = camera(Vec3::ZERO, Vec3::Z, 10.0);
    let m = d.add_material(glowing());
    // Right-handed with +y up looking along +z: +x is on the left of the image.
    d.add_object(
        Cuboid::new(Vec3::new(0.0, -10.0, 5.0), Vec3::new(10.0, 10.0, 6.0)),
        m,
    );
    let out = render(&Scene::build(d).unwrap(), &RenderOptions::default());
    let v: Vec<f32> = out.image.pixels.iter().map(|p| p.x).collect();
    // Pixel 0: (1·1 + ½·1)/(1 + ½); 1: (½·1 + 1·1 + ½·0)/2; 2: (½·1 + 0 + ½·0)/2; 3: 0.
    let expect = [1.0, 0.75, 0.25, 0.0];
    for (k, (a, b)) in v.iter().zip(expect).enumerate() {
        assert!((a - b).abs() < 1e-6, "pixel {k}: {a} vs {b}");
    }
}

// ---------------------------------------------------------------------------------------
// Adaptive supersampling

#[test]
fn adaptive_sampling_traces_only_corners_where_nothing_changes() {
    let mut d = SceneDesc::default();
    d.render.width = 32;
    d.render.height = 32;
    d.render.background = Color::splat(0.5);
    d.render.adaptive = Some(whitted::sampling::Adaptive {
        threshold: 0.01,
        max_depth: 3,
    });
    let out = render(&Scene::build(d).unwrap(), &RenderOptions::default());
    let a = out.adaptive.unwrap();
    // Four 16×16 tiles, each tracing its 17×17 pixel corners and nothing more.
    assert_eq!(a.traced, 4 * 17 * 17);
    assert_eq!(out.stats.primary, a.traced);
    // Subdividing everything: corners plus 9×9 − 4 fine points per pixel.
    assert_eq!(a.uniform, 4 * 17 * 17 + 32 * 32 * 77);
    assert!(out.image.pixels.iter().all(|p| *p == Color::splat(0.5)));
}

#[test]
fn adaptive_sampling_antialiases_edges_for_a_fraction_of_the_rays() {
    let mut d = parse_scene(
        whitted::scene::default_scene_toml(),
        std::path::Path::new("default.toml"),
    )
    .unwrap();
    d.render.width = 48;
    d.render.height = 27;
    d.render.samples = 64;
    let reference = render(&Scene::build(d.clone()).unwrap(), &RenderOptions::default());
    d.render.samples = 1;
    let one = render(&Scene::build(d.clone()).unwrap(), &RenderOptions::default());
    d.render.adaptive = Some(whitted::sampling::Adaptive {
        threshold: 0.05,
        max_depth: 3,
    });
    let adaptive = render(&Scene::build(d).unwrap(), &RenderOptions::default());
    let err = |img: &Image| {
        img.pixels
            .iter()
            .zip(&reference.image.pixels)
            .map(|(a, b)| (*a - *b).abs().max_element() as f64)
            .sum::<f64>()
            / img.pixels.len() as f64
    };
    let (e1, ea) = (err(&one.image), err(&adaptive.image));
    let counts = adaptive.adaptive.unwrap();
    assert!(ea < 0.5 * e1, "adaptive error {ea} vs one sample {e1}");
    assert!(counts.traced * 2 < counts.uniform, "{counts:?}");
    // Fewer rays than the 64-sample reference too (at this tiny size most pixels hold an
    // edge: 38782 rays, 30 a pixel).
    assert!(counts.traced < reference.stats.primary / 2, "{counts:?}");
}

/// A 4×1 image whose left part, up to x = 2.3 pixels, sees a glowing wall (1) and the
/// rest the background (0), sampled adaptively to depth 1 (a pixel splits into four).
fn adaptive_edge(filter: Filter) -> Scene {
    let mut d = SceneDesc::default();
    d.render.width = 4;
    d.render.height = 1;
    d.render.filter = filter;
    d.render.adaptive = Some(whitted::sampling::Adaptive {
        threshold: 0.1,
        max_depth: 1,
    });
    let fov = 10f32;
    d.camera = camera(Vec3::ZERO, Vec3::Z, fov);
    let m = d.add_material(glowing());
    // Image x ↦ u = 2x/4 − 1; at depth z the world x is −u·tan(fov/2)·4·z (+x is on the
    // left), so x < 2.3 is world x > −0.15·4·tan(fov/2)·z.
    let z = 10.0;
    let edge = -0.15 * 4.0 * (fov.to_radians() * 0.5).tan() * z;
    d.add_object(
        Triangle::new(
            [
                Vec3::new(edge, -100.0, z),
                Vec3::new(edge, 100.0, z),
                Vec3::new(200.0, 0.0, z),
            ],
            None,
        ),
        m,
    );
    Scene::build(d).unwrap()
}

#[test]
fn adaptive_squares_are_splatted_through_the_filter_by_hand_computed_weights() {
    // Pixels 0, 1 (corners all 1) and 3 (all 0) stay whole: one square each, at the pixel
    // centre, area 1. Pixel 2's corners differ (1 at x = 2, 0 at x = 3): its four squares
    // (area ¼, centres x = 2.25, 2.75 and y = 0.25, 0.75) are 1-and-0 (mean ½) on the left
    // and 0 on the right. A tent of radius 1 weighs a square by (1 − |dx|)(1 − |dy|)·area:
    // pixel 1 (centre 1.5): (1 + 2·¼·¾·¼·½) / (1 + 2·¼·¾·¼) = 1.046875 / 1.09375;
    // pixel 2: (2·¾·¾·¼·½) / (4·¾·¾·¼) = ¼; pixel 0: 1 (its neighbour's centre is 1 away);
    // pixel 3: 0.
    let tent = adaptive_edge(Filter::new(FilterKind::Tent, 1.0));
    let out = render(&tent, &RenderOptions::default());
    let v: Vec<f32> = out.image.pixels.iter().map(|p| p.x).collect();
    let expect = [1.0, 1.046875 / 1.09375, 0.25, 0.0];
    for (k, (a, b)) in v.iter().zip(expect).enumerate() {
        assert!((a - b).abs() < 1e-6, "pixel {k}: {a} vs {b}");
    }
    // Corners 5 × 2, plus pixel 2's 5 new ones; against 4 pixels × 5 at full depth.
    let counts = out.adaptive.expect("adaptive counts with a filter");
    assert_eq!((counts.traced, counts.uniform), (15, 30));
    // The box of radius ½ through the same splat path (a hair wider, so the renderer
    // splats) is the plain adaptive average: pixel 2 = mean of its squares = ¼.
    let plain = render(&adaptive_edge(Filter::default()), &RenderOptions::default());
    let boxed = render(
        &adaptive_edge(Filter::new(FilterKind::Box, 0.5001)),
        &RenderOptions::default(),
    );
    let plain: Vec<f32> = plain.image.pixels.iter().map(|p| p.x).collect();
    assert_eq!(plain, [1.0, 1.0, 0.25, 0.0]);
    for (a, b) in boxed.image.pixels.iter().zip(&plain) {
        assert!((a.x - b).abs() < 1e-6, "{} vs {b}", a.x);
    }
}

#[test]
fn filtered_adaptive_images_do_not_depend_on_tiles_or_threads() {
    let mut d = parse_scene(
        whitted::scene::default_scene_toml(),
        std::path::Path::new("default.toml"),
    )
    .unwrap();
    d.render.width = 40;
    d.render.height = 23;
    d.render.filter = Filter::new(FilterKind::Mitchell, 2.0);
    d.render.adaptive = Some(whitted::sampling::Adaptive {
        threshold: 0.05,
        max_depth: 2,
    });
    let scene = Scene::build(d).unwrap();
    let bits = |tile: u32, threads: usize| {
        let o = RenderOptions {
            tile: Some(tile),
            threads: Some(threads),
            ..RenderOptions::default()
        };
        let out = render(&scene, &o);
        let px: Vec<[u32; 3]> = out
            .image
            .pixels
            .iter()
            .map(|p| p.to_array().map(f32::to_bits))
            .collect();
        (px, out.adaptive.unwrap())
    };
    let (a, ca) = bits(16, 1);
    let (b, cb) = bits(3, 2);
    let (c, cc) = bits(7, 3);
    assert!(a == b && b == c, "the image depends on the tiling");
    // Tiles trace their own corners, so only the pixels' rays agree, not the totals.
    assert!(ca.traced > 0 && cb.traced >= ca.traced && cc.traced >= ca.traced);
    // And the filter did something: not the plain adaptive image.
    let mut plain = scene.clone();
    plain.settings.filter = Filter::default();
    let p = render(&plain, &RenderOptions::default()).image;
    let differ = a
        .iter()
        .zip(&p.pixels)
        .filter(|(x, y)| **x != y.to_array().map(f32::to_bits))
        .count();
    assert!(
        differ > a.len() / 4,
        "{differ} of {} pixels filtered",
        a.len()
    );
}

// ---------------------------------------------------------------------------------------
// Depth of field

/// Intensity-weighted second moment of an image around its centroid, in pixels².
fn second_moment(img: &Image) -> f64 {
    let (mut w, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for y in 0..img.height {
        for x in 0..img.width {
            let v = img.get(x, y).x as f64;
            w += v;
            cx += v * (x as f64 + 0.5);
            cy += v * (y as f64 + 0.5);
        }
    }
    let (cx, cy) = (cx / w, cy / w);
    let mut m = 0.0;
    for y in 0..img.height {
        for x in 0..img.width {
            let v = img.get(x, y).x as f64;
            m += v * ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2));
        }
    }
    m / w
}

#[test]
fn thin_lens_blur_radius_matches_the_formula_and_the_focus_plane_is_sharp() {
    const SIZE: u32 = 64;
    const FOV: f32 = 30.0;
    const FOCUS: f32 = 10.0;
    const APERTURE: f32 = 0.5;
    let render_at = |z: f32, rho: f32, aperture: f32| {
        let mut d = SceneDesc::default();
        d.render.width = SIZE;
        d.render.height = SIZE;
        d.render.samples = 64;
        d.camera = camera(Vec3::ZERO, Vec3::Z, FOV);
        d.optics = CameraOptics {
            aperture,
            focus_distance: Some(FOCUS),
            ..CameraOptics::default()
        };
        let m = d.add_material(glowing());
        d.add_object(Sphere::new(Vec3::new(0.0, 0.0, z), rho), m);
        render(&Scene::build(d).unwrap(), &RenderOptions::default()).image
    };
    let px_per_tan = (SIZE as f64 / 2.0) / (FOV as f64 / 2.0).to_radians().tan();
    // The sharp image of a sphere is a disk of radius tan(asin(ρ/z)); its second moment
    // r²/2, plus 1/6 for the pixel's own area.
    let sharp = |z: f64, rho: f64| (rho / z).asin().tan() * px_per_tan;
    for (z, rho) in [(10.0f32, 0.2f32), (5.0, 0.1), (20.0, 0.4)] {
        let (zf, rf) = (z as f64, rho as f64);
        let pin = second_moment(&render_at(z, rho, 0.0));
        let lens = second_moment(&render_at(z, rho, APERTURE));
        let r_s = sharp(zf, rf);
        assert!(
            ((pin - 1.0 / 6.0) / (r_s * r_s / 2.0) - 1.0).abs() < 0.05,
            "pinhole moment {pin} for r {r_s}"
        );
        // The thin lens spreads a point at depth z over a disk of radius
        // A·|z − F|/(z·F) (tan units); moments of convolved disks add.
        let b = APERTURE as f64 * (zf - FOCUS as f64).abs() / (zf * FOCUS as f64) * px_per_tan;
        let measured_b = (2.0 * (lens - pin)).max(0.0).sqrt();
        if b == 0.0 {
            assert!(
                measured_b < 0.3,
                "in focus at z = {z}: blur {measured_b} px"
            );
        } else {
            assert!(
                (measured_b / b - 1.0).abs() < 0.06,
                "z = {z}: blur radius {measured_b} px, thin-lens formula {b} px"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------
// Motion blur

#[test]
fn moving_sphere_streak_length_is_velocity_times_shutter() {
    const W: u32 = 256;
    const D: f32 = 20.0;
    const RHO: f32 = 0.5;
    for (speed, shutter) in [
        (4.0f32, [0.0f32, 0.5f32]),
        (1.0, [1.0, 4.0]),
        (0.0, [0.0, 1.0]),
    ] {
        let length = speed * (shutter[1] - shutter[0]);
        let mut d = SceneDesc::default();
        d.render.width = W;
        d.render.height = 1;
        d.render.samples = 64;
        // A one-pixel-high strip through the sphere's centre, 6 world units wide at D.
        let tan_h = 3.0 / D / W as f32;
        d.camera = camera(
            Vec3::new(0.0, 0.0, -D),
            Vec3::ZERO,
            2.0 * tan_h.atan().to_degrees(),
        );
        d.optics = CameraOptics {
            shutter,
            ..CameraOptics::default()
        };
        let m = d.add_material(glowing());
        // Centred on the origin halfway through the shutter.
        let mid = 0.5 * (shutter[0] + shutter[1]);
        let start = Vec3::new(-speed * mid, 0.0, 0.0);
        d.moving.push(MovingObjectDesc {
            object: ObjectDesc {
                name: None,
                shape: Sphere::new(start, RHO).into(),
                transform: None,
                material: m,
            },
            motion: Motion::Velocity(Vec3::new(speed, 0.0, 0.0)),
        });
        let img = render(&Scene::build(d).unwrap(), &RenderOptions::default()).image;
        // The profile along the strip (tan units) is the sphere's chord [−r, r] swept over
        // the motion [0, L/D]: variances of the two uniform widths add.
        let (mut w, mut mean, mut sq) = (0.0f64, 0.0, 0.0);
        for x in 0..W {
            let u = (2.0 * (x as f64 + 0.5) / W as f64 - 1.0) * tan_h as f64 * W as f64;
            let v = img.get(x, 0).x as f64;
            w += v;
            mean += v * u;
            sq += v * u * u;
        }
        let var = sq / w - (mean / w).powi(2);
        let r = RHO as f64 / ((D * D - RHO * RHO) as f64).sqrt();
        let measured = D as f64 * (12.0 * var - 4.0 * r * r).max(0.0).sqrt();
        assert!(
            (measured - length as f64).abs() < 0.03 * length as f64 + 0.05,
            "speed {speed}, shutter {shutter:?}: streak {measured}, expected {length}"
        );
        // Every part of the streak is covered for the same total time: brightness integral
        // = the chord, whatever the speed.
        let chord_px = r / tan_h as f64; // pixels are 2·tan_h wide
        assert!((w / chord_px - 1.0).abs() < 0.03, "{w} vs {chord_px}");
    }
}

#[test]
fn a_rolling_camera_draws_a_point_s_streak_along_its_arc() {
    // The camera at the origin looks along +z and rolls a quarter turn about its view axis
    // over the shutter. A small glowing sphere off the axis then streaks along a quarter
    // circle about the image centre: at shutter fraction f it is where the camera turned
    // by f·90° sees it.
    const W: u32 = 96;
    let fov = 60f32;
    let tan_half = (fov.to_radians() * 0.5).tan();
    let (centre, rho) = (Vec3::new(2.0, 1.5, 10.0), 0.12f32);
    let turn = std::f32::consts::FRAC_PI_2;
    let mut d = SceneDesc::default();
    d.render.width = W;
    d.render.height = W;
    d.render.samples = 64;
    d.camera = camera(Vec3::ZERO, Vec3::Z, fov);
    d.optics.rotation = Some(glam::Quat::from_rotation_z(turn));
    let m = d.add_material(glowing());
    d.add_object(Sphere::new(centre, rho), m);
    let scene = Scene::build(d).unwrap();
    assert!(scene.has_motion());
    let img = render(&scene, &RenderOptions::default()).image;
    // Where the sphere's centre is seen at fraction f: the camera frame turned by f·turn
    // sees the point turned back; right = forward × up = −x, up' = +y.
    let seen = |f: f32| {
        let p = glam::Quat::from_rotation_z(f * turn).inverse() * centre;
        let (u, v) = (-p.x / p.z / tan_half, p.y / p.z / tan_half);
        glam::Vec2::new((u + 1.0) * 0.5 * W as f32, (1.0 - v) * 0.5 * W as f32)
    };
    let arc: Vec<glam::Vec2> = (0..=2000).map(|k| seen(k as f32 / 2000.0)).collect();
    let scale = 0.5 * W as f32 / tan_half; // pixels per tan unit
    let dist = centre.length();
    let cos_a = centre.z / dist;
    let r_px = rho / dist / cos_a.powi(2) * scale; // the image's larger (radial) semi-axis
    let mut lit_sum = 0.0f64;
    for y in 0..W {
        for x in 0..W {
            let v = img.get(x, y).x;
            lit_sum += v as f64;
            if v > 0.0 {
                let c = glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let near = arc.iter().map(|a| a.distance(c)).fold(f32::MAX, f32::min);
                assert!(
                    near <= r_px + 0.75,
                    "pixel ({x}, {y}) lit {near} px off the arc"
                );
            }
        }
    }
    for k in 1..8 {
        let p = seen(k as f32 / 8.0);
        let v = img.get(p.x as u32, p.y as u32).x;
        assert!(v > 0.0, "the arc at {k}/8 ({p}) is dark");
    }
    // A chord (as a translating camera would draw) is not the arc: its middle is dark.
    let (a, b) = (seen(0.0), seen(1.0));
    let mid = (a + b) * 0.5;
    assert!(mid.distance(seen(0.5)) > 4.0 * r_px);
    assert_eq!(img.get(mid.x as u32, mid.y as u32).x, 0.0);
    // The sphere keeps its distance from the axis, so its image keeps its area: the streak
    // holds π·(ρ/d)²/cos³α tan units² of brightness in all (α: its angle off the axis).
    let area = std::f64::consts::PI * ((rho / dist) as f64).powi(2) / (cos_a as f64).powi(3)
        * (scale as f64).powi(2);
    assert!((lit_sum / area - 1.0).abs() < 0.03, "{lit_sum} vs {area}");
}

#[test]
fn moving_objects_are_hit_where_their_time_puts_them() {
    // A ray at time t hits the sphere moved by v·t; bounds over the shutter do not clip it.
    let mut d = SceneDesc::default();
    let m = d.add_material(Material::default());
    d.optics.shutter = [0.0, 2.0];
    d.moving.push(MovingObjectDesc {
        object: ObjectDesc {
            name: None,
            shape: Sphere::new(Vec3::ZERO, 1.0).into(),
            transform: None,
            material: m,
        },
        motion: Motion::Velocity(Vec3::new(3.0, 0.0, 0.0)),
    });
    let scene = Scene::build(d).unwrap();
    let mut stats = Default::default();
    for (time, x, hit) in [
        (0.0, 0.0, true),
        (1.0, 3.0, true),
        (2.0, 6.0, true),
        (2.0, 0.0, false),
    ] {
        let ray = Ray {
            origin: Vec3::new(x, 0.0, -5.0),
            dir: Vec3::Z,
            time,
        };
        let h = scene.intersect(&ray, f32::INFINITY, &mut stats);
        assert_eq!(h.is_some(), hit, "time {time}, x {x}");
        if let Some(h) = h {
            assert!((h.t - 4.0).abs() < 1e-5);
            assert!((h.normal - Vec3::NEG_Z).length() < 1e-5);
            assert!(scene.occluded(&ray, 10.0, &mut stats));
        }
    }
}

/// A cube of side `2a` centred on the origin as a triangle mesh (12 triangles, outward).
fn cube_mesh(a: f32) -> Mesh {
    let mut m = Mesh::default();
    for k in 0..8u32 {
        let s = |bit: u32| if k & bit != 0 { a } else { -a };
        m.positions.push(Vec3::new(s(1), s(2), s(4)));
    }
    // Each face as a quad (corner indices, counter-clockwise from outside).
    for q in [
        [0, 2, 3, 1], // z = −a
        [4, 5, 7, 6], // z = +a
        [0, 1, 5, 4], // y = −a
        [2, 6, 7, 3], // y = +a
        [0, 4, 6, 2], // x = −a
        [1, 3, 7, 5], // x = +a
    ] {
        m.triangles.push([q[0], q[1], q[2]]);
        m.triangles.push([q[0], q[2], q[3]]);
    }
    m
}

/// The same glowing cube moving by `motion` after `transform`, as a mesh (`mesh = true`)
/// or as an analytic box, seen by `camera` over `shutter`.
fn moving_cube(
    mesh: bool,
    (w, h, samples): (u32, u32, u32),
    camera: CameraDesc,
    shutter: [f32; 2],
    transform: Transform,
    motion: Motion,
) -> Image {
    const A: f32 = 1.0;
    let mut d = SceneDesc::default();
    d.render.width = w;
    d.render.height = h;
    d.render.samples = samples;
    d.camera = camera;
    d.optics.shutter = shutter;
    let m = d.add_material(glowing());
    if mesh {
        d.meshes.push(MeshObjectDesc {
            name: None,
            mesh: Arc::new(cube_mesh(A)),
            transform: Some(transform),
            material: Some(m),
            shared: false,
            motion: Some(motion),
        });
    } else {
        d.moving.push(MovingObjectDesc {
            object: ObjectDesc {
                name: None,
                shape: Cuboid::new(Vec3::splat(-A), Vec3::splat(A)).into(),
                transform: Some(transform),
                material: m,
            },
            motion,
        });
    }
    let scene = Scene::build(d).unwrap();
    assert_eq!(scene.moving().len(), 1, "the cube is one moving item");
    render(&scene, &RenderOptions::default()).image
}

#[test]
fn a_moving_mesh_cube_streaks_like_a_moving_box() {
    // Translation: a cube of side 2 moving along x by L = 1.5 over the shutter [0.5, 1.5],
    // centred on the axis halfway. Seen from z = −D, the strip through its centre is lit
    // from (c0 − a)/(D − a) to (c1 + a)/(D − a) (front corners; c0, c1 = ∓L/2) and fully
    // lit, at every time, from (c1 − a)/(D − a) to (c0 + a)/(D − a).
    const W: u32 = 128;
    const D: f32 = 10.0;
    let (a, l) = (1.0f32, 1.5f32);
    let tan_h = 0.4f32; // the strip spans ±0.4 in tan units
    let cam = camera(
        Vec3::new(0.0, 0.0, -D),
        Vec3::ZERO,
        2.0 * (tan_h / W as f32).atan().to_degrees(),
    );
    let v = Vec3::new(l, 0.0, 0.0);
    let start = Transform::translate(-v);
    let images: Vec<Image> = [true, false]
        .map(|mesh| {
            moving_cube(
                mesh,
                (W, 1, 64),
                cam.clone(),
                [0.5, 1.5],
                start,
                Motion::Velocity(v),
            )
        })
        .into();
    let px = |u: f32| (u / tan_h + 1.0) * 0.5 * W as f32; // tan → pixel coordinate
    let (lit0, lit1) = (px((-l / 2.0 - a) / (D - a)), px((l / 2.0 + a) / (D - a)));
    let (full0, full1) = (px((l / 2.0 - a) / (D - a)), px((a - l / 2.0) / (D - a)));
    for img in &images {
        for x in 0..W {
            let (c, v) = (x as f32 + 0.5, img.get(x, 0).x);
            if c < lit0 - 1.0 || c > lit1 + 1.0 {
                assert_eq!(v, 0.0, "pixel {x} outside the streak");
            }
            if c > full0 + 1.0 && c < full1 - 1.0 {
                assert_eq!(v, 1.0, "pixel {x} covered all the time");
            }
            if c > lit0 + 1.0 && c < full0 - 1.0 {
                // Ramp: covered for the fraction of the shutter the left edge is past it.
                assert!(v > 0.0 && v < 1.0, "pixel {x}: {v}");
            }
        }
    }
    assert_eq!(images[0].pixels, images[1].pixels, "mesh and box strips");

    // Keyframes with rotation and scale, seen whole: the images agree ray for ray except
    // where a ray grazes an edge (rounding differs between triangles and slabs).
    let keys = Motion::keyframes(vec![
        Keyframe {
            time: 0.0,
            translate: Vec3::new(-1.0, 0.0, 0.0),
            rotate: Quat::IDENTITY,
            scale: Vec3::ONE,
        },
        Keyframe {
            time: 1.0,
            translate: Vec3::new(1.0, 0.5, 0.0),
            rotate: Quat::from_rotation_y(1.2) * Quat::from_rotation_x(0.5),
            scale: Vec3::new(0.6, 1.2, 1.0),
        },
    ])
    .unwrap();
    let cam = camera(Vec3::new(0.0, 0.0, -8.0), Vec3::ZERO, 40.0);
    let tilt = Transform::new(glam::Affine3A::from_rotation_z(0.3)).unwrap();
    let [mesh, boxed] = [true, false].map(|mesh| {
        moving_cube(
            mesh,
            (48, 48, 16),
            cam.clone(),
            [0.0, 1.0],
            tilt,
            keys.clone(),
        )
    });
    let diff: Vec<f32> = mesh
        .pixels
        .iter()
        .zip(&boxed.pixels)
        .map(|(a, b)| (a.x - b.x).abs())
        .collect();
    let lit = boxed.pixels.iter().filter(|p| p.x > 0.0).count();
    let partial = boxed
        .pixels
        .iter()
        .filter(|p| p.x > 0.0 && p.x < 1.0)
        .count();
    assert!(
        lit > 400 && partial > 100,
        "a blurred cube: {lit} lit, {partial} blurred"
    );
    let off = diff.iter().filter(|&&d| d > 1.5 / 16.0).count();
    let total: f32 = diff.iter().sum();
    assert!(off <= 2, "{off} pixels differ by more than one sample");
    assert!(total <= 4.0 / 16.0, "summed difference {total}");
}

// ---------------------------------------------------------------------------------------
// Area lights

#[test]
fn area_light_penumbra_width_matches_the_geometry() {
    // A 2-wide square light 4 above a floor; an opaque half-plane (x < 0) at height 1.
    // Its edge casts a penumbra from x = −W·h/(2(H − h)) to +W·h/(2(H − h)) = ±1/3, where
    // the visible part of the light grows linearly: (1 + 3x)/2.
    let build = |occluder: bool| {
        let mut d = SceneDesc::default();
        let floor = d.add_material(Material {
            ambient: 0.0,
            diffuse: 1.0,
            specular: 0.0,
            ..Material::default()
        });
        d.add_object(Plane::new(Vec3::ZERO, Vec3::Y), floor);
        if occluder {
            let black = d.add_material(Material::colored(Color::ZERO));
            d.add_object(
                Cuboid::new(Vec3::new(-20.0, 1.0, -20.0), Vec3::new(0.0, 1.001, 20.0)),
                black,
            );
        }
        d.extended_lights.push(ExtendedLight::Area(AreaLight {
            shape: AreaShape::Rectangle {
                center: Vec3::new(0.0, 4.0, 0.0),
                u: Vec3::new(2.0, 0.0, 0.0),
                v: Vec3::new(0.0, 0.0, 2.0),
            },
            color: Color::ONE,
            samples: 256,
            falloff: Falloff::None,
            visible: false,
        }));
        Scene::build(d).unwrap()
    };
    let (lit, shadowed) = (build(false), build(true));
    let at = |scene: &Scene, x: f32| {
        let ray = Ray::new(Vec3::new(x, 0.5, 0.013), Vec3::NEG_Y);
        Whitted::new(scene)
            .trace(&ray, 0, &MediumStack::default(), &mut RayStats::default())
            .x
    };
    let ratio = |x: f32| at(&shadowed, x) / at(&lit, x);
    let mut first_lit = None;
    let mut last_partial = None;
    for k in -100..=100 {
        let x = k as f32 * 0.005;
        let r = ratio(x);
        if r > 0.0 && first_lit.is_none() {
            first_lit = Some(x);
        }
        if r < 1.0 - 1e-6 {
            last_partial = Some(x);
        }
        if (-0.30..=0.30).contains(&x) {
            // The linear ramp, up to the spread of N·L over the light (< 3 %).
            let expect = (1.0 + 3.0 * x) / 2.0;
            assert!((r - expect).abs() < 0.04, "x {x}: {r} vs {expect}");
        }
    }
    let (a, b) = (first_lit.unwrap(), last_partial.unwrap());
    assert!((a + 1.0 / 3.0).abs() < 0.02, "penumbra starts at {a}");
    assert!((b - 1.0 / 3.0).abs() < 0.02, "penumbra ends at {b}");
    assert_eq!(ratio(-0.5), 0.0);
    assert_eq!(ratio(0.5), 1.0);
}

// ---------------------------------------------------------------------------------------
// Fresnel and Beer–Lambert

/// One pixel looking along +z at `material` on the plane z = 5 tilted by `tilt` degrees
/// about y, the background white: the pixel is what the surface reflects of the white.
fn rect_light(center: Vec3, color: Color, visible: bool) -> ExtendedLight {
    ExtendedLight::Area(AreaLight {
        shape: AreaShape::Rectangle {
            center,
            u: Vec3::new(2.0, 0.0, 0.0),
            v: Vec3::new(0.0, 1.0, 0.0),
        },
        color,
        samples: 4,
        falloff: Falloff::None,
        visible,
    })
}

#[test]
fn a_visible_area_light_is_seen_in_its_colour_directly_and_in_a_mirror() {
    let color = Color::new(2.0, 1.0, 0.5);
    let centre = |d: SceneDesc| {
        let out = render(&Scene::build(d).unwrap(), &RenderOptions::default());
        out.image.get(4, 4)
    };
    let base = || {
        let mut d = SceneDesc::default();
        d.render.width = 9;
        d.render.height = 9;
        d.render.background = Color::splat(0.125);
        d.camera = camera(Vec3::ZERO, Vec3::Z, 20.0);
        d
    };
    // Straight ahead at z = 5: the pixel looking at it is the light's colour; invisible
    // (the default), the background.
    for (visible, want) in [(true, color), (false, Color::splat(0.125))] {
        let mut d = base();
        d.extended_lights
            .push(rect_light(Vec3::new(0.0, 0.0, 5.0), color, visible));
        assert_eq!(centre(d), want, "visible {visible}");
    }
    // Behind the camera, seen in a mirror at z = 5 that reflects ¾: ¾ of the colour.
    let mut d = base();
    let mirror = d.add_material(Material {
        ambient: 0.0,
        diffuse: 0.0,
        specular: 0.0,
        reflection: 0.75,
        ..Material::colored(Color::ZERO)
    });
    d.add_object(Plane::new(Vec3::new(0.0, 0.0, 5.0), Vec3::NEG_Z), mirror);
    d.extended_lights
        .push(rect_light(Vec3::new(0.0, 0.0, -5.0), color, true));
    assert_eq!(centre(d), color * 0.75);
    // An object in front of the light hides it.
    let mut d = base();
    let grey = d.add_material(glowing());
    d.add_object(Sphere::new(Vec3::new(0.0, 0.0, 3.0), 0.5), grey);
    d.extended_lights
        .push(rect_light(Vec3::new(0.0, 0.0, 5.0), color, true));
    assert_eq!(centre(d), Color::ONE);
}

#[test]
fn a_visible_area_light_does_not_shadow_what_it_lights() {
    // A floor under the light, seen from the side: every pixel that does not look at the
    // light is the same as with the light invisible (shadow rays pass through it).
    let build = |visible: bool| {
        let mut d = SceneDesc::default();
        d.render.width = 24;
        d.render.height = 16;
        d.camera = camera(Vec3::new(0.0, 3.0, -6.0), Vec3::new(0.0, 1.5, 0.0), 60.0);
        let floor = d.add_material(Material::colored(Color::splat(0.8)));
        d.add_object(Plane::new(Vec3::ZERO, Vec3::Y), floor);
        d.extended_lights.push(ExtendedLight::Area(AreaLight {
            shape: AreaShape::Disk {
                center: Vec3::new(0.0, 2.5, 0.0),
                normal: Vec3::new(0.0, -1.0, -0.5),
                radius: 0.8,
            },
            color: Color::new(3.0, 2.0, 1.0),
            samples: 4,
            falloff: Falloff::None,
            visible,
        }));
        render(&Scene::build(d).unwrap(), &RenderOptions::default()).image
    };
    let (on, off) = (build(true), build(false));
    let mut seen = 0;
    for (a, b) in on.pixels.iter().zip(&off.pixels) {
        if *a == Color::new(3.0, 2.0, 1.0) {
            seen += 1;
        } else {
            assert_eq!(a, b);
        }
    }
    assert!(seen >= 4, "the light covers {seen} pixels");
}

fn reflectance_of(material: Material, tilt: f32) -> f32 {
    let mut d = SceneDesc::default();
    d.render.width = 1;
    d.render.height = 1;
    d.render.background = Color::ONE;
    d.camera = camera(Vec3::ZERO, Vec3::Z, 1.0);
    let m = d.add_material(material);
    let t = tilt.to_radians();
    d.add_object(
        Plane::new(Vec3::new(0.0, 0.0, 5.0), Vec3::new(t.sin(), 0.0, -t.cos())),
        m,
    );
    render(&Scene::build(d).unwrap(), &RenderOptions::default())
        .image
        .pixels[0]
        .x
}

#[test]
fn fresnel_reflectance_at_normal_incidence_and_at_brewster_s_angle() {
    let dielectric = |mode| Material {
        ambient: 0.0,
        diffuse: 0.0,
        specular: 0.0,
        ior: 1.5,
        fresnel: mode,
        ..Material::default()
    };
    // Normal incidence: ((n₁ − n₂)/(n₁ + n₂))² = 0.04.
    for mode in [FresnelMode::Exact, FresnelMode::Schlick] {
        assert!(
            (reflectance_of(dielectric(mode), 0.0) - 0.04).abs() < 1e-5,
            "{mode:?}"
        );
    }
    // Brewster: R_p = 0, so F = R_s/2 with R_s = ((cos θ − n cos θ_t)/(cos θ + n cos θ_t))².
    let theta = 1.5f64.atan();
    let cos_t = (1.0 - (theta.sin() / 1.5).powi(2)).sqrt();
    let rs = ((theta.cos() - 1.5 * cos_t) / (theta.cos() + 1.5 * cos_t)).powi(2);
    let got = reflectance_of(dielectric(FresnelMode::Exact), theta.to_degrees() as f32);
    assert!(
        (got as f64 - rs / 2.0).abs() < 1e-4,
        "{got} vs {}",
        rs / 2.0
    );
    // Without `fresnel` the lecture's constant weight stays.
    let constant = Material {
        reflection: 0.3,
        ..dielectric(FresnelMode::Off)
    };
    assert!((reflectance_of(constant, 40.0) - 0.3).abs() < 1e-6);
}

#[test]
fn beer_lambert_transmittance_through_an_absorbing_slab() {
    // Invisible glass (ior 1, k_t = 1) that leaves [0.5, 0.25, 1] after 1 unit: through 2
    // units exp(−σ·2) = [0.25, 0.0625, 1].
    let slab = |d: &mut SceneDesc| {
        let glass = d.add_material(Material {
            ambient: 0.0,
            diffuse: 0.0,
            specular: 0.0,
            transmission: 1.0,
            ior: 1.0,
            absorption: Material::absorption_from(Color::new(0.5, 0.25, 1.0), 1.0),
            ..Material::default()
        });
        d.add_object(
            Cuboid::new(Vec3::new(-5.0, -5.0, 4.0), Vec3::new(5.0, 5.0, 6.0)),
            glass,
        );
    };
    let mut d = SceneDesc::default();
    d.render.width = 1;
    d.render.height = 1;
    d.render.background = Color::ONE;
    d.camera = camera(Vec3::ZERO, Vec3::Z, 1.0);
    slab(&mut d);
    let p = render(&Scene::build(d).unwrap(), &RenderOptions::default())
        .image
        .pixels[0];
    // (Up to the ULP-sized offsets of the spawned rays: 1e-4.)
    assert!(
        (p - Color::new(0.25, 0.0625, 1.0)).abs().max_element() < 1e-4,
        "{p}"
    );

    // Coloured shadows: a floor under the slab, lit from straight above. Opaque shadows
    // (the default) leave it black; transparent ones let exp(−σ·2) through.
    let floor_under = |transparent: bool| {
        let mut d = SceneDesc::default();
        d.render.transparent_shadows = transparent;
        let floor = d.add_material(Material {
            ambient: 0.0,
            diffuse: 1.0,
            specular: 0.0,
            ..Material::default()
        });
        d.add_object(Plane::new(Vec3::new(0.0, 0.0, 10.0), Vec3::NEG_Z), floor);
        slab(&mut d);
        d.lights
            .push(Light::point(Vec3::new(0.0, 0.0, 1.0), Color::ONE));
        let scene = Scene::build(d).unwrap();
        let ray = Ray::new(Vec3::new(0.0, 0.0, 9.0), Vec3::Z);
        Whitted::new(&scene).trace(&ray, 0, &MediumStack::default(), &mut RayStats::default())
    };
    assert_eq!(floor_under(false), Color::ZERO);
    let c = floor_under(true);
    assert!(
        (c - Color::new(0.25, 0.0625, 1.0)).abs().max_element() < 1e-4,
        "{c}"
    );
}

// ---------------------------------------------------------------------------------------
// The scene file: every new key read, checked and located; unknown keys still rejected

fn parse(text: &str) -> Result<SceneDesc, String> {
    parse_scene(text, std::path::Path::new("t.toml")).map_err(|e| e.to_string())
}

#[test]
fn distribution_keys_parse_into_the_scene() {
    let d = parse(
        r#"
[render]
samples = "adaptive"
adaptive = { threshold = 0.2, max_depth = 2 }
filter = "gaussian"
transparent_shadows = true
[camera]
position = [0, 0, -5]
look_at = [0, 0, 0]
aperture = 0.1
focus_on = [1, 2, 3]
shutter = [0.5, 1.5]
motion = { translate = [1, 0, 0], rotate = [0, 0, 30] }
[[lights]]
type = "spot"
position = [0, 5, 0]
look_at = [0, 0, 0]
angle = 40
[[lights]]
type = "directional"
direction = [0, -1, 0]
[[lights]]
type = "area"
shape = "disk"
position = [0, 4, 0]
normal = [0, -1, 0]
radius = 0.5
samples = 9
visible = true
[[objects]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = { transmission = 1, ior = 1.5, fresnel = "schlick", absorption = { color = [0.5, 1, 1], distance = 2 } }
motion = { keyframes = [{ time = 0, translate = [0, 0, 0] }, { time = 1, rotate = [0, 90, 0], scale = 2 }] }
"#,
    )
    .unwrap();
    let a = d.render.adaptive.unwrap();
    assert_eq!((a.threshold, a.max_depth), (0.2, 2));
    assert_eq!(d.render.filter, Filter::new(FilterKind::Gaussian, 1.5));
    assert!(d.render.transparent_shadows);
    assert_eq!(d.optics.aperture, 0.1);
    // The depth of [1, 2, 3] along the view direction (+z) from z = −5.
    assert_eq!(d.optics.focus_distance, Some(8.0));
    assert_eq!(d.optics.shutter, [0.5, 1.5]);
    assert_eq!(d.optics.motion, Some(Vec3::X));
    let roll = d.optics.rotation.expect("camera rotate");
    assert!(
        roll.dot(glam::Quat::from_rotation_z(30f32.to_radians()))
            .abs()
            > 1.0 - 1e-6
    );
    assert_eq!(d.extended_lights.len(), 3);
    assert!(matches!(&d.extended_lights[2], ExtendedLight::Area(a) if a.visible && a.samples == 9));
    assert_eq!(d.moving.len(), 1);
    assert!(d.objects.is_empty());
    let m = &d.materials[d.moving[0].object.material];
    assert_eq!(m.fresnel, FresnelMode::Schlick);
    assert!((m.absorption.x - 2f32.ln() / 2.0).abs() < 1e-6 && m.absorption.y == 0.0);
    let s = Scene::build(d).unwrap();
    assert!(s.has_motion() && s.camera.has_lens());
}

#[test]
fn a_mesh_and_an_instance_move_by_their_own_motion_keys() {
    // The icosphere (radius 1 about the origin): the mesh moves +3 in x per unit of time,
    // its instance (placed at y = 5) turns and slides by keyframes.
    let text = r#"
[camera]
position = [0, 0, -5]
look_at = [0, 0, 0]
shutter = [0, 1]
[[objects]]
type = "mesh"
name = "ico"
file = "models/ico.obj"
motion = { translate = [3, 0, 0] }
[[objects]]
type = "instance"
of = "ico"
transform = { translate = [0, 5, 0] }
motion = { keyframes = [{ time = 0 }, { time = 1, translate = [0, 0, 4], rotate = [0, 90, 0] }] }
"#;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/inline.toml");
    let d = parse_scene(text, &path).unwrap();
    assert_eq!(
        d.meshes[0].motion,
        Some(Motion::Velocity(Vec3::new(3.0, 0.0, 0.0)))
    );
    assert!(matches!(&d.meshes[1].motion, Some(Motion::Keyframes(k)) if k.len() == 2));
    let s = Scene::build(d).unwrap();
    assert!(s.has_motion());
    assert_eq!(s.moving().len(), 2, "one bottom level each, both moving");
    let hit = |s: &Scene, origin: Vec3, time: f32| {
        let ray = Ray {
            origin,
            dir: Vec3::Z,
            time,
        };
        s.intersect(&ray, f32::INFINITY, &mut Default::default())
            .map(|h| (h.t, h.point, h.normal))
    };
    // The mesh at time 0.5 is moved by 1.5 in x: the same hit as at time 0, shifted.
    let (t0, p0, n0) = hit(&s, Vec3::new(0.3, 0.2, -5.0), 0.0).expect("mesh at time 0");
    let (t, p, n) = hit(&s, Vec3::new(1.8, 0.2, -5.0), 0.5).expect("mesh at time 0.5");
    assert!((t - t0).abs() < 1e-5 && (p - p0 - Vec3::new(1.5, 0.0, 0.0)).length() < 1e-5);
    assert!((n - n0).length() < 1e-5);
    assert!(
        t0 > 4.0 && t0 < 4.2,
        "{t0}: the icosphere's front, near z = −1"
    );
    assert!(
        hit(&s, Vec3::new(0.3, 0.2, -5.0), 0.9).is_none(),
        "moved away by then"
    );
    // The instance at time 1 is where a still instance turned 90° about y and placed at
    // (0, 5, 4) is: the keyframe's placement after the instance's own transform.
    let still = text
        .replace("transform = { translate = [0, 5, 0] }", "transform = [{ rotate = [0, 90, 0] }, { translate = [0, 5, 4] }]")
        .replace("motion = { keyframes = [{ time = 0 }, { time = 1, translate = [0, 0, 4], rotate = [0, 90, 0] }] }", "");
    let still = Scene::build(parse_scene(&still, &path).unwrap()).unwrap();
    assert_eq!(still.moving().len(), 1, "only the mesh moves");
    for origin in [Vec3::new(0.1, 5.3, -5.0), Vec3::new(-0.4, 4.8, -5.0)] {
        let (t, p, n) = hit(&s, origin, 1.0).expect("instance at time 1");
        let (ts, ps, ns) = hit(&still, origin, 0.0).expect("still instance");
        assert!(
            (t - ts).abs() < 1e-4 && (p - ps).length() < 1e-4,
            "{t} vs {ts}"
        );
        assert!((n - ns).length() < 1e-4, "{n} vs {ns}");
        assert!(t > 8.0 && t < 8.2, "{t}");
    }
    let e = parse_scene(
        &text.replace("translate = [3, 0, 0]", "translat = [3, 0, 0]"),
        &path,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("inline.toml:10:") && e.contains("did you mean `translate`"),
        "{e}"
    );
}

#[test]
fn bad_distribution_keys_are_located_errors() {
    let cam = "[camera]\nposition = [0, 0, -5]\nlook_at = [0, 0, 0]\n";
    let cases: Vec<(String, &str)> = vec![
        ("[render]\nsamples = \"lots\"\n".into(), "t.toml:2:11"),
        ("[render]\nadaptive = { threshold = 1 }\n".into(), "not \"adaptive\""),
        (
            "[render]\nsamples = \"adaptive\"\nadaptive = { treshold = 1 }\n".into(),
            "did you mean `threshold`",
        ),
        (
            "[render]\nsamples = \"adaptive\"\nadaptive = { max_depth = 9 }\n".into(),
            "from 0 to 6",
        ),
        ("[render]\nsampler = \"hammersley\"\n".into(), "unknown sampler `hammersley`"),
        ("[render]\nfilter = \"lanczos\"\n".into(), "unknown filter"),
        ("[render]\nfilter_radius = 0\n".into(), "must be > 0"),
        (format!("{cam}aperture = -1\n"), "must be >= 0"),
        (format!("{cam}focus_distance = 2\nfocus_on = [0, 0, 0]\n"), "not both"),
        (format!("{cam}focus_on = [0, 0, -9]\n"), "not in front"),
        (format!("{cam}shutter = [1, 0]\n"), "closes (0) before it opens (1)"),
        (format!("{cam}motion = {{ translat = [1, 0, 0] }}\n"), "did you mean `translate`"),
        (format!("{cam}motion = {{}}\n"), "`translate`"),
        (format!("{cam}motion = {{ rotate = [0, 200, 0] }}\n"), "within (-180, 180)"),
        (format!("{cam}motion = {{ rotate = [0, 1] }}\n"), "array of 3 numbers"),
        (format!("{cam}apperture = 1\n"), "did you mean `aperture`"),
        ("[[lights]]\ntype = \"spot\"\nposition = [0, 0, 0]\n".into(), "`direction`"),
        (
            "[[lights]]\ntype = \"spot\"\nposition = [0, 0, 0]\ndirection = [0, -1, 0]\nangle = 120\n"
                .into(),
            "(0, 90]",
        ),
        ("[[lights]]\ntype = \"area\"\nposition = [0, 0, 0]\n".into(), "`shape`"),
        (
            "[[lights]]\ntype = \"area\"\nshape = \"rectangle\"\nposition = [0, 0, 0]\nu = [1, 0, 0]\nv = [2, 0, 0]\n"
                .into(),
            "parallel",
        ),
        (
            "[[lights]]\ntype = \"area\"\nshape = \"sphere\"\nposition = [0, 0, 0]\nradius = 1\nsamples = 0\n"
                .into(),
            "from 1 to 4096",
        ),
        (
            "[[lights]]\ntype = \"directional\"\ndirection = [0, 0, 0]\n".into(),
            "non-zero",
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = { fresnel = 3 }\n"
                .into(),
            "`fresnel` must be",
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = { fresnel = true, reflection = 0.5 }\n"
                .into(),
            "cannot be combined",
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = { absorption = { color = [1, 1, 1], distance = 1 } }\n"
                .into(),
            "transmission",
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = { transmission = 1, absorption = { color = [0, 1, 1], distance = 1 } }\n"
                .into(),
            "(0, 1]",
        ),
        (
            "[[objects]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nmotion = { translate = [1, 0, 0] }\n"
                .into(),
            "cannot move",
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmotion = { keyframes = [{ time = 1 }, { time = 0 }] }\n"
                .into(),
            "must increase",
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmotion = { keyframes = [{ time = 0, spin = 1 }] }\n"
                .into(),
            "unknown key `spin`",
        ),
        (
            "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmotion = { keyframes = [{ time = 0, scale = 0 }] }\n"
                .into(),
            "zero",
        ),
    ];
    for (text, needle) in &cases {
        let e = parse(text).expect_err(text);
        assert!(e.contains(needle), "{text:?}: expected {needle:?} in {e}");
        assert!(e.starts_with("t.toml:"), "{text:?}: not located: {e}");
    }
}
