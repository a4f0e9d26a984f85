//! Plain scene data: what the scene-file reader (and any future loader) emits, and what a
//! library user fills in by hand.

use crate::accel::AccelKind;
use crate::camera::{CameraDesc, CameraOptics};
use crate::geometry::{Mesh, Shape};
use crate::math::{Color, Motion, Transform};
use crate::sampling::Adaptive;
use crate::sampling::filter::Filter;
use crate::sampling::sampler::SamplerKind;
use crate::shading::{ExtendedLight, Light, Material};
use std::sync::Arc;

/// The `[render]` table.
///
/// | key | type | default | meaning |
/// |---|---|---|---|
/// | `width`, `height` | integer ≥ 1 | 640, 480 | image size in pixels |
/// | `samples` | integer ≥ 1 | 1 | samples per pixel (1: the pixel centre; more: stratified) |
/// | `max_depth` | integer ≥ 0 | 5 | deepest secondary ray (the primary ray is depth 0) |
/// | `background` | [r, g, b] | [0, 0, 0] | colour of rays that hit nothing |
/// | `ambient` | [r, g, b] | [1, 1, 1] | ambient light `I_a` |
/// | `accel` | string | `bvh` | accelerator (see `--accel`) |
/// | `seed` | integer ≥ 0 | 0 | seed of the per-pixel sample streams |
/// | `sampler` | `stratified` \| `sobol` \| `halton` | `stratified` | film sample pattern |
/// | `filter`, `filter_radius` | string, number > 0 | `box`, 0.5 | reconstruction filter |
/// | `samples = "adaptive"`, `threshold`, `max_depth` in `[render.adaptive]` | | off | Whitted's adaptive supersampling (with any filter) |
/// | `transparent_shadows` | boolean | false | shadow rays pass through transparent objects, attenuated |
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub samples: u32,
    pub max_depth: u32,
    pub background: Color,
    pub ambient: Color,
    pub accel: AccelKind,
    pub seed: u64,
    pub sampler: SamplerKind,
    pub filter: Filter,
    /// `Some`: adaptive supersampling instead of `samples` per pixel.
    pub adaptive: Option<Adaptive>,
    pub transparent_shadows: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            samples: 1,
            max_depth: 5,
            background: Color::ZERO,
            ambient: Color::ONE,
            accel: AccelKind::default(),
            seed: 0,
            sampler: SamplerKind::default(),
            filter: Filter::default(),
            adaptive: None,
            transparent_shadows: false,
        }
    }
}

/// One `[[objects]]` entry.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectDesc {
    pub name: Option<String>,
    /// The shape in its own space.
    pub shape: Shape,
    /// `world_from_object`; `None` for the identity.
    pub transform: Option<Transform>,
    /// Index into [`SceneDesc::materials`].
    pub material: usize,
}

/// One triangle mesh placed in the scene (`type = "mesh"` or `"instance"`). Its triangles
/// become primitives of one object (one medium for refraction), numbered after
/// [`SceneDesc::objects`].
#[derive(Clone, Debug, PartialEq)]
pub struct MeshObjectDesc {
    pub name: Option<String>,
    pub mesh: Arc<Mesh>,
    /// `world_from_object`; `None` for the identity.
    pub transform: Option<Transform>,
    /// Index into [`SceneDesc::materials`] used for every face; `None`: the mesh's own
    /// materials (or the default material if it has none).
    pub material: Option<usize>,
    /// Keep the mesh shared and move rays into its space per test (an instance), instead
    /// of baking the transform into a copy of the vertices.
    pub shared: bool,
    /// How the mesh moves during the shutter (after `transform`), if it does. A moving
    /// mesh is always two-level: its bottom level stays in the mesh's space and rays are
    /// moved into it by the placement at their time.
    pub motion: Option<Motion>,
}

/// An object that moves: its shape, placed by `object.transform` first and then by the
/// motion's transform at the ray's time.
#[derive(Clone, Debug, PartialEq)]
pub struct MovingObjectDesc {
    pub object: ObjectDesc,
    pub motion: Motion,
}

/// A whole scene as plain data.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SceneDesc {
    pub render: RenderSettings,
    pub camera: CameraDesc,
    pub materials: Vec<Material>,
    /// Names of the first materials, in order (`[materials.NAME]` tables):
    /// `materials[i]` is called `material_names[i]`. Materials after them (inline tables,
    /// defaults, a mesh's own) have none.
    pub material_names: Vec<String>,
    pub lights: Vec<Light>,
    pub objects: Vec<ObjectDesc>,
    pub meshes: Vec<MeshObjectDesc>,
    /// Thin lens, shutter and camera motion (the pinhole's defaults: none).
    pub optics: CameraOptics,
    /// Spot, directional and area lights; numbered after [`SceneDesc::lights`].
    pub extended_lights: Vec<ExtendedLight>,
    /// Shapes that move during the shutter, numbered after `objects` and `meshes` (a moving
    /// mesh is a [`MeshObjectDesc`] with a `motion`).
    pub moving: Vec<MovingObjectDesc>,
    /// Repairs loaders made (skipped faces, missing textures), for the user to see.
    pub warnings: Vec<String>,
    /// How the scene changes from frame to frame (`[animation]`); `None`: a still.
    pub animation: Option<super::animation::Animation>,
}

impl SceneDesc {
    /// Adds a material and returns its index.
    pub fn add_material(&mut self, m: Material) -> usize {
        self.materials.push(m);
        self.materials.len() - 1
    }

    /// The index of the material called `name`, if one is.
    pub fn material_index(&self, name: &str) -> Option<usize> {
        self.material_names.iter().position(|n| n == name)
    }

    /// The name of material `index`, if it has one.
    pub fn material_name(&self, index: usize) -> Option<&str> {
        self.material_names.get(index).map(String::as_str)
    }

    /// Adds an untransformed object.
    pub fn add_object(&mut self, shape: impl Into<Shape>, material: usize) {
        self.objects.push(ObjectDesc {
            name: None,
            shape: shape.into(),
            transform: None,
            material,
        });
    }

    /// Adds an untransformed mesh with its own materials (`None`) or one material.
    pub fn add_mesh(&mut self, mesh: Arc<Mesh>, material: Option<usize>) {
        self.meshes.push(MeshObjectDesc {
            name: None,
            mesh,
            transform: None,
            material,
            shared: false,
            motion: None,
        });
    }
}
