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
//!   ray that hits nothing returns the background;
//! - a secondary ray whose weight in the pixel (the product of the `k_s`/`k_t` factors from
//!   the camera down to it) is below [`MIN_RAY_WEIGHT`] is not traced, and one camera
//!   sample traces at most [`MAX_TREE_RAYS`] secondary rays: the ray tree of two facing
//!   glass surfaces grows as 2^depth, and this keeps any legal `max_depth` finite;
//! - a ray that meets a `visible` area light before any object sees the light's colour;
//! - what a camera ray returns is finite: see [`finite_radiance`].

use super::RayStats;
use crate::interaction::SurfaceInteraction;
use crate::math::{Color, Ray, Rng, Vec3, offset_origin};
use crate::scene::Scene;
use crate::shading::{FresnelMode, LightSample, PhongTerms, optics, phong_light};

/// The smallest weight in its pixel a secondary ray is traced with: 2^-13. A ray carrying
/// radiance at most 1 behind a smaller weight changes the pixel by less than 1.22e-4, under
/// half of the smallest 8-bit sRGB step (1/(255·12.92) = 3.0e-4 near black); float
/// outputs change by at most this fraction of the radiance behind the ray.
pub const MIN_RAY_WEIGHT: f32 = 1.0 / 8192.0;

/// Most secondary rays (reflected and refracted) one camera sample traces, depth first
/// with the refracted child before the reflected one; rays past the budget are not traced.
/// Only surfaces whose `reflection + transmission` exceeds 1 (they add light) come near
/// it: elsewhere [`MIN_RAY_WEIGHT`] leaves far fewer rays.
pub const MAX_TREE_RAYS: u32 = 1 << 12;

/// The largest radiance a camera ray returns, per channel: extreme but legal inputs (a
/// light of colour 3e38, an MTL `Kd` of 3e38) would otherwise overflow to infinity.
pub const MAX_RADIANCE: f32 = 1e20;

/// A camera ray's radiance made safe to average and to write: NaN channels (from
/// arithmetic on extreme inputs) become 0, the rest are clamped to `[0, MAX_RADIANCE]`.
#[inline]
pub fn finite_radiance(c: Color) -> Color {
    let f = |v: f32| {
        if v.is_nan() {
            0.0
        } else {
            v.clamp(0.0, MAX_RADIANCE)
        }
    };
    Color::new(f(c.x), f(c.y), f(c.z))
}

/// What one camera sample's ray tree may still spend: see [`MIN_RAY_WEIGHT`] and
/// [`MAX_TREE_RAYS`].
struct TreeBudget {
    rays_left: u32,
}

impl TreeBudget {
    /// Whether a child whose weight in the pixel is `weight` is traced (and spends one ray).
    #[inline]
    fn admit(&mut self, weight: f32) -> bool {
        if weight >= MIN_RAY_WEIGHT && self.rays_left > 0 {
            self.rays_left -= 1;
            true
        } else {
            false
        }
    }
}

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

    /// The object the ray travels in (the innermost entered), if any.
    pub fn innermost(&self) -> Option<u32> {
        (self.len > 0).then(|| self.entries[self.len as usize - 1].0)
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
/// (the renderer uses it); `inspect::explain` builds the ray tree with one.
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
    /// The material's own emission, when it has one (after `ambient`).
    #[inline(always)]
    fn emission(&mut self, _term: Color) {}
    /// Light number `index` at the current hit.
    #[inline(always)]
    fn light(&mut self, _index: usize, _event: LightEvent<'_>) {}
    /// A child of `kind` and `weight` was not traced: it would be deeper than `max_depth`,
    /// or its weight in the pixel is below [`MIN_RAY_WEIGHT`], or the sample's
    /// [`MAX_TREE_RAYS`] are spent.
    #[inline(always)]
    fn cut_off(&mut self, _kind: RayKind, _weight: f32) {}
    /// The ray begun last travelled inside an absorbing object: its radiance is
    /// `transmittance ·` (its Phong term and children), the Beer–Lambert factor of its
    /// length. Called just before `end_ray`, only when the factor is not 1.
    #[inline(always)]
    fn absorbed(&mut self, _transmittance: Color) {}
    /// The ray begun last meets visible area light number `index` (numbered after the
    /// point lights) before any object, and sees its colour `color`.
    #[inline(always)]
    fn light_seen(&mut self, _index: usize, _color: Color) {}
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
        let mut budget = TreeBudget {
            rays_left: MAX_TREE_RAYS,
        };
        let path = PathWeight {
            local: 1.0,
            in_pixel: 1.0,
        };
        let c = self.trace_ray(
            RayKind::Primary,
            path,
            ray,
            depth,
            media,
            stats,
            &mut budget,
            recorder,
        );
        finite_radiance(c)
    }

    #[allow(clippy::too_many_arguments)] // kind and weight only feed the recorder
    fn trace_ray<R: Recorder>(
        &self,
        kind: RayKind,
        weight: PathWeight,
        ray: &Ray,
        depth: u32,
        media: &MediumStack,
        stats: &mut RayStats,
        budget: &mut TreeBudget,
        rec: &mut R,
    ) -> Color {
        let scene = self.scene;
        rec.begin_ray(kind, depth, ray, weight.local);
        let color = if depth > scene.settings.max_depth {
            Color::ZERO
        } else {
            let hit = scene.intersect(ray, f32::INFINITY, &mut stats.traversal);
            let t_hit = hit.as_ref().map_or(f32::INFINITY, |h| h.t);
            match (scene.light_seen(ray, t_hit), hit) {
                (Some((k, c, t)), _) => {
                    rec.light_seen(scene.lights.len() + k, c);
                    self.absorb(c, media, t, rec)
                }
                (None, None) => self.absorb(scene.settings.background, media, f32::INFINITY, rec),
                (None, Some(hit)) => {
                    let c =
                        self.shade(ray, &hit, depth, weight.in_pixel, media, stats, budget, rec);
                    self.absorb(c, media, hit.t, rec)
                }
            }
        };
        rec.end_ray(color);
        color
    }

    /// Beer–Lambert over `distance` in the medium the ray travels in (if it absorbs).
    #[inline]
    fn absorb<R: Recorder>(
        &self,
        c: Color,
        media: &MediumStack,
        distance: f32,
        rec: &mut R,
    ) -> Color {
        let Some(sigma) = media.innermost().and_then(|o| self.scene.absorption_of(o)) else {
            return c;
        };
        let t = transmittance(sigma, distance);
        rec.absorbed(t);
        c * t
    }

    /// Whether the shadow ray reaches the light (`Some` with what arrives of it: 1 with
    /// opaque shadows, the product of the crossed surfaces' `k_t` and of Beer–Lambert
    /// inside them with `transparent_shadows`).
    #[inline]
    pub(crate) fn shadow(
        &self,
        shadow: &Ray,
        distance: f32,
        stats: &mut RayStats,
    ) -> Option<Color> {
        let scene = self.scene;
        if !scene.settings.transparent_shadows {
            return (!scene.occluded(shadow, distance, &mut stats.traversal)).then_some(Color::ONE);
        }
        let mut through = Color::ONE;
        let mut ray = *shadow;
        let mut left = distance;
        let mut travelled = 0.0f32;
        // Where the ray entered each transparent object it is in (object, distance).
        let mut inside: Vec<(u32, f32)> = Vec::new();
        for _ in 0..64 {
            let Some(hit) = scene.intersect(&ray, left, &mut stats.traversal) else {
                return Some(through);
            };
            let prim = &scene.primitives[hit.primitive as usize];
            let m = &scene.materials[prim.material as usize];
            if !m.is_transparent() {
                return None;
            }
            let entering = ray.dir.dot(hit.normal) < 0.0;
            let k_t = match m.fresnel {
                FresnelMode::Off => m.transmission,
                mode => {
                    let (n1, n2) = if entering { (1.0, m.ior) } else { (m.ior, 1.0) };
                    let cos = ray.dir.dot(hit.normal).abs();
                    m.transmission * (1.0 - fresnel(mode, cos, n1, n2))
                }
            };
            through *= k_t;
            travelled += hit.t;
            if entering {
                inside.push((prim.object, travelled));
            } else {
                let from = match inside.iter().rposition(|e| e.0 == prim.object) {
                    Some(k) => inside.remove(k).1,
                    None => 0.0, // the shadow ray started inside
                };
                if let Some(sigma) = scene.absorption_of(prim.object) {
                    through *= transmittance(sigma, travelled - from);
                }
            }
            if through.max_element() <= 0.0 {
                return None;
            }
            let n_out = if entering { -hit.normal } else { hit.normal };
            ray.origin = offset_origin(hit.point, n_out, scene.spawn_scale());
            left -= hit.t;
        }
        None
    }

    #[allow(clippy::too_many_arguments)]
    fn shade<R: Recorder>(
        &self,
        ray: &Ray,
        hit: &SurfaceInteraction,
        depth: u32,
        in_pixel: f32,
        media: &MediumStack,
        stats: &mut RayStats,
        budget: &mut TreeBudget,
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
        if m.emission != Color::ZERO {
            color += m.emission;
            rec.emission(m.emission);
        }

        let p_out = offset_origin(hit.shadow_point, n_geo, scene.spawn_scale());
        let mut light = |index: usize, sample: Option<LightSample>, color: &mut Color| {
            let Some(ls) = sample else {
                rec.light(index, LightEvent::AtLight);
                return;
            };
            // A light behind the geometric surface would only reach it through the solid.
            if n_geo.dot(ls.dir) <= 0.0 || n_shade.dot(ls.dir) <= 0.0 {
                rec.light(index, LightEvent::Behind(ls));
                return;
            }
            stats.shadow += 1;
            let shadow = Ray {
                origin: p_out,
                dir: ls.dir,
                time: ray.time,
            };
            let Some(through) = self.shadow(&shadow, ls.distance, stats) else {
                let event = LightEvent::Blocked {
                    light: ls,
                    ray: &shadow,
                };
                rec.light(index, event);
                return;
            };
            let mut ls = ls;
            if through != Color::ONE {
                ls.intensity *= through;
            }
            let terms = phong_light(m, o, n_shade, ls.dir, v, ls.intensity);
            *color += terms.total();
            let event = LightEvent::Lit {
                light: ls,
                ray: &shadow,
                terms,
            };
            rec.light(index, event);
        };
        for (index, l) in scene.lights.iter().enumerate() {
            light(index, l.sample(hit.point), &mut color);
        }
        if !scene.extended_lights.is_empty() {
            let first = scene.lights.len();
            // Jitter within each light's strata, seeded by the ray: the same point gets the
            // same shadow rays however it is reached (render, explain, AOVs).
            let mut rng = Rng::new(ray_hash(ray));
            for (k, l) in scene.extended_lights.iter().enumerate() {
                for s in 0..l.samples() {
                    let jitter = (rng.next_f32(), rng.next_f32());
                    light(first + k, l.sample(hit.point, s, jitter), &mut color);
                }
            }
        }

        let mut k_r = m.reflection;
        let mut reflected = RayKind::Reflected;
        if m.fresnel != FresnelMode::Off && m.transmission <= 0.0 {
            // An opaque dielectric: only its reflectance changes with the angle.
            let n1 = media.current_ior();
            k_r = fresnel(m.fresnel, -ray.dir.dot(n_shade), n1, m.ior);
        }
        if m.transmission > 0.0 {
            let (n1, n2, inner) = media.cross(prim.object, m.ior, entering);
            let normal = n_geo_or_shade(n_shade, n_geo, ray.dir);
            let mut k_t = m.transmission;
            if m.fresnel != FresnelMode::Off {
                let f = fresnel(m.fresnel, -ray.dir.dot(normal), n1, n2);
                k_r = f;
                k_t = m.transmission * (1.0 - f);
            }
            match optics::refract(ray.dir, normal, n1 / n2) {
                Some(dir) if depth < scene.settings.max_depth && budget.admit(in_pixel * k_t) => {
                    stats.refracted += 1;
                    let next = Ray {
                        origin: offset_origin(hit.point, -n_geo, scene.spawn_scale()),
                        dir,
                        time: ray.time,
                    };
                    let kind = RayKind::Refracted;
                    let w = PathWeight::child(in_pixel, k_t);
                    let c = self.trace_ray(kind, w, &next, depth + 1, &inner, stats, budget, rec);
                    color += k_t * c;
                }
                Some(_) => rec.cut_off(RayKind::Refracted, k_t), // black
                None => {
                    k_r += k_t; // total internal reflection
                    reflected = RayKind::TotalInternalReflection;
                }
            }
        }
        if k_r > 0.0 && depth < scene.settings.max_depth && budget.admit(in_pixel * k_r) {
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
            let w = PathWeight::child(in_pixel, k_r);
            let c = self.trace_ray(reflected, w, &next, depth + 1, media, stats, budget, rec);
            color += k_r * c;
        } else if k_r > 0.0 {
            rec.cut_off(reflected, k_r);
        }
        color
    }
}

/// A ray's weight in its parent (`local`, what the recorder sees) and in the pixel (the
/// product of the local weights from the camera down).
#[derive(Clone, Copy)]
struct PathWeight {
    local: f32,
    in_pixel: f32,
}

impl PathWeight {
    fn child(parent_in_pixel: f32, local: f32) -> Self {
        Self {
            local,
            in_pixel: parent_in_pixel * local,
        }
    }
}

/// `exp(−σ·d)` per channel (1 where σ is 0, even over an infinite distance).
#[inline]
pub(crate) fn transmittance(sigma: Color, d: f32) -> Color {
    let f = |s: f32| if s > 0.0 { (-s * d).exp() } else { 1.0 };
    Color::new(f(sigma.x), f(sigma.y), f(sigma.z))
}

/// Reflectance by `mode` (not `Off`).
#[inline]
pub(crate) fn fresnel(mode: FresnelMode, cos_i: f32, n1: f32, n2: f32) -> f32 {
    match mode {
        FresnelMode::Schlick => optics::fresnel_schlick(cos_i, n1, n2),
        _ => optics::fresnel_dielectric(cos_i, n1, n2),
    }
}

/// A seed from a ray's bits: shading points reached by the same ray draw the same
/// light samples.
#[inline]
pub(crate) fn ray_hash(ray: &Ray) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for v in [
        ray.origin.x,
        ray.origin.y,
        ray.origin.z,
        ray.dir.x,
        ray.dir.y,
        ray.dir.z,
        ray.time,
    ] {
        h = (h ^ v.to_bits() as u64).wrapping_mul(0x0000_0100_0000_01b3);
        h ^= h >> 29;
    }
    h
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
    fn radiance_is_finite_and_not_negative() {
        let c = finite_radiance(Color::new(f32::NAN, f32::INFINITY, -2.0));
        assert_eq!(c, Color::new(0.0, MAX_RADIANCE, 0.0));
        assert_eq!(finite_radiance(Color::splat(0.25)), Color::splat(0.25));
    }

    #[test]
    fn the_tree_budget_admits_by_weight_then_by_count() {
        let mut b = TreeBudget { rays_left: 2 };
        assert!(!b.admit(MIN_RAY_WEIGHT * 0.99));
        assert_eq!(b.rays_left, 2, "a refused faint ray spends nothing");
        assert!(b.admit(MIN_RAY_WEIGHT));
        assert!(b.admit(1.0));
        assert!(!b.admit(1.0));
    }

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
