//! The ray tree as JSON (`--format json`); the schema is in `docs/explain.md`.

use super::*;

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
        "emission": jv(n.emission),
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
