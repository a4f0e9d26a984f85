//! Kernel benchmarks (criterion): the ray-box slab test every bounding-volume structure
//! runs per node, ray-triangle (Möller–Trumbore) and ray-sphere, and closest-hit and
//! any-hit traversal of every accelerator over a few thousand random triangles.
//!
//! `cargo bench --features criterion --bench kernels` (all), `cargo bench --features
//! criterion --bench kernels -- traversal/closest/bvh` (one; criterion is an optional
//! dependency, so that `cargo test` does not compile it). Each iteration traces a batch of
//! 1024 rays, so criterion's throughput is in rays (elements) per second.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use whitted::accel::{Accel, AccelKind, BlockTriangle, TraversalStats};
use whitted::geometry::{Sphere, Triangle};
use whitted::math::{Aabb, Ray, Rng, Vec3};

const RAYS: usize = 1024;
const TRIANGLES: usize = 4096;

fn point(rng: &mut Rng, half: f32) -> Vec3 {
    Vec3::new(
        (rng.next_f32() * 2.0 - 1.0) * half,
        (rng.next_f32() * 2.0 - 1.0) * half,
        (rng.next_f32() * 2.0 - 1.0) * half,
    )
}

/// Rays from a shell around the unit cube towards points inside it: most hit something.
fn rays(seed: u64) -> Vec<Ray> {
    let mut rng = Rng::new(seed);
    (0..RAYS)
        .map(|_| {
            let o = point(&mut rng, 1.0).normalize_or(Vec3::X) * 3.0;
            let target = point(&mut rng, 0.8);
            Ray::new(o, (target - o).normalize())
        })
        .collect()
}

/// Random triangles of edge about 0.05 inside [−1, 1]³.
fn triangles(seed: u64) -> Vec<Triangle> {
    let mut rng = Rng::new(seed);
    let mut out = Vec::with_capacity(TRIANGLES);
    while out.len() < TRIANGLES {
        let c = point(&mut rng, 1.0);
        let v = [
            c + point(&mut rng, 0.05),
            c + point(&mut rng, 0.05),
            c + point(&mut rng, 0.05),
        ];
        if Triangle::double_area(&v) > 1e-5 {
            out.push(Triangle::new(v, None));
        }
    }
    out
}

fn kernels(c: &mut Criterion) {
    let rays = rays(1);
    let mut g = c.benchmark_group("kernel");
    g.throughput(Throughput::Elements(RAYS as u64));
    let aabb = Aabb::new(Vec3::splat(-0.5), Vec3::splat(0.5));
    g.bench_function("ray-box", |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for r in &rays {
                let inv = r.dir.recip();
                hits += black_box(&aabb)
                    .hit_interval(r, inv, 0.0, f32::INFINITY)
                    .is_some() as u32;
            }
            hits
        })
    });
    let tri = Triangle::new(
        [
            Vec3::new(-0.8, -0.8, 0.0),
            Vec3::new(0.8, -0.8, 0.0),
            Vec3::new(0.0, 0.8, 0.1),
        ],
        None,
    );
    g.bench_function("ray-triangle", |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for r in &rays {
                hits += black_box(&tri).intersect(r, f32::INFINITY).is_some() as u32;
            }
            hits
        })
    });
    let sphere = Sphere::new(Vec3::new(0.1, 0.0, 0.0), 0.6);
    g.bench_function("ray-sphere", |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for r in &rays {
                hits += black_box(&sphere).intersect(r, f32::INFINITY).is_some() as u32;
            }
            hits
        })
    });
    g.finish();
}

fn traversal(c: &mut Criterion) {
    let rays = rays(2);
    let tris = triangles(3);
    let bounds: Vec<Aabb> = tris.iter().map(Triangle::bounds).collect();
    let mut g = c.benchmark_group("traversal");
    g.throughput(Throughput::Elements(RAYS as u64));
    // As the scene builds it: the wide `bvh` tests these triangles in its blocks.
    let blocks: Vec<Option<BlockTriangle>> = tris
        .iter()
        .map(|t| {
            Some(BlockTriangle {
                v0: t.v0,
                e1: t.e1,
                e2: t.e2,
            })
        })
        .collect();
    for kind in AccelKind::ALL {
        let accel = Accel::build_with_triangles(kind, &bounds, &blocks);
        g.bench_with_input(BenchmarkId::new("closest", kind), &accel, |b, accel| {
            b.iter(|| {
                let mut stats = TraversalStats::default();
                let mut sum = 0.0f32;
                for r in &rays {
                    let t = accel.closest(r, f32::INFINITY, &mut stats, |i, t_max| {
                        tris[i as usize].intersect(r, t_max).map(|h| h.t)
                    });
                    sum += t.t.min(10.0);
                }
                (sum, stats)
            })
        });
        g.bench_with_input(BenchmarkId::new("any", kind), &accel, |b, accel| {
            b.iter(|| {
                let mut stats = TraversalStats::default();
                let mut hits = 0u32;
                for r in &rays {
                    hits += accel.any(r, 10.0, &mut stats, |i, t_max| {
                        tris[i as usize].intersect(r, t_max).is_some()
                    }) as u32;
                }
                (hits, stats)
            })
        });
    }
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = config();
    targets = kernels, traversal
}
criterion_main!(benches);
