//! What the conformance tests share: seeded random numbers, points, directions and
//! rotations for building random scenes and rays. Each test crate uses a part of it.
#![allow(dead_code)]

use glam::{Quat, Vec3};
use whitted::math::Rng;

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
}
