//! The layer map, checked: a module of the library may import only from its own layer
//! or the layers below it, and the files of one folder import each other without circles.
//! The same order is written in ARCHITECTURE.md; a new top-level module must be placed in
//! [`LAYERS`] before this test passes. Test code (`#[cfg(test)]` modules and `tests.rs`
//! files) and comments are not imports and are skipped; `lib.rs` (the prelude) and the
//! binary sit above every layer.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Bottom first: the data flow, camera → ray → accelerator → hit → shading → recursion →
/// film → image, with the vocabulary each stage needs below it.
const LAYERS: &[&str] = &[
    "math",
    "simd",
    "sampling",
    "camera",
    "interaction",
    "shading",
    "accel",
    "geometry",
    "scene",
    "io",
    "render",
    "inspect",
    "bench",
    "farm",
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The source without comments, string literals and `#[cfg(test)]` items.
fn code_of(source: &str) -> String {
    let bytes = source.as_bytes();
    let mut out = String::with_capacity(source.len());
    let mut i = 0;
    while i < bytes.len() {
        let rest = &source[i..];
        if rest.starts_with("//") {
            i += rest.find('\n').unwrap_or(rest.len());
        } else if rest.starts_with("/*") {
            i += rest.find("*/").map_or(rest.len(), |k| k + 2);
        } else if rest.starts_with('"') {
            let mut k = 1;
            while k < rest.len() && rest.as_bytes()[k] != b'"' {
                k += if rest.as_bytes()[k] == b'\\' { 2 } else { 1 };
            }
            i += (k + 1).min(rest.len());
            out.push_str("\"\"");
        } else if rest.starts_with("#[cfg(test)]") {
            // Skip the attribute and the item after it: up to its `;` or its closing brace.
            let mut k = "#[cfg(test)]".len();
            let mut depth = 0usize;
            while k < rest.len() {
                match rest.as_bytes()[k] {
                    b'{' => depth += 1,
                    b'}' => {
                        depth -= 1;
                        if depth == 0 {
                            k += 1;
                            break;
                        }
                    }
                    b';' if depth == 0 => {
                        k += 1;
                        break;
                    }
                    _ => {}
                }
                k += 1;
            }
            i += k;
        } else {
            let c = rest.chars().next().unwrap();
            out.push(c);
            i += c.len_utf8();
        }
    }
    out
}

/// Every `crate::a::b…` path in `code`, as its segments.
fn crate_paths(code: &str) -> Vec<Vec<String>> {
    let mut paths = Vec::new();
    for (at, _) in code.match_indices("crate::") {
        if code[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let tail = &code[at + "crate::".len()..];
        let end = tail
            .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
            .unwrap_or(tail.len());
        let segs: Vec<String> = tail[..end]
            .split("::")
            .filter(|s| !s.is_empty())
            .map(str::to_owned)
            .collect();
        if !segs.is_empty() {
            paths.push(segs);
        }
    }
    paths
}

/// A library file's module path: `src/accel/wide/build.rs` → `["accel", "wide", "build"]`.
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut segs: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().into_owned())
        .collect();
    if segs.last().is_some_and(|s| s == "mod") {
        segs.pop();
    }
    segs
}

struct Library {
    /// (module path, code without comments and tests).
    files: Vec<(Vec<String>, String)>,
}

fn library() -> Library {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let files = files
        .into_iter()
        .filter(|f| !f.starts_with(src.join("bin")))
        .filter(|f| {
            f.file_name()
                .is_some_and(|n| n != "tests.rs" && n != "lib.rs")
        })
        .map(|f| {
            let code = code_of(&std::fs::read_to_string(&f).unwrap());
            (module_of(&src, &f), code)
        })
        .collect();
    Library { files }
}

fn layer(module: &str) -> Option<usize> {
    LAYERS.iter().position(|&l| l == module)
}

#[test]
fn every_top_level_module_has_a_layer() {
    for (module, _) in &library().files {
        assert!(
            layer(&module[0]).is_some(),
            "src/{} is in no layer: add it to LAYERS in tests/layers.rs and ARCHITECTURE.md",
            module[0]
        );
    }
}

#[test]
fn modules_import_only_from_their_layer_or_below() {
    let mut upward = BTreeSet::new();
    for (module, code) in &library().files {
        let Some(own) = layer(&module[0]) else {
            continue;
        };
        for path in crate_paths(code) {
            if let Some(target) = layer(&path[0])
                && target > own
            {
                upward.insert(format!(
                    "{} imports crate::{}",
                    module.join("::"),
                    path.join("::")
                ));
            }
        }
    }
    assert!(
        upward.is_empty(),
        "imports from a layer above:\n{}",
        Vec::from_iter(upward).join("\n")
    );
}

/// Edges between the children of one folder: `a → b` when code in child `a` names its
/// sibling `b`, through `crate::…::folder::b`, `super::b` or `super::super::b`.
fn sibling_edges(lib: &Library) -> BTreeMap<Vec<String>, BTreeSet<(String, String)>> {
    let mut edges: BTreeMap<Vec<String>, BTreeSet<(String, String)>> = BTreeMap::new();
    let mut add = |parent: &[String], child: &String, target: &str| {
        if child != target {
            let edge = (child.clone(), target.to_owned());
            edges.entry(parent.to_vec()).or_default().insert(edge);
        }
    };
    for (module, code) in &lib.files {
        for path in crate_paths(code) {
            for depth in 0..module.len().min(path.len()) {
                if path[..depth] != module[..depth] {
                    break;
                }
                add(&module[..depth], &module[depth], &path[depth]);
            }
        }
        for ups in 1..=2 {
            if module.len() < ups {
                continue;
            }
            let prefix = "super::".repeat(ups);
            for (at, _) in code.match_indices(&prefix) {
                if code[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == ':') {
                    continue;
                }
                let tail = &code[at + prefix.len()..];
                let end = tail
                    .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .unwrap_or(tail.len());
                if end > 0 && tail[..end] != *"super" {
                    let level = module.len() - ups;
                    add(&module[..level], &module[level], &tail[..end]);
                }
            }
        }
    }
    edges
}

/// Circles still being taken apart; each entry is a module on one. Empty is the goal.
const KNOWN_CIRCLES: &[&str] = &[];

#[test]
fn no_import_circles_between_sibling_modules() {
    let lib = library();
    let mut circles = Vec::new();
    for (parent, edges) in sibling_edges(&lib) {
        let children: BTreeSet<&String> = edges.iter().flat_map(|(a, b)| [a, b]).collect();
        // A circle exists when some child reaches itself.
        for &start in &children {
            let mut seen = BTreeSet::new();
            let mut stack = vec![start];
            while let Some(n) = stack.pop() {
                for (a, b) in &edges {
                    if a == n && seen.insert(b) {
                        stack.push(b);
                    }
                }
            }
            let name = format!("{}::{start}", parent.join("::"));
            if seen.contains(start) && !KNOWN_CIRCLES.contains(&name.as_str()) {
                circles.push(name);
            }
        }
    }
    assert!(
        circles.is_empty(),
        "modules on an import circle: {circles:?}"
    );
}

#[test]
fn the_checker_sees_imports_and_ignores_comments_and_tests() {
    let code = code_of(
        "use crate::render::x; // crate::bench::y\n/* crate::io */ \"crate::inspect\"\n\
         #[cfg(test)]\nmod tests { use crate::scene::z; }\nfn f() { crate::math::g(); }",
    );
    let paths: Vec<String> = crate_paths(&code).iter().map(|p| p.join("::")).collect();
    assert_eq!(paths, ["render::x", "math::g"]);
}
