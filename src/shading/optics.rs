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

/// Amplitude reflection coefficients squared, `(R_s, R_p)`, of a dielectric interface
/// from index `n1` to `n2` at incidence cosine `cos_i` (in [0, 1]); `None` on total
/// internal reflection. Fresnel's equations with `cos θ_t` from Snell's law:
/// `r_s = (n₁cos θ_i − n₂cos θ_t)/(n₁cos θ_i + n₂cos θ_t)`,
/// `r_p = (n₂cos θ_i − n₁cos θ_t)/(n₂cos θ_i + n₁cos θ_t)`.
#[inline]
pub fn fresnel_sp(cos_i: f32, n1: f32, n2: f32) -> Option<(f32, f32)> {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin_t2 = (n1 / n2).powi(2) * (1.0 - cos_i * cos_i);
    if sin_t2 >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin_t2).sqrt();
    let rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
    let rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
    Some((rs * rs, rp * rp))
}

/// Unpolarised reflectance `F = (R_s + R_p)/2` (1 on total internal reflection).
#[inline]
pub fn fresnel_dielectric(cos_i: f32, n1: f32, n2: f32) -> f32 {
    fresnel_sp(cos_i, n1, n2).map_or(1.0, |(s, p)| 0.5 * (s + p))
}

/// Schlick's approximation `R₀ + (1 − R₀)(1 − cos θ)⁵`, `R₀ = ((n₁ − n₂)/(n₁ + n₂))²`,
/// with θ the angle on the denser side (1 on total internal reflection).
#[inline]
pub fn fresnel_schlick(cos_i: f32, n1: f32, n2: f32) -> f32 {
    let r0 = ((n1 - n2) / (n1 + n2)).powi(2);
    let cos_i = cos_i.clamp(0.0, 1.0);
    let cos = if n1 <= n2 {
        cos_i
    } else {
        let sin_t2 = (n1 / n2).powi(2) * (1.0 - cos_i * cos_i);
        if sin_t2 >= 1.0 {
            return 1.0;
        }
        (1.0 - sin_t2).sqrt()
    };
    r0 + (1.0 - r0) * (1.0 - cos).powi(5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_at_normal_incidence_and_brewster() {
        for (n1, n2) in [(1.0f32, 1.5f32), (1.5, 1.0), (1.0, 2.4), (1.33, 1.5)] {
            let r0 = ((n1 - n2) / (n1 + n2)).powi(2);
            assert!((fresnel_dielectric(1.0, n1, n2) - r0).abs() < 1e-6);
            assert!((fresnel_schlick(1.0, n1, n2) - r0).abs() < 1e-6);
            let (s, p) = fresnel_sp(1.0, n1, n2).unwrap();
            assert!((s - r0).abs() < 1e-6 && (p - r0).abs() < 1e-6);
            // Brewster's angle: tan θ_B = n₂/n₁, no p-polarised reflection.
            let theta_b = (n2 / n1).atan();
            let (s, p) = fresnel_sp(theta_b.cos(), n1, n2).unwrap();
            assert!(p < 1e-10, "R_p at Brewster {p} for {n1} → {n2}");
            assert!(s > r0, "R_s still grows");
        }
        // Grazing incidence reflects everything; beyond the critical angle TIR.
        assert!((fresnel_dielectric(0.0, 1.0, 1.5) - 1.0).abs() < 1e-6);
        let beyond = 43f32.to_radians().cos();
        assert_eq!(fresnel_dielectric(beyond, 1.5, 1.0), 1.0);
        assert_eq!(fresnel_schlick(beyond, 1.5, 1.0), 1.0);
        assert!(fresnel_sp(beyond, 1.5, 1.0).is_none());
        // Schlick stays close to the exact value for glass (within 0.036 everywhere; the
        // largest gap, 0.0357, is near 80°).
        for k in 0..=90 {
            let c = (k as f32).to_radians().cos();
            assert!((fresnel_schlick(c, 1.0, 1.5) - fresnel_dielectric(c, 1.0, 1.5)).abs() < 0.036);
        }
    }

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
