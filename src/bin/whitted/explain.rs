//! `whitted explain SCENE --pixel X,Y`: the ray tree of one pixel as text, JSON, DOT or
//! SVG; and the `--aov` images `whitted render` writes beside its output. Both are thin
//! over `whitted::render::{explain, aov}`.

use crate::{Failure, input_error, load};
use anyhow::Context;
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};
use whitted::accel::AccelKind;
use whitted::inspect::aov::{AovKind, aov_paths, render_aovs, write_aov};
use whitted::inspect::explain::{explain_pixel, to_dot, to_json, to_svg, to_text};
use whitted::io::image_out::{check_outputs as check_outputs_exist, write_atomically};
use whitted::render::{RenderOptions, render};
use whitted::scene::{Scene, SceneDesc};

/// Longest edge of the render under `--format svg`.
const SVG_BACKDROP_EDGE: f32 = 320.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pixel {
    pub x: u32,
    pub y: u32,
}

fn parse_pixel(s: &str) -> Result<Pixel, String> {
    let bad = || format!("expected X,Y (two whole numbers, 0,0 at the top left), got `{s}`");
    let (x, y) = s.split_once(',').ok_or_else(bad)?;
    let x = x.trim().parse().map_err(|_| bad())?;
    let y = y.trim().parse().map_err(|_| bad())?;
    Ok(Pixel { x, y })
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// An indented tree.
    Text,
    /// The tree as JSON (schema: docs/explain.md).
    Json,
    /// A Graphviz digraph (`dot -Tsvg`).
    Dot,
    /// The rays drawn over a small render of the scene.
    Svg,
}

#[derive(Args, Debug)]
pub struct ExplainArgs {
    /// The scene file (TOML); the built-in default scene if omitted.
    pub scene: Option<PathBuf>,
    /// The pixel: X,Y (column, row; 0,0 is the top left).
    #[arg(long, value_parser = parse_pixel)]
    pub pixel: Pixel,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Write to this file instead of standard output.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Image width in pixels (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1 << 20))]
    pub width: Option<u32>,
    /// Image height in pixels (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1 << 20))]
    pub height: Option<u32>,
    /// Deepest secondary ray; the primary ray is depth 0 (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=1000))]
    pub max_depth: Option<u32>,
    /// Acceleration structure.
    #[arg(long)]
    pub accel: Option<AccelKind>,
}

fn build(desc: SceneDesc, name: &str) -> Result<Scene, Failure> {
    Scene::build(desc).map_err(|e| input_error(anyhow::anyhow!("{name}: {e}")))
}

pub fn run_explain(args: ExplainArgs) -> Result<u8, Failure> {
    let mut desc = load(args.scene.as_deref())?;
    let r = &mut desc.render;
    r.width = args.width.unwrap_or(r.width);
    r.height = args.height.unwrap_or(r.height);
    r.max_depth = args.max_depth.unwrap_or(r.max_depth);
    r.accel = args.accel.unwrap_or(r.accel);
    let name = args
        .scene
        .as_ref()
        .map_or("<built-in scene>".into(), |p| p.display().to_string());
    let backdrop_desc = (args.format == Format::Svg).then(|| desc.clone());
    let scene = build(desc, &name)?;
    let e = explain_pixel(&scene, args.pixel.x, args.pixel.y).map_err(input_error)?;
    let text = match args.format {
        Format::Text => to_text(&e),
        Format::Json => serde_json::to_string_pretty(&to_json(&e))? + "\n",
        Format::Dot => to_dot(&e),
        Format::Svg => {
            // The backdrop is the same scene, smaller and at one sample: the SVG stretches
            // it to the full image size the rays are projected into.
            let mut small = backdrop_desc.unwrap_or_default();
            let (w, h) = (small.render.width as f32, small.render.height as f32);
            let scale = (SVG_BACKDROP_EDGE / w.max(h)).min(1.0);
            small.render.width = ((w * scale).round() as u32).max(1);
            small.render.height = ((h * scale).round() as u32).max(1);
            small.render.samples = 1;
            let small = build(small, &name)?;
            let backdrop = render(&small, &RenderOptions::default()).image;
            to_svg(&e, &scene, Some(&backdrop))
        }
    };
    match &args.output {
        Some(path) => {
            write_atomically(path, text.as_bytes())?;
            eprintln!("wrote {}", path.display());
        }
        None => crate::print_out(&text)?,
    }
    Ok(0)
}

/// The folder the AOVs go to: the output image's.
fn aov_dir(output: &Path) -> &Path {
    match output.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Checks every file the render will write (the image, `--heatmap`, each `--aov` PNG and
/// EXR) before rendering: each folder exists and is writable, and no two name the same
/// file (`-o depth.png --aov depth`, `-o x.png --heatmap ./x.png`).
pub fn check_outputs(
    output: &Path,
    heatmap: Option<&Path>,
    kinds: &[AovKind],
) -> Result<(), Failure> {
    let dir = aov_dir(output);
    let mut aovs: Vec<PathBuf> = Vec::new();
    for &kind in kinds {
        let (png, exr) = aov_paths(dir, kind);
        if !aovs.contains(&png) {
            aovs.push(png);
            aovs.push(exr);
        }
    }
    let mut all: Vec<&Path> = vec![output];
    all.extend(heatmap);
    all.extend(aovs.iter().map(PathBuf::as_path));
    check_outputs_exist(&all).map_err(input_error)
}

/// Computes and writes the AOVs `kinds` names beside `output` (each once).
pub fn write_aovs(
    scene: &Scene,
    kinds: &[AovKind],
    output: &Path,
    threads: Option<u32>,
) -> Result<(), Failure> {
    let mut unique: Vec<AovKind> = Vec::new();
    for &k in kinds {
        if !unique.contains(&k) {
            unique.push(k);
        }
    }
    if unique.is_empty() {
        return Ok(());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0) as usize)
        .build()
        .context("cannot start the AOV worker threads")?;
    let aovs = pool.install(|| render_aovs(scene, &unique));
    let dir = aov_dir(output);
    for aov in &aovs {
        let (png, exr, legend) =
            write_aov(aov, dir).with_context(|| format!("the {} AOV was not saved", aov.kind))?;
        eprintln!("wrote {} and {}: {legend}", png.display(), exr.display());
    }
    Ok(())
}
