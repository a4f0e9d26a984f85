//! Stage 1 — sampling vocabulary, below the camera and the scene: where samples go in a
//! pixel ([`sampler`]), how they are weighted into pixels ([`filter`]), the image they
//! accumulate into ([`film`]), the adaptive sampler's settings ([`adaptive`]) and the
//! warps from the unit square ([`warp`]).

pub mod adaptive;
pub mod film;
pub mod filter;
pub mod sampler;
pub mod warp;

pub use adaptive::Adaptive;
pub use film::Image;
pub use filter::{Filter, FilterKind};
pub use sampler::{CameraSample, Dims, SamplerKind};
pub use warp::concentric_disk;
