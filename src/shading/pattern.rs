//! Procedural solid patterns, evaluated in object space so they move with their object.
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `type` | `checker` \| `stripes` \| `gradient` \| `rings` | required | the pattern |
//! | `colors` | 2 × [r, g, b] | required | the two colours |
//! | `size` | number > 0 | 1.0 | cell size, stripe width, gradient period, ring width |
//!
//! - `checker`: 3D checkerboard, `⌊x/s⌋ + ⌊y/s⌋ + ⌊z/s⌋` even → first colour.
//! - `stripes`: `⌊x/s⌋` even → first colour.
//! - `gradient`: linear blend along x from the first to the second colour, repeating every `s`.
//! - `rings`: `⌊√(x² + z²)/s⌋` even → first colour (concentric about the y axis).
//! - texture (from mesh files only, see [`Pattern::texture`]): an image looked up by the
//!   hit's uv, multiplied by the first colour (MTL's `Kd`, glTF's `baseColorFactor`).

use super::Texture;
use crate::math::{Color, Vec3};
use glam::{Affine2, Vec2};
use std::sync::Arc;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PatternKind {
    Solid,
    Checker,
    Stripes,
    Gradient,
    Rings,
    /// An image by uv; not a scene-file `type` (meshes bring their own).
    Texture,
}

impl PatternKind {
    pub const NAMES: [&'static str; 4] = ["checker", "stripes", "gradient", "rings"];

    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "checker" => PatternKind::Checker,
            "stripes" => PatternKind::Stripes,
            "gradient" => PatternKind::Gradient,
            "rings" => PatternKind::Rings,
            _ => return None,
        })
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Pattern {
    pub kind: PatternKind,
    pub colors: [Color; 2],
    pub size: f32,
    /// The image of a [`PatternKind::Texture`] pattern; `None` for every other kind.
    pub texture: Option<Arc<Texture>>,
    /// Applied to the hit's uv before the image is looked up (glTF's
    /// `KHR_texture_transform`); `None`: the uv as it is.
    pub uv_transform: Option<Affine2>,
}

impl Pattern {
    pub fn solid(c: Color) -> Self {
        Self {
            kind: PatternKind::Solid,
            colors: [c, c],
            size: 1.0,
            texture: None,
            uv_transform: None,
        }
    }

    /// An image texture tinted by `tint` (the texel times the tint).
    pub fn texture(texture: Arc<Texture>, tint: Color) -> Self {
        Self {
            kind: PatternKind::Texture,
            colors: [tint, tint],
            size: 1.0,
            texture: Some(texture),
            uv_transform: None,
        }
    }

    /// Precondition: `size > 0`.
    pub fn new(kind: PatternKind, colors: [Color; 2], size: f32) -> Self {
        debug_assert!(size > 0.0);
        Self {
            kind,
            colors,
            size,
            texture: None,
            uv_transform: None,
        }
    }

    /// [`Pattern::color_at`], plus the surface's texture coordinates for image textures.
    #[inline]
    pub fn color_at_uv(&self, p: Vec3, n: Vec3, uv: Vec2) -> Color {
        match (&self.texture, self.kind) {
            (Some(t), PatternKind::Texture) => {
                let uv = self.uv_transform.map_or(uv, |a| a.transform_point2(uv));
                t.sample(uv) * self.colors[0]
            }
            _ => self.color_at(p, n),
        }
    }

    /// The colour at object-space point `p` on a surface with outward normal `n`.
    ///
    /// The point is first nudged a hair into the solid: a surface lying exactly on a cell
    /// boundary (a floor at y = 0 under a checker) would otherwise flicker between two
    /// cells with the rounding of each hit point.
    #[inline]
    pub fn color_at(&self, p: Vec3, n: Vec3) -> Color {
        if matches!(self.kind, PatternKind::Solid | PatternKind::Texture) {
            // A texture without uvs shows its tint.
            return self.colors[0];
        }
        let q = (p - n * (self.size * 1e-4)) / self.size;
        let pick = |cell: f32| self.colors[(cell.rem_euclid(2.0) >= 1.0) as usize];
        match self.kind {
            PatternKind::Solid | PatternKind::Texture => self.colors[0],
            PatternKind::Checker => pick(q.x.floor() + q.y.floor() + q.z.floor()),
            PatternKind::Stripes => pick(q.x.floor()),
            PatternKind::Rings => pick((q.x * q.x + q.z * q.z).sqrt().floor()),
            PatternKind::Gradient => {
                let f = q.x - q.x.floor();
                self.colors[0].lerp(self.colors[1], f)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: Color = Vec3::ONE;
    const B: Color = Vec3::ZERO;

    #[test]
    fn checker_on_a_floor_is_stable_at_y_zero() {
        let c = Pattern::new(PatternKind::Checker, [A, B], 1.0);
        // Points a rounding error above or below the floor get the same colour.
        for y in [0.0, 1e-7, -1e-7] {
            assert_eq!(c.color_at(Vec3::new(0.5, y, 0.5), Vec3::Y), B);
            assert_eq!(c.color_at(Vec3::new(1.5, y, 0.5), Vec3::Y), A);
            assert_eq!(c.color_at(Vec3::new(-0.5, y, 0.5), Vec3::Y), A);
        }
    }

    #[test]
    fn stripes_rings_gradient() {
        let s = Pattern::new(PatternKind::Stripes, [A, B], 0.5);
        assert_eq!(s.color_at(Vec3::new(0.25, 0.0, 0.0), Vec3::Z), A);
        assert_eq!(s.color_at(Vec3::new(0.75, 0.0, 0.0), Vec3::Z), B);
        let r = Pattern::new(PatternKind::Rings, [A, B], 1.0);
        assert_eq!(r.color_at(Vec3::new(0.6, 0.0, 0.6), Vec3::Y), A);
        assert_eq!(r.color_at(Vec3::new(1.2, 0.0, 0.9), Vec3::Y), B);
        let g = Pattern::new(PatternKind::Gradient, [A, B], 2.0);
        let mid = g.color_at(Vec3::new(1.0, 0.0, 0.0), Vec3::Y);
        assert!((mid - Vec3::splat(0.5)).length() < 1e-3);
    }

    #[test]
    fn texture_is_tinted_and_needs_uv() {
        let tex = Arc::new(Texture::new(1, 2, vec![Color::ONE, Color::splat(0.5)]));
        let p = Pattern::texture(tex, Color::new(1.0, 0.5, 0.0));
        // Bottom texel (v = 0.25) is 0.5 grey, times the tint.
        let c = p.color_at_uv(Vec3::ZERO, Vec3::Y, Vec2::new(0.5, 0.25));
        assert_eq!(c, Color::new(0.5, 0.25, 0.0));
        assert_eq!(p.color_at(Vec3::ZERO, Vec3::Y), Color::new(1.0, 0.5, 0.0));
        // Procedural patterns ignore uv.
        let s = Pattern::new(PatternKind::Stripes, [A, B], 0.5);
        assert_eq!(
            s.color_at_uv(Vec3::new(0.25, 0.0, 0.0), Vec3::Z, Vec2::ONE),
            A
        );
    }
}
