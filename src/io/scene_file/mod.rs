//! The TOML scene format. Reading is strict: an unknown key, a wrong type, a missing key,
//! a non-finite number or an impossible value is an error naming the file, line and column.
//! The key reference is in `docs/scene-format.md`.

mod animation;
mod error;
mod materials;
mod objects;
mod reader;

pub use error::SceneFileError;

use crate::accel::AccelKind;
use crate::camera::{Camera, CameraDesc, CameraError, CameraOptics};
use crate::io::access::{self, Limit};
use crate::math::Vec3;
use crate::sampling::adaptive::{self, Adaptive};
use crate::sampling::filter::{Filter, FilterKind};
use crate::sampling::sampler::SamplerKind;
use crate::scene::{MAX_PIXELS, RenderSettings, SceneDesc};
use crate::shading::{
    AreaLight, AreaShape, DirectionalLight, ExtendedLight, Falloff, Light, PointLight, SpotLight,
};
use glam::Quat;
use reader::{Result, Source, Table, array, fmt_vec, numbers};
use std::path::Path;
use toml::de::DeTable;
use toml::de::DeValue;

/// Reads and checks the scene file at `path`.
/// The file must be a regular file of at most [`Limit::Scene`] bytes; the files it names
/// must be inside its folder ([`crate::io::access`]).
pub fn load_scene_file(path: &Path) -> Result<SceneDesc> {
    let text = access::read_input_text(path, Limit::Scene)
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
    let mut loaded = objects::LoadedFiles::default();
    if let Some(v) = root.get("render") {
        desc.render = read_render(&Table::new(&src, v, "[render]")?)?;
    }
    if let Some(v) = root.get("camera") {
        (desc.camera, desc.optics) = read_camera(&Table::new(&src, v, "[camera]")?, &desc.render)?;
    }
    let names = materials::read_named(&root)?;
    desc.materials = names.materials.clone();
    desc.material_names = names.names.clone();
    if let Some(v) = root.get("lights") {
        for item in array(&src, v, "lights", "an array of tables ([[lights]])")? {
            match read_light(&Table::new(&src, item, "[[lights]] entry")?)? {
                AnyLight::Point(l) => desc.lights.push(l),
                AnyLight::Extended(l) => desc.extended_lights.push(l),
            }
        }
    }
    if let Some(v) = root.get("objects") {
        for item in array(&src, v, "objects", "an array of tables ([[objects]])")? {
            let table = Table::new(&src, item, "[[objects]] entry")?;
            access::with_scene_dir(path, || {
                objects::read_object_into(table, &names, &mut desc, &mut loaded)
            })?;
        }
    }
    if let Some(v) = root.get("animation") {
        let t = Table::new(&src, v, "[animation]")?;
        desc.animation = Some(animation::read_animation(&t, &desc)?);
    }
    root.finish()?;
    Ok(desc)
}

fn read_render(t: &Table) -> Result<RenderSettings> {
    let d = RenderSettings::default();
    let adaptive_on = matches!(
        t.get("samples").map(|v| v.get_ref()),
        Some(DeValue::String(_))
    );
    let samples = if adaptive_on {
        let (s, span) = t.string("samples")?.expect("a string");
        if s != "adaptive" {
            return Err(t.error(
                span,
                format!(
                    "`samples` must be an integer from 1 to 65536 or \"adaptive\", found \"{s}\""
                ),
            ));
        }
        1
    } else {
        t.integer("samples", d.samples as u64, 1, 1 << 16)? as u32
    };
    let adaptive = match (t.get("adaptive"), adaptive_on) {
        (None, false) => None,
        (None, true) => Some(Adaptive::default()),
        (Some(v), false) => {
            return Err(t
                .error(
                    v.span(),
                    "`adaptive` settings given but `samples` is not \"adaptive\"",
                )
                .with_help("set `samples = \"adaptive\"` to use them"));
        }
        (Some(v), true) => Some(read_adaptive(&Table::new(t.src, v, "[render.adaptive]")?)?),
    };
    let filter_kind = t
        .choice("filter", &FilterKind::NAMES, FilterKind::from_name)?
        .unwrap_or_default();
    let radius = t.number_where(
        "filter_radius",
        Some(filter_kind.default_radius()),
        |r| r > 0.0 && r <= 16.0,
        "must be > 0 and at most 16 pixels",
    )?;
    let filter = Filter::new(filter_kind, radius);
    let r = RenderSettings {
        width: t.integer("width", d.width as u64, 1, 1 << 20)? as u32,
        height: t.integer("height", d.height as u64, 1, 1 << 20)? as u32,
        samples,
        max_depth: t.integer("max_depth", d.max_depth as u64, 0, 1000)? as u32,
        background: t.color("background", d.background)?,
        ambient: t.color("ambient", d.ambient)?,
        accel: match t.string("accel")? {
            None => d.accel,
            Some((s, span)) => s.parse::<AccelKind>().map_err(|m| t.error(span, m))?,
        },
        seed: t.integer("seed", 0, 0, i64::MAX as u64)?,
        sampler: t
            .choice("sampler", &SamplerKind::NAMES, SamplerKind::from_name)?
            .unwrap_or_default(),
        filter,
        adaptive,
        transparent_shadows: t.boolean("transparent_shadows", false)?,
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

fn read_adaptive(t: &Table) -> Result<Adaptive> {
    let d = Adaptive::default();
    let a = Adaptive {
        threshold: t.number_where("threshold", Some(d.threshold), |x| x >= 0.0, "must be >= 0")?,
        max_depth: t.integer(
            "max_depth",
            d.max_depth as u64,
            0,
            adaptive::MAX_DEPTH as u64,
        )? as u32,
    };
    t.finish()?;
    Ok(a)
}

fn read_camera(t: &Table, render: &RenderSettings) -> Result<(CameraDesc, CameraOptics)> {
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
    let o = read_optics(t, &c)?;
    t.finish()?;
    Ok((c, o))
}

/// The thin lens, shutter and motion keys of `[camera]`.
fn read_optics(t: &Table, c: &CameraDesc) -> Result<CameraOptics> {
    let d = CameraOptics::default();
    let aperture = t.number_where("aperture", Some(d.aperture), |a| a >= 0.0, "must be >= 0")?;
    let distance = match t.get("focus_distance") {
        None => None,
        Some(_) => Some(t.number_where("focus_distance", None, |f| f > 0.0, "must be > 0")?),
    };
    let focus_distance = match (t.get("focus_on"), distance) {
        (Some(v), Some(_)) => {
            return Err(t.error(v.span(), "give `focus_distance` or `focus_on`, not both"));
        }
        (Some(v), None) => {
            let p = reader::vec3(t.src, v, "focus_on")?;
            let forward = (c.look_at - c.position).normalize();
            let depth = (p - c.position).dot(forward);
            if depth.is_nan() || depth <= 0.0 {
                return Err(t.error(
                    v.span(),
                    format!("`focus_on` {} is not in front of the camera", fmt_vec(p)),
                ));
            }
            Some(depth)
        }
        (None, d) => d,
    };
    let shutter = match t.get("shutter") {
        None => d.shutter,
        Some(v) => {
            let s = numbers(t.src, v, "shutter", 2)?;
            if s[0] > s[1] {
                return Err(t.error(
                    v.span(),
                    format!("`shutter` closes ({}) before it opens ({})", s[1], s[0]),
                ));
            }
            [s[0], s[1]]
        }
    };
    let (motion, rotation) = match t.get("motion") {
        None => (None, None),
        Some(v) => {
            let m = Table::new(t.src, v, "camera motion")?;
            let tr = m
                .get("translate")
                .map(|v| reader::vec3(t.src, v, "translate"));
            let rot = m.get("rotate").map(|v| reader::vec3(t.src, v, "rotate"));
            m.finish()?;
            if tr.is_none() && rot.is_none() {
                return Err(m.missing(
                    "translate",
                    "[x, y, z] moved over the shutter, and/or `rotate` [x, y, z] degrees",
                ));
            }
            let rot = rot.transpose()?;
            if let Some(r) = rot.filter(|r| r.abs().max_element() >= 180.0) {
                let span = m.get("rotate").map_or(m.header_span(), |v| v.span());
                return Err(m
                    .error(
                        span,
                        format!(
                            "camera `rotate` {} must be within (-180, 180) degrees per axis",
                            fmt_vec(r)
                        ),
                    )
                    .with_help("the camera turns the shortest way to the orientation named"));
            }
            let rotation = rot.map(|r| {
                Quat::from_rotation_z(r.z.to_radians())
                    * Quat::from_rotation_y(r.y.to_radians())
                    * Quat::from_rotation_x(r.x.to_radians())
            });
            (tr.transpose()?, rotation)
        }
    };
    Ok(CameraOptics {
        aperture,
        focus_distance,
        shutter,
        motion,
        rotation,
    })
}

/// A `[[lights]]` entry: the lecture's point light, or one of the others.
enum AnyLight {
    Point(Light),
    Extended(ExtendedLight),
}

const LIGHT_TYPES: [&str; 4] = ["point", "spot", "directional", "area"];
const AREA_SHAPES: [&str; 3] = ["rectangle", "disk", "sphere"];

fn read_light(t: &Table) -> Result<AnyLight> {
    let Some(kind) = t.choice("type", &LIGHT_TYPES, |s| {
        LIGHT_TYPES.iter().position(|&n| n == s)
    })?
    else {
        return Err(t.missing("type", "one of point, spot, directional, area"));
    };
    let falloff = |t: &Table| -> Result<Falloff> {
        Ok(t.choice("falloff", &Falloff::NAMES, Falloff::from_name)?
            .unwrap_or_default())
    };
    let light = match LIGHT_TYPES[kind] {
        "point" => AnyLight::Point(Light::Point(PointLight {
            position: t.req_vec3("position")?,
            color: t.color("color", Vec3::ONE)?,
            falloff: falloff(t)?,
        })),
        "spot" => {
            let position = t.req_vec3("position")?;
            let direction = match (t.get("direction"), t.get("look_at")) {
                (Some(_), Some(v)) => {
                    return Err(t.error(v.span(), "give `direction` or `look_at`, not both"));
                }
                (Some(_), None) => t.req_direction("direction")?.normalize(),
                (None, Some(v)) => {
                    let at = reader::vec3(t.src, v, "look_at")?;
                    let d = (at - position).normalize_or_zero();
                    if d == Vec3::ZERO {
                        return Err(t.error(v.span(), "spot light `look_at` equals its `position`"));
                    }
                    d
                }
                (None, None) => {
                    return Err(t.missing("direction", "a non-zero vector (or `look_at`)"));
                }
            };
            let angle = t.number_where(
                "angle",
                Some(30.0),
                |a| a > 0.0 && a <= 90.0,
                "must be in (0, 90] degrees",
            )?;
            let inner = t.number_where(
                "inner_angle",
                Some(0.8 * angle),
                |a| (0.0..=angle).contains(&a),
                "must be between 0 and `angle`",
            )?;
            AnyLight::Extended(ExtendedLight::Spot(SpotLight {
                position,
                direction,
                color: t.color("color", Vec3::ONE)?,
                cos_outer: angle.to_radians().cos(),
                cos_inner: inner.to_radians().cos(),
                falloff: falloff(t)?,
            }))
        }
        "directional" => AnyLight::Extended(ExtendedLight::Directional(DirectionalLight {
            direction: t.req_direction("direction")?.normalize(),
            color: t.color("color", Vec3::ONE)?,
        })),
        _ => {
            let Some(shape) = t.choice("shape", &AREA_SHAPES, |s| {
                AREA_SHAPES.iter().position(|&n| n == s)
            })?
            else {
                return Err(t.missing("shape", "one of rectangle, disk, sphere"));
            };
            let position = t.req_vec3("position")?;
            let radius = |t: &Table| t.number_where("radius", None, |r| r > 0.0, "must be > 0");
            let shape = match AREA_SHAPES[shape] {
                "rectangle" => {
                    let (u, v) = (t.req_direction("u")?, t.req_direction("v")?);
                    if u.cross(v).length_squared()
                        <= 1e-12 * u.length_squared() * v.length_squared()
                    {
                        let span = t.get("v").map_or(t.header_span(), |x| x.span());
                        return Err(t.error(span, "rectangle light edges `u` and `v` are parallel"));
                    }
                    AreaShape::Rectangle {
                        center: position,
                        u,
                        v,
                    }
                }
                "disk" => AreaShape::Disk {
                    center: position,
                    normal: t.req_direction("normal")?.normalize(),
                    radius: radius(t)?,
                },
                _ => AreaShape::Sphere {
                    center: position,
                    radius: radius(t)?,
                },
            };
            AnyLight::Extended(ExtendedLight::Area(AreaLight {
                shape,
                color: t.color("color", Vec3::ONE)?,
                samples: t.integer("samples", 16, 1, 4096)? as u32,
                falloff: falloff(t)?,
                visible: t.boolean("visible", false)?,
            }))
        }
    };
    t.finish()?;
    Ok(light)
}

#[cfg(test)]
mod tests;
