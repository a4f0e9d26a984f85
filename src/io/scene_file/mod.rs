//! The TOML scene format. Reading is strict: an unknown key, a wrong type, a missing key,
//! a non-finite number or an impossible value is an error naming the file, line and column.
//! The key reference is in `docs/scene-format.md`.

mod error;
mod materials;
mod objects;
mod reader;

pub use error::SceneFileError;

use crate::accel::AccelKind;
use crate::camera::{Camera, CameraDesc, CameraError};
use crate::math::Vec3;
use crate::scene::{MAX_PIXELS, RenderSettings, SceneDesc};
use crate::shading::{Falloff, Light, PointLight};
use reader::{Result, Source, Table, array};
use std::path::Path;
use toml::de::DeTable;

/// Reads and checks the scene file at `path`.
pub fn load_scene_file(path: &Path) -> Result<SceneDesc> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| SceneFileError::unlocated(path, format!("cannot read scene file: {e}")))?;
    parse_scene(&text, path)
}

/// Parses scene text; `path` names the file in messages (and anchors relative paths).
pub fn parse_scene(text: &str, path: &Path) -> Result<SceneDesc> {
    let src = Source { path, text };
    let doc = DeTable::parse(text).map_err(|e| {
        let message = format!("TOML syntax error: {}", e.message().trim());
        match e.span() {
            Some(span) => src.error(span, message),
            None => SceneFileError::unlocated(path, message),
        }
    })?;
    let root = Table::root(&src, doc.get_ref(), doc.span());
    let mut desc = SceneDesc::default();
    if let Some(v) = root.get("render") {
        desc.render = read_render(&Table::new(&src, v, "[render]")?)?;
    }
    if let Some(v) = root.get("camera") {
        desc.camera = read_camera(&Table::new(&src, v, "[camera]")?, &desc.render)?;
    }
    let names = materials::read_named(&root)?;
    desc.materials = names.materials.clone();
    if let Some(v) = root.get("lights") {
        for item in array(&src, v, "lights", "an array of tables ([[lights]])")? {
            desc.lights
                .push(read_light(&Table::new(&src, item, "[[lights]] entry")?)?);
        }
    }
    if let Some(v) = root.get("objects") {
        for item in array(&src, v, "objects", "an array of tables ([[objects]])")? {
            let table = Table::new(&src, item, "[[objects]] entry")?;
            objects::read_object_into(table, &names, &mut desc)?;
        }
    }
    root.finish()?;
    Ok(desc)
}

fn read_render(t: &Table) -> Result<RenderSettings> {
    let d = RenderSettings::default();
    let r = RenderSettings {
        width: t.integer("width", d.width as u64, 1, 1 << 20)? as u32,
        height: t.integer("height", d.height as u64, 1, 1 << 20)? as u32,
        samples: t.integer("samples", d.samples as u64, 1, 1 << 16)? as u32,
        max_depth: t.integer("max_depth", d.max_depth as u64, 0, 1000)? as u32,
        background: t.color("background", d.background)?,
        ambient: t.color("ambient", d.ambient)?,
        accel: match t.string("accel")? {
            None => d.accel,
            Some((s, span)) => s.parse::<AccelKind>().map_err(|m| t.error(span, m))?,
        },
        seed: t.integer("seed", 0, 0, i64::MAX as u64)?,
    };
    if r.width as u64 * r.height as u64 > MAX_PIXELS {
        let span = t.get("width").map_or(t.header_span(), |v| v.span());
        return Err(t.error(
            span,
            format!(
                "image of {}x{} pixels is too large to allocate (at most {MAX_PIXELS} pixels)",
                r.width, r.height
            ),
        ));
    }
    t.finish()?;
    Ok(r)
}

fn read_camera(t: &Table, render: &RenderSettings) -> Result<CameraDesc> {
    let d = CameraDesc::default();
    let c = CameraDesc {
        position: t.req_vec3("position")?,
        look_at: t.req_vec3("look_at")?,
        up: t.vec3("up", d.up)?,
        fov_degrees: t.number_where(
            "fov",
            Some(d.fov_degrees),
            |f| f > 0.0 && f < 180.0,
            "must be between 0 and 180 degrees",
        )?,
    };
    if let Err(e) = Camera::new(&c, render.width, render.height) {
        let key = match e {
            CameraError::NoViewDirection => "look_at",
            CameraError::UpParallel => "up",
            _ => "fov",
        };
        let span = t.get(key).map_or(t.header_span(), |v| v.span());
        return Err(t.error(span, format!("degenerate camera: {e}")));
    }
    t.finish()?;
    Ok(c)
}

fn read_light(t: &Table) -> Result<Light> {
    if t.choice("type", &["point"], |s| (s == "point").then_some(()))?
        .is_none()
    {
        return Err(t.missing("type", "\"point\""));
    }
    let light = Light::Point(PointLight {
        position: t.req_vec3("position")?,
        color: t.color("color", Vec3::ONE)?,
        falloff: t
            .choice("falloff", &Falloff::NAMES, Falloff::from_name)?
            .unwrap_or_default(),
    });
    t.finish()?;
    Ok(light)
}

#[cfg(test)]
mod tests;
