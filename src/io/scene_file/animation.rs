//! `[animation]`: the sequence's frames, camera keys, a turntable and object keys. The
//! keys are documented in `docs/scene-format.md`.

use super::error::suggest;
use super::reader::{Result, Table, Value, array, fmt_vec, number, vec3};
use crate::math::Vec3;
use crate::scene::SceneDesc;
use crate::scene::animation::{
    Animation, CameraTracks, Interpolation, ObjectTracks, Target, Track, Turntable,
};
use toml::de::DeValue;

pub fn read_animation(t: &Table, desc: &SceneDesc) -> Result<Animation> {
    let mut a = Animation::default();
    if let Some(v) = t.get("frames") {
        let items = array(t.src, v, "frames", "[first, last]")?;
        let ints: Vec<Option<i64>> = items
            .iter()
            .map(|i| match i.get_ref() {
                DeValue::Integer(n) => i64::from_str_radix(n.as_str(), n.radix()).ok(),
                _ => None,
            })
            .collect();
        match ints[..] {
            [Some(first), Some(last)] if 0 <= first && first <= last && last <= u32::MAX as i64 => {
                a.frames = Some((first as u32, last as u32));
            }
            _ => {
                return Err(t.error(
                    v.span(),
                    "`frames` must be [first, last]: two integers, 0 ≤ first ≤ last",
                ));
            }
        }
    }
    if let Some(v) = t.get("camera") {
        a.camera = read_camera_keys(&Table::new(t.src, v, "[animation.camera]")?)?;
    }
    if let Some(v) = t.get("turntable") {
        let tt = Table::new(t.src, v, "[animation.turntable]")?;
        if a.frames.is_none() {
            return Err(tt
                .error(tt.header_span(), "a turntable needs the sequence's frames")
                .with_help("add `frames = [first, last]` to [animation]"));
        }
        let axis = tt.vec3("axis", Vec3::Y)?;
        if axis.length() <= 1e-6 {
            let span = tt.get("axis").map_or(tt.header_span(), |x| x.span());
            return Err(tt.error(span, format!("`axis` {} has no direction", fmt_vec(axis))));
        }
        a.turntable = Some(Turntable {
            center: tt.req_vec3("center")?,
            axis: axis.normalize(),
            degrees: tt.number_where("degrees", Some(360.0), |_| true, "is a number")?,
        });
        tt.finish()?;
    }
    if let Some(v) = t.get("objects") {
        for item in array(
            t.src,
            v,
            "objects",
            "an array of tables ([[animation.objects]])",
        )? {
            let ot = Table::new(t.src, item, "[[animation.objects]] entry")?;
            a.objects.push(read_object_keys(&ot, desc)?);
        }
    }
    a.motion_blur = t.boolean("motion_blur", false)?;
    t.finish()?;
    Ok(a)
}

fn interpolation(t: &Table) -> Result<Interpolation> {
    Ok(t.choice(
        "interpolation",
        &Interpolation::NAMES,
        Interpolation::from_name,
    )?
    .unwrap_or_default())
}

/// The key tables of `keys`, each with its frame, frames increasing.
fn key_tables<'a, 's>(t: &Table<'a, 's>) -> Result<Vec<(f32, Table<'a, 's>)>> {
    let v = t.required("keys", "an array of key tables { frame = N, ... }")?;
    let mut out: Vec<(f32, Table)> = Vec::new();
    for item in array(t.src, v, "keys", "an array of key tables")? {
        let kt = Table::new(t.src, item, "key")?;
        let frame = kt.number_where("frame", None, |f| f >= 0.0, "must be >= 0")?;
        if let Some(&(last, _)) = out.last()
            && frame <= last
        {
            let span = kt.get("frame").map_or(kt.header_span(), |x| x.span());
            return Err(kt.error(
                span,
                format!("key frames must increase ({frame} after {last})"),
            ));
        }
        out.push((frame, kt));
    }
    if out.is_empty() {
        return Err(t.error(v.span(), "`keys` must hold at least one key"));
    }
    Ok(out)
}

fn read_camera_keys(t: &Table) -> Result<CameraTracks> {
    let interp = interpolation(t)?;
    let track = || Track {
        keys: Vec::new(),
        interpolation: interp,
    };
    let mut c = CameraTracks {
        position: track(),
        look_at: track(),
        up: track(),
        fov: Track {
            keys: Vec::new(),
            interpolation: interp,
        },
    };
    for (frame, kt) in key_tables(t)? {
        if let Some(v) = kt.get("position") {
            c.position.keys.push((frame, vec3(t.src, v, "position")?));
        }
        if let Some(v) = kt.get("look_at") {
            c.look_at.keys.push((frame, vec3(t.src, v, "look_at")?));
        }
        if let Some(v) = kt.get("up") {
            c.up.keys.push((frame, vec3(t.src, v, "up")?));
        }
        if let Some(v) = kt.get("fov") {
            let f = number(t.src, v, "fov")?;
            if f <= 0.0 || f >= 180.0 {
                return Err(kt.error(v.span(), "`fov` must be between 0 and 180 degrees"));
            }
            c.fov.keys.push((frame, f));
        }
        kt.finish()?;
    }
    t.finish()?;
    Ok(c)
}

fn scale(t: &Table, v: &Value) -> Result<Vec3> {
    let s = match v.get_ref() {
        DeValue::Array(_) => vec3(t.src, v, "scale")?,
        _ => Vec3::splat(number(t.src, v, "scale")?),
    };
    if s.x * s.y * s.z == 0.0 {
        return Err(t.error(v.span(), "`scale` must not be zero on any axis"));
    }
    Ok(s)
}

fn read_object_keys(t: &Table, desc: &SceneDesc) -> Result<ObjectTracks> {
    let (name, span) = t
        .string("name")?
        .ok_or_else(|| t.missing("name", "the `name` of the object to move"))?;
    let target = find(desc, name).ok_or_else(|| {
        let names = desc
            .objects
            .iter()
            .map(|o| o.name.as_deref())
            .chain(desc.meshes.iter().map(|m| m.name.as_deref()))
            .chain(desc.moving.iter().map(|m| m.object.name.as_deref()))
            .flatten();
        let e = t.error(
            span.clone(),
            format!("no object named `{name}` in the scene"),
        );
        match suggest(name, names) {
            Some(s) => e.with_help(format!("did you mean `{s}`?")),
            None => e.with_help("give the object a `name` in its [[objects]] entry"),
        }
    })?;
    let interp = interpolation(t)?;
    let track = || Track {
        keys: Vec::new(),
        interpolation: interp,
    };
    let mut o = ObjectTracks {
        target,
        translate: track(),
        rotate: track(),
        scale: track(),
    };
    for (frame, kt) in key_tables(t)? {
        if let Some(v) = kt.get("translate") {
            o.translate.keys.push((frame, vec3(t.src, v, "translate")?));
        }
        if let Some(v) = kt.get("rotate") {
            o.rotate.keys.push((frame, vec3(t.src, v, "rotate")?));
        }
        if let Some(v) = kt.get("scale") {
            o.scale.keys.push((frame, scale(&kt, v)?));
        }
        kt.finish()?;
    }
    t.finish()?;
    Ok(o)
}

fn find(desc: &SceneDesc, name: &str) -> Option<Target> {
    let is = |n: &Option<String>| n.as_deref() == Some(name);
    if let Some(i) = desc.objects.iter().position(|o| is(&o.name)) {
        return Some(Target::Object(i));
    }
    if let Some(i) = desc.meshes.iter().position(|m| is(&m.name)) {
        return Some(Target::Mesh(i));
    }
    desc.moving
        .iter()
        .position(|m| is(&m.object.name))
        .map(Target::Moving)
}
