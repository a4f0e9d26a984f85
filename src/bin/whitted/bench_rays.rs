//! `whitted bench rays --mesh FILE --rays FILE [--hits OUT]`: closest-hit and any-hit
//! throughput of the wide triangle BVH ([`TriangleBvh`]) on a binary ray file, in the
//! format of `/work/shared/bench/README.md` (Embree's comparator reads the same files):
//! rays are 8 little-endian f32 (origin, direction, t_min, t_max), hits are f32 t and u32
//! primitive (inf and u32::MAX for a miss). Primitive i is the file's i-th triangle
//! (polygons fanned (0, k, k+1)); nothing is repaired, renormalised or offset.

use crate::{Failure, input_error};
use anyhow::{Context, anyhow};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;
use whitted::accel::TriangleBvh;
use whitted::accel::wide::{
    Hit, MAX_TRIANGLES, TooManyTriangles, TraceOptions, Tracing, TriangleRay,
};
use whitted::bench::ray_file::{read_rays, read_triangles};
use whitted::bench::{median, mrays};

#[derive(Args, Debug)]
pub struct RaysArgs {
    /// The mesh: PLY or OBJ.
    #[arg(long)]
    pub mesh: PathBuf,
    /// The rays: 32 bytes a ray (origin xyz, direction xyz, t_min, t_max; f32 LE).
    #[arg(long)]
    pub rays: PathBuf,
    /// Where to write the closest hits (8 bytes a ray: f32 t, u32 primitive).
    #[arg(long)]
    pub hits: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub threads: Option<u32>,
    /// Timed passes per query (after one warm-up); the median is printed.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub reps: u32,
    /// Use the portable lanes even where AVX2 is available.
    #[arg(long)]
    pub portable: bool,
    /// How the rays are walked through the tree: `auto` sends each chunk of 1024 rays
    /// as packets of 16 when its neighbouring rays are coherent (camera rays), else one
    /// ray after another or as a stream of 16 rays in turn per thread (their cache misses
    /// overlap), whichever the first chunks ran faster; `single`, `packets` and `stream`
    /// force one way. The hits are the same every way.
    #[arg(long, value_enum, default_value_t = TracingArg::Auto)]
    pub tracing: TracingArg,
    /// Trace the rays in the file's order. By default scattered rays that sorting makes
    /// coherent (shadow rays towards a light; not camera rays, not random rays) are first
    /// sorted by direction octant and along a Morton curve through the origins, so that
    /// rays that start near one another and go the same way are traced together; the
    /// sort is part of the time printed, and the hits are the same.
    #[arg(long)]
    pub keep_order: bool,
}

/// `--tracing` (see [`Tracing`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TracingArg {
    Auto,
    Single,
    Packets,
    Stream,
}

impl From<TracingArg> for Tracing {
    fn from(t: TracingArg) -> Tracing {
        match t {
            TracingArg::Auto => Tracing::Auto,
            TracingArg::Single => Tracing::Single,
            TracingArg::Packets => Tracing::Packets,
            TracingArg::Stream => Tracing::Stream,
        }
    }
}

pub fn run_rays(args: RaysArgs) -> Result<u8, Failure> {
    let triangles = read_triangles(&args.mesh).map_err(input_error)?;
    if triangles.len() > MAX_TRIANGLES {
        return Err(input_error(anyhow!(
            "{}: {}",
            args.mesh.display(),
            TooManyTriangles(triangles.len())
        )));
    }
    let rays = read_rays(&args.rays).map_err(input_error)?;
    let threads = args
        .threads
        .map(|t| t as usize)
        .unwrap_or_else(rayon::current_num_threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;

    // One untimed build, then the median of three (as the comparator times Embree's).
    // The count was checked above, so the builds cannot refuse.
    let build = || {
        pool.install(|| TriangleBvh::build(&triangles))
            .map_err(input_error)
    };
    let mut bvh = build()?;
    let mut builds = Vec::new();
    for _ in 0..3 {
        let start = Instant::now();
        bvh = build()?;
        builds.push(start.elapsed());
    }
    println!(
        "mesh {}: {} triangles; rays {}: {} rays",
        args.mesh.display(),
        triangles.len(),
        args.rays.display(),
        rays.len()
    );
    let bytes = bvh.memory_bytes();
    let leaves = bvh.leaf_count().max(1) as f64;
    println!(
        "bvh build {threads} threads: {:.1} ms (median of 3); {} nodes of 224 B, {} leaves of {:.2} triangles ({:.0} B packed): {:.1} MB, {:.1} B/triangle; lanes {}; pages {}",
        median(&mut builds).as_secs_f64() * 1e3,
        bvh.node_count(),
        bvh.leaf_count(),
        bvh.leaf_triangles() as f64 / leaves,
        bvh.block_bytes() as f64 / leaves,
        bytes as f64 / 1e6,
        bytes as f64 / triangles.len().max(1) as f64,
        if args.portable {
            "portable"
        } else {
            bvh.lanes_name()
        },
        if bvh.huge_pages() {
            "2 MiB (advised)"
        } else {
            "default"
        },
    );

    let opts = TraceOptions {
        portable: args.portable,
        tracing: args.tracing.into(),
        keep_order: args.keep_order,
    };
    // The work per ray, counted on a sample (deterministic, unlike the timings).
    // Runs of 16 neighbouring rays in the order the batch traces them, so that packets
    // form as in the timed passes.
    let order = pool.install(|| bvh.batch_order(&rays, opts));
    let traced = |k: usize| rays[order.as_ref().map_or(k, |o| o[k] as usize)];
    let n = rays.len();
    let step = n.div_ceil(65536).max(1);
    let sample: Vec<TriangleRay> = (0..n)
        .step_by(16 * step)
        .flat_map(|first| first..(first + 16).min(n))
        .map(traced)
        .collect();
    let (c, a) = pool.install(|| bvh.count_work(&sample, opts));
    let per = |n: u64| n as f64 / sample.len().max(1) as f64;
    println!(
        "per ray ({} sampled, traced {}): closest-hit {:.2} nodes, {:.2} leaf blocks; any-hit {:.2} nodes, {:.2} leaf blocks",
        sample.len(),
        if order.is_some() {
            "sorted"
        } else {
            "in file order"
        },
        per(c.nodes),
        per(c.primitive_tests),
        per(a.nodes),
        per(a.primitive_tests)
    );

    let mut hits = vec![Hit::MISS; rays.len()];
    let mut times = Vec::new();
    for rep in 0..=args.reps {
        let start = Instant::now();
        pool.install(|| bvh.closest_batch(&rays, &mut hits, opts));
        if rep > 0 {
            times.push(start.elapsed());
        }
    }
    let found = hits.iter().filter(|h| h.prim != u32::MAX).count();
    println!(
        "closest-hit {threads} threads: {} hits ({:.1} %), median of {}: {:.2} Mrays/s",
        found,
        percent(found, rays.len()),
        args.reps,
        mrays(rays.len(), median(&mut times)),
    );

    let mut blocked = vec![false; rays.len()];
    let mut times = Vec::new();
    for rep in 0..=args.reps {
        let start = Instant::now();
        pool.install(|| bvh.any_batch(&rays, &mut blocked, opts));
        if rep > 0 {
            times.push(start.elapsed());
        }
    }
    let occluded = blocked.iter().filter(|&&b| b).count();
    println!(
        "any-hit {threads} threads: {} occluded ({:.1} %), median of {}: {:.2} Mrays/s",
        occluded,
        percent(occluded, rays.len()),
        args.reps,
        mrays(rays.len(), median(&mut times)),
    );
    if occluded != found {
        // Both queries run the same tests; a difference would be a bug worth seeing.
        eprintln!("warning: {occluded} rays occluded but {found} with a closest hit");
    }

    if let Some(out) = &args.hits {
        let mut bytes = Vec::with_capacity(hits.len() * 8);
        for h in &hits {
            bytes.extend_from_slice(&h.t.to_le_bytes());
            bytes.extend_from_slice(&h.prim.to_le_bytes());
        }
        whitted::io::image_out::write_atomically(out, &bytes)
            .with_context(|| format!("cannot write the hits to {}", out.display()))?;
    }
    Ok(0)
}

fn percent(a: usize, b: usize) -> f64 {
    100.0 * a as f64 / b.max(1) as f64
}
