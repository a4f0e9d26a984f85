//! Warps from the unit square onto other domains, preserving strata: where the lens and
//! area-light samples land.

/// The unit square onto the unit disk, preserving strata (Shirley & Chiu 1997).
#[inline]
pub fn concentric_disk((a, b): (f32, f32)) -> (f32, f32) {
    let (x, y) = (2.0 * a - 1.0, 2.0 * b - 1.0);
    if x == 0.0 && y == 0.0 {
        return (0.0, 0.0);
    }
    let (r, phi) = if x.abs() > y.abs() {
        (x, std::f32::consts::FRAC_PI_4 * (y / x))
    } else {
        (
            y,
            std::f32::consts::FRAC_PI_2 - std::f32::consts::FRAC_PI_4 * (x / y),
        )
    };
    (r * phi.cos(), r * phi.sin())
}
