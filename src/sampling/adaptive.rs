//! The adaptive supersampler's settings (`[render] samples = "adaptive"`, with
//! `[render.adaptive]` `threshold` and `max_depth`). The algorithm that uses them is
//! [`crate::render::adaptive`]; the settings live here, below the scene, so that scene
//! descriptions can hold them without importing the renderer.

/// The adaptive sampler's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adaptive {
    /// Largest corner difference (per channel, linear radiance) left unsubdivided.
    pub threshold: f32,
    /// Deepest subdivision: a pixel is cut into at most `4^max_depth` squares.
    pub max_depth: u32,
}

impl Default for Adaptive {
    fn default() -> Self {
        Adaptive {
            threshold: 0.1,
            max_depth: 3,
        }
    }
}

/// Deepest `max_depth` accepted.
pub const MAX_DEPTH: u32 = 6;
