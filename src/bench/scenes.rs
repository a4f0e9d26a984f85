//! Scenes generated for benchmarks and tests: random spheres at constant density, a
//! rippled torus mesh, a curved grid of triangles. Deterministic for a given seed.

use crate::camera::CameraDesc;
use crate::geometry::{Mesh, Sphere};
use crate::math::{Rng, Vec3};
use crate::scene::SceneDesc;
use crate::shading::{Light, Material};
use std::sync::Arc;

/// `n` random spheres in a cube whose side grows as n^(1/3) (constant density), a camera
/// outside looking at its centre and a point light above.
pub fn random_spheres(n: usize, seed: u64) -> SceneDesc {
    let mut rng = Rng::new(seed);
    let side = 4.0 * (n as f32).cbrt();
    let mut desc = SceneDesc::default();
    let m = desc.add_material(Material::default());
    for _ in 0..n {
        let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * side
            - Vec3::splat(side / 2.0);
        desc.add_object(Sphere::new(c, 0.3 + 0.5 * rng.next_f32()), m);
    }
    desc.camera = CameraDesc {
        position: Vec3::new(0.3, 0.4, 1.6) * side,
        look_at: Vec3::ZERO,
        ..CameraDesc::default()
    };
    desc.lights
        .push(Light::point(Vec3::new(0.2, 2.0, 0.5) * side, Vec3::ONE));
    desc
}

/// A closed torus of `nu × nv × 2` triangles with a ripple (so that the surface is not
/// trivially smooth), a camera looking at it from above the side, and a light.
pub fn torus_scene(nu: u32, nv: u32) -> SceneDesc {
    let (big, small) = (3.0f32, 1.0f32);
    let mut positions = Vec::with_capacity((nu * nv) as usize);
    for i in 0..nu {
        let u = i as f32 / nu as f32 * std::f32::consts::TAU;
        for j in 0..nv {
            let v = j as f32 / nv as f32 * std::f32::consts::TAU;
            let r = small * (1.0 + 0.08 * (7.0 * u).sin() * (5.0 * v).cos());
            positions.push(Vec3::new(
                (big + r * v.cos()) * u.cos(),
                r * v.sin(),
                (big + r * v.cos()) * u.sin(),
            ));
        }
    }
    let idx = |i: u32, j: u32| (i % nu) * nv + (j % nv);
    let mut triangles = Vec::with_capacity((2 * nu * nv) as usize);
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    let mesh = Mesh {
        positions,
        triangles,
        ..Mesh::default()
    };
    let mut desc = SceneDesc::default();
    let m = desc.add_material(Material::default());
    desc.add_mesh(Arc::new(mesh), Some(m));
    desc.camera = CameraDesc {
        position: Vec3::new(2.0, 6.0, 8.0),
        look_at: Vec3::ZERO,
        ..CameraDesc::default()
    };
    desc.lights
        .push(Light::point(Vec3::new(3.0, 10.0, 4.0), Vec3::ONE));
    desc
}

/// `n × n` quads (2·n² triangles) on a gently curved sheet.
pub fn curved_grid(n: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut v = Vec::with_capacity(((n + 1) * (n + 1)) as usize);
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
            v.push(Vec3::new(x, y, (x * 6.0).sin() * (y * 5.0).cos() * 0.1));
        }
    }
    let mut f = Vec::with_capacity(2 * n as usize * n as usize);
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            f.push([a, a + 1, a + n + 2]);
            f.push([a, a + n + 2, a + n + 1]);
        }
    }
    (v, f)
}
