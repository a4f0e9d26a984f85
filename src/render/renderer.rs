//! The parallel loop: the image is cut into tiles, rayon hands tiles to worker threads,
//! and each tile's pixels and ray counts come back to be written in place. A pixel's
//! samples depend only on its coordinates and the seed, so any thread count or tile
//! order gives the same image.

use super::{Image, MediumStack, RayStats, Whitted, sampler};
use crate::math::{Color, Rng};
use crate::scene::Scene;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Tile edge in pixels.
pub const TILE: u32 = 16;

/// Told how far the render is: `(tiles done, tiles in all)`. Called from worker threads.
pub type Progress<'a> = &'a (dyn Fn(usize, usize) + Sync);

#[derive(Default)]
pub struct RenderOptions<'a> {
    /// Worker threads; `None`: all cores.
    pub threads: Option<usize>,
    pub progress: Option<Progress<'a>>,
    /// Set it to stop early; tiles already rendered are kept.
    pub cancel: Option<&'a AtomicBool>,
}

#[derive(Clone, Debug)]
pub struct RenderOutput {
    pub image: Image,
    pub stats: RayStats,
    pub elapsed: Duration,
    /// False when cancelled before every tile was rendered.
    pub complete: bool,
}

/// Renders `scene` with its own settings.
pub fn render(scene: &Scene, options: &RenderOptions) -> RenderOutput {
    let threads = options.threads.unwrap_or(0);
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(|| render_in_pool(scene, options)),
        Err(_) => render_in_pool(scene, options),
    }
}

/// A finished tile: its corner, its pixels row by row, and what tracing it cost.
type TileResult = (u32, u32, Vec<Color>, RayStats);

fn render_in_pool(scene: &Scene, options: &RenderOptions) -> RenderOutput {
    let start = Instant::now();
    let (w, h) = (scene.settings.width, scene.settings.height);
    let tiles: Vec<(u32, u32)> = (0..h.div_ceil(TILE))
        .flat_map(|ty| (0..w.div_ceil(TILE)).map(move |tx| (tx * TILE, ty * TILE)))
        .collect();
    let done = AtomicUsize::new(0);
    let total = tiles.len();
    let results: Vec<Option<TileResult>> = tiles
        .par_iter()
        .map(|&(x0, y0)| {
            if options.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return None;
            }
            let (pixels, stats) = render_tile(scene, x0, y0);
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(p) = options.progress {
                p(n, total);
            }
            Some((x0, y0, pixels, stats))
        })
        .collect();
    let mut image = Image::new(w, h);
    let mut stats = RayStats::default();
    let mut complete = true;
    for r in results {
        let Some((x0, y0, pixels, s)) = r else {
            complete = false;
            continue;
        };
        stats += s;
        let tw = TILE.min(w - x0);
        for (k, c) in pixels.into_iter().enumerate() {
            image.set(x0 + k as u32 % tw, y0 + k as u32 / tw, c);
        }
    }
    RenderOutput {
        image,
        stats,
        elapsed: start.elapsed(),
        complete,
    }
}

/// The pixels of the tile at `(x0, y0)`, row by row.
fn render_tile(scene: &Scene, x0: u32, y0: u32) -> (Vec<Color>, RayStats) {
    let s = &scene.settings;
    let (x1, y1) = ((x0 + TILE).min(s.width), (y0 + TILE).min(s.height));
    let integrator = Whitted::new(scene);
    let mut stats = RayStats::default();
    let mut pixels = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
    for y in y0..y1 {
        for x in x0..x1 {
            pixels.push(render_pixel(scene, &integrator, x, y, &mut stats));
        }
    }
    (pixels, stats)
}

/// One pixel: the average of its samples.
pub fn render_pixel(
    scene: &Scene,
    integrator: &Whitted,
    x: u32,
    y: u32,
    stats: &mut RayStats,
) -> Color {
    let n = scene.settings.samples.max(1);
    let mut rng = Rng::for_pixel(x, y, scene.settings.seed);
    let mut sum = Color::ZERO;
    let media = MediumStack::default();
    sampler::for_each_sample(n, &mut rng, |sx, sy| {
        let ray = scene.camera.ray(x, y, sx, sy);
        stats.primary += 1;
        sum += integrator.trace(&ray, 0, &media, stats);
    });
    sum / n as f32
}
