//! Moving objects inside the accelerators, in the style of `accel_conformance.rs`: on
//! seeded random scenes mixing still and moving objects (velocities and keyframes with
//! rotation and scale, every bounded shape, some with their own transform, planes), the
//! closest hit of a ray at a random time in the shutter must be the same primitive at the
//! same `t` with every accelerator as with `none`, and `none`'s must be the hit computed
//! directly from each object's placement at that time. Then a scene of 1000 moving spheres
//! must cost far fewer than 1000 tests per ray.

mod common;

use glam::Affine3A;
use whitted::accel::{AccelKind, TraversalStats};
use whitted::math::{Motion, Rng};
use whitted::prelude::*;
use whitted::scene::MovingObjectDesc;

use common::Random;

struct Placed {
    shape: Shape,
    base: Option<Transform>,
    motion: Option<Motion>,
}

/// A random scene, with each object's shape, transform and motion kept for the direct
/// reference.
fn random_scene(seed: u64) -> (SceneDesc, Vec<Placed>) {
    let mut r = Random(Rng::new(seed ^ 0x5eed));
    let mut desc = SceneDesc::default();
    let a = r.f(-1.0, 1.0);
    desc.optics.shutter = [a, a + r.f(0.0, 2.0)];
    let m = desc.add_material(Material::colored(Color::splat(0.5)));
    let n = 1 + r.below(if seed.is_multiple_of(4) { 300 } else { 60 });
    let mut placed = Vec::new();
    for _ in 0..n {
        let (c, s) = (r.point(5.0), r.f(0.05, 1.2));
        let shape = r.shape(c, s);
        let base = (r.below(4) == 0).then(|| {
            Transform::new(Affine3A::from_scale_rotation_translation(
                Vec3::new(r.f(0.5, 2.0), r.f(0.5, 2.0), r.f(0.5, 2.0)),
                r.rotation(),
                r.point(1.0),
            ))
            .expect("invertible")
        });
        let motion = (r.below(3) != 0).then(|| r.motion(desc.optics.shutter));
        let object = ObjectDesc {
            name: None,
            shape: shape.clone(),
            transform: base,
            material: m,
        };
        match &motion {
            Some(motion) => desc.moving.push(MovingObjectDesc {
                object,
                motion: motion.clone(),
            }),
            None => desc.objects.push(object),
        }
        placed.push(Placed {
            shape,
            base,
            motion,
        });
    }
    if seed.is_multiple_of(3) {
        let plane = Plane::new(Vec3::new(0.0, -6.0, 0.0), Vec3::Y);
        desc.add_object(plane.clone(), m);
        placed.push(Placed {
            shape: plane.into(),
            base: None,
            motion: None,
        });
    }
    (desc, placed)
}

/// The closest `t` over every object placed where its motion puts it at the ray's time.
fn direct_closest(placed: &[Placed], ray: &Ray, t_max: f32) -> Option<f32> {
    let mut best: Option<f32> = None;
    for p in placed {
        let tf = match &p.motion {
            Some(m) => m.transform_at(ray.time, p.base.as_ref()),
            None => p.base,
        };
        let local = tf.map_or(*ray, |tf| tf.ray_to_object(ray));
        let limit = best.unwrap_or(t_max);
        if let Some(h) = p.shape.intersect(&local, limit) {
            best = Some(h.t);
        }
    }
    best
}

fn relative(a: f32, b: f32) -> f32 {
    (a - b).abs() / a.abs().max(b.abs()).max(f32::MIN_POSITIVE)
}

#[test]
fn moving_scenes_agree_with_none_in_every_accelerator() {
    let mut checked = [0u64; AccelKind::ALL.len()];
    let mut hits = 0u64;
    let mut moving_hits = 0u64;
    for seed in 0..160u64 {
        let (desc, placed) = random_scene(seed);
        let shutter = desc.optics.shutter;
        let reference = Scene::build(desc)
            .expect("random scene builds")
            .with_accel(AccelKind::None);
        let mut r = Random(Rng::new(seed.wrapping_mul(77) + 1));
        let rays: Vec<(Ray, f32)> = (0..200)
            .map(|k| {
                let origin = r.point(8.0);
                // Half the rays aimed at the middle of the scene, half anywhere.
                let dir = if k % 2 == 0 {
                    (r.point(3.0) - origin).normalize()
                } else {
                    r.dir()
                };
                let time = shutter[0] + (shutter[1] - shutter[0]) * r.f(0.0, 1.0);
                let t_max = if k % 5 == 0 {
                    r.f(0.5, 10.0)
                } else {
                    f32::INFINITY
                };
                (Ray { origin, dir, time }, t_max)
            })
            .collect();
        let expected: Vec<_> = rays
            .iter()
            .map(|(ray, t_max)| {
                let mut s = TraversalStats::default();
                let hit = reference.intersect(ray, *t_max, &mut s);
                let any = reference.occluded(ray, *t_max, &mut s);
                // `none` is itself checked against the placements computed here.
                let direct = direct_closest(&placed, ray, *t_max);
                match (hit, direct) {
                    (None, None) => {}
                    // Rounding scales with the coordinates (up to ~10 here), not with t:
                    // the scene shifts a moving ray, the reference inverts a matrix.
                    (Some(h), Some(t)) => assert!(
                        (h.t - t).abs() <= 1e-5 * (1.0 + h.t.max(t)),
                        "seed {seed}: none {} vs direct {t} for {ray:?}",
                        h.t
                    ),
                    _ => panic!("seed {seed}: none {hit:?} vs direct {direct:?} for {ray:?}"),
                }
                assert_eq!(any, hit.is_some(), "seed {seed}: any-hit vs closest");
                (hit, any)
            })
            .collect();
        let moving = reference.moving_start()..reference.moving_start() + reference.moving().len();
        for (k, &kind) in AccelKind::ALL.iter().enumerate().skip(1) {
            let scene = reference.clone().with_accel(kind);
            for ((ray, t_max), (want, want_any)) in rays.iter().zip(&expected) {
                let mut s = TraversalStats::default();
                let got = scene.intersect(ray, *t_max, &mut s);
                let ctx = || format!("seed {seed}, {kind}, {ray:?}, t_max {t_max}");
                match (want, &got) {
                    (None, None) => {}
                    (Some(w), Some(g)) => {
                        if w.primitive == g.primitive {
                            assert!(relative(w.t, g.t) <= 1e-5, "{}", ctx());
                            assert!((w.point - g.point).length() <= 1e-4 * (1.0 + w.t));
                            assert!((w.normal - g.normal).length() <= 1e-4, "{}", ctx());
                        } else {
                            assert_eq!(w.t, g.t, "{}: {w:?} vs {g:?}", ctx());
                        }
                        if k == 1 {
                            hits += 1;
                            moving_hits += moving.contains(&(w.primitive as usize)) as u64;
                        }
                    }
                    _ => panic!("{}: expected {want:?}, got {got:?}", ctx()),
                }
                assert_eq!(scene.occluded(ray, *t_max, &mut s), *want_any, "{}", ctx());
                checked[k] += 1;
            }
        }
    }
    eprintln!("checked {checked:?}; {hits} hits, {moving_hits} on moving objects");
    assert!(checked[1..].iter().all(|&n| n == 160 * 200), "{checked:?}");
    // The rays do find moving objects, and still ones.
    assert!(
        moving_hits > 3000 && hits - moving_hits > 1500,
        "{hits} {moving_hits}"
    );
}

/// 1000 spheres moving in all directions, a ray through them: the accelerator tests a
/// few of them, not all 1000, and finds the same hits as `none`.
#[test]
fn a_thousand_moving_spheres_are_not_a_thousand_tests_per_ray() {
    let mut r = Random(Rng::new(3));
    let mut desc = SceneDesc::default();
    desc.optics.shutter = [0.0, 1.0];
    let m = desc.add_material(Material::default());
    for _ in 0..1000 {
        desc.moving.push(MovingObjectDesc {
            object: ObjectDesc {
                name: None,
                shape: Sphere::new(r.point(20.0), 0.3).into(),
                transform: None,
                material: m,
            },
            motion: Motion::Velocity(r.point(1.0)),
        });
    }
    let reference = Scene::build(desc).unwrap().with_accel(AccelKind::None);
    let rays: Vec<Ray> = (0..2000)
        .map(|_| Ray {
            origin: r.point(25.0),
            dir: r.dir(),
            time: r.f(0.0, 1.0),
        })
        .collect();
    let tests_per_ray = |scene: &Scene| {
        let mut s = TraversalStats::default();
        let hits: Vec<_> = rays
            .iter()
            .map(|ray| {
                scene
                    .intersect(ray, f32::INFINITY, &mut s)
                    .map(|h| h.primitive)
            })
            .collect();
        (s.primitive_tests as f64 / rays.len() as f64, hits)
    };
    let (brute, want) = tests_per_ray(&reference);
    assert_eq!(brute, 1000.0);
    assert!(want.iter().filter(|h| h.is_some()).count() > 100);
    for kind in [
        AccelKind::Bvh2,
        AccelKind::Bvh,
        AccelKind::Grid,
        AccelKind::Octree,
    ] {
        let (tests, got) = tests_per_ray(&reference.clone().with_accel(kind));
        eprintln!("{kind}: {tests:.1} tests per ray");
        assert!(tests < 40.0, "{kind}: {tests} tests per ray");
        assert_eq!(got, want, "{kind}");
    }
}
