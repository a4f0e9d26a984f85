//! Stage 1 — pixel + sample offset → primary ray.
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `position` | [x, y, z] | required | the eye |
//! | `look_at` | [x, y, z] | required | a point the eye looks at; differs from `position` |
//! | `up` | [x, y, z] | [0, 1, 0] | roughly up; not parallel to the view direction |
//! | `fov` | degrees in (0, 180) | 60 | vertical field of view |
//!
//! `forward = normalize(look_at − position)`, `right = normalize(forward × up)`,
//! `up' = right × forward`. Pixel (i, j), row 0 at the top, sample offset (sx, sy):
//! `dir = normalize(forward + (2(i+sx)/W − 1)·tan(fov/2)·(W/H)·right + (1 − 2(j+sy)/H)·tan(fov/2)·up')`.

use crate::math::{Ray, Vec3};

/// The camera as written in a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraDesc {
    pub position: Vec3,
    pub look_at: Vec3,
    pub up: Vec3,
    pub fov_degrees: f32,
}

impl Default for CameraDesc {
    fn default() -> Self {
        Self {
            position: Vec3::new(0.0, 0.0, -5.0),
            look_at: Vec3::ZERO,
            up: Vec3::Y,
            fov_degrees: 60.0,
        }
    }
}

/// Why a camera cannot be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraError {
    /// `position == look_at`.
    NoViewDirection,
    /// `up` is zero or parallel to the view direction.
    UpParallel,
    /// `fov` not in (0, 180).
    BadFov,
    /// Width or height zero.
    EmptyImage,
}

impl std::fmt::Display for CameraError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            CameraError::NoViewDirection => "camera position and look_at are the same point",
            CameraError::UpParallel => "camera up is zero or parallel to the view direction",
            CameraError::BadFov => "camera fov must be between 0 and 180 degrees",
            CameraError::EmptyImage => "image width and height must be at least 1",
        })
    }
}

/// A pinhole camera ready to make rays for a `width × height` image.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    origin: Vec3,
    forward: Vec3,
    /// `right · tan(fov/2) · W/H`
    right: Vec3,
    /// `up' · tan(fov/2)`
    up: Vec3,
    inv_width: f32,
    inv_height: f32,
}

impl Camera {
    pub fn new(desc: &CameraDesc, width: u32, height: u32) -> Result<Self, CameraError> {
        if width == 0 || height == 0 {
            return Err(CameraError::EmptyImage);
        }
        if !(desc.fov_degrees > 0.0 && desc.fov_degrees < 180.0) {
            return Err(CameraError::BadFov);
        }
        let forward = (desc.look_at - desc.position).normalize_or_zero();
        if forward == Vec3::ZERO {
            return Err(CameraError::NoViewDirection);
        }
        let right = forward.cross(desc.up).normalize_or_zero();
        if right == Vec3::ZERO || !right.is_finite() {
            return Err(CameraError::UpParallel);
        }
        let up = right.cross(forward);
        let tan_half = (desc.fov_degrees.to_radians() * 0.5).tan();
        let aspect = width as f32 / height as f32;
        Ok(Self {
            origin: desc.position,
            forward,
            right: right * (tan_half * aspect),
            up: up * tan_half,
            inv_width: 1.0 / width as f32,
            inv_height: 1.0 / height as f32,
        })
    }

    /// The primary ray through pixel `(i, j)` at sample offset `(sx, sy) ∈ [0,1)²`
    /// (0.5, 0.5 is the pixel centre).
    #[inline]
    pub fn ray(&self, i: u32, j: u32, sx: f32, sy: f32) -> Ray {
        let u = 2.0 * (i as f32 + sx) * self.inv_width - 1.0;
        let v = 1.0 - 2.0 * (j as f32 + sy) * self.inv_height;
        Ray::new(
            self.origin,
            (self.forward + self.right * u + self.up * v).normalize(),
        )
    }

    pub fn position(&self) -> Vec3 {
        self.origin
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_pixel_looks_forward_and_corners_span_the_fov() {
        let desc = CameraDesc {
            position: Vec3::ZERO,
            look_at: Vec3::new(0.0, 0.0, 1.0),
            up: Vec3::Y,
            fov_degrees: 90.0,
        };
        let cam = Camera::new(&desc, 2, 2).unwrap();
        // Between the four pixels lies the view axis; pixel (1,1)'s top-left corner is it.
        let r = cam.ray(1, 1, 0.0, 0.0);
        assert!((r.dir - Vec3::Z).length() < 1e-6);
        // forward × up = z × y = -x: "right" is -x in this right-handed frame.
        let corner = cam.ray(0, 0, 0.0, 0.0).dir;
        assert!((corner - Vec3::new(1.0, 1.0, 1.0).normalize()).length() < 1e-6);
        let wide = Camera::new(&desc, 4, 2).unwrap();
        let edge = wide.ray(4, 1, 0.0, 0.0).dir; // right edge, middle row
        assert!((edge - Vec3::new(-2.0, 0.0, 1.0).normalize()).length() < 1e-6);
    }

    #[test]
    fn degenerate_cameras_are_refused() {
        let mut d = CameraDesc::default();
        d.look_at = d.position;
        assert_eq!(Camera::new(&d, 4, 4), Err(CameraError::NoViewDirection));
        let d = CameraDesc {
            up: Vec3::Z,
            ..CameraDesc::default()
        };
        assert_eq!(Camera::new(&d, 4, 4), Err(CameraError::UpParallel));
    }
}
