//! Raw command-line flags (clap), before they are checked against a scene.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use whitted::accel::AccelKind;

#[derive(Parser, Debug)]
#[command(
    name = "whitted",
    version,
    about = "A Whitted ray tracer: reflection, refraction, shadows."
)]
#[command(after_help = "With no command, renders the built-in default scene to render.png.")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Let the files a scene or model names (meshes, material libraries, buffers,
    /// textures) come from DIR too, not only from the naming file's folder and the
    /// scene's. Repeatable.
    #[arg(long, global = true, value_name = "DIR")]
    pub allow_path: Vec<PathBuf>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene file, a model file (.obj, .ply, .gltf, .glb) or the built-in scene to
    /// an image.
    Render(RenderArgs),
    /// Assemble the tiles of one render (`render --tile I/N`) into the whole image.
    Merge(MergeArgs),
    /// Split renders over a Slurm cluster: `farm slurm` writes the job, `farm status`
    /// reports it.
    Farm(crate::farm::FarmArgs),
    /// Check a scene file without rendering it.
    Validate {
        /// The scene file (TOML).
        scene: PathBuf,
    },
    /// Print the ray tree of one pixel: every ray, hit, light and weight behind its colour.
    Explain(crate::explain::ExplainArgs),
    /// Benchmarks: `bench frames SCENE` times the fast frame path.
    Bench(crate::bench::BenchArgs),
    /// Open a window and fly through a scene, ray traced interactively (H for the keys).
    View(crate::view::ViewArgs),
    /// Print what a model or scene file holds: triangles, bounds, materials, cameras,
    /// lights, and what was ignored.
    Info {
        /// A model file (.obj, .ply, .gltf, .glb) or a scene file (TOML).
        file: PathBuf,
    },
    /// Print a shell completion script: `whitted completions bash > ~/.local/share/bash-completion/completions/whitted`.
    Completions {
        /// bash, zsh, fish, elvish or powershell.
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff): `whitted man > ~/.local/share/man/man1/whitted.1`.
    Man,
}

#[derive(Args, Debug, Default)]
pub struct RenderArgs {
    /// The scene file (TOML) or a model file (.obj, .ply, .gltf, .glb; rendered on a
    /// ground plane under a key and a fill light unless it brings its own); the built-in
    /// default scene if omitted.
    pub scene: Option<PathBuf>,
    /// Output image: .png, .ppm (8-bit sRGB) or .exr, .pfm (32-bit float, linear).
    #[arg(short, long, default_value = "render.png")]
    pub output: PathBuf,
    /// Image width in pixels (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1 << 20))]
    pub width: Option<u32>,
    /// Image height in pixels (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1 << 20))]
    pub height: Option<u32>,
    /// Samples per pixel (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1 << 16))]
    pub samples: Option<u32>,
    /// Deepest secondary ray; the primary ray is depth 0 (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=1000))]
    pub max_depth: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub threads: Option<u32>,
    /// Acceleration structure: none, spheres, sphere-tree, grid, octree, bvh2 (binary
    /// BVH, scalar) or bvh (the default: 8-wide SIMD BVH; `bvh8` is the same). All give the
    /// same image.
    #[arg(long, value_name = "NAME")]
    pub accel: Option<AccelKind>,
    /// Also write a false-colour image of primitive intersection tests per pixel, with a
    /// colour-scale legend (a second pass over the image; any output format).
    #[arg(long, value_name = "IMAGE")]
    pub heatmap: Option<std::path::PathBuf>,
    /// Also write an AOV beside the output as NAME.png (false colour) and NAME.exr (raw):
    /// depth, normal, albedo, object-id, material-id, tree-depth, tests, shadow-rays.
    /// Repeatable.
    #[arg(long, value_name = "NAME")]
    pub aov: Vec<whitted::inspect::aov::AovKind>,
    /// A model file: no ground plane under it.
    #[arg(long)]
    pub no_ground: bool,
    /// A model file: frame it with a camera of its own even if the file has a camera.
    #[arg(long)]
    pub reframe: bool,
    /// A model file: when to add the key and fill lights: auto (when the file has no
    /// lights; the default), always, never.
    #[arg(long, value_name = "WHEN")]
    pub studio_lights: Option<whitted::io::model::StudioLights>,
    /// Render only tile I of N (1 ≤ I ≤ N; the N tiles cover the image once) into an
    /// OpenEXR part (`-o part.exr`) for `whitted merge`.
    #[arg(long, value_name = "I/N")]
    pub tile: Option<String>,
    /// Render these frames of the scene's animation: `A..B`, `A..BxSTEP`, `1,3,7` or a
    /// mixture; the output name's run of `#` becomes the zero-padded frame number
    /// (`-o out/frame_####.png`). Frames already on disk are skipped.
    #[arg(long, value_name = "LIST")]
    pub frames: Option<String>,
    /// Render this one frame of the scene's animation.
    #[arg(long, value_name = "N")]
    pub frame: Option<u32>,
    /// Render frames again even when their file exists.
    #[arg(long)]
    pub overwrite: bool,
    /// Render with the scalar recursion (the reference) instead of the SIMD wavefront,
    /// which otherwise renders every scene it models (the summary says which ran).
    #[arg(long)]
    pub reference: bool,
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The tiles (OpenEXR parts written by `render --tile`), every tile once, any order.
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// The whole image: .png, .ppm, .exr or .pfm, the bytes one `render` writes.
    #[arg(short, long)]
    pub output: PathBuf,
}
