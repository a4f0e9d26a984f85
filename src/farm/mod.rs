//! Beyond one render on one machine: an image cut into tiles that merge to exactly the
//! image one render writes ([`tiles`], [`merge`]), renders told apart by what they
//! render ([`identity`]).

pub mod frames;
pub mod identity;
pub mod merge;
pub mod slurm;
pub mod tiles;

pub use merge::{MergeError, merge_files, write_tile};
pub use tiles::{Rect, TileSpec};

use crate::scene::RenderSettings;
use std::collections::BTreeMap;
use std::path::Path;

/// The attributes a tile of a render of `scene_path` (`None`: the built-in scene, text
/// `builtin`) with `settings` carries, for frame `frame` of a sequence (`None`: a
/// still): `scene`, `samples`, `seed`, `frame` (the tile writer adds `tile` and `size`).
pub fn tile_attributes(
    scene_path: Option<&Path>,
    builtin: &str,
    settings: &RenderSettings,
    frame: Option<u32>,
) -> std::io::Result<BTreeMap<String, String>> {
    let samples = match &settings.adaptive {
        Some(a) => format!(
            "adaptive (threshold {}, depth {})",
            a.threshold, a.max_depth
        ),
        None => settings.samples.to_string(),
    };
    Ok(BTreeMap::from([
        (
            "scene".to_string(),
            identity::scene_identity(scene_path, builtin, settings)?,
        ),
        ("samples".to_string(), samples),
        ("seed".to_string(), settings.seed.to_string()),
        (
            "frame".to_string(),
            frame.map_or("-".to_string(), |f| f.to_string()),
        ),
    ]))
}
