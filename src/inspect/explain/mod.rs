//! Inspection — the ray tree of one pixel, as the lecture draws it: each node adds its
//! Phong term and its children weighted by `k_s` and `k_t`, up to the pixel's colour.
//!
//! The tree is not recomputed here: [`TreeRecorder`] is a [`Recorder`] that the
//! integrator calls from inside its own recursion ([`Whitted::trace_with`]), so every
//! number in a tree is one the renderer computed. The root's total is, bit for bit, the
//! pixel [`crate::render::renderer::render_pixel`] returns at `samples = 1`.
//!
//! Output formats, one file each: [`to_text`] (an indented tree, `text.rs`), [`to_json`]
//! (schema in `docs/explain.md`, `json.rs`), [`to_dot`] (Graphviz, `dot.rs`) and
//! [`to_svg`] (the rays over a small render, `svg.rs`).

use crate::accel::{AccelKind, TraversalStats};
use crate::camera::Camera;
use crate::interaction::SurfaceInteraction;
use crate::io::ImageFormat;
use crate::math::{Color, Ray, Vec3};
use crate::render::{LightEvent, MediumStack, RayKind, RayStats, Recorder, Whitted};
use crate::sampling::Image;
use crate::scene::Scene;
use crate::shading::{LightSample, PhongTerms};
use serde_json::{Value, json};
use std::fmt::Write as _;

mod dot;
mod json;
mod svg;
mod text;

pub use dot::to_dot;
pub use json::to_json;
pub use svg::to_svg;
pub use text::to_text;

/// Version of the JSON layout ([`to_json`]); bumped on any incompatible change.
pub const JSON_VERSION: u32 = 1;

/// Why a pixel cannot be explained.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ExplainError {
    #[error("pixel ({x}, {y}) is outside the {width}x{height} image")]
    PixelOutside {
        x: u32,
        y: u32,
        width: u32,
        height: u32,
    },
}

/// The ray tree of one pixel and the settings it was traced with.
#[derive(Clone, Debug, PartialEq)]
pub struct Explanation {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
    pub max_depth: u32,
    pub accel: AccelKind,
    pub root: RayNode,
    /// The rays and intersection tests the tree cost (as the renderer counts them).
    pub stats: RayStats,
}

impl Explanation {
    /// The pixel's colour: the root's total.
    pub fn color(&self) -> Color {
        self.root.total
    }
}

/// One traced ray (shadow rays are kept in [`RayNode::lights`], not as nodes).
#[derive(Clone, Debug, PartialEq)]
pub struct RayNode {
    pub kind: RayKind,
    /// 0 for the primary ray.
    pub depth: u32,
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
    /// The factor the parent multiplies this ray's total by (`k_s`, `k_t`, `k_s + k_t`
    /// after total internal reflection; 1 for the root).
    pub weight: f32,
    /// `None`: the ray missed everything and returns the background.
    pub hit: Option<HitRecord>,
    /// `k_a·O·I_a` (zero for a miss).
    pub ambient: Color,
    /// The material's emission (zero for most materials and for a miss).
    pub emission: Color,
    /// One entry per scene light, in scene order (empty for a miss).
    pub lights: Vec<LightRecord>,
    /// Traced children in the order the integrator adds them (refracted, then reflected).
    pub children: Vec<RayNode>,
    /// Children not traced: they would be deeper than `max_depth`, or too faint to
    /// matter (`render::integrator::MIN_RAY_WEIGHT`, `MAX_TREE_RAYS`).
    pub cut_off: Vec<CutOff>,
    /// The radiance this ray returns: `I_Phong + Σ weight·child.total`, times
    /// [`RayNode::absorbed`] when set.
    pub total: Color,
    /// The Beer–Lambert transmittance of the ray's path inside an absorbing object, when
    /// it travelled in one.
    pub absorbed: Option<Color>,
    /// The visible area light (its number among all lights) the ray met before any
    /// object: `total` is its colour (JSON: `light_seen`, present only then).
    pub light_seen: Option<usize>,
}

/// What a ray hit.
#[derive(Clone, Debug, PartialEq)]
pub struct HitRecord {
    pub t: f32,
    pub point: Vec3,
    /// Geometric normal, pointing out of the solid (not turned towards the ray).
    pub normal: Vec3,
    pub shading_normal: Vec3,
    /// The ray meets the outside of the surface.
    pub entering: bool,
    pub primitive: u32,
    pub object: u32,
    pub object_name: Option<String>,
    /// The scene-file name of the shape (`sphere`, `box`, …).
    pub shape: &'static str,
    pub material: u32,
    /// The surface colour `O` at the hit (after the material's pattern).
    pub surface_color: Color,
    /// Index of refraction on the side the ray comes from, and on the far side, as the
    /// integrator's medium stack gives them.
    pub ior_from: f32,
    pub ior_to: f32,
}

/// Whether a light lights the point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The shadow ray reached the light.
    Visible,
    /// The shadow ray hit something first.
    Blocked,
    /// The light is behind the surface: no shadow ray is cast.
    Behind,
    /// The point is at the light itself.
    AtLight,
}

impl Verdict {
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Visible => "visible",
            Verdict::Blocked => "blocked",
            Verdict::Behind => "behind",
            Verdict::AtLight => "at-light",
        }
    }
}

/// One light at one hit.
#[derive(Clone, Debug, PartialEq)]
pub struct LightRecord {
    /// Index into the scene's lights.
    pub light: usize,
    pub verdict: Verdict,
    /// Direction, distance and intensity `I_L` of the light seen from the point.
    pub sample: Option<LightSample>,
    /// The shadow ray, when one was cast (visible or blocked).
    pub shadow_ray: Option<ShadowRay>,
    /// Diffuse and specular terms; zero unless visible.
    pub terms: PhongTerms,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ShadowRay {
    pub origin: Vec3,
    pub dir: Vec3,
    /// Its extent: the distance to the light.
    pub distance: f32,
    /// The closest thing in the way, for a blocked light.
    pub blocker: Option<Blocker>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Blocker {
    pub object: u32,
    pub object_name: Option<String>,
    pub shape: &'static str,
    pub material: u32,
    /// Where along the shadow ray.
    pub t: f32,
}

/// A child the depth limit stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CutOff {
    pub kind: RayKind,
    pub weight: f32,
}

impl RayNode {
    /// `I_Phong`: ambient plus the visible lights' terms, summed in the integrator's order.
    pub fn phong(&self) -> Color {
        self.lights
            .iter()
            .filter(|l| l.verdict == Verdict::Visible)
            .fold(
                if self.emission == Color::ZERO {
                    self.ambient
                } else {
                    self.ambient + self.emission
                },
                |c, l| c + l.terms.total(),
            )
    }

    /// `weight · total`: what this ray adds to its parent.
    pub fn contribution(&self) -> Color {
        self.weight * self.total
    }

    /// Traced rays in this subtree (shadow rays not counted).
    pub fn count(&self) -> usize {
        1 + self.children.iter().map(RayNode::count).sum::<usize>()
    }

    /// Shadow rays cast in this subtree.
    pub fn shadow_rays(&self) -> usize {
        let own = self
            .lights
            .iter()
            .filter(|l| l.shadow_ray.is_some())
            .count();
        own + self
            .children
            .iter()
            .map(RayNode::shadow_rays)
            .sum::<usize>()
    }

    /// The deepest depth in this subtree.
    pub fn deepest(&self) -> u32 {
        self.children
            .iter()
            .map(RayNode::deepest)
            .fold(self.depth, u32::max)
    }

    /// Every node of the subtree, parents before children.
    pub fn walk(&self) -> Vec<&RayNode> {
        let mut out = vec![self];
        let mut k = 0;
        while k < out.len() {
            out.extend(out[k].children.iter());
            k += 1;
        }
        out
    }

    fn new(kind: RayKind, depth: u32, ray: &Ray, weight: f32) -> Self {
        RayNode {
            kind,
            depth,
            origin: ray.origin,
            dir: ray.dir,
            weight,
            hit: None,
            ambient: Color::ZERO,
            emission: Color::ZERO,
            lights: Vec::new(),
            children: Vec::new(),
            cut_off: Vec::new(),
            total: Color::ZERO,
            absorbed: None,
            light_seen: None,
        }
    }
}

/// The [`Recorder`] that builds a [`RayNode`] tree. It allocates per node, which is why
/// the renderer uses `()` instead.
pub struct TreeRecorder<'s> {
    scene: &'s Scene,
    /// The open rays, root first.
    open: Vec<RayNode>,
    root: Option<RayNode>,
}

impl<'s> TreeRecorder<'s> {
    pub fn new(scene: &'s Scene) -> Self {
        Self {
            scene,
            open: Vec::new(),
            root: None,
        }
    }

    /// The finished tree, once the traced ray has ended.
    pub fn into_tree(self) -> Option<RayNode> {
        self.root
    }

    fn current(&mut self) -> Option<&mut RayNode> {
        self.open.last_mut()
    }

    fn names(&self, object: u32) -> Option<String> {
        self.scene
            .object_names
            .get(object as usize)
            .cloned()
            .flatten()
    }
}

impl Recorder for TreeRecorder<'_> {
    fn begin_ray(&mut self, kind: RayKind, depth: u32, ray: &Ray, weight: f32) {
        self.open.push(RayNode::new(kind, depth, ray, weight));
    }

    fn hit(&mut self, hit: &SurfaceInteraction, entering: bool, media: &MediumStack, color: Color) {
        let scene = self.scene;
        let prim = &scene.primitives[hit.primitive as usize];
        let ior = scene.materials[prim.material as usize].ior;
        // The same call the integrator makes before refracting, so the indices shown are
        // the ones it uses.
        let (ior_from, ior_to, _) = media.cross(prim.object, ior, entering);
        let record = HitRecord {
            t: hit.t,
            point: hit.point,
            normal: hit.normal,
            shading_normal: hit.shading_normal,
            entering,
            primitive: hit.primitive,
            object: prim.object,
            object_name: self.names(prim.object),
            shape: prim.shape.kind(),
            material: prim.material,
            surface_color: color,
            ior_from,
            ior_to,
        };
        if let Some(node) = self.current() {
            node.hit = Some(record);
        }
    }

    fn ambient(&mut self, term: Color) {
        if let Some(node) = self.current() {
            node.ambient = term;
        }
    }

    fn emission(&mut self, term: Color) {
        if let Some(node) = self.current() {
            node.emission = term;
        }
    }

    fn light(&mut self, index: usize, event: LightEvent<'_>) {
        let (verdict, sample, shadow_ray, terms) = match event {
            LightEvent::AtLight => (Verdict::AtLight, None, None, PhongTerms::default()),
            LightEvent::Behind(ls) => (Verdict::Behind, Some(ls), None, PhongTerms::default()),
            LightEvent::Blocked { light, ray } => {
                // The renderer only asks whether something is in the way; name it by
                // re-querying the closest hit over the same extent, off the books.
                let mut scratch = TraversalStats::default();
                let blocker = self
                    .scene
                    .intersect(ray, light.distance, &mut scratch)
                    .map(|b| {
                        let prim = &self.scene.primitives[b.primitive as usize];
                        Blocker {
                            object: prim.object,
                            object_name: self.names(prim.object),
                            shape: prim.shape.kind(),
                            material: prim.material,
                            t: b.t,
                        }
                    });
                let shadow = ShadowRay {
                    origin: ray.origin,
                    dir: ray.dir,
                    distance: light.distance,
                    blocker,
                };
                let none = PhongTerms::default();
                (Verdict::Blocked, Some(light), Some(shadow), none)
            }
            LightEvent::Lit { light, ray, terms } => {
                let shadow = ShadowRay {
                    origin: ray.origin,
                    dir: ray.dir,
                    distance: light.distance,
                    blocker: None,
                };
                (Verdict::Visible, Some(light), Some(shadow), terms)
            }
        };
        if let Some(node) = self.current() {
            node.lights.push(LightRecord {
                light: index,
                verdict,
                sample,
                shadow_ray,
                terms,
            });
        }
    }

    fn cut_off(&mut self, kind: RayKind, weight: f32) {
        if let Some(node) = self.current() {
            node.cut_off.push(CutOff { kind, weight });
        }
    }

    fn light_seen(&mut self, index: usize, _color: Color) {
        if let Some(node) = self.current() {
            node.light_seen = Some(index);
        }
    }

    fn absorbed(&mut self, transmittance: Color) {
        if let Some(node) = self.current() {
            node.absorbed = Some(transmittance);
        }
    }

    fn end_ray(&mut self, total: Color) {
        let Some(mut node) = self.open.pop() else {
            return;
        };
        node.total = total;
        match self.open.last_mut() {
            Some(parent) => parent.children.push(node),
            None => self.root = Some(node),
        }
    }
}

/// The primary ray of pixel `(x, y)` at its single sample, placed by the renderer's own
/// sampler (the pixel centre; with a lens or a shutter, the renderer's lens point and time).
pub fn centre_ray(scene: &Scene, x: u32, y: u32) -> Ray {
    let mut ray = scene.camera.ray(x, y, 0.5, 0.5);
    crate::render::renderer::for_each_primary_ray(scene, x, y, 1, |r| ray = *r);
    ray
}

/// Traces pixel `(x, y)`'s centre sample through the renderer's integrator and keeps
/// its ray tree.
pub fn explain_pixel(scene: &Scene, x: u32, y: u32) -> Result<Explanation, ExplainError> {
    let s = &scene.settings;
    if x >= s.width || y >= s.height {
        return Err(ExplainError::PixelOutside {
            x,
            y,
            width: s.width,
            height: s.height,
        });
    }
    let ray = centre_ray(scene, x, y);
    let mut stats = RayStats {
        primary: 1,
        ..RayStats::default()
    };
    let mut recorder = TreeRecorder::new(scene);
    let color =
        Whitted::new(scene).trace_with(&ray, 0, &MediumStack::default(), &mut stats, &mut recorder);
    // trace_with always opens and closes the root; the fallback only guards the type.
    let root = recorder.into_tree().unwrap_or_else(|| {
        let mut node = RayNode::new(RayKind::Primary, 0, &ray, 1.0);
        node.total = color;
        node
    });
    debug_assert_eq!(root.total, color);
    Ok(Explanation {
        x,
        y,
        width: s.width,
        height: s.height,
        max_depth: s.max_depth,
        accel: scene.accel().kind(),
        root,
        stats,
    })
}

// Labels shared by the formats.

fn v3(v: Vec3) -> String {
    format!("({:.4}, {:.4}, {:.4})", v.x, v.y, v.z)
}

fn object_label(name: &Option<String>, object: u32) -> String {
    match name {
        Some(n) => format!("\"{n}\" (object {object}"),
        None => format!("object {object} ("),
    }
}

fn hit_label(h: &HitRecord) -> String {
    let o = object_label(&h.object_name, h.object);
    let sep = if h.object_name.is_some() { ", " } else { "" };
    format!("{o}{sep}{}, material {})", h.shape, h.material)
}

fn blocker_label(b: &Blocker) -> String {
    let o = object_label(&b.object_name, b.object);
    let sep = if b.object_name.is_some() { ", " } else { "" };
    format!(
        "{o}{sep}{}, material {}) at t = {:.4}",
        b.shape, b.material, b.t
    )
}

/// The lecture's symbol for what a child adds: `k_s·I_r`, `k_t·I_t`.
fn term_symbol(kind: RayKind) -> &'static str {
    match kind {
        RayKind::Refracted => "k_t·I_t",
        RayKind::TotalInternalReflection => "(k_s+k_t)·I_r",
        _ => "k_s·I_r",
    }
}

fn rgb(c: Color) -> String {
    format!("({:.3}, {:.3}, {:.3})", c.x, c.y, c.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_user_names() {
        assert_eq!(dot::dot_escape("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
        assert_eq!(
            svg::xml_escape("<a & 'b'>"),
            "&lt;a &amp; &apos;b&apos;&gt;"
        );
    }
}
