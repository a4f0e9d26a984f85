//! Geometric optics in the lecture's vector form.

use crate::math::Vec3;

/// Mirror direction `r = i − 2 (i·N) N` for incident `i` and unit normal `n`.
#[inline]
pub fn reflect(i: Vec3, n: Vec3) -> Vec3 {
    i - n * (2.0 * i.dot(n))
}

/// Refracted direction by Snell's law, or `None` on total internal reflection.
///
/// `i` is the unit incident direction, `n` the unit normal on the side `i` comes from
/// (`i·n < 0`) and `eta = η_i / η_t`. With `cos θ_i = −n·i`:
/// `t = η i + (η cos θ_i − cos θ_t) n`, `cos θ_t = √(1 + η² (cos² θ_i − 1))`.
#[inline]
pub fn refract(i: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = -n.dot(i);
    let k = 1.0 + eta * eta * (cos_i * cos_i - 1.0);
    if k < 0.0 {
        return None;
    }
    Some((i * eta + n * (eta * cos_i - k.sqrt())).normalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflection_mirrors_about_the_normal() {
        let i = Vec3::new(1.0, -1.0, 0.0).normalize();
        let r = reflect(i, Vec3::Y);
        assert!((r - Vec3::new(1.0, 1.0, 0.0).normalize()).length() < 1e-6);
    }

    #[test]
    fn snell_law_holds() {
        // 45° into glass (1.0 → 1.5): sin θ_t = sin 45° / 1.5.
        let i = Vec3::new(1.0, -1.0, 0.0).normalize();
        let t = refract(i, Vec3::Y, 1.0 / 1.5).unwrap();
        let sin_t = t.x;
        assert!((sin_t - (0.5f32.sqrt() / 1.5)).abs() < 1e-6);
        assert!(t.y < 0.0 && (t.length() - 1.0).abs() < 1e-6);
        // Normal incidence passes straight through.
        assert!((refract(Vec3::NEG_Y, Vec3::Y, 1.0 / 1.5).unwrap() - Vec3::NEG_Y).length() < 1e-6);
    }

    #[test]
    fn total_internal_reflection_beyond_the_critical_angle() {
        // Glass to air: critical angle asin(1/1.5) ≈ 41.8°.
        let below = Vec3::new(40f32.to_radians().sin(), -40f32.to_radians().cos(), 0.0);
        let above = Vec3::new(43f32.to_radians().sin(), -43f32.to_radians().cos(), 0.0);
        assert!(refract(below, Vec3::Y, 1.5).is_some());
        assert!(refract(above, Vec3::Y, 1.5).is_none());
    }
}
