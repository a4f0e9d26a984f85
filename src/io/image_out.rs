//! Image writers. The format follows the extension:
//!
//! | extension | encoding |
//! |---|---|
//! | `.png` | 8-bit RGB, sRGB-encoded, clamped |
//! | `.ppm` | binary P6, 8-bit, sRGB-encoded, clamped |
//! | `.exr` | OpenEXR, 32-bit float RGB, linear, unclamped |
//! | `.pfm` | Portable Float Map (`PF`), 32-bit float RGB, linear, unclamped |
//!
//! Files are written to a temporary file beside the target and renamed over it, so an
//! existing image is never left half-written.

use crate::sampling::Image;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Png,
    Ppm,
    Exr,
    Pfm,
}

#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("cannot tell the image format of `{0}`: use .png, .ppm, .exr or .pfm")]
    UnknownFormat(PathBuf),
    #[error("cannot encode {format:?} image: {message}")]
    Encode {
        format: ImageFormat,
        message: String,
    },
    /// The cause is in the message (and not repeated as a `source`).
    #[error("cannot write `{path}`: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("`{first}` and `{second}` name the same file: choose different output names")]
    SameFile { first: PathBuf, second: PathBuf },
}

impl ImageFormat {
    pub fn from_path(path: &Path) -> Result<Self, WriteError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("png") => Ok(ImageFormat::Png),
            Some("ppm") => Ok(ImageFormat::Ppm),
            Some("exr") => Ok(ImageFormat::Exr),
            Some("pfm") => Ok(ImageFormat::Pfm),
            _ => Err(WriteError::UnknownFormat(path.to_path_buf())),
        }
    }
}

/// Encodes `image` in `format` into memory.
pub fn encode(image: &Image, format: ImageFormat) -> Result<Vec<u8>, WriteError> {
    let enc_err = |message: String| WriteError::Encode { format, message };
    match format {
        ImageFormat::Png => {
            let rgb = image::RgbImage::from_raw(image.width, image.height, image.to_srgb8())
                .ok_or_else(|| enc_err("buffer size mismatch".into()))?;
            let mut out = std::io::Cursor::new(Vec::new());
            rgb.write_to(&mut out, image::ImageFormat::Png)
                .map_err(|e| enc_err(e.to_string()))?;
            Ok(out.into_inner())
        }
        ImageFormat::Ppm => {
            let mut out = format!("P6\n{} {}\n255\n", image.width, image.height).into_bytes();
            out.extend(image.to_srgb8());
            Ok(out)
        }
        ImageFormat::Pfm => {
            // Little-endian is a negative scale; rows run bottom to top.
            let mut out = format!("PF\n{} {}\n-1.0\n", image.width, image.height).into_bytes();
            for y in (0..image.height).rev() {
                for x in 0..image.width {
                    for v in image.get(x, y).to_array() {
                        out.extend_from_slice(&v.to_le_bytes());
                    }
                }
            }
            Ok(out)
        }
        ImageFormat::Exr => {
            use exr::prelude::*;
            let (w, h) = (image.width as usize, image.height as usize);
            let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
                let c = image.get(pos.x() as u32, pos.y() as u32);
                (c.x, c.y, c.z)
            });
            let img = exr::image::Image::from_channels((w, h), channels);
            let mut out = std::io::Cursor::new(Vec::new());
            img.write()
                .to_buffered(&mut out)
                .map_err(|e| enc_err(e.to_string()))?;
            Ok(out.into_inner())
        }
    }
}

/// Writes `image` to `path` atomically, in the format its extension names.
pub fn write_image(path: &Path, image: &Image) -> Result<(), WriteError> {
    let format = ImageFormat::from_path(path)?;
    let bytes = encode(image, format)?;
    write_atomically(path, &bytes)
}

/// Checks, before any rendering, that every path in `outputs` can be written: its
/// folder exists, is a folder and is writable (a probe file is created and removed), and
/// no two paths name the same file (compared by the real folder and the name, so
/// `depth.png` and `./depth.png` are one file). Formats are not checked here.
pub fn check_outputs(outputs: &[&Path]) -> Result<(), WriteError> {
    let mut seen: Vec<(PathBuf, &Path)> = Vec::new();
    for &path in outputs {
        let io_err = |error| WriteError::Io {
            path: path.to_path_buf(),
            error,
        };
        let dir = crate::io::access::folder_of(path);
        let real_dir = dir.canonicalize().map_err(|e| {
            io_err(std::io::Error::new(
                e.kind(),
                format!("its folder `{}`: {e}", dir.display()),
            ))
        })?;
        if !real_dir.is_dir() {
            return Err(io_err(std::io::Error::other(format!(
                "`{}` is not a folder",
                dir.display()
            ))));
        }
        let Some(name) = path.file_name() else {
            return Err(io_err(std::io::Error::other("the path names no file")));
        };
        if path.is_dir() {
            return Err(io_err(std::io::Error::other("it is a folder")));
        }
        let key = real_dir.join(name);
        if let Some((_, first)) = seen.iter().find(|(k, _)| *k == key) {
            return Err(WriteError::SameFile {
                first: first.to_path_buf(),
                second: path.to_path_buf(),
            });
        }
        seen.push((key, path));
        // Writable: the temporary file the write will use can be made there.
        let probe = temporary_path(path);
        std::fs::File::create(&probe).map_err(|e| {
            io_err(std::io::Error::new(
                e.kind(),
                format!("cannot create a file in `{}`: {e}", dir.display()),
            ))
        })?;
        let _ = std::fs::remove_file(&probe);
    }
    Ok(())
}

/// Longest file name most file systems take, in bytes.
const NAME_MAX: usize = 255;

/// The temporary file beside `path` that [`write_atomically`] writes first:
/// `.NAME.HASH.PID.tmp`, with `NAME` cut short so that the whole fits [`NAME_MAX`].
fn temporary_path(path: &Path) -> PathBuf {
    temporary_in(path, std::process::id())
}

fn temporary_in(path: &Path, pid: u32) -> PathBuf {
    let dir = crate::io::access::folder_of(path);
    let (prefix, hash) = temporary_prefix(path);
    dir.join(format!("{prefix}{hash:08x}.{pid}.tmp"))
}

/// `.NAME.` (shortened) and a hash of the whole name, shared by the temporaries of every
/// process writing `path`.
fn temporary_prefix(path: &Path) -> (String, u32) {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // FNV-1a over the whole name: two long names that share a prefix stay apart.
    let hash = name.bytes().fold(0x811c_9dc5u32, |h, b| {
        (h ^ b as u32).wrapping_mul(0x0100_0193)
    });
    // `.` + NAME + `.` + 8 hex digits + `.` + up to 10 digits of pid + `.tmp`.
    let room = NAME_MAX - (1 + 1 + 8 + 1 + 10 + 4);
    let mut cut = name.len().min(room);
    while !name.is_char_boundary(cut) {
        cut -= 1;
    }
    (format!(".{}.", &name[..cut]), hash)
}

/// Removes temporaries for `path` that earlier runs left behind (killed while writing):
/// those whose process no longer runs. Only Linux can tell (`/proc`); elsewhere nothing
/// is removed.
fn remove_stale_temporaries(path: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let dir = crate::io::access::folder_of(path);
    let (prefix, hash) = temporary_prefix(path);
    let start = format!("{prefix}{hash:08x}.");
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(&start))
            .and_then(|rest| rest.strip_suffix(".tmp"))
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        let is_file = entry.file_type().is_ok_and(|t| t.is_file());
        if is_file && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Writes `bytes` to a temporary file in `path`'s folder, then renames it over `path`.
/// Temporaries that killed runs left for the same `path` are removed first.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let io_err = |error| WriteError::Io {
        path: path.to_path_buf(),
        error,
    };
    remove_stale_temporaries(path);
    let tmp = temporary_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io_err)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("whitted-out-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_251_byte_name_is_written() {
        let d = temp_dir("long");
        let name = format!("{}.png", "a".repeat(247));
        assert_eq!(name.len(), 251);
        let path = d.join(&name);
        write_atomically(&path, b"x").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"x");
        assert!(temporary_path(&path).file_name().unwrap().len() <= NAME_MAX);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn temporaries_of_dead_processes_are_removed() {
        let d = temp_dir("stale");
        let path = d.join("out.png");
        // pid_max is at most 2^22 on Linux: this process cannot exist.
        let stale = temporary_in(&path, 99_999_999);
        let live = temporary_in(&path, 1); // init always runs
        std::fs::write(&stale, b"half").unwrap();
        std::fs::write(&live, b"other").unwrap();
        write_atomically(&path, b"x").unwrap();
        assert!(!stale.exists());
        assert!(live.exists());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn outputs_are_checked_by_file_not_by_spelling() {
        let d = temp_dir("same");
        let a = d.join("depth.png");
        let b = d.join(".").join("depth.png");
        assert!(matches!(
            check_outputs(&[&a, &b]),
            Err(WriteError::SameFile { .. })
        ));
        assert!(check_outputs(&[&a, &d.join("render.png")]).is_ok());
        let missing = d.join("nosuch").join("x.png");
        let e = check_outputs(&[&missing]).unwrap_err().to_string();
        assert!(e.contains("nosuch"), "{e}");
        assert_eq!(
            std::fs::read_dir(&d).unwrap().count(),
            0,
            "the probe is removed"
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
