//! Motion over the shutter: keyframed placements interpolated in time (translation and
//! scale linearly, rotation by quaternion slerp), or a constant velocity.
//!
//! An object that moves is placed by its own `transform` first, then by the motion's
//! placement at the ray's time: `world_from_object(t) = M(t) · transform`.

use super::{Aabb, Transform, Vec3};
use glam::{Affine3A, Quat};

/// One placement at one time: scale, then rotate, then translate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Keyframe {
    pub time: f32,
    pub translate: Vec3,
    pub rotate: Quat,
    pub scale: Vec3,
}

impl Keyframe {
    fn affine(&self) -> Affine3A {
        Affine3A::from_scale_rotation_translation(self.scale, self.rotate, self.translate)
    }
}

/// How an object moves.
#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    /// Translated by `velocity · t` at time `t` (at rest where its transform puts it at t = 0).
    Velocity(Vec3),
    /// Keyframes in increasing time; held still before the first and after the last.
    Keyframes(Vec<Keyframe>),
}

impl Motion {
    /// Keyframes sorted by time; `None` if empty, not finite, times not increasing, or a
    /// zero scale.
    pub fn keyframes(keys: Vec<Keyframe>) -> Option<Motion> {
        let ok = !keys.is_empty()
            && keys.iter().all(|k| {
                k.time.is_finite()
                    && k.translate.is_finite()
                    && k.rotate.is_finite()
                    && k.scale.is_finite()
                    && k.scale.x * k.scale.y * k.scale.z != 0.0
            })
            && keys.windows(2).all(|w| w[0].time < w[1].time);
        ok.then_some(Motion::Keyframes(keys))
    }

    /// The motion's placement at time `t`.
    pub fn affine_at(&self, t: f32) -> Affine3A {
        match self {
            Motion::Velocity(v) => Affine3A::from_translation(*v * t),
            Motion::Keyframes(keys) => {
                let first = &keys[0];
                if t <= first.time || keys.len() == 1 {
                    return first.affine();
                }
                let k = keys.partition_point(|k| k.time <= t);
                if k >= keys.len() {
                    return keys[keys.len() - 1].affine();
                }
                let (a, b) = (&keys[k - 1], &keys[k]);
                let f = (t - a.time) / (b.time - a.time);
                Affine3A::from_scale_rotation_translation(
                    a.scale.lerp(b.scale, f),
                    a.rotate.slerp(b.rotate, f),
                    a.translate.lerp(b.translate, f),
                )
            }
        }
    }

    /// `world_from_object` at time `t` for an object whose own transform is `base`.
    #[inline]
    pub fn transform_at(&self, t: f32, base: Option<&Transform>) -> Option<Transform> {
        let m = self.affine_at(t);
        Transform::new(match base {
            None => m,
            Some(b) => m * b.world_from_object,
        })
    }

    /// World bounds of an object with object-space bounds `local` and own transform
    /// `base`, over every time in `[open, close]`: the union of the placements at the
    /// keyframes and at 64 steps between each, padded by the most a rotation can bulge
    /// out between two steps (`R·(1 − cos(Δθ/2))`, doubled for the scale's share).
    /// A pure translation needs no padding: the box moves along a line.
    pub fn bounds(&self, local: Aabb, base: &Affine3A, [open, close]: [f32; 2]) -> Aabb {
        let at = |t: f32| local.transformed(&(self.affine_at(t) * *base));
        match self {
            Motion::Velocity(_) => at(open).union(at(close)),
            Motion::Keyframes(keys) => {
                let mut times = vec![open, close];
                times.extend(
                    keys.iter()
                        .map(|k| k.time)
                        .filter(|&t| t > open && t < close),
                );
                times.sort_by(f32::total_cmp);
                let mut all = Aabb::EMPTY;
                let mut max_step = 0.0f32;
                let mut radius = 0.0f32;
                const STEPS: usize = 64;
                for w in times.windows(2) {
                    for s in 0..=STEPS {
                        let t = w[0] + (w[1] - w[0]) * s as f32 / STEPS as f32;
                        let b = at(t);
                        let centre = self.affine_at(t).translation;
                        radius = radius
                            .max((b.max - Vec3::from(centre)).abs().max_element())
                            .max((b.min - Vec3::from(centre)).abs().max_element());
                        all = all.union(b);
                    }
                    let (qa, qb) = (self.rotation_at(w[0]), self.rotation_at(w[1]));
                    max_step = max_step.max(qa.angle_between(qb) / STEPS as f32);
                }
                if times.len() == 1 {
                    all = at(open);
                }
                let radius = radius * 3f32.sqrt();
                let pad = 2.0 * radius * (1.0 - (0.5 * max_step).cos()) + 1e-5 * radius;
                Aabb::new(all.min - Vec3::splat(pad), all.max + Vec3::splat(pad))
            }
        }
    }

    fn rotation_at(&self, t: f32) -> Quat {
        let (_, r, _) = self.affine_at(t).to_scale_rotation_translation();
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(time: f32, translate: Vec3, degrees_y: f32, scale: f32) -> Keyframe {
        Keyframe {
            time,
            translate,
            rotate: Quat::from_rotation_y(degrees_y.to_radians()),
            scale: Vec3::splat(scale),
        }
    }

    #[test]
    fn keyframes_interpolate_translation_rotation_and_scale() {
        let m = Motion::keyframes(vec![
            key(0.0, Vec3::ZERO, 0.0, 1.0),
            key(2.0, Vec3::new(4.0, 0.0, 0.0), 90.0, 3.0),
        ])
        .unwrap();
        let a = m.affine_at(1.0);
        // Halfway: translated by 2, turned 45° about y, scaled by 2.
        let p = a.transform_point3(Vec3::X);
        let c = 45f32.to_radians().cos() * 2.0;
        assert!((p - Vec3::new(2.0 + c, 0.0, -c)).length() < 1e-5, "{p}");
        // Held still outside the keys.
        assert_eq!(m.affine_at(-1.0), m.affine_at(0.0));
        assert_eq!(m.affine_at(9.0), m.affine_at(2.0));
        assert!(Motion::keyframes(vec![]).is_none());
        assert!(Motion::keyframes(vec![key(1.0, Vec3::ZERO, 0.0, 1.0); 2]).is_none());
    }

    #[test]
    fn bounds_hold_the_object_at_every_time() {
        let local = Aabb::new(Vec3::splat(-1.0), Vec3::new(1.0, 2.0, 0.5));
        let base = Affine3A::from_translation(Vec3::new(3.0, 0.0, 0.0));
        let motions = [
            Motion::Velocity(Vec3::new(0.0, 5.0, -1.0)),
            Motion::keyframes(vec![
                key(0.0, Vec3::ZERO, 0.0, 1.0),
                key(0.5, Vec3::new(1.0, 1.0, 0.0), 170.0, 0.5),
                key(1.0, Vec3::new(-2.0, 0.0, 1.0), 350.0, 2.0),
            ])
            .unwrap(),
        ];
        for m in &motions {
            let b = m.bounds(local, &base, [0.0, 1.0]);
            for k in 0..=2000 {
                let t = k as f32 / 2000.0;
                let at = local.transformed(&(m.affine_at(t) * base));
                assert!(
                    at.min.cmpge(b.min).all() && at.max.cmple(b.max).all(),
                    "{m:?} at {t}"
                );
            }
        }
    }
}
