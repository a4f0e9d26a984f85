//! The wide BVH against brute force, and its AVX2 lanes against the portable ones.

use super::block::{self, Block, BlockStore, block_hits};
use super::*;
use crate::geometry::{Mesh, intersect_triangle};
use crate::math::Rng;
use crate::simd::{Cpu, Isa, Kernel, LaneKind};

const PORTABLE: TraceOptions = TraceOptions {
    portable: true,
    tracing: Tracing::Auto,
    keep_order: false,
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

/// The soup as a mesh (three corners per triangle), for the scalar test.
fn soup_mesh(tris: &[[Vec3; 3]]) -> Mesh {
    Mesh {
        positions: tris.iter().flatten().copied().collect(),
        triangles: (0..tris.len() as u32)
            .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
            .collect(),
        ..Mesh::default()
    }
}

/// The scalar triangle test (the one `Triangle` and `MeshTriangle` use) on every
/// triangle, one at a time; on equal `t` the first triangle wins.
fn brute(mesh: &Mesh, r: &TriangleRay) -> Hit {
    assert_eq!(r.t_min, 0.0, "the scalar test counts hits with t > 0");
    let ray = Ray::new(r.origin, r.dir);
    let mut best = Hit::MISS;
    let mut t_max = r.t_max;
    for i in 0..mesh.triangle_count() as u32 {
        if let Some(h) = intersect_triangle(mesh, i, &ray, t_max) {
            t_max = h.t;
            best = Hit { t: h.t, prim: i };
        }
    }
    best
}

/// The block kernel is the scalar test: `got` has `want`'s t to the bit; only which of
/// two exact duplicates wins may differ.
fn assert_is_the_scalar_hit(tris: &[[Vec3; 3]], want: Hit, got: Hit, what: &str) {
    assert_eq!(want.t.to_bits(), got.t.to_bits(), "{what}");
    if want.prim != got.prim {
        assert_eq!(tris[want.prim as usize], tris[got.prim as usize], "{what}");
    }
}

#[test]
fn triangle_bvh_finds_the_scalar_hits_bit_for_bit() {
    for (seed, n) in [(1u64, 1usize), (2, 7), (3, 9), (4, 300), (5, 3000)] {
        let tris = soup(seed, n);
        let mesh = soup_mesh(&tris);
        let bvh = TriangleBvh::build(&tris).unwrap();
        let rays = rays(seed + 100, 2000);
        let mut hits = vec![Hit::MISS; rays.len()];
        let mut any = vec![false; rays.len()];
        let mut hits_p = hits.clone();
        let mut any_p = any.clone();
        bvh.closest_batch(&rays, &mut hits, TraceOptions::default());
        bvh.any_batch(&rays, &mut any, TraceOptions::default());
        bvh.closest_batch(&rays, &mut hits_p, PORTABLE);
        bvh.any_batch(&rays, &mut any_p, PORTABLE);
        let mut hit = 0;
        for (k, r) in rays.iter().enumerate() {
            let want = brute(&mesh, r);
            hit += (want.prim != u32::MAX) as usize;
            assert_is_the_scalar_hit(&tris, want, hits[k], &format!("seed {seed} ray {k}"));
            assert_eq!(
                any[k],
                want.prim != u32::MAX,
                "any-hit, seed {seed} ray {k}"
            );
            // AVX2 and portable lanes do the same operations: the same answers.
            assert_eq!(hits[k], hits_p[k], "lanes, seed {seed} ray {k}");
            assert_eq!(any[k], any_p[k], "lanes, seed {seed} ray {k}");
        }
        if n >= 300 {
            assert!(
                hit > rays.len() / 10,
                "the rays should hit something: {hit}"
            );
        }
    }
}

/// A tree large enough for its triangle blocks to go on a mapping of their own (2 MiB or
/// more, see `pages.rs`) reads them there as from the heap.
#[test]
fn a_tree_on_huge_pages_finds_the_scalar_hits() {
    let tris = soup(11, 56_000);
    let mesh = soup_mesh(&tris);
    let bvh = TriangleBvh::build(&tris).unwrap();
    #[cfg(target_os = "linux")]
    assert!(bvh.huge_pages(), "{} B of blocks", bvh.block_bytes());
    let rays = rays(12, 200);
    let mut hits = vec![Hit::MISS; rays.len()];
    bvh.closest_batch(&rays, &mut hits, TraceOptions::default());
    let mut hit = 0;
    for (k, r) in rays.iter().enumerate() {
        let want = brute(&mesh, r);
        hit += (want.prim != u32::MAX) as usize;
        assert_is_the_scalar_hit(&tris, want, hits[k], &format!("ray {k}"));
    }
    assert!(hit > rays.len() / 4, "the rays should hit: {hit}");
}

/// Triangles and rays that stress the scalar test's edge cases: shared edges and
/// vertices hit exactly, rays in the triangle's plane, tiny and huge triangles, and
/// unused lanes.
#[test]
fn block_kernel_is_the_scalar_test_bit_for_bit() {
    let mut rng = Rng::new(77);
    let mut tris = soup(31, 400);
    // A fan around the origin: rays through the centre hit shared edges and the vertex.
    for k in 0..8 {
        let a = k as f32 * std::f32::consts::TAU / 8.0;
        let b = (k + 1) as f32 * std::f32::consts::TAU / 8.0;
        tris.push([
            Vec3::ZERO,
            Vec3::new(a.cos(), a.sin(), 0.0),
            Vec3::new(b.cos(), b.sin(), 0.0),
        ]);
    }
    for s in [1e-6f32, 1e5] {
        for t in soup(32, 24) {
            tris.push(t.map(|v| v * s));
        }
    }
    let mesh = soup_mesh(&tris);
    let mut checked = [0usize; 2];
    // Blocks of every size from 1 to 8, packed one after another as the trees store them
    // (so a block's masked rows sit between other blocks' words and ids).
    let mut sizes = Vec::new();
    let mut words = Vec::new();
    let mut at = 0;
    while at < tris.len() {
        let n = (sizes.len() % 8 + 1).min(tris.len() - at);
        let tris: Vec<_> = (at..at + n)
            .map(|i| (i as u32, BlockTriangle::from_corners(tris[i])))
            .collect();
        assert_eq!(block::push(&mut words, &tris), at);
        sizes.push((at, n));
        at += n;
    }
    let store = BlockStore::from_packed(words);
    assert!(sizes.iter().filter(|s| s.1 == 1).count() > 5);
    for &(at, n) in &sizes {
        let chunk = &tris[at..at + n];
        let first = at as u32;
        let block = store.view().block(at, n);
        for k in 0..200 {
            let target = chunk[k % chunk.len()];
            let w = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
            let aim = match k % 4 {
                // On an edge midpoint or a vertex.
                0 => (target[0] + target[1]) * 0.5,
                1 => target[k % 3],
                _ => {
                    (target[0] * w[0] + target[1] * w[1] + target[2] * w[2]) / (w[0] + w[1] + w[2])
                }
            };
            let origin = if k % 7 == 0 {
                // In the plane of the triangle: det is (nearly) zero.
                target[0] + (target[1] - target[0]) * 3.0
            } else {
                aim + point(&mut rng, 1.0).normalize_or(Vec3::Z) * 2.0 * aim.length().max(1e-5)
            };
            let dir = aim - origin;
            let ray = Ray::new(origin, dir);
            let t_max = if k % 3 == 0 { 1.0 } else { f32::INFINITY };
            let check = |h: super::block::BlockHits, lanes: usize| {
                assert!(h.mask < 1 << chunk.len(), "no lane past the block");
                for lane in 0..8 {
                    let want = (lane < chunk.len())
                        .then(|| intersect_triangle(&mesh, first + lane as u32, &ray, t_max))
                        .flatten();
                    assert_eq!(h.mask >> lane & 1 == 1, want.is_some(), "lanes {lanes}");
                    if let Some(w) = want {
                        assert_eq!(
                            [h.t[lane], h.u[lane], h.v[lane]].map(f32::to_bits),
                            [w.t, w.u, w.v].map(f32::to_bits)
                        );
                    }
                }
            };
            let r = RayLanes::new(Portable, origin, dir, 0.0);
            let h = block_hits(Portable, block, &r, t_max);
            checked[0] += h.mask.count_ones() as usize;
            check(h, 0);
            if let Some(cpu) = Cpu::new(LaneKind::Avx2) {
                let h = cpu.run(BlockTest {
                    block,
                    origin,
                    dir,
                    t_max,
                });
                checked[1] += h.mask.count_ones() as usize;
                check(h, 1);
            }
        }
    }
    assert!(checked[0] > 2000, "{checked:?} lanes hit");
}

/// [`block_hits`] for one ray, on the lanes that run it.
struct BlockTest<'a> {
    block: Block<'a>,
    origin: Vec3,
    dir: Vec3,
    t_max: f32,
}

impl Kernel for BlockTest<'_> {
    type Output = super::block::BlockHits;
    #[inline(always)]
    fn run<S: Isa>(self, l: S) -> super::block::BlockHits {
        let r = RayLanes::new(l, self.origin, self.dir, 0.0);
        block_hits(l, self.block, &r, self.t_max)
    }
}

/// The scene's case: some items are triangles in blocks, others (here triangles too, so
/// that one scalar reference covers all) go through the callback, in the same leaves.
#[test]
fn wide_bvh_with_triangle_blocks_finds_the_scalar_hits() {
    let tris = soup(41, 3000);
    let mesh = soup_mesh(&tris);
    let bounds: Vec<Aabb> = tris.iter().map(|t| Aabb::from_points(*t)).collect();
    // Two of every three are blocks; the list stops short of the last items.
    let triangles: Vec<Option<BlockTriangle>> = tris[..2900]
        .iter()
        .enumerate()
        .map(|(i, &t)| (i % 3 != 1).then(|| BlockTriangle::from_corners(t)))
        .collect();
    let w = WideBvh::build_with_triangles(&bounds, &triangles);
    assert!(w.block_count() > 200, "{} blocks", w.block_count());
    let (mut from_blocks, mut from_callback) = (0, 0);
    for r in rays(42, 3000) {
        let want = brute(&mesh, &r);
        let ray = Ray::new(r.origin, r.dir);
        let calls = std::cell::Cell::new(0u64);
        let last = std::cell::Cell::new(None);
        let test = |i: u32, t_max: f32| {
            calls.set(calls.get() + 1);
            assert!(triangles.get(i as usize).copied().flatten().is_none());
            let h = intersect_triangle(&mesh, i, &ray, t_max)?;
            last.set(Some(i));
            Some(h.t)
        };
        let mut s = TraversalStats::default();
        let got = w.closest(&ray, r.t_max, &mut s, test);
        let last = last.get();
        assert!(s.primitive_tests >= calls.get());
        let mut sp = TraversalStats::default();
        assert_eq!(got, w.closest_portable(&ray, r.t_max, &mut sp, test));
        let item = match got.triangle {
            Some(h) => {
                from_blocks += 1;
                let sh = intersect_triangle(&mesh, h.item, &ray, f32::INFINITY).unwrap();
                assert_eq!(
                    [sh.t, sh.u, sh.v].map(f32::to_bits),
                    [got.t, h.u, h.v].map(f32::to_bits)
                );
                h.item
            }
            None if got.t < r.t_max => {
                from_callback += 1;
                last.unwrap()
            }
            None => u32::MAX,
        };
        let want_t = if want.prim == u32::MAX {
            r.t_max
        } else {
            want.t
        };
        assert_eq!(got.t.to_bits(), want_t.to_bits(), "{r:?}");
        if item != want.prim {
            assert_eq!(tris[item as usize], tris[want.prim as usize], "{r:?}");
        }
        let blocked = w.any(&ray, r.t_max, &mut s, |i, t_max| {
            intersect_triangle(&mesh, i, &ray, t_max).is_some()
        });
        assert_eq!(blocked, want.prim != u32::MAX);
        let blocked_p = w.any_portable(&ray, r.t_max, &mut s, |i, t_max| {
            intersect_triangle(&mesh, i, &ray, t_max).is_some()
        });
        assert_eq!(blocked, blocked_p);
    }
    assert!(
        from_blocks > 300 && from_callback > 100,
        "{from_blocks} {from_callback}"
    );
}

#[test]
fn leaves_hold_at_most_eight_and_every_triangle_once() {
    let tris = soup(9, 5000);
    let bounds: Vec<Aabb> = tris.iter().map(|t| Aabb::from_points(*t)).collect();
    let c = build::build(&bounds, |_| true);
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

/// Leaves of triangle blocks are filled up to eight (one kernel call whatever the count);
/// items tested one by one get the leaves the SAH prefers, much smaller.
#[test]
fn block_leaves_are_full_and_callback_leaves_small() {
    let tris = soup(13, 4000);
    let bounds: Vec<Aabb> = tris.iter().map(|t| Aabb::from_points(*t)).collect();
    let mean = |c: &build::Collapsed| c.items.len() as f64 / c.leaves.len() as f64;
    let blocks = build::build(&bounds, |_| true);
    let items = build::build(&bounds, |_| false);
    assert!(mean(&blocks) > 5.0, "{}", mean(&blocks));
    assert!(mean(&items) < 3.0, "{}", mean(&items));
    assert!(blocks.leaves.iter().all(|&(_, n)| n as usize <= MAX_LEAF));
    assert!(items.leaves.iter().all(|&(_, n)| n as usize <= MAX_LEAF));
    assert_eq!(items.items.len(), tris.len());
}

#[test]
fn empty_and_non_finite_inputs_are_harmless() {
    let bvh = TriangleBvh::build(&[]).unwrap();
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
    let bvh = TriangleBvh::build(&nan).unwrap();
    bvh.closest_batch(&[r], &mut h, TraceOptions::default());
    assert_eq!(h[0].prim, 1);
    assert!((h[0].t - 1.0).abs() < 1e-6);
    let w = WideBvh::build(&[]);
    let mut s = TraversalStats::default();
    let ray = Ray::new(Vec3::ZERO, Vec3::X);
    assert_eq!(w.closest(&ray, 5.0, &mut s, |_, _| Some(1.0)).t, 5.0);
    assert!(!w.any(&ray, 5.0, &mut s, |_, _| true));
}

/// Rays with a NaN or an infinity in their origin or direction miss, on every path:
/// their slab tests would otherwise enter every child, empty slots too.
#[test]
fn non_finite_rays_miss() {
    let tris = soup(41, 500);
    let bvh = TriangleBvh::build(&tris).unwrap();
    let bounds: Vec<Aabb> = tris
        .iter()
        .map(|t| Aabb::from_points(t.iter().copied()))
        .collect();
    let wide = WideBvh::build(&bounds);
    let bad = [
        (Vec3::splat(f32::NAN), Vec3::X),
        (Vec3::new(f32::INFINITY, 0.0, 0.0), Vec3::X),
        (Vec3::new(f32::NEG_INFINITY, 0.2, 0.1), Vec3::X),
        (Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 1.0)),
        (Vec3::ZERO, Vec3::new(f32::INFINITY, 0.0, 0.0)),
        (Vec3::ZERO, Vec3::splat(f32::NAN)),
    ];
    // Each bad ray among good ones, in runs long enough for packets.
    let good = rays(7, 40);
    let mut batch = Vec::new();
    for (origin, dir) in bad {
        batch.extend(good.iter().take(20));
        batch.push(TriangleRay {
            origin,
            dir,
            t_min: 0.0,
            t_max: f32::INFINITY,
        });
        let mut s = TraversalStats::default();
        let ray = Ray::new(origin, dir);
        assert!(wide.closest(&ray, 9.0, &mut s, |_, _| Some(1.0)).t == 9.0);
        assert!(!wide.any(&ray, 9.0, &mut s, |_, _| true));
    }
    let want = assert_every_walk_gives_the_single_ray_hits(&bvh, &batch);
    for k in (20..batch.len()).step_by(21) {
        assert_eq!(want[k], Hit::MISS, "ray {k}");
    }
}

#[test]
fn hand_placed_triangle_is_hit_at_the_right_t() {
    // The triangle x + y + z = 1 in the positive octant; the ray along the diagonal
    // reaches it at t = 1/√3 · … = √3 / 3.
    let tri = [[Vec3::X, Vec3::Y, Vec3::Z]];
    let bvh = TriangleBvh::build(&tri).unwrap();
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
    let bvh = TriangleBvh::build(&tris).unwrap();
    let rays = camera_rays(Vec3::new(0.5, 0.8, 3.0), 64);
    let o: Vec<Vec3> = rays[..16].iter().map(|r| r.origin).collect();
    let d: Vec<Vec3> = rays[..16].iter().map(|r| r.dir).collect();
    assert!(super::packet::packet_bounds(Portable, &o, &d, 0.0, 1e-3).is_some());
    let mut packed = vec![Hit::MISS; rays.len()];
    let mut any = vec![false; rays.len()];
    let packets = TraceOptions {
        tracing: Tracing::Packets,
        ..TraceOptions::default()
    };
    bvh.closest_batch(&rays, &mut packed, packets);
    bvh.any_batch(&rays, &mut any, packets);
    let (mut hits, mut single) = (0, TraversalStats::default());
    for (k, r) in rays.iter().enumerate() {
        let one = bvh.closest_one(Portable, bvh.view(), r, &mut single);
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

/// `rays` traced every way (each `Tracing`, AVX2 and portable lanes, sorted where the
/// batch would be and in the given order): the options and
/// the closest hits and any-hit answers they gave.
fn every_walk(bvh: &TriangleBvh, rays: &[TriangleRay]) -> Vec<(TraceOptions, Vec<Hit>, Vec<bool>)> {
    let mut out = Vec::new();
    for tracing in [
        Tracing::Auto,
        Tracing::Single,
        Tracing::Packets,
        Tracing::Stream,
    ] {
        for (portable, keep_order) in [(false, false), (true, false), (false, true)] {
            let opts = TraceOptions {
                portable,
                tracing,
                keep_order,
            };
            let mut hits = vec![Hit::MISS; rays.len()];
            let mut any = vec![false; rays.len()];
            bvh.closest_batch(rays, &mut hits, opts);
            bvh.any_batch(rays, &mut any, opts);
            out.push((opts, hits, any));
        }
    }
    out
}

/// Shadow rays towards `light` from `n` points on the triangles `tris` (a little off
/// each one, towards the light), in random order: an incoherent batch that sorting
/// makes coherent.
fn shadow_rays(tris: &[[Vec3; 3]], light: Vec3, n: usize, seed: u64) -> Vec<TriangleRay> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let [a, b, c] = tris[rng.next_u32() as usize % tris.len()];
            let (u, v) = (rng.next_f32(), rng.next_f32());
            let (u, v) = if u + v > 1.0 {
                (1.0 - u, 1.0 - v)
            } else {
                (u, v)
            };
            let p = a + (b - a) * u + (c - a) * v;
            let to = light - p;
            let dir = to.normalize_or(Vec3::Y);
            TriangleRay {
                origin: p + dir * 1e-4,
                dir,
                t_min: 0.0,
                t_max: to.length(),
            }
        })
        .collect()
}

/// A large incoherent batch is traced in sorted order, and still gives each ray, in its
/// own slot, what it gets alone: every way of walking, AVX2 and portable lanes.
#[test]
fn a_sorted_batch_gives_the_single_ray_hits() {
    let tris = soup(37, 4000);
    let bvh = TriangleBvh::build(&tris).unwrap();
    let mut shadow = shadow_rays(&tris, Vec3::new(0.5, 4.0, 1.0), ORDER_MIN + 1500, 5);
    for k in (0..shadow.len()).step_by(89) {
        shadow[k].t_max = shadow[k].t_min;
    }
    // Non-finite origins and directions get some key and miss.
    shadow[10].origin = Vec3::splat(f32::NAN);
    shadow[20].origin.x = f32::NEG_INFINITY;
    shadow[30].dir = Vec3::new(f32::NAN, 1.0, 0.0);
    let opts = TraceOptions::default();
    let order = bvh
        .batch_order(&shadow, opts)
        .expect("shadow rays get sorted");
    // The order is a permutation, and it puts near origins next to each other.
    let mut seen = vec![false; shadow.len()];
    order.iter().for_each(|&i| seen[i as usize] = true);
    assert!(seen.iter().all(|&s| s));
    let gap = |o: &mut dyn Iterator<Item = usize>| {
        let v: Vec<usize> = o.collect();
        v.windows(2)
            .map(|w| (shadow[w[0]].origin - shadow[w[1]].origin).length())
            .filter(|d| d.is_finite())
            .sum::<f32>()
    };
    let sorted = gap(&mut order.iter().map(|&i| i as usize));
    let given = gap(&mut (0..shadow.len()));
    assert!(sorted * 4.0 < given, "sorted {sorted}, given {given}");
    let keep = TraceOptions {
        keep_order: true,
        ..opts
    };
    assert_eq!(bvh.batch_order(&shadow, keep), None);
    assert_eq!(bvh.batch_order(&shadow[..ORDER_MIN - 1], opts), None);
    let camera = camera_rays(Vec3::new(0.5, 0.8, 3.0), 96);
    assert!(camera.len() >= ORDER_MIN);
    assert_eq!(bvh.batch_order(&camera, opts), None, "coherent: kept");

    let want = assert_every_walk_gives_the_single_ray_hits(&bvh, &shadow);
    let found = want.iter().filter(|h| h.prim != u32::MAX).count();
    assert!(
        found > shadow.len() / 5 && found < shadow.len() * 4 / 5,
        "{found} hits"
    );
}

/// Checks that every way of walking `rays` ([`every_walk`]) gives each ray the hit it
/// gets alone, and returns those hits.
fn assert_every_walk_gives_the_single_ray_hits(
    bvh: &TriangleBvh,
    rays: &[TriangleRay],
) -> Vec<Hit> {
    let mut unused = TraversalStats::default();
    let want: Vec<Hit> = rays
        .iter()
        .map(|r| bvh.closest_one(Portable, bvh.view(), r, &mut unused))
        .collect();
    for (opts, hits, any) in every_walk(bvh, rays) {
        for k in 0..rays.len() {
            assert_eq!(hits[k], want[k], "{opts:?} ray {k}");
            assert_eq!(any[k], want[k].prim != u32::MAX, "{opts:?} ray {k}");
        }
    }
    want
}

/// Every way of walking a batch (one by one, packets, a stream, and the automatic
/// choice per chunk) gives each ray what it gets alone, on AVX2 and portable lanes.
#[test]
fn every_tracing_gives_the_single_ray_hits() {
    let tris = soup(31, 5000);
    let bvh = TriangleBvh::build(&tris).unwrap();
    let random = rays(131, 3000);
    let camera = camera_rays(Vec3::new(0.5, 0.8, 3.0), 48);
    assert!(!bvh.coherent(&random[..1024]));
    assert!(bvh.coherent(&camera[..1024]));
    // A batch mixing both kinds, with rays of an empty extent among them, and camera
    // rays with a zero (and a negative zero) direction component, which packets must
    // treat by its sign bit as the single-ray test does.
    let mut all: Vec<TriangleRay> = random.iter().chain(&camera).copied().collect();
    for k in (0..all.len()).step_by(97) {
        all[k].t_max = all[k].t_min;
    }
    let zero: Vec<TriangleRay> = camera[1024..1280]
        .iter()
        .enumerate()
        .map(|(k, r)| TriangleRay {
            dir: Vec3::new(if k < 128 { -0.0 } else { 0.0 }, r.dir.y, r.dir.z),
            ..*r
        })
        .collect();
    all.extend(&zero);
    let want = assert_every_walk_gives_the_single_ray_hits(&bvh, &all);
    let found = want.iter().filter(|h| h.prim != u32::MAX).count();
    assert!(found > all.len() / 5 && found < all.len(), "{found} hits");
}

/// Batches shorter than a stream, with rays that cannot hit anything among them (or
/// only such rays, or none), give each ray what it gets alone every way: the stream
/// starts with fewer rays in flight than it holds and lets slots go empty.
#[test]
fn short_batches_give_the_single_ray_hits() {
    let tris = soup(17, 2000);
    let bvh = TriangleBvh::build(&tris).unwrap();
    let random = rays(29, 2 * triangles::STREAM + 3);
    let mut hits = 0;
    for n in 0..random.len() {
        for gap in [2, 3, 1] {
            let mut batch = random[..n].to_vec();
            for r in batch.iter_mut().step_by(gap) {
                r.t_max = r.t_min;
            }
            let want = assert_every_walk_gives_the_single_ray_hits(&bvh, &batch);
            hits += want.iter().filter(|h| h.prim != u32::MAX).count();
        }
    }
    assert!(hits > 100, "{hits} hits");
}

/// The packets' leaf-box test, eight rays at a time, answers as the scalar one does.
#[test]
fn packet_leaf_box_test_is_the_scalar_one() {
    use super::packet::{PACKET, PacketRays, ray_enters};
    let mut rng = Rng::new(77);
    let mut entered = 0;
    for _ in 0..2000 {
        let lo = point(&mut rng, 1.0);
        let hi = lo + point(&mut rng, 0.5).abs();
        let b = [lo.x, hi.x, lo.y, hi.y, lo.z, hi.z];
        // One sign per axis for the whole packet, some axes zero (of either sign).
        let sign = point(&mut rng, 1.0);
        let n = 1 + (rng.next_f32() * 15.99) as usize;
        let mut o = vec![];
        let mut inv = vec![];
        let mut t_min = vec![];
        let mut t_max = [f32::NEG_INFINITY; PACKET];
        for t in t_max.iter_mut().take(n) {
            // Aimed near the box (at a point of it, give or take), so that about half enter.
            let u = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 1.4 - 0.2;
            let target = lo + (hi - lo) * u;
            let mut d = (point(&mut rng, 1.0).abs() + 0.05) * sign.signum();
            let mut origin = target - d * (0.5 + rng.next_f32());
            if rng.next_f32() < 0.2 {
                d.y = 0.0f32.copysign(sign.y);
                origin.y = target.y;
            }
            o.push(origin);
            inv.push(safe_recip(d));
            t_min.push(rng.next_f32() * 0.5);
            *t = if rng.next_f32() < 0.5 {
                f32::INFINITY
            } else {
                rng.next_f32() * 2.0
            };
        }
        let near = [sign.x, sign.y, sign.z].map(|c| c.is_sign_negative() as usize);
        let want: u32 = (0..n)
            .map(|k| (ray_enters(&b, o[k], inv[k], t_min[k], t_max[k]) as u32) << k)
            .sum();
        entered += want.count_ones();
        let p = PacketRays::new(Portable, &o, &inv, &t_min, near);
        assert_eq!(p.enter(Portable, &b, &t_max), want);
        if let Some(cpu) = Cpu::new(LaneKind::Avx2) {
            let enter = Enter {
                o: &o,
                inv: &inv,
                t_min: &t_min,
                near,
                b: &b,
                t_max: &t_max,
            };
            assert_eq!(cpu.run(enter), want);
        }
    }
    // Of about 17,000 rays, some enter and some do not.
    assert!(entered > 3000 && entered < 14000, "{entered}");
}

/// [`super::packet::PacketRays::enter`], on the lanes that run it.
struct Enter<'a> {
    o: &'a [Vec3],
    inv: &'a [Vec3],
    t_min: &'a [f32],
    near: [usize; 3],
    b: &'a [f32; 6],
    t_max: &'a [f32; super::packet::PACKET],
}

impl Kernel for Enter<'_> {
    type Output = u32;
    #[inline(always)]
    fn run<S: Isa>(self, l: S) -> u32 {
        let p = super::packet::PacketRays::new(l, self.o, self.inv, self.t_min, self.near);
        p.enter(l, self.b, self.t_max)
    }
}

/// Every leaf's reference names its packed block (first triangle, count), the blocks
/// tile the store, and the store is 40 bytes a triangle: the memory is the nodes' and
/// 40 bytes a triangle, whatever the leaves' fill.
#[test]
fn triangle_bvh_leaves_are_packed_blocks_named_in_their_references() {
    let tris = soup(17, 3000);
    let bvh = TriangleBvh::build(&tris).unwrap();
    let mut cover = vec![0u32; tris.len()];
    let mut leaves = 0;
    for n in bvh.nodes.iter() {
        for &c in &n.child {
            if c == EMPTY_SLOT || c & LEAF_BIT == 0 {
                continue;
            }
            leaves += 1;
            let (first, count) = super::triangles::leaf_block(c & !LEAF_BIT);
            assert!((1..=MAX_LEAF).contains(&count), "{count}");
            for c in &mut cover[first..first + count] {
                *c += 1;
            }
        }
    }
    assert_eq!(leaves, bvh.leaf_count());
    assert!(cover.iter().all(|&c| c == 1), "the blocks tile the store");
    assert_eq!(bvh.leaf_triangles(), tris.len());
    // Mean fill below eight (fixed 320-byte blocks would cost 320 / fill a triangle),
    // though the block-aware SAH fills most leaves.
    let fill = tris.len() as f64 / leaves as f64;
    assert!(fill > 6.0 && fill < 8.0, "{fill}");
    // And 32 bytes of padding after the last block.
    assert_eq!(bvh.block_bytes(), 40 * tris.len() + 32);
    assert_eq!(
        bvh.memory_bytes(),
        224 * bvh.node_count() + 40 * tris.len() + 32
    );
    // Packets add the leaf boxes: 24 bytes a leaf, a bit and half a word per 64
    // triangles for finding them.
    let rays = camera_rays(Vec3::new(0.5, 0.8, 3.0), 16);
    let mut hits = vec![Hit::MISS; rays.len()];
    let packets = TraceOptions {
        tracing: Tracing::Packets,
        ..TraceOptions::default()
    };
    bvh.closest_batch(&rays, &mut hits, packets);
    let words = tris.len().div_ceil(64);
    assert_eq!(
        bvh.memory_bytes(),
        224 * bvh.node_count() + 40 * tris.len() + 32 + 24 * leaves + 12 * words
    );
}

#[test]
fn leaf_references_round_trip_and_never_read_as_the_empty_slot() {
    use super::triangles::{leaf_block, leaf_ref};
    for (first, n) in [
        (0u32, 1u32),
        (5, 8),
        (123_456, 3),
        (MAX_TRIANGLES as u32 - 1, 1),
    ] {
        let r = leaf_ref(first, n);
        assert_ne!(r & LEAF_BIT, 0);
        assert_ne!(r, EMPTY_SLOT);
        assert_eq!(leaf_block(r & !LEAF_BIT), (first as usize, n as usize));
    }
    // The largest block a tree of MAX_TRIANGLES can hold ends at its last triangle.
    let last = MAX_TRIANGLES as u32 - 8;
    assert_ne!(leaf_ref(last, 8), EMPTY_SLOT);
    assert_eq!(
        TooManyTriangles(MAX_TRIANGLES + 1).to_string(),
        "268435455 triangles: the triangle BVH holds at most 268435454 (2^28 - 2; a leaf names its first triangle in 28 bits)"
    );
}

/// Thousands of copies of one triangle: no SAH plane separates their centroids, so the
/// builder splits at the median down to leaves of eight, and every hit ties with 4,999
/// others. Every way of walking finds the scalar `t` and an occluder, on both lanes.
#[test]
fn coincident_copies_are_found_every_way() {
    let one = [
        Vec3::new(-0.5, -0.5, 0.0),
        Vec3::new(0.5, -0.5, 0.0),
        Vec3::new(0.0, 0.5, 0.0),
    ];
    let mut tris = vec![one; 5000];
    tris.extend(soup(41, 200));
    let bvh = TriangleBvh::build(&tris).unwrap();
    let mesh = soup_mesh(&tris);
    let mut all = rays(141, 1500);
    all.extend(camera_rays(Vec3::new(0.1, 0.2, 2.0), 32));
    let want: Vec<Hit> = all.iter().map(|r| brute(&mesh, r)).collect();
    let on_copy = want.iter().filter(|h| h.prim < 5000).count();
    assert!(on_copy > 100, "{on_copy} rays end on the copies");
    for (opts, hits, any) in every_walk(&bvh, &all) {
        for k in 0..all.len() {
            // Which copy reports the hit depends on the order of the walk (the
            // soup has a few copies of its own).
            assert_eq!(hits[k].t, want[k].t, "{opts:?} ray {k}");
            let corners = |p: u32| tris.get(p as usize);
            assert!(
                corners(hits[k].prim) == corners(want[k].prim),
                "{opts:?} ray {k}: {:?} against {:?}",
                hits[k],
                want[k]
            );
            assert_eq!(any[k], want[k].prim != u32::MAX, "{opts:?} ray {k}");
        }
    }
}

/// The scene BVH's batched queries ([`WideBvh::closest_packet`], `any_packet`) on a mix
/// of block triangles and callback items, every way of walking on both lane kinds: each
/// ray's single-ray answer, bit for bit.
#[test]
fn wide_bvh_batches_give_the_single_ray_answers() {
    let tris = soup(51, 3000);
    let mesh = soup_mesh(&tris);
    let bounds: Vec<Aabb> = tris.iter().map(|t| Aabb::from_points(*t)).collect();
    let triangles: Vec<Option<BlockTriangle>> = tris
        .iter()
        .enumerate()
        .map(|(i, &t)| (i % 3 != 1).then(|| BlockTriangle::from_corners(t)))
        .collect();
    let w = WideBvh::build_with_triangles(&bounds, &triangles);
    let mut all = camera_rays(Vec3::new(0.5, 0.8, 3.0), 32);
    all.extend(rays(52, 400));
    // Shadow-like: short extents.
    all.extend(
        rays(53, 160)
            .into_iter()
            .map(|r| TriangleRay { t_max: 1.5, ..r }),
    );
    let (mut packet_nodes, mut single_nodes, mut from_callback) = (0, 0, 0);
    for chunk in all.chunks(PACKET) {
        let want: Vec<_> = chunk
            .iter()
            .map(|r| {
                let ray = Ray::new(r.origin, r.dir);
                let last = std::cell::Cell::new(None);
                let mut s = TraversalStats::default();
                let c = w.closest(&ray, r.t_max, &mut s, |i, t_max| {
                    let h = intersect_triangle(&mesh, i, &ray, t_max)?;
                    last.set(Some(i));
                    Some(h.t)
                });
                let any = w.any(&ray, r.t_max, &mut s, |i, t_max| {
                    intersect_triangle(&mesh, i, &ray, t_max).is_some()
                });
                (
                    c,
                    (c.t < r.t_max && c.triangle.is_none()).then(|| last.get()),
                    any,
                )
            })
            .collect();
        for tracing in [
            Tracing::Auto,
            Tracing::Packets,
            Tracing::Stream,
            Tracing::Single,
        ] {
            for portable in [false, true] {
                let n = chunk.len();
                let mut out = [Closest {
                    t: 0.0,
                    triangle: None,
                }; PACKET];
                let mut last = [None; PACKET];
                let mut s = TraversalStats::default();
                w.closest_packet_on(
                    portable,
                    chunk,
                    tracing,
                    &mut out[..n],
                    &mut s,
                    |i, lanes, tm| {
                        let mut closer = 0;
                        for (k, r) in chunk.iter().enumerate() {
                            if lanes >> k & 1 == 1
                                && let Some(h) =
                                    intersect_triangle(&mesh, i, &Ray::new(r.origin, r.dir), tm[k])
                            {
                                tm[k] = h.t;
                                last[k] = Some(i);
                                closer |= 1 << k;
                            }
                        }
                        closer
                    },
                );
                if !portable
                    && chunk[0].t_max == f32::INFINITY
                    && chunk[0].origin == chunk[1].origin
                {
                    match tracing {
                        Tracing::Packets => packet_nodes += s.nodes,
                        Tracing::Single => single_nodes += s.nodes,
                        _ => {}
                    }
                }
                let blocked = w.any_packet_on(portable, chunk, tracing, &mut s, |i, lanes, tm| {
                    let mut b = 0;
                    for (k, r) in chunk.iter().enumerate() {
                        if lanes >> k & 1 == 1
                            && intersect_triangle(&mesh, i, &Ray::new(r.origin, r.dir), tm[k])
                                .is_some()
                        {
                            b |= 1 << k;
                        }
                    }
                    b
                });
                for (k, (c, callback_item, any)) in want.iter().enumerate() {
                    let what = format!("{tracing:?}, portable {portable}, {:?}", chunk[k]);
                    assert_eq!(out[k].t.to_bits(), c.t.to_bits(), "{what}");
                    match (out[k].triangle, c.triangle) {
                        (Some(a), Some(b)) if a.item != b.item => {
                            assert_eq!(tris[a.item as usize], tris[b.item as usize], "{what}");
                        }
                        (a, b) => assert_eq!(a, b, "{what}"),
                    }
                    if let Some(item) = callback_item {
                        from_callback += 1;
                        let got = last[k].expect("the callback reported the hit");
                        assert_eq!(tris[got as usize], tris[item.unwrap() as usize], "{what}");
                    }
                    assert_eq!(blocked >> k & 1 == 1, *any, "any-hit: {what}");
                }
            }
        }
    }
    assert!(
        from_callback > 100,
        "{from_callback} hits from callback items"
    );
    assert!(
        packet_nodes * 3 < single_nodes,
        "packets: {packet_nodes} node visits, single rays: {single_nodes}"
    );
}
