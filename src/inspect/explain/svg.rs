//! The rays of the tree drawn over a small render of the scene (`--format svg`).

use super::*;
use base64::Engine as _;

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

pub(super) fn xml_escape(s: &str) -> String {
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
                base64::engine::general_purpose::STANDARD.encode(&bytes)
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
