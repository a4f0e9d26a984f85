//! Animation over a sequence of frames: keyframed camera values (`position`, `look_at`,
//! `up`, `fov`) and object placements (translate, rotate, scale), interpolated linearly
//! or smoothly (Catmull–Rom), and a turntable that orbits the camera about a point over
//! the sequence.
//!
//! A frame's scene is the still scene with the frame's camera and, for each animated
//! object, the frame's placement applied after the object's own `transform`. Motion
//! blur within a frame (`motion` on the camera or an object) acts on top of that, over
//! the camera's shutter, as in a still: a frame is a still of the scene at that frame.
//!
//! [`Sequence`] builds what does not move once: when only the camera is animated the
//! accelerator is built once for the whole sequence and each frame only swaps the
//! camera; when objects move, each frame is built again from the loaded scene (meshes
//! and textures are shared, not reloaded). Either way a frame's image depends only on
//! the scene and the frame number, not on which frames were rendered before it.

use super::{BuildError, Scene, SceneDesc};
use crate::camera::{Camera, CameraDesc, CameraError};
use crate::math::{Transform, Vec3};
use glam::{Affine3A, Quat};
use std::ops::{Add, Mul, Sub};

/// How values between keys are found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Interpolation {
    /// Straight lines between keys.
    #[default]
    Linear,
    /// Catmull–Rom: a C¹ curve through the keys, tangents from the neighbouring keys
    /// (one-sided at the ends).
    Smooth,
}

impl Interpolation {
    pub const NAMES: [&'static str; 2] = ["linear", "smooth"];

    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "linear" => Some(Interpolation::Linear),
            "smooth" | "catmull-rom" => Some(Interpolation::Smooth),
            _ => None,
        }
    }
}

/// Values that can be interpolated.
pub trait Blend: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<f32, Output = Self> {}
impl<T: Copy + Add<Output = T> + Sub<Output = T> + Mul<f32, Output = T>> Blend for T {}

/// Keys `(frame, value)` in increasing frame order.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Track<T> {
    pub keys: Vec<(f32, T)>,
    pub interpolation: Interpolation,
}

impl<T: Blend> Track<T> {
    /// The value at `frame`: held before the first key and after the last; `None`
    /// without keys.
    pub fn at(&self, frame: f32) -> Option<T> {
        let keys = &self.keys;
        let (first, last) = (keys.first()?, keys.last()?);
        if frame <= first.0 {
            return Some(first.1);
        }
        if frame >= last.0 {
            return Some(last.1);
        }
        let k = keys.partition_point(|k| k.0 <= frame);
        let ((t1, p1), (t2, p2)) = (keys[k - 1], keys[k]);
        let s = (frame - t1) / (t2 - t1);
        Some(match self.interpolation {
            Interpolation::Linear => p1 + (p2 - p1) * s,
            Interpolation::Smooth => {
                // Hermite with finite-difference (Catmull–Rom) tangents scaled to the
                // segment, so that uneven key spacing does not overshoot.
                let span = t2 - t1;
                let m1 = match k.checked_sub(2).map(|i| keys[i]) {
                    Some((t0, p0)) => (p2 - p0) * (span / (t2 - t0)),
                    None => p2 - p1,
                };
                let m2 = match keys.get(k + 1) {
                    Some(&(t3, p3)) => (p3 - p1) * (span / (t3 - t1)),
                    None => p2 - p1,
                };
                let (s2, s3) = (s * s, s * s * s);
                p1 * (2.0 * s3 - 3.0 * s2 + 1.0)
                    + m1 * (s3 - 2.0 * s2 + s)
                    + p2 * (-2.0 * s3 + 3.0 * s2)
                    + m2 * (s3 - s2)
            }
        })
    }
}

/// The camera's animated values; a track without keys keeps the scene's value.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct CameraTracks {
    pub position: Track<Vec3>,
    pub look_at: Track<Vec3>,
    pub up: Track<Vec3>,
    pub fov: Track<f32>,
}

/// The camera orbits `center` about `axis`, `degrees` over the sequence
/// (`[animation] frames`): at frame `f` its position and look-at point are turned by
/// `degrees · (f − first) / (last − first + 1)`, so that the frame after the last would
/// be the first again (a seamless loop with 360).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Turntable {
    pub center: Vec3,
    /// Unit length.
    pub axis: Vec3,
    pub degrees: f32,
}

/// Which object of the scene description an [`ObjectTracks`] moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// `SceneDesc::objects[i]`.
    Object(usize),
    /// `SceneDesc::meshes[i]`.
    Mesh(usize),
    /// `SceneDesc::moving[i]`.
    Moving(usize),
}

/// An object's animated placement: scale, then rotate (degrees about x, then y, then
/// z, interpolated as angles, so 0 → 720 turns twice), then translate, applied after
/// its own `transform`. A track without keys is the identity.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectTracks {
    pub target: Target,
    pub translate: Track<Vec3>,
    pub rotate: Track<Vec3>,
    pub scale: Track<Vec3>,
}

impl ObjectTracks {
    /// The placement at `frame`; `None` if it is not invertible (a zero scale).
    pub fn transform_at(&self, frame: f32) -> Option<Transform> {
        let r = self.rotate.at(frame).unwrap_or(Vec3::ZERO);
        let q = Quat::from_rotation_z(r.z.to_radians())
            * Quat::from_rotation_y(r.y.to_radians())
            * Quat::from_rotation_x(r.x.to_radians());
        Transform::new(Affine3A::from_scale_rotation_translation(
            self.scale.at(frame).unwrap_or(Vec3::ONE),
            q,
            self.translate.at(frame).unwrap_or(Vec3::ZERO),
        ))
    }
}

/// A scene's `[animation]`.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Animation {
    /// The sequence `first..=last`, if the scene names one (the default for `--frames`,
    /// and the turntable's period).
    pub frames: Option<(u32, u32)>,
    pub camera: CameraTracks,
    pub turntable: Option<Turntable>,
    pub objects: Vec<ObjectTracks>,
}

impl Animation {
    /// The camera at `frame`, from the scene's camera `base`.
    pub fn camera_at(&self, base: &CameraDesc, frame: u32) -> CameraDesc {
        let f = frame as f32;
        let t = &self.camera;
        let mut c = CameraDesc {
            position: t.position.at(f).unwrap_or(base.position),
            look_at: t.look_at.at(f).unwrap_or(base.look_at),
            up: t.up.at(f).unwrap_or(base.up),
            fov_degrees: t.fov.at(f).unwrap_or(base.fov_degrees),
        };
        if let (Some(tt), Some((first, last))) = (&self.turntable, self.frames) {
            let span = (last - first + 1) as f64;
            let angle = tt.degrees as f64 * (frame as f64 - first as f64) / span;
            let q = Quat::from_axis_angle(tt.axis, (angle as f32).to_radians());
            c.position = tt.center + q * (c.position - tt.center);
            c.look_at = tt.center + q * (c.look_at - tt.center);
            c.up = q * c.up;
        }
        c
    }

    /// Whether any object moves from frame to frame.
    pub fn moves_objects(&self) -> bool {
        !self.objects.is_empty()
    }

    /// `desc` with every animated object placed for `frame` (the camera is left as it
    /// is). `None` if a placement is not invertible.
    pub fn objects_at(&self, desc: &SceneDesc, frame: u32) -> Option<SceneDesc> {
        let mut d = desc.clone();
        d.animation = None;
        for o in &self.objects {
            let m = o.transform_at(frame as f32)?;
            let slot = match o.target {
                Target::Object(i) => &mut d.objects[i].transform,
                Target::Mesh(i) => &mut d.meshes[i].transform,
                Target::Moving(i) => &mut d.moving[i].object.transform,
            };
            *slot = Some(match slot {
                None => m,
                Some(own) => own.then(&m)?,
            });
        }
        Some(d)
    }
}

/// Why a frame of a sequence cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    #[error("frame {frame}: {source}")]
    Build {
        frame: u32,
        #[source]
        source: BuildError,
    },
    #[error("frame {frame}: the animated camera is degenerate: {error}")]
    Camera { frame: u32, error: CameraError },
    #[error("frame {frame}: an animated object's scale is zero")]
    Singular { frame: u32 },
}

/// The scenes of a sequence, built once where nothing moves.
pub struct Sequence {
    desc: SceneDesc,
    animation: Animation,
    /// Built once when only the camera moves.
    shared: Option<Scene>,
    /// The last frame's scene when objects move.
    current: Option<Scene>,
}

impl Sequence {
    /// A sequence of `desc`'s frames (a scene without `[animation]` is the same still
    /// at every frame).
    pub fn new(desc: SceneDesc) -> Sequence {
        let animation = desc.animation.clone().unwrap_or_default();
        Sequence {
            desc,
            animation,
            shared: None,
            current: None,
        }
    }

    pub fn animation(&self) -> &Animation {
        &self.animation
    }

    /// The camera of `frame`, checked.
    pub fn camera(&self, frame: u32) -> Result<Camera, FrameError> {
        let r = &self.desc.render;
        let c = self.animation.camera_at(&self.desc.camera, frame);
        Camera::with_optics(&c, &self.desc.optics, r.width, r.height)
            .map_err(|error| FrameError::Camera { frame, error })
    }

    /// Checks every frame's camera and placements without building anything.
    pub fn check(&self, frames: &[u32]) -> Result<(), FrameError> {
        for &f in frames {
            self.camera(f)?;
            if self.animation.moves_objects() && self.animation.objects_at(&self.desc, f).is_none()
            {
                return Err(FrameError::Singular { frame: f });
            }
        }
        Ok(())
    }

    /// The scene of `frame`.
    pub fn scene(&mut self, frame: u32) -> Result<&Scene, FrameError> {
        let camera = self.camera(frame)?;
        let build =
            |d: SceneDesc| Scene::build(d).map_err(|source| FrameError::Build { frame, source });
        let scene = if self.animation.moves_objects() {
            let d = self
                .animation
                .objects_at(&self.desc, frame)
                .ok_or(FrameError::Singular { frame })?;
            self.current.insert(build(d)?)
        } else {
            if self.shared.is_none() {
                let mut d = self.desc.clone();
                d.animation = None;
                self.shared = Some(build(d)?);
            }
            self.shared.as_mut().expect("built above")
        };
        scene.camera = camera;
        Ok(scene)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(keys: &[(f32, f32)], interpolation: Interpolation) -> Track<f32> {
        Track {
            keys: keys.to_vec(),
            interpolation,
        }
    }

    #[test]
    fn linear_tracks_hold_outside_and_interpolate_between() {
        let t = track(&[(1.0, 10.0), (5.0, 30.0)], Interpolation::Linear);
        assert_eq!(t.at(0.0), Some(10.0));
        assert_eq!(t.at(1.0), Some(10.0));
        assert_eq!(t.at(2.0), Some(15.0));
        assert_eq!(t.at(5.0), Some(30.0));
        assert_eq!(t.at(9.0), Some(30.0));
        assert_eq!(track(&[], Interpolation::Linear).at(1.0), None);
    }

    #[test]
    fn smooth_tracks_pass_through_keys_and_keep_straight_lines_straight() {
        // 0, 1, 0 at frames 0, 1, 2: at 0.5, h00·0 + h10·m1 + h01·1 + h11·m2 with the
        // one-sided m1 = 1 and m2 = (0 − 0)·1/2 = 0: 0.125 + 0.5 = 0.625.
        let t = track(&[(0.0, 0.0), (1.0, 1.0), (2.0, 0.0)], Interpolation::Smooth);
        assert_eq!(t.at(1.0), Some(1.0));
        assert_eq!(t.at(0.5), Some(0.625));
        assert_eq!(t.at(1.5), Some(0.625));
        // A linear function on uneven keys is reproduced exactly (up to rounding).
        let line = track(
            &[(0.0, 0.0), (1.0, 2.0), (4.0, 8.0), (5.0, 10.0)],
            Interpolation::Smooth,
        );
        for f in [0.25f32, 0.5, 2.0, 3.5, 4.5] {
            assert!((line.at(f).unwrap() - 2.0 * f).abs() < 1e-5, "at {f}");
        }
    }

    #[test]
    fn a_turntable_orbits_the_centre_and_loops() {
        let a = Animation {
            frames: Some((1, 4)),
            turntable: Some(Turntable {
                center: Vec3::ZERO,
                axis: Vec3::Y,
                degrees: 360.0,
            }),
            ..Animation::default()
        };
        let base = CameraDesc {
            position: Vec3::new(0.0, 1.0, -4.0),
            look_at: Vec3::ZERO,
            up: Vec3::Y,
            fov_degrees: 40.0,
        };
        assert_eq!(a.camera_at(&base, 1), base);
        // Frame 2 is a quarter turn about +y: (0, 1, −4) → (−4, 1, 0).
        let c = a.camera_at(&base, 2);
        assert!(
            (c.position - Vec3::new(-4.0, 1.0, 0.0)).length() < 1e-5,
            "{c:?}"
        );
        assert!(c.look_at.length() < 1e-6);
        // Frame 5 (one after the last) is back at the start.
        assert!((a.camera_at(&base, 5).position - base.position).length() < 1e-5);
    }

    #[test]
    fn object_placements_compose_after_their_own_transform() {
        let o = ObjectTracks {
            target: Target::Object(0),
            translate: track3(&[(0.0, Vec3::ZERO), (10.0, Vec3::new(10.0, 0.0, 0.0))]),
            rotate: track3(&[(0.0, Vec3::ZERO), (10.0, Vec3::new(0.0, 180.0, 0.0))]),
            scale: Track::default(),
        };
        // Frame 5: turned 90° about y (x → −z), then moved 5 along x.
        let m = o.transform_at(5.0).unwrap();
        let p = m.point_to_world(Vec3::X);
        assert!((p - Vec3::new(5.0, 0.0, -1.0)).length() < 1e-5, "{p}");
    }

    fn track3(keys: &[(f32, Vec3)]) -> Track<Vec3> {
        Track {
            keys: keys.to_vec(),
            interpolation: Interpolation::Linear,
        }
    }
}
