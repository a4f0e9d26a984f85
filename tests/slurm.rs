//! The farm against a real Slurm cluster (`.ci/slurm-cluster.sh` starts a single-node
//! one; `.ci/run` does so before the tests and sets `WHITTED_REQUIRE_SLURM=1`): a 4 × 2
//! job array of the animated lecture scene merges to the single-machine frames byte for
//! byte; a task cancelled mid-run and the array submitted again still give exact frames,
//! and the tiles finished before the cancel are not rendered again.
//!
//! Without a cluster (`sinfo` fails) the test says so and passes, unless
//! `WHITTED_REQUIRE_SLURM` is set.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant, SystemTime};

const BIN: &str = env!("CARGO_BIN_EXE_whitted");

fn run(cmd: &str, args: &[&str], dir: &Path) -> Output {
    Command::new(cmd)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd}: {e}"))
}

fn ok(o: Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}: {}{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn cluster_up() -> bool {
    Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .is_ok_and(|o| o.status.success() && !o.stdout.is_empty())
}

/// Waits until none of `jobs` is queued or running.
fn wait_for(jobs: &[String], dir: &Path, limit: Duration) {
    let start = Instant::now();
    loop {
        let q = ok(run(
            "squeue",
            &["-h", "-o", "%i %T", "-j", &jobs.join(",")],
            dir,
        ));
        if q.trim().is_empty() {
            return;
        }
        assert!(
            start.elapsed() < limit,
            "jobs still queued after {limit:?}:\n{q}"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

fn submit(dir: &Path, args: &[&str]) -> (String, String) {
    let out = ok(run(BIN, args, dir));
    let id = |what: &str| {
        out.lines()
            .find_map(|l| l.strip_prefix(what))
            .unwrap_or_else(|| panic!("no `{what}` in {out}"))
            .trim()
            .to_string()
    };
    (id("render job "), id("merge job "))
}

fn tiles(job: &Path) -> BTreeMap<PathBuf, (SystemTime, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::read_dir(job.join("tiles"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "exr"))
        .map(|p| {
            let m = std::fs::metadata(&p).unwrap();
            (p, (m.modified().unwrap(), m.ino()))
        })
        .collect()
}

fn assert_frames_exact(job: &Path, single: &Path, frames: &[u32]) {
    for f in frames {
        let name = format!("frame_{f:04}.png");
        let merged = std::fs::read(job.join("frames").join(&name))
            .unwrap_or_else(|e| panic!("{name} not merged in {}: {e}", job.display()));
        assert!(
            merged == std::fs::read(single.join(&name)).unwrap(),
            "{name}: the merged frame differs from the single-machine render"
        );
    }
}

#[test]
fn a_job_array_merges_to_the_single_machine_frames_and_survives_a_cancel() {
    if !cluster_up() {
        assert!(
            std::env::var_os("WHITTED_REQUIRE_SLURM").is_none(),
            "WHITTED_REQUIRE_SLURM is set but no Slurm cluster answers (`sinfo` failed)"
        );
        eprintln!("skipped: no Slurm cluster answers here (start one with .ci/slurm-cluster.sh)");
        return;
    }
    let root = std::env::temp_dir().join(format!("whitted-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let scene = format!("{}/scenes/lecture_flyby.toml", env!("CARGO_MANIFEST_DIR"));
    let size = ["--width", "48", "--height", "27", "--samples", "1"];

    // The single-machine frames.
    let mut single = vec![
        "render",
        &scene,
        "--frames",
        "1..4",
        "-o",
        "single/frame_####.png",
    ];
    single.extend(size);
    ok(run(BIN, &single, &root));

    // 4 frames × 2 tiles: an array of 8 tasks, then the merge.
    let mut args = vec![
        "farm", "slurm", &scene, "--frames", "1..4", "--tiles", "2", "--out", "a",
    ];
    args.extend(size);
    args.push("--submit");
    let (render, merge) = submit(&root, &args);
    wait_for(&[render.clone(), merge], &root, Duration::from_secs(120));
    assert_frames_exact(&root.join("a"), &root.join("single"), &[1, 2, 3, 4]);
    let status = run(BIN, &["farm", "status", "a"], &root);
    assert!(
        ok(status).contains("frames merged: 4 of 4; tiles done: 8 of 8"),
        "farm status"
    );

    // Cancel one task mid-run: 4 frames a task (2 tasks, one per tile), with larger
    // frames so that a task runs long enough to be caught between its frames.
    let big = ["--width", "480", "--height", "270", "--samples", "4"];
    let mut single = vec![
        "render",
        &scene,
        "--frames",
        "1..4",
        "-o",
        "single_big/frame_####.png",
    ];
    single.extend(big);
    ok(run(BIN, &single, &root));
    let mut args = vec![
        "farm",
        "slurm",
        &scene,
        "--frames",
        "1..4",
        "--tiles",
        "2",
        "--out",
        "b",
        "--frames-per-task",
        "4",
    ];
    args.extend(big);
    let mut with_submit = args.clone();
    with_submit.push("--submit");
    let (render, merge) = submit(&root, &with_submit);
    let job = root.join("b");
    // Task 0 renders tile 1 of frames 1..4: cancel it once its first frame is on disk
    // and before its last is.
    let first = job.join("tiles/frame_0001.tile_1-of-2.exr");
    let last = job.join("tiles/frame_0004.tile_1-of-2.exr");
    let start = Instant::now();
    while !first.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "task 0 never wrote a tile"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    ok(run("scancel", &[&format!("{render}_0")], &root));
    // The merge's dependency can no longer be met: cancel it too (a cluster with
    // `DependencyParameters=kill_invalid_depend` does so itself).
    ok(run("scancel", &[&merge], &root));
    wait_for(
        &[render.clone(), merge.clone()],
        &root,
        Duration::from_secs(120),
    );
    assert!(
        !last.exists(),
        "task 0 finished before it was cancelled: make its frames larger"
    );
    // The merge never ran (its dependency failed) and wrote nothing.
    assert!(!job.join("frames/frame_0001.png").exists());
    let done = tiles(&job);
    assert!(done.contains_key(&first));
    let status = run(BIN, &["farm", "status", "b"], &root);
    assert_eq!(status.status.code(), Some(1), "the job is not complete");
    let report = String::from_utf8_lossy(&status.stdout).into_owned();
    assert!(
        report.contains(&format!(
            "frames merged: 0 of 4; tiles done: {} of 8",
            done.len()
        )),
        "{report}"
    );
    // Submit the same job again: only the missing tiles are rendered.
    let (render, merge) = submit(&root, &with_submit);
    wait_for(&[render, merge], &root, Duration::from_secs(120));
    assert_frames_exact(&job, &root.join("single_big"), &[1, 2, 3, 4]);
    let after = tiles(&job);
    for (path, stamp) in &done {
        assert_eq!(
            after.get(path),
            Some(stamp),
            "{} was rendered again",
            path.display()
        );
    }
    assert_eq!(after.len(), 8);
    std::fs::remove_dir_all(&root).unwrap();
}
