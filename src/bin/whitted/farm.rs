//! `whitted farm`: write (and submit) the Slurm scripts of a tiled, framed render, and
//! report what of it is on disk.

use crate::{Failure, input_error};
use anyhow::Context;
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use whitted::farm::frames::parse_frames;
use whitted::farm::slurm::FarmJob;
use whitted::farm::tiles::layout;

#[derive(Args, Debug)]
pub struct FarmArgs {
    #[command(subcommand)]
    pub command: FarmCommand,
}

#[derive(Subcommand, Debug)]
pub enum FarmCommand {
    /// Write DIR/render.sbatch (a job array: chunks of frames x tiles), DIR/merge.sbatch
    /// (runs after it) and DIR/README; with --submit, submit them.
    Slurm(SlurmArgs),
    /// Say which frames and tiles of a farm job are done, missing or failed.
    Status {
        /// The job's folder (`farm slurm --out`).
        dir: PathBuf,
    },
}

#[derive(Args, Debug)]
pub struct SlurmArgs {
    /// The scene file (on storage every node sees).
    pub scene: PathBuf,
    /// Frames to render (`A..B`, `A..BxS`, `1,3,7`); default: the scene's
    /// `[animation] frames`, or a still.
    #[arg(long, value_name = "LIST")]
    pub frames: Option<String>,
    /// Tiles per frame.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub tiles: u32,
    /// The job's folder, on shared storage: scripts, tiles, frames, logs.
    #[arg(long)]
    pub out: PathBuf,
    /// Slurm partition.
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm time limit per task (`--time`, e.g. 01:00:00).
    #[arg(long)]
    pub time: Option<String>,
    /// CPUs per task; each task renders with that many threads.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub cpus_per_task: u32,
    /// Consecutive frames per task (a task loads the scene and builds it once).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1 << 20))]
    pub frames_per_task: u32,
    /// Image width (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1 << 20))]
    pub width: Option<u32>,
    /// Image height (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1 << 20))]
    pub height: Option<u32>,
    /// Samples per pixel (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1 << 16))]
    pub samples: Option<u32>,
    /// The whitted binary the tasks run (default: this one).
    #[arg(long)]
    pub whitted: Option<PathBuf>,
    /// Submit with sbatch and print the job ids.
    #[arg(long)]
    pub submit: bool,
}

pub fn run_farm(args: FarmArgs) -> Result<u8, Failure> {
    match args.command {
        FarmCommand::Slurm(a) => run_slurm(a),
        FarmCommand::Status { dir } => {
            let job = FarmJob::read(&dir).map_err(|e| input_error(anyhow::anyhow!(e)))?;
            let status = job.status();
            print!("{}", status.report());
            Ok(if status.complete() { 0 } else { 1 })
        }
    }
}

fn absolute(p: &Path) -> Result<PathBuf, Failure> {
    std::fs::canonicalize(p).map_err(|e| input_error(anyhow::anyhow!("`{}`: {e}", p.display())))
}

fn run_slurm(a: SlurmArgs) -> Result<u8, Failure> {
    // Everything a task could trip on is checked here, before anything is submitted.
    let t0 = std::time::Instant::now();
    let mut desc = crate::load(Some(&a.scene))?;
    let load_s = t0.elapsed().as_secs_f64();
    let r = &mut desc.render;
    r.width = a.width.unwrap_or(r.width);
    r.height = a.height.unwrap_or(r.height);
    if let Some(n) = a.samples {
        r.samples = n;
        r.adaptive = None;
    }
    let (w, h) = (r.width, r.height);
    let frames = match &a.frames {
        Some(text) => parse_frames(text).map_err(|e| {
            input_error(anyhow::anyhow!(
                "--frames {text}: column {}: {}",
                e.column,
                e.message
            ))
        })?,
        None => match desc.animation.as_ref().and_then(|an| an.frames) {
            Some((first, last)) => (first..=last).collect(),
            None => Vec::new(),
        },
    };
    layout(w, h, a.tiles).map_err(|e| input_error(anyhow::anyhow!("--tiles {}: {e}", a.tiles)))?;
    let scene_name = a.scene.display().to_string();
    let seq = whitted::scene::animation::Sequence::new(desc.clone());
    seq.check(&frames)
        .map_err(|e| input_error(anyhow::anyhow!("{scene_name}: {e}")))?;
    let t1 = std::time::Instant::now();
    whitted::scene::Scene::build(desc)
        .map_err(|e| input_error(anyhow::anyhow!("{scene_name}: {e}")))?;
    let build_s = t1.elapsed().as_secs_f64();
    let whitted = match &a.whitted {
        Some(p) => absolute(p)?,
        None => std::env::current_exe().context("cannot tell where this binary is")?,
    };
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create `{}`", a.out.display()))?;
    let job = FarmJob {
        whitted,
        scene: absolute(&a.scene)?,
        dir: absolute(&a.out)?,
        frames,
        tiles: a.tiles,
        frames_per_task: a.frames_per_task,
        cpus_per_task: a.cpus_per_task,
        partition: a.partition,
        time: a.time,
        width: a.width,
        height: a.height,
        samples: a.samples,
    };
    job.write()
        .with_context(|| format!("cannot write the job into `{}`", job.dir.display()))?;
    eprintln!(
        "wrote {}/render.sbatch ({} tasks: {} frame(s) x {} tile(s), {} frame(s) a task), merge.sbatch and README",
        job.dir.display(),
        job.tasks(),
        job.frames.len().max(1),
        job.tiles,
        job.frames_per_task
    );
    // What splitting costs: every task loads the scene and builds its accelerator.
    let per_task = load_s + build_s;
    eprintln!(
        "each task pays scene load {:.1} ms + build {:.1} ms (measured here); {} tasks: {:.2} s in all",
        load_s * 1e3,
        build_s * 1e3,
        job.tasks(),
        per_task * job.tasks() as f64
    );
    if !a.submit {
        return Ok(0);
    }
    let render = sbatch(&[job.dir.join("render.sbatch").to_string_lossy().as_ref()])?;
    let dep = format!("--dependency=afterok:{render}");
    let merge = sbatch(&[
        &dep,
        job.dir.join("merge.sbatch").to_string_lossy().as_ref(),
    ])?;
    println!("render job {render}");
    println!("merge job {merge}");
    Ok(0)
}

/// Runs `sbatch --parsable ARGS` and returns the job id.
fn sbatch(args: &[&str]) -> Result<String, Failure> {
    let out = std::process::Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .output()
        .context("cannot run sbatch (is Slurm installed and on PATH?)")?;
    if !out.status.success() {
        return Err(anyhow::anyhow!(
            "sbatch {} failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        )
        .into());
    }
    let text = String::from_utf8_lossy(&out.stdout);
    // `--parsable` prints `id` or `id;cluster`.
    Ok(text.trim().split(';').next().unwrap_or("").to_string())
}
