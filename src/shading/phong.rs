//! The Phong illumination model, one light at a time:
//! `I_L · (k_d O max(0, N·L) + k_spec max(0, R·V)^n)` with `R = 2 (N·L) N − L`.
//! The ambient term `k_a O I_a` is added once by the integrator.

use super::Material;
use crate::math::{Color, Vec3};

/// One light's contribution, split for inspection.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhongTerms {
    pub diffuse: Color,
    pub specular: Color,
}

impl PhongTerms {
    pub fn total(&self) -> Color {
        self.diffuse + self.specular
    }
}

/// Diffuse and specular terms for unit normal `n` (facing the viewer), unit `l` towards
/// the light, unit `v` towards the eye, surface colour `o` and light intensity `i_l`.
/// Zero when the light is behind the surface (`N·L ≤ 0`).
#[inline]
pub fn phong_light(m: &Material, o: Color, n: Vec3, l: Vec3, v: Vec3, i_l: Color) -> PhongTerms {
    let n_dot_l = n.dot(l);
    if n_dot_l <= 0.0 {
        return PhongTerms::default();
    }
    let r = n * (2.0 * n_dot_l) - l;
    let r_dot_v = r.dot(v).max(0.0);
    let spec = if m.specular > 0.0 && r_dot_v > 0.0 {
        m.specular * r_dot_v.powf(m.shininess)
    } else {
        0.0
    };
    PhongTerms {
        diffuse: i_l * o * (m.diffuse * n_dot_l),
        specular: i_l * spec,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_terms() {
        let m = Material {
            diffuse: 0.8,
            specular: 0.5,
            shininess: 10.0,
            ..Material::default()
        };
        let o = Color::new(1.0, 0.5, 0.25);
        let n = Vec3::Y;
        let l = Vec3::new(0.0, 1.0, 1.0).normalize(); // N·L = cos 45°
        let v = Vec3::new(0.0, 1.0, -1.0).normalize(); // exactly along R
        let t = phong_light(&m, o, n, l, v, Color::splat(2.0));
        let nl = 0.5f32.sqrt();
        assert!((t.diffuse - Color::new(1.0, 0.5, 0.25) * (2.0 * 0.8 * nl)).length() < 1e-5);
        assert!((t.specular - Color::splat(2.0 * 0.5)).length() < 1e-5);
        // Viewer off the mirror direction by 45°: R·V = cos 45°.
        let v2 = Vec3::Y;
        let t2 = phong_light(&m, o, n, l, v2, Color::ONE);
        assert!((t2.specular.x - 0.5 * nl.powf(10.0)).abs() < 1e-6);
    }

    #[test]
    fn light_behind_contributes_nothing() {
        let t = phong_light(
            &Material::default(),
            Color::ONE,
            Vec3::Y,
            Vec3::NEG_Y,
            Vec3::Y,
            Color::ONE,
        );
        assert_eq!(t.total(), Color::ZERO);
    }
}
