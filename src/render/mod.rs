//! Stages 6–7 — the Whitted recursion ([`integrator`]), the adaptive sampler
//! ([`adaptive`]), the batched fast path ([`fast`]) and the parallel loop over tiles that
//! drives them ([`renderer`]) into a [`crate::sampling::Image`].

pub mod adaptive;
pub mod fast;
pub mod integrator;
pub mod renderer;
mod splat;
mod stats;

pub use integrator::{LightEvent, MediumStack, RayKind, Recorder, Whitted};
pub use renderer::{Progress, RenderOptions, RenderOutput, RenderPath, render, render_region};
pub use stats::RayStats;

/// Tile edge in pixels of the scalar renderer, and of adaptive sampling on either path
/// (pixel corners are shared within a tile, so its ray counts depend on the tiles).
pub const TILE: u32 = 16;
