//! Assembling tiles into the whole image, refusing any set of parts that would leave a
//! hole or mix renders: a missing, repeated, misplaced or foreign tile is an error that
//! names the file.

use super::tiles::TileSpec;
use crate::io::exr_parts::{ImagePart, PartError, read_part, write_part};
use crate::io::{WriteError, write_image};
use crate::sampling::Image;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The attributes two tiles of one image must agree on, besides the tile count.
pub const SAME: [&str; 5] = ["scene", "size", "samples", "seed", "frame"];

/// Why parts do not make one image.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("no tiles to merge")]
    Empty,
    #[error(transparent)]
    Read(#[from] PartError),
    #[error("`{path}`: not a whitted tile: {message}")]
    NotATile { path: PathBuf, message: String },
    #[error("`{path}`: foreign tile: its {key} is `{found}`, but `{first}` has `{expected}`")]
    Foreign {
        path: PathBuf,
        key: String,
        found: String,
        first: PathBuf,
        expected: String,
    },
    #[error("`{path}`: tile {tile} again (already in `{other}`)")]
    Duplicate {
        path: PathBuf,
        tile: TileSpec,
        other: PathBuf,
    },
    #[error(
        "`{path}`: tile {tile} covers [{}, {}) x [{}, {}), which overlaps or misses its place [{}, {}) x [{}, {})",
        .found.0, .found.2, .found.1, .found.3, .expected.0, .expected.2, .expected.1, .expected.3
    )]
    Misplaced {
        path: PathBuf,
        tile: TileSpec,
        found: (u32, u32, u32, u32),
        expected: (u32, u32, u32, u32),
    },
    #[error("tile {missing} is missing (the {given} parts given are tiles {have})")]
    Missing {
        missing: TileSpec,
        given: usize,
        have: String,
    },
    #[error(transparent)]
    Write(#[from] WriteError),
}

impl MergeError {
    /// The file the error is about, when it is about one.
    pub fn path(&self) -> Option<&Path> {
        match self {
            MergeError::NotATile { path, .. }
            | MergeError::Foreign { path, .. }
            | MergeError::Duplicate { path, .. }
            | MergeError::Misplaced { path, .. } => Some(path),
            MergeError::Read(PartError::Read { path, .. }) => Some(path),
            _ => None,
        }
    }
}

/// A tile read from disk and checked on its own: its spec and the attributes it carries.
#[derive(Clone, Debug)]
pub struct Tile {
    pub path: PathBuf,
    pub spec: TileSpec,
    pub part: ImagePart,
}

/// Reads one tile and checks that it is a whitted tile in its place.
pub fn read_tile(path: &Path) -> Result<Tile, MergeError> {
    let part = read_part(path)?;
    let not_tile = |message: String| MergeError::NotATile {
        path: path.to_path_buf(),
        message,
    };
    let spec_text = part
        .attributes
        .get("tile")
        .ok_or_else(|| not_tile("it has no `whitted.tile` attribute".into()))?;
    let spec = TileSpec::parse(spec_text)
        .map_err(|e| not_tile(format!("its `whitted.tile` is `{spec_text}`: {e}")))?;
    for key in SAME {
        if !part.attributes.contains_key(key) {
            return Err(not_tile(format!("it has no `whitted.{key}` attribute")));
        }
    }
    let size = format!("{}x{}", part.full.0, part.full.1);
    if part.attributes["size"] != size {
        return Err(not_tile(format!(
            "its `whitted.size` is `{}` but its display window is {size}",
            part.attributes["size"]
        )));
    }
    let expected = spec
        .rect(part.full.0, part.full.1)
        .map_err(|e| not_tile(e.to_string()))?;
    let (x0, y0) = part.origin;
    let found = (x0, y0, x0 + part.image.width, y0 + part.image.height);
    if found != expected {
        return Err(MergeError::Misplaced {
            path: path.to_path_buf(),
            tile: spec,
            found,
            expected,
        });
    }
    Ok(Tile {
        path: path.to_path_buf(),
        spec,
        part,
    })
}

/// Checks that `tiles` are every tile of one render exactly once, and assembles them.
pub fn assemble(tiles: &[Tile]) -> Result<Image, MergeError> {
    let first = tiles.first().ok_or(MergeError::Empty)?;
    let count = first.spec.count;
    let mut by_index: BTreeMap<u32, &Tile> = BTreeMap::new();
    for t in tiles {
        for key in SAME {
            let (found, expected) = (&t.part.attributes[key], &first.part.attributes[key]);
            if found != expected {
                return Err(MergeError::Foreign {
                    path: t.path.clone(),
                    key: key.to_string(),
                    found: found.clone(),
                    first: first.path.clone(),
                    expected: expected.clone(),
                });
            }
        }
        if t.spec.count != count {
            return Err(MergeError::Foreign {
                path: t.path.clone(),
                key: "tile count".into(),
                found: t.spec.count.to_string(),
                first: first.path.clone(),
                expected: count.to_string(),
            });
        }
        if let Some(other) = by_index.insert(t.spec.index, t) {
            return Err(MergeError::Duplicate {
                path: t.path.clone(),
                tile: t.spec,
                other: other.path.clone(),
            });
        }
    }
    if let Some(missing) = (1..=count).find(|i| !by_index.contains_key(i)) {
        return Err(MergeError::Missing {
            missing: TileSpec {
                index: missing,
                count,
            },
            given: tiles.len(),
            have: by_index
                .keys()
                .map(|i| i.to_string())
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    let (w, h) = first.part.full;
    let mut image = Image::new(w, h);
    for t in by_index.values() {
        let (x0, y0) = t.part.origin;
        let p = &t.part.image;
        for y in 0..p.height {
            for x in 0..p.width {
                image.set(x0 + x, y0 + y, p.get(x, y));
            }
        }
    }
    Ok(image)
}

/// Reads, checks and assembles the tiles at `paths`, and writes the image to `out` (any
/// format [`write_image`] knows, atomically). Nothing is written unless every check
/// passes.
pub fn merge_files(paths: &[PathBuf], out: &Path) -> Result<Image, MergeError> {
    let tiles = paths
        .iter()
        .map(|p| read_tile(p))
        .collect::<Result<Vec<_>, _>>()?;
    let image = assemble(&tiles)?;
    write_image(out, &image)?;
    Ok(image)
}

/// Writes `image`, tile `spec` of the whole image, with the attributes `attributes`
/// (besides `tile` and `size`, which this adds), to `path` atomically.
pub fn write_tile(
    path: &Path,
    image: Image,
    full: (u32, u32),
    spec: TileSpec,
    mut attributes: BTreeMap<String, String>,
) -> Result<(), MergeError> {
    let rect = spec
        .rect(full.0, full.1)
        .map_err(|e| MergeError::NotATile {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    attributes.insert("tile".into(), spec.to_string());
    attributes.insert("size".into(), format!("{}x{}", full.0, full.1));
    let part = ImagePart {
        full,
        origin: (rect.0, rect.1),
        image,
        attributes,
    };
    write_part(path, &part)?;
    Ok(())
}
