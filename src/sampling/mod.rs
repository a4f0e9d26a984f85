//! Stage 1 — sampling vocabulary, below the camera and the scene: where samples go in a
//! pixel ([`sampler`]), how they are weighted into pixels ([`filter`]), the image they
//! accumulate into ([`film`]), the adaptive sampler's settings ([`adaptive`]), the
//! warps from the unit square ([`warp`]) and the pixel font that labels images
//! ([`font`]).

pub mod adaptive;
pub mod film;
pub mod filter;
pub mod font;
pub mod sampler;
pub mod warp;

pub use adaptive::Adaptive;
pub use film::Image;
pub use filter::{Filter, FilterKind};
pub use sampler::{CameraSample, Dims, SamplerKind};
pub use warp::concentric_disk;
