//! `[materials.NAME]` tables and inline `material = { ... }` tables.

use super::reader::{Result, Table, Value, array, color, fmt_vec};
use crate::math::Color;
use crate::shading::{FresnelMode, Material, Pattern, PatternKind};
use toml::de::DeValue;

/// Named materials in file order; `materials[i]` is called `names[i]`.
pub struct Named {
    pub names: Vec<String>,
    pub materials: Vec<Material>,
}

impl Named {
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}

pub fn read_named(root: &Table) -> Result<Named> {
    let mut named = Named {
        names: Vec::new(),
        materials: Vec::new(),
    };
    let Some(v) = root.get("materials") else {
        return Ok(named);
    };
    let DeValue::Table(table) = v.get_ref() else {
        return Err(root.error(
            v.span(),
            "`materials` must be a table of named materials ([materials.NAME])",
        ));
    };
    for (key, value) in table.iter() {
        let name = key.get_ref().to_string();
        let t = Table::new(root.src, value, format!("[materials.{name}]"))?;
        named.materials.push(read_material(&t)?);
        named.names.push(name);
    }
    Ok(named)
}

/// The largest index of refraction read: real ones are below 5, and the Fresnel terms of
/// indices near 2e19 overflow `f32`.
pub const MAX_IOR: f32 = 1000.0;

/// Reads a material table (named or inline) and checks its keys.
pub fn read_material(t: &Table) -> Result<Material> {
    let d = Material::default();
    let unit = |x: f32| (0.0..=1.0).contains(&x);
    let non_neg = |x: f32| x >= 0.0;
    let pattern = match (t.get("color"), t.get("pattern")) {
        (Some(c), Some(p)) => {
            let _ = c;
            return Err(t.error(
                p.span(),
                format!("{} has both `color` and `pattern`: give one", t.what),
            ));
        }
        (Some(c), None) => Pattern::solid(color(t.src, c, "color")?),
        (None, Some(p)) => read_pattern(&Table::new(t.src, p, format!("pattern of {}", t.what))?)?,
        (None, None) => d.pattern.clone(),
    };
    let m = Material {
        pattern,
        ambient: t.number_where("ambient", Some(d.ambient), non_neg, "must be >= 0")?,
        diffuse: t.number_where("diffuse", Some(d.diffuse), non_neg, "must be >= 0")?,
        specular: t.number_where("specular", Some(d.specular), non_neg, "must be >= 0")?,
        shininess: t.number_where("shininess", Some(d.shininess), non_neg, "must be >= 0")?,
        reflection: t.number_where(
            "reflection",
            Some(d.reflection),
            unit,
            "must be between 0 and 1",
        )?,
        transmission: t.number_where(
            "transmission",
            Some(d.transmission),
            unit,
            "must be between 0 and 1",
        )?,
        ior: t.number_where(
            "ior",
            Some(d.ior),
            |x| x > 0.0 && x <= MAX_IOR,
            "must be > 0 and at most 1000",
        )?,
        fresnel: read_fresnel(t)?,
        absorption: Color::ZERO,
        emission: Color::ZERO,
    };
    let mut m = m;
    if m.fresnel != FresnelMode::Off
        && let Some(v) = t.get("reflection")
    {
        return Err(t.error(
            v.span(),
            "`reflection` cannot be combined with `fresnel`: the Fresnel term sets it",
        ));
    }
    if let Some(v) = t.get("emission") {
        let e = color(t.src, v, "emission")?;
        if e.is_nan() || e.min_element() < 0.0 {
            return Err(t.error(
                v.span(),
                format!("`emission` must be >= 0 per channel, found {}", fmt_vec(e)),
            ));
        }
        m.emission = e;
    }
    if let Some(v) = t.get("absorption") {
        if !m.is_transparent() {
            return Err(t.error(
                v.span(),
                "`absorption` acts inside transparent objects: give `transmission` > 0",
            ));
        }
        let a = Table::new(t.src, v, format!("absorption of {}", t.what))?;
        let cv = a.required("color", "what is left of [r, g, b], each in (0, 1]")?;
        let c = color(t.src, cv, "color")?;
        if !(c.min_element() > 0.0 && c.max_element() <= 1.0) {
            return Err(a.error(
                cv.span(),
                format!(
                    "absorption `color` must be in (0, 1] per channel, found {}",
                    fmt_vec(c)
                ),
            ));
        }
        let distance = a.number_where("distance", None, |x| x > 0.0, "must be > 0")?;
        a.finish()?;
        m.absorption = Material::absorption_from(c, distance);
    }
    t.finish()?;
    Ok(m)
}

/// `fresnel = true` (exact), `false`, `"exact"` or `"schlick"`.
fn read_fresnel(t: &Table) -> Result<FresnelMode> {
    let Some(v) = t.get("fresnel") else {
        return Ok(FresnelMode::Off);
    };
    match v.get_ref() {
        DeValue::Boolean(true) => Ok(FresnelMode::Exact),
        DeValue::Boolean(false) => Ok(FresnelMode::Off),
        DeValue::String(s) if s == "exact" => Ok(FresnelMode::Exact),
        DeValue::String(s) if s == "schlick" => Ok(FresnelMode::Schlick),
        other => Err(t.error(
            v.span(),
            format!(
                "`fresnel` must be true, false, \"exact\" or \"schlick\", found {}",
                match other {
                    DeValue::String(s) => format!("\"{s}\""),
                    o => super::reader::type_name(o).to_string(),
                }
            ),
        )),
    }
}

fn read_pattern(t: &Table) -> Result<Pattern> {
    let kind = t
        .choice("type", &PatternKind::NAMES, PatternKind::from_name)?
        .ok_or_else(|| t.missing("type", "one of checker, stripes, gradient, rings"))?;
    let colors_value: &Value = t.required("colors", "two colours, [[r, g, b], [r, g, b]]")?;
    let items = array(t.src, colors_value, "colors", "two colours")?;
    if items.len() != 2 {
        return Err(t.error(
            colors_value.span(),
            format!(
                "`colors` must hold exactly 2 colours, found {}",
                items.len()
            ),
        ));
    }
    let colors = [
        color(t.src, &items[0], "colors")?,
        color(t.src, &items[1], "colors")?,
    ];
    let size = t.number_where("size", Some(1.0), |s| s > 0.0, "must be > 0")?;
    t.finish()?;
    Ok(Pattern::new(kind, colors, size))
}
