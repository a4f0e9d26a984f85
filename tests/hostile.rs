//! Hostile input and faults, end to end, under a memory cap and a time cap: every case
//! ends with the status it should (0 for legal scenes, 2 for bad input, 1 for a failed
//! write), within its time, without a panic, and never holding more address space than
//! the cap (`ulimit -v`): an allocation past it aborts the process, which fails the case.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Address space each run may take: the allocation aborts this is here to catch asked for
/// 4.5 GB and more.
const MEMORY_CAP_KB: u64 = 2 << 20;

struct Run {
    code: Option<i32>,
    stderr: String,
    elapsed: Duration,
}

/// Runs the binary in `dir` under the caps; kills it after `limit`.
fn run(dir: &Path, args: &[&str], stdout: Option<&str>, limit: Duration) -> Run {
    let exe = env!("CARGO_BIN_EXE_whitted");
    let redirect = stdout.map_or(String::from(">/dev/null"), |f| format!(">{f}"));
    let script = format!("ulimit -v {MEMORY_CAP_KB} && exec \"$0\" \"$@\" {redirect}");
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(exe)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sh runs");
    let start = Instant::now();
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("`whitted {}` ran past {limit:?}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stderr = String::new();
    let _ = child.stderr.take().unwrap().read_to_string(&mut stderr);
    Run {
        code,
        stderr,
        elapsed: start.elapsed(),
    }
}

fn expect(r: &Run, code: i32, says: &str, what: &str) {
    assert_eq!(r.code, Some(code), "{what}: status; stderr:\n{}", r.stderr);
    assert!(
        r.stderr.contains(says),
        "{what}: stderr should say `{says}`:\n{}",
        r.stderr
    );
    assert!(!r.stderr.contains("panicked"), "{what}: {}", r.stderr);
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("whitted-hostile-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const CAMERA: &str = r#"
[camera]
position = [0, 0, -6]
look_at = [0, 0, 0]

[[lights]]
type = "point"
position = [-3, 3, -3]
"#;

/// Two glass spheres facing each other at the largest legal depth: the ray tree would
/// grow as 2^depth.
fn glass_pair(fresnel: bool) -> String {
    let glass = if fresnel {
        "{ transmission = 1, ior = 1.5, fresnel = true }"
    } else {
        "{ transmission = 0.9, reflection = 0.1, ior = 1.5 }"
    };
    format!(
        "[render]\nwidth = 24\nheight = 16\nmax_depth = 1000\n{CAMERA}\n\
         [[objects]]\ntype = \"sphere\"\ncenter = [-1.01, 0, 0]\nradius = 1\nmaterial = {glass}\n\n\
         [[objects]]\ntype = \"sphere\"\ncenter = [1.01, 0, 0]\nradius = 1\nmaterial = {glass}\n"
    )
}

/// A GLB whose node `k` lists node `k + 1` twice as a child: the last node's mesh is
/// reached by 2^(levels − 1) paths.
fn dag_glb(levels: usize) -> Vec<u8> {
    let base = whitted::io::mesh::gltf::write_glb(
        &[
            whitted::math::Vec3::ZERO,
            whitted::math::Vec3::X,
            whitted::math::Vec3::Y,
        ],
        &[[0, 1, 2]],
    );
    let json_len = u32::from_le_bytes(base[12..16].try_into().unwrap()) as usize;
    let json = std::str::from_utf8(&base[20..20 + json_len]).unwrap();
    let bin = &base[20 + json_len + 8..];
    let nodes: Vec<String> = (0..levels)
        .map(|k| {
            if k + 1 < levels {
                format!(r#"{{"children": [{0}, {0}]}}"#, k + 1)
            } else {
                r#"{"mesh": 0}"#.to_string()
            }
        })
        .collect();
    let json = json.replace(
        r#""nodes": [{"mesh": 0}]"#,
        &format!(r#""nodes": [{}]"#, nodes.join(", ")),
    );
    assert!(json.contains("children"), "the template changed");
    let mut j = json.into_bytes();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

/// A `.gltf` whose one buffer has `uri`.
fn gltf_with_uri(uri: &str) -> String {
    format!(
        r#"{{"asset": {{"version": "2.0"}}, "buffers": [{{"byteLength": 36, "uri": "{uri}"}}],
 "bufferViews": [{{"buffer": 0, "byteLength": 36}}],
 "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}}],
 "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}}}]}}],
 "nodes": [{{"mesh": 0}}], "scenes": [{{"nodes": [0]}}], "scene": 0}}"#
    )
}

#[test]
fn deep_ray_trees_finish_under_the_caps() {
    let d = temp_dir("depth");
    let secs = Duration::from_secs(20);
    for fresnel in [false, true] {
        std::fs::write(d.join("pair.toml"), glass_pair(fresnel)).unwrap();
        let r = run(&d, &["render", "pair.toml", "-o", "pair.pfm"], None, secs);
        expect(&r, 0, "wrote", "two glass spheres at depth 1000");
        // The float image holds no NaN or infinity.
        let pfm = std::fs::read(d.join("pair.pfm")).unwrap();
        let header_end = pfm
            .iter()
            .enumerate()
            .filter(|(_, b)| **b == b'\n')
            .nth(2)
            .unwrap()
            .0;
        assert!(
            pfm[header_end + 1..]
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .all(f32::is_finite)
        );
    }
    let r = run(
        &d,
        &[
            "bench",
            "frames",
            "pair.toml",
            "--frames",
            "2",
            "--size",
            "32x24",
        ],
        None,
        secs,
    );
    expect(&r, 0, "", "bench frames at depth 1000");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn allocation_bombs_are_refused_or_shared() {
    let d = temp_dir("bombs");
    std::fs::write(d.join("dag.glb"), dag_glb(20)).unwrap();
    let r = run(
        &d,
        &["render", "dag.glb", "-o", "dag.png"],
        None,
        Duration::from_secs(20),
    );
    expect(&r, 2, "places meshes over", "a DAG of nodes");
    assert!(!d.join("dag.png").exists());

    // A thousand mesh objects of one 20k-triangle file: read once, placed as instances.
    let n = 100u32;
    let mut obj = String::new();
    for j in 0..=n {
        for i in 0..=n {
            obj.push_str(&format!(
                "v {} {} 0\n",
                i as f32 / n as f32,
                j as f32 / n as f32
            ));
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i + 1;
            obj.push_str(&format!(
                "f {a} {} {}\nf {} {} {}\n",
                a + 1,
                a + n + 2,
                a,
                a + n + 2,
                a + n + 1
            ));
        }
    }
    std::fs::write(d.join("grid.obj"), obj).unwrap();
    let mut scene = format!("[render]\nwidth = 16\nheight = 12\n{CAMERA}");
    for k in 0..1000 {
        scene.push_str(&format!(
            "\n[[objects]]\ntype = \"mesh\"\nfile = \"grid.obj\"\ntransform = {{ translate = [{}, {}, {}] }}\n",
            k % 10,
            (k / 10) % 10,
            k / 100
        ));
    }
    std::fs::write(d.join("many.toml"), scene).unwrap();
    let r = run(
        &d,
        &["render", "many.toml", "-o", "many.png"],
        None,
        Duration::from_secs(30),
    );
    expect(&r, 0, "wrote", "1000 objects of one mesh file");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn files_that_are_not_to_be_read_are_not() {
    let d = temp_dir("files");
    let t = Duration::from_secs(10);
    let sub = d.join("scene");
    std::fs::create_dir_all(&sub).unwrap();
    std::fs::write(d.join("secret.mtl"), "newmtl x\nKd 1 0 0\n").unwrap();
    std::fs::write(
        sub.join("m.obj"),
        "mtllib ../secret.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let r = run(&sub, &["render", "m.obj", "-o", "m.png"], None, t);
    expect(
        &r,
        2,
        "`../secret.mtl` is outside",
        "mtllib outside the folder",
    );
    // Allowed explicitly, it loads.
    let r = run(
        &sub,
        &["render", "m.obj", "-o", "m.png", "--allow-path", ".."],
        None,
        t,
    );
    expect(&r, 0, "wrote", "mtllib in an allowed folder");

    for (uri, says) in [
        ("%FF", "does not decode to a UTF-8 file name"),
        ("/etc/passwd", "is outside"),
        ("../../../../../../etc/passwd", "is outside"),
        ("file:///etc/passwd", "has a scheme"),
    ] {
        std::fs::write(d.join("u.gltf"), gltf_with_uri(uri)).unwrap();
        let r = run(&d, &["render", "u.gltf", "-o", "u.png"], None, t);
        expect(&r, 2, says, uri);
        assert!(!r.stderr.contains("root:"), "{}", r.stderr);
    }

    #[cfg(unix)]
    {
        std::os::unix::fs::symlink("/dev/zero", d.join("zero.toml")).unwrap();
        let r = run(&d, &["validate", "zero.toml"], None, t);
        expect(&r, 2, "not a regular file", "/dev/zero");
    }
    std::fs::write(d.join("model.3ds"), "").unwrap();
    let r = run(&d, &["render", "model.3ds", "-o", "m.png"], None, t);
    expect(&r, 2, "the known formats are .toml", "an unknown extension");
    #[cfg(target_os = "linux")]
    {
        let fifo = d.join("pipe.toml");
        let made = Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let r = run(&d, &["validate", "pipe.toml"], None, t);
            expect(&r, 2, "FIFO", "a FIFO scene");
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn outputs_are_checked_before_rendering_and_written_whole() {
    let d = temp_dir("outputs");
    let t = Duration::from_secs(10);
    // Big enough that rendering before the check would show in the time.
    std::fs::write(
        d.join("s.toml"),
        format!("[render]\nwidth = 64\nheight = 48\n{CAMERA}\n[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n"),
    )
    .unwrap();
    let r = run(&d, &["render", "s.toml", "-o", "nosuch/x.png"], None, t);
    expect(&r, 2, "nosuch", "a missing output folder");
    assert!(
        !r.stderr.contains("rendered"),
        "checked before rendering: {}",
        r.stderr
    );
    assert_eq!(r.stderr.matches("No such file").count(), 1, "{}", r.stderr);

    for args in [
        &["render", "s.toml", "-o", "depth.png", "--aov", "depth"][..],
        &["render", "s.toml", "-o", "x.png", "--heatmap", "./x.png"][..],
    ] {
        let r = run(&d, args, None, t);
        expect(&r, 2, "name the same file", &args.join(" "));
    }

    let long = format!("{}.png", "n".repeat(247));
    let r = run(&d, &["render", "s.toml", "-o", &long], None, t);
    expect(&r, 0, "wrote", "a 251-byte output name");
    assert!(d.join(&long).exists());

    let r = run(&d, &["validate", "s.toml"], Some("/dev/full"), t);
    expect(
        &r,
        1,
        "cannot write to standard output",
        "validate > /dev/full",
    );
    let r = run(
        &d,
        &["explain", "s.toml", "--pixel", "3,3"],
        Some("/dev/full"),
        t,
    );
    expect(
        &r,
        1,
        "cannot write to standard output",
        "explain > /dev/full",
    );

    let r = run(&d, &["bench", "--scenes", "nosuch"], None, t);
    expect(&r, 2, "unknown scene `nosuch`", "bench --scenes nosuch");
    let r = run(&d, &["bench", "--scenes", "file"], None, t);
    expect(&r, 2, "needs --mesh", "bench --scenes file");
    std::fs::write(d.join("garbage.ply"), "not a ply").unwrap();
    let r = run(
        &d,
        &["bench", "--scenes", "file", "--mesh", "garbage.ply"],
        None,
        t,
    );
    expect(&r, 2, "garbage.ply", "bench --mesh garbage");

    // ior and colours at the edge of f32.
    std::fs::write(
        d.join("ior.toml"),
        format!("{CAMERA}\n[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = {{ transmission = 1, ior = 2e19, fresnel = true }}\n"),
    )
    .unwrap();
    let r = run(&d, &["validate", "ior.toml"], None, t);
    expect(&r, 2, "at most 1000", "ior 2e19");
    let _ = std::fs::remove_dir_all(&d);
    assert!(r.elapsed < t);
}
