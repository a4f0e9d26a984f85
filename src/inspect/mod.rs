//! Inspection, above the renderer: what a pixel's ray tree holds ([`explain`], with its
//! text, JSON, DOT and SVG formats) and per-pixel arbitrary output values ([`aov`]), of
//! which the `tests` AOV is the cost heatmap (`--heatmap`). Every number here is one the renderer computed, recorded
//! through the integrator's [`crate::render::Recorder`].

pub mod aov;
pub mod explain;
