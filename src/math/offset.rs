//! Robust spawning of secondary rays, scale-independent.
//!
//! A hit point carries a rounding error proportional to its magnitude. Moving the origin
//! by a fixed epsilon fails for scenes much larger or smaller than that epsilon; instead
//! the origin is moved along the geometric normal by a number of units in the last place
//! of each coordinate (Wächter & Binder, "A Fast and Robust Method for Avoiding
//! Self-Intersection", Ray Tracing Gems, 2019). Near zero, where ULPs vanish, it moves by a
//! tiny step relative to the scene's scale instead: the paper's absolute constants
//! assume unit-sized scenes, and would be 2 % of a millimetre-sized sphere.

use super::Vec3;

const ORIGIN: f32 = 1.0 / 32.0;
const FLOAT_SCALE: f32 = 1.0 / 65536.0;
const INT_SCALE: f32 = 256.0;

/// Moves `p` off the surface with geometric normal `n`, to the side `n` points to.
/// `n` need not be normalised but must not be zero. Pass `-n` for the other side.
/// `scale` is the scene's typical coordinate magnitude (1 for unit-sized scenes; see
/// `Scene::spawn_scale`).
#[inline]
pub fn offset_origin(p: Vec3, n: Vec3, scale: f32) -> Vec3 {
    debug_assert!(n != Vec3::ZERO, "offset_origin needs a normal");
    let n = n.normalize();
    let of_i = [
        (INT_SCALE * n.x) as i32,
        (INT_SCALE * n.y) as i32,
        (INT_SCALE * n.z) as i32,
    ];
    let step = |c: f32, o: i32| -> f32 {
        let bits = c.to_bits() as i32;
        let moved = if c < 0.0 { bits - o } else { bits + o };
        f32::from_bits(moved as u32)
    };
    let p_i = Vec3::new(step(p.x, of_i[0]), step(p.y, of_i[1]), step(p.z, of_i[2]));
    let (origin, float_scale) = (ORIGIN * scale, FLOAT_SCALE * scale);
    let pick = |c: f32, ci: f32, nc: f32| {
        if c.abs() < origin {
            c + float_scale * nc
        } else {
            ci
        }
    };
    Vec3::new(
        pick(p.x, p_i.x, n.x),
        pick(p.y, p_i.y, n.y),
        pick(p.z, p_i.z, n.z),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_to_the_normal_side_at_every_scale() {
        for scale in [1e-3f32, 1.0, 1e3, 1e5] {
            let p = Vec3::new(0.3, 1.0, -0.7) * scale;
            let n = Vec3::new(0.2, 1.0, 0.1).normalize();
            let q = offset_origin(p, n, scale);
            assert!((q - p).dot(n) > 0.0, "scale {scale}");
            let r = offset_origin(p, -n, scale);
            assert!((r - p).dot(n) < 0.0, "scale {scale}");
            // The step stays tiny relative to the scene.
            assert!((q - p).length() < 1e-3 * scale, "scale {scale}");
        }
    }
}
