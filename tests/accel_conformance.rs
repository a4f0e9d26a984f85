//! Every accelerator against the reference, `none`, through the public scene API: on many
//! seeded random scenes (every shape, transformed shapes, tiny, huge, coincident,
//! overlapping and flat ones) and rays (random, axis-parallel, from inside boxes and
//! spheres, along the mid-planes where grid and octree cells meet, grazing spheres and box
//! faces), the closest hit must be the same primitive at the same `t` (1e-5 relative;
//! coincident primitives may trade places at exactly equal `t`) and the any-hit answer
//! the same. Then the example scenes must render pixel for pixel the same with every
//! accelerator.

mod common;

use std::path::Path;
use whitted::accel::{Accel, AccelKind, TraversalStats};
use whitted::math::{Aabb, Rng};
use whitted::prelude::*;

use common::Random;

/// A random scene of one of several kinds, and the rays to shoot at it.
fn random_scene(seed: u64) -> (SceneDesc, Vec<(Ray, f32)>) {
    let mut r = Random(Rng::new(seed));
    let mut desc = SceneDesc::default();
    desc.render.width = 8;
    desc.render.height = 8;
    let m = desc.add_material(Material::colored(Color::splat(0.5)));
    let add = |desc: &mut SceneDesc, shape: Shape, transform: Option<Transform>| {
        desc.objects.push(ObjectDesc {
            name: None,
            shape,
            transform,
            material: m,
        });
    };
    let kind = seed % 6;
    let n = 1 + r.below(if kind == 0 { 400 } else { 80 }) as usize;
    match kind {
        // Everything, anywhere, some of it transformed.
        0 | 1 => {
            for _ in 0..n {
                let (c, s) = (r.point(5.0), r.size(0.02, 1.5));
                let shape = r.shape(c, s);
                let t = r.chance(0.3).then(|| r.transform());
                add(&mut desc, shape, t);
            }
        }
        // Degenerate-ish: tiny, huge, coincident, flat and axis-aligned flat shapes.
        2 => {
            for _ in 0..n {
                let c = r.point(4.0);
                match r.below(6) {
                    0 => add(&mut desc, Sphere::new(c, r.size(1e-4, 1e-2)).into(), None),
                    1 if r.chance(0.2) => add(&mut desc, Sphere::new(c, 300.0).into(), None),
                    2 => {
                        // Flat box: 1e-4 thick on one axis.
                        let mut e = Vec3::splat(r.f(0.2, 1.5));
                        e[r.below(3) as usize] = 1e-4;
                        add(&mut desc, Cuboid::new(c - e, c + e).into(), None);
                    }
                    3 => {
                        // Axis-aligned triangle: its box has zero thickness.
                        let z = c.z;
                        let v = [
                            Vec3::new(c.x, c.y, z),
                            Vec3::new(c.x + 1.0, c.y, z),
                            Vec3::new(c.x, c.y + 1.0, z),
                        ];
                        add(&mut desc, Triangle::new(v, None).into(), None);
                    }
                    _ => {
                        let s = r.size(0.05, 1.0);
                        let shape = r.shape(c, s);
                        add(&mut desc, shape, None);
                    }
                }
                // Coincident copies.
                if r.chance(0.15) {
                    let last = desc.objects.last().cloned().expect("just added");
                    desc.objects.push(last);
                }
            }
        }
        // Symmetric lattice scene: boxes and spheres on integer points, so the grid
        // and octree planes and many rays fall exactly on faces and mid-planes.
        3 => {
            for _ in 0..n {
                let c = r.lattice(3).round();
                if r.chance(0.5) {
                    let h = 0.5 * (1 + r.below(2)) as f32;
                    add(&mut desc, Cuboid::new(c - h, c + h).into(), None);
                } else {
                    add(&mut desc, Sphere::new(c, 0.5).into(), None);
                }
            }
            // Mirror pair so that the scene box is symmetric about 0.
            add(&mut desc, Sphere::new(Vec3::splat(-4.0), 0.5).into(), None);
            add(&mut desc, Sphere::new(Vec3::splat(4.0), 0.5).into(), None);
        }
        // Teapot in a stadium: a dense cluster and a few far, big objects.
        4 => {
            for _ in 0..n {
                let (c, s) = (r.point(0.3), r.size(0.005, 0.05));
                let shape = r.shape(c, s);
                add(&mut desc, shape, None);
            }
            for _ in 0..3 {
                let c = r.point(1.0) * 40.0;
                add(&mut desc, Sphere::new(c, r.f(0.5, 5.0)).into(), None);
            }
        }
        // A triangle grid (shared edges and vertices) with a floor plane under it.
        _ => {
            let k = 2 + r.below(8) as i32;
            for i in 0..k {
                for j in 0..k {
                    let p =
                        |a: i32, b: i32| Vec3::new(a as f32, 0.3 * ((a * b) % 3) as f32, b as f32);
                    let (a, b, c, d) = (p(i, j), p(i + 1, j), p(i, j + 1), p(i + 1, j + 1));
                    add(&mut desc, Triangle::new([a, b, d], None).into(), None);
                    add(&mut desc, Triangle::new([a, d, c], None).into(), None);
                }
            }
            add(
                &mut desc,
                Plane::new(Vec3::new(0.0, -1.0, 0.0), Vec3::Y).into(),
                None,
            );
        }
    }
    let rays = random_rays(&mut r, &desc);
    (desc, rays)
}

fn random_rays(r: &mut Random, desc: &SceneDesc) -> Vec<(Ray, f32)> {
    let axes = [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z];
    let mut rays = Vec::new();
    let mut push = |ray: Ray, r: &mut Random| {
        // Mostly unbounded, sometimes a shadow-ray segment.
        let t_max = if r.chance(0.7) {
            f32::INFINITY
        } else {
            r.size(0.01, 20.0)
        };
        rays.push((ray, t_max));
    };
    for _ in 0..250 {
        let ray = match r.below(9) {
            0 | 1 => Ray::new(r.point(8.0), r.dir()),
            // Towards an object's centre (many hits).
            2 | 3 => {
                let o = r.point(8.0);
                let target =
                    object_center(&desc.objects[r.below(desc.objects.len() as u32) as usize]);
                let d = target - o;
                if d.length_squared() == 0.0 {
                    continue;
                }
                // Unnormalised directions too: t scales, hits must not change.
                let scale = [1.0, 0.25, 7.0][r.below(3) as usize];
                Ray::new(o, d.normalize() * scale)
            }
            // Axis-parallel, from lattice points (faces, edges and mid-planes).
            4 => Ray::new(r.lattice(5), axes[r.below(6) as usize]),
            5 => Ray::new(r.point(6.0), axes[r.below(6) as usize]),
            // From inside an object's box.
            6 => {
                let o = &desc.objects[r.below(desc.objects.len() as u32) as usize];
                Ray::new(object_center(o), r.dir())
            }
            // In a mid-plane through the origin (octree and symmetric grid borders).
            7 => {
                let a = r.below(3) as usize;
                let mut o = r.point(6.0);
                o[a] = 0.0;
                let mut d = r.dir();
                d[a] = 0.0;
                if d.length_squared() < 1e-6 {
                    continue;
                }
                Ray::new(o, d.normalize())
            }
            // Grazing: tangent to a sphere, or along a box face.
            _ => {
                let o = &desc.objects[r.below(desc.objects.len() as u32) as usize];
                match (&o.shape, &o.transform) {
                    (Shape::Sphere(s), None) => {
                        let u = r.dir();
                        let v = u.any_orthonormal_vector();
                        let p = s.center + u * s.radius;
                        Ray::new(p - v * 10.0, v)
                    }
                    (Shape::Cuboid(b), None) => {
                        let a = r.below(3) as usize;
                        let mut p = b.min
                            + (b.max - b.min)
                                * Vec3::new(r.f(0.0, 1.0), r.f(0.0, 1.0), r.f(0.0, 1.0));
                        p[a] = if r.chance(0.5) { b.min[a] } else { b.max[a] };
                        let mut d = r.dir();
                        d[a] = 0.0;
                        if d.length_squared() < 1e-6 {
                            continue;
                        }
                        let d = d.normalize();
                        Ray::new(p - d * 10.0, d)
                    }
                    _ => Ray::new(r.point(8.0), r.dir()),
                }
            }
        };
        push(ray, r);
    }
    rays
}

fn object_center(o: &ObjectDesc) -> Vec3 {
    let b = o
        .shape
        .bounds()
        .unwrap_or(Aabb::new(Vec3::ZERO, Vec3::ZERO));
    let c = b.center();
    match &o.transform {
        Some(t) => t.point_to_world(c),
        None => c,
    }
}

/// Whether a hit point lies within its primitive's bounds (grown by 1e-4 of their size).
fn on_its_primitive(scene: &Scene, hit: &whitted::interaction::SurfaceInteraction) -> bool {
    let Some(b) = scene.primitives[hit.primitive as usize].bounds() else {
        return true;
    };
    let margin = Vec3::splat(1e-4 * b.extent().max_element() + 1e-5);
    let p = hit.point;
    p.cmpge(b.min - margin).all() && p.cmple(b.max + margin).all()
}

fn relative(a: f32, b: f32) -> f32 {
    (a - b).abs() / a.abs().max(b.abs()).max(f32::MIN_POSITIVE)
}

#[test]
fn every_accelerator_agrees_with_none_on_random_scenes() {
    let mut checked = [0u64; AccelKind::ALL.len()];
    let mut ties = 0;
    for seed in 0..1200u64 {
        let (desc, rays) = random_scene(seed);
        let reference = Scene::build(desc).expect("random scene builds");
        let reference = reference.with_accel(AccelKind::None);
        let expected: Vec<_> = rays
            .iter()
            .map(|(ray, t_max)| {
                let mut s = TraversalStats::default();
                (
                    reference.intersect(ray, *t_max, &mut s),
                    reference.occluded(ray, *t_max, &mut s),
                )
            })
            .collect();
        for (k, &kind) in AccelKind::ALL.iter().enumerate().skip(1) {
            let scene = reference.clone().with_accel(kind);
            assert_eq!(scene.accel().kind(), kind);
            for ((ray, t_max), (want, want_any)) in rays.iter().zip(&expected) {
                let mut s = TraversalStats::default();
                let got = scene.intersect(ray, *t_max, &mut s);
                let context = || format!("seed {seed}, {kind}, ray {ray:?}, t_max {t_max}");
                // A reference hit off its own primitive is a shape bug (as the one of
                // `cuboid_ray_in_face_plane_misses` was).
                if let Some(w) = want {
                    assert!(on_its_primitive(&reference, w), "{}: {w:?}", context());
                }
                match (want, &got) {
                    (None, None) => {}
                    (Some(w), Some(g)) if w.primitive == g.primitive => {
                        assert!(
                            relative(w.t, g.t) <= 1e-5,
                            "{}: t {} vs {}",
                            context(),
                            w.t,
                            g.t
                        );
                    }
                    (Some(w), Some(g)) => {
                        assert_eq!(
                            w.t,
                            g.t,
                            "{}: primitive {} (t {}) expected, got {} (t {})",
                            context(),
                            w.primitive,
                            w.t,
                            g.primitive,
                            g.t
                        );
                        ties += 1;
                    }
                    _ => panic!("{}: expected {want:?}, got {got:?}", context()),
                }
                let got_any = scene.occluded(ray, *t_max, &mut s);
                assert_eq!(*want_any, got_any, "any-hit: {}", context());
                checked[k] += 1;
            }
        }
    }
    // 1200 scenes × ~250 rays for each accelerator. Ties come from coincident copies,
    // lattice boxes sharing faces and triangles sharing edges; they must stay few.
    eprintln!("checked {checked:?}; {ties} exact ties");
    assert!(checked[1..].iter().all(|&n| n > 250_000), "{checked:?}");
    let total: u64 = checked.iter().sum();
    assert!(ties * 20 < total, "{ties} ties");
}

/// Scenes of meshes (used once and baked, and instanced), triangles and spheres: every
/// accelerator must give `none`'s surface exactly (the same primitive, and then the same
/// `t`, point, normals and uv to the bit; or, where two triangles are hit at exactly the
/// same `t`, that `t`), and the same any-hit answer. The wide BVH tests plain triangles
/// in packed blocks of up to eight, so this checks that its kernel is the scalar test.
#[test]
fn mesh_scenes_give_the_same_surfaces_with_every_accelerator() {
    use std::sync::Arc;
    use whitted::scene::MeshObjectDesc;
    let (mut checked, mut ties, mut mesh_hits) = (0u64, 0u64, 0u64);
    for seed in 0..24u64 {
        let mut r = Random(Rng::new(9000 + seed));
        let mut desc = SceneDesc::default();
        desc.render.width = 8;
        desc.render.height = 8;
        let m = desc.add_material(Material::colored(Color::splat(0.5)));
        let side = 6 + r.below(30);
        let torus = Arc::new(common::bumpy_torus(&mut r, side));
        for k in 0..3 {
            let shared = k == 2 || (k == 1 && r.chance(0.5));
            desc.meshes.push(MeshObjectDesc {
                name: None,
                mesh: torus.clone(),
                transform: (k > 0).then(|| r.transform()),
                material: Some(m),
                shared,
                motion: None,
            });
        }
        for _ in 0..r.below(30) {
            let (c, size) = (r.point(2.0), r.size(0.05, 0.5));
            let shape = if r.chance(0.5) {
                Sphere::new(c, size).into()
            } else {
                r.shape(c, size)
            };
            desc.objects.push(ObjectDesc {
                name: None,
                shape,
                transform: None,
                material: m,
            });
        }
        let reference = Scene::build(desc)
            .expect("mesh scene builds")
            .with_accel(AccelKind::None);
        // Rays at the torus's vertices and edge midpoints (shared edges), and random ones.
        let mut rays = Vec::new();
        for _ in 0..300 {
            let o = r.point(4.0);
            let target = match r.below(3) {
                0 => torus.positions[r.below(torus.positions.len() as u32) as usize],
                1 => {
                    let t = torus.triangles[r.below(torus.triangles.len() as u32) as usize];
                    (torus.positions[t[0] as usize] + torus.positions[t[1] as usize]) * 0.5
                }
                _ => r.point(2.0),
            };
            if (target - o).length_squared() > 1e-6 {
                let t_max = if r.chance(0.3) {
                    r.size(0.1, 8.0)
                } else {
                    f32::INFINITY
                };
                rays.push((Ray::new(o, target - o), t_max));
            }
        }
        for kind in AccelKind::ALL.into_iter().skip(1) {
            let scene = reference.clone().with_accel(kind);
            for (ray, t_max) in &rays {
                let mut s = TraversalStats::default();
                let want = reference.intersect(ray, *t_max, &mut s);
                let got = scene.intersect(ray, *t_max, &mut s);
                let context = || format!("seed {seed}, {kind}, {ray:?}, t_max {t_max}");
                match (&want, &got) {
                    (None, None) => {}
                    (Some(w), Some(g)) if w.primitive == g.primitive => {
                        assert_eq!(w, g, "{}", context());
                        mesh_hits += matches!(
                            reference.shape_of(w),
                            Shape::MeshTriangle(_) | Shape::MeshInstance(_)
                        ) as u64;
                    }
                    (Some(w), Some(g)) => {
                        assert_eq!(w.t.to_bits(), g.t.to_bits(), "{}", context());
                        ties += 1;
                    }
                    _ => panic!("{}: expected {want:?}, got {got:?}", context()),
                }
                assert_eq!(
                    reference.occluded(ray, *t_max, &mut s),
                    scene.occluded(ray, *t_max, &mut s),
                    "any-hit: {}",
                    context()
                );
                checked += 1;
            }
        }
    }
    eprintln!("checked {checked} rays, {mesh_hits} mesh hits, {ties} exact ties");
    assert!(
        mesh_hits * 3 > checked,
        "{mesh_hits} mesh hits of {checked}"
    );
    assert!(ties * 100 < checked, "{ties} ties");
}

/// The leaf callback sees what the statistics say, and the grid never tests an item
/// twice for one ray (nor the octree, while it has tested fewer than 48 items).
#[test]
fn tests_are_counted_and_not_repeated() {
    for seed in [1u64, 2, 3, 4, 6, 8, 9, 10] {
        let (desc, rays) = random_scene(seed);
        let bounds: Vec<Aabb> = desc
            .objects
            .iter()
            .filter_map(|o| {
                let b = o.shape.bounds()?;
                Some(match &o.transform {
                    Some(t) => b.transformed(&t.world_from_object),
                    None => b,
                })
            })
            .collect();
        for kind in AccelKind::ALL {
            let accel = Accel::build(kind, &bounds);
            for (ray, t_max) in &rays {
                let mut seen = vec![0u32; bounds.len()];
                let mut stats = TraversalStats::default();
                // Pretend every item whose box the ray enters is hit at its entry.
                let inv = ray.dir.recip();
                accel.closest(ray, *t_max, &mut stats, |i, t_max| {
                    seen[i as usize] += 1;
                    let (t0, _) = bounds[i as usize].hit_interval(ray, inv, 0.0, t_max)?;
                    (t0 > 0.0 && t0 < t_max).then_some(t0)
                });
                let calls: u32 = seen.iter().sum();
                assert_eq!(stats.primitive_tests, calls as u64, "{kind} seed {seed}");
                let distinct = seen.iter().filter(|&&n| n > 0).count();
                let exact = matches!(kind, AccelKind::Grid)
                    || (kind == AccelKind::Octree && distinct < 48)
                    || matches!(
                        kind,
                        AccelKind::None
                            | AccelKind::Spheres
                            | AccelKind::SphereTree
                            | AccelKind::Bvh2
                            | AccelKind::Bvh
                    );
                if exact {
                    assert!(
                        seen.iter().all(|&n| n <= 1),
                        "{kind} seed {seed}: an item tested twice for {ray:?}"
                    );
                }
            }
        }
    }
}

/// Renders every example scene small with every accelerator: the same image, bit for bit.
#[test]
fn example_scenes_render_identically_with_every_accelerator() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("scenes/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 3, "{files:?}");
    for path in files {
        let mut desc = load_scene_file(&path).unwrap_or_else(|e| panic!("{e}"));
        desc.render.width = 48;
        desc.render.height = 27;
        desc.render.samples = 1;
        let scene = Scene::build(desc).expect("example scene builds");
        let options = RenderOptions::default();
        let reference = render(&scene.clone().with_accel(AccelKind::None), &options);
        for kind in AccelKind::ALL.into_iter().skip(1) {
            let out = render(&scene.clone().with_accel(kind), &options);
            let differing = reference
                .image
                .pixels
                .iter()
                .zip(&out.image.pixels)
                .filter(|(a, b)| a.to_array().map(f32::to_bits) != b.to_array().map(f32::to_bits))
                .count();
            assert_eq!(differing, 0, "{}: {kind} differs", path.display());
            // Same rays traced (the images agree, so the recursion did too).
            assert_eq!(out.stats.total_rays(), reference.stats.total_rays());
        }
    }
}

/// `Cuboid::intersect` with a ray in a face plane (`dir.y == 0`, `origin.y == max.y`):
/// `0 · inf = NaN` in the slab test once dropped the x slab, reporting a hit at x = 1.18
/// on a box spanning x ∈ [−4, −2]. Parallel axes are now decided by the origin.
#[test]
fn cuboid_ray_in_face_plane_misses() {
    let b = Cuboid::new(Vec3::new(-4.0, -2.0, 2.0), Vec3::new(-2.0, 0.0, 4.0));
    let ray = Ray::new(
        Vec3::new(1.0, 0.0, 4.2),
        Vec3::new(0.66, 0.0, -0.75).normalize(),
    );
    assert_eq!(b.intersect(&ray, f32::INFINITY), None);
}

/// Rays with a NaN or an infinity in their origin, direction or time (a degenerate normal
/// upstream can make one) hit nothing in a scene, whatever the accelerator (some shapes
/// would still find a `t` from the other components, and then the answer depended on
/// the accelerator), and they break no accelerator that is asked directly.
#[test]
fn non_finite_rays_hit_nothing_with_every_accelerator() {
    let nan = f32::NAN;
    let inf = f32::INFINITY;
    let mut rays = vec![
        Ray::new(Vec3::splat(nan), Vec3::X),
        Ray::new(Vec3::ZERO, Vec3::new(nan, 0.0, 1.0)),
        Ray::new(Vec3::ZERO, Vec3::splat(nan)),
        Ray::new(Vec3::new(inf, 0.0, 0.0), Vec3::X),
        Ray::new(Vec3::new(-inf, 0.1, 0.2), Vec3::X),
        Ray::new(Vec3::ZERO, Vec3::new(inf, 0.0, 0.0)),
        Ray::new(Vec3::new(0.1, nan, 0.0), Vec3::Z),
    ];
    rays.push(Ray {
        time: nan,
        ..Ray::new(Vec3::ZERO, Vec3::Z)
    });
    for seed in 0..60u64 {
        let (desc, _) = random_scene(seed);
        let reference = Scene::build(desc).expect("random scene builds");
        for kind in AccelKind::ALL {
            let scene = reference.clone().with_accel(kind);
            for ray in &rays {
                let mut s = TraversalStats::default();
                let hit = scene.intersect(ray, f32::INFINITY, &mut s);
                let blocked = scene.occluded(ray, 1e9, &mut s);
                assert!(
                    hit.is_none() && !blocked,
                    "seed {seed}, {kind}, {ray:?}: {hit:?}"
                );
                // The accelerator itself, asked without the scene's check: no panic.
                let c = scene
                    .accel()
                    .closest(ray, f32::INFINITY, &mut s, |_, _| None);
                assert!(c.triangle.is_none(), "seed {seed}, {kind}, {ray:?}");
                assert!(!scene.accel().any(ray, 1e9, &mut s, |_, _| false));
            }
        }
    }
}

/// Every accelerator's memory is bounded by a linear function of the item count,
/// however the items overlap (a grid's cells once listed every one of 20,000 identical
/// spheres: 6 GB), and it still finds what `none` finds.
#[test]
fn memory_is_linear_in_the_items_however_they_overlap() {
    const N: usize = 6000;
    /// Bytes per item, and a constant, that no accelerator's structure exceeds.
    const PER_ITEM: usize = 160;
    const BASE: usize = 64 << 10;
    let mut r = Random(Rng::new(22));
    for (name, bounds) in common::overlapping_boxes(&mut r, N) {
        let rays: Vec<Ray> = (0..40)
            .map(|_| {
                let o = r.dir() * 3.0;
                Ray::new(o, (r.point(1.6) - o).normalize())
            })
            .collect();
        // Each item is hit where the ray enters its box (or leaves it, from inside).
        let hit = |ray: &Ray, i: u32, t_max: f32| {
            let (t0, t1) = bounds[i as usize].hit_interval(ray, ray.dir.recip(), 0.0, t_max)?;
            let t = if t0 > 0.0 { t0 } else { t1 };
            (t > 0.0 && t < t_max).then_some(t)
        };
        let reference = Accel::build(AccelKind::None, &bounds);
        let mut s = TraversalStats::default();
        let want: Vec<(u32, bool)> = rays
            .iter()
            .map(|ray| {
                let c = reference.closest(ray, 100.0, &mut s, |i, t| hit(ray, i, t));
                let a = reference.any(ray, 100.0, &mut s, |i, t| hit(ray, i, t).is_some());
                (c.t.to_bits(), a)
            })
            .collect();
        // Some rays hit, some miss.
        assert!(
            want.iter().any(|w| w.1) && !want.iter().all(|w| w.1),
            "{name}"
        );
        for kind in AccelKind::ALL {
            let accel = Accel::build(kind, &bounds);
            let bytes = accel.memory_bytes();
            assert!(
                bytes <= PER_ITEM * N + BASE,
                "{kind} over {N} {name} boxes: {bytes} bytes"
            );
            for (ray, want) in rays.iter().zip(&want) {
                let c = accel.closest(ray, 100.0, &mut s, |i, t| hit(ray, i, t));
                let a = accel.any(ray, 100.0, &mut s, |i, t| hit(ray, i, t).is_some());
                assert_eq!((c.t.to_bits(), a), *want, "{kind}, {name}, {ray:?}");
            }
        }
    }
}
