//! `whitted bench …`: timings. `bench frames` renders a slow orbit around the scene's
//! `look_at` with the fast frame path (`whitted::render::fast`), one sample per pixel,
//! into memory, and prints frames per second and Mrays/s. `bench` is a subcommand group
//! so that other benchmarks (`bench rays`, `bench scenes`, …) sit beside `frames`.

use crate::{Failure, input_error, load};
use clap::{Args, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use whitted::render::fast::{FastRenderer, Frame, LaneKind};
use whitted::render::{RayStats, RenderOptions, render};
use whitted::sampling::Image;
use whitted::scene::Scene;

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub command: Option<BenchCommand>,
    /// Without a subcommand: the accelerator tables (`crate::bench_accel`).
    #[command(flatten)]
    pub table: crate::bench_accel::TableArgs,
}

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Frames per second of the fast path: N frames of a slow orbit, 1 sample per pixel.
    Frames(FramesArgs),
    /// Closest-hit and any-hit Mrays/s of the wide triangle BVH on a ray file.
    Rays(crate::bench_rays::RaysArgs),
    /// Load speed of mesh files (generated OBJ, binary PLY and GLB by default): MB/s, triangles/s.
    Load(crate::bench_load::LoadArgs),
    /// Every scene of a folder (and model files) by the renderer and by `--reference`:
    /// path, render time and Mrays/s of each, one table.
    Scenes(crate::bench_scenes::ScenesArgs),
}

#[derive(Args, Debug)]
pub struct FramesArgs {
    /// The scene file (TOML) or model.
    pub scene: PathBuf,
    /// Frame size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1920x1080", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Frames to time (after one warm-up frame).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub frames: u32,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub threads: Option<u32>,
    /// SIMD lanes: the best this CPU has, a given kind (or the best narrower one this CPU
    /// has), or the portable fallback.
    #[arg(long, value_enum, default_value_t = Lanes::Best)]
    pub lanes: Lanes,
    /// Also time the scalar reference (`whitted render`'s path) on the first frame.
    #[arg(long)]
    pub compare: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Lanes {
    Best,
    Avx512,
    Avx2,
    Portable,
}

/// `1920x1080` → `(1920, 1080)`.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected WIDTHxHEIGHT such as 1920x1080, got `{s}`");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 || w > 1 << 15 || h > 1 << 15 {
        return Err(format!("{s}: each side must be between 1 and 32768 pixels"));
    }
    Ok((w, h))
}

pub fn run_bench(args: BenchArgs) -> Result<u8, Failure> {
    match args.command {
        Some(BenchCommand::Frames(a)) => run_frames(a),
        Some(BenchCommand::Rays(a)) => crate::bench_rays::run_rays(a),
        Some(BenchCommand::Load(a)) => crate::bench_load::run_load(a),
        Some(BenchCommand::Scenes(a)) => crate::bench_scenes::run_scenes(a),
        None => crate::bench_accel::run_table(args.table),
    }
}

/// Degrees per frame of the orbit: a slow turn, a full circle in 720 frames.
const ORBIT_STEP: f32 = 0.5;

fn run_frames(args: FramesArgs) -> Result<u8, Failure> {
    let mut desc = load(Some(&args.scene))?;
    let (w, h) = args.size;
    desc.render.width = w;
    desc.render.height = h;
    desc.render.samples = 1;
    let camera = desc.camera.clone();
    let scene = Scene::build(desc)
        .map_err(|e| input_error(anyhow::anyhow!("{}: {e}", args.scene.display())))?;
    let scene = Arc::new(scene);
    let lanes = match args.lanes {
        Lanes::Best => LaneKind::best(),
        Lanes::Avx512 => LaneKind::Avx512,
        Lanes::Avx2 => LaneKind::Avx2,
        Lanes::Portable => LaneKind::Portable,
    };
    let threads = args.threads.map(|t| t as usize);
    let fast = FastRenderer::new(scene.clone())
        .with_threads(threads)
        .with_lanes(lanes);
    let pool_threads = threads.unwrap_or_else(rayon::current_num_threads);
    let mut image = Image::new(w, h);
    let frame_at = |k: u32| Frame::new(camera.orbit(k as f32 * ORBIT_STEP), w, h);

    // One untimed frame grows the per-thread buffers and warms the caches.
    fast.render(&frame_at(0), &mut image)
        .map_err(|e| input_error(anyhow::anyhow!("{e}")))?;
    let mut rays = RayStats::default();
    let mut times = Vec::with_capacity(args.frames as usize);
    let start = Instant::now();
    for k in 0..args.frames {
        let s = fast
            .render(&frame_at(k), &mut image)
            .map_err(|e| input_error(anyhow::anyhow!("{e}")))?;
        rays += s.rays;
        times.push(s.elapsed);
    }
    let total = start.elapsed().as_secs_f64();
    let fps = args.frames as f64 / total;
    let mrays = rays.total_rays() as f64 / total / 1e6;
    let per = |n: u64| n as f64 / args.frames as f64 / 1e6;
    times.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    println!(
        "{}: {} frames at {w}x{h}, 1 spp, depth {}, {} lanes, {} threads, {}",
        args.scene.display(),
        args.frames,
        scene.settings.max_depth,
        fast.lanes().name(),
        pool_threads,
        if fast.brute_force() {
            "every primitive in SIMD".to_string()
        } else {
            format!("accelerator {}", scene.settings.accel)
        },
    );
    println!(
        "  per frame: {:.2}M primary, {:.2}M shadow, {:.2}M reflected, {:.2}M refracted rays",
        per(rays.primary),
        per(rays.shadow),
        per(rays.reflected),
        per(rays.refracted),
    );
    println!(
        "  frame time: median {:.2} ms, best {:.2} ms, worst {:.2} ms",
        ms(times[times.len() / 2]),
        ms(times[0]),
        ms(times[times.len() - 1]),
    );
    println!("{fps:.1} fps, {mrays:.1} Mrays/s");
    if args.compare {
        let options = RenderOptions {
            threads,
            reference: true,
            ..RenderOptions::default()
        };
        let reference = render(&scene, &options);
        let secs = reference.elapsed.as_secs_f64();
        println!(
            "scalar reference (render): {:.1} ms a frame, {:.1} Mrays/s; fast path is {:.1}x faster",
            secs * 1e3,
            reference.stats.total_rays() as f64 / secs / 1e6,
            secs * fps,
        );
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_bad_ones_are_refused() {
        assert_eq!(parse_size("1920x1080"), Ok((1920, 1080)));
        assert_eq!(parse_size("64X48"), Ok((64, 48)));
        for bad in ["1920", "0x10", "ax3", "10x", "99999x2"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }
}
