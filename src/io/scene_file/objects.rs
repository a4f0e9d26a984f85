//! `[[objects]]` entries: the shape keys of each `type`, `material` and `transform`.
//!
//! Meshes (`type = "mesh"`, `type = "instance"`):
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `file` | string | required (mesh) | `.obj`, `.ply`, `.gltf` or `.glb`, relative to the scene file |
//! | `smooth` | boolean | the file's normals if any | `true`: smooth shading, normals computed if absent; `false`: flat |
//! | `of` | string | required (instance) | the `name` of an earlier mesh object to place again |
//! | `material` | name or table | the file's materials | one material for every face, overriding the file's |
//! | `transform`, `name` | as for shapes | | |
//! | `motion` | as for shapes | none | the mesh (or this instance; not inherited) moves during the shutter |

use super::error::suggest;
use super::materials::{Named, read_material};
use super::reader::{Result, Table, Value, array, fmt_vec, numbers, type_name, vec3};
use crate::geometry::{Cone, Cuboid, Cylinder, Disk, Plane, Shape, Sphere, Triangle};
use crate::io::access;
use crate::io::mesh::{MeshOptions, load_mesh};
use crate::math::{Keyframe, Motion, Transform, Vec3};
use crate::scene::{MeshObjectDesc, MovingObjectDesc, ObjectDesc, SceneDesc};
use crate::shading::Material;
use glam::{Affine3A, Mat4, Quat};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::de::DeValue;

const SHAPES: [&str; 9] = [
    "sphere", "plane", "box", "cylinder", "cone", "disk", "triangle", "mesh", "instance",
];

/// Reads one `[[objects]]` entry into `desc`: a shape into `desc.objects`, a mesh or an
/// instance into `desc.meshes` (loader warnings into `desc.warnings`).
pub fn read_object_into(
    t: Table,
    named: &Named,
    desc: &mut SceneDesc,
    loaded: &mut LoadedFiles,
) -> Result<()> {
    match t.string("type")? {
        Some(("mesh", _)) => read_mesh(t, named, desc, loaded),
        Some(("instance", _)) => read_instance(t, named, desc),
        _ => {
            let (obj, motion) = read_object(t, named, &mut desc.materials)?;
            match motion {
                None => desc.objects.push(obj),
                Some(motion) => desc.moving.push(MovingObjectDesc {
                    object: obj,
                    motion,
                }),
            }
            Ok(())
        }
    }
}

/// The mesh files a scene has loaded: (file, `smooth`) → the first mesh object made of
/// it. A file named by several mesh objects is read once and its one copy shared by all
/// of them, as instances (`shared`), however many there are.
#[derive(Default)]
pub struct LoadedFiles {
    first: HashMap<(PathBuf, Option<bool>), usize>,
}

fn read_mesh(
    mut t: Table,
    named: &Named,
    desc: &mut SceneDesc,
    loaded: &mut LoadedFiles,
) -> Result<()> {
    t.what = "mesh object".into();
    let (file, file_span) = t
        .string("file")?
        .ok_or_else(|| t.missing("file", "a .obj, .ply, .gltf or .glb file"))?;
    let smooth = match t.get("smooth") {
        None => None,
        Some(_) => Some(t.boolean("smooth", true)?),
    };
    let name = t.string("name")?.map(|(s, _)| s.to_string());
    let material = match t.get("material") {
        None => None,
        Some(_) => Some(read_material_ref(&t, named, &mut desc.materials)?),
    };
    let transform = match t.get("transform") {
        None => None,
        Some(v) => Some(read_transform(&t, v)?),
    };
    let motion = match t.get("motion") {
        None => None,
        Some(v) => Some(read_motion(&t, v)?),
    };
    t.finish()?;
    // Relative to the scene file, as a user reading the scene expects; inside its folder.
    let path = access::resolve_reference(t.src.path, Path::new(file))
        .map_err(|e| t.error(file_span.clone(), format!("cannot load mesh: {e}")))?;
    let key = (path.canonicalize().unwrap_or_else(|_| path.clone()), smooth);
    if let Some(&k) = loaded.first.get(&key) {
        desc.meshes[k].shared = true;
        let mesh = desc.meshes[k].mesh.clone();
        desc.meshes.push(MeshObjectDesc {
            name,
            mesh,
            transform,
            material,
            shared: true,
            motion,
        });
        return Ok(());
    }
    let file_mesh = load_mesh(&path, MeshOptions { smooth })
        .map_err(|e| t.error(file_span.clone(), format!("cannot load mesh: {e}")))?;
    desc.warnings.extend(file_mesh.warnings);
    loaded.first.insert(key, desc.meshes.len());
    desc.meshes.push(MeshObjectDesc {
        name,
        mesh: Arc::new(file_mesh.mesh),
        transform,
        material,
        shared: false,
        motion,
    });
    Ok(())
}

fn read_instance(mut t: Table, named: &Named, desc: &mut SceneDesc) -> Result<()> {
    t.what = "instance object".into();
    let (of, of_span) = t
        .string("of")?
        .ok_or_else(|| t.missing("of", "the name of an earlier mesh object"))?;
    let Some(k) = desc
        .meshes
        .iter()
        .position(|m| m.name.as_deref() == Some(of))
    else {
        let names: Vec<&str> = desc
            .meshes
            .iter()
            .filter_map(|m| m.name.as_deref())
            .collect();
        let e = t.error(
            of_span,
            format!("no mesh object named `{of}` before this instance"),
        );
        return Err(match suggest(of, names.iter().copied()) {
            Some(s) => e.with_help(format!("did you mean `{s}`?")),
            None => e.with_help("give the mesh object a `name` and place it earlier in the file"),
        });
    };
    let name = t.string("name")?.map(|(s, _)| s.to_string());
    let material = match t.get("material") {
        None => desc.meshes[k].material,
        Some(_) => Some(read_material_ref(&t, named, &mut desc.materials)?),
    };
    let transform = match t.get("transform") {
        None => None,
        Some(v) => Some(read_transform(&t, v)?),
    };
    // Its own motion, like its own transform: not the mesh object's.
    let motion = match t.get("motion") {
        None => None,
        Some(v) => Some(read_motion(&t, v)?),
    };
    t.finish()?;
    // Both keep the one copy of the vertices; each moves rays into it by its transform.
    desc.meshes[k].shared = true;
    let mesh = desc.meshes[k].mesh.clone();
    desc.meshes.push(MeshObjectDesc {
        name,
        mesh,
        transform,
        material,
        shared: true,
        motion,
    });
    Ok(())
}

/// A shape object, and its motion if it moves.
pub fn read_object(
    mut t: Table,
    named: &Named,
    materials: &mut Vec<Material>,
) -> Result<(ObjectDesc, Option<Motion>)> {
    let (kind, kind_span) = t
        .string("type")?
        .ok_or_else(|| t.missing("type", &format!("one of {}", SHAPES.join(", "))))?;
    t.what = format!("{kind} object");
    let t = t;
    let shape = match kind {
        "sphere" => Sphere::new(t.req_vec3("center")?, positive(&t, "radius")?).into(),
        "plane" => Plane::new(t.req_vec3("point")?, t.req_direction("normal")?).into(),
        "box" => {
            let (min, max) = (t.req_vec3("min")?, t.req_vec3("max")?);
            if !min.cmplt(max).all() {
                let span = t.get("max").map_or(t.header_span(), |v| v.span());
                return Err(t.error(
                    span,
                    format!(
                        "box `max` {} must exceed `min` {} on every axis (zero size)",
                        fmt_vec(max),
                        fmt_vec(min)
                    ),
                ));
            }
            Cuboid::new(min, max).into()
        }
        "cylinder" => {
            let (base, top) = ends(&t)?;
            Cylinder::new(
                base,
                top,
                positive(&t, "radius")?,
                t.boolean("capped", true)?,
            )
            .into()
        }
        "cone" => {
            let (base, top) = ends(&t)?;
            let non_neg = |x: f32| x >= 0.0;
            let r0 = t.number_where("base_radius", None, non_neg, "must be >= 0")?;
            let r1 = t.number_where("top_radius", Some(0.0), non_neg, "must be >= 0")?;
            if r0 + r1 <= 0.0 {
                return Err(t.error(
                    t.header_span(),
                    "cone needs a non-zero `base_radius` or `top_radius`",
                ));
            }
            Cone::new(base, top, r0, r1, t.boolean("capped", true)?).into()
        }
        "disk" => Disk::new(
            t.req_vec3("center")?,
            t.req_direction("normal")?,
            positive(&t, "radius")?,
        )
        .into(),
        "triangle" => read_triangle(&t)?,
        other => {
            let mut e = t.error(
                kind_span,
                format!(
                    "unknown object type `{other}` (expected one of: {})",
                    SHAPES.join(", ")
                ),
            );
            if let Some(s) = suggest(other, SHAPES) {
                e = e.with_help(format!("did you mean `{s}`?"));
            }
            return Err(e);
        }
    };
    let name = t.string("name")?.map(|(s, _)| s.to_string());
    let material = read_material_ref(&t, named, materials)?;
    let transform = match t.get("transform") {
        None => None,
        Some(v) => Some(read_transform(&t, v)?),
    };
    let motion = match t.get("motion") {
        None => None,
        Some(v) => {
            if kind == "plane" {
                return Err(t.error(v.span(), "a plane is unbounded and cannot move"));
            }
            Some(read_motion(&t, v)?)
        }
    };
    t.finish()?;
    Ok((
        ObjectDesc {
            name,
            shape,
            transform,
            material,
        },
        motion,
    ))
}

/// `motion = { translate = [x, y, z] }` (moved by that much per unit of time) or
/// `motion = { keyframes = [{ time, translate, rotate, scale }, ...] }`.
fn read_motion(t: &Table, v: &Value) -> Result<Motion> {
    let m = Table::new(t.src, v, "motion")?;
    let motion = match (m.get("translate"), m.get("keyframes")) {
        (Some(_), Some(k)) => {
            return Err(m.error(k.span(), "give `translate` or `keyframes`, not both"));
        }
        (Some(tr), None) => Motion::Velocity(vec3(t.src, tr, "translate")?),
        (None, Some(k)) => {
            let items = array(t.src, k, "keyframes", "an array of keyframe tables")?;
            let mut keys = Vec::with_capacity(items.len());
            for item in items {
                let kt = Table::new(t.src, item, "keyframe")?;
                let time = kt.number_where("time", None, |_| true, "is a number")?;
                if let Some(last) = keys.last().map(|k: &Keyframe| k.time)
                    && time <= last
                {
                    let span = kt.get("time").map_or(kt.header_span(), |x| x.span());
                    return Err(kt.error(
                        span,
                        format!("keyframe times must increase ({time} after {last})"),
                    ));
                }
                let r = kt.vec3("rotate", Vec3::ZERO)?;
                let scale = match kt.get("scale") {
                    None => Vec3::ONE,
                    Some(sv) => match sv.get_ref() {
                        DeValue::Array(_) => vec3(t.src, sv, "scale")?,
                        _ => Vec3::splat(super::reader::number(t.src, sv, "scale")?),
                    },
                };
                if scale.x * scale.y * scale.z == 0.0 {
                    let span = kt.get("scale").map_or(kt.header_span(), |x| x.span());
                    return Err(kt.error(span, "keyframe `scale` must not be zero on any axis"));
                }
                keys.push(Keyframe {
                    time,
                    translate: kt.vec3("translate", Vec3::ZERO)?,
                    rotate: Quat::from_rotation_z(r.z.to_radians())
                        * Quat::from_rotation_y(r.y.to_radians())
                        * Quat::from_rotation_x(r.x.to_radians()),
                    scale,
                });
                kt.finish()?;
            }
            Motion::keyframes(keys)
                .ok_or_else(|| m.error(k.span(), "`keyframes` must hold at least one keyframe"))?
        }
        (None, None) => {
            return Err(m.missing("translate", "a velocity [x, y, z], or `keyframes`"));
        }
    };
    m.finish()?;
    Ok(motion)
}

fn positive(t: &Table, key: &'static str) -> Result<f32> {
    t.number_where(key, None, |x| x > 0.0, "must be > 0")
}

fn ends(t: &Table) -> Result<(Vec3, Vec3)> {
    let (base, top) = (t.req_vec3("base")?, t.req_vec3("top")?);
    if base == top {
        let span = t.get("top").map_or(t.header_span(), |v| v.span());
        return Err(t.error(span, "`top` must differ from `base` (zero height)"));
    }
    Ok((base, top))
}

fn points3(t: &Table, key: &'static str, v: &Value) -> Result<[Vec3; 3]> {
    let items = array(t.src, v, key, "3 points")?;
    if items.len() != 3 {
        return Err(t.error(
            v.span(),
            format!("`{key}` must hold 3 points, found {}", items.len()),
        ));
    }
    Ok([
        vec3(t.src, &items[0], key)?,
        vec3(t.src, &items[1], key)?,
        vec3(t.src, &items[2], key)?,
    ])
}

fn read_triangle(t: &Table) -> Result<Shape> {
    let v = t.required("vertices", "3 points [[x, y, z], [x, y, z], [x, y, z]]")?;
    let vertices = points3(t, "vertices", v)?;
    // Written so that a NaN area is rejected too.
    if Triangle::double_area(&vertices).partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(t.error(v.span(), "triangle `vertices` are collinear (zero area)"));
    }
    let normals = match t.get("normals") {
        None => None,
        Some(nv) => {
            let n = points3(t, "normals", nv)?;
            if n.iter().any(|n| n.length_squared() == 0.0) {
                return Err(t.error(nv.span(), "triangle `normals` must be non-zero"));
            }
            Some(n)
        }
    };
    Ok(Triangle::new(vertices, normals).into())
}

fn read_material_ref(t: &Table, named: &Named, materials: &mut Vec<Material>) -> Result<usize> {
    match t.get("material") {
        None => {
            materials.push(Material::default());
            Ok(materials.len() - 1)
        }
        Some(v) => match v.get_ref() {
            DeValue::String(name) => named.index_of(name).ok_or_else(|| {
                let e = t.error(v.span(), format!("unknown material `{name}`"));
                match suggest(name, named.names.iter().map(String::as_str)) {
                    Some(s) => e.with_help(format!("did you mean `{s}`?")),
                    None if named.names.is_empty() => {
                        e.with_help("define it in a [materials.NAME] table")
                    }
                    None => e.with_help(format!("defined materials: {}", named.names.join(", "))),
                }
            }),
            DeValue::Table(_) => {
                let m = read_material(&Table::new(t.src, v, format!("material of {}", t.what))?)?;
                materials.push(m);
                Ok(materials.len() - 1)
            }
            other => Err(t.error(
                v.span(),
                format!(
                    "`material` must be a material name or an inline table, found {}",
                    type_name(other)
                ),
            )),
        },
    }
}

/// `transform`: one step table or an array of them, applied in the order listed. Each
/// step has exactly one of `translate`, `rotate` (degrees about x, then y, then z),
/// `scale` (a number or [x, y, z]) or `matrix` (4 rows of 4, last row 0 0 0 1).
fn read_transform(t: &Table, v: &Value) -> Result<Transform> {
    let steps: Vec<&Value> = match v.get_ref() {
        DeValue::Array(items) => items.iter().collect(),
        DeValue::Table(_) => vec![v],
        other => {
            return Err(t.error(
                v.span(),
                format!(
                    "`transform` must be a table or an array of tables, found {}",
                    type_name(other)
                ),
            ));
        }
    };
    let mut m = Affine3A::IDENTITY;
    for step in steps {
        let s = Table::new(t.src, step, "transform step")?;
        let keys: Vec<&str> = s.table.iter().map(|(k, _)| k.get_ref().as_ref()).collect();
        if keys.len() != 1 {
            return Err(s.error(
                step.span(),
                "each transform step needs exactly one of `translate`, `rotate`, `scale`, `matrix`",
            ));
        }
        let this = if let Some(v) = s.get("translate") {
            Affine3A::from_translation(vec3(t.src, v, "translate")?)
        } else if let Some(v) = s.get("rotate") {
            let r = vec3(t.src, v, "rotate")?;
            Affine3A::from_quat(
                Quat::from_rotation_z(r.z.to_radians())
                    * Quat::from_rotation_y(r.y.to_radians())
                    * Quat::from_rotation_x(r.x.to_radians()),
            )
        } else if let Some(v) = s.get("scale") {
            let k = match v.get_ref() {
                DeValue::Array(_) => vec3(t.src, v, "scale")?,
                _ => Vec3::splat(super::reader::number(t.src, v, "scale")?),
            };
            if k.x * k.y * k.z == 0.0 {
                return Err(s.error(
                    v.span(),
                    format!("`scale` must not be zero on any axis, found {}", fmt_vec(k)),
                ));
            }
            Affine3A::from_scale(k)
        } else if let Some(v) = s.get("matrix") {
            read_matrix(&s, v)?
        } else {
            s.finish()?;
            return Err(s.error(step.span(), "unknown transform step"));
        };
        m = this * m;
    }
    Transform::new(m).ok_or_else(|| t.error(v.span(), "`transform` is singular (not invertible)"))
}

fn read_matrix(s: &Table, v: &Value) -> Result<Affine3A> {
    let rows = array(s.src, v, "matrix", "4 rows of 4 numbers")?;
    if rows.len() != 4 {
        return Err(s.error(
            v.span(),
            format!("`matrix` must have 4 rows, found {}", rows.len()),
        ));
    }
    let mut r = [[0.0f32; 4]; 4];
    for (i, row) in rows.iter().enumerate() {
        let n = numbers(s.src, row, "matrix", 4)?;
        r[i].copy_from_slice(&n);
    }
    if r[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(s.error(
            rows[3].span(),
            "the last row of `matrix` must be [0, 0, 0, 1] (affine transforms only)",
        ));
    }
    // Rows as written; glam stores columns.
    let m = Mat4::from_cols_array_2d(&r).transpose();
    Ok(Affine3A::from_mat4(m))
}
