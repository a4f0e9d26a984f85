//! The `whitted` command end to end: renders, formats, and every class of bad input
//! (exit status 2, a located message, no output file written or damaged).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn whitted(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_whitted"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("whitted-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const GOOD: &str = r#"
[render]
width = 8
height = 6

[camera]
position = [0, 0, -5]
look_at = [0, 0, 0]

[[lights]]
type = "point"
position = [-3, 3, -3]

[[objects]]
type = "sphere"
center = [0, 0, 0]
radius = 1
"#;

#[test]
fn renders_every_format_atomically() {
    let dir = temp_dir("formats");
    std::fs::write(dir.join("s.toml"), GOOD).unwrap();
    for (name, magic) in [
        ("o.png", &b"\x89PNG"[..]),
        ("o.ppm", b"P6\n8 6\n255\n"),
        ("o.pfm", b"PF\n8 6\n-1.0\n"),
        ("o.exr", b"\x76\x2f\x31\x01"),
    ] {
        let out = whitted(&["render", "s.toml", "-o", name], &dir);
        assert!(out.status.success(), "{name}: {}", stderr(&out));
        let bytes = std::fs::read(dir.join(name)).unwrap();
        assert!(bytes.starts_with(magic), "{name}");
        assert!(
            stderr(&out).contains("Mrays/s"),
            "summary missing: {}",
            stderr(&out)
        );
    }
    let ppm = std::fs::read(dir.join("o.ppm")).unwrap();
    assert_eq!(ppm.len(), b"P6\n8 6\n255\n".len() + 8 * 6 * 3);
    let pfm = std::fs::read(dir.join("o.pfm")).unwrap();
    assert_eq!(pfm.len(), b"PF\n8 6\n-1.0\n".len() + 8 * 6 * 12);
    // No temporary files are left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn flags_override_the_scene() {
    let dir = temp_dir("flags");
    std::fs::write(dir.join("s.toml"), GOOD).unwrap();
    let out = whitted(
        &[
            "render",
            "s.toml",
            "-o",
            "o.ppm",
            "--width",
            "5",
            "--height",
            "3",
            "--samples",
            "4",
            "--max-depth",
            "2",
            "--threads",
            "1",
            "--accel",
            "none",
        ],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        std::fs::read(dir.join("o.ppm"))
            .unwrap()
            .starts_with(b"P6\n5 3\n255\n")
    );
    assert!(stderr(&out).contains("0.00M primary") || stderr(&out).contains("primary"));
    let bad = whitted(&["render", "s.toml", "--width", "0"], &dir);
    assert_eq!(bad.status.code(), Some(2));
    let bad = whitted(&["render", "s.toml", "--accel", "kdtree"], &dir);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("kdtree"));
}

#[test]
fn validate_accepts_good_and_locates_bad() {
    let dir = temp_dir("validate");
    std::fs::write(dir.join("s.toml"), GOOD).unwrap();
    let ok = whitted(&["validate", "s.toml"], &dir);
    assert!(ok.status.success(), "{}", stderr(&ok));
    assert!(String::from_utf8_lossy(&ok.stdout).contains("ok"));
    std::fs::write(
        dir.join("bad.toml"),
        GOOD.replace("radius = 1", "radius = -1"),
    )
    .unwrap();
    let bad = whitted(&["validate", "bad.toml"], &dir);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("bad.toml:17:10"), "{}", stderr(&bad));
}

/// `validate` counts in the singular for one, and gives adaptive scenes the bounds of
/// their samples per pixel: four corners up to the full (2^d + 1)² grid.
#[test]
fn validate_counts_in_words() {
    let dir = temp_dir("validate-words");
    std::fs::write(
        dir.join("s.toml"),
        GOOD.replace("height = 6", "height = 6\nsamples = 1"),
    )
    .unwrap();
    let ok = whitted(&["validate", "s.toml"], &dir);
    let out = String::from_utf8_lossy(&ok.stdout).into_owned();
    assert!(
        out.contains("(1 object, 1 light, 1 material, 8x6, 1 sample, depth "),
        "{out}"
    );
    let two = GOOD.replace("height = 6", "height = 6\nsamples = 2")
        + "\n[[lights]]\ntype = \"point\"\nposition = [3, 3, -3]\n";
    std::fs::write(dir.join("two.toml"), two).unwrap();
    let out =
        String::from_utf8_lossy(&whitted(&["validate", "two.toml"], &dir).stdout).into_owned();
    assert!(
        out.contains(" 2 lights, ") && out.contains(" 2 samples, "),
        "{out}"
    );
    let adaptive = GOOD.replace(
        "height = 6",
        "height = 6\nsamples = \"adaptive\"\nadaptive = { threshold = 0.05, max_depth = 2 }",
    );
    std::fs::write(dir.join("a.toml"), adaptive).unwrap();
    let out = String::from_utf8_lossy(&whitted(&["validate", "a.toml"], &dir).stdout).into_owned();
    // Depth 2: a 5 × 5 grid of points per pixel at most.
    assert!(
        out.contains("adaptive sampling: 4 to 25 samples per pixel (threshold 0.05, depth 2)"),
        "{out}"
    );
}

/// A reader that goes away (`whitted validate s.toml | head -c0`) ends the program
/// quietly and successfully, not with a panic and a backtrace.
#[test]
fn a_closed_stdout_ends_quietly() {
    let dir = temp_dir("pipe");
    std::fs::write(dir.join("s.toml"), GOOD).unwrap();
    let (reader, writer) = std::io::pipe().unwrap();
    // Closed before the program starts, so its first line meets a broken pipe.
    drop(reader);
    let o = Command::new(env!("CARGO_BIN_EXE_whitted"))
        .args(["validate", "s.toml"])
        .current_dir(&dir)
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .expect("the binary runs");
    assert!(o.status.success(), "{:?}: {}", o.status, stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

/// Every class of bad input: exit 2, `file:line:col` in the message, and an existing
/// output file left exactly as it was.
#[test]
fn bad_scenes_fail_cleanly_and_keep_the_old_output() {
    let dir = temp_dir("bad");
    let cases: &[(&str, &str, &str)] = &[
        ("unknown key", "radius = 1", "radius = 1\nradus = 2"),
        ("wrong type", "radius = 1", "radius = \"big\""),
        ("missing key", "radius = 1", ""),
        ("non-finite", "radius = 1", "radius = nan"),
        ("negative radius", "radius = 1", "radius = -2"),
        (
            "bad ior",
            "radius = 1",
            "radius = 1\nmaterial = { ior = 0 }",
        ),
        (
            "zero normal",
            "type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1",
            "type = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 0, 0]",
        ),
        (
            "degenerate camera",
            "look_at = [0, 0, 0]",
            "look_at = [0, 0, -5]",
        ),
        ("zero size", "width = 8", "width = 0"),
        ("zero samples", "width = 8", "width = 8\nsamples = 0"),
        (
            "too large",
            "width = 8\nheight = 6",
            "width = 1000000\nheight = 1000000",
        ),
        (
            "unknown material",
            "radius = 1",
            "radius = 1\nmaterial = \"chrome\"",
        ),
        ("syntax", "[camera]", "[camera"),
    ];
    for (what, from, to) in cases {
        let text = GOOD.replacen(from, to, 1);
        assert_ne!(text, GOOD, "{what}: replacement did not apply");
        std::fs::write(dir.join("scene.toml"), &text).unwrap();
        std::fs::write(dir.join("keep.png"), b"old").unwrap();
        let out = whitted(&["render", "scene.toml", "-o", "keep.png"], &dir);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains("scene.toml:"), "{what}: no location in {err}");
        let loc = err.split("scene.toml:").nth(1).unwrap();
        let mut parts = loc.split(':');
        let line: usize = parts
            .next()
            .unwrap()
            .parse()
            .unwrap_or_else(|_| panic!("{what}: {err}"));
        let col: usize = parts
            .next()
            .unwrap()
            .parse()
            .unwrap_or_else(|_| panic!("{what}: {err}"));
        assert!(line >= 1 && col >= 1);
        assert!(!err.contains("panicked"), "{what}: {err}");
        assert_eq!(
            std::fs::read(dir.join("keep.png")).unwrap(),
            b"old",
            "{what}: output touched"
        );
    }
}

#[test]
fn missing_file_and_bad_output_name() {
    let dir = temp_dir("missing");
    let out = whitted(&["render", "nowhere.toml"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("nowhere.toml"), "{}", stderr(&out));
    std::fs::write(dir.join("s.toml"), GOOD).unwrap();
    let out = whitted(&["render", "s.toml", "-o", "image.gif"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains(".png"), "{}", stderr(&out));
    assert!(!dir.join("image.gif").exists());
}

#[test]
fn default_command_renders_the_built_in_scene() {
    // The built-in scene at its full 1280x720 is the release build's job; here we check the
    // same path through `render` with no scene at a small size.
    let dir = temp_dir("default");
    let out = whitted(
        &[
            "render",
            "--width",
            "32",
            "--height",
            "18",
            "--samples",
            "1",
        ],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(dir.join("render.png").exists());
    assert!(stderr(&out).contains("wrote render.png"));
}
