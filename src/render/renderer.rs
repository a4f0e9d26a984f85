//! The parallel loop: the image is cut into tiles, rayon hands tiles to worker threads,
//! and each tile's pixels and ray counts come back to be written in place. A pixel's
//! samples depend only on its coordinates and the seed, so any thread count or tile
//! order gives the same image.
//!
//! Three ways to fill a tile, chosen by the scene's settings:
//! - **plain** (box filter of radius ½, the default): each pixel is the mean of its own
//!   samples;
//! - **filtered** (any other filter): each sample is splatted, weighted by the filter, into
//!   every pixel within the radius, in this tile or the next. Splats are summed in 32.32
//!   fixed point, whose addition is exact and so order-free: the image is the same bit for
//!   bit for any tiling and thread count;
//! - **adaptive** (`samples = "adaptive"`, [`super::adaptive`]): with the box filter each
//!   pixel is the area-weighted mean of its own squares; with any other filter each final
//!   square is splatted like a sample (weighted by its area too), as in the filtered mode.

use super::TILE;
use super::adaptive::{self, AdaptiveStats};
use super::splat::{RegionSums, Splats};
use super::{MediumStack, RayStats, Whitted};
use crate::math::Color;
use crate::sampling::{Image, sampler};
use crate::scene::Scene;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Told how far the render is: `(pixels done, pixels in all)`, after each tile. Called
/// from worker threads.
pub type Progress<'a> = &'a (dyn Fn(usize, usize) + Sync);

#[derive(Default)]
pub struct RenderOptions<'a> {
    /// Worker threads; `None`: all cores.
    pub threads: Option<usize>,
    pub progress: Option<Progress<'a>>,
    /// Set it to stop early; tiles already rendered are kept.
    pub cancel: Option<&'a AtomicBool>,
    /// Tile edge in pixels; `None`: [`TILE`]. The image does not depend on it.
    pub tile: Option<u32>,
    /// Always the scalar recursion ([`Whitted`]), never the SIMD wavefront
    /// ([`super::fast`]): the reference the wavefront is tested against.
    pub reference: bool,
}

/// Which renderer made an image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RenderPath {
    /// The batched SIMD wavefront ([`super::fast::render_scene`]).
    Wavefront,
    /// The scalar recursion, asked for (`reference`).
    Reference,
    /// The scalar recursion, because the wavefront does not model this feature yet.
    Fallback(&'static str),
}

impl RenderPath {
    /// `wavefront`, `reference`, or `reference (<why>)`.
    pub fn describe(self) -> String {
        match self {
            RenderPath::Wavefront => "wavefront".into(),
            RenderPath::Reference => "reference".into(),
            RenderPath::Fallback(why) => format!("reference ({why})"),
        }
    }
}

#[derive(Clone, Debug)]
pub struct RenderOutput {
    pub image: Image,
    pub stats: RayStats,
    pub elapsed: Duration,
    /// False when cancelled before every tile was rendered.
    pub complete: bool,
    /// With adaptive supersampling: rays traced against a full subdivision.
    pub adaptive: Option<AdaptiveStats>,
    /// Which renderer made the image.
    pub path: RenderPath,
}

/// Renders `scene` with its own settings: through the SIMD wavefront where it models the
/// scene (the same image within float rounding, the same ray counts), else — or with
/// `options.reference` — through the scalar recursion.
pub fn render(scene: &Scene, options: &RenderOptions) -> RenderOutput {
    let full = (0, 0, scene.settings.width, scene.settings.height);
    render_region(scene, options, full)
}

/// Renders the pixels `[x0, x1) × [y0, y1)` of the image (clipped to it) into an image of
/// that size, each pixel bit for bit what [`render`] gives it: with a filter, the samples
/// of the pixels within the filter's reach around the region are traced too, and only
/// their splats that land inside it are kept.
pub fn render_region(
    scene: &Scene,
    options: &RenderOptions,
    (x0, y0, x1, y1): (u32, u32, u32, u32),
) -> RenderOutput {
    let (w, h) = (scene.settings.width, scene.settings.height);
    let region = (x0.min(w), y0.min(h), x1.min(w), y1.min(h));
    let threads = options.threads.unwrap_or(0);
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(|| render_in_pool(scene, options, region)),
        Err(_) => render_in_pool(scene, options, region),
    }
}

/// What one tile produced.
enum TileOut {
    /// Its pixels, row by row.
    Pixels(Vec<Color>),
    /// Filter splats over the tile grown by the filter's reach (clipped to the image).
    Splats(Splats),
    /// Its pixels, row by row, and what adaptive sampling traced.
    Adaptive(Vec<Color>, AdaptiveStats),
    /// Adaptive sampling's squares splatted through a filter, and what it traced.
    AdaptiveSplats(Splats, AdaptiveStats),
}

/// A finished tile: its corner, what it produced, and what tracing it cost.
type TileResult = (u32, u32, TileOut, RayStats);

fn render_in_pool(
    scene: &Scene,
    options: &RenderOptions,
    region: (u32, u32, u32, u32),
) -> RenderOutput {
    let start = Instant::now();
    let path = if options.reference {
        RenderPath::Reference
    } else {
        match super::fast::why_not(scene) {
            Some(why) => RenderPath::Fallback(why),
            None => RenderPath::Wavefront,
        }
    };
    if path == RenderPath::Wavefront
        && let Some(out) =
            super::fast::render_scene(scene, region, options.progress, options.cancel)
    {
        return RenderOutput {
            image: out.image,
            stats: out.rays,
            elapsed: start.elapsed(),
            complete: out.complete,
            adaptive: out.adaptive,
            path,
        };
    }
    let s = &scene.settings;
    let (w, h) = (s.width, s.height);
    let (rx0, ry0, rx1, ry1) = region;
    // The pixels whose samples are traced: the region, grown by the filter's reach when
    // samples are splatted across pixels.
    let reach = if s.filter.is_pixel_box() {
        0
    } else {
        s.filter.reach()
    };
    let (sx0, sy0) = (rx0.saturating_sub(reach), ry0.saturating_sub(reach));
    let (sx1, sy1) = ((rx1 + reach).min(w), (ry1 + reach).min(h));
    let tile = options.tile.unwrap_or(TILE).max(1);
    let tiles: Vec<(u32, u32)> = (0..(sy1 - sy0).div_ceil(tile))
        .flat_map(|ty| {
            (0..(sx1 - sx0).div_ceil(tile)).map(move |tx| (sx0 + tx * tile, sy0 + ty * tile))
        })
        .collect();
    let done = AtomicUsize::new(0);
    let total = w as usize * h as usize;
    let results: Vec<Option<TileResult>> = tiles
        .par_iter()
        .map(|&(x0, y0)| {
            if options.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return None;
            }
            let rect = (x0, y0, (x0 + tile).min(sx1), (y0 + tile).min(sy1));
            let (out, stats) = render_tile(scene, rect);
            let pixels = ((rect.2 - x0) * (rect.3 - y0)) as usize;
            let n = done.fetch_add(pixels, Ordering::Relaxed) + pixels;
            if let Some(p) = options.progress {
                p(n, total);
            }
            Some((x0, y0, out, stats))
        })
        .collect();
    let (rw, rh) = (rx1 - rx0, ry1 - ry0);
    let mut image = Image::new(rw, rh);
    let mut stats = RayStats::default();
    let mut complete = true;
    let mut adaptive = None;
    let mut film = RegionSums::new(region);
    for r in results {
        let Some((x0, y0, out, s)) = r else {
            complete = false;
            continue;
        };
        stats += s;
        let tw = tile.min(sx1 - x0);
        // Plain tiles lie inside the region (no reach): placed relative to its corner.
        match out {
            TileOut::Pixels(pixels) => place(&mut image, x0 - rx0, y0 - ry0, tw, pixels),
            TileOut::Adaptive(pixels, a) => {
                *adaptive.get_or_insert_with(AdaptiveStats::default) += a;
                place(&mut image, x0 - rx0, y0 - ry0, tw, pixels);
            }
            TileOut::Splats(sp) => {
                film.add(&sp);
            }
            TileOut::AdaptiveSplats(sp, a) => {
                *adaptive.get_or_insert_with(AdaptiveStats::default) += a;
                film.add(&sp);
            }
        }
    }
    film.resolve_into(&mut image);
    RenderOutput {
        image,
        stats,
        elapsed: start.elapsed(),
        complete,
        adaptive,
        path,
    }
}

fn place(image: &mut Image, x0: u32, y0: u32, tw: u32, pixels: Vec<Color>) {
    for (k, c) in pixels.into_iter().enumerate() {
        image.set(x0 + k as u32 % tw, y0 + k as u32 / tw, c);
    }
}

/// The tile `[x0, x1) × [y0, y1)`.
fn render_tile(scene: &Scene, (x0, y0, x1, y1): (u32, u32, u32, u32)) -> (TileOut, RayStats) {
    let s = &scene.settings;
    let integrator = Whitted::new(scene);
    let mut stats = RayStats::default();
    let rect = (x0, y0, x1, y1);
    if let Some(a) = &s.adaptive {
        if s.filter.is_pixel_box() {
            let (pixels, counts) =
                adaptive::render_tile(scene, &integrator, rect, a, &mut stats, &mut |_, _, _| {});
            return (TileOut::Adaptive(pixels, counts), stats);
        }
        let mut splats = Splats::new(scene, rect);
        let (_, counts) = adaptive::render_tile(
            scene,
            &integrator,
            rect,
            a,
            &mut stats,
            &mut |at, area, c| splats.splat(s.filter, at, c, area),
        );
        return (TileOut::AdaptiveSplats(splats, counts), stats);
    }
    if !s.filter.is_pixel_box() {
        let splats = splat_tile(scene, &integrator, (x0, y0, x1, y1), &mut stats);
        return (TileOut::Splats(splats), stats);
    }
    let mut pixels = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
    for y in y0..y1 {
        for x in x0..x1 {
            pixels.push(render_pixel(scene, &integrator, x, y, &mut stats));
        }
    }
    (TileOut::Pixels(pixels), stats)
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
    let mut sum = Color::ZERO;
    let media = MediumStack::default();
    for_each_primary_ray(scene, x, y, n, |ray| {
        stats.primary += 1;
        sum += integrator.trace(ray, 0, &media, stats);
    });
    sum / n as f32
}

/// Calls `f` with the primary ray of each of the `n` samples of pixel `(x, y)`, with the
/// scene's sampler, lens and shutter, and the sample's offset in the pixel.
#[inline]
pub fn for_each_primary_ray(
    scene: &Scene,
    x: u32,
    y: u32,
    n: u32,
    mut f: impl FnMut(&crate::math::Ray),
) {
    for_each_primary_sample(scene, x, y, n, |ray, _| f(ray));
}

/// [`for_each_primary_ray`], also giving each sample's film offset.
#[inline]
fn for_each_primary_sample(
    scene: &Scene,
    x: u32,
    y: u32,
    n: u32,
    mut f: impl FnMut(&crate::math::Ray, (f32, f32)),
) {
    let s = &scene.settings;
    let dims = scene.sample_dims();
    sampler::for_each_camera_sample(s.sampler, n, (x, y), s.seed, dims, |cs| {
        let ray = scene.camera.generate(x, y, &cs, dims.time);
        f(&ray, cs.film);
    });
}

/// Traces the tile's samples and splats each into the pixels its filter reaches.
fn splat_tile(
    scene: &Scene,
    integrator: &Whitted,
    (x0, y0, x1, y1): (u32, u32, u32, u32),
    stats: &mut RayStats,
) -> Splats {
    let s = &scene.settings;
    let filter = s.filter;
    let mut splats = Splats::new(scene, (x0, y0, x1, y1));
    let n = s.samples.max(1);
    let media = MediumStack::default();
    for y in y0..y1 {
        for x in x0..x1 {
            for_each_primary_sample(scene, x, y, n, |ray, (sx, sy)| {
                stats.primary += 1;
                let c = integrator.trace(ray, 0, &media, stats);
                splats.splat(filter, (x as f32 + sx, y as f32 + sy), c, 1.0);
            });
        }
    }
    splats
}
