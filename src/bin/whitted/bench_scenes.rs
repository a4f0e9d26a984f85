//! `whitted bench scenes [DIR] [--mesh FILE…]`: every scene file of a folder (`scenes/` by
//! default) and any model files, each rendered at its own settings by `whitted render`'s
//! renderer and by `--reference`, alternately (`whitted::bench::paths`): one table of the
//! path that ran, the median render time and Mrays/s of each, and their ratio.

use crate::{Failure, input_error, load};
use clap::Args;
use std::path::{Path, PathBuf};
use whitted::bench::paths::{PathTiming, compare_paths};
use whitted::scene::Scene;

#[derive(Args, Debug)]
pub struct ScenesArgs {
    /// The folder whose scene files (*.toml) to time.
    #[arg(default_value = "scenes")]
    pub dir: PathBuf,
    /// Also time these model files (.obj, .ply, .gltf, .glb), rendered as `whitted
    /// render FILE` renders them (on a ground plane under a key and a fill light).
    #[arg(long)]
    pub mesh: Vec<PathBuf>,
    /// Renders each way per scene (the median counts).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub rounds: u32,
    /// Image size, WIDTHxHEIGHT (default: each scene's own).
    #[arg(long, value_parser = crate::bench::parse_size)]
    pub size: Option<(u32, u32)>,
    /// Samples per pixel (default: each scene's own).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub samples: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub threads: Option<u32>,
}

pub fn run_scenes(args: ScenesArgs) -> Result<u8, Failure> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(&args.dir)
        .map_err(|e| input_error(anyhow::anyhow!("{}: {e}", args.dir.display())))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files.extend(args.mesh.iter().cloned());
    if files.is_empty() {
        return Err(input_error(anyhow::anyhow!(
            "{}: no scene files (*.toml) and no --mesh",
            args.dir.display()
        )));
    }
    let threads = args.threads.map(|t| t as usize);
    println!(
        "{:<22} {:>9} {:>5} {:>7}  {:<34} {:>9} {:>8}  {:>9} {:>8}  {:>7}",
        "scene",
        "size",
        "spp",
        "objects",
        "path",
        "time",
        "Mrays/s",
        "reference",
        "Mrays/s",
        "speed-up"
    );
    for file in &files {
        let scene = build(file, &args)?;
        let (fast, reference) = compare_paths(&scene, args.rounds as usize, threads);
        let s = &scene.settings;
        let name = file.file_name().map_or_else(
            || file.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        println!(
            "{:<22} {:>9} {:>5} {:>7}  {:<34} {:>9} {:>8.1}  {:>9} {:>8.1}  {:>7}",
            name,
            format!("{}x{}", s.width, s.height),
            s.samples,
            scene.primitives.len(),
            fast.path.describe(),
            secs(&fast),
            fast.mrays(),
            secs(&reference),
            reference.mrays(),
            format!(
                "{:.2}x",
                reference.time.as_secs_f64() / fast.time.as_secs_f64().max(1e-9)
            ),
        );
    }
    Ok(0)
}

fn secs(t: &PathTiming) -> String {
    format!("{:.3} s", t.time.as_secs_f64())
}

fn build(file: &Path, args: &ScenesArgs) -> Result<Scene, Failure> {
    let mut desc = load(Some(file))?;
    if let Some((w, h)) = args.size {
        desc.render.width = w;
        desc.render.height = h;
    }
    if let Some(n) = args.samples {
        desc.render.samples = n;
    }
    Scene::build(desc).map_err(|e| input_error(anyhow::anyhow!("{}: {e}", file.display())))
}
