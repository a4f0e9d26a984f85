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
use crate::shading::{LightSample, PhongTerms, optics, phong_light};

/// The transparent objects a ray is inside, innermost last, with their indices.
/// Holds up to 8 levels of nesting; deeper entries are not recorded.
#[derive(Clone, Copy, Debug, Default)]
pub struct MediumStack {
    entries: [(u32, f32); 8],
    len: u8,
}

/// Equal when the entered objects are; slots past `len` are stale and do not count.
impl PartialEq for MediumStack {
    fn eq(&self, other: &Self) -> bool {
        self.entries[..self.len as usize] == other.entries[..other.len as usize]
    }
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

/// What kind of ray a node of the ray tree is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RayKind {
    /// The camera ray (the root of a tree).
    Primary,
    /// The mirror ray, weight `k_s`.
    Reflected,
    /// The transmitted ray by Snell's law, weight `k_t`.
    Refracted,
    /// The mirror ray when refraction is impossible: it carries `k_s + k_t`.
    TotalInternalReflection,
    /// A ray towards a light (never traced recursively).
    Shadow,
}

impl RayKind {
    /// The name used in `whitted explain` output.
    pub fn name(self) -> &'static str {
        match self {
            RayKind::Primary => "primary",
            RayKind::Reflected => "reflected",
            RayKind::Refracted => "refracted",
            RayKind::TotalInternalReflection => "total-internal-reflection",
            RayKind::Shadow => "shadow",
        }
    }
}

/// What became of one light at a shading point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightEvent<'r> {
    /// The point is at the light itself: no direction, no term.
    AtLight,
    /// The light is behind the geometric or shading normal: no shadow ray is cast.
    Behind(LightSample),
    /// The shadow ray `ray` (extent `light.distance`) hit something: no term.
    Blocked { light: LightSample, ray: &'r Ray },
    /// The light is seen: `terms` were added to the node.
    Lit {
        light: LightSample,
        ray: &'r Ray,
        terms: PhongTerms,
    },
}

/// Watches the recursion from inside: the integrator calls it at each step, so what a
/// recorder sees is what the renderer computed. `()` records nothing and compiles away
/// (the renderer uses it); `render::explain` builds the ray tree with one.
///
/// Calls nest: `begin_ray`, then for a ray that hits `hit`, `ambient`, one `light` per
/// light, the children (each a nested `begin_ray` … `end_ray`) or `cut_off`, then `end_ray`.
pub trait Recorder {
    /// A ray of `kind` at `depth` starts; its radiance will be scaled by `weight` in its
    /// parent (1 for the root).
    #[inline(always)]
    fn begin_ray(&mut self, _kind: RayKind, _depth: u32, _ray: &Ray, _weight: f32) {}
    /// The ray hit `hit`, from outside (`entering`) or inside, carrying `media`; the
    /// surface colour there is `color`.
    #[inline(always)]
    fn hit(
        &mut self,
        _hit: &SurfaceInteraction,
        _entering: bool,
        _media: &MediumStack,
        _color: Color,
    ) {
    }
    /// The ambient term `k_a·O·I_a`.
    #[inline(always)]
    fn ambient(&mut self, _term: Color) {}
    /// Light number `index` at the current hit.
    #[inline(always)]
    fn light(&mut self, _index: usize, _event: LightEvent<'_>) {}
    /// A child of `kind` and `weight` was not traced: it would be deeper than `max_depth`.
    #[inline(always)]
    fn cut_off(&mut self, _kind: RayKind, _weight: f32) {}
    /// The ray begun last ends with radiance `total`.
    #[inline(always)]
    fn end_ray(&mut self, _total: Color) {}
}

/// The renderer's recorder: does nothing.
impl Recorder for () {}

/// The Whitted integrator over one scene.
pub struct Whitted<'a> {
    pub scene: &'a Scene,
}

impl<'a> Whitted<'a> {
    pub fn new(scene: &'a Scene) -> Self {
        Self { scene }
    }

    /// Radiance along `ray` at recursion `depth`.
    #[inline]
    pub fn trace(&self, ray: &Ray, depth: u32, media: &MediumStack, stats: &mut RayStats) -> Color {
        self.trace_with(ray, depth, media, stats, &mut ())
    }

    /// [`Whitted::trace`], telling `recorder` every step; `ray` is recorded as primary.
    #[inline]
    pub fn trace_with<R: Recorder>(
        &self,
        ray: &Ray,
        depth: u32,
        media: &MediumStack,
        stats: &mut RayStats,
        recorder: &mut R,
    ) -> Color {
        self.trace_ray(RayKind::Primary, 1.0, ray, depth, media, stats, recorder)
    }

    #[allow(clippy::too_many_arguments)] // kind and weight only feed the recorder
    fn trace_ray<R: Recorder>(
        &self,
        kind: RayKind,
        weight: f32,
        ray: &Ray,
        depth: u32,
        media: &MediumStack,
        stats: &mut RayStats,
        rec: &mut R,
    ) -> Color {
        let scene = self.scene;
        rec.begin_ray(kind, depth, ray, weight);
        let color = if depth > scene.settings.max_depth {
            Color::ZERO
        } else {
            match scene.intersect(ray, f32::INFINITY, &mut stats.traversal) {
                None => scene.settings.background,
                Some(hit) => self.shade(ray, &hit, depth, media, stats, rec),
            }
        };
        rec.end_ray(color);
        color
    }

    fn shade<R: Recorder>(
        &self,
        ray: &Ray,
        hit: &SurfaceInteraction,
        depth: u32,
        media: &MediumStack,
        stats: &mut RayStats,
        rec: &mut R,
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
        let o = m.surface_color(hit);
        rec.hit(hit, entering, media, o);
        let v = -ray.dir;
        let mut color = o * scene.settings.ambient * m.ambient;
        rec.ambient(color);

        let p_out = offset_origin(hit.shadow_point, n_geo, scene.spawn_scale());
        for (index, light) in scene.lights.iter().enumerate() {
            let Some(ls) = light.sample(hit.point) else {
                rec.light(index, LightEvent::AtLight);
                continue;
            };
            // A light behind the geometric surface would only reach it through the solid.
            if n_geo.dot(ls.dir) <= 0.0 || n_shade.dot(ls.dir) <= 0.0 {
                rec.light(index, LightEvent::Behind(ls));
                continue;
            }
            stats.shadow += 1;
            let shadow = Ray {
                origin: p_out,
                dir: ls.dir,
                time: ray.time,
            };
            if scene.occluded(&shadow, ls.distance, &mut stats.traversal) {
                let event = LightEvent::Blocked {
                    light: ls,
                    ray: &shadow,
                };
                rec.light(index, event);
                continue;
            }
            let terms = phong_light(m, o, n_shade, ls.dir, v, ls.intensity);
            color += terms.total();
            let event = LightEvent::Lit {
                light: ls,
                ray: &shadow,
                terms,
            };
            rec.light(index, event);
        }

        let mut k_r = m.reflection;
        let mut reflected = RayKind::Reflected;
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
                    let (kind, k_t) = (RayKind::Refracted, m.transmission);
                    color += k_t * self.trace_ray(kind, k_t, &next, depth + 1, &inner, stats, rec);
                }
                Some(_) => rec.cut_off(RayKind::Refracted, m.transmission), // black
                None => {
                    k_r += m.transmission; // total internal reflection
                    reflected = RayKind::TotalInternalReflection;
                }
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
            color += k_r * self.trace_ray(reflected, k_r, &next, depth + 1, media, stats, rec);
        } else if k_r > 0.0 {
            rec.cut_off(reflected, k_r);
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
