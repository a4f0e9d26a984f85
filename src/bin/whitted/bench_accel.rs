//! `whitted bench` with no subcommand: the accelerator tables of issue 3. For each
//! built-in benchmark scene and accelerator: build time, memory, primary-ray and
//! shadow-ray Mrays/s, and nodes and primitive tests per ray; then a growth table
//! (build time and Mrays/s against 10^2 … 10^6 random spheres). Accelerators that would
//! take minutes on a large scene (`none`, `spheres`: every ray against every item) are
//! skipped there, and the table says so.

use crate::{Failure, input_error};
use anyhow::Context;
use clap::Args;
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;
use whitted::accel::wide::{Hit, TooManyTriangles, TraceOptions, TriangleRay};
use whitted::accel::{AccelKind, TraversalStats, TriangleBvh};
use whitted::bench::scenes::{random_spheres, torus_scene};
use whitted::math::{Vec3, offset_origin};
use whitted::scene::{Scene, SceneDesc, default_scene_toml};

#[derive(Args, Debug, Default)]
pub struct TableArgs {
    /// Scenes to run (default: all): spheres, default, mesh-50k, mesh-1m, file (with --mesh).
    #[arg(long, value_delimiter = ',')]
    pub scenes: Vec<String>,
    /// Accelerators to run (default: all that finish in reasonable time).
    #[arg(long, value_delimiter = ',')]
    pub accels: Vec<AccelKind>,
    /// A mesh file (PLY/OBJ/glTF) to add as scene `file`.
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    /// Image side for the primary rays (side × side rays per scene).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(8..=4096))]
    pub size: u32,
    /// Skip the growth table.
    #[arg(long)]
    pub no_growth: bool,
    /// Largest power of ten in the growth table.
    #[arg(long, default_value_t = 6, value_parser = clap::value_parser!(u32).range(2..=7))]
    pub growth_max: u32,
}

/// Items above which the all-pairs accelerators are skipped.
const BRUTE_MAX: usize = 20_000;

/// The names `--scenes` takes.
const SCENE_NAMES: [&str; 5] = ["spheres", "default", "mesh-50k", "mesh-1m", "file"];

pub fn run_table(args: TableArgs) -> Result<u8, Failure> {
    if let Some(bad) = args
        .scenes
        .iter()
        .find(|s| !SCENE_NAMES.contains(&s.as_str()))
    {
        return Err(input_error(anyhow::anyhow!(
            "--scenes: unknown scene `{bad}` (known: {})",
            SCENE_NAMES.join(", ")
        )));
    }
    if args.scenes.iter().any(|s| s == "file") && args.mesh.is_none() {
        return Err(input_error(anyhow::anyhow!(
            "--scenes file needs --mesh FILE (the mesh to time)"
        )));
    }
    let wanted = |name: &str| args.scenes.is_empty() || args.scenes.iter().any(|s| s == name);
    let mut scenes: Vec<(String, SceneDesc)> = Vec::new();
    if wanted("spheres") {
        scenes.push(("spheres (10k random)".into(), random_spheres(10_000, 1)));
    }
    if wanted("default") {
        let desc =
            whitted::io::parse_scene(default_scene_toml(), std::path::Path::new("default scene"))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        scenes.push(("default scene".into(), desc));
    }
    if wanted("mesh-50k") {
        scenes.push(("torus 51,200 tri".into(), torus_scene(160, 160)));
    }
    if wanted("mesh-1m") {
        scenes.push(("torus 1,008,200 tri".into(), torus_scene(710, 710)));
    }
    if let Some(path) = &args.mesh {
        let desc = whitted::io::mesh::scene_from_asset(path)
            .with_context(|| format!("cannot load {}", path.display()))
            .map_err(input_error)?;
        scenes.push((path.display().to_string(), desc));
    }
    let threads = rayon::current_num_threads();
    println!(
        "whitted bench: {}x{} primary rays per scene, one shadow ray per hit to the first light, {threads} threads",
        args.size, args.size
    );
    for (name, desc) in scenes {
        scene_table(&name, desc, &args)?;
    }
    if !args.no_growth {
        growth_table(&args);
    }
    Ok(0)
}

fn accels(args: &TableArgs) -> Vec<AccelKind> {
    if args.accels.is_empty() {
        AccelKind::ALL.to_vec()
    } else {
        args.accels.clone()
    }
}

struct Row {
    build_ms: f64,
    memory: usize,
    primary: f64,
    shadow: f64,
    per_ray: TraversalStats,
    rays: u64,
}

fn scene_table(name: &str, mut desc: SceneDesc, args: &TableArgs) -> Result<(), Failure> {
    let side = args.size;
    desc.render.width = side;
    desc.render.height = side;
    desc.render.accel = AccelKind::None;
    let base = Scene::build(desc).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
    let items = base.primitives.len();
    println!();
    println!("## {name}: {items} primitives");
    println!(
        "| accel | build ms | memory MB | primary Mrays/s | shadow Mrays/s | nodes/ray | tests/ray |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|");
    for kind in accels(args) {
        if matches!(kind, AccelKind::None | AccelKind::Spheres) && items > BRUTE_MAX {
            println!(
                "| {kind} | skipped: every ray against all {items} items would take minutes | | | | | |"
            );
            continue;
        }
        let start = Instant::now();
        let scene = base.clone().with_accel(kind);
        let build_ms = start.elapsed().as_secs_f64() * 1e3;
        let r = measure(&scene, side, build_ms);
        println!(
            "| {kind} | {:.1} | {:.2} | {:.2} | {:.2} | {:.1} | {:.1} |",
            r.build_ms,
            r.memory as f64 / 1e6,
            r.primary,
            r.shadow,
            r.per_ray.nodes as f64 / r.rays.max(1) as f64,
            r.per_ray.primitive_tests as f64 / r.rays.max(1) as f64,
        );
    }
    if let Some(tris) = triangles_only(&base) {
        let r = match triangle_kernel(&base, &tris, side) {
            Ok(r) => r,
            Err(e) => {
                println!("(no triangle kernel row: {e})");
                return Ok(());
            }
        };
        println!(
            "| bvh triangle kernel (bench rays) | {:.1} | {:.2} | {:.2} | {:.2} | {:.1} | {:.1} |",
            r.build_ms,
            r.memory as f64 / 1e6,
            r.primary,
            r.shadow,
            r.per_ray.nodes as f64 / r.rays.max(1) as f64,
            r.per_ray.primitive_tests as f64 / r.rays.max(1) as f64,
        );
        println!(
            "(kernel row: the batch queries of `bench rays`, packets for the camera rays and a stream for the shadow rays; tests/ray counts leaf blocks of up to 8 triangles)"
        );
    }
    Ok(())
}

/// Timed passes per query in the tables: at least [`PASSES`], then more until
/// [`MIN_SECONDS`] have gone by (at most [`MAX_PASSES`]); the fastest counts (a shared
/// machine only ever slows a pass down). A fixed three passes of a few milliseconds each
/// left the fast rows at the mercy of one busy moment: the 1M torus's `bvh` shadow column
/// ran from 4.2 to 6.8 Mrays/s between runs of one binary.
const PASSES: usize = 3;
const MIN_SECONDS: f64 = 0.25;
const MAX_PASSES: usize = 100;

/// Runs `pass` as [`PASSES`] says: its (identical) result and the shortest time in
/// seconds.
fn fastest_of<T>(pass: impl Fn() -> T) -> (T, f64) {
    let begin = Instant::now();
    let mut best = f64::INFINITY;
    let mut out = None;
    let mut n = 0;
    while n < PASSES || (n < MAX_PASSES && begin.elapsed().as_secs_f64() < MIN_SECONDS) {
        let start = Instant::now();
        let r = pass();
        best = best.min(start.elapsed().as_secs_f64());
        out = Some(r);
        n += 1;
    }
    (out.expect("at least one pass"), best)
}

/// Primary rays through pixel centres, then a shadow ray from each hit to the first light,
/// each timed as [`fastest_of`] does.
fn measure(scene: &Scene, side: u32, build_ms: f64) -> Row {
    let rays: Vec<_> = (0..side * side)
        .map(|k| scene.camera.ray(k % side, k / side, 0.5, 0.5))
        .collect();
    // An indexed parallel map: the results go straight into one vector of the right size.
    let primary_pass = || {
        rays.par_iter()
            .with_min_len(256)
            .map(|r| {
                let mut s = TraversalStats::default();
                (scene.intersect(r, f32::INFINITY, &mut s), s)
            })
            .collect::<Vec<(Option<_>, TraversalStats)>>()
    };
    let (hits, primary_s) = fastest_of(primary_pass);
    let mut per_ray = TraversalStats::default();
    for (_, s) in &hits {
        per_ray += *s;
    }
    let light = scene.lights.first();
    let shadows: Vec<_> = hits
        .iter()
        .filter_map(|(h, _)| {
            let h = h.as_ref()?;
            let ls = light?.sample(h.point)?;
            let n = if h.normal.dot(ls.dir) >= 0.0 {
                h.normal
            } else {
                -h.normal
            };
            let o = offset_origin(h.shadow_point, n, scene.spawn_scale());
            Some((whitted::math::Ray::new(o, ls.dir), ls.distance))
        })
        .collect();
    let shadow_pass = || {
        shadows
            .par_chunks(256)
            .map(|c| {
                let mut s = TraversalStats::default();
                for (r, d) in c {
                    std::hint::black_box(scene.occluded(r, *d, &mut s));
                }
                s
            })
            .reduce(TraversalStats::default, |mut a, b| {
                a += b;
                a
            })
    };
    let (shadow_stats, shadow_s) = fastest_of(shadow_pass);
    per_ray += shadow_stats;
    Row {
        build_ms,
        memory: scene.accel().memory_bytes(),
        primary: rays.len() as f64 / primary_s.max(1e-9) / 1e6,
        shadow: shadows.len() as f64 / shadow_s.max(1e-9) / 1e6,
        per_ray,
        rays: (rays.len() + shadows.len()) as u64,
    }
}

/// The scene's triangles in world space if it is nothing but untransformed mesh
/// triangles (then the triangle kernel of `bench rays` can trace it too).
fn triangles_only(scene: &Scene) -> Option<Vec<[Vec3; 3]>> {
    scene
        .primitives
        .iter()
        .map(|p| match (&p.shape, &p.transform) {
            (whitted::geometry::Shape::MeshTriangle(t), None) if t.placement.is_none() => {
                Some(t.mesh.corners(t.index as usize))
            }
            _ => None,
        })
        .collect()
}

fn triangle_kernel(scene: &Scene, tris: &[[Vec3; 3]], side: u32) -> Result<Row, TooManyTriangles> {
    let start = Instant::now();
    let bvh = TriangleBvh::build(tris)?;
    let build_ms = start.elapsed().as_secs_f64() * 1e3;
    let rays: Vec<TriangleRay> = (0..side * side)
        .map(|k| {
            let r = scene.camera.ray(k % side, k / side, 0.5, 0.5);
            TriangleRay {
                origin: r.origin,
                dir: r.dir,
                t_min: 0.0,
                t_max: f32::INFINITY,
            }
        })
        .collect();
    // Like the other rows: the fastest of the timed passes (the first also builds
    // the packets' leaf boxes, which the tree makes on first use).
    let (hits, primary_s) = fastest_of(|| {
        let mut hits = vec![Hit::MISS; rays.len()];
        bvh.closest_batch(&rays, &mut hits, TraceOptions::default());
        hits
    });
    let light = scene.lights.first();
    let shadows: Vec<TriangleRay> = rays
        .iter()
        .zip(&hits)
        .filter(|(_, h)| h.prim != u32::MAX)
        .filter_map(|(r, h)| {
            let p = r.origin + r.dir * h.t;
            let ls = light?.sample(p)?;
            let [a, b, c] = tris[h.prim as usize];
            let mut n = (b - a).cross(c - a).normalize_or_zero();
            if n.dot(ls.dir) < 0.0 {
                n = -n;
            }
            if n == Vec3::ZERO {
                return None;
            }
            Some(TriangleRay {
                origin: offset_origin(p, n, scene.spawn_scale()),
                dir: ls.dir,
                t_min: 0.0,
                t_max: ls.distance,
            })
        })
        .collect();
    let (_, shadow_s) = fastest_of(|| {
        let mut blocked = vec![false; shadows.len()];
        bvh.any_batch(&shadows, &mut blocked, TraceOptions::default());
        blocked
    });
    let (c, _) = bvh.count_work(&rays, TraceOptions::default());
    let (_, a) = bvh.count_work(&shadows, TraceOptions::default());
    let mut per_ray = c;
    per_ray += a;
    Ok(Row {
        build_ms,
        memory: bvh.memory_bytes(),
        primary: rays.len() as f64 / primary_s.max(1e-9) / 1e6,
        shadow: shadows.len() as f64 / shadow_s.max(1e-9) / 1e6,
        per_ray,
        rays: (rays.len() + shadows.len()) as u64,
    })
}

fn growth_table(args: &TableArgs) {
    let side = args.size.min(128);
    println!();
    println!("## growth: random spheres, {side}x{side} primary rays + shadow rays");
    let kinds = accels(args);
    let mut header = String::from("| spheres |");
    for k in &kinds {
        header.push_str(&format!(" {k} build ms | {k} Mrays/s |"));
    }
    println!("{header}");
    println!("|---:|{}", "---:|".repeat(2 * kinds.len()));
    for p in 2..=args.growth_max {
        let n = 10usize.pow(p);
        let mut desc = random_spheres(n, 7);
        // The rays are the whole view's pixels: a square image of `side` pixels.
        desc.render.width = side;
        desc.render.height = side;
        desc.render.accel = AccelKind::None;
        let Ok(base) = Scene::build(desc) else {
            continue;
        };
        let mut line = format!("| 10^{p} |");
        for &kind in &kinds {
            // all-pairs: 10^4 items is the most that finishes in seconds; the sphere tree
            // and octree builds grow fast past 10^5 on this machine.
            let limit = match kind {
                AccelKind::None | AccelKind::Spheres => 10_000,
                AccelKind::SphereTree | AccelKind::Octree => 100_000,
                _ => usize::MAX,
            };
            if n > limit {
                line.push_str(" skipped | skipped |");
                continue;
            }
            let start = Instant::now();
            let scene = base.clone().with_accel(kind);
            let build_ms = start.elapsed().as_secs_f64() * 1e3;
            let r = measure(&scene, side, build_ms);
            line.push_str(&format!(" {:.1} | {:.2} |", r.build_ms, r.primary));
        }
        println!("{line}");
    }
    println!(
        "(skipped: every ray against every item, or a build that takes minutes, at that size)"
    );
}
