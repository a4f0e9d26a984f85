//! The scene's batched queries (`Scene::intersect_packet`, `occluded_packet`: sixteen rays
//! at once through the wide BVH's packets and streams, the wavefront's way into a large
//! scene) against its single-ray queries (`intersect`, `occluded`: the reference's), on
//! seeded random scenes of baked and instanced meshes, spheres and other shapes, moving
//! objects, a floor plane and some glass: camera-like packets from one eye, shadow-like
//! packets from neighbouring points towards one light, and scattered rays, each at its
//! own time in the shutter. Every ray must get the same primitive at the same `t` (bit
//! for bit; where the rule for coincident surfaces moved the hit from glass to what lies
//! flush behind it, within 1e-5, as the reference computes that `t` along a shifted ray)
//! and the same any-hit answer, whichever way the rays are walked and on every
//! accelerator; the packets must do less node work than single rays.

mod common;

use std::sync::Arc;
use whitted::accel::wide::{PACKET, Tracing};
use whitted::accel::{AccelKind, TraversalStats};
use whitted::math::Rng;
use whitted::prelude::*;
use whitted::scene::{MeshObjectDesc, MovingObjectDesc};

use common::Random;

const TRACINGS: [Tracing; 4] = [
    Tracing::Auto,
    Tracing::Packets,
    Tracing::Stream,
    Tracing::Single,
];

fn random_scene(seed: u64) -> SceneDesc {
    let mut r = Random(Rng::new(7700 + seed));
    let mut desc = SceneDesc::default();
    desc.render.width = 8;
    desc.render.height = 8;
    desc.optics.shutter = [0.0, 1.0];
    let m = desc.add_material(Material::colored(Color::splat(0.5)));
    let glass = desc.add_material(Material {
        transmission: 0.9,
        ior: 1.5,
        ..Material::colored(Color::splat(0.9))
    });
    let side = 8 + r.below(24);
    let torus = Arc::new(common::bumpy_torus(&mut r, side));
    for k in 0..3 {
        desc.meshes.push(MeshObjectDesc {
            name: None,
            mesh: torus.clone(),
            transform: (k > 0).then(|| r.transform()),
            material: Some(if k == 1 && seed.is_multiple_of(3) {
                glass
            } else {
                m
            }),
            shared: k == 2,
            motion: None,
        });
    }
    for _ in 0..40 + r.below(60) {
        let (c, s) = (r.point(2.5), r.size(0.05, 0.4));
        let shape = r.shape(c, s);
        let transform = r.chance(0.2).then(|| r.transform());
        let material = if r.chance(0.1) { glass } else { m };
        let object = ObjectDesc {
            name: None,
            shape,
            transform,
            material,
        };
        if r.chance(0.15) {
            desc.moving.push(MovingObjectDesc {
                object,
                motion: r.motion(desc.optics.shutter),
            });
        } else {
            desc.objects.push(object);
        }
    }
    desc.objects.push(ObjectDesc {
        name: None,
        shape: Plane::new(Vec3::new(0.0, -1.5, 0.0), Vec3::Y).into(),
        transform: None,
        material: m,
    });
    desc
}

/// Packets of sixteen rays with their extents: camera rows (one eye), shadow rays from
/// neighbouring points to one light, scattered rays.
fn packets(r: &mut Random, scene: &Scene) -> Vec<(&'static str, Vec<(Ray, f32)>)> {
    let mut out = Vec::new();
    let timed = |mut ray: Ray, r: &mut Random| {
        ray.time = r.f(0.0, 1.0);
        ray
    };
    for _ in 0..24 {
        let eye = r.point(1.0) + Vec3::new(0.0, 1.0, -6.0);
        let at = r.point(1.5);
        let fwd = (at - eye).normalize();
        let right = fwd.cross(Vec3::Y).normalize();
        let up = right.cross(fwd);
        let rays = (0..PACKET)
            .map(|k| {
                let (x, y) = ((k % 8) as f32, (k / 8) as f32);
                let d = fwd + right * ((x - 4.0) / 400.0) + up * ((y - 1.0) / 400.0);
                (timed(Ray::new(eye, d.normalize()), r), f32::INFINITY)
            })
            .collect();
        out.push(("camera", rays));
    }
    for _ in 0..24 {
        let light = r.point(2.0) + Vec3::new(0.0, 6.0, 0.0);
        // Points on what a camera row sees, from one eye.
        let eye = r.point(1.0) + Vec3::new(0.0, 1.0, -6.0);
        let at = r.point(1.5);
        let mut rays = Vec::new();
        for k in 0..PACKET {
            let d = (at + Vec3::new(k as f32 * 0.01, 0.0, 0.0) - eye).normalize();
            let mut s = TraversalStats::default();
            let p = match scene.intersect(&Ray::new(eye, d), f32::INFINITY, &mut s) {
                Some(h) => h.point + h.normal * 1e-3,
                None => eye + d * 5.0,
            };
            let to = light - p;
            rays.push((timed(Ray::new(p, to / to.length()), r), to.length()));
        }
        out.push(("shadow", rays));
    }
    for _ in 0..24 {
        let rays = (0..1 + r.below(PACKET as u32))
            .map(|_| {
                let o = r.point(3.0);
                let t_max = if r.chance(0.3) {
                    r.size(0.1, 6.0)
                } else {
                    f32::INFINITY
                };
                (timed(Ray::new(o, r.dir()), r), t_max)
            })
            .collect();
        out.push(("scattered", rays));
    }
    out
}

#[test]
fn batched_queries_give_the_single_ray_answers() {
    let (mut checked, mut ties, mut moved, mut hits) = (0u64, 0u64, 0u64, 0u64);
    let (mut packet_nodes, mut single_nodes) = (0u64, 0u64);
    for seed in 0..12u64 {
        let built = Scene::build(random_scene(seed)).expect("random scene builds");
        assert!(built.primitives.len() > 48 && !built.moving().is_empty());
        let mut r = Random(Rng::new(seed));
        let packets = packets(&mut r, &built);
        for kind in [AccelKind::Bvh, AccelKind::Bvh2] {
            let scene = built.clone().with_accel(kind);
            for (what, p) in &packets {
                let rays: Vec<Ray> = p.iter().map(|(ray, _)| *ray).collect();
                let t_max: Vec<f32> = p.iter().map(|(_, t)| *t).collect();
                let mut s = TraversalStats::default();
                let want: Vec<_> = p
                    .iter()
                    .map(|(ray, t)| {
                        (
                            scene.intersect(ray, *t, &mut s),
                            scene.occluded(ray, *t, &mut s),
                        )
                    })
                    .collect();
                for tracing in TRACINGS {
                    let context = |k: usize| {
                        format!(
                            "seed {seed}, {kind}, {what}, {tracing:?}, ray {k}: {:?}",
                            p[k]
                        )
                    };
                    let mut got = vec![None; p.len()];
                    let mut stats = TraversalStats::default();
                    scene.intersect_packet(&rays, &t_max, tracing, &mut got, &mut stats);
                    let blocked = scene.occluded_packet(&rays, &t_max, tracing, &mut stats);
                    if kind == AccelKind::Bvh && *what == "camera" {
                        match tracing {
                            Tracing::Packets => packet_nodes += stats.nodes,
                            Tracing::Single => single_nodes += stats.nodes,
                            _ => {}
                        }
                    }
                    for (k, ((w, w_any), g)) in want.iter().zip(&got).enumerate() {
                        match (w, g) {
                            (None, None) => {}
                            (Some(w), Some((i, h))) if w.primitive == *i => {
                                hits += 1;
                                if w.t.to_bits() != h.t.to_bits() {
                                    // Only the coincident rule moves a hit off its ray.
                                    let rel = (w.t - h.t).abs() / w.t.abs().max(1e-6);
                                    assert!(rel <= 1e-5, "{}: t {} vs {}", context(k), w.t, h.t);
                                    moved += 1;
                                }
                            }
                            (Some(w), Some((i, h))) => {
                                assert_eq!(
                                    w.t.to_bits(),
                                    h.t.to_bits(),
                                    "{}: primitive {} expected, got {i}",
                                    context(k),
                                    w.primitive
                                );
                                ties += 1;
                            }
                            _ => panic!("{}: expected {w:?}, got {g:?}", context(k)),
                        }
                        assert_eq!(*w_any, blocked >> k & 1 == 1, "any-hit: {}", context(k));
                        checked += 1;
                    }
                }
            }
        }
    }
    eprintln!(
        "checked {checked} rays, {hits} hits, {ties} exact ties, {moved} moved by the coincident rule; \
         camera packets {packet_nodes} node visits against {single_nodes} one by one"
    );
    assert!(hits * 3 > checked, "{hits} hits of {checked}");
    assert!(ties * 100 < checked, "{ties} ties");
    assert!(moved * 100 < checked, "{moved} moved");
    assert!(
        packet_nodes * 3 < single_nodes,
        "packets: {packet_nodes} node visits, single rays: {single_nodes}"
    );
}

/// No ray, an empty scene and rays that are not finite: nothing is hit, nothing panics.
#[test]
fn batched_queries_of_nothing_and_of_non_finite_rays() {
    let empty = Scene::build(SceneDesc::default()).expect("empty scene builds");
    let big = Scene::build(random_scene(1)).expect("random scene builds");
    let nan = Ray::new(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Z);
    let inf = Ray::new(Vec3::ZERO, Vec3::new(f32::INFINITY, 1.0, 0.0));
    let fine = Ray::new(Vec3::new(0.0, 0.5, -6.0), Vec3::Z);
    for scene in [&empty, &big] {
        for tracing in TRACINGS {
            let mut s = TraversalStats::default();
            scene.intersect_packet(&[], &[], tracing, &mut [], &mut s);
            assert_eq!(scene.occluded_packet(&[], &[], tracing, &mut s), 0);
            let rays = [nan, inf, fine, nan];
            let t = [f32::INFINITY; 4];
            let mut got = [None; 4];
            scene.intersect_packet(&rays, &t, tracing, &mut got, &mut s);
            assert!(got[0].is_none() && got[1].is_none() && got[3].is_none());
            let blocked = scene.occluded_packet(&rays, &t, tracing, &mut s);
            assert_eq!(blocked & 0b1011, 0, "{tracing:?}");
            let want = scene.intersect(&fine, f32::INFINITY, &mut s);
            assert_eq!(
                got[2].map(|(i, h)| (i, h.t)),
                want.map(|w| (w.primitive, w.t))
            );
        }
    }
}
