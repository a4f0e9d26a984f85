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
    (x0, y0, x1, y1): (u32, u32, u32, u32),
    a: &Adaptive,
    stats: &mut RayStats,
    leaf: &mut impl FnMut((f32, f32), f32, Color),
) -> (Vec<Color>, AdaptiveStats) {
    let depth = a.max_depth.min(MAX_DEPTH);
    let g = 1u32 << depth;
    let (tw, th) = ((x1 - x0) as usize, (y1 - y0) as usize);
    let before = stats.primary;
    let corner =
        |gx: u32, gy: u32, stats: &mut RayStats| trace_at(scene, integrator, gx, gy, g, stats);
    // The pixel corners of the tile, shared by the pixels around them.
    let mut corners = Vec::with_capacity((tw + 1) * (th + 1));
    for j in 0..=th as u32 {
        for i in 0..=tw as u32 {
            corners.push(corner((x0 + i) * g, (y0 + j) * g, stats));
        }
    }
    let side = g as usize + 1;
    let mut cache: Vec<Option<Color>> = vec![None; side * side];
    let mut pixels = Vec::with_capacity(tw * th);
    for j in 0..th {
        for i in 0..tw {
            cache.iter_mut().for_each(|c| *c = None);
            cache[0] = Some(corners[j * (tw + 1) + i]);
            cache[g as usize] = Some(corners[j * (tw + 1) + i + 1]);
            cache[g as usize * side] = Some(corners[(j + 1) * (tw + 1) + i]);
            cache[g as usize * side + g as usize] = Some(corners[(j + 1) * (tw + 1) + i + 1]);
            let mut pixel = Pixel {
                base: ((x0 + i as u32) * g, (y0 + j as u32) * g),
                g,
                side,
                cache: &mut cache,
                threshold: a.threshold,
            };
            pixels.push(pixel.square(0, 0, g, &mut |gx, gy| corner(gx, gy, stats), leaf));
        }
    }
    let per_pixel = (side * side - 4) as u64;
    let adaptive = AdaptiveStats {
        traced: stats.primary - before,
        uniform: ((tw + 1) * (th + 1)) as u64 + (tw * th) as u64 * per_pixel,
    };
    (pixels, adaptive)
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
    fn get(&mut self, lx: u32, ly: u32, trace: &mut impl FnMut(u32, u32) -> Color) -> Color {
        let k = ly as usize * self.side + lx as usize;
        if let Some(c) = self.cache[k] {
            return c;
        }
        let c = trace(self.base.0 + lx, self.base.1 + ly);
        self.cache[k] = Some(c);
        c
    }

    /// The mean over the square with top-left corner `(lx, ly)` and edge `size` (fine
    /// units); each final square is also given to `leaf`.
    fn square(
        &mut self,
        lx: u32,
        ly: u32,
        size: u32,
        trace: &mut impl FnMut(u32, u32) -> Color,
        leaf: &mut impl FnMut((f32, f32), f32, Color),
    ) -> Color {
        let c = [
            self.get(lx, ly, trace),
            self.get(lx + size, ly, trace),
            self.get(lx, ly + size, trace),
            self.get(lx + size, ly + size, trace),
        ];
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
            return mean;
        }
        let h = size / 2;
        let sum = self.square(lx, ly, h, trace, leaf)
            + self.square(lx + h, ly, h, trace, leaf)
            + self.square(lx, ly + h, h, trace, leaf)
            + self.square(lx + h, ly + h, h, trace, leaf);
        sum * 0.25
    }
}

/// The primary ray through fine-grid point `(gx, gy)` (`g` points per pixel): the same
/// ray whichever pixel or tile asks, so shared corners agree.
fn trace_at(
    scene: &Scene,
    integrator: &Whitted,
    gx: u32,
    gy: u32,
    g: u32,
    stats: &mut RayStats,
) -> Color {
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
    let ray = scene.camera.generate(0, 0, &s, dims.time);
    stats.primary += 1;
    integrator.trace(&ray, 0, &MediumStack::default(), stats)
}
