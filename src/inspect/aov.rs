//! Inspection — images of what the renderer did (AOVs, "arbitrary output variables"),
//! one value per pixel, written beside the render as `NAME.png` (false colour, with a
//! legend strip) and `NAME.exr` (the raw values).
//!
//! | name | EXR channels (R, G, B), raw | PNG |
//! |---|---|---|
//! | `depth` | `t` of the primary hit, the distance from the eye; `+inf` for a miss | viridis on a log scale from the nearest hit (yellow) to the 95th percentile of the hits (purple; farther ones clamped to it), so an infinite ground plane does not flatten the scene's objects into one colour; miss black |
//! | `normal` | world geometric normal (x, y, z), pointing out of the solid; 0 for a miss | `(n + 1) / 2` per channel, no sRGB curve; miss black |
//! | `albedo` | surface colour `O` at the primary hit (linear); 0 for a miss | `O`, sRGB-encoded; miss black |
//! | `object-id` | object index (scene-file order) in all three; −1 for a miss | one hue per id; miss black; legend swatches |
//! | `material-id` | material index in all three; −1 for a miss | as `object-id` |
//! | `tree-depth` | deepest ray depth traced over the pixel's samples (0: primary only) | viridis from 0 (purple) to the maximum (yellow) |
//! | `tests` | R primitive tests, G bounding-volume node tests, B = R + G, over the pixel's samples (shadow rays included) | viridis of B from 0 to the maximum |
//! | `shadow-rays` | shadow rays cast over the pixel's samples, in all three | viridis from 0 to the maximum |
//!
//! The first five come from the pixel-centre primary ray alone (averaging ids or normals
//! would mean nothing). The last three trace every sample of the pixel through the
//! renderer's integrator, with a [`Recorder`] for the tree depth, so they count exactly
//! the work the render did. PNG legends are a 14-pixel strip below the image: a colour
//! bar from the minimum (left) to the maximum (right), labelled at both ends, or for ids
//! a swatch and number per id present; `normal` and `albedo` have none.

use super::explain::centre_ray;
use crate::accel::TraversalStats;
use crate::interaction::SurfaceInteraction;
use crate::io::image_out::{ImageFormat, WriteError, write_atomically};
use crate::io::write_image;
use crate::math::{Color, Ray, Vec3};
use crate::render::{MediumStack, RayKind, RayStats, Recorder, Whitted};
use crate::sampling::Image;
use crate::sampling::film::{decode_srgb, encode_srgb};
use crate::scene::Scene;
use rayon::prelude::*;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// One AOV, the `--aov` value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AovKind {
    Depth,
    Normal,
    Albedo,
    ObjectId,
    MaterialId,
    TreeDepth,
    Tests,
    ShadowRays,
}

impl AovKind {
    pub const ALL: [AovKind; 8] = [
        AovKind::Depth,
        AovKind::Normal,
        AovKind::Albedo,
        AovKind::ObjectId,
        AovKind::MaterialId,
        AovKind::TreeDepth,
        AovKind::Tests,
        AovKind::ShadowRays,
    ];

    pub fn name(self) -> &'static str {
        match self {
            AovKind::Depth => "depth",
            AovKind::Normal => "normal",
            AovKind::Albedo => "albedo",
            AovKind::ObjectId => "object-id",
            AovKind::MaterialId => "material-id",
            AovKind::TreeDepth => "tree-depth",
            AovKind::Tests => "tests",
            AovKind::ShadowRays => "shadow-rays",
        }
    }

    /// Needs every sample traced (not just the centre ray's first hit).
    fn counts_work(self) -> bool {
        matches!(
            self,
            AovKind::TreeDepth | AovKind::Tests | AovKind::ShadowRays
        )
    }
}

impl fmt::Display for AovKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for AovKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        AovKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = AovKind::ALL.iter().map(|k| k.name()).collect();
                format!("unknown AOV `{s}` (expected one of: {})", names.join(", "))
            })
    }
}

/// One AOV image: the raw values as the EXR stores them.
#[derive(Clone, Debug, PartialEq)]
pub struct Aov {
    pub kind: AovKind,
    pub raw: Image,
}

/// What one pixel yields; misses keep the defaults the table above names.
#[derive(Clone, Copy, Debug)]
struct PixelData {
    t: f32,
    normal: Vec3,
    albedo: Color,
    object: f32,
    material: f32,
    tree_depth: u32,
    traversal: TraversalStats,
    shadow: u64,
}

impl Default for PixelData {
    fn default() -> Self {
        Self {
            t: f32::INFINITY,
            normal: Vec3::ZERO,
            albedo: Color::ZERO,
            object: -1.0,
            material: -1.0,
            tree_depth: 0,
            traversal: TraversalStats::default(),
            shadow: 0,
        }
    }
}

/// Keeps the deepest ray depth the integrator began and, when asked, the primary ray's
/// hit with the surface colour the integrator evaluated there.
#[derive(Default)]
struct AovRecorder {
    deepest: u32,
    current: u32,
    capture: bool,
    first: Option<(SurfaceInteraction, Color)>,
}

impl Recorder for AovRecorder {
    #[inline]
    fn begin_ray(&mut self, _kind: RayKind, depth: u32, _ray: &Ray, _weight: f32) {
        self.deepest = self.deepest.max(depth);
        self.current = depth;
    }

    #[inline]
    fn hit(&mut self, hit: &SurfaceInteraction, _entering: bool, _m: &MediumStack, color: Color) {
        // The root's hit comes before any child begins.
        if self.capture && self.current == 0 && self.first.is_none() {
            self.first = Some((*hit, color));
        }
    }
}

fn pixel(
    scene: &Scene,
    integrator: &Whitted,
    x: u32,
    y: u32,
    first_hit: bool,
    work: bool,
) -> PixelData {
    let mut d = PixelData::default();
    let n = scene.settings.samples.max(1);
    let media = MediumStack::default();
    let mut first = None;
    if work {
        // The sample loop of `renderer::render_pixel`, with a recorder; the tests check
        // that its counts add up to the render's. At one sample that sample is the
        // centre ray, so it also gives the first hit.
        let mut stats = RayStats::default();
        let mut rec = AovRecorder {
            capture: first_hit && n == 1,
            ..AovRecorder::default()
        };
        crate::render::renderer::for_each_primary_ray(scene, x, y, n, |ray| {
            stats.primary += 1;
            integrator.trace_with(ray, 0, &media, &mut stats, &mut rec);
        });
        d.tree_depth = rec.deepest;
        d.traversal = stats.traversal;
        d.shadow = stats.shadow;
        first = rec.first;
    }
    if first_hit && !(work && n == 1) {
        // Traced rather than intersected, so the colour is the one the integrator uses.
        let mut rec = AovRecorder {
            capture: true,
            ..AovRecorder::default()
        };
        let mut scratch = RayStats::default();
        let ray = centre_ray(scene, x, y);
        integrator.trace_with(&ray, 0, &media, &mut scratch, &mut rec);
        first = rec.first;
    }
    if let Some((hit, color)) = first {
        let prim = &scene.primitives[hit.primitive as usize];
        d.t = hit.t;
        d.normal = hit.normal;
        d.albedo = color;
        d.object = prim.object as f32;
        d.material = prim.material as f32;
    }
    d
}

/// Computes the AOVs `kinds` names (in that order; repeats are kept), over the rayon
/// pool the caller runs in.
pub fn render_aovs(scene: &Scene, kinds: &[AovKind]) -> Vec<Aov> {
    if kinds.is_empty() {
        return Vec::new();
    }
    let (w, h) = (scene.settings.width, scene.settings.height);
    let first_hit = kinds.iter().any(|k| !k.counts_work());
    let work = kinds.iter().any(|k| k.counts_work());
    let integrator = Whitted::new(scene);
    let rows: Vec<Vec<PixelData>> = (0..h)
        .into_par_iter()
        .map(|y| {
            (0..w)
                .map(|x| pixel(scene, &integrator, x, y, first_hit, work))
                .collect()
        })
        .collect();
    kinds
        .iter()
        .map(|&kind| {
            let mut raw = Image::new(w, h);
            for (y, row) in rows.iter().enumerate() {
                for (x, d) in row.iter().enumerate() {
                    raw.set(x as u32, y as u32, value(kind, d));
                }
            }
            Aov { kind, raw }
        })
        .collect()
}

fn value(kind: AovKind, d: &PixelData) -> Color {
    match kind {
        AovKind::Depth => Color::splat(d.t),
        AovKind::Normal => d.normal,
        AovKind::Albedo => d.albedo,
        AovKind::ObjectId => Color::splat(d.object),
        AovKind::MaterialId => Color::splat(d.material),
        AovKind::TreeDepth => Color::splat(d.tree_depth as f32),
        AovKind::Tests => {
            let (p, n) = (d.traversal.primitive_tests, d.traversal.nodes);
            Color::new(p as f32, n as f32, (p + n) as f32)
        }
        AovKind::ShadowRays => Color::splat(d.shadow as f32),
    }
}

// ---------------------------------------------------------------------------------------
// False colour

/// Height of the legend strip below scalar and id AOVs.
pub const LEGEND_ROWS: u32 = 14;

/// Viridis (matplotlib's perceptually uniform map) at 9 stops, sRGB 8-bit.
const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 44, 122],
    [59, 81, 139],
    [44, 113, 142],
    [33, 144, 141],
    [39, 173, 129],
    [92, 200, 99],
    [170, 220, 50],
    [253, 231, 37],
];

/// Viridis at `s ∈ [0, 1]` (clamped), linearly between stops.
pub fn viridis(s: f32) -> [u8; 3] {
    let s = if s.is_nan() { 0.0 } else { s.clamp(0.0, 1.0) };
    let f = s * (VIRIDIS.len() - 1) as f32;
    let k = (f as usize).min(VIRIDIS.len() - 2);
    let t = f - k as f32;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    std::array::from_fn(|c| (a[c] as f32 + (b[c] as f32 - a[c] as f32) * t + 0.5) as u8)
}

/// A distinct colour per id: hues a golden angle apart.
pub fn id_color(id: u32) -> [u8; 3] {
    let hue = (id as f32 * 0.618_034).fract() * 6.0;
    let (s, v) = (0.65f32, 0.95f32);
    let c = v * s;
    let x = c * (1.0 - (hue % 2.0 - 1.0).abs());
    let (r, g, b) = match hue as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r, g, b].map(|u| ((u + m) * 255.0 + 0.5) as u8)
}

/// The range a gradient legend spans.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub min: f32,
    pub max: f32,
    /// Mapped on a log scale (depth): equal ratios of distance get equal steps of colour.
    pub log: bool,
}

/// The share of depth hits below the far end of the depth AOV's colour scale.
pub const DEPTH_PERCENTILE: f32 = 0.95;

impl Range {
    fn of(values: impl Iterator<Item = f32>, from_zero: bool) -> Range {
        let mut r = Range {
            min: if from_zero { 0.0 } else { f32::INFINITY },
            max: if from_zero { 0.0 } else { f32::NEG_INFINITY },
            log: false,
        };
        for v in values.filter(|v| v.is_finite()) {
            r.min = r.min.min(v);
            r.max = r.max.max(v);
        }
        if r.min > r.max {
            r = Range {
                min: 0.0,
                max: 0.0,
                log: false,
            };
        }
        r
    }

    /// The depth scale: from the nearest hit to the [`DEPTH_PERCENTILE`] of the hits, on
    /// a log scale when every depth is positive (the few pixels of an infinite plane near
    /// the horizon would otherwise squeeze everything else into one colour).
    fn depth(values: impl Iterator<Item = f32>) -> Range {
        let mut v: Vec<f32> = values.filter(|v| v.is_finite()).collect();
        if v.is_empty() {
            return Range::of(std::iter::empty(), false);
        }
        v.sort_unstable_by(f32::total_cmp);
        let k = ((v.len() - 1) as f32 * DEPTH_PERCENTILE).round() as usize;
        let (min, max) = (v[0], v[k.min(v.len() - 1)]);
        Range {
            min,
            max,
            log: min > 0.0,
        }
    }

    /// `v` mapped to [0, 1]; an empty range maps everything to 0.
    /// Values outside the range are clamped to its ends.
    fn unit(&self, v: f32) -> f32 {
        if self.max.partial_cmp(&self.min) != Some(std::cmp::Ordering::Greater) {
            return 0.0;
        }
        let u = if self.log {
            (v.max(self.min) / self.min).ln() / (self.max / self.min).ln()
        } else {
            (v - self.min) / (self.max - self.min)
        };
        u.clamp(0.0, 1.0)
    }
}

/// The false-colour picture of an AOV, sRGB 8-bit RGB rows.
#[derive(Clone, Debug, PartialEq)]
pub struct FalseColor {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
    /// One line saying how to read the picture.
    pub legend: String,
}

impl Aov {
    /// The values the PNG maps; `None` for misses.
    fn scalar(&self, c: Color) -> Option<f32> {
        match self.kind {
            AovKind::Depth => c.x.is_finite().then_some(c.x),
            AovKind::Tests => Some(c.z),
            AovKind::ObjectId | AovKind::MaterialId => (c.x >= 0.0).then_some(c.x),
            _ => Some(c.x),
        }
    }

    /// The range of the gradient legend (`None` for AOVs without one).
    pub fn range(&self) -> Option<Range> {
        let values = self.raw.pixels.iter().filter_map(|&c| self.scalar(c));
        match self.kind {
            AovKind::Depth => Some(Range::depth(values)),
            AovKind::TreeDepth | AovKind::Tests | AovKind::ShadowRays => {
                Some(Range::of(values, true))
            }
            _ => None,
        }
    }

    /// The PNG picture, legend strip included.
    pub fn false_color(&self) -> FalseColor {
        let (w, h) = (self.raw.width, self.raw.height);
        let range = self.range();
        let mut ids: Vec<u32> = Vec::new();
        let mut rgb = Vec::with_capacity((w * (h + LEGEND_ROWS)) as usize * 3);
        for &c in &self.raw.pixels {
            let px = match (self.kind, self.scalar(c), range) {
                (AovKind::Normal, _, _) => (c.to_array()).map(|v| {
                    let u = ((v + 1.0) * 0.5).clamp(0.0, 1.0);
                    (u * 255.0 + 0.5) as u8
                }),
                (AovKind::Albedo, _, _) => c.to_array().map(encode_srgb),
                (AovKind::ObjectId | AovKind::MaterialId, Some(id), _) => {
                    let id = id as u32;
                    if let Err(k) = ids.binary_search(&id) {
                        ids.insert(k, id);
                    }
                    id_color(id)
                }
                // Depth: nearest is brightest.
                (AovKind::Depth, Some(v), Some(r)) => viridis(1.0 - r.unit(v)),
                (_, Some(v), Some(r)) => viridis(r.unit(v)),
                _ => [0, 0, 0],
            };
            rgb.extend_from_slice(&px);
        }
        let mut legend_rows = 0;
        let legend = match (self.kind, range) {
            (AovKind::Depth, Some(r)) => {
                legend_rows = LEGEND_ROWS;
                let strip = gradient_strip(w, r, |s| viridis(1.0 - s));
                rgb.extend(strip);
                format!(
                    "depth: distance from the eye, viridis from {} (nearest, yellow) to {} ({}, purple){}; black: no hit",
                    label(r.min),
                    label(r.max),
                    if r.log {
                        "95th percentile of the hits, farther ones clamped"
                    } else {
                        "farthest"
                    },
                    if r.log { ", log scale" } else { "" }
                )
            }
            (kind, Some(r)) => {
                legend_rows = LEGEND_ROWS;
                rgb.extend(gradient_strip(w, r, viridis));
                let what = match kind {
                    AovKind::TreeDepth => "deepest ray depth",
                    AovKind::Tests => "intersection tests (primitive + node)",
                    _ => "shadow rays",
                };
                format!(
                    "{kind}: {what} per pixel, viridis from {} (purple) to {} (yellow)",
                    label(r.min),
                    label(r.max)
                )
            }
            (AovKind::ObjectId | AovKind::MaterialId, _) => {
                legend_rows = LEGEND_ROWS;
                rgb.extend(id_strip(w, &ids));
                let list: Vec<String> = ids
                    .iter()
                    .map(|&id| {
                        let [r, g, b] = id_color(id);
                        format!("{id} #{r:02x}{g:02x}{b:02x}")
                    })
                    .collect();
                format!(
                    "{}: one colour per id ({}); black: no hit",
                    self.kind,
                    list.join(", ")
                )
            }
            (AovKind::Normal, _) => {
                "normal: RGB = (n + 1) / 2 of the outward world normal; black: no hit".into()
            }
            _ => "albedo: surface colour O, sRGB; black: no hit".into(),
        };
        FalseColor {
            width: w,
            height: h + legend_rows,
            rgb,
            legend,
        }
    }
}

impl Aov {
    /// The false-colour picture (legend strip included) as a linear image, so that every
    /// image writer applies: the `--heatmap` output is the `tests` AOV drawn this way.
    pub fn false_color_image(&self) -> Image {
        let fc = self.false_color();
        let mut img = Image::new(fc.width, fc.height);
        for (p, rgb) in img.pixels.iter_mut().zip(fc.rgb.chunks_exact(3)) {
            *p = Color::new(
                decode_srgb(rgb[0]),
                decode_srgb(rgb[1]),
                decode_srgb(rgb[2]),
            );
        }
        img
    }
}

/// A number short enough for the legend's font.
fn label(v: f32) -> String {
    if v == v.trunc() && v.abs() < 1e7 {
        format!("{v:.0}")
    } else if (0.01..1e5).contains(&v.abs()) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.2e}")
    }
}

/// The legend's glyph of `c` (the 3×5 font, [`crate::sampling::font`]); blank for a
/// character the font lacks.
fn glyph(c: char) -> [u8; 5] {
    crate::sampling::font::glyph(c).unwrap_or([0; 5])
}

/// A black strip `LEGEND_ROWS` tall and `width` wide to draw the legend into.
struct Strip {
    width: u32,
    rgb: Vec<u8>,
}

impl Strip {
    fn new(width: u32) -> Self {
        Self {
            width,
            rgb: vec![0; (width * LEGEND_ROWS) as usize * 3],
        }
    }

    fn put(&mut self, x: i64, y: u32, c: [u8; 3]) {
        if x >= 0 && (x as u32) < self.width && y < LEGEND_ROWS {
            let k = (y * self.width + x as u32) as usize * 3;
            self.rgb[k..k + 3].copy_from_slice(&c);
        }
    }

    /// Text with its top-left corner at `(x, 8)`; returns the x after it.
    fn text(&mut self, x: i64, s: &str) -> i64 {
        let mut x = x;
        for ch in s.chars() {
            for (row, bits) in glyph(ch).iter().enumerate() {
                for col in 0..3 {
                    if bits & (4 >> col) != 0 {
                        self.put(x + col, 8 + row as u32, [255, 255, 255]);
                    }
                }
            }
            x += 4;
        }
        x
    }
}

fn text_width(s: &str) -> i64 {
    s.chars().count() as i64 * 4 - 1
}

/// Rows 2–6 a colour bar from the minimum (left) to the maximum (right); rows 8–12 the
/// two values.
fn gradient_strip(width: u32, r: Range, colour: impl Fn(f32) -> [u8; 3]) -> Vec<u8> {
    let mut strip = Strip::new(width);
    for x in 0..width {
        let s = if width > 1 {
            x as f32 / (width - 1) as f32
        } else {
            0.0
        };
        for y in 2..7 {
            strip.put(x as i64, y, colour(s));
        }
    }
    let (lo, hi) = (label(r.min), label(r.max));
    strip.text(0, &lo);
    strip.text(width as i64 - text_width(&hi), &hi);
    strip.rgb
}

/// A swatch and the number of each id present, left to right, as many as fit.
fn id_strip(width: u32, ids: &[u32]) -> Vec<u8> {
    let mut strip = Strip::new(width);
    let mut x = 0i64;
    for &id in ids {
        let c = id_color(id);
        for dx in 0..5 {
            for y in 8..13 {
                strip.put(x + dx, y, c);
            }
        }
        x = strip.text(x + 6, &id.to_string()) + 3;
        if x >= width as i64 {
            break;
        }
    }
    strip.rgb
}

/// Where `write_aov` puts `kind`'s files: `NAME.png` and `NAME.exr` in `dir`.
pub fn aov_paths(dir: &Path, kind: AovKind) -> (PathBuf, PathBuf) {
    (
        dir.join(format!("{}.png", kind.name())),
        dir.join(format!("{}.exr", kind.name())),
    )
}

/// Writes `aov` as `NAME.png` (false colour) and `NAME.exr` (raw) in `dir`, each
/// atomically; returns the two paths and the legend line.
pub fn write_aov(aov: &Aov, dir: &Path) -> Result<(PathBuf, PathBuf, String), WriteError> {
    let (png_path, exr_path) = aov_paths(dir, aov.kind);
    let fc = aov.false_color();
    let enc_err = |message: String| WriteError::Encode {
        format: ImageFormat::Png,
        message,
    };
    let img = image::RgbImage::from_raw(fc.width, fc.height, fc.rgb)
        .ok_or_else(|| enc_err("buffer size mismatch".into()))?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|e| enc_err(e.to_string()))?;
    write_atomically(&png_path, &bytes.into_inner())?;
    write_image(&exr_path, &aov.raw)?;
    Ok((png_path, exr_path, fc.legend))
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::accel::AccelKind;
    use crate::geometry::Sphere;
    use crate::render::{RenderOptions, render};
    use crate::scene::SceneDesc;
    use crate::shading::{Light, Material};

    /// `n` small matte spheres in a row in front of the camera, one light: shadow rays
    /// but no secondary rays.
    fn spheres(n: usize, light: bool) -> Scene {
        let mut d = SceneDesc::default();
        d.render.width = 24;
        d.render.height = 16;
        let m = d.add_material(Material::colored(Color::splat(0.5)));
        for i in 0..n {
            let x = (i as f32 / n as f32 - 0.5) * 4.0;
            d.add_object(Sphere::new(Vec3::new(x, 0.0, 0.0), 0.15), m);
        }
        if light {
            d.lights
                .push(Light::point(Vec3::new(0.0, 5.0, -5.0), Color::ONE));
        }
        Scene::build(d).expect("test scene builds")
    }

    /// The `tests` AOV's primitive-test channel, pixel by pixel.
    fn primitive_tests(scene: &Scene) -> Vec<u64> {
        let aov = render_aovs(scene, &[AovKind::Tests]).remove(0);
        aov.raw.pixels.iter().map(|c| c.x as u64).collect()
    }

    #[test]
    fn test_counts_match_the_render_and_brute_force_tests_everything() {
        let scene = spheres(40, true);
        for kind in [
            AccelKind::None,
            AccelKind::Bvh2,
            AccelKind::Bvh,
            AccelKind::Grid,
        ] {
            let scene = scene.clone().with_accel(kind);
            let counts = primitive_tests(&scene);
            // The scalar recursion: the one whose tests the heatmap counts.
            let reference = RenderOptions {
                reference: true,
                ..Default::default()
            };
            let out = render(&scene, &reference);
            let total: u64 = counts.iter().sum();
            assert_eq!(total, out.stats.traversal.primitive_tests, "{kind}");
        }
        // No light, nothing but primary rays: brute force tests all 40 per pixel.
        let dark = spheres(40, false).with_accel(AccelKind::None);
        assert!(primitive_tests(&dark).iter().all(|&n| n == 40));
    }

    #[test]
    fn bvh_heatmap_is_cooler_than_none() {
        let scene = spheres(200, true);
        let none = primitive_tests(&scene.clone().with_accel(AccelKind::None));
        let bvh = primitive_tests(&scene.with_accel(AccelKind::Bvh));
        let (n, b): (u64, u64) = (none.iter().sum(), bvh.iter().sum());
        assert!(b * 10 < n, "{b} vs {n}");
        // Every pixel is a miss or a hit with one shadow ray: at least 200 with none.
        assert!(none.iter().all(|&n| n >= 200));
    }

    #[test]
    fn the_heatmap_image_is_the_false_colour_picture() {
        let scene = spheres(8, true);
        let aov = render_aovs(&scene, &[AovKind::Tests]).remove(0);
        let fc = aov.false_color();
        let img = aov.false_color_image();
        assert_eq!((img.width, img.height), (24, 16 + LEGEND_ROWS));
        // sRGB bytes survive the round trip through linear colour.
        assert_eq!(img.to_srgb8(), fc.rgb);
    }

    #[test]
    fn names_round_trip() {
        for k in AovKind::ALL {
            assert_eq!(k.name().parse::<AovKind>(), Ok(k));
        }
        assert!(
            "heat"
                .parse::<AovKind>()
                .unwrap_err()
                .contains("shadow-rays")
        );
    }

    #[test]
    fn viridis_ends_and_middle() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(viridis(0.5), [33, 144, 141]);
        // Halfway between stops 0 and 1: (68+71)/2 = 69.5 → 70, (1+44)/2 = 22.5 → 23.
        assert_eq!(viridis(0.0625), [70, 23, 103]);
        assert_eq!(viridis(f32::NAN), viridis(0.0));
    }

    #[test]
    fn depth_scale_is_logarithmic_up_to_the_95th_percentile() {
        // 1, 2, …, 100 and misses: the 95th percentile of the hundred is the value at
        // index round(99 · 0.95) = 94, that is 95.
        let values = (1..=100).map(|v| v as f32).chain([f32::INFINITY]);
        let r = Range::depth(values);
        assert_eq!(
            r,
            Range {
                min: 1.0,
                max: 95.0,
                log: true
            }
        );
        assert_eq!(r.unit(1.0), 0.0);
        assert_eq!(r.unit(95.0), 1.0);
        // Farther than the percentile: clamped to the far end.
        assert_eq!(r.unit(3561.0), 1.0);
        // Log scale: the geometric mean is halfway.
        assert!((r.unit(95f32.sqrt()) - 0.5).abs() < 1e-6);
        // A linear scale to the farthest hit would have put 10 at 9/3560 of the way.
        assert!((r.unit(10.0) - 10f32.ln() / 95f32.ln()).abs() < 1e-6);
        // Depths at zero (the eye on a surface) keep a linear scale.
        let r = Range::depth([0.0, 2.0].into_iter());
        assert!(!r.log && r.unit(1.0) == 0.5);
    }

    #[test]
    fn id_colours_differ_and_labels_are_short() {
        // Hue 0 for id 0: (0.95, 0.95·0.35, 0.95·0.35) → (242, 85, 85).
        assert_eq!(id_color(0), [242, 85, 85]);
        assert_ne!(id_color(1), id_color(2));
        assert_eq!(label(3.0), "3");
        assert_eq!(label(4.25), "4.25");
        assert_eq!(label(0.001234), "1.23e-3");
    }
}
