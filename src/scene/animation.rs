//! Animation over a sequence of frames: keyframed camera values (`position`, `look_at`,
//! `up`, `fov`) and object placements (translate, rotate, scale), interpolated linearly
//! or smoothly (Catmull–Rom), and a turntable that orbits the camera about a point over
//! the sequence.
//!
//! A frame's scene is the still scene with the frame's camera and, for each animated
//! object, the frame's placement applied after the object's own `transform`. Motion
//! blur within a frame (`motion` on the camera or an object) acts on top of that, over
//! the camera's shutter, as in a still. With `motion_blur`, the keys move objects within
//! the shutter too: the shutter counts in frames, centred on the frame, so a ray at
//! shutter time `t` of frame `f` sees the objects' keys at `f + t − (open + close)/2`.
//!
//! [`Sequence`] builds the scene once: each animated object becomes a moving item whose
//! box spans the whole sequence, so the accelerator is built once, and each frame only
//! swaps the camera and sets the animated items' placements ([`FramePlacement`]) and
//! their tighter boxes for that frame. Only an animated plane (unbounded, so no moving
//! item) makes each frame be built again from the loaded scene (meshes and textures
//! are shared, not reloaded). Either way a frame's image depends only on the scene and
//! the frame number, not on which frames were rendered before it.

use super::{BuildError, Scene, SceneDesc};
use crate::camera::{Camera, CameraDesc, CameraError};
use crate::math::{Aabb, Transform, Vec3};
use glam::{Affine3A, Quat};
use std::ops::{Add, Mul, Sub};
use std::sync::Arc;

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
        Transform::new(self.affine_at(frame))
    }

    /// The placement at `frame` (possibly singular).
    pub fn affine_at(&self, frame: f32) -> Affine3A {
        let r = self.rotate.at(frame).unwrap_or(Vec3::ZERO);
        let q = Quat::from_rotation_z(r.z.to_radians())
            * Quat::from_rotation_y(r.y.to_radians())
            * Quat::from_rotation_x(r.x.to_radians());
        Affine3A::from_scale_rotation_translation(
            self.scale.at(frame).unwrap_or(Vec3::ONE),
            q,
            self.translate.at(frame).unwrap_or(Vec3::ZERO),
        )
    }

    /// The first and last key frame of its tracks, if it has keys.
    fn key_span(&self) -> Option<(f32, f32)> {
        let ends = |keys: &[(f32, Vec3)]| Some((keys.first()?.0, keys.last()?.0));
        [&self.translate, &self.rotate, &self.scale]
            .iter()
            .filter_map(|t| ends(&t.keys))
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }
}

/// The placement of an object by `tracks` at sequence time `s` (frames), the first
/// acting first; `None` where it is singular.
fn placement(tracks: &[ObjectTracks], s: f32) -> Option<Affine3A> {
    let mut m = Affine3A::IDENTITY;
    for (k, o) in tracks.iter().enumerate() {
        let a = o.affine_at(s);
        m = if k == 0 { a } else { a * m };
    }
    let det = m.matrix3.determinant();
    (det.is_finite() && det.abs() >= 1e-12).then_some(m)
}

/// Bounds of the box `local` placed by `base`, then by `tracks` at every sequence time
/// in `[s0, s1]`: the union at `steps` even steps and at the keys between, grown by the
/// most any side moved from one step to the next (more than a rotation or a smooth
/// curve can bulge out between two close steps).
fn swept(tracks: &[ObjectTracks], local: Aabb, base: &Affine3A, s0: f32, s1: f32) -> Aabb {
    let steps = ((s1 - s0) * 64.0).clamp(64.0, 65536.0) as usize;
    let mut times: Vec<f32> = (0..=steps)
        .map(|k| s0 + (s1 - s0) * k as f32 / steps as f32)
        .collect();
    for o in tracks {
        for t in [&o.translate, &o.rotate, &o.scale] {
            times.extend(t.keys.iter().map(|k| k.0).filter(|&f| f > s0 && f < s1));
        }
    }
    times.sort_by(f32::total_cmp);
    let (mut all, mut prev, mut pad) = (Aabb::EMPTY, None::<Aabb>, 0.0f32);
    for s in times {
        let Some(m) = placement(tracks, s) else {
            continue;
        };
        let b = local.transformed(&(m * *base));
        if let Some(p) = prev {
            pad = pad
                .max((b.min - p.min).abs().max_element())
                .max((b.max - p.max).abs().max_element());
        }
        all = all.union(b);
        prev = Some(b);
    }
    if all.is_empty() {
        return all;
    }
    Aabb::new(all.min - Vec3::splat(pad), all.max + Vec3::splat(pad))
}

/// An animated object's placement in one frame of a sequence, over the shutter: applied
/// after the object's own `transform`, before its `motion`.
#[derive(Clone, Debug)]
pub enum FramePlacement {
    /// The same over the whole shutter (a frame without `motion_blur`).
    Fixed(Affine3A),
    /// At shutter time `t`, the tracks' placement at sequence time `origin + t`
    /// (`origin` is the frame less the shutter's middle: the shutter is centred on it).
    Keyed {
        tracks: Arc<[ObjectTracks]>,
        origin: f32,
    },
}

impl FramePlacement {
    /// The placement at shutter time `t`; `None` where it is singular.
    #[inline]
    pub fn affine_at(&self, t: f32) -> Option<Affine3A> {
        match self {
            FramePlacement::Fixed(a) => Some(*a),
            FramePlacement::Keyed { tracks, origin } => placement(tracks, origin + t),
        }
    }

    /// World bounds of the box `local` placed by `base`, then by this, over `shutter`.
    pub fn bounds(&self, local: Aabb, base: &Affine3A, [open, close]: [f32; 2]) -> Aabb {
        match self {
            FramePlacement::Fixed(a) => local.transformed(&(*a * *base)),
            FramePlacement::Keyed { tracks, origin } => {
                swept(tracks, local, base, origin + open, origin + close)
            }
        }
    }
}

/// What a sequence's keys move, for [`Scene::build_animated`]: each animated object (by
/// its object id, as [`Scene::object_names`] numbers them) with the tracks that place it.
#[derive(Clone, Debug)]
pub struct Placements {
    by_object: Vec<(u32, Arc<[ObjectTracks]>)>,
    shutter: [f32; 2],
    blur: bool,
}

impl Placements {
    /// The placements of `animation` in `desc` (whose camera shutter they use).
    pub fn new(animation: &Animation, desc: &SceneDesc) -> Placements {
        let id = |t: Target| match t {
            Target::Object(i) => i,
            Target::Mesh(i) => desc.objects.len() + i,
            Target::Moving(i) => desc.objects.len() + desc.meshes.len() + i,
        } as u32;
        let mut by_object: Vec<(u32, Vec<ObjectTracks>)> = Vec::new();
        for o in &animation.objects {
            let k = id(o.target);
            match by_object.iter_mut().find(|e| e.0 == k) {
                Some(e) => e.1.push(o.clone()),
                None => by_object.push((k, vec![o.clone()])),
            }
        }
        Placements {
            by_object: by_object.into_iter().map(|(k, v)| (k, v.into())).collect(),
            shutter: desc.optics.shutter,
            blur: animation.motion_blur,
        }
    }

    fn tracks(&self, object: u32) -> Option<&Arc<[ObjectTracks]>> {
        self.by_object.iter().find(|e| e.0 == object).map(|e| &e.1)
    }

    /// Whether the keys move object `object`.
    pub fn moves(&self, object: u32) -> bool {
        self.tracks(object).is_some()
    }

    /// Whether the keys move objects within each frame's shutter.
    pub fn blurs(&self) -> bool {
        self.blur && !self.by_object.is_empty()
    }

    /// Bounds of the box `local` placed by `base`, then by object `object`'s keys at
    /// every time any frame's shutter reaches; `None` if the keys do not move it.
    pub fn sweep(&self, object: u32, local: Aabb, base: &Affine3A) -> Option<Aabb> {
        let tracks = self.tracks(object)?;
        let (first, last) = (tracks.iter().filter_map(ObjectTracks::key_span))
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
            .unwrap_or((0.0, 0.0));
        // Frames before the first key and after the last hold its placement; a shutter
        // reaches at most its length beyond a frame.
        let reach = 1.0 + (self.shutter[1] - self.shutter[0]).abs();
        Some(swept(
            tracks,
            local,
            base,
            first.floor() - reach,
            last.ceil() + reach,
        ))
    }

    /// Each animated object's placement in `frame`; `None` where it is singular (only
    /// without motion blur: a keyed placement is checked at each ray's time).
    pub fn frame(&self, frame: u32) -> impl Iterator<Item = (u32, Option<FramePlacement>)> + '_ {
        let mid = 0.5 * (self.shutter[0] + self.shutter[1]);
        self.by_object.iter().map(move |(k, tracks)| {
            let p = if self.blur {
                Some(FramePlacement::Keyed {
                    tracks: tracks.clone(),
                    origin: frame as f32 - mid,
                })
            } else {
                placement(tracks, frame as f32).map(FramePlacement::Fixed)
            };
            (*k, p)
        })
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
    /// Whether the keys move objects within each frame's shutter, centred on the frame.
    pub motion_blur: bool,
}

impl Animation {
    /// The camera at `frame`, from the scene's camera `base`.
    pub fn camera_at(&self, base: &CameraDesc, frame: u32) -> CameraDesc {
        self.camera_at_time(base, frame as f64)
    }

    /// Whether the camera's keys or a turntable move the camera.
    pub fn moves_camera(&self) -> bool {
        let t = &self.camera;
        (self.turntable.is_some() && self.frames.is_some())
            || !(t.position.keys.is_empty()
                && t.look_at.keys.is_empty()
                && t.up.keys.is_empty()
                && t.fov.keys.is_empty())
    }

    /// The camera at sequence time `frame` (in frames, not necessarily whole).
    fn camera_at_time(&self, base: &CameraDesc, frame: f64) -> CameraDesc {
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
            let angle = tt.degrees as f64 * (frame - first as f64) / span;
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

/// The camera's frame (right, up, forward as columns, orthonormal), as `Camera::new`
/// derives it; `None` if it is degenerate.
fn basis(c: &CameraDesc) -> Option<glam::Mat3> {
    let forward = (c.look_at - c.position).normalize_or_zero();
    let right = forward.cross(c.up).normalize_or_zero();
    (forward != Vec3::ZERO && right != Vec3::ZERO && right.is_finite())
        .then(|| glam::Mat3::from_cols(right, right.cross(forward), forward))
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

/// The scenes of a sequence, built once.
pub struct Sequence {
    desc: SceneDesc,
    animation: Animation,
    /// What the keys move, unless an animated object is a plane.
    placements: Option<Placements>,
    /// Built once, unless an animated object is a plane.
    shared: Option<Scene>,
    /// The last frame's scene when an animated plane makes each frame be built again.
    current: Option<Scene>,
    /// How many scenes were built so far.
    builds: usize,
}

impl Sequence {
    /// A sequence of `desc`'s frames (a scene without `[animation]` is the same still
    /// at every frame).
    pub fn new(desc: SceneDesc) -> Sequence {
        let animation = desc.animation.clone().unwrap_or_default();
        let planes = animation.objects.iter().any(|o| match o.target {
            Target::Object(i) => desc.objects[i].shape.bounds().is_none(),
            Target::Mesh(_) | Target::Moving(_) => false,
        });
        let placements = (!planes).then(|| Placements::new(&animation, &desc));
        Sequence {
            desc,
            animation,
            placements,
            shared: None,
            current: None,
            builds: 0,
        }
    }

    pub fn animation(&self) -> &Animation {
        &self.animation
    }

    /// How many times a scene (and its accelerator) was built for the frames asked for so
    /// far: once, unless an animated plane makes each frame be built again.
    pub fn builds(&self) -> usize {
        self.builds
    }

    /// The camera of `frame`, checked. With `motion_blur`, a camera its keys move goes
    /// over the shutter (centred on the frame) from where the keys put it at shutter
    /// open to where they put it at close, along the chord and turning evenly (a
    /// frame's stretch of a smooth path: the difference is slight), on top of its own
    /// `motion`; its field of view is the frame's.
    pub fn camera(&self, frame: u32) -> Result<Camera, FrameError> {
        let r = &self.desc.render;
        let mut c = self.animation.camera_at(&self.desc.camera, frame);
        let mut optics = self.desc.optics.clone();
        if self.animation.motion_blur && self.animation.moves_camera() {
            let [open, close] = optics.shutter;
            let mid = 0.5 * (open + close);
            let at = |t: f32| {
                let s = frame as f64 + (t - mid) as f64;
                self.animation.camera_at_time(&self.desc.camera, s)
            };
            let (a, b) = (at(open), at(close));
            if let (Some(ma), Some(mb)) = (basis(&a), basis(&b)) {
                let turn = Quat::from_mat3(&(mb * ma.transpose()));
                optics.motion =
                    Some(optics.motion.unwrap_or(Vec3::ZERO) + (b.position - a.position));
                optics.rotation = Some(turn * optics.rotation.unwrap_or(Quat::IDENTITY));
                c = CameraDesc {
                    fov_degrees: c.fov_degrees,
                    ..a
                };
            }
        }
        Camera::with_optics(&c, &optics, r.width, r.height)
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
        let failed = |source| FrameError::Build { frame, source };
        let Some(placements) = &self.placements else {
            self.builds += 1;
            let d = self
                .animation
                .objects_at(&self.desc, frame)
                .ok_or(FrameError::Singular { frame })?;
            let scene = self.current.insert(Scene::build(d).map_err(failed)?);
            scene.camera = camera;
            return Ok(scene);
        };
        if self.shared.is_none() {
            self.builds += 1;
            let mut d = self.desc.clone();
            d.animation = None;
            let built = if self.animation.moves_objects() {
                Scene::build_animated(d, placements)
            } else {
                Scene::build(d)
            };
            self.shared = Some(built.map_err(failed)?);
        }
        let scene = self.shared.as_mut().expect("built above");
        for (object, p) in placements.frame(frame) {
            let p = p.ok_or(FrameError::Singular { frame })?;
            scene.place_frame(object, &p, self.desc.optics.shutter);
        }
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
