//! A render split over a Slurm cluster: a job array whose tasks each render a chunk of
//! consecutive frames of one tile (paying scene load and accelerator build once per
//! chunk), and a merge job that runs after it (`--dependency=afterok`). The shared file
//! system is the only channel: everything lives under the job's folder, by absolute path.
//!
//! The folder:
//!
//! | path | what |
//! |---|---|
//! | `job.toml` | the job: scene, frames, tiles, chunking (read by `farm status`) |
//! | `render.sbatch`, `merge.sbatch`, `README` | the scripts and how to submit them |
//! | `tiles/frame_NNNN.tile_II-of-NN.exr` | one tile of one frame (an OpenEXR part) |
//! | `frames/frame_NNNN.png` | a merged frame |
//! | `status/task_K.failed` | written by a task that failed (its exit status, host, time), removed when it succeeds |
//! | `logs/` | Slurm's output of every task |
//!
//! Every file is written under a temporary name and renamed, and a task skips the tiles
//! already on disk, so a task run twice (requeued after a lost node, resubmitted after a
//! cancel) renders only what is missing.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A farm job: what `farm slurm` writes, and what `farm status` reads back.
#[derive(Clone, Debug, PartialEq)]
pub struct FarmJob {
    /// The `whitted` binary the tasks run (the same path on every node).
    pub whitted: PathBuf,
    /// The scene file, absolute.
    pub scene: PathBuf,
    /// The job folder, absolute.
    pub dir: PathBuf,
    /// The frames, in order; empty: a still.
    pub frames: Vec<u32>,
    pub tiles: u32,
    pub frames_per_task: u32,
    pub cpus_per_task: u32,
    pub partition: Option<String>,
    pub time: Option<String>,
    /// Overrides passed on to every task's `render`.
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub samples: Option<u32>,
}

/// What is on disk for one tile of one frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TileState {
    Done,
    Missing,
    /// Missing, and the task that renders it failed.
    Failed,
}

/// The state of a job, from its files.
#[derive(Clone, Debug, PartialEq)]
pub struct Status {
    /// Per frame (`None` for a still): merged or not, and each tile's state.
    pub frames: Vec<(Option<u32>, bool, Vec<TileState>)>,
    /// Failed tasks: task id and the marker's text.
    pub failed: Vec<(usize, String)>,
}

/// `'text'` for a POSIX shell.
pub fn sh_quote(text: &str) -> String {
    format!("'{}'", text.replace('\'', r"'\''"))
}

fn q(p: &Path) -> String {
    sh_quote(&p.to_string_lossy())
}

impl FarmJob {
    /// The frames of each task's chunk (one chunk, `[]`, for a still).
    pub fn chunks(&self) -> Vec<Vec<u32>> {
        if self.frames.is_empty() {
            return vec![Vec::new()];
        }
        self.frames
            .chunks(self.frames_per_task.max(1) as usize)
            .map(|c| c.to_vec())
            .collect()
    }

    /// Tasks in the array: chunks × tiles. Task `k` renders chunk `k / tiles`, tile
    /// `k % tiles + 1`.
    pub fn tasks(&self) -> usize {
        self.chunks().len() * self.tiles as usize
    }

    fn frame_digits(&self) -> usize {
        let max = self.frames.iter().copied().max().unwrap_or(0);
        max.to_string().len().max(4)
    }

    fn tile_digits(&self) -> usize {
        self.tiles.to_string().len()
    }

    fn frame_name(&self, frame: Option<u32>) -> String {
        match frame {
            Some(f) => format!("frame_{f:0w$}", w = self.frame_digits()),
            None => "image".to_string(),
        }
    }

    /// Where tile `tile` of `frame` goes.
    pub fn tile_path(&self, frame: Option<u32>, tile: u32) -> PathBuf {
        self.dir.join("tiles").join(format!(
            "{}.tile_{tile:0w$}-of-{}.exr",
            self.frame_name(frame),
            self.tiles,
            w = self.tile_digits()
        ))
    }

    /// Where merged `frame` goes.
    pub fn frame_path(&self, frame: Option<u32>) -> PathBuf {
        self.dir
            .join("frames")
            .join(format!("{}.png", self.frame_name(frame)))
    }

    fn frame_options(&self) -> Vec<Option<u32>> {
        if self.frames.is_empty() {
            vec![None]
        } else {
            self.frames.iter().map(|&f| Some(f)).collect()
        }
    }

    fn overrides(&self) -> String {
        let mut s = String::new();
        for (flag, v) in [
            ("--width", self.width),
            ("--height", self.height),
            ("--samples", self.samples),
        ] {
            if let Some(v) = v {
                let _ = write!(s, " {flag} {v}");
            }
        }
        s
    }

    /// `render.sbatch`: the job array.
    pub fn render_sbatch(&self) -> String {
        let mut s = String::from("#!/bin/bash\n");
        let _ = writeln!(s, "#SBATCH --job-name=whitted-render");
        let _ = writeln!(s, "#SBATCH --array=0-{}", self.tasks() - 1);
        let _ = writeln!(s, "#SBATCH --cpus-per-task={}", self.cpus_per_task);
        let _ = writeln!(s, "#SBATCH --ntasks=1");
        let _ = writeln!(s, "#SBATCH --requeue");
        let _ = writeln!(
            s,
            "#SBATCH --output={}",
            self.dir.join("logs/render_%A_%a.out").display()
        );
        if let Some(p) = &self.partition {
            let _ = writeln!(s, "#SBATCH --partition={p}");
        }
        if let Some(t) = &self.time {
            let _ = writeln!(s, "#SBATCH --time={t}");
        }
        s.push_str(
            "# Task K renders frames CHUNKS[K / TILES] of tile K % TILES + 1. Tiles already on\n\
             # disk are skipped, so running a task again only renders what is missing.\n\
             set -u\n",
        );
        let _ = writeln!(s, "WHITTED={}", q(&self.whitted));
        let _ = writeln!(s, "SCENE={}", q(&self.scene));
        let _ = writeln!(s, "DIR={}", q(&self.dir));
        let _ = writeln!(s, "TILES={}", self.tiles);
        let chunks: Vec<String> = self
            .chunks()
            .iter()
            .map(|c| {
                let list: Vec<String> = c.iter().map(|f| f.to_string()).collect();
                format!("\"{}\"", list.join(","))
            })
            .collect();
        let _ = writeln!(s, "CHUNKS=({})", chunks.join(" "));
        s.push_str(
            "task=${SLURM_ARRAY_TASK_ID:?run it with sbatch, or set SLURM_ARRAY_TASK_ID}\n\
             chunk=$((task / TILES))\n\
             tile=$((task % TILES + 1))\n",
        );
        let _ = writeln!(
            s,
            "printf -v tilename '%0{}d' \"$tile\"",
            self.tile_digits()
        );
        s.push_str(
            "threads=${SLURM_CPUS_PER_TASK:-1}\n\
             marker=\"$DIR/status/task_$task.failed\"\n\
             mkdir -p \"$DIR/tiles\" \"$DIR/status\"\n",
        );
        let hashes = "#".repeat(self.frame_digits());
        let (frames_flag, name) = if self.frames.is_empty() {
            (String::new(), "image".to_string())
        } else {
            (
                " --frames \"${CHUNKS[$chunk]}\"".to_string(),
                format!("frame_{hashes}"),
            )
        };
        let _ = writeln!(
            s,
            "\"$WHITTED\" render \"$SCENE\"{frames_flag} --tile \"$tile/$TILES\" --threads \"$threads\"{} \\\n  -o \"$DIR/tiles/{name}.tile_$tilename-of-$TILES.exr\"",
            self.overrides()
        );
        s.push_str(
            "rc=$?\n\
             if [ \"$rc\" -ne 0 ]; then\n  \
               echo \"exit $rc on $(hostname) at $(date -u +%FT%TZ)\" > \"$marker.tmp\" && mv \"$marker.tmp\" \"$marker\"\n\
             else\n  \
               rm -f \"$marker\"\n\
             fi\n\
             exit \"$rc\"\n",
        );
        s
    }

    /// `merge.sbatch`: every frame not merged yet, from its tiles.
    pub fn merge_sbatch(&self) -> String {
        let mut s = String::from("#!/bin/bash\n");
        let _ = writeln!(s, "#SBATCH --job-name=whitted-merge");
        let _ = writeln!(s, "#SBATCH --cpus-per-task=1");
        let _ = writeln!(s, "#SBATCH --ntasks=1");
        let _ = writeln!(s, "#SBATCH --requeue");
        let _ = writeln!(
            s,
            "#SBATCH --output={}",
            self.dir.join("logs/merge_%j.out").display()
        );
        if let Some(p) = &self.partition {
            let _ = writeln!(s, "#SBATCH --partition={p}");
        }
        if let Some(t) = &self.time {
            let _ = writeln!(s, "#SBATCH --time={t}");
        }
        s.push_str("# Merges every frame whose image is not on disk yet; fails if any cannot be.\nset -u\n");
        let _ = writeln!(s, "WHITTED={}", q(&self.whitted));
        s.push_str("mkdir -p ");
        let _ = writeln!(s, "{}", q(&self.dir.join("frames")));
        s.push_str("failed=0\n");
        s.push_str("merge() { # OUT TILE...\n  out=$1; shift\n  [ -f \"$out\" ] && return 0\n  \"$WHITTED\" merge \"$@\" -o \"$out\" || failed=1\n}\n");
        for f in self.frame_options() {
            let mut line = format!("merge {}", q(&self.frame_path(f)));
            for t in 1..=self.tiles {
                line.push_str(" \\\n  ");
                line.push_str(&q(&self.tile_path(f, t)));
            }
            let _ = writeln!(s, "{line}");
        }
        s.push_str("exit $failed\n");
        s
    }

    /// `README`: the commands.
    pub fn readme(&self) -> String {
        let d = self.dir.display();
        format!(
            "A whitted render split over Slurm: {} frame(s) x {} tile(s) in {} task(s) of up to {} frame(s).\n\
             \n\
             Submit (the merge runs once every render task has succeeded):\n\
             \n  jid=$(sbatch --parsable {d}/render.sbatch)\n  sbatch --dependency=afterok:$jid {d}/merge.sbatch\n\
             \n\
             See what is done, missing or failed:\n\
             \n  {} farm status {d}\n\
             \n\
             A task that failed or was cancelled can simply be run again (resubmit the array, or\n\
             one task with --array=K): it renders only the tiles not on disk. Tiles go to\n\
             {d}/tiles, merged frames to {d}/frames, Slurm's logs to {d}/logs.\n",
            self.frames.len().max(1),
            self.tiles,
            self.tasks(),
            self.frames_per_task,
            self.whitted.display(),
        )
    }

    /// `job.toml`.
    pub fn job_toml(&self) -> String {
        let mut s =
            String::from("# Written by `whitted farm slurm`; read by `whitted farm status`.\n");
        let str_val = |p: &Path| toml::Value::String(p.to_string_lossy().into_owned()).to_string();
        let _ = writeln!(s, "whitted = {}", str_val(&self.whitted));
        let _ = writeln!(s, "scene = {}", str_val(&self.scene));
        let frames: Vec<String> = self.frames.iter().map(|f| f.to_string()).collect();
        let _ = writeln!(s, "frames = [{}]", frames.join(", "));
        let _ = writeln!(s, "tiles = {}", self.tiles);
        let _ = writeln!(s, "frames_per_task = {}", self.frames_per_task);
        let _ = writeln!(s, "cpus_per_task = {}", self.cpus_per_task);
        if let Some(p) = &self.partition {
            let _ = writeln!(s, "partition = {}", toml::Value::String(p.clone()));
        }
        if let Some(t) = &self.time {
            let _ = writeln!(s, "time = {}", toml::Value::String(t.clone()));
        }
        for (k, v) in [
            ("width", self.width),
            ("height", self.height),
            ("samples", self.samples),
        ] {
            if let Some(v) = v {
                let _ = writeln!(s, "{k} = {v}");
            }
        }
        s
    }

    /// Reads `dir/job.toml`.
    pub fn read(dir: &Path) -> Result<FarmJob, String> {
        let path = dir.join("job.toml");
        let text = std::fs::read_to_string(&path)
            .map_err(|e| format!("`{}`: {e} (is it a `farm slurm` folder?)", path.display()))?;
        let t: toml::Table = text
            .parse()
            .map_err(|e| format!("`{}`: {e}", path.display()))?;
        let bad = |k: &str| format!("`{}`: `{k}` is missing or wrong", path.display());
        let string = |k: &str| t.get(k).and_then(|v| v.as_str()).map(str::to_string);
        let int = |k: &str| {
            t.get(k)
                .and_then(|v| v.as_integer())
                .and_then(|i| u32::try_from(i).ok())
        };
        let frames = t
            .get("frames")
            .and_then(|v| v.as_array())
            .ok_or_else(|| bad("frames"))?
            .iter()
            .map(|v| v.as_integer().and_then(|i| u32::try_from(i).ok()))
            .collect::<Option<Vec<u32>>>()
            .ok_or_else(|| bad("frames"))?;
        Ok(FarmJob {
            whitted: string("whitted").ok_or_else(|| bad("whitted"))?.into(),
            scene: string("scene").ok_or_else(|| bad("scene"))?.into(),
            dir: dir.to_path_buf(),
            frames,
            tiles: int("tiles")
                .filter(|&n| n > 0)
                .ok_or_else(|| bad("tiles"))?,
            frames_per_task: int("frames_per_task")
                .filter(|&n| n > 0)
                .ok_or_else(|| bad("frames_per_task"))?,
            cpus_per_task: int("cpus_per_task").unwrap_or(1),
            partition: string("partition"),
            time: string("time"),
            width: int("width"),
            height: int("height"),
            samples: int("samples"),
        })
    }

    /// Writes the folder's scripts, README and `job.toml` (atomically each) and its
    /// subfolders.
    pub fn write(&self) -> std::io::Result<()> {
        for sub in ["tiles", "frames", "status", "logs"] {
            std::fs::create_dir_all(self.dir.join(sub))?;
        }
        let put = |name: &str, text: String, exec: bool| -> std::io::Result<()> {
            let path = self.dir.join(name);
            crate::io::image_out::write_atomically(&path, text.as_bytes())
                .map_err(|e| std::io::Error::other(e.to_string()))?;
            if exec {
                #[cfg(unix)]
                {
                    use std::os::unix::fs::PermissionsExt;
                    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))?;
                }
            }
            Ok(())
        };
        put("job.toml", self.job_toml(), false)?;
        put("render.sbatch", self.render_sbatch(), true)?;
        put("merge.sbatch", self.merge_sbatch(), true)?;
        put("README", self.readme(), false)
    }

    /// What the files say: merged frames, tiles on disk, failed tasks.
    pub fn status(&self) -> Status {
        let chunks = self.chunks();
        let mut failed = Vec::new();
        for task in 0..self.tasks() {
            let marker = self.dir.join(format!("status/task_{task}.failed"));
            if let Ok(text) = std::fs::read_to_string(&marker) {
                failed.push((task, text.trim().to_string()));
            }
        }
        let task_of = |frame: Option<u32>, tile: u32| {
            let chunk = match frame {
                None => 0,
                Some(f) => chunks.iter().position(|c| c.contains(&f)).unwrap_or(0),
            };
            chunk * self.tiles as usize + tile as usize - 1
        };
        let frames = self
            .frame_options()
            .into_iter()
            .map(|f| {
                let merged = self.frame_path(f).is_file();
                let tiles = (1..=self.tiles)
                    .map(|t| {
                        if self.tile_path(f, t).is_file() {
                            TileState::Done
                        } else if failed.iter().any(|(k, _)| *k == task_of(f, t)) {
                            TileState::Failed
                        } else {
                            TileState::Missing
                        }
                    })
                    .collect();
                (f, merged, tiles)
            })
            .collect();
        Status { frames, failed }
    }
}

impl Status {
    /// Whether every frame is merged.
    pub fn complete(&self) -> bool {
        self.frames.iter().all(|(_, merged, _)| *merged)
    }

    /// A report for people.
    pub fn report(&self) -> String {
        let mut s = String::new();
        let total = self.frames.len();
        let merged = self.frames.iter().filter(|f| f.1).count();
        let tiles: usize = self.frames.iter().map(|f| f.2.len()).sum();
        let count = |st: TileState| {
            self.frames
                .iter()
                .flat_map(|f| f.2.iter())
                .filter(|&&t| t == st)
                .count()
        };
        let _ = writeln!(
            s,
            "frames merged: {merged} of {total}; tiles done: {} of {tiles}, missing {}, failed {}",
            count(TileState::Done),
            count(TileState::Missing),
            count(TileState::Failed)
        );
        for (f, merged, ts) in &self.frames {
            let name = f.map_or("image".to_string(), |f| format!("frame {f}"));
            let list = |st: TileState| {
                ts.iter()
                    .enumerate()
                    .filter(|(_, t)| **t == st)
                    .map(|(i, _)| (i + 1).to_string())
                    .collect::<Vec<_>>()
                    .join(",")
            };
            let state = if *merged {
                "merged".to_string()
            } else if ts.iter().all(|t| *t == TileState::Done) {
                "all tiles done, not merged".to_string()
            } else {
                let mut parts = vec![format!(
                    "{} of {} tiles done",
                    ts.iter().filter(|t| **t == TileState::Done).count(),
                    ts.len()
                )];
                let (m, fl) = (list(TileState::Missing), list(TileState::Failed));
                if !m.is_empty() {
                    parts.push(format!("missing {m}"));
                }
                if !fl.is_empty() {
                    parts.push(format!("failed {fl}"));
                }
                parts.join("; ")
            };
            let _ = writeln!(s, "  {name}: {state}");
        }
        for (task, text) in &self.failed {
            let _ = writeln!(s, "task {task} failed: {text}");
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(dir: &Path) -> FarmJob {
        FarmJob {
            whitted: "/opt/whitted".into(),
            scene: "/data/it's.toml".into(),
            dir: dir.to_path_buf(),
            frames: vec![1, 2, 3, 4, 5],
            tiles: 3,
            frames_per_task: 2,
            cpus_per_task: 4,
            partition: Some("render".into()),
            time: None,
            width: Some(64),
            height: None,
            samples: None,
        }
    }

    #[test]
    fn chunks_tasks_and_names() {
        let j = job(Path::new("/farm"));
        assert_eq!(j.chunks(), vec![vec![1, 2], vec![3, 4], vec![5]]);
        assert_eq!(j.tasks(), 9);
        assert_eq!(
            j.tile_path(Some(3), 2),
            Path::new("/farm/tiles/frame_0003.tile_2-of-3.exr")
        );
        assert_eq!(
            j.frame_path(Some(3)),
            Path::new("/farm/frames/frame_0003.png")
        );
        let r = j.render_sbatch();
        assert!(r.contains("#SBATCH --array=0-8\n"), "{r}");
        assert!(r.contains("#SBATCH --requeue\n"));
        assert!(r.contains("#SBATCH --partition=render\n"));
        assert!(r.contains("CHUNKS=(\"1,2\" \"3,4\" \"5\")\n"), "{r}");
        assert!(r.contains("SCENE='/data/it'\\''s.toml'\n"), "{r}");
        assert!(r.contains(" --width 64"));
        let m = j.merge_sbatch();
        assert_eq!(m.matches("\nmerge ").count(), 5, "{m}");
    }

    #[test]
    fn job_toml_reads_back_and_status_follows_the_files() {
        let dir = std::env::temp_dir().join(format!("whitted_farm_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let j = job(&dir);
        j.write().unwrap();
        assert_eq!(FarmJob::read(&dir).unwrap(), j);
        std::fs::write(j.tile_path(Some(1), 1), b"x").unwrap();
        std::fs::write(j.frame_path(Some(2)), b"x").unwrap();
        // Task 4 is chunk 1 (frames 3, 4), tile 2.
        std::fs::write(dir.join("status/task_4.failed"), "exit 1 on n1").unwrap();
        let s = j.status();
        assert!(!s.complete());
        assert_eq!(
            s.frames[0].2,
            vec![TileState::Done, TileState::Missing, TileState::Missing]
        );
        assert!(s.frames[1].1);
        assert_eq!(s.frames[2].2[1], TileState::Failed);
        assert_eq!(s.frames[3].2[1], TileState::Failed);
        assert_eq!(s.frames[4].2[1], TileState::Missing);
        assert_eq!(s.failed, vec![(4, "exit 1 on n1".to_string())]);
        let r = s.report();
        assert!(
            r.contains("frames merged: 1 of 5; tiles done: 1 of 15, missing 12, failed 2"),
            "{r}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
