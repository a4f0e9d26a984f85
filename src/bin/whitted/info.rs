//! `whitted info FILE`: what a model or scene file holds, and what of it was not read.

use crate::{Failure, count, input_error, load};
use std::path::Path;
use whitted::io::mesh::{MeshFormat, is_asset_path};
use whitted::io::model::load_asset;
use whitted::math::{Aabb, Vec3};
use whitted::scene::Scene;

pub fn run_info(path: &Path) -> Result<u8, Failure> {
    let text = if is_asset_path(path) {
        model_info(path)?
    } else {
        scene_info(path)?
    };
    print!("{text}");
    Ok(0)
}

fn v3(v: Vec3) -> String {
    format!("({:.4}, {:.4}, {:.4})", v.x, v.y, v.z)
}

fn bounds_line(b: Aabb) -> String {
    format!(
        "bounds:    {} to {}, size {}",
        v3(b.min),
        v3(b.max),
        v3(b.max - b.min)
    )
}

fn model_info(path: &Path) -> Result<String, Failure> {
    let a = load_asset(path).map_err(input_error)?;
    let format = match a.format {
        MeshFormat::Obj => "Wavefront OBJ",
        MeshFormat::Ply => "PLY",
        MeshFormat::Gltf => "glTF 2.0",
    };
    let mut s = format!("{}: {format}\n", path.display());
    let meshes = a.meshes();
    let placements = if a.parts.len() == meshes {
        String::new()
    } else {
        format!(", {} placed", a.parts.len())
    };
    s += &format!(
        "triangles: {} in {}{placements}\n",
        a.triangles(),
        count(meshes, "mesh", "meshes")
    );
    s += &(bounds_line(a.bounds()) + "\n");
    let names = if a.material_names.is_empty() {
        String::new()
    } else {
        format!(": {}", a.material_names.join(", "))
    };
    s += &format!(
        "materials: {}{names}\n",
        count(a.materials(), "material", "materials")
    );
    s += &match (&a.camera, a.cameras) {
        (Some((c, _)), n) => format!(
            "cameras:   {} (rendering uses the first: at {}, fov {:.1}°)\n",
            n,
            v3(c.position),
            c.fov_degrees
        ),
        (None, 0) => "cameras:   none (rendering frames the model)\n".into(),
        (None, n) => format!("cameras:   {n}, none usable (rendering frames the model)\n"),
    };
    s += &if a.lights.is_empty() {
        "lights:    none (rendering adds a key and a fill light)\n".to_string()
    } else {
        let kinds: Vec<String> = a
            .lights
            .iter()
            .map(|l| format!("{:?}", l.kind).to_lowercase())
            .collect();
        format!("lights:    {} ({})\n", a.lights.len(), kinds.join(", "))
    };
    for w in &a.warnings {
        s += &format!("warning: {w}\n");
    }
    Ok(s)
}

fn scene_info(path: &Path) -> Result<String, Failure> {
    let desc = load(Some(path))?;
    let scene =
        Scene::build(desc).map_err(|e| input_error(anyhow::anyhow!("{}: {e}", path.display())))?;
    let mut s = format!("{}: scene\n", path.display());
    s += &format!("contents:  {}\n", crate::validate_summary(&scene));
    use whitted::geometry::Shape;
    let triangles: usize = scene
        .primitives
        .iter()
        .map(|p| match &p.shape {
            Shape::Triangle(_) | Shape::MeshTriangle(_) => 1,
            Shape::MeshInstance(m) => m.blas.triangles.len(),
            _ => 0,
        })
        .sum();
    s += &format!("triangles: {triangles}\n");
    s += &(bounds_line(scene.bounds()) + " (finite objects)\n");
    Ok(s)
}
