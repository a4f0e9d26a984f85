//! The Whitted recursion — the one function to read to know what the renderer computes:
//!
//! `I = ambient·O·I_a + Σ_visible lights I_L (diffuse·O·max(0, N·L) + specular·max(0, R·V)^n)
//!      + k_s·I_r + k_t·I_t`
//!
//! - a shadow ray goes to every light in front of the surface; blocked: no term;
//! - the reflected ray `R = D − 2(D·N)N`, weight `k_s` (`reflection`);
//! - the refracted ray by Snell's law, weight `k_t` (`transmission`); on total internal
//!   reflection its weight goes to the reflected ray;
//! - indices of refraction come from a stack of entered transparent objects (air, 1.0,
//!   outside all), so nested and touching glass work;
//! - a ray deeper than `max_depth` (the primary ray is depth 0) contributes black, and a
//!   ray that hits nothing returns the background.

use super::RayStats;
use crate::geometry::SurfaceInteraction;
use crate::math::{Color, Ray, Vec3, offset_origin};
use crate::scene::Scene;
use crate::shading::{optics, phong_light};

/// The transparent objects a ray is inside, innermost last, with their indices.
/// Holds up to 8 levels of nesting; deeper entries are not recorded.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MediumStack {
    entries: [(u32, f32); 8],
    len: u8,
}

impl MediumStack {
    /// Index of refraction of the medium the ray travels in (1.0 for air).
    pub fn current_ior(&self) -> f32 {
        if self.len == 0 {
            1.0
        } else {
            self.entries[self.len as usize - 1].1
        }
    }

    pub fn contains(&self, object: u32) -> bool {
        self.entries[..self.len as usize]
            .iter()
            .any(|e| e.0 == object)
    }

    pub fn depth(&self) -> usize {
        self.len as usize
    }

    fn push(&mut self, object: u32, ior: f32) {
        if (self.len as usize) < self.entries.len() {
            self.entries[self.len as usize] = (object, ior);
            self.len += 1;
        }
    }

    fn remove(&mut self, object: u32) {
        let n = self.len as usize;
        if let Some(k) = self.entries[..n].iter().rposition(|e| e.0 == object) {
            self.entries.copy_within(k + 1..n, k);
            self.len -= 1;
        }
    }

    /// Indices on both sides of a surface of `object` (index `ior`) that a ray crosses,
    /// and the stack the refracted ray carries. `entering` says whether the ray goes into
    /// the object (it meets the outside of the surface).
    pub fn cross(&self, object: u32, ior: f32, entering: bool) -> (f32, f32, MediumStack) {
        let mut next = *self;
        if entering {
            let n1 = self.current_ior();
            next.push(object, ior);
            (n1, next.current_ior(), next)
        } else {
            // Leaving: inside we were in the innermost medium, or in this object if the
            // stack does not know it (a camera that starts inside glass).
            let n1 = if self.contains(object) {
                self.current_ior()
            } else {
                ior
            };
            next.remove(object);
            (n1, next.current_ior(), next)
        }
    }
}

/// The Whitted integrator over one scene.
pub struct Whitted<'a> {
    pub scene: &'a Scene,
}

impl<'a> Whitted<'a> {
    pub fn new(scene: &'a Scene) -> Self {
        Self { scene }
    }

    /// Radiance along `ray` at recursion `depth`.
    pub fn trace(&self, ray: &Ray, depth: u32, media: &MediumStack, stats: &mut RayStats) -> Color {
        let scene = self.scene;
        if depth > scene.settings.max_depth {
            return Color::ZERO;
        }
        let Some(hit) = scene.intersect(ray, f32::INFINITY, &mut stats.traversal) else {
            return scene.settings.background;
        };
        self.shade(ray, &hit, depth, media, stats)
    }

    fn shade(
        &self,
        ray: &Ray,
        hit: &SurfaceInteraction,
        depth: u32,
        media: &MediumStack,
        stats: &mut RayStats,
    ) -> Color {
        let scene = self.scene;
        let prim = &scene.primitives[hit.primitive as usize];
        let m = &scene.materials[prim.material as usize];
        let entering = ray.dir.dot(hit.normal) < 0.0;
        // Normals turned to face the incoming ray.
        let (n_geo, n_shade) = if entering {
            (hit.normal, hit.shading_normal)
        } else {
            (-hit.normal, -hit.shading_normal)
        };
        let o = m.pattern.color_at(hit.pattern_point, hit.normal);
        let v = -ray.dir;
        let mut color = o * scene.settings.ambient * m.ambient;

        let p_out = offset_origin(hit.point, n_geo, scene.spawn_scale());
        for light in &scene.lights {
            let Some(ls) = light.sample(hit.point) else {
                continue;
            };
            // A light behind the geometric surface would only reach it through the solid.
            if n_geo.dot(ls.dir) <= 0.0 || n_shade.dot(ls.dir) <= 0.0 {
                continue;
            }
            stats.shadow += 1;
            let shadow = Ray {
                origin: p_out,
                dir: ls.dir,
                time: ray.time,
            };
            if scene.occluded(&shadow, ls.distance, &mut stats.traversal) {
                continue;
            }
            color += phong_light(m, o, n_shade, ls.dir, v, ls.intensity).total();
        }

        let mut k_r = m.reflection;
        if m.transmission > 0.0 {
            let (n1, n2, inner) = media.cross(prim.object, m.ior, entering);
            match optics::refract(ray.dir, n_geo_or_shade(n_shade, n_geo, ray.dir), n1 / n2) {
                Some(dir) if depth < scene.settings.max_depth => {
                    stats.refracted += 1;
                    let next = Ray {
                        origin: offset_origin(hit.point, -n_geo, scene.spawn_scale()),
                        dir,
                        time: ray.time,
                    };
                    color += m.transmission * self.trace(&next, depth + 1, &inner, stats);
                }
                Some(_) => {}                  // deeper than max_depth: black
                None => k_r += m.transmission, // total internal reflection
            }
        }
        if k_r > 0.0 && depth < scene.settings.max_depth {
            let mut dir = optics::reflect(ray.dir, n_shade);
            if dir.dot(n_geo) <= 0.0 {
                dir = optics::reflect(ray.dir, n_geo); // a shading normal sent it inside
            }
            stats.reflected += 1;
            let next = Ray {
                origin: p_out,
                dir,
                time: ray.time,
            };
            color += k_r * self.trace(&next, depth + 1, media, stats);
        }
        color
    }
}

/// The normal to refract about: the shading normal unless the ray grazes it from the
/// wrong side, then the geometric one.
#[inline]
fn n_geo_or_shade(n_shade: Vec3, n_geo: Vec3, dir: Vec3) -> Vec3 {
    if dir.dot(n_shade) < 0.0 {
        n_shade
    } else {
        n_geo
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_media_give_the_innermost_index() {
        let air = MediumStack::default();
        let (n1, n2, in_glass) = air.cross(1, 1.5, true);
        assert_eq!((n1, n2), (1.0, 1.5));
        let (n1, n2, in_water) = in_glass.cross(2, 1.33, true);
        assert_eq!((n1, n2), (1.5, 1.33));
        let (n1, n2, back) = in_water.cross(2, 1.33, false);
        assert_eq!((n1, n2), (1.33, 1.5));
        assert_eq!(back, in_glass);
        let (n1, n2, out) = back.cross(1, 1.5, false);
        assert_eq!((n1, n2), (1.5, 1.0));
        assert_eq!(out.depth(), 0);
        // Leaving an object the stack never saw (camera inside glass).
        assert_eq!(air.cross(7, 1.5, false).0, 1.5);
    }
}
