//! Inspection — the ray tree of one pixel, as the lecture draws it: each node adds its
//! Phong term and its children weighted by `k_s` and `k_t`, up to the pixel's colour.
//!
//! The tree is not recomputed here: [`TreeRecorder`] is a [`Recorder`] that the
//! integrator calls from inside its own recursion ([`Whitted::trace_with`]), so every
//! number in a tree is one the renderer computed. The root's total is, bit for bit, the
//! pixel [`super::renderer::render_pixel`] returns at `samples = 1`.
//!
//! Output formats: [`to_text`] (an indented tree), [`to_json`] (schema in
//! `docs/explain.md`), [`to_dot`] (Graphviz) and [`to_svg`] (the rays over a small render).

use super::integrator::{LightEvent, MediumStack, RayKind, Recorder, Whitted};
use super::{Image, RayStats};
use crate::accel::{AccelKind, TraversalStats};
use crate::camera::Camera;
use crate::geometry::SurfaceInteraction;
use crate::io::ImageFormat;
use crate::math::{Color, Ray, Vec3};
use crate::scene::Scene;
use crate::shading::{LightSample, PhongTerms};
use serde_json::{Value, json};
use std::fmt::Write as _;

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
    /// One entry per scene light, in scene order (empty for a miss).
    pub lights: Vec<LightRecord>,
    /// Traced children in the order the integrator adds them (refracted, then reflected).
    pub children: Vec<RayNode>,
    /// Children not traced because they would be deeper than `max_depth`.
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
            .fold(self.ambient, |c, l| c + l.terms.total())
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
    super::renderer::for_each_primary_ray(scene, x, y, 1, |r| ray = *r);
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

// ---------------------------------------------------------------------------------------
// Text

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

fn node_lines(n: &RayNode, max_depth: u32) -> Vec<String> {
    let mut l = Vec::new();
    let weight = if n.kind == RayKind::Primary {
        String::new()
    } else {
        format!(", weight {:.4}", n.weight)
    };
    l.push(format!("{} ray, depth {}{weight}", n.kind.name(), n.depth));
    l.push(format!(
        "  origin {}  direction {}",
        v3(n.origin),
        v3(n.dir)
    ));
    let Some(h) = &n.hit else {
        if n.depth > max_depth {
            l.push(format!("  deeper than max depth: black {}", v3(n.total)));
        } else if let Some(k) = n.light_seen {
            l.push(format!(
                "  sees light {k} (a visible area light): {}",
                v3(n.total)
            ));
        } else {
            l.push(format!("  missed everything: background {}", v3(n.total)));
        }
        l.push(format!("  total = {}", v3(n.total)));
        return l;
    };
    let side = if h.entering { "outside" } else { "inside" };
    l.push(format!(
        "  hit {} at t = {:.4}, from {side}",
        hit_label(h),
        h.t
    ));
    let shading = if h.shading_normal != h.normal {
        format!("  shading normal {}", v3(h.shading_normal))
    } else {
        String::new()
    };
    l.push(format!(
        "  point {}  normal {}{shading}",
        v3(h.point),
        v3(h.normal)
    ));
    l.push(format!(
        "  indices of refraction {:.4} -> {:.4}   surface colour O = {}",
        h.ior_from,
        h.ior_to,
        v3(h.surface_color)
    ));
    l.push(format!("  ambient  k_a·O·I_a = {}", v3(n.ambient)));
    for r in &n.lights {
        let i = r.light;
        match (r.verdict, &r.shadow_ray) {
            (Verdict::Visible, Some(s)) => {
                l.push(format!(
                    "  light {i}: visible  shadow ray {} over {:.4}",
                    v3(s.dir),
                    s.distance
                ));
                l.push(format!(
                    "    diffuse {}  specular {}",
                    v3(r.terms.diffuse),
                    v3(r.terms.specular)
                ));
            }
            (Verdict::Blocked, Some(s)) => {
                let by = match &s.blocker {
                    Some(b) => format!("by {}", blocker_label(b)),
                    None => "(blocker not found again)".to_string(),
                };
                l.push(format!(
                    "  light {i}: blocked {by} of {:.4}; shadow ray {}",
                    s.distance,
                    v3(s.dir)
                ));
            }
            (Verdict::AtLight, _) => l.push(format!("  light {i}: the point is at the light")),
            _ => l.push(format!("  light {i}: behind the surface, no shadow ray")),
        }
    }
    l.push(format!("  I_Phong = {}", v3(n.phong())));
    if let Some(t) = n.absorbed {
        l.push(format!("  absorbed on the way: total x {}", v3(t)));
    }
    for c in &n.children {
        l.push(format!(
            "  {} = {:.4} × {} = {}   ({} ray below)",
            term_symbol(c.kind),
            c.weight,
            v3(c.total),
            v3(c.contribution()),
            c.kind.name()
        ));
    }
    for c in &n.cut_off {
        l.push(format!(
            "  {} = 0: the {} ray (weight {:.4}) would be deeper than max depth {max_depth}",
            term_symbol(c.kind),
            c.kind.name(),
            c.weight
        ));
    }
    l.push(format!("  total = {}", v3(n.total)));
    l
}

fn write_tree(out: &mut String, n: &RayNode, max_depth: u32, prefix: &str, glyphs: (&str, &str)) {
    for (k, line) in node_lines(n, max_depth).iter().enumerate() {
        let g = if k == 0 { glyphs.0 } else { glyphs.1 };
        let _ = writeln!(out, "{prefix}{g}{line}");
    }
    let child_prefix = format!("{prefix}{}", glyphs.1);
    let count = n.children.len();
    for (k, c) in n.children.iter().enumerate() {
        let last = k + 1 == count;
        let g = if last {
            ("└─ ", "   ")
        } else {
            ("├─ ", "│  ")
        };
        write_tree(out, c, max_depth, &child_prefix, g);
    }
}

/// The tree as indented text, one block of lines per ray.
pub fn to_text(e: &Explanation) -> String {
    let mut out = format!(
        "pixel ({}, {}) of {}x{} (max depth {}, accel {}): {}\n",
        e.x,
        e.y,
        e.width,
        e.height,
        e.max_depth,
        e.accel,
        v3(e.color())
    );
    write_tree(&mut out, &e.root, e.max_depth, "", ("", ""));
    let s = &e.stats;
    let _ = writeln!(
        out,
        "{} rays traced ({} reflected, {} refracted), {} shadow rays; {} primitive and {} node intersection tests",
        e.root.count(),
        s.reflected,
        s.refracted,
        s.shadow,
        s.traversal.primitive_tests,
        s.traversal.nodes
    );
    out
}

// ---------------------------------------------------------------------------------------
// JSON

fn jv(v: Vec3) -> Value {
    json!([v.x, v.y, v.z])
}

fn node_json(n: &RayNode) -> Value {
    let hit = match &n.hit {
        None => Value::Null,
        Some(h) => json!({
            "t": h.t,
            "point": jv(h.point),
            "normal": jv(h.normal),
            "shading_normal": jv(h.shading_normal),
            "entering": h.entering,
            "object": h.object,
            "object_name": h.object_name,
            "primitive": h.primitive,
            "shape": h.shape,
            "material": h.material,
            "surface_color": jv(h.surface_color),
            "ior_from": h.ior_from,
            "ior_to": h.ior_to,
        }),
    };
    let lights: Vec<Value> = n
        .lights
        .iter()
        .map(|l| {
            let shadow = match &l.shadow_ray {
                None => Value::Null,
                Some(s) => json!({
                    "origin": jv(s.origin),
                    "direction": jv(s.dir),
                    "distance": s.distance,
                    "blocker": s.blocker.as_ref().map(|b| json!({
                        "object": b.object,
                        "object_name": b.object_name,
                        "shape": b.shape,
                        "material": b.material,
                        "t": b.t,
                    })),
                }),
            };
            json!({
                "light": l.light,
                "verdict": l.verdict.name(),
                "direction": l.sample.map(|s| jv(s.dir)),
                "distance": l.sample.map(|s| s.distance),
                "intensity": l.sample.map(|s| jv(s.intensity)),
                "shadow_ray": shadow,
                "diffuse": jv(l.terms.diffuse),
                "specular": jv(l.terms.specular),
            })
        })
        .collect();
    let cut_off: Vec<Value> = n
        .cut_off
        .iter()
        .map(|c| json!({ "kind": c.kind.name(), "weight": c.weight }))
        .collect();
    let mut node = json!({
        "kind": n.kind.name(),
        "depth": n.depth,
        "weight": n.weight,
        "origin": jv(n.origin),
        "direction": jv(n.dir),
        "hit": hit,
        "ambient": jv(n.ambient),
        "lights": lights,
        "phong": jv(n.phong()),
        "children": n.children.iter().map(node_json).collect::<Vec<_>>(),
        "contribution": jv(n.contribution()),
        "cut_off": cut_off,
        "total": jv(n.total),
    });
    if let (Some(k), Some(map)) = (n.light_seen, node.as_object_mut()) {
        map.insert("light_seen".into(), json!(k));
    }
    node
}

/// The tree as JSON, in the layout `docs/explain.md` documents.
pub fn to_json(e: &Explanation) -> Value {
    let s = &e.stats;
    json!({
        "version": JSON_VERSION,
        "pixel": [e.x, e.y],
        "image": [e.width, e.height],
        "max_depth": e.max_depth,
        "accel": e.accel.name(),
        "color": jv(e.color()),
        "stats": {
            "primary": s.primary,
            "shadow": s.shadow,
            "reflected": s.reflected,
            "refracted": s.refracted,
            "primitive_tests": s.traversal.primitive_tests,
            "node_tests": s.traversal.nodes,
        },
        "tree": node_json(&e.root),
    })
}

// ---------------------------------------------------------------------------------------
// DOT

/// Escapes text for a double-quoted DOT string (names come from user scene files).
fn dot_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out
}

fn rgb(c: Color) -> String {
    format!("({:.3}, {:.3}, {:.3})", c.x, c.y, c.z)
}

fn dot_node(out: &mut String, n: &RayNode, id: &mut usize) -> usize {
    let me = *id;
    *id += 1;
    let mut label = format!("{} · depth {}", n.kind.name(), n.depth);
    match &n.hit {
        Some(h) => {
            let _ = write!(label, "\nhit {} at t = {:.3}", hit_label(h), h.t);
            let _ = write!(
                label,
                "\nI_Phong {}\ntotal {}",
                rgb(n.phong()),
                rgb(n.total)
            );
        }
        None if n.light_seen.is_some() => {
            let k = n.light_seen.unwrap_or_default();
            let _ = write!(label, "\nsees light {k} {}", rgb(n.total));
        }
        None => {
            let _ = write!(label, "\nmiss: background {}", rgb(n.total));
        }
    }
    let _ = writeln!(out, "  n{me} [label=\"{}\"];", dot_escape(&label));
    for (k, l) in n.lights.iter().enumerate() {
        let Some(s) = &l.shadow_ray else { continue };
        let text = match (&s.blocker, l.verdict) {
            (Some(b), _) => format!(
                "shadow → light {}\nblocked by {}",
                l.light,
                blocker_label(b)
            ),
            (None, Verdict::Blocked) => format!("shadow → light {}\nblocked", l.light),
            _ => format!(
                "shadow → light {}\nvisible: diffuse {} specular {}",
                l.light,
                rgb(l.terms.diffuse),
                rgb(l.terms.specular)
            ),
        };
        let colour = if l.verdict == Verdict::Visible {
            "goldenrod"
        } else {
            "firebrick"
        };
        let _ = writeln!(
            out,
            "  n{me}_l{k} [shape=note, style=dashed, color={colour}, label=\"{}\"];\n  n{me} -> n{me}_l{k} [style=dashed, color={colour}];",
            dot_escape(&text)
        );
    }
    for c in &n.children {
        let child = dot_node(out, c, id);
        let label = format!(
            "{} = {:.3} × {}",
            term_symbol(c.kind),
            c.weight,
            rgb(c.total)
        );
        let _ = writeln!(
            out,
            "  n{me} -> n{child} [label=\"{}\"];",
            dot_escape(&label)
        );
    }
    for (k, c) in n.cut_off.iter().enumerate() {
        let text = format!("{} not traced\n(max depth)", c.kind.name());
        let _ = writeln!(
            out,
            "  n{me}_c{k} [shape=plaintext, label=\"{}\"];\n  n{me} -> n{me}_c{k} [style=dotted];",
            dot_escape(&text)
        );
    }
    me
}

/// The tree as a Graphviz digraph: a box per ray, dashed notes for shadow rays, edges
/// labelled with the weighted contribution.
pub fn to_dot(e: &Explanation) -> String {
    let mut out = String::from("digraph ray_tree {\n");
    let title = format!(
        "pixel ({}, {}) of {}x{}: {}",
        e.x,
        e.y,
        e.width,
        e.height,
        rgb(e.color())
    );
    let _ = writeln!(
        out,
        "  label=\"{}\";\n  labelloc=t;\n  node [shape=box, fontname=\"monospace\", fontsize=10];\n  edge [fontname=\"monospace\", fontsize=9];",
        dot_escape(&title)
    );
    let mut id = 0;
    dot_node(&mut out, &e.root, &mut id);
    out.push_str("}\n");
    out
}

// ---------------------------------------------------------------------------------------
// SVG

/// World point → image position with the scene's camera. The camera keeps its frame
/// private; its rays through the image centre and the middle of two edges give the
/// frame back exactly (`dir / (dir·forward) − forward` is the scaled right or up axis).
struct Projector {
    eye: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    width: f32,
    height: f32,
}

impl Projector {
    fn new(camera: &Camera, width: u32, height: u32) -> Self {
        let (w, h) = (width as f32, height as f32);
        let forward = camera.ray(0, 0, w * 0.5, h * 0.5).dir;
        let at_right = camera.ray(0, 0, w, h * 0.5).dir;
        let at_top = camera.ray(0, 0, w * 0.5, 0.0).dir;
        Self {
            eye: camera.position(),
            forward,
            right: at_right / at_right.dot(forward) - forward,
            up: at_top / at_top.dot(forward) - forward,
            width: w,
            height: h,
        }
    }

    /// Camera-space depth along the view axis.
    fn depth(&self, p: Vec3) -> f32 {
        (p - self.eye).dot(self.forward)
    }

    /// Image position of a point in front of the eye (`depth > 0`).
    fn project(&self, p: Vec3) -> (f32, f32) {
        let d = p - self.eye;
        let z = d.dot(self.forward);
        let u = d.dot(self.right) / (self.right.length_squared() * z);
        let v = d.dot(self.up) / (self.up.length_squared() * z);
        ((u + 1.0) * 0.5 * self.width, (1.0 - v) * 0.5 * self.height)
    }

    /// The visible part of the 3D segment `a`–`b` as an image-space segment: cut at a near
    /// plane, then to the image rectangle (Liang–Barsky).
    fn segment(&self, a: Vec3, b: Vec3) -> Option<[(f32, f32); 2]> {
        let near = 1e-4 * (1.0 + (a - self.eye).length());
        let (za, zb) = (self.depth(a), self.depth(b));
        if za < near && zb < near {
            return None;
        }
        let cut = |p: Vec3, q: Vec3, zp: f32, zq: f32| p + (q - p) * ((near - zp) / (zq - zp));
        let (a, b) = if za < near {
            (cut(a, b, za, zb), b)
        } else if zb < near {
            (a, cut(b, a, zb, za))
        } else {
            (a, b)
        };
        let (p, q) = (self.project(a), self.project(b));
        let (dx, dy) = (q.0 - p.0, q.1 - p.1);
        let (mut t0, mut t1) = (0.0f32, 1.0f32);
        for (den, num) in [
            (-dx, p.0),
            (dx, self.width - p.0),
            (-dy, p.1),
            (dy, self.height - p.1),
        ] {
            if den == 0.0 {
                if num < 0.0 {
                    return None;
                }
            } else {
                let r = num / den;
                if den < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        if t0 > t1 || !t0.is_finite() || !t1.is_finite() {
            return None;
        }
        Some([
            (p.0 + t0 * dx, p.1 + t0 * dy),
            (p.0 + t1 * dx, p.1 + t1 * dy),
        ])
    }
}

fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// Standard base64 with padding (RFC 4648), for the embedded PNG.
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn ray_colour(kind: RayKind) -> &'static str {
    match kind {
        RayKind::Primary => "#ffffff",
        RayKind::Reflected => "#4da6ff",
        RayKind::Refracted => "#3ddc84",
        RayKind::TotalInternalReflection => "#ff9f1c",
        RayKind::Shadow => "#ffe066",
    }
}

const BLOCKED_COLOUR: &str = "#ff4d4d";

/// How far to draw a ray that hits nothing: well past everything bounded.
fn miss_length(scene: &Scene, from: Vec3) -> f32 {
    let b = scene.bounds();
    let size = if !b.is_empty() && b.is_finite() {
        (b.max - b.min).length() + (b.center() - from).length()
    } else {
        0.0
    };
    (size * 2.0).max(100.0)
}

fn svg_line(out: &mut String, seg: [(f32, f32); 2], colour: &str, dashed: bool, title: &str) {
    let dash = if dashed {
        " stroke-dasharray=\"6 4\""
    } else {
        ""
    };
    let _ = writeln!(
        out,
        "  <line x1=\"{:.2}\" y1=\"{:.2}\" x2=\"{:.2}\" y2=\"{:.2}\" stroke=\"{colour}\"{dash}><title>{}</title></line>",
        seg[0].0,
        seg[0].1,
        seg[1].0,
        seg[1].1,
        xml_escape(title)
    );
}

fn svg_node(out: &mut String, n: &RayNode, scene: &Scene, proj: &Projector) {
    let end = match &n.hit {
        Some(h) => h.point,
        None => n.origin + n.dir * miss_length(scene, n.origin),
    };
    let what = match &n.hit {
        Some(h) => format!("hit {} at t = {:.3}", hit_label(h), h.t),
        None => "miss".to_string(),
    };
    let title = format!(
        "{} ray, depth {}, weight {:.3}: {what}; total {}",
        n.kind.name(),
        n.depth,
        n.weight,
        rgb(n.total)
    );
    if n.kind != RayKind::Primary {
        // A primary ray projects onto its own pixel: it is the marker, not a line.
        if let Some(seg) = proj.segment(n.origin, end) {
            svg_line(out, seg, ray_colour(n.kind), false, &title);
        }
    }
    if let Some(h) = &n.hit {
        for l in &n.lights {
            let Some(s) = &l.shadow_ray else { continue };
            let (len, colour) = match &s.blocker {
                Some(b) => (b.t, BLOCKED_COLOUR),
                None if l.verdict == Verdict::Blocked => (s.distance, BLOCKED_COLOUR),
                None => (s.distance, ray_colour(RayKind::Shadow)),
            };
            let t = format!("shadow ray to light {}: {}", l.light, l.verdict.name());
            if let Some(seg) = proj.segment(s.origin, s.origin + s.dir * len) {
                svg_line(out, seg, colour, true, &t);
            }
        }
        if proj.depth(h.point) > 0.0 {
            let (x, y) = proj.project(h.point);
            if (0.0..=proj.width).contains(&x) && (0.0..=proj.height).contains(&y) {
                let _ = writeln!(
                    out,
                    "  <circle cx=\"{x:.2}\" cy=\"{y:.2}\" r=\"3\" fill=\"{}\"><title>{}</title></circle>",
                    ray_colour(n.kind),
                    xml_escape(&title)
                );
            }
        }
    }
    for c in &n.children {
        svg_node(out, c, scene, proj);
    }
}

/// The rays of the tree drawn over `backdrop` (a small render of the same scene, any
/// size: it is stretched to the image): primary ray as a ring on its pixel, reflected
/// blue, refracted green, total internal reflection orange, shadow rays dashed (yellow to
/// the light, red to the blocker). Each line's tooltip tells its node.
pub fn to_svg(e: &Explanation, scene: &Scene, backdrop: Option<&Image>) -> String {
    let (w, h) = (e.width as f32, e.height as f32);
    let proj = Projector::new(&scene.camera, e.width, e.height);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">"
    );
    let png = backdrop.and_then(|img| crate::io::image_out::encode(img, ImageFormat::Png).ok());
    match png {
        Some(bytes) => {
            let _ = writeln!(
                out,
                "  <image x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" preserveAspectRatio=\"none\" style=\"image-rendering:pixelated\" href=\"data:image/png;base64,{}\"/>",
                base64(&bytes)
            );
        }
        None => {
            let _ = writeln!(
                out,
                "  <rect x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" fill=\"#202020\"/>"
            );
        }
    }
    let stroke = (w.max(h) / 400.0).max(1.0);
    let _ = writeln!(
        out,
        "  <g stroke-width=\"{stroke:.2}\" stroke-linecap=\"round\" fill=\"none\">"
    );
    svg_node(&mut out, &e.root, scene, &proj);
    out.push_str("  </g>\n");
    let (px, py) = (e.x as f32 + 0.5, e.y as f32 + 0.5);
    let _ = writeln!(
        out,
        "  <circle cx=\"{px}\" cy=\"{py}\" r=\"{:.2}\" stroke=\"#ffffff\" stroke-width=\"{stroke:.2}\" fill=\"none\"><title>pixel ({}, {}): {}</title></circle>",
        4.0 * stroke,
        e.x,
        e.y,
        rgb(e.color())
    );
    let font = (h / 40.0).max(10.0);
    let legend = [
        ("primary (pixel)", ray_colour(RayKind::Primary)),
        ("reflected", ray_colour(RayKind::Reflected)),
        ("refracted", ray_colour(RayKind::Refracted)),
        (
            "total internal reflection",
            ray_colour(RayKind::TotalInternalReflection),
        ),
        ("shadow: light visible", ray_colour(RayKind::Shadow)),
        ("shadow: blocked", BLOCKED_COLOUR),
    ];
    let _ = writeln!(
        out,
        "  <g font-family=\"sans-serif\" font-size=\"{font:.1}\">"
    );
    for (k, (name, colour)) in legend.iter().enumerate() {
        let y = font * (1.5 + 1.3 * k as f32);
        let _ = writeln!(
            out,
            "    <text x=\"{:.1}\" y=\"{y:.1}\" fill=\"{colour}\" stroke=\"#000000\" stroke-width=\"0.3\">{name}</text>",
            font * 0.6
        );
    }
    out.push_str("  </g>\n</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foob"), "Zm9vYg==");
        assert_eq!(base64(b"fooba"), "Zm9vYmE=");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn escapes_user_names() {
        assert_eq!(dot_escape("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
        assert_eq!(xml_escape("<a & 'b'>"), "&lt;a &amp; &apos;b&apos;&gt;");
    }
}
