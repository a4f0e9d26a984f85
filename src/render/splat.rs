//! Filter splats: a sample's radiance added, weighted by the reconstruction filter, to
//! every pixel within the filter's radius, summed in 32.32 fixed point. Integer addition
//! is exact, so the sums (and the image) do not depend on the order in which tiles,
//! strips or samples arrive. Both renderers splat through [`Splats`].

use crate::math::Color;
use crate::sampling::filter::Filter;
use crate::scene::Scene;

/// 32.32 fixed point: exact, order-free sums of splats.
const FIXED: f64 = 4_294_967_296.0;

#[inline]
fn fixed(v: f32) -> i64 {
    // `as` saturates (and sends NaN to 0), so one wild sample cannot wrap the sum; it
    // truncates, a bias below 2⁻³² a splat.
    (v as f64 * FIXED) as i64
}

fn resolve(acc: &[i64; 4]) -> Color {
    if acc[3] <= 0 {
        return Color::ZERO;
    }
    let wsum = acc[3] as f64;
    Color::new(
        (acc[0] as f64 / wsum) as f32,
        (acc[1] as f64 / wsum) as f32,
        (acc[2] as f64 / wsum) as f32,
    )
}

/// The sums the splats of many tiles leave in a region of the image (made when the first
/// arrives), resolved to the region's pixels at the end.
pub(crate) struct RegionSums {
    region: (u32, u32, u32, u32),
    sums: Vec<[i64; 4]>,
}

impl RegionSums {
    pub(crate) fn new(region: (u32, u32, u32, u32)) -> RegionSums {
        RegionSums {
            region,
            sums: Vec::new(),
        }
    }

    pub(crate) fn add(&mut self, splats: &Splats) {
        let (x0, y0, x1, y1) = self.region;
        if self.sums.is_empty() {
            self.sums = vec![[0; 4]; (x1 - x0) as usize * (y1 - y0) as usize];
        }
        splats.add_to(&mut self.sums, self.region);
    }

    /// Each pixel of `image` (the region's size) that splats reached, as their weighted
    /// mean; nothing when none arrived.
    pub(crate) fn resolve_into(&self, image: &mut crate::sampling::Image) {
        for (p, acc) in image.pixels.iter_mut().zip(&self.sums) {
            *p = resolve(acc);
        }
    }
}

/// Weighted radiance and weight sums over a rectangle of the image: a tile grown by the
/// filter's reach, clipped to the image.
pub(crate) struct Splats {
    x0: u32,
    y0: u32,
    w: u32,
    h: u32,
    acc: Vec<[i64; 4]>,
    /// Per-axis filter weights of the splat being added.
    wx: Vec<f32>,
    wy: Vec<f32>,
}

impl Splats {
    /// Empty sums over the tile `[x0, x1) × [y0, y1)` grown by the scene's filter reach.
    pub(crate) fn new(scene: &Scene, (x0, y0, x1, y1): (u32, u32, u32, u32)) -> Splats {
        let s = &scene.settings;
        let reach = s.filter.reach();
        let (ax0, ay0) = (x0.saturating_sub(reach), y0.saturating_sub(reach));
        let (ax1, ay1) = ((x1 + reach).min(s.width), (y1 + reach).min(s.height));
        let (w, h) = (ax1 - ax0, ay1 - ay0);
        let span = 2 * reach as usize + 1;
        Splats {
            x0: ax0,
            y0: ay0,
            w,
            h,
            acc: vec![[0i64; 4]; (w * h) as usize],
            wx: vec![0.0; span],
            wy: vec![0.0; span],
        }
    }

    /// Adds colour `c` seen at image position `(px, py)` (pixels), weighted by `scale`
    /// times the filter, to every pixel whose centre lies within the filter's radius:
    /// `|p − (q + ½)| < r`.
    #[inline]
    pub(crate) fn splat(&mut self, filter: Filter, (px, py): (f32, f32), c: Color, scale: f32) {
        let r = filter.radius;
        let (ax0, ay0, aw) = (self.x0, self.y0, self.w);
        let (ax1, ay1) = (self.x0 + self.w, self.y0 + self.h);
        let lo = |p: f32, a0: u32| ((p - 0.5 - r).floor().max(0.0) as u32).max(a0);
        let hi = |p: f32, a1: u32| (((p - 0.5 + r).floor() + 1.0).max(0.0) as u32).min(a1);
        let (qx0, qy0) = (lo(px, ax0), lo(py, ay0));
        let (qx1, qy1) = (hi(px, ax1), hi(py, ay1));
        let (wx, wy) = (&mut self.wx, &mut self.wy);
        for (k, qx) in (qx0..qx1).enumerate() {
            wx[k] = filter.weight_1d(px - (qx as f32 + 0.5));
        }
        for (k, qy) in (qy0..qy1).enumerate() {
            wy[k] = filter.weight_1d(py - (qy as f32 + 0.5));
        }
        for (ky, qy) in (qy0..qy1).enumerate() {
            if wy[ky] == 0.0 {
                continue;
            }
            let row = ((qy - ay0) * aw) as usize;
            for (kx, qx) in (qx0..qx1).enumerate() {
                let wgt = wx[kx] * wy[ky] * scale;
                if wgt == 0.0 {
                    continue;
                }
                let a = &mut self.acc[row + (qx - ax0) as usize];
                let v = c * wgt;
                a[0] += fixed(v.x);
                a[1] += fixed(v.y);
                a[2] += fixed(v.z);
                a[3] += fixed(wgt);
            }
        }
    }

    /// Adds the sums that fall inside `region` (`[x0, x1) × [y0, y1)` of the image) to
    /// `film`, the region's sums row by row.
    pub(crate) fn add_to(&self, film: &mut [[i64; 4]], (rx0, ry0, rx1, ry1): (u32, u32, u32, u32)) {
        let width = rx1 - rx0;
        let (ix0, ix1) = (self.x0.max(rx0), (self.x0 + self.w).min(rx1));
        let (iy0, iy1) = (self.y0.max(ry0), (self.y0 + self.h).min(ry1));
        for y in iy0..iy1 {
            for x in ix0..ix1 {
                let src = &self.acc[((y - self.y0) * self.w + x - self.x0) as usize];
                let dst = &mut film[((y - ry0) * width + x - rx0) as usize];
                for c in 0..4 {
                    dst[c] += src[c];
                }
            }
        }
    }
}
