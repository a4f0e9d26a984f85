//! One entry point for every input a user can name: a scene file, or a model file
//! (`.obj`, `.ply`, `.gltf`, `.glb`) rendered on its own in a scene made to show it
//! ([`super::model`]: its camera or a framing one, a ground plane, its lights or a key and
//! a fill light, a few samples). The format is chosen by the extension.

use super::mesh::{MeshFileError, is_asset_path};
use super::model::{ModelSetup, scene_from_model};
use super::scene_file::{SceneFileError, load_scene_file, parse_scene};
use crate::scene::SceneDesc;
use crate::scene::default_scene_toml;
use std::path::Path;

/// Why [`load`] failed: the scene file's located error, or the model file's.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error(transparent)]
    Scene(#[from] SceneFileError),
    #[error(transparent)]
    Model(#[from] MeshFileError),
}

/// The formats [`load`] knows, for messages.
pub const KNOWN_FORMATS: &str = ".toml (scene), .obj, .ply, .gltf, .glb (models)";

/// Loads the scene at `path`: a model file or a TOML scene, by its extension; any other
/// extension (or none) is an error listing the known formats.
pub fn load(path: &Path) -> Result<SceneDesc, LoadError> {
    load_with(path, &ModelSetup::default())
}

/// [`load`], with a model file's scene made as `setup` says.
pub fn load_with(path: &Path, setup: &ModelSetup) -> Result<SceneDesc, LoadError> {
    let toml = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    if is_asset_path(path) {
        Ok(scene_from_model(path, setup)?)
    } else if toml {
        Ok(load_scene_file(path)?)
    } else {
        Err(SceneFileError::unlocated(
            path,
            format!(
                "not a scene or model file by its extension: the known formats are {KNOWN_FORMATS}"
            ),
        )
        .into())
    }
}

/// The built-in default scene (what `whitted render` shows with no file).
pub fn load_default() -> SceneDesc {
    parse_scene(default_scene_toml(), Path::new("<built-in scene>"))
        .expect("the built-in scene parses (tested)")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_scene_loads() {
        let desc = load_default();
        assert!(!desc.objects.is_empty());
        assert!(!desc.lights.is_empty());
    }

    #[test]
    fn a_missing_model_names_its_path() {
        let e = load(Path::new("/nonexistent/dir/model.ply")).unwrap_err();
        assert!(matches!(e, LoadError::Model(_)), "{e:?}");
        assert!(e.to_string().contains("/nonexistent/dir/model.ply"), "{e}");
    }

    #[test]
    fn an_unknown_extension_is_refused_with_the_known_formats() {
        for name in ["/nonexistent/model.3ds", "/nonexistent/scene"] {
            let e = load(Path::new(name)).unwrap_err().to_string();
            assert!(e.contains(name) && e.contains(".toml (scene), .obj"), "{e}");
        }
    }

    #[test]
    fn a_missing_scene_names_its_path() {
        let e = load(Path::new("/nonexistent/dir/scene.toml")).unwrap_err();
        assert!(matches!(e, LoadError::Scene(_)), "{e:?}");
        assert!(e.to_string().contains("/nonexistent/dir/scene.toml"), "{e}");
    }
}
