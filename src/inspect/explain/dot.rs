//! The ray tree as a Graphviz graph (`--format dot`).

use super::*;

/// Escapes text for a double-quoted DOT string (names come from user scene files).
pub(super) fn dot_escape(s: &str) -> String {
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
