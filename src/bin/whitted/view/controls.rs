//! The viewer's camera controls as pure functions: a camera and an input amount in, a new
//! camera out. No window here, so every motion is unit-tested with numbers.
//!
//! | input | function | what moves |
//! |---|---|---|
//! | left drag | [`orbit`] | the eye, around `look_at` (yaw about `up`, pitch clamped short of the poles) |
//! | right drag | [`pan`] | eye and `look_at` together, in the view plane, so the point at `look_at` follows the cursor |
//! | wheel | [`zoom`] | the eye, along the view direction towards `look_at` (never through it) |
//! | W/A/S/D/Q/E | [`fly`] | eye and `look_at` together: forward/back, left/right, down/up (world up) |

use whitted::camera::CameraDesc;
use whitted::math::Vec3;

/// Degrees of orbit for a drag across the whole width of the window (and as many per
/// pixel vertically): the same hand movement turns the view alike in any window size.
pub const ORBIT_DEGREES_PER_WIDTH: f32 = 180.0;
/// Distance factor per wheel step (one notch brings the eye 10 % closer).
pub const ZOOM_PER_STEP: f32 = 0.9;
/// The highest elevation orbit reaches, in degrees from the horizontal plane of `up`.
pub const MAX_ELEVATION: f32 = 89.0;
/// How much Shift speeds flying up.
pub const SHIFT_FACTOR: f32 = 4.0;

/// The camera's orthonormal frame (`Camera::new`'s arithmetic): forward, right, true up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Basis {
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
}

impl Basis {
    pub fn of(camera: &CameraDesc) -> Basis {
        let forward = (camera.look_at - camera.position).normalize_or(Vec3::Z);
        let right = forward.cross(camera.up).normalize_or(Vec3::X);
        Basis {
            forward,
            right,
            up: right.cross(forward),
        }
    }
}

fn world_up(camera: &CameraDesc) -> Vec3 {
    camera.up.normalize_or(Vec3::Y)
}

/// Turns the eye around `look_at`: `yaw` degrees about the camera's `up` (positive: the
/// eye moves to its right), then `pitch` degrees upwards (positive: the eye rises and looks
/// down more), clamped to ±[`MAX_ELEVATION`] so the view never flips over a pole.
/// The distance to `look_at` is kept.
pub fn orbit(camera: &CameraDesc, yaw: f32, pitch: f32) -> CameraDesc {
    let up = world_up(camera);
    let offset = camera.position - camera.look_at;
    let distance = offset.length();
    if distance == 0.0 || !distance.is_finite() {
        return camera.clone();
    }
    // A right-handed turn of the offset about `up` carries the eye towards its own right
    // (`forward × up`, with `forward = −offset`).
    let offset = glam::Quat::from_axis_angle(up, yaw.to_radians()) * offset;
    let dir = offset / distance;
    let elevation = dir.dot(up).clamp(-1.0, 1.0).asin().to_degrees();
    let target = (elevation + pitch).clamp(-MAX_ELEVATION, MAX_ELEVATION);
    // Rotating about the horizontal axis `dir × up` tilts `dir` towards `up`.
    let axis = dir.cross(up).normalize_or_zero();
    let offset = if axis == Vec3::ZERO {
        offset
    } else {
        glam::Quat::from_axis_angle(axis, (target - elevation).to_radians()) * offset
    };
    CameraDesc {
        position: camera.look_at + offset,
        ..camera.clone()
    }
}

/// Orbit for a drag of `(dx, dy)` pixels in a window `width` pixels wide: the scene turns
/// with the cursor, [`ORBIT_DEGREES_PER_WIDTH`] for a drag across the window.
pub fn orbit_drag(camera: &CameraDesc, dx: f32, dy: f32, width: u32) -> CameraDesc {
    let per_pixel = ORBIT_DEGREES_PER_WIDTH / width.max(1) as f32;
    orbit(camera, -dx * per_pixel, dy * per_pixel)
}

/// World units one pixel spans at `look_at`'s distance, for a viewport `height` pixels high.
pub fn units_per_pixel(camera: &CameraDesc, height: u32) -> f32 {
    let distance = (camera.look_at - camera.position).length();
    2.0 * distance * (camera.fov_degrees.to_radians() * 0.5).tan() / height.max(1) as f32
}

/// Moves eye and `look_at` in the view plane for a drag of `(dx, dy)` pixels (x right,
/// y down, as the cursor moves), so that what was under the cursor at `look_at`'s depth
/// stays under it.
pub fn pan(camera: &CameraDesc, dx: f32, dy: f32, height: u32) -> CameraDesc {
    let b = Basis::of(camera);
    let s = units_per_pixel(camera, height);
    let delta = (-b.right * dx + b.up * dy) * s;
    CameraDesc {
        position: camera.position + delta,
        look_at: camera.look_at + delta,
        ..camera.clone()
    }
}

/// Moves the eye towards `look_at` by `steps` wheel notches (negative: away): the distance
/// is multiplied by [`ZOOM_PER_STEP`]`^steps`, and never falls below a millionth of the
/// scene's scale, so the eye cannot reach `look_at`.
pub fn zoom(camera: &CameraDesc, steps: f32) -> CameraDesc {
    let offset = camera.position - camera.look_at;
    let distance = offset.length();
    if distance == 0.0 || !distance.is_finite() {
        return camera.clone();
    }
    let scale = camera.look_at.abs().max_element().max(1.0);
    let new = (distance * ZOOM_PER_STEP.powf(steps)).clamp(scale * 1e-6, scale * 1e7);
    CameraDesc {
        position: camera.look_at + offset * (new / distance),
        ..camera.clone()
    }
}

/// Which fly keys are held.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FlyKeys {
    pub forward: bool,
    pub back: bool,
    pub left: bool,
    pub right: bool,
    pub up: bool,
    pub down: bool,
}

impl FlyKeys {
    /// The direction held, in the camera's own axes: x right, y up, z forward; each
    /// component −1, 0 or 1 (opposite keys cancel).
    pub fn direction(&self) -> Vec3 {
        let axis = |plus: bool, minus: bool| plus as i32 as f32 - minus as i32 as f32;
        Vec3::new(
            axis(self.right, self.left),
            axis(self.up, self.down),
            axis(self.forward, self.back),
        )
    }

    pub fn any(&self) -> bool {
        self.direction() != Vec3::ZERO
    }
}

/// Moves eye and `look_at` together by `distance` world units along `local` (x right,
/// y world up, z forward; normalised so diagonals are not faster).
pub fn fly(camera: &CameraDesc, local: Vec3, distance: f32) -> CameraDesc {
    let b = Basis::of(camera);
    let world = b.right * local.x + world_up(camera) * local.y + b.forward * local.z;
    let delta = world.normalize_or_zero() * distance;
    CameraDesc {
        position: camera.position + delta,
        look_at: camera.look_at + delta,
        ..camera.clone()
    }
}

/// Flying speed in world units per second: the scene's size (its bounds' diagonal, or the
/// eye's distance to `look_at` when larger) crossed in about four seconds; Shift ×4.
pub fn fly_speed(scene_diagonal: f32, view_distance: f32, shift: bool) -> f32 {
    let size = if scene_diagonal.is_finite() {
        scene_diagonal.max(view_distance)
    } else {
        view_distance
    };
    let base = size.max(1e-3) * 0.25;
    if shift { base * SHIFT_FACTOR } else { base }
}

/// The camera as a `[camera]` table to paste into a scene file. Numbers are printed as
/// the shortest decimal that reads back to the same `f32`, so the block reproduces the
/// view exactly.
pub fn camera_toml(camera: &CameraDesc) -> String {
    let v = |v: Vec3| format!("[{:?}, {:?}, {:?}]", v.x, v.y, v.z);
    format!(
        "[camera]\nposition = {}\nlook_at = {}\nup = {}\nfov = {:?}\n",
        v(camera.position),
        v(camera.look_at),
        v(camera.up),
        camera.fov_degrees
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> CameraDesc {
        CameraDesc {
            position: Vec3::new(0.0, 0.0, -5.0),
            look_at: Vec3::ZERO,
            up: Vec3::Y,
            fov_degrees: 60.0,
        }
    }

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-4
    }

    /// Pixel coordinates (x right, y down) of world point `p` in a `w × h` image, by the
    /// camera formula of `src/camera.rs` inverted.
    fn project(c: &CameraDesc, p: Vec3, w: u32, h: u32) -> (f32, f32) {
        let b = Basis::of(c);
        let q = p - c.position;
        let z = q.dot(b.forward);
        let tan = (c.fov_degrees.to_radians() * 0.5).tan();
        let u = q.dot(b.right) / z / (tan * w as f32 / h as f32);
        let v = q.dot(b.up) / z / tan;
        ((u + 1.0) * 0.5 * w as f32, (1.0 - v) * 0.5 * h as f32)
    }

    #[test]
    fn orbit_by_90_degrees_moves_the_eye_to_its_right_and_keeps_the_distance() {
        // Eye on −z looking at the origin: its right is −x (forward × up = z × y = −x).
        let c = camera();
        assert!(close(Basis::of(&c).right, Vec3::new(-1.0, 0.0, 0.0)));
        let o = orbit(&c, 90.0, 0.0);
        assert!(
            close(o.position, Vec3::new(-5.0, 0.0, 0.0)),
            "{:?}",
            o.position
        );
        assert_eq!(o.look_at, c.look_at);
        assert_eq!(o.up, c.up);
    }

    #[test]
    fn orbit_pitch_raises_the_eye_and_stops_short_of_the_pole() {
        let c = camera();
        let o = orbit(&c, 0.0, 30.0);
        // 30° up on a circle of radius 5 in the y-z plane.
        let expect = Vec3::new(0.0, 5.0 * 0.5, -5.0 * 0.75f32.sqrt());
        assert!(close(o.position, expect), "{:?}", o.position);
        let top = orbit(&c, 0.0, 500.0);
        let elevation = (top.position.normalize().dot(Vec3::Y)).asin().to_degrees();
        assert!((elevation - MAX_ELEVATION).abs() < 1e-2, "{elevation}");
        assert!((top.position.length() - 5.0).abs() < 1e-4);
        // Still a valid camera: up is not parallel to the view direction.
        assert!(whitted::camera::Camera::new(&top, 8, 8).is_ok());
        let bottom = orbit(&c, 0.0, -500.0);
        assert!(bottom.position.y < -4.99);
    }

    #[test]
    fn orbit_drag_right_turns_the_scene_right() {
        // Dragging right moves the eye to its left, so the near side of the scene (a point
        // between the eye and `look_at`) moves right on screen, and `look_at` stays centred.
        let c = camera();
        let p = Vec3::new(0.0, 0.0, -2.0);
        let (x0, _) = project(&c, p, 100, 100);
        let o = orbit_drag(&c, 10.0, 0.0, 100);
        let (x1, _) = project(&o, p, 100, 100);
        let (cx, cy) = project(&o, Vec3::ZERO, 100, 100);
        assert!((cx - 50.0).abs() < 1e-3 && (cy - 50.0).abs() < 1e-3);
        assert!(x1 > x0, "{x0} → {x1}");
    }

    #[test]
    fn pan_keeps_the_look_at_point_under_the_cursor() {
        let c = CameraDesc {
            position: Vec3::new(1.0, 2.0, -6.0),
            look_at: Vec3::new(0.5, 1.0, 0.0),
            up: Vec3::Y,
            fov_degrees: 40.0,
        };
        let (w, h) = (200, 100);
        let (x0, y0) = project(&c, c.look_at, w, h);
        assert!((x0 - 100.0).abs() < 1e-3 && (y0 - 50.0).abs() < 1e-3);
        let p = pan(&c, 12.0, -7.0, h);
        let (x1, y1) = project(&p, c.look_at, w, h);
        assert!((x1 - 112.0).abs() < 1e-2, "{x1}");
        assert!((y1 - 43.0).abs() < 1e-2, "{y1}");
        // The view direction is unchanged.
        assert!(close(Basis::of(&p).forward, Basis::of(&c).forward));
    }

    #[test]
    fn units_per_pixel_by_hand() {
        // 90° fov at distance 5: the view is 10 units high; over 100 pixels, 0.1 each.
        let c = CameraDesc {
            fov_degrees: 90.0,
            ..camera()
        };
        assert!((units_per_pixel(&c, 100) - 0.1).abs() < 1e-6);
    }

    #[test]
    fn zoom_scales_the_distance_and_never_reaches_look_at() {
        let c = camera();
        let z = zoom(&c, 1.0);
        assert!(
            close(z.position, Vec3::new(0.0, 0.0, -4.5)),
            "{:?}",
            z.position
        );
        let back = zoom(&z, -1.0);
        assert!(close(back.position, c.position));
        let deep = zoom(&c, 1e4);
        let d = (deep.position - deep.look_at).length();
        assert!(d > 0.0 && d <= 1e-5, "{d}");
        assert!(whitted::camera::Camera::new(&deep, 8, 8).is_ok());
    }

    #[test]
    fn fly_moves_eye_and_target_together_along_the_held_keys() {
        let c = camera();
        let w = FlyKeys {
            forward: true,
            ..FlyKeys::default()
        };
        let f = fly(&c, w.direction(), 2.0);
        assert!(close(f.position, Vec3::new(0.0, 0.0, -3.0)));
        assert!(close(f.look_at, Vec3::new(0.0, 0.0, 2.0)));
        let d = FlyKeys {
            right: true,
            ..FlyKeys::default()
        };
        // The eye's right is −x.
        let r = fly(&c, d.direction(), 1.0);
        assert!(close(r.position, Vec3::new(-1.0, 0.0, -5.0)));
        let e = FlyKeys {
            up: true,
            ..FlyKeys::default()
        };
        let u = fly(&orbit(&c, 0.0, 45.0), e.direction(), 1.0);
        assert!(
            close(u.look_at, Vec3::new(0.0, 1.0, 0.0)),
            "world up, not view up"
        );
        // Diagonals are normalised; opposite keys cancel.
        let diag = FlyKeys {
            forward: true,
            right: true,
            ..FlyKeys::default()
        };
        let g = fly(&c, diag.direction(), 1.0);
        assert!(((g.position - c.position).length() - 1.0).abs() < 1e-5);
        let none = FlyKeys {
            left: true,
            right: true,
            ..FlyKeys::default()
        };
        assert!(!none.any());
        assert_eq!(fly(&c, none.direction(), 1.0), c);
    }

    #[test]
    fn fly_speed_follows_the_scene_size_and_shift() {
        assert_eq!(fly_speed(8.0, 2.0, false), 2.0);
        assert_eq!(fly_speed(8.0, 2.0, true), 8.0);
        assert_eq!(fly_speed(f32::NAN, 4.0, false), 1.0);
        assert_eq!(fly_speed(1.0, 12.0, false), 3.0);
    }

    #[test]
    fn camera_toml_reads_back_to_the_same_camera() {
        let c = CameraDesc {
            position: Vec3::new(0.1, 2.2, -7.5),
            look_at: Vec3::new(1.0 / 3.0, 0.9, 1e-7),
            up: Vec3::new(0.0, 1.0, 0.0),
            fov_degrees: 35.983,
        };
        let text = camera_toml(&c);
        assert!(text.starts_with("[camera]\n"));
        let scene = format!("{text}\n[[lights]]\ntype = \"point\"\nposition = [0.0, 5.0, 0.0]\n");
        let desc = whitted::io::parse_scene(&scene, std::path::Path::new("camera.toml"))
            .expect("the printed block parses");
        assert_eq!(desc.camera, c);
    }
}
