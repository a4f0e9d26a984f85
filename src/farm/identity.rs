//! What makes two renders the same render: a hash of the scene file, of every file it
//! names (meshes, textures: their contents, not their paths) and of the settings the
//! render ran with (after command-line overrides). Tiles of one image must agree on it.

use crate::scene::RenderSettings;
use std::path::{Path, PathBuf};

/// 128-bit FNV-1a: not cryptographic, but stable across builds and platforms.
#[derive(Clone, Copy, Debug)]
pub struct Fnv128(u128);

impl Default for Fnv128 {
    fn default() -> Self {
        Fnv128(0x6c62_272e_07bb_0142_62b8_2175_6295_c58d)
    }
}

impl Fnv128 {
    const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013b;

    pub fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u128;
            self.0 = self.0.wrapping_mul(Self::PRIME);
        }
    }

    /// A length-prefixed field, so that `("ab", "c")` and `("a", "bc")` differ.
    pub fn field(&mut self, bytes: &[u8]) {
        self.update(&(bytes.len() as u64).to_le_bytes());
        self.update(bytes);
    }

    pub fn hex(&self) -> String {
        format!("{:032x}", self.0)
    }
}

/// The files a scene file names: every string in it that, taken relative to the scene's
/// folder (or as given when absolute), is an existing file. Sorted, without repeats.
pub fn referenced_files(scene_path: &Path, text: &str) -> Vec<PathBuf> {
    let dir = scene_path.parent().unwrap_or(Path::new(""));
    let mut out = Vec::new();
    if let Ok(table) = text.parse::<toml::Table>() {
        let mut stack: Vec<&toml::Value> = table.values().collect();
        while let Some(v) = stack.pop() {
            match v {
                toml::Value::String(s) if !s.is_empty() => {
                    let p = dir.join(s);
                    if p.is_file() {
                        out.push(p);
                    }
                }
                toml::Value::Array(a) => stack.extend(a.iter()),
                toml::Value::Table(t) => stack.extend(t.values()),
                _ => {}
            }
        }
    }
    out.sort();
    out.dedup();
    out
}

/// The identity of a render of the scene at `scene_path` (`None`: the built-in scene,
/// whose text is `builtin`) with `settings`: a hex string.
pub fn scene_identity(
    scene_path: Option<&Path>,
    builtin: &str,
    settings: &RenderSettings,
) -> std::io::Result<String> {
    let mut h = Fnv128::default();
    match scene_path {
        None => h.field(builtin.as_bytes()),
        Some(p) => {
            let bytes = std::fs::read(p)?;
            h.field(&bytes);
            if let Ok(text) = std::str::from_utf8(&bytes) {
                // Contents only: the same scene named by another path is the same scene.
                for f in referenced_files(p, text) {
                    h.field(&std::fs::read(&f)?);
                }
            }
        }
    }
    h.field(format!("{settings:?}").as_bytes());
    Ok(h.hex())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv128_matches_the_reference_values() {
        // FNV-1a 128 of "" is the offset basis; of "a" as published by the FNV authors.
        assert_eq!(Fnv128::default().hex(), "6c62272e07bb014262b821756295c58d");
        let mut h = Fnv128::default();
        h.update(b"a");
        assert_eq!(h.hex(), "d228cb696f1a8caf78912b704e4a8964");
    }

    #[test]
    fn identity_follows_the_scene_its_assets_and_settings() {
        let dir = std::env::temp_dir().join(format!("whitted_ident_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let scene = dir.join("s.toml");
        std::fs::write(dir.join("m.obj"), "v 0 0 0\n").unwrap();
        std::fs::write(&scene, "[[objects]]\ntype = \"mesh\"\nfile = \"m.obj\"\n").unwrap();
        assert_eq!(
            referenced_files(&scene, &std::fs::read_to_string(&scene).unwrap()),
            vec![dir.join("m.obj")]
        );
        let s = RenderSettings::default();
        let a = scene_identity(Some(&scene), "", &s).unwrap();
        assert_eq!(a, scene_identity(Some(&scene), "", &s).unwrap());
        std::fs::write(dir.join("m.obj"), "v 0 0 1\n").unwrap();
        let b = scene_identity(Some(&scene), "", &s).unwrap();
        assert_ne!(a, b, "a changed asset changes the identity");
        let more = RenderSettings {
            samples: 2,
            ..RenderSettings::default()
        };
        assert_ne!(b, scene_identity(Some(&scene), "", &more).unwrap());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
