//! The Whitted material: Phong coefficients plus the lecture's `k_s` (`reflection`) and
//! `k_t` (`transmission`).
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `color` | [r, g, b] | [1, 1, 1] | surface colour O (linear RGB) |
//! | `pattern` | table | none | a [`Pattern`] instead of `color` |
//! | `ambient` | number ≥ 0 | 0.1 | ambient coefficient |
//! | `diffuse` | number ≥ 0 | 0.9 | diffuse coefficient |
//! | `specular` | number ≥ 0 | 0.9 | specular (highlight) coefficient |
//! | `shininess` | number ≥ 0 | 200 | Phong exponent |
//! | `reflection` | number in [0, 1] | 0 | `k_s`: weight of the reflected ray |
//! | `transmission` | number in [0, 1] | 0 | `k_t`: weight of the refracted ray |
//! | `ior` | number > 0 | 1.0 | index of refraction |
//! | `fresnel` | `false`, `true` (exact), `"schlick"` | false | reflection/transmission weights from the dielectric Fresnel terms |
//! | `absorption` | `{ color = [r, g, b], distance = d }` | none | Beer–Lambert inside the object: `color` is what is left after `d` |
//! | `emission` | [r, g, b], each ≥ 0 | [0, 0, 0] | light the surface gives off itself, added to its local colour (it lights nothing else: it is no light source) |
//!
//! With `fresnel`, at each hit `k_s = F(θ, n₁, n₂)` and `k_t = transmission·(1 − F)`
//! (`transmission > 0` still marks the object transparent); `reflection` must not be
//! given. With `absorption`, radiance travelling a distance `s` inside the object is
//! multiplied by `exp(−σ s)`, `σ = −ln(color)/d` per channel.

use super::Pattern;
use crate::interaction::SurfaceInteraction;
use crate::math::Color;

#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub pattern: Pattern,
    pub ambient: f32,
    pub diffuse: f32,
    pub specular: f32,
    pub shininess: f32,
    pub reflection: f32,
    pub transmission: f32,
    pub ior: f32,
    pub fresnel: FresnelMode,
    /// Beer–Lambert coefficient σ per unit distance inside the object (zero: clear).
    pub absorption: Color,
    /// Radiance the surface emits towards the eye, added to its local (Phong) colour
    /// whatever the lights (glTF's `emissiveFactor`); zero for most materials.
    pub emission: Color,
}

/// How reflection and transmission weights are chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FresnelMode {
    /// The constants `reflection` and `transmission` (the lecture's k_s, k_t).
    #[default]
    Off,
    /// The exact unpolarised dielectric Fresnel reflectance.
    Exact,
    /// Schlick's approximation.
    Schlick,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            pattern: Pattern::solid(Color::ONE),
            ambient: 0.1,
            diffuse: 0.9,
            specular: 0.9,
            shininess: 200.0,
            reflection: 0.0,
            transmission: 0.0,
            ior: 1.0,
            fresnel: FresnelMode::Off,
            absorption: Color::ZERO,
            emission: Color::ZERO,
        }
    }
}

impl Material {
    /// A plain material of one colour with the default coefficients.
    pub fn colored(color: Color) -> Self {
        Self {
            pattern: Pattern::solid(color),
            ..Self::default()
        }
    }

    /// The surface colour O at a hit: the pattern (or image texture, by the hit's uv)
    /// times the hit's vertex colour (white where a shape has none).
    #[inline]
    pub fn surface_color(&self, hit: &SurfaceInteraction) -> Color {
        self.pattern
            .color_at_uv(hit.pattern_point, hit.normal, hit.uv)
            * hit.color
    }

    /// σ for "`color` is left after `distance`": `−ln(color)/distance` (a zero channel
    /// absorbs everything: infinite σ).
    pub fn absorption_from(color: Color, distance: f32) -> Color {
        Color::new(
            -color.x.ln() / distance,
            -color.y.ln() / distance,
            -color.z.ln() / distance,
        )
    }

    /// Transparent objects enter the index-of-refraction stack.
    pub fn is_transparent(&self) -> bool {
        self.transmission > 0.0
    }
}
