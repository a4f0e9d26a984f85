//! Inspection — the lecture's point made visible: "most of the time is spent in
//! ray-object intersection tests". [`count_tests`] renders every pixel again through the
//! renderer's own [`render_pixel`] with a fresh [`RayStats`] and keeps its primitive test
//! count (all samples, shadow and secondary rays included, so the counts sum to what the
//! render reports); [`heatmap_image`] turns the counts into a false-colour image with a
//! colour-scale legend drawn below it (`whitted render --heatmap tests.png`).
//!
//! | part | what |
//! |---|---|
//! | colour | viridis, linear from 0 (purple) to the top of the scale (yellow) |
//! | scale | 0 to the maximum count rounded up to 1, 2 or 5 × 10ᵏ |
//! | legend | a strip below the image: the colour bar, tick marks, and tick labels in a 3 × 5 pixel font (`k` = 10³, `M` = 10⁶), scaled 1× below 400 px width, 2× below 800, 3× above |

use super::aov::viridis;
use super::film::decode_srgb;
use super::renderer::render_pixel;
use super::{Image, RayStats, Whitted};
use crate::math::Color;
use crate::scene::Scene;
use rayon::prelude::*;

/// Primitive intersection tests per pixel, row 0 at the top.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TestCounts {
    pub width: u32,
    pub height: u32,
    pub tests: Vec<u64>,
}

impl TestCounts {
    pub fn get(&self, x: u32, y: u32) -> u64 {
        self.tests[y as usize * self.width as usize + x as usize]
    }

    pub fn total(&self) -> u64 {
        self.tests.iter().sum()
    }

    pub fn max(&self) -> u64 {
        self.tests.iter().copied().max().unwrap_or(0)
    }

    pub fn mean(&self) -> f64 {
        self.total() as f64 / self.tests.len().max(1) as f64
    }
}

/// Traces every pixel of `scene` as the renderer does (rows in parallel) and counts its
/// primitive tests.
pub fn count_tests(scene: &Scene) -> TestCounts {
    let (w, h) = (scene.settings.width, scene.settings.height);
    let integrator = Whitted::new(scene);
    let tests = (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            let integrator = &integrator;
            (0..w).map(move |x| {
                let mut stats = RayStats::default();
                render_pixel(scene, integrator, x, y, &mut stats);
                stats.traversal.primitive_tests
            })
        })
        .collect();
    TestCounts {
        width: w,
        height: h,
        tests,
    }
}

/// The top of the colour scale and the step between ticks: the maximum rounded up to
/// 1, 2 or 5 × 10ᵏ, in steps that give at most `max_ticks` intervals.
fn scale(max: u64, max_ticks: u64) -> (u64, u64) {
    let max_ticks = max_ticks.max(1);
    let nice = |v: u64| {
        let mut p = 1u64;
        loop {
            for m in [1, 2, 5] {
                if m * p >= v {
                    return m * p;
                }
            }
            p = p.saturating_mul(10);
        }
    };
    let step = nice(max.max(1).div_ceil(max_ticks));
    (max.max(1).div_ceil(step) * step, step)
}

/// A tick label: `950`, `12k`, `3M` (rounded down to what the digits show).
fn label(v: u64) -> String {
    match v {
        0..10_000 => v.to_string(),
        10_000..10_000_000 if v.is_multiple_of(1000) => format!("{}k", v / 1000),
        10_000..10_000_000 => format!("{}", v),
        _ => format!("{}M", v / 1_000_000),
    }
}

/// 3 × 5 glyphs, one row per byte, bit 2 the left column.
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b111, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b010, 0b010, 0b010],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        'k' => [0b100, 0b101, 0b110, 0b101, 0b101],
        'M' => [0b101, 0b111, 0b111, 0b101, 0b101],
        _ => [0; 5],
    }
}

/// Draws `text` with its top-left corner at `(x, y)`, `s` pixels per font pixel,
/// clipped to the image.
fn draw_text(img: &mut Image, text: &str, x: i64, y: i64, s: i64, color: Color) {
    for (k, c) in text.chars().enumerate() {
        let g = glyph(c);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (0b100 >> col) == 0 {
                    continue;
                }
                let (px, py) = (x + (k as i64 * 4 + col) * s, y + row as i64 * s);
                fill(img, px, py, s, s, color);
            }
        }
    }
}

fn fill(img: &mut Image, x: i64, y: i64, w: i64, h: i64, color: Color) {
    for py in y.max(0)..(y + h).min(img.height as i64) {
        for px in x.max(0)..(x + w).min(img.width as i64) {
            img.set(px as u32, py as u32, color);
        }
    }
}

/// Linear colour whose sRGB encoding is viridis at `s`.
fn false_color(s: f32) -> Color {
    let [r, g, b] = viridis(s);
    Color::new(decode_srgb(r), decode_srgb(g), decode_srgb(b))
}

/// Font scale for an image `width` pixels wide.
fn font_scale(width: u32) -> i64 {
    match width {
        0..400 => 1,
        400..800 => 2,
        _ => 3,
    }
}

/// Height of the legend strip under an image `width` pixels wide: margin, bar, gap, tick,
/// label, margin.
pub fn legend_height(width: u32) -> u32 {
    17 * font_scale(width) as u32
}

/// The false-colour image of `counts`, with the legend strip appended below it. Linear
/// RGB like any render, so the usual writers apply.
pub fn heatmap_image(counts: &TestCounts) -> Image {
    let (w, h) = (counts.width, counts.height);
    let s = font_scale(w);
    let mut img = Image::new(w, h + legend_height(w));
    // Ticks at most every 6 label widths ("9999" and a gap), between 1 and 5 intervals.
    let max_ticks = (w as u64 / (24 * s as u64)).clamp(1, 5);
    let (top, step) = scale(counts.max(), max_ticks);
    for y in 0..h {
        for x in 0..w {
            img.set(x, y, false_color(counts.get(x, y) as f32 / top as f32));
        }
    }
    // The bar spans the width less a margin that keeps the end labels inside.
    let margin = 2 * s;
    let (x0, x1) = (margin, w as i64 - margin);
    let bar_y = h as i64 + 2 * s;
    for x in x0..x1.max(x0 + 1) {
        let v = (x - x0) as f32 / (x1 - x0 - 1).max(1) as f32;
        fill(&mut img, x, bar_y, 1, 6 * s, false_color(v));
    }
    let white = Color::ONE;
    let mut v = 0;
    while v <= top {
        let x = x0 + ((x1 - x0 - 1) as f64 * v as f64 / top as f64).round() as i64;
        fill(&mut img, x, bar_y + 6 * s, s.max(1), 2 * s, white);
        let text = label(v);
        let text_w = (text.len() as i64 * 4 - 1) * s;
        let tx = (x - text_w / 2).clamp(0, (w as i64 - text_w).max(0));
        draw_text(&mut img, &text, tx, bar_y + 9 * s, s, white);
        v += step;
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::AccelKind;
    use crate::geometry::Sphere;
    use crate::math::Vec3;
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

    #[test]
    fn counts_match_the_render_and_brute_force_tests_everything() {
        let scene = spheres(40, true);
        for kind in [
            AccelKind::None,
            AccelKind::Bvh2,
            AccelKind::Bvh,
            AccelKind::Grid,
        ] {
            let scene = scene.clone().with_accel(kind);
            let counts = count_tests(&scene);
            let out = render(&scene, &RenderOptions::default());
            assert_eq!(
                counts.total(),
                out.stats.traversal.primitive_tests,
                "{kind}"
            );
        }
        // No light, nothing but primary rays: brute force tests all 40 per pixel.
        let dark = spheres(40, false).with_accel(AccelKind::None);
        let counts = count_tests(&dark);
        assert!(counts.tests.iter().all(|&n| n == 40));
        assert_eq!(counts.mean(), 40.0);
    }

    #[test]
    fn bvh_heatmap_is_cooler_than_none() {
        let scene = spheres(200, true);
        let none = count_tests(&scene.clone().with_accel(AccelKind::None));
        let bvh = count_tests(&scene.with_accel(AccelKind::Bvh));
        assert!(
            bvh.total() * 10 < none.total(),
            "{} vs {}",
            bvh.total(),
            none.total()
        );
        // Every pixel is a miss or a hit with one shadow ray: at least 200 with none.
        assert!(none.tests.iter().all(|&n| n >= 200));
    }

    #[test]
    fn scale_and_labels() {
        assert_eq!(scale(37, 5), (40, 10));
        assert_eq!(scale(37, 2), (40, 20));
        assert_eq!(scale(1234, 5), (1500, 500));
        assert_eq!(scale(0, 5), (1, 1));
        assert_eq!(scale(7, 1), (10, 10));
        assert_eq!(label(950), "950");
        assert_eq!(label(12_000), "12k");
        assert_eq!(label(3_000_000_000), "3000M");
    }

    #[test]
    fn image_colours_and_legend() {
        let counts = TestCounts {
            width: 48,
            height: 2,
            tests: (0..96).map(|i| if i < 48 { 0 } else { 40 }).collect(),
        };
        let img = heatmap_image(&counts);
        assert_eq!((img.width, img.height), (48, 2 + 17));
        // Row 0: zero tests, the bottom of viridis; row 1: the maximum, its top (40 is a
        // nice number, so it is the scale's top).
        assert_eq!(img.to_srgb8()[..3], viridis(0.0));
        let row1 = 48 * 3;
        assert_eq!(img.to_srgb8()[row1..row1 + 3], viridis(1.0));
        // The bar runs from viridis(0) at x = 2 to viridis(1) at x = 45, on rows 4..10.
        let px = |x: u32, y: u32| {
            let i = (y * 48 + x) as usize * 3;
            let b = img.to_srgb8();
            [b[i], b[i + 1], b[i + 2]]
        };
        assert_eq!(px(2, 4), viridis(0.0));
        assert_eq!(px(45, 9), viridis(1.0));
        assert_eq!(px(0, 4), [0, 0, 0]);
        // Ticks every 20 for a 48-pixel image (at most 2 intervals): labels 0, 20, 40.
        // "0" (3 wide) is centred on its tick at x = 2, so it spans x = 1..=3; its top
        // row is lit across (0b111), its middle row is 0b101, a hole at x = 2.
        assert_eq!(
            (px(0, 13), px(1, 13), px(3, 13)),
            ([0; 3], [255; 3], [255; 3])
        );
        assert_eq!((px(1, 15), px(2, 15)), ([255; 3], [0; 3]));
        // "40" ends at the right edge: the 0's right column at x = 47.
        assert_eq!(px(47, 13), [255; 3]);
    }

    #[test]
    fn text_is_drawn_from_the_font() {
        let mut img = Image::new(8, 5);
        draw_text(&mut img, "1", 0, 0, 1, Color::ONE);
        let lit = img.pixels.iter().filter(|c| c.x > 0.5).count();
        // "1": 1 + 2 + 1 + 1 + 3 pixels.
        assert_eq!(lit, 8);
        assert_eq!(img.get(1, 0), Color::ONE);
        assert_eq!(img.get(0, 0), Color::ZERO);
    }
}
