//! The ray tree as indented text (`whitted explain`, the default format).

use super::*;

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
    if n.emission != Color::ZERO {
        l.push(format!("  emission           = {}", v3(n.emission)));
    }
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
        let why = if n.depth >= max_depth {
            format!("would be deeper than max depth {max_depth}")
        } else {
            "was not traced: its weight in the pixel is below 2^-13, or the sample's secondary rays are spent".to_string()
        };
        l.push(format!(
            "  {} = 0: the {} ray (weight {:.4}) {why}",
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
