//! `whitted view SCENE`: an interactive window over the fast frame path. The window and
//! its event loop live in [`app`]; the camera math in [`controls`] and the choice of what
//! to render next in [`schedule`] are plain functions, unit-tested without a window;
//! [`present`] turns accumulated samples into the window's pixels. The library knows
//! nothing of windows.

mod app;
mod controls;
mod overlay;
mod present;
mod schedule;

use crate::{EXIT_INPUT, Failure};
use clap::Args;
use std::path::PathBuf;
use whitted::accel::AccelKind;

#[derive(Args, Debug)]
pub struct ViewArgs {
    /// The scene file (TOML) or a model (.obj, .ply, .gltf, .glb).
    pub scene: PathBuf,
    /// Window size, WIDTHxHEIGHT (default: the scene's image size).
    #[arg(long, value_parser = crate::bench::parse_size)]
    pub size: Option<(u32, u32)>,
    /// Samples per pixel to accumulate once the camera stops (default: the scene's
    /// `samples` when above 1, else 64).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1 << 16))]
    pub samples: Option<u32>,
    /// Deepest secondary ray (overrides the scene; `+`/`-` change it in the window).
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=1000))]
    pub max_depth: Option<u32>,
    /// Acceleration structure (overrides the scene; `B` cycles in the window).
    #[arg(long)]
    pub accel: Option<AccelKind>,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub threads: Option<u32>,
    /// Frame rate to hold while moving, by lowering the resolution.
    #[arg(long, default_value_t = 30.0, value_parser = parse_fps)]
    pub target_fps: f64,
    /// Print the title's statistics (fps, Mrays/s, samples, resolution) to standard
    /// output once a second.
    #[arg(long)]
    pub print_stats: bool,
    /// For tests only: render at the window's size always, write what the window shows
    /// to DIR/first-K.png (the first full-size sample) and DIR/converged-K.png, and print
    /// `view-test:` lines to standard output, K counting still views.
    #[arg(long, hide = true, value_name = "DIR")]
    pub test_dir: Option<PathBuf>,
}

fn parse_fps(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && (1.0..=1000.0).contains(&v) => Ok(v),
        _ => Err(format!(
            "expected frames per second between 1 and 1000, got `{s}`"
        )),
    }
}

/// Exit status when no window can be opened (no display): like bad input, 2.
const EXIT_NO_DISPLAY: u8 = EXIT_INPUT;

fn no_display(why: impl std::fmt::Display) -> Failure {
    Failure {
        code: EXIT_NO_DISPLAY,
        error: anyhow::anyhow!(
            "no display: `whitted view` needs a window ({why}); use `whitted render` to \
             render to a file"
        ),
    }
}

pub fn run_view(args: ViewArgs) -> Result<u8, Failure> {
    // Load first, so a bad scene says so whether or not there is a display.
    let app = app::App::new(args)?;
    if cfg!(all(
        unix,
        not(any(
            target_os = "macos",
            target_os = "ios",
            target_os = "android"
        ))
    )) {
        let set = |v: &str| std::env::var_os(v).is_some_and(|s| !s.is_empty());
        if !set("DISPLAY") && !set("WAYLAND_DISPLAY") && !set("WAYLAND_SOCKET") {
            return Err(no_display("neither DISPLAY nor WAYLAND_DISPLAY is set"));
        }
    }
    app.run()
}
