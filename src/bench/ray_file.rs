//! The benchmark exchange files shared with the Embree comparator
//! (`../shared/bench/README.md`): a mesh's triangles in file order, rays as 8
//! little-endian f32 (origin, direction, t_min, t_max), hits as f32 t and u32 primitive.

use crate::accel::wide::TriangleRay;
use crate::io::mesh::{MeshFileError, MeshFormat, obj, ply};
use crate::math::Vec3;
use std::path::Path;

/// Why a benchmark file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum RayFileError {
    #[error("cannot read {}: {source}", path.display())]
    Io {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Mesh(#[from] MeshFileError),
    #[error("{}: {message}", path.display())]
    Invalid {
        path: std::path::PathBuf,
        message: String,
    },
}

fn invalid(path: &Path, message: String) -> RayFileError {
    RayFileError::Invalid {
        path: path.to_path_buf(),
        message,
    }
}

fn read(path: &Path) -> Result<Vec<u8>, RayFileError> {
    std::fs::read(path).map_err(|source| RayFileError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The file's triangles in file order, with nothing dropped or repaired (a zero-area
/// triangle keeps its index and is simply never hit).
pub fn read_triangles(path: &Path) -> Result<Vec<[Vec3; 3]>, RayFileError> {
    let bytes = read(path)?;
    let (mesh, _) = match MeshFormat::from_path(path) {
        Some(MeshFormat::Ply) => ply::parse(path, &bytes)?,
        Some(MeshFormat::Obj) => {
            let mut warnings = Vec::new();
            obj::parse_obj(path, &bytes, &mut |_, _| Vec::new(), &mut warnings)?
        }
        _ => {
            return Err(invalid(
                path,
                "bench rays reads PLY or OBJ meshes (by extension)".into(),
            ));
        }
    };
    let n = mesh.positions.len();
    if let Some((face, t)) = mesh
        .triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
    {
        return Err(invalid(
            path,
            format!("triangle {face} uses vertex {t:?}, but the file has {n} vertices"),
        ));
    }
    if mesh.triangles.is_empty() {
        return Err(invalid(path, "the file has no triangles".into()));
    }
    Ok((0..mesh.triangles.len()).map(|i| mesh.corners(i)).collect())
}

/// The rays of a ray file: 8 little-endian f32 each (origin, direction, t_min, t_max).
pub fn read_rays(path: &Path) -> Result<Vec<TriangleRay>, RayFileError> {
    let bytes = read(path)?;
    if bytes.len() % 32 != 0 {
        return Err(invalid(
            path,
            format!(
                "{} bytes is not a whole number of 32-byte rays",
                bytes.len()
            ),
        ));
    }
    Ok(bytes
        .chunks_exact(32)
        .map(|r| {
            let f = |k: usize| f32::from_le_bytes(r[4 * k..4 * k + 4].try_into().unwrap());
            TriangleRay {
                origin: Vec3::new(f(0), f(1), f(2)),
                dir: Vec3::new(f(3), f(4), f(5)),
                t_min: f(6),
                t_max: f(7),
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_round_trip_and_bad_sizes_are_refused() {
        let dir = std::env::temp_dir().join(format!("whitted-rayfile-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("two.rays");
        let floats = [1.0f32, 2.0, 3.0, 0.0, 0.0, -1.0, 0.0, 10.0];
        let mut bytes: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
        bytes.extend_from_within(..);
        std::fs::write(&path, &bytes).unwrap();
        let rays = read_rays(&path).unwrap();
        assert_eq!(rays.len(), 2);
        assert_eq!(rays[1].origin, Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(rays[1].dir, Vec3::new(0.0, 0.0, -1.0));
        assert_eq!((rays[1].t_min, rays[1].t_max), (0.0, 10.0));
        std::fs::write(&path, &bytes[..33]).unwrap();
        let e = read_rays(&path).unwrap_err().to_string();
        assert!(e.contains("33 bytes"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
