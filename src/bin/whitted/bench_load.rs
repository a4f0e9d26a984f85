//! `whitted bench load [FILE…]`: how fast mesh files load. Without files it writes a
//! curved grid of at least `--triangles` triangles as OBJ, binary PLY and GLB into a
//! temporary folder, loads each `--repeat` times through the same path as `whitted
//! render` (`io::mesh::load_mesh`: parse, checks, repairs) and prints the best and
//! median times as MB/s and triangles/s. The best run is the one to compare: on a busy
//! machine the others measure the neighbours.

use crate::{Failure, input_error};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use whitted::io::mesh::{MeshOptions, gltf, load_mesh, obj, ply};

#[derive(Args, Debug)]
pub struct LoadArgs {
    /// Mesh files to time (.obj, .ply, .gltf, .glb); none: generate OBJ, PLY and GLB.
    pub files: Vec<PathBuf>,
    /// Triangles in the generated files (rounded up to a square grid).
    #[arg(long, default_value_t = 1_000_000, value_parser = clap::value_parser!(u64).range(2..=100_000_000))]
    pub triangles: u64,
    /// Loads per file.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub repeat: u32,
    /// Keep the generated files in this folder instead of a temporary one.
    #[arg(long)]
    pub keep: Option<PathBuf>,
}

pub fn run_load(args: LoadArgs) -> Result<u8, Failure> {
    let mut files = args.files.clone();
    let mut temp = None;
    if files.is_empty() {
        let dir = match &args.keep {
            Some(d) => d.clone(),
            None => {
                let d =
                    std::env::temp_dir().join(format!("whitted-bench-load-{}", std::process::id()));
                temp = Some(d.clone());
                d
            }
        };
        files = generate(&dir, args.triangles)?;
    }
    let result = time_files(&files, args.repeat);
    if let Some(d) = temp {
        let _ = std::fs::remove_dir_all(d);
    }
    result
}

/// Writes the grid as `grid.obj`, `grid.ply` (binary little-endian) and `grid.glb`.
fn generate(dir: &Path, triangles: u64) -> Result<Vec<PathBuf>, Failure> {
    std::fs::create_dir_all(dir)
        .map_err(|e| input_error(anyhow::anyhow!("cannot create {}: {e}", dir.display())))?;
    let n = ((triangles as f64 / 2.0).sqrt().ceil() as u32).max(1);
    let (positions, tris) = whitted::bench::scenes::curved_grid(n);
    eprintln!(
        "generating a {n}x{n} grid: {} vertices, {} triangles",
        positions.len(),
        tris.len()
    );
    let mut out = Vec::new();
    for (name, bytes) in [
        ("grid.obj", obj::write_obj(&positions, &tris)),
        ("grid.ply", ply::write_binary_le(&positions, &tris)),
        ("grid.glb", gltf::write_glb(&positions, &tris)),
    ] {
        let p = dir.join(name);
        std::fs::write(&p, bytes)
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", p.display()))?;
        out.push(p);
    }
    Ok(out)
}

fn time_files(files: &[PathBuf], repeat: u32) -> Result<u8, Failure> {
    println!(
        "{:<28} {:>9} {:>11} {:>9} {:>9} {:>8} {:>10}",
        "file", "MB", "triangles", "best ms", "median", "MB/s", "Mtris/s"
    );
    for path in files {
        let bytes = std::fs::metadata(path)
            .map_err(|e| input_error(anyhow::anyhow!("{}: {e}", path.display())))?
            .len() as f64;
        let mut times: Vec<Duration> = Vec::with_capacity(repeat as usize);
        let mut count = 0;
        for _ in 0..repeat {
            let t0 = Instant::now();
            let loaded = load_mesh(path, MeshOptions::default()).map_err(input_error)?;
            times.push(t0.elapsed());
            count = loaded.mesh.triangle_count();
            drop(loaded);
        }
        times.sort();
        let best = times[0].as_secs_f64().max(1e-9);
        let median = times[times.len() / 2].as_secs_f64();
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        println!(
            "{:<28} {:>9.1} {:>11} {:>9.1} {:>9.1} {:>8.0} {:>10.2}",
            name,
            bytes / 1e6,
            count,
            best * 1e3,
            median * 1e3,
            bytes / 1e6 / best,
            count as f64 / 1e6 / best,
        );
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_files_load_with_the_asked_triangle_count() {
        let dir =
            std::env::temp_dir().join(format!("whitted-bench-load-test-{}", std::process::id()));
        let files = generate(&dir, 200).unwrap_or_else(|_| panic!("generate"));
        // 200 triangles → a 10 × 10 grid.
        for f in &files {
            let m = load_mesh(f, MeshOptions::default()).unwrap().mesh;
            assert_eq!(m.triangle_count(), 200, "{}", f.display());
            assert_eq!(m.vertex_count(), 121, "{}", f.display());
        }
        let _ = std::fs::remove_dir_all(dir);
    }
}
