//! The farm commands end to end: `render --tile` + `merge` give the bytes of one render,
//! sequences number, skip and resume, and bad input is refused with status 2 before any
//! file is written.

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
    let d = std::env::temp_dir().join(format!("whitted-farm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn scene(name: &str) -> String {
    format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

fn refused(o: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(needle), "`{needle}` not in: {err}");
}

#[test]
fn tiles_from_the_command_line_merge_to_the_bytes_of_one_render() {
    let dir = temp_dir("tiles");
    let size = ["--width", "40", "--height", "24"];
    let s = scene("antialiasing.toml");
    let mut whole = vec!["render", &s, "-o", "whole.png", "--samples", "2"];
    whole.extend(size);
    ok(&whitted(&whole, &dir));
    let mut parts = Vec::new();
    for i in 1..=3 {
        let spec = format!("{i}/3");
        let out = format!("part{i}.exr");
        let mut a = vec!["render", &s, "--tile", &spec, "-o", &out, "--samples", "2"];
        a.extend(size);
        ok(&whitted(&a, &dir));
        parts.push(out);
    }
    let mut m = vec!["merge", "-o", "merged.png"];
    m.extend(parts.iter().map(String::as_str));
    ok(&whitted(&m, &dir));
    assert_eq!(
        std::fs::read(dir.join("merged.png")).unwrap(),
        std::fs::read(dir.join("whole.png")).unwrap()
    );
    // Missing, duplicated and foreign tiles: status 2, the file named, nothing written.
    refused(
        &whitted(&["merge", "part1.exr", "part2.exr", "-o", "bad.png"], &dir),
        "tile 3/3 is missing",
    );
    refused(
        &whitted(
            &[
                "merge",
                "part1.exr",
                "part2.exr",
                "part2.exr",
                "-o",
                "bad.png",
            ],
            &dir,
        ),
        "part2.exr",
    );
    let mut other = vec![
        "render",
        &s,
        "--tile",
        "3/3",
        "-o",
        "other.exr",
        "--samples",
        "3",
    ];
    other.extend(size);
    ok(&whitted(&other, &dir));
    refused(
        &whitted(
            &[
                "merge",
                "part1.exr",
                "part2.exr",
                "other.exr",
                "-o",
                "bad.png",
            ],
            &dir,
        ),
        "other.exr",
    );
    refused(
        &whitted(
            &[
                "merge",
                "part1.exr",
                "part2.exr",
                "nope.exr",
                "-o",
                "bad.png",
            ],
            &dir,
        ),
        "nope.exr",
    );
    assert!(!dir.join("bad.png").exists());
    // Bad tile specs.
    refused(
        &whitted(&["render", &s, "--tile", "4/3", "-o", "t.exr"], &dir),
        "column 1",
    );
    refused(
        &whitted(&["render", &s, "--tile", "1/3", "-o", "t.png"], &dir),
        ".exr",
    );
    assert!(!dir.join("t.exr").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sequences_number_their_frames_skip_what_is_done_and_match_single_frames() {
    let dir = temp_dir("frames");
    let s = scene("lecture_flyby.toml");
    let small = ["--width", "24", "--height", "16", "--samples", "1"];
    let mut a = vec!["render", &s, "--frames", "1..7x3", "-o", "seq/f_####.png"];
    a.extend(small);
    ok(&whitted(&a, &dir));
    let names: Vec<_> = (1..=7)
        .step_by(3)
        .map(|f| format!("seq/f_{f:04}.png"))
        .collect();
    for n in &names {
        assert!(dir.join(n).is_file(), "{n}");
    }
    assert!(!dir.join("seq/f_0002.png").exists());
    // The frames differ (the camera moves), and --frame N gives frame N's bytes.
    let f1 = std::fs::read(dir.join(&names[0])).unwrap();
    let f4 = std::fs::read(dir.join(&names[1])).unwrap();
    assert_ne!(f1, f4);
    let mut one = vec!["render", &s, "--frame", "4", "-o", "four.png"];
    one.extend(small);
    ok(&whitted(&one, &dir));
    assert_eq!(std::fs::read(dir.join("four.png")).unwrap(), f4);
    // A second run skips every frame; --overwrite renders them again.
    let before = std::fs::metadata(dir.join(&names[2]))
        .unwrap()
        .modified()
        .unwrap();
    let again = whitted(&a, &dir);
    ok(&again);
    assert!(String::from_utf8_lossy(&again.stderr).contains("0 rendered, 3 already on disk"));
    assert_eq!(
        std::fs::metadata(dir.join(&names[2]))
            .unwrap()
            .modified()
            .unwrap(),
        before
    );
    // Bad frame lists and a sequence into one file are refused.
    refused(
        &whitted(&["render", &s, "--frames", "1..x", "-o", "f#.png"], &dir),
        "column 4",
    );
    refused(
        &whitted(&["render", &s, "--frames", "1..3", "-o", "one.png"], &dir),
        "#",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn farm_slurm_writes_the_job_and_refuses_bad_input_first() {
    let dir = temp_dir("slurm");
    let s = scene("lecture_flyby.toml");
    let o = whitted(
        &[
            "farm",
            "slurm",
            &s,
            "--frames",
            "1..4",
            "--tiles",
            "2",
            "--out",
            "job",
            "--frames-per-task",
            "2",
        ],
        &dir,
    );
    ok(&o);
    let render = std::fs::read_to_string(dir.join("job/render.sbatch")).unwrap();
    assert!(render.contains("#SBATCH --array=0-3\n"), "{render}");
    assert!(dir.join("job/merge.sbatch").is_file() && dir.join("job/README").is_file());
    let st = whitted(&["farm", "status", "job"], &dir);
    assert_eq!(st.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&st.stdout).contains("frames merged: 0 of 4; tiles done: 0 of 8")
    );
    // A bad scene, frame list or tile count: status 2, no folder.
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[render]\nwidth = 0\n").unwrap();
    refused(
        &whitted(&["farm", "slurm", "bad.toml", "--out", "nojob"], &dir),
        "bad.toml:2:9",
    );
    refused(
        &whitted(
            &["farm", "slurm", &s, "--frames", "3..1", "--out", "nojob"],
            &dir,
        ),
        "column 4",
    );
    refused(
        &whitted(
            &[
                "farm", "slurm", &s, "--tiles", "7", "--width", "4", "--height", "4", "--out",
                "nojob",
            ],
            &dir,
        ),
        "cannot be cut",
    );
    assert!(!dir.join("nojob").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
