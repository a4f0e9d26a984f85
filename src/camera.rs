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
//!
//! [`CameraOptics`] adds what a pinhole lacks (the `[camera]` keys below); with its
//! defaults the camera is the pinhole above, bit for bit.
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `aperture` | number ≥ 0 | 0 | lens radius (0: pinhole) |
//! | `focus_distance` | number > 0 | \|look_at − position\| | distance of the plane of focus along `forward` |
//! | `focus_on` | [x, y, z] | none | focus on this point instead (its depth along `forward`) |
//! | `shutter` | [open, close] | [0, 1] | the time interval rays are spread over (when anything moves) |
//! | `motion` | `{ translate = [x, y, z], rotate = [x, y, z] }` | none | over the shutter the camera (position and look_at) moves by `translate` and turns by `rotate` (degrees about x, then y, then z, as in `transform`) about its position, at a constant angular velocity; either key may be left out |
//!
//! Thin lens: the pinhole direction `d` (with `d·forward = 1`) meets the plane of focus at
//! `F = position + focus_distance·d`; the ray starts at a point of the lens disk,
//! `o = position + aperture·(lx·right + ly·up')` with `(lx, ly)` the sample's lens point
//! mapped to the unit disk (Shirley–Chiu concentric map), and goes towards `F`. A point at
//! depth `z` is therefore spread over a disk of radius
//! `aperture·|z − focus_distance| / (z·focus_distance) · (H/2) / tan(fov/2)` pixels.
//!
//! Motion: at shutter fraction `f` the camera is at `position + f·translate` and its frame
//! (`forward`, `right`, `up'`, the lens with it) is turned by `slerp(1, q, f)`, `q` the
//! rotation `rotate` names: a point's image moves along the arc the turn implies (a roll
//! about the view axis draws circles about the image centre).

use crate::math::{Ray, Vec3};
use crate::sampling::concentric_disk;
use crate::sampling::sampler::CameraSample;
use glam::Quat;

/// The thin lens, shutter and motion of a camera (the pinhole's defaults: none).
#[derive(Clone, Debug, PartialEq)]
pub struct CameraOptics {
    /// Lens radius; 0 for a pinhole.
    pub aperture: f32,
    /// `None`: `|look_at − position|`.
    pub focus_distance: Option<f32>,
    /// `[open, close]`, `open ≤ close`.
    pub shutter: [f32; 2],
    /// Translation of the whole camera between shutter open and close.
    pub motion: Option<Vec3>,
    /// Rotation of the camera about its position between shutter open and close.
    pub rotation: Option<Quat>,
}

impl Default for CameraOptics {
    fn default() -> Self {
        CameraOptics {
            aperture: 0.0,
            focus_distance: None,
            shutter: [0.0, 1.0],
            motion: None,
            rotation: None,
        }
    }
}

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

impl CameraDesc {
    /// This camera `degrees` around the vertical (its `up`) through `look_at`: the orbit of
    /// `bench frames` and of the viewer's drag.
    pub fn orbit(&self, degrees: f32) -> CameraDesc {
        let q = Quat::from_axis_angle(self.up.normalize_or(Vec3::Y), degrees.to_radians());
        CameraDesc {
            position: self.look_at + q * (self.position - self.look_at),
            ..self.clone()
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
    /// Negative or non-finite aperture, or a focus distance not > 0.
    BadLens,
    /// Shutter close before open, or not finite.
    BadShutter,
}

impl std::fmt::Display for CameraError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            CameraError::NoViewDirection => "camera position and look_at are the same point",
            CameraError::UpParallel => "camera up is zero or parallel to the view direction",
            CameraError::BadFov => "camera fov must be between 0 and 180 degrees",
            CameraError::EmptyImage => "image width and height must be at least 1",
            CameraError::BadLens => {
                "camera aperture must be >= 0 and focus_distance > 0 (both finite)"
            }
            CameraError::BadShutter => "camera shutter must be [open, close] with open <= close",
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
    lens_radius: f32,
    focus_distance: f32,
    right_unit: Vec3,
    up_unit: Vec3,
    shutter: [f32; 2],
    motion: Vec3,
    /// Total turn over the shutter (identity: none).
    rotation: Quat,
    /// `rotation` is not the identity.
    turning: bool,
}

impl Camera {
    /// A thin-lens, possibly moving camera (see the module table).
    pub fn with_optics(
        desc: &CameraDesc,
        optics: &CameraOptics,
        width: u32,
        height: u32,
    ) -> Result<Self, CameraError> {
        let mut c = Camera::new(desc, width, height)?;
        let focus = optics
            .focus_distance
            .unwrap_or((desc.look_at - desc.position).length());
        let lens_ok = optics.aperture >= 0.0 && optics.aperture.is_finite();
        let focus_ok = focus > 0.0 && focus.is_finite();
        if !(lens_ok && focus_ok) {
            return Err(CameraError::BadLens);
        }
        let [open, close] = optics.shutter;
        if !(open.is_finite() && close.is_finite() && open <= close) {
            return Err(CameraError::BadShutter);
        }
        let motion = optics.motion.unwrap_or(Vec3::ZERO);
        let rotation = match optics.rotation.unwrap_or(Quat::IDENTITY) {
            q if q.is_normalized() => q,
            q => q.normalize(),
        };
        if !motion.is_finite() || !rotation.is_finite() {
            return Err(CameraError::BadShutter);
        }
        c.lens_radius = optics.aperture;
        c.focus_distance = focus;
        c.shutter = optics.shutter;
        c.motion = motion;
        c.rotation = rotation;
        c.turning = rotation != Quat::IDENTITY;
        Ok(c)
    }

    /// The optics this camera was built with (focus as resolved).
    pub fn optics(&self) -> CameraOptics {
        CameraOptics {
            aperture: self.lens_radius,
            focus_distance: self.has_lens().then_some(self.focus_distance),
            shutter: self.shutter,
            motion: (self.motion != Vec3::ZERO).then_some(self.motion),
            rotation: self.is_turning().then_some(self.rotation),
        }
    }

    /// Whether rays start on a lens disk (depth of field).
    pub fn has_lens(&self) -> bool {
        self.lens_radius > 0.0
    }

    /// Whether the camera itself moves (or turns) during the shutter.
    pub fn is_moving(&self) -> bool {
        self.motion != Vec3::ZERO || self.is_turning()
    }

    /// Whether the camera turns during the shutter.
    pub fn is_turning(&self) -> bool {
        self.turning
    }

    /// `[open, close]`.
    pub fn shutter(&self) -> [f32; 2] {
        self.shutter
    }

    /// The time at fraction `f` of the shutter.
    #[inline]
    pub fn time_at(&self, f: f32) -> f32 {
        self.shutter[0] + (self.shutter[1] - self.shutter[0]) * f
    }

    pub fn focus_distance(&self) -> f32 {
        self.focus_distance
    }

    /// The ray of camera sample `s` through pixel `(i, j)`. With `timed`, the ray carries
    /// the sample's time in the shutter (and a moving camera is where it is then);
    /// otherwise time 0. A pinhole's ray is [`Camera::ray`]'s, bit for bit.
    #[inline]
    pub fn generate(&self, i: u32, j: u32, s: &CameraSample, timed: bool) -> Ray {
        if timed && self.turning {
            return self.generate_turning(i, j, s);
        }
        let (sx, sy) = s.film;
        let u = 2.0 * (i as f32 + sx) * self.inv_width - 1.0;
        let v = 1.0 - 2.0 * (j as f32 + sy) * self.inv_height;
        let d = self.forward + self.right * u + self.up * v;
        let (origin, time) = if timed {
            (self.origin + self.motion * s.time, self.time_at(s.time))
        } else {
            (self.origin, 0.0)
        };
        self.finish(origin, d, time, s, |lens| lens)
    }

    /// The ray from `origin` along the unnormalised pixel direction `d`: through the lens
    /// point of `s` towards the focal plane when the camera has an aperture (`turn` maps
    /// the lens offset into the frame), else the pinhole ray. Shared by both generators.
    #[inline(always)]
    fn finish(
        &self,
        origin: Vec3,
        d: Vec3,
        time: f32,
        s: &CameraSample,
        turn: impl FnOnce(Vec3) -> Vec3,
    ) -> Ray {
        if self.lens_radius > 0.0 {
            let (lx, ly) = concentric_disk(s.lens);
            let focus = origin + d * self.focus_distance;
            let lens = turn(self.right_unit * lx + self.up_unit * ly);
            let o = origin + lens * self.lens_radius;
            Ray {
                origin: o,
                dir: (focus - o).normalize(),
                time,
            }
        } else {
            Ray {
                origin,
                dir: d.normalize(),
                time,
            }
        }
    }

    /// [`Camera::generate`] for a camera that turns during the shutter: the frame (and
    /// the lens with it) turned by the fraction of the rotation the sample's time reached.
    /// Kept apart so that still and translating cameras run the code they ran before.
    #[inline(never)]
    fn generate_turning(&self, i: u32, j: u32, s: &CameraSample) -> Ray {
        let (sx, sy) = s.film;
        let u = 2.0 * (i as f32 + sx) * self.inv_width - 1.0;
        let v = 1.0 - 2.0 * (j as f32 + sy) * self.inv_height;
        let q = Quat::IDENTITY.slerp(self.rotation, s.time);
        let d = q * (self.forward + self.right * u + self.up * v);
        let origin = self.origin + self.motion * s.time;
        let time = self.time_at(s.time);
        self.finish(origin, d, time, s, |lens| q * lens)
    }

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
            lens_radius: 0.0,
            focus_distance: 1.0,
            right_unit: right,
            up_unit: up,
            shutter: [0.0, 1.0],
            motion: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            turning: false,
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

    /// The pinhole frame `Camera::generate` makes rays with: the origin, the forward,
    /// scaled right and scaled up vectors, and `1/W`, `1/H` (for the SIMD kernels, which
    /// repeat that arithmetic lane by lane).
    pub fn pinhole_frame(&self) -> (Vec3, [Vec3; 3], f32, f32) {
        (
            self.origin,
            [self.forward, self.right, self.up],
            self.inv_width,
            self.inv_height,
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
    fn orbit_keeps_the_distance_and_height() {
        let c = CameraDesc {
            position: Vec3::new(0.0, 2.0, -5.0),
            look_at: Vec3::new(0.0, 1.0, 0.0),
            ..CameraDesc::default()
        };
        let o = c.orbit(90.0);
        assert!(
            (o.position - Vec3::new(-5.0, 2.0, 0.0)).length() < 1e-5,
            "{:?}",
            o.position
        );
        assert_eq!(o.look_at, c.look_at);
    }

    fn sample(film: (f32, f32), lens: (f32, f32), time: f32) -> CameraSample {
        CameraSample { film, lens, time }
    }

    #[test]
    fn pinhole_generate_is_ray_bit_for_bit() {
        let cam = Camera::new(&CameraDesc::default(), 7, 5).unwrap();
        for (i, j, sx, sy) in [(0, 0, 0.5, 0.5), (6, 4, 0.1, 0.9), (3, 2, 0.0, 0.999)] {
            let s = sample((sx, sy), (0.3, 0.8), 0.7);
            assert_eq!(cam.generate(i, j, &s, false), cam.ray(i, j, sx, sy));
        }
    }

    #[test]
    fn thin_lens_rays_of_a_pixel_meet_on_the_plane_of_focus() {
        let desc = CameraDesc::default(); // at z = −5 looking at the origin
        let optics = CameraOptics {
            aperture: 0.5,
            focus_distance: Some(8.0),
            ..CameraOptics::default()
        };
        let cam = Camera::with_optics(&desc, &optics, 9, 9).unwrap();
        let pin = cam.ray(2, 7, 0.25, 0.5);
        // The pinhole ray reaches depth 8 (z = 3) at t = 8 / cos.
        let target = pin.at(8.0 / pin.dir.z);
        let mut spread = 0.0f32;
        for k in 0..16 {
            let lens = ((k % 4) as f32 / 4.0 + 0.1, (k / 4) as f32 / 4.0 + 0.1);
            let r = cam.generate(2, 7, &sample((0.25, 0.5), lens, 0.0), false);
            assert!((r.origin.z + 5.0).abs() < 1e-6, "starts on the lens plane");
            let off = (r.origin - desc.position).length();
            assert!(off <= 0.5 + 1e-6);
            spread = spread.max(off);
            let at = r.at((3.0 - r.origin.z) / r.dir.z);
            assert!((at - target).length() < 1e-4, "{at} vs {target}");
        }
        assert!(spread > 0.3, "lens samples reach out towards the rim");
    }

    #[test]
    fn moving_camera_is_where_the_time_says() {
        let optics = CameraOptics {
            shutter: [1.0, 3.0],
            motion: Some(Vec3::new(2.0, 0.0, 0.0)),
            ..CameraOptics::default()
        };
        let cam = Camera::with_optics(&CameraDesc::default(), &optics, 4, 4).unwrap();
        let r = cam.generate(1, 1, &sample((0.5, 0.5), (0.5, 0.5), 0.25), true);
        assert_eq!(r.time, 1.5);
        assert!((r.origin - Vec3::new(0.5, 0.0, -5.0)).length() < 1e-6);
        let bad = CameraOptics {
            shutter: [2.0, 1.0],
            ..CameraOptics::default()
        };
        assert_eq!(
            Camera::with_optics(&CameraDesc::default(), &bad, 4, 4),
            Err(CameraError::BadShutter)
        );
    }

    #[test]
    fn turning_camera_turns_its_rays_by_the_fraction_of_the_shutter() {
        // A quarter turn about y over the shutter [0, 2] from z = −5 looking at +z.
        let optics = CameraOptics {
            shutter: [0.0, 2.0],
            rotation: Some(Quat::from_rotation_y(std::f32::consts::FRAC_PI_2)),
            aperture: 0.5,
            focus_distance: Some(4.0),
            ..CameraOptics::default()
        };
        let cam = Camera::with_optics(&CameraDesc::default(), &optics, 5, 5).unwrap();
        assert!(cam.is_moving() && cam.is_turning());
        let centre = sample((0.5, 0.5), (0.5, 0.5), 0.5);
        let r = cam.generate(2, 2, &centre, true);
        // Halfway: 45° from +z towards +x, from the unmoved position, at time 1.
        let c = std::f32::consts::FRAC_1_SQRT_2;
        assert!((r.dir - Vec3::new(c, 0.0, c)).length() < 1e-6, "{}", r.dir);
        assert_eq!((r.origin, r.time), (Vec3::new(0.0, 0.0, -5.0), 1.0));
        // Any lens ray of the centre pixel meets the turned plane of focus at the turned
        // focus point; the lens disk turned with the frame (its rays start on it).
        let focus = Vec3::new(0.0, 0.0, -5.0) + Vec3::new(c, 0.0, c) * 4.0;
        let lens = cam.generate(2, 2, &sample((0.5, 0.5), (0.9, 0.2), 0.5), true);
        let off = lens.origin - Vec3::new(0.0, 0.0, -5.0);
        assert!(off.dot(Vec3::new(c, 0.0, c)).abs() < 1e-6 && off.length() > 0.1);
        let t = (focus - lens.origin).length();
        assert!((lens.at(t) - focus).length() < 1e-5);
        // At the close the quarter turn is complete; untimed rays do not turn.
        let end = cam.generate(2, 2, &sample((0.5, 0.5), (0.5, 0.5), 1.0), true);
        assert!((end.dir - Vec3::X).length() < 1e-6, "{}", end.dir);
        let still = cam.generate(2, 2, &centre, false);
        assert!((still.dir - Vec3::Z).length() < 1e-6);
        assert_eq!(cam.optics().rotation, optics.rotation);
    }

    #[test]
    fn concentric_map_stays_in_the_disk_and_keeps_area() {
        let mut inside_half = 0;
        for a in 0..32 {
            for b in 0..32 {
                let (x, y) = concentric_disk(((a as f32 + 0.5) / 32.0, (b as f32 + 0.5) / 32.0));
                let r2 = x * x + y * y;
                assert!(r2 <= 1.0 + 1e-6);
                inside_half += (r2 < 0.5) as u32;
            }
        }
        // Area preserving: half the square lands within radius √½.
        assert!((inside_half as f32 / 1024.0 - 0.5).abs() < 0.03);
    }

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
