//! The wide BVH against brute force, and its AVX2 lanes against the portable ones.

use super::*;
use crate::math::Rng;

const PORTABLE: TraceOptions = TraceOptions {
    portable: true,
    packets: false,
};

fn point(rng: &mut Rng, half: f32) -> Vec3 {
    Vec3::new(
        (rng.next_f32() * 2.0 - 1.0) * half,
        (rng.next_f32() * 2.0 - 1.0) * half,
        (rng.next_f32() * 2.0 - 1.0) * half,
    )
}

/// Random small triangles in [−1, 1]³, some axis-aligned and some degenerate, and a few
/// exact duplicates.
fn soup(seed: u64, n: usize) -> Vec<[Vec3; 3]> {
    let mut rng = Rng::new(seed);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let c = point(&mut rng, 1.0);
        let mut t = [
            c + point(&mut rng, 0.1),
            c + point(&mut rng, 0.1),
            c + point(&mut rng, 0.1),
        ];
        match out.len() % 17 {
            3 => t.iter_mut().for_each(|v| v.z = c.z), // flat in z: a flat box
            5 => t[2] = t[1],                          // degenerate: never hit
            7 if !out.is_empty() => t = out[out.len() - 1],
            _ => {}
        }
        out.push(t);
    }
    out
}

fn rays(seed: u64, n: usize) -> Vec<TriangleRay> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|k| {
            let origin = if k % 3 == 0 {
                point(&mut rng, 1.0) // inside the soup
            } else {
                point(&mut rng, 1.0).normalize_or(Vec3::X) * 3.0
            };
            let mut dir = (point(&mut rng, 0.9) - origin).normalize_or(Vec3::Y);
            if k % 5 == 0 {
                // axis-parallel
                let a = dir.abs().max_position();
                dir = Vec3::ZERO;
                dir[a] = if origin[a] > 0.0 { -1.0 } else { 1.0 };
            }
            let t_max = if k % 4 == 0 { 1.5 } else { f32::INFINITY };
            TriangleRay {
                origin,
                dir,
                t_min: 0.0,
                t_max,
            }
        })
        .collect()
}

/// Möller–Trumbore with the division first, one triangle at a time.
fn brute(tris: &[[Vec3; 3]], r: &TriangleRay) -> Hit {
    let mut best = Hit::MISS;
    let mut t_max = r.t_max;
    for (i, [v0, v1, v2]) in tris.iter().enumerate() {
        let (e1, e2) = (*v1 - *v0, *v2 - *v0);
        let p = r.dir.cross(e2);
        let det = e1.dot(p);
        if det == 0.0 {
            continue;
        }
        let s = r.origin - *v0;
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = r.dir.dot(q) / det;
        if u < 0.0 || v < 0.0 || u + v > 1.0 {
            continue;
        }
        let t = e2.dot(q) / det;
        if t > r.t_min && t < t_max {
            t_max = t;
            best = Hit { t, prim: i as u32 };
        }
    }
    best
}

#[test]
fn triangle_bvh_finds_the_brute_force_hits() {
    for (seed, n) in [(1u64, 1usize), (2, 7), (3, 9), (4, 300), (5, 3000)] {
        let tris = soup(seed, n);
        let bvh = TriangleBvh::build(&tris);
        let rays = rays(seed + 100, 2000);
        let mut hits = vec![Hit::MISS; rays.len()];
        let mut any = vec![false; rays.len()];
        let mut hits_p = hits.clone();
        let mut any_p = any.clone();
        bvh.closest_batch(&rays, &mut hits, TraceOptions::default());
        bvh.any_batch(&rays, &mut any, TraceOptions::default());
        bvh.closest_batch(&rays, &mut hits_p, PORTABLE);
        bvh.any_batch(&rays, &mut any_p, PORTABLE);
        let (mut agree, mut hit, mut lanes_differ) = (0, 0, 0);
        for (k, r) in rays.iter().enumerate() {
            let want = brute(&tris, r);
            hit += (want.prim != u32::MAX) as usize;
            // Barycentrics rounded differently (fused vs not) may flip a ray grazing an
            // edge; the t of the same triangle must agree closely.
            if want.prim == hits[k].prim {
                agree += 1;
                if want.prim != u32::MAX {
                    assert!((want.t - hits[k].t).abs() <= 1e-5 * want.t.abs().max(1.0));
                }
            } else if want.prim != u32::MAX && hits[k].prim != u32::MAX {
                // Same t: a duplicate triangle.
                assert!(
                    (want.t - hits[k].t).abs() <= 1e-5 * want.t.abs().max(1.0),
                    "{r:?}"
                );
                agree += 1;
            }
            assert_eq!(
                any[k],
                hits[k].prim != u32::MAX,
                "any-hit vs closest, ray {k}"
            );
            // FMA (AVX2) and separate multiply-adds (portable) round differently: the
            // same triangle, t within a few ulps, apart from a ray grazing an edge.
            if hits[k].prim == hits_p[k].prim {
                assert!(
                    hits[k].prim == u32::MAX
                        || ((hits[k].t - hits_p[k].t).abs() <= 1e-5 * hits[k].t.abs().max(1.0))
                );
            } else {
                lanes_differ += 1;
            }
            lanes_differ += (any[k] != any_p[k]) as usize;
        }
        assert!(
            lanes_differ <= 2,
            "seed {seed}: avx2 and portable differ on {lanes_differ} rays"
        );
        assert!(
            agree >= rays.len() - rays.len() / 500,
            "seed {seed}: {agree} of {}",
            rays.len()
        );
        if n >= 300 {
            assert!(
                hit > rays.len() / 10,
                "the rays should hit something: {hit}"
            );
        }
    }
}

#[test]
fn leaves_hold_at_most_eight_and_every_triangle_once() {
    let tris = soup(9, 5000);
    let bounds: Vec<Aabb> = tris.iter().map(|t| Aabb::from_points(*t)).collect();
    let c = build::build(&bounds);
    let mut seen = vec![0u32; tris.len()];
    for &(first, count) in &c.leaves {
        assert!((1..=MAX_LEAF as u32).contains(&count));
        for &i in &c.items[first as usize..(first + count) as usize] {
            seen[i as usize] += 1;
        }
    }
    assert!(seen.iter().all(|&n| n == 1));
    // Every node but the root is referenced exactly once.
    let mut refs = vec![0u32; c.nodes.len()];
    for n in &c.nodes {
        for &r in &n.child {
            if r != EMPTY_SLOT && r & LEAF_BIT == 0 {
                refs[r as usize] += 1;
            }
        }
    }
    assert_eq!(refs[0], 0);
    assert!(refs[1..].iter().all(|&n| n == 1));
}

#[test]
fn empty_and_non_finite_inputs_are_harmless() {
    let bvh = TriangleBvh::build(&[]);
    let r = TriangleRay {
        origin: Vec3::ZERO,
        dir: Vec3::X,
        t_min: 0.0,
        t_max: f32::INFINITY,
    };
    let mut h = [Hit { t: 0.0, prim: 0 }];
    bvh.closest_batch(&[r], &mut h, TraceOptions::default());
    assert_eq!(h[0], Hit::MISS);
    let nan = [
        [Vec3::NAN, Vec3::X, Vec3::Y],
        [
            Vec3::new(1.0, -1.0, -1.0),
            Vec3::new(1.0, 1.0, -1.0),
            Vec3::new(1.0, 0.0, 1.0),
        ],
    ];
    let bvh = TriangleBvh::build(&nan);
    bvh.closest_batch(&[r], &mut h, TraceOptions::default());
    assert_eq!(h[0].prim, 1);
    assert!((h[0].t - 1.0).abs() < 1e-6);
    let w = WideBvh::build(&[]);
    let mut s = TraversalStats::default();
    let ray = Ray::new(Vec3::ZERO, Vec3::X);
    assert_eq!(w.closest(&ray, 5.0, &mut s, |_, _| Some(1.0)), 5.0);
    assert!(!w.any(&ray, 5.0, &mut s, |_, _| true));
}

#[test]
fn hand_placed_triangle_is_hit_at_the_right_t() {
    // The triangle x + y + z = 1 in the positive octant; the ray along the diagonal
    // reaches it at t = 1/√3 · … = √3 / 3.
    let tri = [[Vec3::X, Vec3::Y, Vec3::Z]];
    let bvh = TriangleBvh::build(&tri);
    let r = TriangleRay {
        origin: Vec3::ZERO,
        dir: Vec3::ONE.normalize(),
        t_min: 0.0,
        t_max: f32::INFINITY,
    };
    let mut h = [Hit::MISS];
    bvh.closest_batch(&[r], &mut h, TraceOptions::default());
    assert_eq!(h[0].prim, 0);
    assert!((h[0].t - 3f32.sqrt() / 3.0).abs() < 1e-6, "{}", h[0].t);
    // t_max before the plane, and t_min past it: no hit.
    for (t_min, t_max) in [(0.0, 0.5), (0.6, 9.0)] {
        bvh.closest_batch(
            &[TriangleRay { t_min, t_max, ..r }],
            &mut h,
            TraceOptions::default(),
        );
        assert_eq!(h[0], Hit::MISS);
    }
}

#[test]
fn wide_bvh_portable_and_simd_agree_on_generic_items() {
    let tris = soup(11, 2000);
    let bounds: Vec<Aabb> = tris.iter().map(|t| Aabb::from_points(*t)).collect();
    let w = WideBvh::build(&bounds);
    for r in rays(12, 500) {
        let ray = Ray::new(r.origin, r.dir);
        let inv = ray.dir.recip();
        let f = |i: u32, t_max: f32| {
            let (t0, _) = bounds[i as usize].hit_interval(&ray, inv, 0.0, t_max)?;
            (t0 > 0.0 && t0 < t_max).then_some(t0)
        };
        let (mut a, mut b) = (TraversalStats::default(), TraversalStats::default());
        let ta = w.closest(&ray, r.t_max, &mut a, f);
        let tb = w.closest_portable(&ray, r.t_max, &mut b, f);
        // The items' own test decides t, the lanes only which boxes are entered: the
        // same answer (a box entered at a rounding boundary may differ in the counts).
        assert_eq!(ta, tb);
        assert!(a.primitive_tests.abs_diff(b.primitive_tests) <= 8);
    }
}

/// Camera-like rays: one origin, directions through a small grid, in rows.
fn camera_rays(origin: Vec3, side: usize) -> Vec<TriangleRay> {
    let fwd = (Vec3::ZERO - origin).normalize();
    let right = fwd.cross(Vec3::Y).normalize();
    let up = right.cross(fwd);
    (0..side * side)
        .map(|k| {
            let (x, y) = ((k % side) as f32, (k / side) as f32);
            // 1/600 of a radian apart, as neighbouring pixels of a 40° view 1024 wide are.
            let s = 1.0 / 600.0;
            let h = 0.5 * side as f32 * s;
            let dir = (fwd + right * (x * s - h) + up * (h - y * s)).normalize();
            TriangleRay {
                origin,
                dir,
                t_min: 0.0,
                t_max: f32::INFINITY,
            }
        })
        .collect()
}

#[test]
fn packets_find_the_single_ray_hits_with_less_node_work() {
    let tris = soup(21, 4000);
    let bvh = TriangleBvh::build(&tris);
    let rays = camera_rays(Vec3::new(0.5, 0.8, 3.0), 64);
    let o: Vec<Vec3> = rays[..16].iter().map(|r| r.origin).collect();
    let d: Vec<Vec3> = rays[..16].iter().map(|r| r.dir).collect();
    assert!(super::packet::packet_bounds(Portable, &o, &d, 0.0, 1e-3).is_some());
    let mut packed = vec![Hit::MISS; rays.len()];
    let mut any = vec![false; rays.len()];
    let packets = TraceOptions {
        packets: true,
        ..TraceOptions::default()
    };
    bvh.closest_batch(&rays, &mut packed, packets);
    bvh.any_batch(&rays, &mut any, packets);
    let (mut hits, mut single) = (0, TraversalStats::default());
    for (k, r) in rays.iter().enumerate() {
        let one = bvh.closest_one(Portable, r, &mut single);
        assert_eq!(one.prim, packed[k].prim, "ray {k}");
        assert_eq!(any[k], one.prim != u32::MAX, "ray {k}");
        hits += (one.prim != u32::MAX) as usize;
    }
    assert!(hits > rays.len() / 4, "{hits}");
    let (work, _) = bvh.count_work(&rays, packets);
    assert!(
        work.nodes * 2 < single.nodes,
        "packets: {} node visits, single rays: {}",
        work.nodes,
        single.nodes
    );
}
