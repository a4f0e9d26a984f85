//! Stage 7 (fast path) — the film beyond a pixel's mean of its samples: reconstruction
//! filters (each sample splatted into the pixels around it) and adaptive supersampling
//! (rounds of corner rays, each round one wavefront), over the kernels' wavefronts, with
//! the reference's arithmetic (`render::splat`, `render::adaptive::squares`).

use super::kernels::StripJob;
use super::{STRIP_ROWS, SceneRender, WORKSPACE, render_strip};
use crate::math::Color;
use crate::render::RayStats;
use crate::render::adaptive::{self, Adaptive, AdaptiveStats};
use crate::render::integrator::finite_radiance;
use crate::render::splat::{RegionSums, Splats};
use crate::sampling::Image;
use crate::scene::Scene;
use crate::simd::Cpu;
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// [`render_scene`] with a reconstruction filter other than the pixel box, as the
/// reference's `splat_tile`: the samples of the region grown by the filter's reach are
/// traced strip by strip, each splatted into the pixels within the filter's radius in 32.32
/// fixed point, and the sums that land inside the region resolved (exact integer sums: the
/// image does not depend on the strips' order or the thread count).
pub(super) fn render_filtered<'a>(
    scene: &'a Scene,
    region: (u32, u32, u32, u32),
    lanes: Cpu,
    job: &(dyn Fn(u32, u32, u32, u32) -> StripJob<'a> + Sync),
    progress: Option<crate::render::Progress>,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> SceneRender {
    let s = &scene.settings;
    let (x0, y0, x1, y1) = region;
    let reach = s.filter.reach();
    // The region grown by the reach, then to whole strips and tiles of the image's grid
    // (as `render_scene` does), so each sample is traced with the same neighbours.
    let grid = |v: u32, step: u32| v - v % step;
    let sx0 = grid(x0.saturating_sub(reach), super::kernels::TILE_W);
    let sy0 = grid(y0.saturating_sub(reach), STRIP_ROWS);
    let sx1 = (x1 + reach)
        .next_multiple_of(super::kernels::TILE_W)
        .min(s.width);
    let sy1 = (y1 + reach).next_multiple_of(STRIP_ROWS).min(s.height);
    let (rw, rh) = (x1 - x0, y1 - y0);
    let strips = (sy1 - sy0).div_ceil(STRIP_ROWS);
    let pixels = (rw * rh) as usize;
    let done = AtomicUsize::new(0);
    let results: Vec<Option<(Splats, RayStats)>> = (0..strips)
        .into_par_iter()
        .map(|k| {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return None;
            }
            let job = job(sy0 + k * STRIP_ROWS, sx0, sx1, sy1);
            let mut scratch =
                vec![crate::math::Color::ZERO; (job.width * (job.y1 - job.y0)) as usize];
            let splats = Splats::new(scene, (sx0, job.y0, sx1, job.y1));
            let (rays, splats) = WORKSPACE.with_borrow_mut(|ws| {
                ws.splats = Some(splats);
                let rays = render_strip(lanes, &job, ws, &mut scratch);
                (rays, ws.splats.take())
            });
            // The region's rows this strip covers, for progress.
            let rows = job.y1.min(y1).saturating_sub(job.y0.max(y0));
            let n = done.fetch_add((rows * rw) as usize, Ordering::Relaxed) + (rows * rw) as usize;
            if let Some(p) = progress {
                p(n, pixels);
            }
            splats.map(|sp| (sp, rays))
        })
        .collect();
    let mut film = RegionSums::new(region);
    let mut rays = RayStats::default();
    let mut complete = true;
    for r in results {
        match r {
            Some((sp, r)) => {
                film.add(&sp);
                rays += r;
            }
            None => complete = false,
        }
    }
    let mut image = Image::new(rw, rh);
    film.resolve_into(&mut image);
    SceneRender {
        image,
        rays,
        complete,
        adaptive: None,
    }
}

/// What one adaptive tile gives.
enum TileOut {
    /// Its pixels, row by row (the pixel box).
    Pixels(Vec<Color>),
    /// Its final squares splatted through the filter.
    Splats(Splats),
}

/// [`super::render_scene`] with adaptive supersampling, as the reference's adaptive tiles
/// (`render::adaptive`): the same tiles (pixel corners are shared within a tile, so the
/// ray counts depend on them), the same subdivision and sums, the points of each round
/// traced as one wavefront ([`super::kernels::Primary::Rays`]).
#[allow(clippy::too_many_arguments)]
pub(super) fn render_adaptive<'a>(
    scene: &'a Scene,
    region: (u32, u32, u32, u32),
    a: &Adaptive,
    lanes: Cpu,
    job: &(dyn Fn() -> StripJob<'a> + Sync),
    progress: Option<crate::render::Progress>,
    cancel: Option<&AtomicBool>,
) -> SceneRender {
    let s = &scene.settings;
    let (x0, y0, x1, y1) = region;
    let filtered = !s.filter.is_pixel_box();
    let reach = if filtered { s.filter.reach() } else { 0 };
    let (sx0, sy0) = (x0.saturating_sub(reach), y0.saturating_sub(reach));
    let (sx1, sy1) = ((x1 + reach).min(s.width), (y1 + reach).min(s.height));
    let tile = crate::render::TILE;
    let tiles: Vec<(u32, u32)> = (0..(sy1 - sy0).div_ceil(tile))
        .flat_map(|ty| {
            (0..(sx1 - sx0).div_ceil(tile)).map(move |tx| (sx0 + tx * tile, sy0 + ty * tile))
        })
        .collect();
    let (rw, rh) = (x1 - x0, y1 - y0);
    let total = (s.width * s.height) as usize;
    let done = AtomicUsize::new(0);
    let results: Vec<_> = tiles
        .par_iter()
        .map(|&(tx, ty)| {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return None;
            }
            let rect = (tx, ty, (tx + tile).min(sx1), (ty + tile).min(sy1));
            let job = job();
            let out = WORKSPACE
                .with_borrow_mut(|ws| adaptive_tile(scene, &job, lanes, ws, rect, a, filtered));
            let pixels = ((rect.2 - rect.0) * (rect.3 - rect.1)) as usize;
            let n = done.fetch_add(pixels, Ordering::Relaxed) + pixels;
            if let Some(p) = progress {
                p(n, total);
            }
            Some((tx, ty, out))
        })
        .collect();
    let mut image = Image::new(rw, rh);
    let mut film = RegionSums::new(region);
    let mut rays = RayStats::default();
    let mut counts = AdaptiveStats::default();
    let mut complete = true;
    for r in results {
        let Some((tx, ty, (out, r, c))) = r else {
            complete = false;
            continue;
        };
        rays += r;
        counts += c;
        match out {
            TileOut::Pixels(pixels) => {
                let tw = tile.min(sx1 - tx);
                for (k, p) in pixels.into_iter().enumerate() {
                    image.set(tx - x0 + k as u32 % tw, ty - y0 + k as u32 / tw, p);
                }
            }
            TileOut::Splats(sp) => {
                film.add(&sp);
            }
        }
    }
    film.resolve_into(&mut image);
    SceneRender {
        image,
        rays,
        complete,
        adaptive: Some(counts),
    }
}

/// One adaptive tile in rounds: the subdivision is run with the points known so far, the
/// points it asks for and does not know are traced as one wavefront, until every square
/// is decided; then once more to collect the pixels (or the splats of the final squares).
fn adaptive_tile(
    scene: &Scene,
    job: &StripJob,
    lanes: Cpu,
    ws: &mut super::kernels::Workspace,
    rect: (u32, u32, u32, u32),
    a: &Adaptive,
    filtered: bool,
) -> (TileOut, RayStats, AdaptiveStats) {
    let g = 1u32 << a.max_depth.min(adaptive::MAX_DEPTH);
    // By (pixel in the tile, or `u32::MAX` for a shared pixel corner; gx; gy): `None` is
    // asked for in this round, not yet traced.
    let mut known: HashMap<(u32, u32, u32), Option<Color>> = HashMap::new();
    let mut missing = Vec::new();
    let mut stats = RayStats::default();
    let mut out = Vec::new();
    loop {
        missing.clear();
        let mut ask = |gx: u32, gy: u32, pixel: Option<u32>| {
            let key = (pixel.unwrap_or(u32::MAX), gx, gy);
            *known.entry(key).or_insert_with(|| {
                missing.push(key);
                None
            })
        };
        if adaptive::squares(rect, a, &mut ask, &mut |_, _, _| {}).is_some() {
            break;
        }
        ws.rays.clear();
        ws.rays.extend(
            missing
                .iter()
                .map(|&(_, gx, gy)| adaptive::ray_at(scene, gx, gy, g)),
        );
        out.clear();
        out.resize(missing.len(), Color::ZERO);
        stats += render_strip(lanes, job, ws, &mut out);
        for (key, c) in missing.iter().zip(&out) {
            // `Whitted::trace`'s camera-ray radiance.
            known.insert(*key, Some(finite_radiance(*c)));
        }
    }
    let mut lookup = |gx: u32, gy: u32, pixel: Option<u32>| {
        known
            .get(&(pixel.unwrap_or(u32::MAX), gx, gy))
            .copied()
            .flatten()
    };
    let counts = AdaptiveStats {
        traced: stats.primary,
        uniform: adaptive::uniform_rays(rect, a),
    };
    let out = if filtered {
        let filter = scene.settings.filter;
        let mut splats = Splats::new(scene, rect);
        let mut leaf = |at, area, c| splats.splat(filter, at, c, area);
        adaptive::squares(rect, a, &mut lookup, &mut leaf);
        TileOut::Splats(splats)
    } else {
        let pixels = adaptive::squares(rect, a, &mut lookup, &mut |_, _, _| {});
        TileOut::Pixels(pixels.unwrap_or_default())
    };
    (out, stats, counts)
}
