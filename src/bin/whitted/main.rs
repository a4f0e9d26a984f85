//! The `whitted` command: a thin layer over the library. Flags are checked, the scene is
//! loaded and built, rendered with a progress bar, and written atomically.

mod bench;
mod bench_accel;
mod bench_load;
mod bench_rays;
mod bench_scenes;
mod cli;
mod explain;
mod farm;
mod info;
mod view;

use anyhow::Context;
use clap::Parser;
use cli::{Cli, Command, MergeArgs, RenderArgs};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use whitted::farm::TileSpec;
use whitted::io::model::ModelSetup;
use whitted::io::{ImageFormat, write_image};
use whitted::render::render_region;
use whitted::render::{RenderOptions, RenderOutput, render};
use whitted::scene::{Scene, SceneDesc};

/// Exit status for bad input (scene file, flags), as clap uses for bad flags.
const EXIT_INPUT: u8 = 2;
const EXIT_INTERRUPTED: u8 = 130;

static CANCEL: AtomicBool = AtomicBool::new(false);

/// A failure with the exit status it deserves.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure {
            code: 1,
            error: e.into(),
        }
    }
}

fn input_error(error: impl Into<anyhow::Error>) -> Failure {
    Failure {
        code: EXIT_INPUT,
        error: error.into(),
    }
}

fn main() -> ExitCode {
    quiet_on_closed_stdout();
    let cli = Cli::parse();
    for dir in &cli.allow_path {
        if let Err(e) = whitted::io::access::allow_dir(dir) {
            eprintln!("error: --allow-path: {e}");
            return ExitCode::from(EXIT_INPUT);
        }
    }
    let result = match cli.command {
        None => run_render(RenderArgs {
            output: "render.png".into(),
            ..RenderArgs::default()
        }),
        Some(Command::Render(args)) => run_render(args),
        Some(Command::Merge(args)) => run_merge(args),
        Some(Command::Farm(args)) => farm::run_farm(args),
        Some(Command::Validate { scene }) => run_validate(&scene),
        Some(Command::Explain(args)) => explain::run_explain(args),
        Some(Command::Bench(args)) => bench::run_bench(args),
        Some(Command::View(args)) => view::run_view(args),
        Some(Command::Info { file }) => info::run_info(&file),
        Some(Command::Completions { shell }) => {
            let mut cmd = <Cli as clap::CommandFactory>::command();
            clap_complete::generate(shell, &mut cmd, "whitted", &mut std::io::stdout());
            Ok(0)
        }
        Some(Command::Man) => {
            let cmd = <Cli as clap::CommandFactory>::command();
            clap_mangen::Man::new(cmd)
                .render(&mut std::io::stdout())
                .map(|_| 0)
                .map_err(Failure::from)
        }
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(f) => {
            // Scene errors carry their own multi-line, located rendering.
            eprint!("error: {}", format_error(&f.error));
            ExitCode::from(f.code)
        }
    }
}

/// Ends the program quietly, with success, when the reader of its standard output has
/// gone (`whitted bench | head`), as other command-line tools end on a closed pipe.
/// Rust ignores SIGPIPE, so the write fails instead, and `println!` turns the failure
/// into a panic with a backtrace; the hook catches that panic and passes on others. Any
/// other failure to write standard output (`> /dev/full`) ends it with an error message
/// and status 1.
fn quiet_on_closed_stdout() {
    let report = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        // EPIPE is 32 on Linux and macOS; Windows says "pipe is being closed" (232).
        let closed = ["os error 32)", "os error 232)"]
            .iter()
            .any(|code| message.ends_with(code));
        if let Some(cause) = message.strip_prefix("failed printing to stdout") {
            if closed {
                std::process::exit(0);
            }
            let cause = cause.trim_start_matches(':').trim();
            eprintln!("error: cannot write to standard output: {cause}");
            std::process::exit(1);
        }
        report(info)
    }));
}

/// Writes `text` to standard output and flushes it: a closed pipe ends the program as
/// [`quiet_on_closed_stdout`] says, any other failure is an error.
fn print_out(text: &str) -> Result<(), Failure> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        Err(e) => Err(anyhow::anyhow!("cannot write to standard output: {e}").into()),
    }
}

fn format_error(e: &anyhow::Error) -> String {
    let mut s = format!("{e}");
    for cause in e.chain().skip(1) {
        s.push_str(&format!("\n  caused by: {cause}"));
    }
    if !s.ends_with('\n') {
        s.push('\n');
    }
    s
}

fn load(path: Option<&Path>) -> Result<SceneDesc, Failure> {
    load_with(path, &ModelSetup::default())
}

/// [`load`], with a model file's scene made as `setup` says.
fn load_with(path: Option<&Path>, setup: &ModelSetup) -> Result<SceneDesc, Failure> {
    let desc = match path {
        // A model file (.obj, .ply, .gltf, .glb) gets a scene made around it (camera,
        // ground, lights, samples; see whitted::io::model).
        Some(p) => whitted::io::load_with(p, setup).map_err(input_error)?,
        None => whitted::io::load_default(),
    };
    for w in &desc.warnings {
        eprintln!("warning: {w}");
    }
    Ok(desc)
}

fn run_validate(path: &Path) -> Result<u8, Failure> {
    let desc = load(Some(path))?;
    let scene =
        Scene::build(desc).map_err(|e| input_error(anyhow::anyhow!("{}: {e}", path.display())))?;
    print_out(&format!(
        "{}: ok ({})\n",
        path.display(),
        validate_summary(&scene)
    ))?;
    Ok(0)
}

/// `n` and the noun, singular for one: `1 light`, `2 lights`.
fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// What `validate` says about a scene that builds: counts, size, sampling, depth.
fn validate_summary(scene: &Scene) -> String {
    let set = &scene.settings;
    let sampling = match &set.adaptive {
        // Each pixel's four corners are traced (shared with its neighbours); a pixel
        // subdivided to the full depth traces every point of its (2^d + 1)² grid.
        Some(a) => {
            let side = (1u64 << a.max_depth.min(whitted::sampling::adaptive::MAX_DEPTH)) + 1;
            format!(
                "adaptive sampling: 4 to {} samples per pixel (threshold {}, depth {})",
                side * side,
                a.threshold,
                a.max_depth
            )
        }
        None => count(set.samples as usize, "sample", "samples"),
    };
    format!(
        "{}, {}, {}, {}x{}, {sampling}, depth {}",
        count(scene.object_names.len(), "object", "objects"),
        count(
            scene.lights.len() + scene.extended_lights.len(),
            "light",
            "lights"
        ),
        count(scene.materials.len(), "material", "materials"),
        set.width,
        set.height,
        set.max_depth,
    )
}

fn run_render(args: RenderArgs) -> Result<u8, Failure> {
    // Check the output name before spending time on the render.
    ImageFormat::from_path(&args.output).map_err(input_error)?;
    if let Some(h) = &args.heatmap {
        ImageFormat::from_path(h).map_err(input_error)?;
    }
    // A sequence makes its frames' folders as it writes them; a still's must exist.
    if args.frames.is_none() && args.frame.is_none() {
        explain::check_outputs(&args.output, args.heatmap.as_deref(), &args.aov)?;
    }
    let tile = match &args.tile {
        None => None,
        Some(t) => Some(check_tile_flag(t, &args)?),
    };
    let setup = model_setup(&args)?;
    let mut desc = load_with(args.scene.as_deref(), &setup)?;
    let r = &mut desc.render;
    r.width = args.width.unwrap_or(r.width);
    r.height = args.height.unwrap_or(r.height);
    if let Some(n) = args.samples {
        // A sample count replaces adaptive sampling too.
        r.samples = n;
        r.adaptive = None;
    }
    r.max_depth = args.max_depth.unwrap_or(r.max_depth);
    r.accel = args.accel.unwrap_or(r.accel);
    let scene_name = args
        .scene
        .as_ref()
        .map_or("<built-in scene>".into(), |p| p.display().to_string());
    let frames = frame_flags(&args, &desc)?;
    if let Some(frames) = frames {
        return run_sequence(desc, &args, &frames, tile, &scene_name);
    }
    let scene =
        Scene::build(desc).map_err(|e| input_error(anyhow::anyhow!("{scene_name}: {e}")))?;

    let _ = ctrlc::set_handler(|| CANCEL.store(true, Ordering::Relaxed));
    let bar = progress_bar();
    let progress = |done: usize, total: usize| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    };
    let options = RenderOptions {
        threads: args.threads.map(|t| t as usize),
        progress: Some(&progress),
        cancel: Some(&CANCEL),
        tile: None,
        reference: args.reference,
    };
    if let Some(spec) = tile {
        let done = render_tile(&scene, &args, &args.output, spec, None, &options)?;
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        return Ok(if done { 0 } else { EXIT_INTERRUPTED });
    }
    let out = render(&scene, &options);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    eprintln!("{}", summary(&scene, &out));
    write_image(&args.output, &out.image)
        .with_context(|| "the render was not saved".to_string())?;
    if out.complete {
        eprintln!("wrote {}", args.output.display());
        if let Some(h) = &args.heatmap {
            write_heatmap(&scene, h, args.threads)?;
        }
        explain::write_aovs(&scene, &args.aov, &args.output, args.threads)?;
        Ok(0)
    } else {
        eprintln!(
            "interrupted: wrote the part rendered so far to {}",
            args.output.display()
        );
        Ok(EXIT_INTERRUPTED)
    }
}

/// The model flags of `render`, refused for a scene file (which sets all of that itself).
fn model_setup(args: &RenderArgs) -> Result<ModelSetup, Failure> {
    let is_model = args
        .scene
        .as_deref()
        .is_some_and(whitted::io::mesh::is_asset_path);
    let given = [
        (args.no_ground, "--no-ground"),
        (args.reframe, "--reframe"),
        (args.studio_lights.is_some(), "--studio-lights"),
    ];
    if let Some((_, flag)) = given.iter().find(|g| g.0 && !is_model) {
        return Err(input_error(anyhow::anyhow!(
            "{flag} is for model files (.obj, .ply, .gltf, .glb); a scene file sets its own ground, lights and camera"
        )));
    }
    let d = ModelSetup::default();
    Ok(ModelSetup {
        ground: !args.no_ground,
        frame: args.reframe,
        studio_lights: args.studio_lights.unwrap_or(d.studio_lights),
        samples: d.samples,
    })
}

/// Parses `--tile I/N` and checks the flags around it.
fn check_tile_flag(text: &str, args: &RenderArgs) -> Result<TileSpec, Failure> {
    let spec = TileSpec::parse(text).map_err(|e| {
        input_error(anyhow::anyhow!(
            "--tile {text}: column {}: {}",
            e.column,
            e.message
        ))
    })?;
    if ImageFormat::from_path(&args.output).ok() != Some(ImageFormat::Exr) {
        return Err(input_error(anyhow::anyhow!(
            "--tile writes an OpenEXR part: name the output `.exr`, not `{}`",
            args.output.display()
        )));
    }
    if args.heatmap.is_some() || !args.aov.is_empty() {
        return Err(input_error(anyhow::anyhow!(
            "--tile renders a part of the image: --heatmap and --aov are for whole images"
        )));
    }
    Ok(spec)
}

/// `render --tile I/N`: the tile's pixels, bit for bit those of a whole render, into an
/// OpenEXR part at `path` whose data window is the tile's place. False when interrupted
/// (nothing is written then).
fn render_tile(
    scene: &Scene,
    args: &RenderArgs,
    path: &Path,
    spec: TileSpec,
    frame: Option<u32>,
    options: &RenderOptions,
) -> Result<bool, Failure> {
    let s = &scene.settings;
    let rect = spec
        .rect(s.width, s.height)
        .map_err(|e| input_error(anyhow::anyhow!("--tile {spec}: {}", e.message)))?;
    let attrs = whitted::farm::tile_attributes(
        args.scene.as_deref(),
        whitted::scene::default_scene_toml(),
        s,
        frame,
    )
    .context("cannot read the scene to record its identity")?;
    let out = render_region(scene, options, rect);
    eprintln!("{}", summary(scene, &out));
    if !out.complete {
        eprintln!("interrupted: tile {spec} not written");
        return Ok(false);
    }
    whitted::farm::write_tile(path, out.image, (s.width, s.height), spec, attrs)
        .context("the tile was not saved")?;
    eprintln!(
        "wrote {} (tile {spec}: [{}, {}) x [{}, {}))",
        path.display(),
        rect.0,
        rect.2,
        rect.1,
        rect.3
    );
    Ok(true)
}

/// The frames `--frames`/`--frame` ask for; an animated scene without them renders its
/// first frame. `None`: a still.
fn frame_flags(args: &RenderArgs, desc: &SceneDesc) -> Result<Option<Vec<u32>>, Failure> {
    let frames = match (&args.frames, args.frame) {
        (Some(_), Some(_)) => {
            return Err(input_error(anyhow::anyhow!(
                "give --frames or --frame, not both"
            )));
        }
        (Some(text), None) => whitted::farm::frames::parse_frames(text).map_err(|e| {
            input_error(anyhow::anyhow!(
                "--frames {text}: column {}: {}",
                e.column,
                e.message
            ))
        })?,
        (None, Some(f)) => vec![f],
        (None, None) => match &desc.animation {
            None => return Ok(None),
            Some(a) => vec![a.frames.map_or(0, |f| f.0)],
        },
    };
    if frames.len() > 1 && !whitted::farm::frames::has_frame_pattern(&args.output) {
        return Err(input_error(anyhow::anyhow!(
            "{} frames into one file: put a run of # in the output name for the frame number, e.g. -o out/frame_####.png",
            frames.len()
        )));
    }
    if args.heatmap.is_some() || !args.aov.is_empty() {
        return Err(input_error(anyhow::anyhow!(
            "--heatmap and --aov are for stills, not frames of a sequence"
        )));
    }
    Ok(Some(frames))
}

/// Renders `frames` of the scene (each into its own file, or tile of it), loading the
/// scene once and building what does not move once; frames already on disk are skipped
/// unless `--overwrite`.
fn run_sequence(
    desc: SceneDesc,
    args: &RenderArgs,
    frames: &[u32],
    tile: Option<TileSpec>,
    scene_name: &str,
) -> Result<u8, Failure> {
    use whitted::scene::animation::Sequence;
    let mut seq = Sequence::new(desc);
    seq.check(frames)
        .map_err(|e| input_error(anyhow::anyhow!("{scene_name}: {e}")))?;
    let _ = ctrlc::set_handler(|| CANCEL.store(true, Ordering::Relaxed));
    let (mut rendered, mut skipped) = (0, 0);
    for &frame in frames {
        let path = whitted::farm::frames::frame_path(&args.output, frame);
        if !args.overwrite && path.is_file() {
            skipped += 1;
            continue;
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create `{}`", dir.display()))?;
        }
        let scene = seq
            .scene(frame)
            .map_err(|e| input_error(anyhow::anyhow!("{scene_name}: {e}")))?;
        let bar = progress_bar();
        let progress = |done: usize, total: usize| {
            if let Some(b) = &bar {
                b.set_length(total as u64);
                b.set_position(done as u64);
            }
        };
        let options = RenderOptions {
            threads: args.threads.map(|t| t as usize),
            progress: Some(&progress),
            cancel: Some(&CANCEL),
            tile: None,
            reference: args.reference,
        };
        eprint!("frame {frame}: ");
        let done = match tile {
            Some(spec) => render_tile(scene, args, &path, spec, Some(frame), &options)?,
            None => {
                let out = render(scene, &options);
                eprintln!("{}", summary(scene, &out));
                if out.complete {
                    write_image(&path, &out.image).context("the frame was not saved")?;
                    eprintln!("wrote {}", path.display());
                }
                out.complete
            }
        };
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        if !done {
            eprintln!("interrupted: frame {frame} not written");
            return Ok(EXIT_INTERRUPTED);
        }
        rendered += 1;
    }
    eprintln!(
        "{} frames: {rendered} rendered, {skipped} already on disk{}",
        frames.len(),
        if skipped > 0 {
            " (skipped; --overwrite renders them again)"
        } else {
            ""
        }
    );
    match seq.builds() {
        0 => {}
        1 => eprintln!("the scene and its accelerator were built once"),
        n => eprintln!("the scene was built {n} times (an animated plane: once a frame)"),
    }
    Ok(0)
}

/// `merge`: every tile once, of one render, into the whole image.
fn run_merge(args: MergeArgs) -> Result<u8, Failure> {
    ImageFormat::from_path(&args.output).map_err(input_error)?;
    match whitted::farm::merge_files(&args.parts, &args.output) {
        Ok(image) => {
            eprintln!(
                "wrote {} ({}x{} from {} tiles)",
                args.output.display(),
                image.width,
                image.height,
                args.parts.len()
            );
            Ok(0)
        }
        Err(e @ whitted::farm::MergeError::Write(_)) => Err(e.into()),
        Err(e) => Err(input_error(e)),
    }
}

/// The `--heatmap` pass: the `tests` AOV (primitive and node tests per pixel, counted by
/// tracing the image again) in false colour with its legend.
fn write_heatmap(scene: &Scene, path: &Path, threads: Option<u32>) -> Result<(), Failure> {
    use whitted::inspect::aov::{AovKind, render_aovs};
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0) as usize)
        .build()?;
    let aov = pool
        .install(|| render_aovs(scene, &[AovKind::Tests]))
        .remove(0);
    write_image(path, &aov.false_color_image()).context("the heatmap was not saved")?;
    eprintln!("wrote {} ({})", path.display(), aov.false_color().legend);
    Ok(())
}

fn progress_bar() -> Option<ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = ProgressBar::new(1);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} rendering [{bar:40}] {percent:>3}% {elapsed} (eta {work_eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .with_key(
            "work_eta",
            |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let eta = eta(s.elapsed(), s.pos(), s.len().unwrap_or(0));
                let _ = match eta {
                    Some(t) => write!(w, "{}s", t.as_secs_f64().round()),
                    None => write!(w, "-"),
                };
            },
        )
        .progress_chars("=> "),
    );
    Some(bar)
}

/// Time left at the mean rate so far: `elapsed · (total − done) / done`, with `done` and
/// `total` in pixels (tiles differ in cost and finish in bursts; the pixels rendered
/// since the start average them out). `None` until a hundredth of the image is done.
fn eta(elapsed: std::time::Duration, done: u64, total: u64) -> Option<std::time::Duration> {
    if total == 0 || done == 0 || done * 100 < total {
        return None;
    }
    let left = total.saturating_sub(done) as f64;
    Some(elapsed.mul_f64(left / done as f64))
}

fn summary(scene: &Scene, out: &RenderOutput) -> String {
    let s = &out.stats;
    let set = &scene.settings;
    let secs = out.elapsed.as_secs_f64();
    let m = |n: u64| format!("{:.2}M", n as f64 / 1e6);
    let sampling = match (&set.adaptive, &out.adaptive) {
        (Some(a), Some(counts)) => {
            format!(
                "adaptive (threshold {}, depth {})",
                a.threshold, a.max_depth
            ) + &format!(
                "; {} primary rays where subdividing every pixel takes {}: saved {} ({:.1}%)",
                counts.traced,
                counts.uniform,
                counts.saved(),
                100.0 * counts.saved() as f64 / counts.uniform.max(1) as f64
            )
        }
        _ => format!("{} spp", set.samples),
    };
    let mut extras = Vec::new();
    if set.sampler != Default::default() {
        extras.push(format!("sampler {}", set.sampler.name()));
    }
    if !set.filter.is_pixel_box() {
        extras.push(format!(
            "filter {} r {}",
            set.filter.kind.name(),
            set.filter.radius
        ));
    }
    let extras = if extras.is_empty() {
        String::new()
    } else {
        format!(", {}", extras.join(", "))
    };
    format!(
        "rendered {}x{} at {sampling}{extras}, depth {}, accel {}, {} in {:.3} s\n  rays: {} primary, {} shadow, {} reflected, {} refracted ({} total)\n  intersection tests: {} primitive, {} node; {:.2} Mrays/s",
        set.width,
        set.height,
        set.max_depth,
        set.accel,
        out.path.describe(),
        secs,
        m(s.primary),
        m(s.shadow),
        m(s.reflected),
        m(s.refracted),
        m(s.total_rays()),
        m(s.traversal.primitive_tests),
        m(s.traversal.nodes),
        s.total_rays() as f64 / secs.max(1e-9) / 1e6,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn eta_follows_the_pixels_done() {
        // A quarter of 1000 pixels in 3 s: the other three quarters take 9 s.
        assert_eq!(
            eta(Duration::from_secs(3), 250, 1000),
            Some(Duration::from_secs(9))
        );
        assert_eq!(
            eta(Duration::from_secs(5), 1000, 1000),
            Some(Duration::ZERO)
        );
        // Too little done to say.
        assert_eq!(eta(Duration::from_secs(1), 9, 1000), None);
        assert_eq!(eta(Duration::from_secs(1), 0, 0), None);
    }

    #[test]
    fn counts_agree_with_their_number() {
        assert_eq!(count(1, "light", "lights"), "1 light");
        assert_eq!(count(0, "light", "lights"), "0 lights");
        assert_eq!(count(2, "sample", "samples"), "2 samples");
    }
}
