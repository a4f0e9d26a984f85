//! What the tests share: seeded random numbers, points, directions and rotations, and
//! the random shapes, transforms, motions, meshes and boxes that scenes and rays are
//! built from. Each test crate uses a part of it.
#![allow(dead_code)]

use glam::{Affine3A, Quat};
use whitted::math::{Aabb, Keyframe, Motion, Rng};
use whitted::prelude::*;

/// Seeded random values for test scenes (the library's own deterministic generator).
pub struct Random(pub Rng);

impl Random {
    pub fn f(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.0.next_f32()
    }
    /// Log-uniform in `[lo, hi]`: sizes over several orders of magnitude.
    pub fn size(&mut self, lo: f32, hi: f32) -> f32 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.0.next_f32()).exp()
    }
    pub fn below(&mut self, n: u32) -> u32 {
        self.0.next_u32() % n
    }
    pub fn chance(&mut self, p: f32) -> bool {
        self.0.next_f32() < p
    }
    pub fn point(&mut self, half: f32) -> Vec3 {
        Vec3::new(
            self.f(-half, half),
            self.f(-half, half),
            self.f(-half, half),
        )
    }
    pub fn dir(&mut self) -> Vec3 {
        loop {
            let v = self.point(1.0);
            if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }
    /// A point with coordinates on a quarter-unit lattice: lands on shared faces, edges
    /// and mid-planes of symmetric scenes.
    pub fn lattice(&mut self, half: i32) -> Vec3 {
        let mut c = || (self.below(8 * half as u32 + 1) as i32 - 4 * half) as f32 * 0.25;
        Vec3::new(c(), c(), c())
    }
    pub fn rotation(&mut self) -> Quat {
        Quat::from_axis_angle(self.dir(), self.f(-3.0, 3.0))
    }

    /// One random shape around `c` of size about `s`.
    pub fn shape(&mut self, c: Vec3, s: f32) -> Shape {
        let r = self;
        let axis = r.dir();
        match r.below(7) {
            0 | 1 => Sphere::new(c, s).into(),
            2 => {
                let e = Vec3::new(r.f(0.2, 1.0), r.f(0.2, 1.0), r.f(0.2, 1.0)) * s;
                Cuboid::new(c - e, c + e).into()
            }
            3 => Cylinder::new(c - axis * s, c + axis * s, s * r.f(0.2, 1.0), r.chance(0.7)).into(),
            4 => {
                let top = if r.chance(0.5) {
                    0.0
                } else {
                    s * r.f(0.1, 0.5)
                };
                Cone::new(
                    c - axis * s,
                    c + axis * s,
                    s * r.f(0.3, 1.0),
                    top,
                    r.chance(0.7),
                )
                .into()
            }
            5 => Disk::new(c, axis, s).into(),
            _ => loop {
                let v = [c + r.dir() * s, c + r.dir() * s, c + r.dir() * s];
                if Triangle::double_area(&v) > 1e-3 * s * s {
                    break Triangle::new(v, None).into();
                }
            },
        }
    }

    /// A random scale, rotation and translation.
    pub fn transform(&mut self) -> Transform {
        let r = self;
        let scale = Vec3::new(r.f(0.3, 2.0), r.f(0.3, 2.0), r.f(0.3, 2.0));
        let rotation = Quat::from_axis_angle(r.dir(), r.f(0.0, std::f32::consts::TAU));
        let m = Affine3A::from_scale_rotation_translation(scale, rotation, r.point(1.0));
        Transform::new(m).expect("non-zero scales are invertible")
    }

    /// A velocity, or one to four keyframes before, inside and after the shutter.
    pub fn motion(&mut self, shutter: [f32; 2]) -> Motion {
        let r = self;
        if r.below(2) == 0 {
            return Motion::Velocity(r.point(3.0));
        }
        let n = 1 + r.below(4);
        let span = shutter[1] - shutter[0];
        let keys = (0..n)
            .map(|k| Keyframe {
                // Keys before, inside and after the shutter.
                time: shutter[0] - 0.2 * span + 1.4 * span * k as f32 / n as f32,
                translate: r.point(2.0),
                rotate: r.rotation(),
                scale: Vec3::new(r.f(0.5, 1.5), r.f(0.5, 1.5), r.f(0.5, 1.5)),
            })
            .collect();
        Motion::keyframes(keys).expect("increasing finite keys")
    }
}

/// A bumpy torus of `n × n` quads (closed: every edge shared by two triangles), with
/// vertex normals so that shading uses the barycentrics.
pub fn bumpy_torus(r: &mut Random, n: u32) -> whitted::geometry::Mesh {
    let mut m = whitted::geometry::Mesh::default();
    let bump = r.f(0.0, 0.1);
    for j in 0..n {
        for i in 0..n {
            let (a, b) = (
                i as f32 * std::f32::consts::TAU / n as f32,
                j as f32 * std::f32::consts::TAU / n as f32,
            );
            let tube = 0.4 + bump * (5.0 * a).sin() * (3.0 * b).cos();
            let p = Vec3::new(
                (1.0 + tube * b.cos()) * a.cos(),
                tube * b.sin(),
                (1.0 + tube * b.cos()) * a.sin(),
            );
            m.positions.push(p);
            m.normals
                .push((p - Vec3::new(a.cos(), 0.0, a.sin())).normalize());
        }
    }
    let at = |i: u32, j: u32| (j % n) * n + (i % n);
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1));
            m.triangles.push([a, b, d]);
            m.triangles.push([a, d, c]);
        }
    }
    m
}

/// Boxes that overlap as badly as boxes can, `n` of each: identical ones, nested ones
/// around one centre, and thin sticks that each cross the whole scene along an axis.
pub fn overlapping_boxes(r: &mut Random, n: usize) -> [(&'static str, Vec<Aabb>); 3] {
    let unit = Aabb::new(Vec3::splat(-1.0), Vec3::splat(1.0));
    let nested = (1..=n)
        .map(|i| {
            let s = i as f32 / n as f32;
            Aabb::new(Vec3::splat(-s), Vec3::splat(s))
        })
        .collect();
    let sticks = (0..n)
        .map(|i| {
            let mut c = r.point(1.0);
            let axis = i % 3;
            let (mut lo, mut hi) = (c - Vec3::splat(0.01), c + Vec3::splat(0.01));
            (lo[axis], hi[axis]) = (-1.0, 1.0);
            c[axis] = 0.0;
            Aabb::new(lo, hi)
        })
        .collect();
    [
        ("identical", vec![unit; n]),
        ("nested", nested),
        ("sticks", sticks),
    ]
}
