//! Adaptive supersampling (Whitted 1980): rays go through the corners of each pixel; a
//! square whose four corner colours differ by more than `threshold` (in any channel) is
//! cut into four, with five new rays (centre and edge midpoints), down to `max_depth`
//! levels. A square's value is the mean of its corners, and a pixel's the area-weighted
//! mean of its squares. Pixel corners are shared by the pixels around them (within a
//! tile), sub-pixel corners by the squares of one pixel.
//!
//! `[render] samples = "adaptive"` turns it on, with `[render.adaptive]` `threshold` (0.1)
//! and `max_depth` (3, at most 6). The render summary says how many rays it traced
//! against what subdividing every pixel to `max_depth` would have cost.
//!
//! With a reconstruction filter other than the pixel box, each final (leaf) square is a
//! sample of its mean colour at its centre, weighted by its area: it is splatted into every
//! pixel whose centre lies within the filter's radius, and a pixel is
//! `Σ w·area·L / Σ w·area` over the squares around it (the renderer's splat path). The box
//! of radius ½ gives back the area-weighted mean of the pixel's own squares.

use super::RayStats;
use super::integrator::{MediumStack, Whitted};
use crate::math::{Color, Rng};
use crate::sampling::CameraSample;
pub use crate::sampling::adaptive::{Adaptive, MAX_DEPTH};
use crate::scene::Scene;

/// What adaptive sampling traced, against subdividing every pixel fully.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AdaptiveStats {
    /// Primary rays traced.
    pub traced: u64,
    /// Primary rays the same tiles would trace with every square subdivided.
    pub uniform: u64,
}

impl AdaptiveStats {
    /// Rays not traced thanks to adaptivity.
    pub fn saved(&self) -> u64 {
        self.uniform.saturating_sub(self.traced)
    }
}

impl std::ops::AddAssign for AdaptiveStats {
    fn add_assign(&mut self, o: Self) {
        self.traced += o.traced;
        self.uniform += o.uniform;
    }
}

/// Renders the pixels `[x0, x1) × [y0, y1)` adaptively, row by row. `leaf` is told each
/// final square: its centre in image pixels, its area in pixels², its mean colour.
pub fn render_tile(
    scene: &Scene,
    integrator: &Whitted,
    rect: (u32, u32, u32, u32),
    a: &Adaptive,
    stats: &mut RayStats,
    leaf: &mut impl FnMut((f32, f32), f32, Color),
) -> (Vec<Color>, AdaptiveStats) {
    let g = 1u32 << a.max_depth.min(MAX_DEPTH);
    let before = stats.primary;
    let mut trace =
        |gx: u32, gy: u32, _: Option<u32>| Some(trace_at(scene, integrator, gx, gy, g, stats));
    // Every point is traced when asked, so every square is decided.
    let pixels = squares(rect, a, &mut trace, leaf).unwrap_or_default();
    let adaptive = AdaptiveStats {
        traced: stats.primary - before,
        uniform: uniform_rays(rect, a),
    };
    (pixels, adaptive)
}

/// Primary rays the tile `rect` would trace with every square subdivided to the depth.
pub fn uniform_rays((x0, y0, x1, y1): (u32, u32, u32, u32), a: &Adaptive) -> u64 {
    let side = (1u64 << a.max_depth.min(MAX_DEPTH)) + 1;
    let (tw, th) = ((x1 - x0) as u64, (y1 - y0) as u64);
    (tw + 1) * (th + 1) + tw * th * (side * side - 4)
}

/// The subdivision of the tile's pixels, with the colours at fine-grid points `(gx, gy)`
/// (`2^max_depth` a pixel, image-wide) from `trace`: told the point and, for a point
/// inside a pixel (not one of its corners, which the pixels around it share), the pixel's
/// index in the tile row by row. Each pixel asks for its own points (its cache is its
/// own, as the reference traces them), each pixel corner is asked once per tile.
///
/// `trace` may not know a point yet (`None`): a square with an unknown corner is left
/// undecided, after asking for all four, and the tile's result is `None`; a caller that
/// traces the points asked for and calls again decides one more level each time (the
/// wavefront traces the points of a round as one batch). `leaf` hears the final squares
/// of the pixels that are complete.
pub fn squares(
    (x0, y0, x1, y1): (u32, u32, u32, u32),
    a: &Adaptive,
    trace: &mut impl FnMut(u32, u32, Option<u32>) -> Option<Color>,
    leaf: &mut impl FnMut((f32, f32), f32, Color),
) -> Option<Vec<Color>> {
    let depth = a.max_depth.min(MAX_DEPTH);
    let g = 1u32 << depth;
    let (tw, th) = ((x1 - x0) as usize, (y1 - y0) as usize);
    // The pixel corners of the tile, shared by the pixels around them.
    let mut corners = Vec::with_capacity((tw + 1) * (th + 1));
    for j in 0..=th as u32 {
        for i in 0..=tw as u32 {
            corners.push(trace((x0 + i) * g, (y0 + j) * g, None));
        }
    }
    let side = g as usize + 1;
    let mut cache: Vec<Option<Color>> = vec![None; side * side];
    let mut pixels = Some(Vec::with_capacity(tw * th));
    for j in 0..th {
        for i in 0..tw {
            cache.iter_mut().for_each(|c| *c = None);
            cache[0] = corners[j * (tw + 1) + i];
            cache[g as usize] = corners[j * (tw + 1) + i + 1];
            cache[g as usize * side] = corners[(j + 1) * (tw + 1) + i];
            cache[g as usize * side + g as usize] = corners[(j + 1) * (tw + 1) + i + 1];
            let base = ((x0 + i as u32) * g, (y0 + j as u32) * g);
            let mut pixel = Pixel {
                base,
                g,
                side,
                cache: &mut cache,
                threshold: a.threshold,
            };
            let index = (j * tw + i) as u32;
            // The corners are cached (or unknown): only points inside the pixel are traced.
            let mut inner = |gx: u32, gy: u32| {
                let corner = (gx - base.0).is_multiple_of(g) && (gy - base.1).is_multiple_of(g);
                if corner {
                    None
                } else {
                    trace(gx, gy, Some(index))
                }
            };
            let c = pixel.square(0, 0, g, &mut inner, leaf);
            match (&mut pixels, c) {
                (Some(p), Some(c)) => p.push(c),
                _ => pixels = None,
            }
        }
    }
    pixels
}

/// One pixel's fine grid of corner colours, filled as squares are subdivided.
struct Pixel<'c> {
    /// The pixel's top-left corner in fine-grid units of the whole image.
    base: (u32, u32),
    /// Fine-grid points per pixel.
    g: u32,
    side: usize,
    cache: &'c mut [Option<Color>],
    threshold: f32,
}

impl Pixel<'_> {
    fn get(
        &mut self,
        lx: u32,
        ly: u32,
        trace: &mut impl FnMut(u32, u32) -> Option<Color>,
    ) -> Option<Color> {
        let k = ly as usize * self.side + lx as usize;
        if let Some(c) = self.cache[k] {
            return Some(c);
        }
        let c = trace(self.base.0 + lx, self.base.1 + ly)?;
        self.cache[k] = Some(c);
        Some(c)
    }

    /// The mean over the square with top-left corner `(lx, ly)` and edge `size` (fine
    /// units); each final square is also given to `leaf`. `None` when a corner of it or of
    /// a square inside it is not known yet.
    fn square(
        &mut self,
        lx: u32,
        ly: u32,
        size: u32,
        trace: &mut impl FnMut(u32, u32) -> Option<Color>,
        leaf: &mut impl FnMut((f32, f32), f32, Color),
    ) -> Option<Color> {
        let c = [
            self.get(lx, ly, trace),
            self.get(lx + size, ly, trace),
            self.get(lx, ly + size, trace),
            self.get(lx + size, ly + size, trace),
        ];
        let [Some(c0), Some(c1), Some(c2), Some(c3)] = c else {
            return None;
        };
        let c = [c0, c1, c2, c3];
        let lo = c[0].min(c[1]).min(c[2].min(c[3]));
        let hi = c[0].max(c[1]).max(c[2].max(c[3]));
        if size == 1 || (hi - lo).max_element() <= self.threshold {
            let mean = (c[0] + c[1] + c[2] + c[3]) * 0.25;
            let inv = 1.0 / self.g as f32;
            let half = 0.5 * size as f32;
            let centre = (
                (self.base.0 as f32 + lx as f32 + half) * inv,
                (self.base.1 as f32 + ly as f32 + half) * inv,
            );
            let edge = size as f32 * inv;
            leaf(centre, edge * edge, mean);
            return Some(mean);
        }
        let h = size / 2;
        // All four asked for even when one is unknown, so a round learns every point.
        let q = [
            self.square(lx, ly, h, trace, leaf),
            self.square(lx + h, ly, h, trace, leaf),
            self.square(lx, ly + h, h, trace, leaf),
            self.square(lx + h, ly + h, h, trace, leaf),
        ];
        let [Some(q0), Some(q1), Some(q2), Some(q3)] = q else {
            return None;
        };
        Some((q0 + q1 + q2 + q3) * 0.25)
    }
}

/// The camera ray through fine-grid point `(gx, gy)` (`g` points per pixel): the same
/// ray whichever pixel or tile asks, so shared corners agree.
pub fn ray_at(scene: &Scene, gx: u32, gy: u32, g: u32) -> crate::math::Ray {
    let dims = scene.sample_dims();
    let (lens, time) = if dims.lens || dims.time {
        let mut rng = Rng::for_pixel(gx, gy, scene.settings.seed ^ 0xA5A5_0F0F_3C3C_9696);
        ((rng.next_f32(), rng.next_f32()), rng.next_f32())
    } else {
        ((0.5, 0.5), 0.0)
    };
    let inv = 1.0 / g as f32;
    let s = CameraSample {
        film: (gx as f32 * inv, gy as f32 * inv),
        lens,
        time,
    };
    scene.camera.generate(0, 0, &s, dims.time)
}

/// The primary ray through fine-grid point `(gx, gy)`, traced.
fn trace_at(
    scene: &Scene,
    integrator: &Whitted,
    gx: u32,
    gy: u32,
    g: u32,
    stats: &mut RayStats,
) -> Color {
    let ray = ray_at(scene, gx, gy, g);
    stats.primary += 1;
    integrator.trace(&ray, 0, &MediumStack::default(), stats)
}
