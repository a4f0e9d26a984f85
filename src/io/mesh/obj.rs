//! Stage 8 — Wavefront OBJ and MTL, read by hand (tobj was tried: its errors carry no line,
//! and a hostile relative index overflows its arithmetic).
//!
//! | OBJ statement | mapped to |
//! |---|---|
//! | `v x y z [w] [r g b]` | position (`w` ignored); the optional colour (0–1, linear) becomes a vertex colour |
//! | `vt u [v [w]]` | uv (`v` up, as the texture sampler expects) |
//! | `vn x y z` | vertex normal |
//! | `f a b c …` (`v`, `v/vt`, `v//vn`, `v/vt/vn`, negative = relative) | polygon, fan-triangulated `(0, k, k+1)` |
//! | `usemtl name` | material of the faces that follow |
//! | `mtllib a.mtl …` | material libraries, relative to the OBJ file |
//! | `g`, `o`, `s`, `l`, `p`, others | groups and objects are merged into the one mesh; lines, points and unknown statements are ignored |
//!
//! | MTL statement | Whitted material |
//! |---|---|
//! | `Kd r g b` | surface colour O (`diffuse` = 1) |
//! | `map_Kd file` | image texture times `Kd` (options such as `-s` are skipped) |
//! | `Ka r g b` | `ambient` = mean of Ka (0.1 when absent) |
//! | `Ks r g b` | `specular` = mean of Ks; for illum 3, 5, 6, 7, 8: also `reflection` (`k_s`) |
//! | `Ns n` | `shininess` |
//! | `Ni n` | `ior` (used where the material refracts) |
//! | `d a` / `Tr t` (`t = 1 − a`) | illum < 4: `transmission` = 1 − a with ior 1 (a see-through sheet, no bending) |
//! | `Tf r g b` | illum 4, 6, 7, 9: `transmission` = mean of Tf (else 1 − d when given, else 1 − k_s), refracting by `Ni` |
//! | `illum 0` | colour only: `ambient` 1, `diffuse` 0, `specular` 0 |
//! | `illum 1` | diffuse only (`specular` 0) |
//! | `illum 2` | Phong (diffuse + highlight) |
//! | `illum 3..9` | as above, plus mirror (3, 5, 8) or mirror and refraction (4, 6, 7, 9); 10 is read as 2 |
//!
//! Indices must refer to elements defined earlier in the file (as the format says);
//! anything else is an error naming the line. A face with fewer than 3 vertices is skipped
//! and counted. A missing `.mtl` or texture is a warning: the default material, or the
//! plain colour, is used instead.

use super::{LoadedMesh, MeshFileError, MeshOptions, Result, TextureCache, finish, read_file};
use crate::geometry::Mesh;
use crate::io::access::{self, Limit};
use crate::math::{Color, Vec3};
use crate::shading::{Material, Pattern};
use glam::Vec2;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::path::{Path, PathBuf};

/// Loads an OBJ file and the MTL libraries it names.
pub fn load(path: &Path, options: MeshOptions) -> Result<LoadedMesh> {
    let bytes = read_file(path)?;
    let mut warnings = Vec::new();
    let mut textures = TextureCache::default();
    // The first library outside the folders references may reach: the load's error.
    let mut refused: Option<String> = None;
    let mut libraries = |name: &str, warnings: &mut Vec<String>| -> Vec<(String, Material)> {
        let read = access::resolve_reference(path, Path::new(name))
            .and_then(|file| access::read_input(&file, Limit::Text).map(|text| (file, text)));
        match read {
            Ok((file, text)) => parse_mtl(&file, &text, &mut textures, warnings),
            Err(e) if e.contains("outside the folders") => {
                refused.get_or_insert(format!("material library {e}"));
                Vec::new()
            }
            Err(e) => {
                warnings.push(format!(
                    "{}: cannot read material library `{name}`: {e}; its materials are replaced by the default",
                    path.display(),
                ));
                Vec::new()
            }
        }
    };
    let (mesh, skipped) = parse_obj(path, &bytes, &mut libraries, &mut warnings)?;
    if let Some(e) = refused.or(textures.refused) {
        return Err(MeshFileError::new(path, e));
    }
    let mesh = finish(path, mesh, skipped, options, &mut warnings)?;
    Ok(LoadedMesh { mesh, warnings })
}

/// Supplies the named materials of `mtllib NAME` (warnings go to the vector).
pub type MaterialLibraries<'a> = dyn FnMut(&str, &mut Vec<String>) -> Vec<(String, Material)> + 'a;

/// Parses OBJ text; `libraries(name)` supplies the materials of `mtllib name`. Returns the
/// mesh (not yet repaired) and the number of faces with fewer than 3 vertices skipped.
pub fn parse_obj(
    path: &Path,
    bytes: &[u8],
    libraries: &mut MaterialLibraries,
    warnings: &mut Vec<String>,
) -> Result<(Mesh, usize)> {
    let mut positions: Vec<Vec3> = Vec::new();
    let mut vertex_colors: Vec<Color> = Vec::new();
    let mut uvs: Vec<Vec2> = Vec::new();
    let mut normals: Vec<Vec3> = Vec::new();
    let mut mesh = Mesh::default();
    // One mesh vertex per distinct (v, vt, vn) triple; MISSING where a part is absent.
    let mut vertex_of: HashMap<[u32; 3], u32, BuildHasherDefault<FxHasher>> = HashMap::default();
    let mut corner_keys: Vec<[u32; 3]> = Vec::new();
    // Per position: the mesh vertex of its first (v, vt, vn) corner and that (vt, vn).
    let mut first_use: Vec<(u32, [u32; 2])> = Vec::new();
    let mut face: Vec<u32> = Vec::new();
    let (mut any_vt, mut any_vn) = (false, false);
    let mut named: HashMap<String, u32> = HashMap::new();
    let mut current_material: Option<u32> = None;
    let mut face_materials: Vec<Option<u32>> = Vec::new();
    let mut unknown_materials: Vec<String> = Vec::new();
    let mut skipped = 0usize;

    for (line_no, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line_no = line_no + 1;
        let err = |msg: String| MeshFileError::at_line(path, line_no, msg);
        let Ok(text) = std::str::from_utf8(raw) else {
            // Comments and names may be in any encoding; statements we read are ASCII.
            if raw.first().is_some_and(|&b| b == b'#') {
                continue;
            }
            let lossy = String::from_utf8_lossy(raw);
            if matches!(
                lossy.split_whitespace().next(),
                Some("v" | "vt" | "vn" | "f")
            ) {
                return Err(err("line is not valid UTF-8 text".into()));
            }
            continue;
        };
        let text = match text.as_bytes().iter().position(|&b| b == b'#') {
            Some(i) => &text[..i],
            None => text,
        };
        let mut words = text.split_ascii_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        match keyword {
            "v" => {
                let mut n = [0.0f32; 7];
                let mut count = 0;
                for w in words {
                    if count == 7 {
                        return Err(err("`v` has more than 7 numbers".into()));
                    }
                    n[count] =
                        parse_f32(w).ok_or_else(|| err(format!("bad number `{w}` in `v`")))?;
                    count += 1;
                }
                match count {
                    3 | 4 => {}
                    6 | 7 => {
                        // x y z r g b (w is never combined with colours in practice).
                        let c = if count == 6 { &n[3..6] } else { &n[4..7] };
                        if vertex_colors.len() < positions.len() {
                            vertex_colors.resize(positions.len(), Color::ONE);
                        }
                        vertex_colors.push(Color::new(c[0], c[1], c[2]));
                    }
                    _ => return Err(err(format!("`v` needs 3 coordinates, found {count}"))),
                }
                positions.push(Vec3::new(n[0], n[1], n[2]));
            }
            "vt" => {
                let mut n = [0.0f32; 2];
                let mut count = 0;
                for w in words.by_ref().take(2) {
                    n[count] =
                        parse_f32(w).ok_or_else(|| err(format!("bad number `{w}` in `vt`")))?;
                    count += 1;
                }
                if count == 0 {
                    return Err(err("`vt` needs at least 1 number".into()));
                }
                uvs.push(Vec2::new(n[0], n[1]));
            }
            "vn" => {
                let mut n = [0.0f32; 3];
                let mut count = 0;
                for w in words.by_ref().take(3) {
                    n[count] =
                        parse_f32(w).ok_or_else(|| err(format!("bad number `{w}` in `vn`")))?;
                    count += 1;
                }
                if count != 3 {
                    return Err(err(format!("`vn` needs 3 numbers, found {count}")));
                }
                normals.push(Vec3::new(n[0], n[1], n[2]));
            }
            "f" => {
                face.clear();
                for w in words {
                    let key = parse_corner(w, positions.len(), uvs.len(), normals.len())
                        .map_err(|m| err(format!("bad face vertex `{w}`: {m}")))?;
                    any_vt |= key[1] != MISSING;
                    any_vn |= key[2] != MISSING;
                    // Most positions are used with one (vt, vn) pair: remember the first
                    // per position (an array lookup); only other pairs go to the map.
                    if first_use.len() < positions.len() {
                        first_use.resize(positions.len(), (MISSING, [MISSING; 2]));
                    }
                    let slot = &mut first_use[key[0] as usize];
                    let v = if slot.0 == MISSING {
                        let next = corner_keys.len() as u32;
                        corner_keys.push(key);
                        *slot = (next, [key[1], key[2]]);
                        next
                    } else if slot.1 == [key[1], key[2]] {
                        slot.0
                    } else {
                        let next = corner_keys.len() as u32;
                        *vertex_of.entry(key).or_insert_with(|| {
                            corner_keys.push(key);
                            next
                        })
                    };
                    face.push(v);
                }
                if face.len() < 3 {
                    skipped += 1;
                    continue;
                }
                for k in 1..face.len() - 1 {
                    mesh.triangles.push([face[0], face[k], face[k + 1]]);
                    face_materials.push(current_material);
                }
            }
            "usemtl" => {
                let name = words.collect::<Vec<_>>().join(" ");
                current_material = match named.get(&name) {
                    Some(&i) => Some(i),
                    None => {
                        if !unknown_materials.contains(&name) {
                            unknown_materials.push(name);
                        }
                        None
                    }
                };
            }
            "mtllib" => {
                // File names with spaces are rare; names are split on whitespace.
                for lib in words {
                    for (name, m) in libraries(lib, warnings) {
                        let index = mesh.materials.len() as u32;
                        mesh.materials.push(m);
                        named.insert(name, index);
                    }
                }
            }
            _ => {}
        }
    }
    if !unknown_materials.is_empty() {
        warnings.push(format!(
            "{}: undefined material(s) {}: the default material is used",
            path.display(),
            unknown_materials.join(", ")
        ));
    }

    // Lay out one vertex per distinct corner.
    let n = corner_keys.len();
    mesh.positions = corner_keys
        .iter()
        .map(|k| positions[k[0] as usize])
        .collect();
    if any_vt {
        mesh.uvs = corner_keys
            .iter()
            .map(|k| uvs.get(k[1] as usize).copied().unwrap_or(Vec2::ZERO))
            .collect();
    }
    if any_vn {
        // A corner without a normal gets zero: shading falls back to the face normal.
        mesh.normals = corner_keys
            .iter()
            .map(|k| normals.get(k[2] as usize).copied().unwrap_or(Vec3::ZERO))
            .collect();
    }
    if !vertex_colors.is_empty() {
        vertex_colors.resize(positions.len(), Color::ONE);
        mesh.colors = corner_keys
            .iter()
            .map(|k| vertex_colors[k[0] as usize])
            .collect();
    }
    debug_assert_eq!(mesh.positions.len(), n);
    if face_materials.iter().any(Option::is_some) || !unknown_materials.is_empty() {
        // Faces without a (known) material get the default one, appended at the end.
        let default = mesh.materials.len() as u32;
        let mut used_default = false;
        mesh.face_materials = face_materials
            .iter()
            .map(|m| {
                m.unwrap_or_else(|| {
                    used_default = true;
                    default
                })
            })
            .collect();
        if used_default {
            mesh.materials.push(Material::default());
        }
    } else {
        // No face names a material: the object's material (or the default) is used.
        mesh.materials.clear();
    }
    Ok((mesh, skipped))
}

const MISSING: u32 = u32::MAX;

/// `v`, `v/vt`, `v//vn` or `v/vt/vn` to 0-based indices, checked against the counts so far.
fn parse_corner(
    word: &str,
    n_v: usize,
    n_vt: usize,
    n_vn: usize,
) -> std::result::Result<[u32; 3], String> {
    let mut key = [MISSING; 3];
    let counts = [n_v, n_vt, n_vn];
    let what = ["vertex", "texture coordinate", "normal"];
    for (slot, part) in word.as_bytes().split(|&b| b == b'/').enumerate() {
        if slot == 3 {
            return Err("more than 3 parts".into());
        }
        if part.is_empty() {
            if slot == 0 {
                return Err("no vertex index".into());
            }
            continue;
        }
        let i = parse_index(part)
            .ok_or_else(|| format!("`{}` is not an integer", String::from_utf8_lossy(part)))?;
        let count = counts[slot] as i64;
        // 1-based from the start, or negative: relative to the last one defined.
        let resolved = if i > 0 { i - 1 } else { count + i };
        if i == 0 || resolved < 0 || resolved >= count {
            return Err(format!(
                "{} index {i} is out of range ({count} defined so far)",
                what[slot]
            ));
        }
        key[slot] = resolved as u32;
    }
    Ok(key)
}

/// A decimal integer with an optional sign (what `i64::from_str` accepts), without its
/// generic overhead; `None` on anything else or on overflow.
#[inline]
fn parse_index(b: &[u8]) -> Option<i64> {
    let (neg, digits) = match b.first()? {
        b'-' => (true, &b[1..]),
        b'+' => (false, &b[1..]),
        _ => (false, b),
    };
    if digits.is_empty() || digits.len() > 18 {
        return std::str::from_utf8(b).ok()?.parse().ok();
    }
    let mut n: i64 = 0;
    for &d in digits {
        if !d.is_ascii_digit() {
            return None;
        }
        n = n * 10 + (d - b'0') as i64;
    }
    Some(if neg { -n } else { n })
}

#[inline]
fn parse_f32(w: &str) -> Option<f32> {
    w.parse::<f32>().ok()
}

/// Parses MTL text into named materials (see the module table). Problems are warnings:
/// a bad value leaves the key at its default.
pub fn parse_mtl(
    path: &Path,
    bytes: &[u8],
    textures: &mut TextureCache,
    warnings: &mut Vec<String>,
) -> Vec<(String, Material)> {
    let text = String::from_utf8_lossy(bytes);
    let mut out: Vec<(String, MappedMaterial)> = Vec::new();
    let mut cur: Option<(String, MtlEntry)> = None;
    let mut bad = Vec::new();
    for (line_no, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("");
        let mut words = line.split_ascii_whitespace();
        let Some(key) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        if key == "newmtl" {
            if let Some((name, e)) = cur.take() {
                out.push((name, e.into_material()));
            }
            cur = Some((rest.join(" "), MtlEntry::default()));
            continue;
        }
        let Some((_, e)) = cur.as_mut() else { continue };
        let nums = || -> Option<Vec<f32>> {
            rest.iter()
                .map(|w| w.parse::<f32>().ok().filter(|x| x.is_finite()))
                .collect()
        };
        let color = || match nums().as_deref() {
            Some([r, g, b]) => Some(Color::new(*r, *g, *b).max(Color::ZERO)),
            Some([v]) => Some(Color::splat(v.max(0.0))),
            _ => None,
        };
        let number = || match nums().as_deref() {
            Some([x]) => Some(*x),
            _ => None,
        };
        let ok = match key {
            "Kd" => color().map(|c| e.kd = c).is_some(),
            "Ka" => color().map(|c| e.ka = Some(c)).is_some(),
            "Ks" => color().map(|c| e.ks = c).is_some(),
            "Tf" => color().map(|c| e.tf = Some(c)).is_some(),
            "Ns" => number().map(|x| e.ns = x.max(0.0)).is_some(),
            "Ni" => number()
                .filter(|x| *x > 0.0 && *x <= 1000.0)
                .map(|x| e.ni = x)
                .is_some(),
            "d" => number().map(|x| e.d = Some(x.clamp(0.0, 1.0))).is_some(),
            "Tr" => number()
                .map(|x| e.d = Some(1.0 - x.clamp(0.0, 1.0)))
                .is_some(),
            "illum" => number().map(|x| e.illum = x as i32).is_some(),
            "map_Kd" => match texture_name(&rest) {
                Some(name) => {
                    e.map_kd = Some(PathBuf::from(name.replace('\\', "/")));
                    true
                }
                None => false,
            },
            _ => true, // other maps and keys are not used by the Whitted model
        };
        if !ok {
            bad.push(format!("{}:{}", path.display(), line_no + 1));
        }
    }
    if let Some((name, e)) = cur.take() {
        out.push((name, e.into_material()));
    }
    if !bad.is_empty() {
        warnings.push(format!(
            "unreadable material value(s) left at their defaults at {}",
            bad.join(", ")
        ));
    }
    out.into_iter()
        .map(|(name, mapped)| {
            let mut m = mapped.material;
            if let Some(t) = mapped
                .texture
                .and_then(|f| textures.file(path, &f, warnings))
            {
                m.pattern = Pattern::texture(t, mapped.tint);
            }
            (name, m)
        })
        .collect()
}

/// The file name of a `map_Kd` statement: the words after its options.
fn texture_name(words: &[&str]) -> Option<String> {
    // Options and how many values follow each (from the MTL specification).
    let arity = |opt: &str| match opt {
        "-blendu" | "-blendv" | "-cc" | "-clamp" | "-imfchan" | "-texres" | "-bm" | "-boost" => {
            Some(1)
        }
        "-mm" => Some(2),
        "-o" | "-s" | "-t" => Some(3),
        _ => None,
    };
    let mut i = 0;
    while i < words.len() {
        match arity(words[i]) {
            Some(n) => {
                i += 1;
                // -o/-s/-t take 1 to 3 numbers.
                let mut taken = 0;
                while taken < n && i < words.len() && words[i].parse::<f32>().is_ok() {
                    i += 1;
                    taken += 1;
                }
                if taken == 0 && n == 1 && i < words.len() {
                    i += 1; // a word value (-clamp on, -imfchan r)
                }
            }
            None => break,
        }
    }
    (i < words.len()).then(|| words[i..].join(" "))
}

/// An MTL material as read, before it is mapped.
struct MtlEntry {
    kd: Color,
    ka: Option<Color>,
    ks: Color,
    tf: Option<Color>,
    ns: f32,
    ni: f32,
    d: Option<f32>,
    illum: i32,
    map_kd: Option<PathBuf>,
}

impl Default for MtlEntry {
    fn default() -> Self {
        // The defaults of the MTL specification, except Ks (0: no highlight unless asked).
        Self {
            kd: Color::splat(0.8),
            ka: None,
            ks: Color::ZERO,
            tf: None,
            ns: 0.0,
            ni: 1.0,
            d: None,
            illum: 2,
            map_kd: None,
        }
    }
}

fn mean(c: Color) -> f32 {
    (c.x + c.y + c.z) / 3.0
}

impl MtlEntry {
    fn into_material(self) -> MappedMaterial {
        map_material(self)
    }
}

/// What [`MtlEntry::into_material`] gives: the material and its texture file, if any,
/// with the colour that tints it (`Kd`).
struct MappedMaterial {
    material: Material,
    texture: Option<PathBuf>,
    tint: Color,
}

fn map_material(e: MtlEntry) -> MappedMaterial {
    let ks = mean(e.ks).clamp(0.0, 1.0);
    let mut m = Material {
        pattern: Pattern::solid(e.kd),
        ambient: e.ka.map_or(0.1, mean),
        diffuse: 1.0,
        specular: ks,
        shininess: e.ns,
        reflection: 0.0,
        transmission: 0.0,
        ior: 1.0,
        ..Material::default()
    };
    let illum = if e.illum == 10 { 2 } else { e.illum };
    match illum {
        0 => {
            m.ambient = 1.0;
            m.diffuse = 0.0;
            m.specular = 0.0;
        }
        1 => m.specular = 0.0,
        _ => {}
    }
    let mirror = matches!(illum, 3..=9);
    let refracts = matches!(illum, 4 | 6 | 7 | 9);
    if mirror {
        m.reflection = ks;
    }
    if refracts {
        m.transmission = match (e.tf, e.d) {
            (Some(tf), _) => mean(tf),
            (None, Some(d)) => 1.0 - d,
            (None, None) => 1.0 - ks,
        }
        .clamp(0.0, 1.0);
        m.ior = e.ni;
    } else if let Some(d) = e.d.filter(|&d| d < 1.0) {
        // Dissolve: a see-through sheet, straight through.
        m.transmission = 1.0 - d;
        m.ior = 1.0;
    }
    MappedMaterial {
        material: m,
        texture: e.map_kd,
        tint: e.kd,
    }
}

/// FxHash (as in rustc): the corner map is hashed once per face corner, and FxHash is
/// several times faster than SipHash there. A file crafted for collisions costs time only
/// (never memory beyond one entry per corner), which a local renderer can afford.
#[derive(Default)]
struct FxHasher {
    hash: u64,
}

impl Hasher for FxHasher {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    #[inline]
    fn write_u32(&mut self, i: u32) {
        self.write_u64(i as u64);
    }
    #[inline]
    fn write_u64(&mut self, i: u64) {
        self.hash = (self.hash.rotate_left(5) ^ i).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    #[inline]
    fn finish(&self) -> u64 {
        self.hash
    }
}

/// Writes an OBJ of positions and triangles (for tests and the load benchmark).
pub fn write_obj(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<u8> {
    use std::fmt::Write;
    let mut s = String::with_capacity(positions.len() * 32 + triangles.len() * 24);
    for p in positions {
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    for t in triangles {
        let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s.into_bytes()
}
