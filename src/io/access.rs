//! Which files the loaders may read, and how.
//!
//! Every input file (scene, mesh, material library, glTF buffer, texture) is read through
//! [`read_input`]:
//!
//! - it must be a regular file, checked before it is opened: a FIFO, a device
//!   (`/dev/zero`), a socket or a folder is refused, so nothing blocks in `open` or reads
//!   without end;
//! - it may hold at most a stated number of bytes ([`Limit`]); the read stops there, so a
//!   file that grows while it is read is refused too.
//!
//! A file named *by another file* (a scene's `file = …`, an OBJ's `mtllib`, a glTF buffer
//! or image `uri`, an MTL `map_Kd`) must also lie inside the folder of the file that names
//! it, or inside the folder of the scene being loaded, or inside a folder the user allowed
//! ([`allow_dir`], the command line's `--allow-path DIR`); see [`resolve_reference`].
//! Paths are compared after resolving `..` and symbolic links. Files the user names
//! directly (on the command line, or a path given to a library call) are not confined.

use std::cell::RefCell;
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::RwLock;

/// The most bytes one input file may hold, by kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limit {
    /// A TOML scene file: 64 MiB.
    Scene,
    /// A mesh file or glTF buffer: 4 GiB.
    Mesh,
    /// A material library (MTL): 64 MiB.
    Text,
    /// A texture image: 512 MiB.
    Image,
}

impl Limit {
    pub const fn bytes(self) -> u64 {
        match self {
            Limit::Scene | Limit::Text => 64 << 20,
            Limit::Mesh => 4 << 30,
            Limit::Image => 512 << 20,
        }
    }
}

/// Folders every reference may reach, in addition to the referring file's.
static ALLOWED: RwLock<Vec<PathBuf>> = RwLock::new(Vec::new());

thread_local! {
    /// Folders of the scenes being loaded on this thread (innermost last).
    static SCENE_DIRS: RefCell<Vec<PathBuf>> = const { RefCell::new(Vec::new()) };
}

/// Lets every reference reach files inside `dir` (for the rest of the process).
pub fn allow_dir(dir: &Path) -> Result<(), String> {
    let canon = dir
        .canonicalize()
        .map_err(|e| format!("cannot allow `{}`: {e}", dir.display()))?;
    if !canon.is_dir() {
        return Err(format!("cannot allow `{}`: not a folder", dir.display()));
    }
    let mut allowed = ALLOWED.write().unwrap_or_else(|e| e.into_inner());
    if !allowed.contains(&canon) {
        allowed.push(canon);
    }
    Ok(())
}

/// Runs `f` with the folder of `scene` (a file) reachable by the references of the files
/// it loads, as a scene's folder is.
pub fn with_scene_dir<T>(scene: &Path, f: impl FnOnce() -> T) -> T {
    let dir = folder_of(scene).canonicalize().ok();
    let pushed = dir.is_some();
    if let Some(d) = dir {
        SCENE_DIRS.with(|s| s.borrow_mut().push(d));
    }
    struct Pop(bool);
    impl Drop for Pop {
        fn drop(&mut self) {
            if self.0 {
                SCENE_DIRS.with(|s| {
                    s.borrow_mut().pop();
                });
            }
        }
    }
    let _pop = Pop(pushed);
    f()
}

/// The folder `path` is in (`.` for a bare name).
pub fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// The file `reference` names, written in `referrer` (relative names are relative to the
/// referrer's folder), if it is one the rules of the module docs allow; otherwise a
/// message naming it and the folders it may be in.
pub fn resolve_reference(referrer: &Path, reference: &Path) -> Result<PathBuf, String> {
    let dir = folder_of(referrer);
    let joined = dir.join(reference);
    let canon = joined
        .canonicalize()
        .map_err(|e| format!("cannot read `{}`: {e}", joined.display()))?;
    let mut roots: Vec<PathBuf> = Vec::new();
    if let Ok(d) = dir.canonicalize() {
        roots.push(d);
    }
    SCENE_DIRS.with(|s| roots.extend(s.borrow().iter().cloned()));
    roots.extend(
        ALLOWED
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
            .cloned(),
    );
    if roots.iter().any(|r| canon.starts_with(r)) {
        Ok(joined)
    } else {
        Err(format!(
            "`{}` is outside the folders it may be read from ({}); pass --allow-path DIR to allow a folder",
            reference.display(),
            roots
                .iter()
                .map(|r| format!("`{}`", r.display()))
                .collect::<Vec<_>>()
                .join(", ")
        ))
    }
}

/// Reads the whole of `path`, which must be a regular file of at most `limit` bytes (see
/// the module docs). The message names neither the file nor its content: callers put it
/// after the file's name.
pub fn read_input(path: &Path, limit: Limit) -> Result<Vec<u8>, String> {
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    check_regular(&meta)?;
    let max = limit.bytes();
    if meta.len() > max {
        return Err(too_large(meta.len(), max));
    }
    let file = File::open(path).map_err(|e| e.to_string())?;
    // The name may have been replaced between the two looks.
    check_regular(&file.metadata().map_err(|e| e.to_string())?)?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > max {
        return Err(too_large(bytes.len() as u64, max));
    }
    Ok(bytes)
}

/// [`read_input`] as UTF-8 text.
pub fn read_input_text(path: &Path, limit: Limit) -> Result<String, String> {
    String::from_utf8(read_input(path, limit)?)
        .map_err(|_| "the file is not UTF-8 text (is it a binary file?)".to_string())
}

fn check_regular(meta: &std::fs::Metadata) -> Result<(), String> {
    let t = meta.file_type();
    if t.is_file() {
        return Ok(());
    }
    let what = if t.is_dir() {
        "a folder"
    } else if is_fifo(&t) {
        "a FIFO (named pipe)"
    } else {
        "not a regular file (a device, socket or pipe)"
    };
    Err(format!("{what}: only regular files are read"))
}

#[cfg(unix)]
fn is_fifo(t: &std::fs::FileType) -> bool {
    use std::os::unix::fs::FileTypeExt;
    t.is_fifo()
}

#[cfg(not(unix))]
fn is_fifo(_: &std::fs::FileType) -> bool {
    false
}

fn too_large(len: u64, max: u64) -> String {
    format!("the file holds over {max} bytes ({len} read): over the limit for this kind of file")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("whitted-access-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("sub")).unwrap();
        d
    }

    #[test]
    fn devices_and_folders_are_refused_before_reading() {
        let e = read_input(Path::new("/dev/zero"), Limit::Scene).unwrap_err();
        assert!(e.contains("not a regular file"), "{e}");
        let e = read_input(Path::new("/"), Limit::Scene).unwrap_err();
        assert!(e.starts_with("a folder"), "{e}");
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let d = temp_dir("fifo");
        let fifo = d.join("pipe.obj");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let e = read_input(&fifo, Limit::Mesh).unwrap_err();
            assert!(e.contains("FIFO"), "{e}");
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn references_stay_inside_the_referrers_folder_or_an_allowed_one() {
        let d = temp_dir("refs");
        std::fs::write(d.join("sub/a.obj"), "").unwrap();
        std::fs::write(d.join("b.mtl"), "").unwrap();
        std::fs::write(d.join("sub/c.mtl"), "").unwrap();
        let obj = d.join("sub/a.obj");
        assert!(resolve_reference(&obj, Path::new("c.mtl")).is_ok());
        let e = resolve_reference(&obj, Path::new("../b.mtl")).unwrap_err();
        assert!(e.contains("`../b.mtl` is outside"), "{e}");
        assert!(resolve_reference(&obj, Path::new("/etc/hostname")).is_err());
        // Inside the scene's folder: allowed while that scene loads.
        let scene = d.join("scene.toml");
        assert!(with_scene_dir(&scene, || resolve_reference(&obj, Path::new("../b.mtl"))).is_ok());
        assert!(resolve_reference(&obj, Path::new("../b.mtl")).is_err());
        let _ = std::fs::remove_dir_all(&d);
    }
}
