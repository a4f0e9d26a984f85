//! A mutation fuzzer per parser: scene TOML, OBJ, MTL, PLY, glTF/GLB. Each target starts
//! from its committed corpus (`tests/fuzz_corpus/TARGET/`), replays it, then mutates it in
//! the manner of libFuzzer (bit flips, interesting bytes and integers, deleted, copied and
//! inserted ranges, splices, format tokens) and calls the parser on every mutant. An input
//! that makes the parser panic, or takes over a second, fails the test; it is saved to
//! `target/fuzz-failures/` to replay. A mutant whose outcome is new (a first success, or
//! an error message not seen before, compared without its numbers) joins the working
//! corpus, a crude stand-in for coverage feedback.
//!
//! Under `cargo test` each target runs for about two seconds. A long run:
//!
//! ```text
//! WHITTED_FUZZ_EXECS=1000000 WHITTED_FUZZ_TARGET=obj cargo test --release --test parser_fuzz -- --nocapture
//! ```
//!
//! runs exactly that many executions of the named target (all five if unset) and prints
//! the count, the rate and the size of the corpus it grew.

use std::collections::HashSet;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use whitted::io::mesh::{MeshOptions, TextureCache, gltf, obj, ply};
use whitted::io::parse_scene;
use whitted::render::{RenderOptions, render};
use whitted::scene::Scene;

/// The largest mutant tried: hostile sizes come from the numbers in a file, not its length.
const MAX_LEN: usize = 1 << 16;
/// An execution slower than this is a failure (a hang in the making).
const SLOW: Duration = Duration::from_secs(1);

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// xorshift64*: reproducible from the seed the failure message prints.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

const INTERESTING_U32: [u32; 12] = [
    0,
    1,
    2,
    3,
    0x7f,
    0xff,
    0xffff,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_ffff,
    0x0100_0000,
    0x4000_0000,
];

const HOSTILE_TOKENS: [&str; 16] = [
    "nan",
    "inf",
    "-inf",
    "1e39",
    "3e38",
    "2e19",
    "-1",
    "0",
    "-0",
    "4294967296",
    "4294967295",
    "2147483648",
    "99999999999999999999",
    "1e-45",
    "-2147483649",
    "18446744073709551616",
];

/// One mutation of `data`; `tokens` are the format's own words; `other` a corpus entry.
fn mutate(rng: &mut Rng, data: &mut Vec<u8>, tokens: &[&str], other: &[u8]) {
    let len = data.len();
    match rng.below(11) {
        0 if len > 0 => {
            let i = rng.below(len);
            data[i] ^= 1 << rng.below(8);
        }
        1 if len > 0 => {
            let i = rng.below(len);
            data[i] = *[
                0u8, 0xff, 0x7f, 0x80, b'\n', b' ', b'-', b'9', b'%', b'"', b'.',
            ]
            .get(rng.below(11))
            .unwrap_or(&0);
        }
        2 if len >= 4 => {
            let i = rng.below(len - 3);
            let v = INTERESTING_U32[rng.below(INTERESTING_U32.len())];
            let bytes = if rng.below(2) == 0 {
                v.to_le_bytes()
            } else {
                v.to_be_bytes()
            };
            data[i..i + 4].copy_from_slice(&bytes);
        }
        3 if len > 0 => {
            let a = rng.below(len);
            let n = 1 + rng.below((len - a).min(64));
            data.drain(a..a + n);
        }
        4 if len > 0 => {
            // Copy a range elsewhere (repeats lines, nodes, chunks).
            let a = rng.below(len);
            let n = 1 + rng.below((len - a).min(256));
            let piece = data[a..a + n].to_vec();
            let at = rng.below(len + 1);
            data.splice(at..at, piece);
        }
        5 => {
            let at = rng.below(len + 1);
            let n = 1 + rng.below(8);
            let piece: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
            data.splice(at..at, piece);
        }
        6 if !other.is_empty() => {
            // Splice: the head of this input, the tail of another.
            let at = rng.below(len + 1);
            let from = rng.below(other.len());
            data.truncate(at);
            data.extend_from_slice(&other[from..]);
        }
        7 | 8 if !tokens.is_empty() => {
            let at = rng.below(len + 1);
            let t = tokens[rng.below(tokens.len())].as_bytes().to_vec();
            data.splice(at..at, t);
        }
        _ => {
            // Replace a number with a hostile one.
            let starts: Vec<usize> = (0..len)
                .filter(|&i| {
                    data[i].is_ascii_digit() && (i == 0 || !data[i - 1].is_ascii_alphanumeric())
                })
                .collect();
            if starts.is_empty() {
                return;
            }
            let a = starts[rng.below(starts.len())];
            let mut b = a;
            while b < len && (data[b].is_ascii_digit() || b".eE-+".contains(&data[b])) {
                b += 1;
            }
            let t = HOSTILE_TOKENS[rng.below(HOSTILE_TOKENS.len())].as_bytes();
            data.splice(a..b, t.iter().copied());
        }
    }
    data.truncate(MAX_LEN);
}

/// The outcome of one execution, for the feedback: `None` for success, else the error
/// message with its digits removed.
type Outcome = Option<String>;

fn shape(message: &str) -> String {
    message
        .chars()
        .filter(|c| !c.is_ascii_digit())
        .take(120)
        .collect()
}

/// What the loaders do after parsing: indices are checked first (out of range is an error
/// there), and only a mesh that passes is repaired.
fn repair_checked(mut mesh: whitted::geometry::Mesh) {
    let n = mesh.positions.len();
    if mesh.triangles.iter().flatten().all(|&i| (i as usize) < n) {
        let _ = mesh.repair();
    }
}

struct Target {
    name: &'static str,
    tokens: &'static [&'static str],
    run: fn(&[u8]) -> Outcome,
}

fn run_scene(bytes: &[u8]) -> Outcome {
    let text = std::str::from_utf8(bytes).ok()?;
    // In `scenes/`, so the example scenes' meshes load.
    let path = repo().join("scenes").join("fuzz.toml");
    match parse_scene(text, &path) {
        Err(e) => Some(shape(&e.to_string())),
        Ok(mut desc) => {
            desc.render.width = 4;
            desc.render.height = 3;
            desc.render.samples = 1;
            desc.render.adaptive = None;
            desc.render.max_depth = desc.render.max_depth.min(6);
            if let Ok(scene) = Scene::build(desc) {
                let out = render(&scene, &RenderOptions::default());
                assert!(out.image.pixels.iter().all(|p| p.is_finite()));
            }
            None
        }
    }
}

fn run_obj(bytes: &[u8]) -> Outcome {
    let mut warnings = Vec::new();
    let mut libraries = |_: &str, w: &mut Vec<String>| {
        let mut textures = TextureCache::default();
        obj::parse_mtl(
            Path::new("fuzz.mtl"),
            include_bytes!("fuzz_corpus/mtl/seed.mtl"),
            &mut textures,
            w,
        )
    };
    match obj::parse_obj(Path::new("fuzz.obj"), bytes, &mut libraries, &mut warnings) {
        Err(e) => Some(shape(&e.to_string())),
        Ok((mesh, _)) => {
            repair_checked(mesh);
            None
        }
    }
}

fn run_mtl(bytes: &[u8]) -> Outcome {
    let mut warnings = Vec::new();
    let mut textures = TextureCache::default();
    // A folder without images: `map_Kd` names are resolved and refused or missing.
    let path = repo().join("tests").join("fuzz_corpus").join("fuzz.mtl");
    let m = obj::parse_mtl(&path, bytes, &mut textures, &mut warnings);
    for (_, mat) in &m {
        assert!(mat.ior.is_finite() && mat.ior > 0.0);
    }
    warnings
        .first()
        .map(|w| shape(w))
        .or(Some(format!("{}", m.len())))
}

fn run_ply(bytes: &[u8]) -> Outcome {
    match ply::parse(Path::new("fuzz.ply"), bytes) {
        Err(e) => Some(shape(&e.to_string())),
        Ok((mesh, _)) => {
            repair_checked(mesh);
            None
        }
    }
}

fn run_gltf(bytes: &[u8]) -> Outcome {
    // In a folder of its own: relative buffer URIs find nothing, outside ones are refused.
    let path = repo()
        .join("tests")
        .join("fuzz_corpus")
        .join("gltf")
        .join("fuzz.gltf");
    match gltf::parse(&path, bytes, MeshOptions::default()) {
        Err(e) => Some(shape(&e.to_string())),
        Ok(asset) => {
            assert!(!asset.parts.is_empty());
            None
        }
    }
}

const TARGETS: [Target; 5] = [
    Target {
        name: "toml",
        tokens: &[
            "[[objects]]\n",
            "[[lights]]\n",
            "[render]\n",
            "[camera]\n",
            "[materials.m]\n",
            "type = \"mesh\"\n",
            "type = \"instance\"\n",
            "type = \"area\"\n",
            "file = \"models/ico.obj\"\n",
            "file = \"../../etc/passwd\"\n",
            "max_depth = 1000\n",
            "ior = 2e19\n",
            "fresnel = true\n",
            "samples = \"adaptive\"\n",
            "transmission = 1\n",
            "reflection = 1\n",
            "color = [3e38, 3e38, 3e38]\n",
            "motion = ",
            "transform = ",
            "{ ",
            " }",
            "[",
            "]",
            "\"",
            "=",
            ",",
        ],
        run: run_scene,
    },
    Target {
        name: "obj",
        tokens: &[
            "v ", "vt ", "vn ", "f ", "usemtl ", "mtllib ", "o ", "g ", "\n", "/", "//", "-1",
            "-7", " 0", "red", "glass", "#",
        ],
        run: run_obj,
    },
    Target {
        name: "mtl",
        tokens: &[
            "newmtl ",
            "Kd ",
            "Ka ",
            "Ks ",
            "Tf ",
            "Ns ",
            "Ni ",
            "d ",
            "Tr ",
            "illum ",
            "map_Kd ",
            "../../../etc/passwd",
            "-s 1 1 ",
            "\n",
        ],
        run: run_mtl,
    },
    Target {
        name: "ply",
        tokens: &[
            "element vertex ",
            "element face ",
            "property float x\n",
            "property double y\n",
            "property uchar red\n",
            "property list uchar int vertex_indices\n",
            "property list uint uint vertex_index\n",
            "end_header\n",
            "format ascii 1.0\n",
            "format binary_big_endian 1.0\n",
            "comment ",
            "obj_info ",
            "\n",
        ],
        run: run_ply,
    },
    Target {
        name: "gltf",
        tokens: &[
            "\"children\": [0, 0], ",
            "\"children\": [1, 1], ",
            "\"mesh\": 0, ",
            "\"uri\": \"%FF\", ",
            "\"uri\": \"/etc/passwd\", ",
            "\"uri\": \"file:///etc/passwd\", ",
            "\"uri\": \"../../../etc/passwd\", ",
            "\"byteOffset\": 4294967295, ",
            "\"byteStride\": 252, ",
            "\"count\": 1000000000, ",
            "\"sparse\": {\"count\": 1}, ",
            "\"mode\": 5, ",
            "\"mode\": 6, ",
            "\"normalized\": true, ",
            "\"componentType\": 5121, ",
            "\"componentType\": 5123, ",
            "\"matrix\": [0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0], ",
            "\"scale\": [1e38, 1e38, 1e38], ",
            "\"KHR_materials_ior\": {\"ior\": 2e19}",
            "{",
            "}",
            "[",
            "]",
            ",",
        ],
        run: run_gltf,
    },
];

fn corpus(target: &str) -> Vec<Vec<u8>> {
    let dir = repo().join("tests").join("fuzz_corpus").join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

/// What one fuzzing run did.
struct Report {
    execs: u64,
    corpus: usize,
    failures: Vec<String>,
}

/// Runs `target` for `execs` executions, or until `budget` has passed when it is given.
fn fuzz(target: &Target, execs: u64, budget: Option<Duration>, seed: u64) -> Report {
    let mut pool = corpus(target.name);
    assert!(!pool.is_empty(), "the {} corpus is empty", target.name);
    let mut seen: HashSet<Outcome> = HashSet::new();
    let mut failures = Vec::new();
    let mut rng = Rng(seed | 1);
    let start = Instant::now();
    let out_dir = repo().join("target").join("fuzz-failures");
    let mut done = 0u64;
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let try_one = |input: &[u8], failures: &mut Vec<String>| -> Option<Outcome> {
        let t0 = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(|| (target.run)(input)));
        let slow = t0.elapsed() > SLOW;
        if result.is_err() || slow {
            let hash = input.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
                (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
            });
            let _ = std::fs::create_dir_all(&out_dir);
            let file = out_dir.join(format!("{}-{hash:016x}.bin", target.name));
            let _ = std::fs::write(&file, input);
            let why = if slow {
                "took over a second"
            } else {
                "panicked"
            };
            failures.push(format!("{} {why}: {}", target.name, file.display()));
            return None;
        }
        result.ok()
    };
    for input in pool.clone() {
        if let Some(o) = try_one(&input, &mut failures) {
            seen.insert(o);
        }
        done += 1;
    }
    while done < execs && budget.is_none_or(|b| start.elapsed() < b) && failures.len() < 10 {
        let base = pool[rng.below(pool.len())].clone();
        let other = pool[rng.below(pool.len())].clone();
        let mut input = base;
        for _ in 0..1 + rng.below(4) {
            mutate(&mut rng, &mut input, target.tokens, &other);
        }
        if let Some(o) = try_one(&input, &mut failures)
            && seen.insert(o)
            && pool.len() < 4096
        {
            pool.push(input);
        }
        done += 1;
    }
    std::panic::set_hook(previous);
    Report {
        execs: done,
        corpus: pool.len(),
        failures,
    }
}

#[test]
fn every_parser_survives_its_fuzzer() {
    let execs: Option<u64> = std::env::var("WHITTED_FUZZ_EXECS")
        .ok()
        .and_then(|v| v.parse().ok());
    let only = std::env::var("WHITTED_FUZZ_TARGET").ok();
    let seed = std::env::var("WHITTED_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0x5eed_f022);
    let mut failures = Vec::new();
    for target in TARGETS.iter() {
        if only.as_deref().is_some_and(|o| o != target.name) {
            continue;
        }
        let t0 = Instant::now();
        let report = match execs {
            Some(n) => fuzz(target, n, None, seed),
            None => fuzz(target, u64::MAX, Some(Duration::from_secs(2)), seed),
        };
        let secs = t0.elapsed().as_secs_f64();
        println!(
            "fuzz {}: {} executions in {secs:.1} s ({:.0}/s), corpus {} entries, {} failure(s)",
            target.name,
            report.execs,
            report.execs as f64 / secs.max(1e-9),
            report.corpus,
            report.failures.len()
        );
        failures.extend(report.failures);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The harness can fail: a target that panics on some mutant is caught and reported.
#[test]
fn the_harness_reports_a_panicking_parser() {
    fn fragile(bytes: &[u8]) -> Outcome {
        assert!(!bytes.contains(&0xff), "found 0xff");
        Some(String::new())
    }
    let target = Target {
        name: "ply",
        tokens: &[],
        run: fragile,
    };
    let report = fuzz(&target, 5000, None, 7);
    assert!(!report.failures.is_empty());
    assert!(report.failures[0].contains("panicked"));
}
