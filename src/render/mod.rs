//! Stages 6–7 — the Whitted recursion ([`integrator`]), the samples per pixel
//! ([`sampler`]), the image they accumulate into ([`film`]) and the parallel loop over
//! tiles that drives them ([`renderer`]).

pub mod adaptive;
pub mod aov;
pub mod explain;
pub mod fast;
pub mod film;
pub mod filter;
pub mod heatmap;
pub mod integrator;
pub mod renderer;
pub mod sampler;
mod stats;

pub use film::Image;
pub use integrator::{LightEvent, MediumStack, RayKind, Recorder, Whitted};
pub use renderer::{Progress, RenderOptions, RenderOutput, render};
pub use stats::RayStats;
