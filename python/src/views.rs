//! Live views of a scene's parts: `scene.camera`, `scene.settings`, `scene.materials[...]`
//! and `scene.objects[...]` read and write the scene they came from, checking each value
//! as the scene-file reader does.

use crate::PyScene;
use crate::convert::{tuple3, vec3};
use glam::{Affine3A, Mat4};
use pyo3::exceptions::{PyIndexError, PyKeyError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;
use whitted::accel::AccelKind;
use whitted::math::{Color, Transform};
use whitted::sampling::Adaptive;
use whitted::shading::{Material, Pattern, PatternKind};

/// A finite number within the rule the scene format states for `what`.
fn number(value: f64, what: &str, ok: impl Fn(f32) -> bool, rule: &str) -> PyResult<f32> {
    let v = value as f32;
    if value.is_finite() && ok(v) {
        Ok(v)
    } else {
        Err(PyValueError::new_err(format!(
            "`{what}` {rule}, found {value}"
        )))
    }
}

/// A whole number from `lo` to `hi`.
fn whole(value: i64, what: &str, lo: i64, hi: i64) -> PyResult<u32> {
    if (lo..=hi).contains(&value) {
        Ok(value as u32)
    } else {
        Err(PyValueError::new_err(format!(
            "`{what}` must be from {lo} to {hi}, found {value}"
        )))
    }
}

fn color(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Color> {
    let c = vec3(value, what)?;
    if c.min_element() < 0.0 {
        return Err(PyValueError::new_err(format!(
            "`{what}` must not be negative, found {c}"
        )));
    }
    Ok(c)
}

/// The camera: ``position``, ``look_at``, ``up`` (three numbers each) and ``fov`` (vertical,
/// in degrees), as in the ``[camera]`` table. A degenerate camera is reported as a
/// ``SceneError`` when the scene is next built (rendered, explained or validated).
#[pyclass(module = "whitted", name = "Camera")]
pub struct Camera {
    pub scene: Py<PyScene>,
}

#[pymethods]
impl Camera {
    /// Where the eye is.
    #[getter]
    fn position(&self, py: Python<'_>) -> (f32, f32, f32) {
        tuple3(self.scene.borrow(py).desc.camera.position)
    }
    #[setter]
    fn set_position(&self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = vec3(value, "position")?;
        self.scene.borrow_mut(py).edit().camera.position = v;
        Ok(())
    }

    /// The point the eye looks at.
    #[getter]
    fn look_at(&self, py: Python<'_>) -> (f32, f32, f32) {
        tuple3(self.scene.borrow(py).desc.camera.look_at)
    }
    #[setter]
    fn set_look_at(&self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = vec3(value, "look_at")?;
        self.scene.borrow_mut(py).edit().camera.look_at = v;
        Ok(())
    }

    /// The direction that is up in the image.
    #[getter]
    fn up(&self, py: Python<'_>) -> (f32, f32, f32) {
        tuple3(self.scene.borrow(py).desc.camera.up)
    }
    #[setter]
    fn set_up(&self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = vec3(value, "up")?;
        self.scene.borrow_mut(py).edit().camera.up = v;
        Ok(())
    }

    /// The vertical field of view in degrees, between 0 and 180.
    #[getter]
    fn fov(&self, py: Python<'_>) -> f32 {
        self.scene.borrow(py).desc.camera.fov_degrees
    }
    #[setter]
    fn set_fov(&self, py: Python<'_>, value: f64) -> PyResult<()> {
        let f = number(
            value,
            "fov",
            |f| f > 0.0 && f < 180.0,
            "must be between 0 and 180 degrees",
        )?;
        self.scene.borrow_mut(py).edit().camera.fov_degrees = f;
        Ok(())
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let s = self.scene.borrow(py);
        let c = &s.desc.camera;
        format!(
            "<whitted.Camera position={:?} look_at={:?} up={:?} fov={}>",
            tuple3(c.position),
            tuple3(c.look_at),
            tuple3(c.up),
            c.fov_degrees
        )
    }
}

/// The render settings of the ``[render]`` table: ``width``, ``height``, ``samples`` (an
/// int, or "adaptive"), ``max_depth``, ``background``, ``ambient``, ``accel`` and ``seed``.
#[pyclass(module = "whitted", name = "Settings")]
pub struct Settings {
    pub scene: Py<PyScene>,
}

#[pymethods]
impl Settings {
    /// Image width in pixels.
    #[getter]
    fn width(&self, py: Python<'_>) -> u32 {
        self.scene.borrow(py).desc.render.width
    }
    #[setter]
    fn set_width(&self, py: Python<'_>, value: i64) -> PyResult<()> {
        let v = whole(value, "width", 1, 1 << 20)?;
        self.scene.borrow_mut(py).edit().render.width = v;
        Ok(())
    }

    /// Image height in pixels.
    #[getter]
    fn height(&self, py: Python<'_>) -> u32 {
        self.scene.borrow(py).desc.render.height
    }
    #[setter]
    fn set_height(&self, py: Python<'_>, value: i64) -> PyResult<()> {
        let v = whole(value, "height", 1, 1 << 20)?;
        self.scene.borrow_mut(py).edit().render.height = v;
        Ok(())
    }

    /// Samples per pixel (1: the pixel centre), or "adaptive" for Whitted's adaptive
    /// supersampling. Setting a number turns adaptive sampling off.
    #[getter]
    fn samples(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let s = self.scene.borrow(py);
        Ok(match s.desc.render.adaptive {
            Some(_) => "adaptive".into_pyobject(py)?.into_any().unbind(),
            None => s.desc.render.samples.into_pyobject(py)?.into_any().unbind(),
        })
    }
    #[setter]
    fn set_samples(&self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        if let Ok(s) = value.extract::<String>() {
            if s != "adaptive" {
                return Err(PyValueError::new_err(format!(
                    "`samples` must be an integer from 1 to 65536 or \"adaptive\", found \"{s}\""
                )));
            }
            let mut scene = self.scene.borrow_mut(py);
            let r = &mut scene.edit().render;
            r.samples = 1;
            r.adaptive.get_or_insert_with(Adaptive::default);
            return Ok(());
        }
        let n: i64 = value
            .extract()
            .map_err(|_| PyTypeError::new_err("`samples` must be an integer or \"adaptive\""))?;
        let n = whole(n, "samples", 1, 1 << 16)?;
        let mut scene = self.scene.borrow_mut(py);
        let r = &mut scene.edit().render;
        r.samples = n;
        r.adaptive = None;
        Ok(())
    }

    /// The deepest secondary ray; the primary ray is depth 0.
    #[getter]
    fn max_depth(&self, py: Python<'_>) -> u32 {
        self.scene.borrow(py).desc.render.max_depth
    }
    #[setter]
    fn set_max_depth(&self, py: Python<'_>, value: i64) -> PyResult<()> {
        let v = whole(value, "max_depth", 0, 1000)?;
        self.scene.borrow_mut(py).edit().render.max_depth = v;
        Ok(())
    }

    /// The colour of rays that hit nothing (linear RGB).
    #[getter]
    fn background(&self, py: Python<'_>) -> (f32, f32, f32) {
        tuple3(self.scene.borrow(py).desc.render.background)
    }
    #[setter]
    fn set_background(&self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let c = color(value, "background")?;
        self.scene.borrow_mut(py).edit().render.background = c;
        Ok(())
    }

    /// The ambient light ``I_a`` (linear RGB).
    #[getter]
    fn ambient(&self, py: Python<'_>) -> (f32, f32, f32) {
        tuple3(self.scene.borrow(py).desc.render.ambient)
    }
    #[setter]
    fn set_ambient(&self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let c = color(value, "ambient")?;
        self.scene.borrow_mut(py).edit().render.ambient = c;
        Ok(())
    }

    /// The acceleration structure (``bvh``, ``bvh2``, ``grid``, ...); all give the same image.
    #[getter]
    fn accel(&self, py: Python<'_>) -> String {
        self.scene.borrow(py).desc.render.accel.name().to_string()
    }
    #[setter]
    fn set_accel(&self, py: Python<'_>, value: &str) -> PyResult<()> {
        let a: AccelKind = value.parse().map_err(PyValueError::new_err)?;
        self.scene.borrow_mut(py).edit().render.accel = a;
        Ok(())
    }

    /// The seed of the per-pixel sample streams.
    #[getter]
    fn seed(&self, py: Python<'_>) -> u64 {
        self.scene.borrow(py).desc.render.seed
    }
    #[setter]
    fn set_seed(&self, py: Python<'_>, value: i64) -> PyResult<()> {
        if value < 0 {
            return Err(PyValueError::new_err(format!(
                "`seed` must be >= 0, found {value}"
            )));
        }
        self.scene.borrow_mut(py).edit().render.seed = value as u64;
        Ok(())
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let s = self.scene.borrow(py);
        let r = &s.desc.render;
        let samples = match r.adaptive {
            Some(_) => "adaptive".to_string(),
            None => r.samples.to_string(),
        };
        format!(
            "<whitted.Settings {}x{} samples={samples} max_depth={} accel={}>",
            r.width, r.height, r.max_depth, r.accel
        )
    }
}

/// One material, by name (``scene.materials["glass"]``): the Phong coefficients and the
/// lecture's weights, as in a ``[materials.NAME]`` table.
#[pyclass(module = "whitted", name = "Material")]
pub struct MaterialView {
    pub scene: Py<PyScene>,
    pub index: usize,
}

impl MaterialView {
    fn get<T>(&self, py: Python<'_>, f: impl Fn(&Material) -> T) -> PyResult<T> {
        let s = self.scene.borrow(py);
        let m = s
            .desc
            .materials
            .get(self.index)
            .ok_or_else(|| PyIndexError::new_err("the material is gone"))?;
        Ok(f(m))
    }

    fn set(&self, py: Python<'_>, f: impl FnOnce(&mut Material)) -> PyResult<()> {
        let mut s = self.scene.borrow_mut(py);
        let m = s
            .edit()
            .materials
            .get_mut(self.index)
            .ok_or_else(|| PyIndexError::new_err("the material is gone"))?;
        f(m);
        Ok(())
    }

    fn set_number(
        &self,
        py: Python<'_>,
        value: f64,
        what: &str,
        unit: bool,
        f: impl FnOnce(&mut Material, f32),
    ) -> PyResult<()> {
        let v = if unit {
            number(
                value,
                what,
                |x| (0.0..=1.0).contains(&x),
                "must be between 0 and 1",
            )?
        } else {
            number(value, what, |x| x >= 0.0, "must be >= 0")?
        };
        self.set(py, |m| f(m, v))
    }
}

#[pymethods]
impl MaterialView {
    /// The name of the material (``[materials.NAME]``), or None for an inline one.
    #[getter]
    fn name(&self, py: Python<'_>) -> Option<String> {
        let s = self.scene.borrow(py);
        s.desc.material_name(self.index).map(str::to_string)
    }

    /// Its index in the scene's materials (the ``material`` of ``explain``'s hits).
    #[getter]
    fn index(&self) -> usize {
        self.index
    }

    /// The surface colour ``O`` of a plain material, or None when a pattern (or a
    /// texture) colours it. Setting a colour replaces any pattern.
    #[getter]
    fn color(&self, py: Python<'_>) -> PyResult<Option<(f32, f32, f32)>> {
        self.get(py, |m| {
            (m.pattern.kind == PatternKind::Solid).then(|| tuple3(m.pattern.colors[0]))
        })
    }
    #[setter]
    fn set_color(&self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let c = color(value, "color")?;
        self.set(py, |m| m.pattern = Pattern::solid(c))
    }

    /// ``k_a``: the ambient coefficient (>= 0).
    #[getter]
    fn ambient(&self, py: Python<'_>) -> PyResult<f32> {
        self.get(py, |m| m.ambient)
    }
    #[setter]
    fn set_ambient(&self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_number(py, value, "ambient", false, |m, v| m.ambient = v)
    }

    /// ``k_d``: the diffuse coefficient (>= 0).
    #[getter]
    fn diffuse(&self, py: Python<'_>) -> PyResult<f32> {
        self.get(py, |m| m.diffuse)
    }
    #[setter]
    fn set_diffuse(&self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_number(py, value, "diffuse", false, |m, v| m.diffuse = v)
    }

    /// The specular (Phong highlight) coefficient (>= 0).
    #[getter]
    fn specular(&self, py: Python<'_>) -> PyResult<f32> {
        self.get(py, |m| m.specular)
    }
    #[setter]
    fn set_specular(&self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_number(py, value, "specular", false, |m, v| m.specular = v)
    }

    /// The Phong exponent (>= 0).
    #[getter]
    fn shininess(&self, py: Python<'_>) -> PyResult<f32> {
        self.get(py, |m| m.shininess)
    }
    #[setter]
    fn set_shininess(&self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_number(py, value, "shininess", false, |m, v| m.shininess = v)
    }

    /// ``k_s``: the weight of the reflected ray, from 0 to 1.
    #[getter]
    fn reflection(&self, py: Python<'_>) -> PyResult<f32> {
        self.get(py, |m| m.reflection)
    }
    #[setter]
    fn set_reflection(&self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_number(py, value, "reflection", true, |m, v| m.reflection = v)
    }

    /// ``k_t``: the weight of the refracted ray, from 0 to 1.
    #[getter]
    fn transmission(&self, py: Python<'_>) -> PyResult<f32> {
        self.get(py, |m| m.transmission)
    }
    #[setter]
    fn set_transmission(&self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_number(py, value, "transmission", true, |m, v| m.transmission = v)
    }

    /// The index of refraction inside the material (> 0).
    #[getter]
    fn ior(&self, py: Python<'_>) -> PyResult<f32> {
        self.get(py, |m| m.ior)
    }
    #[setter]
    fn set_ior(&self, py: Python<'_>, value: f64) -> PyResult<()> {
        let v = number(value, "ior", |x| x > 0.0, "must be > 0")?;
        self.set(py, |m| m.ior = v)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let label = self
            .name(py)
            .map_or(format!("#{}", self.index), |n| format!("{n:?}"));
        self.get(py, |m| {
            format!(
                "<whitted.Material {} ambient={} diffuse={} specular={} shininess={} reflection={} transmission={} ior={}>",
                label,
                m.ambient,
                m.diffuse,
                m.specular,
                m.shininess,
                m.reflection,
                m.transmission,
                m.ior
            )
        })
    }
}

/// The scene's named materials, as a mapping from name to ``Material``
/// (``scene.materials["glass"].ior = 1.3``). An int index reaches any material, named or not.
#[pyclass(module = "whitted", name = "Materials")]
pub struct Materials {
    pub scene: Py<PyScene>,
}

impl Materials {
    fn index_of(&self, py: Python<'_>, key: &Bound<'_, PyAny>) -> PyResult<usize> {
        let s = self.scene.borrow(py);
        if let Ok(name) = key.extract::<String>() {
            return s.desc.material_index(&name).ok_or_else(|| {
                let names = s.desc.material_names.join(", ");
                PyKeyError::new_err(format!(
                    "no material `{name}` (the scene's materials: {names})"
                ))
            });
        }
        let i: i64 = key
            .extract()
            .map_err(|_| PyTypeError::new_err("a material is named by a str or an int index"))?;
        let n = s.desc.materials.len() as i64;
        let k = if i < 0 { i + n } else { i };
        if (0..n).contains(&k) {
            Ok(k as usize)
        } else {
            Err(PyIndexError::new_err(format!(
                "material {i} out of range (the scene has {n})"
            )))
        }
    }

    fn names(&self, py: Python<'_>) -> Vec<String> {
        self.scene.borrow(py).desc.material_names.clone()
    }
}

#[pymethods]
impl Materials {
    fn __getitem__(&self, py: Python<'_>, key: &Bound<'_, PyAny>) -> PyResult<MaterialView> {
        let index = self.index_of(py, key)?;
        Ok(MaterialView {
            scene: self.scene.clone_ref(py),
            index,
        })
    }

    fn __contains__(&self, py: Python<'_>, name: &str) -> bool {
        self.scene.borrow(py).desc.material_index(name).is_some()
    }

    fn __len__(&self, py: Python<'_>) -> usize {
        self.scene.borrow(py).desc.material_names.len()
    }

    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(PyList::new(py, self.names(py))?.try_iter()?.into_any())
    }

    /// The names of the named materials, in file order.
    fn keys(&self, py: Python<'_>) -> Vec<String> {
        self.names(py)
    }

    /// The named materials, in file order.
    fn values(&self, py: Python<'_>) -> Vec<MaterialView> {
        (0..self.scene.borrow(py).desc.material_names.len())
            .map(|index| MaterialView {
                scene: self.scene.clone_ref(py),
                index,
            })
            .collect()
    }

    /// ``(name, Material)`` pairs, in file order.
    fn items(&self, py: Python<'_>) -> Vec<(String, MaterialView)> {
        self.names(py).into_iter().zip(self.values(py)).collect()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!("<whitted.Materials {:?}>", self.names(py))
    }
}

/// Which list of the description an object index falls in.
enum Slot {
    Shape(usize),
    Mesh(usize),
    Moving(usize),
}

fn slot(scene: &PyScene, index: usize) -> Option<Slot> {
    let d = &scene.desc;
    let (a, b) = (d.objects.len(), d.objects.len() + d.meshes.len());
    if index < a {
        Some(Slot::Shape(index))
    } else if index < b {
        Some(Slot::Mesh(index - a))
    } else if index < b + d.moving.len() {
        Some(Slot::Moving(index - b))
    } else {
        None
    }
}

pub fn object_count(scene: &PyScene) -> usize {
    let d = &scene.desc;
    d.objects.len() + d.meshes.len() + d.moving.len()
}

/// The name of object `index` (objects, then meshes, then moving objects: the numbering
/// of `explain`'s hits and the `object-id` AOV).
fn object_name(scene: &PyScene, index: usize) -> Option<&str> {
    let d = &scene.desc;
    match slot(scene, index)? {
        Slot::Shape(i) => d.objects[i].name.as_deref(),
        Slot::Mesh(i) => d.meshes[i].name.as_deref(),
        Slot::Moving(i) => d.moving[i].object.name.as_deref(),
    }
}

/// One object of the scene (``scene.objects[2]`` or ``scene.objects["ball"]``): its
/// ``name``, ``type``, ``material`` (a name, or an index for an unnamed one) and
/// ``transform`` (world from object, 4x4 rows, or None).
#[pyclass(module = "whitted", name = "Object")]
pub struct ObjectView {
    pub scene: Py<PyScene>,
    pub index: usize,
}

impl ObjectView {
    fn gone() -> PyErr {
        PyIndexError::new_err("the object is gone")
    }
}

#[pymethods]
impl ObjectView {
    /// Its index: objects are numbered in file order, meshes after shapes, moving objects
    /// last (as ``explain`` and the ``object-id`` AOV number them).
    #[getter]
    fn index(&self) -> usize {
        self.index
    }

    /// Its ``name``, or None.
    #[getter]
    fn name(&self, py: Python<'_>) -> Option<String> {
        object_name(&self.scene.borrow(py), self.index).map(str::to_string)
    }
    #[setter]
    fn set_name(&self, py: Python<'_>, value: Option<String>) -> PyResult<()> {
        let mut s = self.scene.borrow_mut(py);
        let slot = slot(&s, self.index).ok_or_else(Self::gone)?;
        let d = s.edit();
        match slot {
            Slot::Shape(i) => d.objects[i].name = value,
            Slot::Mesh(i) => d.meshes[i].name = value,
            Slot::Moving(i) => d.moving[i].object.name = value,
        }
        Ok(())
    }

    /// The scene-file ``type``: sphere, plane, box, cylinder, cone, disk, triangle or mesh.
    #[getter(r#type)]
    fn kind(&self, py: Python<'_>) -> PyResult<&'static str> {
        let s = self.scene.borrow(py);
        Ok(match slot(&s, self.index).ok_or_else(Self::gone)? {
            Slot::Shape(i) => s.desc.objects[i].shape.kind(),
            Slot::Mesh(_) => "mesh",
            Slot::Moving(i) => s.desc.moving[i].object.shape.kind(),
        })
    }

    /// Its material: the name of a named one, the index of an unnamed one, or None for a
    /// mesh that keeps its own materials. Set it to a name or an index.
    #[getter]
    fn material(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let s = self.scene.borrow(py);
        let m = match slot(&s, self.index).ok_or_else(Self::gone)? {
            Slot::Shape(i) => Some(s.desc.objects[i].material),
            Slot::Mesh(i) => s.desc.meshes[i].material,
            Slot::Moving(i) => Some(s.desc.moving[i].object.material),
        };
        Ok(match m {
            None => py.None(),
            Some(m) => match s.desc.material_name(m) {
                Some(n) => n.into_pyobject(py)?.into_any().unbind(),
                None => m.into_pyobject(py)?.into_any().unbind(),
            },
        })
    }
    #[setter]
    fn set_material(&self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let m = Materials {
            scene: self.scene.clone_ref(py),
        }
        .index_of(py, value)?;
        let mut s = self.scene.borrow_mut(py);
        let slot = slot(&s, self.index).ok_or_else(Self::gone)?;
        let d = s.edit();
        match slot {
            Slot::Shape(i) => d.objects[i].material = m,
            Slot::Mesh(i) => d.meshes[i].material = Some(m),
            Slot::Moving(i) => d.moving[i].object.material = m,
        }
        Ok(())
    }

    /// World from object as four rows of four numbers (the last row 0, 0, 0, 1), or None
    /// for the identity. Set it to a 4x4 (or 3x4) matrix, a numpy array say, or None.
    #[getter]
    fn transform(&self, py: Python<'_>) -> PyResult<Option<Vec<[f32; 4]>>> {
        let s = self.scene.borrow(py);
        let t = match slot(&s, self.index).ok_or_else(Self::gone)? {
            Slot::Shape(i) => s.desc.objects[i].transform,
            Slot::Mesh(i) => s.desc.meshes[i].transform,
            Slot::Moving(i) => s.desc.moving[i].object.transform,
        };
        Ok(t.map(|t| {
            let cols = Mat4::from(t.world_from_object).to_cols_array_2d();
            (0..4)
                .map(|r| [cols[0][r], cols[1][r], cols[2][r], cols[3][r]])
                .collect()
        }))
    }
    #[setter]
    fn set_transform(&self, py: Python<'_>, value: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let t = match value {
            None => None,
            Some(v) => Some(transform(v)?),
        };
        let mut s = self.scene.borrow_mut(py);
        let slot = slot(&s, self.index).ok_or_else(Self::gone)?;
        let d = s.edit();
        match slot {
            Slot::Shape(i) => d.objects[i].transform = t,
            Slot::Mesh(i) => d.meshes[i].transform = t,
            Slot::Moving(i) => d.moving[i].object.transform = t,
        }
        Ok(())
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let name = self.name(py);
        let kind = self.kind(py)?;
        let material = self.material(py)?;
        Ok(format!(
            "<whitted.Object #{} {kind}{} material={}>",
            self.index,
            name.map(|n| format!(" {n:?}")).unwrap_or_default(),
            material.bind(py).repr()?
        ))
    }
}

/// A 4x4 or 3x4 matrix (rows) as an invertible affine transform.
fn transform(v: &Bound<'_, PyAny>) -> PyResult<Transform> {
    let bad = || PyValueError::new_err("`transform` must be a 4x4 or 3x4 matrix of finite numbers");
    let rows: Vec<Vec<f64>> = v
        .try_iter()
        .and_then(|it| {
            it.map(|row| {
                row?.try_iter()?
                    .map(|x| x?.extract::<f64>())
                    .collect::<PyResult<Vec<f64>>>()
            })
            .collect()
        })
        .map_err(|_| bad())?;
    if !(rows.len() == 3 || rows.len() == 4)
        || rows
            .iter()
            .any(|r| r.len() != 4 || r.iter().any(|x| !x.is_finite()))
    {
        return Err(bad());
    }
    if rows.len() == 4 && rows[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(PyValueError::new_err(
            "`transform`: the last row must be 0, 0, 0, 1 (an affine transform)",
        ));
    }
    let mut cols = [[0.0f32; 4]; 4];
    for (c, col) in cols.iter_mut().enumerate() {
        for r in 0..3 {
            col[r] = rows[r][c] as f32;
        }
    }
    cols[3][3] = 1.0;
    let affine = Affine3A::from_mat4(Mat4::from_cols_array_2d(&cols));
    Transform::new(affine)
        .ok_or_else(|| PyValueError::new_err("`transform` is not invertible (a zero scale, say)"))
}

/// The scene's objects as a sequence (``scene.objects[0]``) that also finds an object by
/// name (``scene.objects["ball"]``).
#[pyclass(module = "whitted", name = "Objects")]
pub struct Objects {
    pub scene: Py<PyScene>,
}

#[pymethods]
impl Objects {
    fn __getitem__(&self, py: Python<'_>, key: &Bound<'_, PyAny>) -> PyResult<ObjectView> {
        let s = self.scene.borrow(py);
        let n = object_count(&s);
        let index = if let Ok(name) = key.extract::<String>() {
            (0..n)
                .find(|&i| object_name(&s, i) == Some(name.as_str()))
                .ok_or_else(|| {
                    let names: Vec<&str> = (0..n).filter_map(|i| object_name(&s, i)).collect();
                    PyKeyError::new_err(if names.is_empty() {
                        format!("no object named `{name}` (no object has a name)")
                    } else {
                        format!("no object named `{name}` (named: {})", names.join(", "))
                    })
                })?
        } else {
            let i: i64 = key.extract().map_err(|_| {
                PyTypeError::new_err("an object is found by a str name or an int index")
            })?;
            let k = if i < 0 { i + n as i64 } else { i };
            if !(0..n as i64).contains(&k) {
                return Err(PyIndexError::new_err(format!(
                    "object {i} out of range (the scene has {n})"
                )));
            }
            k as usize
        };
        Ok(ObjectView {
            scene: self.scene.clone_ref(py),
            index,
        })
    }

    fn __len__(&self, py: Python<'_>) -> usize {
        object_count(&self.scene.borrow(py))
    }

    fn __contains__(&self, py: Python<'_>, name: &str) -> bool {
        let s = self.scene.borrow(py);
        (0..object_count(&s)).any(|i| object_name(&s, i) == Some(name))
    }

    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let n = object_count(&self.scene.borrow(py));
        let views: Vec<ObjectView> = (0..n)
            .map(|index| ObjectView {
                scene: self.scene.clone_ref(py),
                index,
            })
            .collect();
        Ok(PyList::new(py, views)?.try_iter()?.into_any())
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "<whitted.Objects: {}>",
            object_count(&self.scene.borrow(py))
        )
    }
}
