//! `whitted` for Python: load or describe a scene, change it, render it into a numpy
//! array, and read the ray tree of a pixel as plain dicts. A thin layer over the library:
//! scenes are read by `whitted::io`, built by `whitted::scene::Scene::build`, rendered by
//! `whitted::render::render` (the CLI's renderer, so the pixels are the CLI's bit for bit)
//! and explained by `whitted::inspect::explain`.

mod convert;
mod errors;
mod image;
mod views;

use convert::{image_array, json_to_py, py_to_toml};
use errors::{SceneError, build_error, mesh_file_error, scene_file_error};
use image::{PyImage, stats_dict};
use pyo3::exceptions::{PyIndexError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;
use views::{Camera, MaterialView, Materials, ObjectView, Objects, Settings, object_count};
use whitted::inspect::aov::{AovKind, render_aovs};
use whitted::inspect::explain::{explain_pixel, to_json};
use whitted::io::{LoadError, parse_scene};
use whitted::render::{RayStats, RenderOptions, render};
use whitted::scene::{Scene, SceneDesc};

/// How often a render's waiting thread looks for Ctrl-C and reports progress.
const POLL: Duration = Duration::from_millis(50);

/// Per-call overrides of the scene's settings, as the CLI's flags.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Overrides {
    width: Option<u32>,
    height: Option<u32>,
    samples: Option<u32>,
    max_depth: Option<u32>,
}

impl Overrides {
    fn new(
        width: Option<i64>,
        height: Option<i64>,
        samples: Option<i64>,
        max_depth: Option<i64>,
    ) -> PyResult<Self> {
        let check = |v: Option<i64>, what: &str, lo: i64, hi: i64| -> PyResult<Option<u32>> {
            match v {
                Some(v) if !(lo..=hi).contains(&v) => Err(PyValueError::new_err(format!(
                    "`{what}` must be from {lo} to {hi}, found {v}"
                ))),
                v => Ok(v.map(|v| v as u32)),
            }
        };
        Ok(Overrides {
            width: check(width, "width", 1, 1 << 20)?,
            height: check(height, "height", 1, 1 << 20)?,
            samples: check(samples, "samples", 1, 1 << 16)?,
            max_depth: check(max_depth, "max_depth", 0, 1000)?,
        })
    }

    fn apply(&self, desc: &mut SceneDesc) {
        let r = &mut desc.render;
        r.width = self.width.unwrap_or(r.width);
        r.height = self.height.unwrap_or(r.height);
        if let Some(n) = self.samples {
            // As `--samples`: a sample count replaces adaptive sampling too.
            r.samples = n;
            r.adaptive = None;
        }
        r.max_depth = self.max_depth.unwrap_or(r.max_depth);
    }
}

fn thread_count(threads: Option<i64>) -> PyResult<Option<usize>> {
    match threads {
        Some(t) if !(1..=4096).contains(&t) => Err(PyValueError::new_err(format!(
            "`threads` must be from 1 to 4096, found {t}"
        ))),
        t => Ok(t.map(|t| t as usize)),
    }
}

/// A scene: loaded from a file (``Scene.load``), from TOML text (``Scene.from_toml``) or
/// from a dict with the TOML format's keys (``Scene.from_dict``). Its ``camera``,
/// ``settings``, ``materials`` and ``objects`` can be read and changed; ``render`` makes an
/// ``Image``, ``explain`` gives a pixel's ray tree, ``aov`` an arbitrary output variable.
#[pyclass(module = "whitted", name = "Scene")]
pub struct PyScene {
    desc: SceneDesc,
    /// The file the scene came from (or `<string>`, `<dict>`), for messages.
    name: String,
    /// Bumped by every change, so that a cached build is not reused after one.
    generation: u64,
    cache: Option<(u64, Overrides, Arc<Scene>)>,
    last_stats: Option<(RayStats, f64)>,
}

impl PyScene {
    fn new(py: Python<'_>, desc: SceneDesc, name: String) -> PyResult<Self> {
        if !desc.warnings.is_empty() {
            let warnings = py.import("warnings")?;
            for w in &desc.warnings {
                warnings.call_method1("warn", (format!("{name}: {w}"),))?;
            }
        }
        Ok(PyScene {
            desc,
            name,
            generation: 0,
            cache: None,
            last_stats: None,
        })
    }

    /// The description, for a change: the cached build is dropped.
    fn edit(&mut self) -> &mut SceneDesc {
        self.generation += 1;
        self.cache = None;
        &mut self.desc
    }

    /// The scene built with `ov` applied (cached until the next change).
    fn built(slf: &Bound<'_, Self>, ov: Overrides) -> PyResult<Arc<Scene>> {
        let py = slf.py();
        let (desc, name, generation) = {
            let me = slf.borrow();
            if let Some((g, o, scene)) = &me.cache
                && *g == me.generation
                && *o == ov
            {
                return Ok(scene.clone());
            }
            let mut desc = me.desc.clone();
            ov.apply(&mut desc);
            (desc, me.name.clone(), me.generation)
        };
        let scene = py
            .detach(|| Scene::build(desc))
            .map_err(|e| build_error(py, &name, &e))?;
        let scene = Arc::new(scene);
        let mut me = slf.borrow_mut();
        if me.generation == generation {
            me.cache = Some((generation, ov, scene.clone()));
        }
        Ok(scene)
    }
}

/// Runs `work` on a thread of its own with the GIL released, while this thread wakes
/// every [`POLL`] to look for signals (Ctrl-C) and to call `progress` with
/// `(done, total)`. A signal's exception, or one raised by `progress`, sets the cancel
/// flag `work` is given; once `work` has returned, the exception is raised.
fn run_polled<T: Send>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce(&AtomicBool, &(dyn Fn(usize, usize) + Sync)) -> T + Send,
) -> PyResult<T> {
    let cancel = AtomicBool::new(false);
    let finished = AtomicBool::new(false);
    let done = AtomicUsize::new(0);
    let total = AtomicUsize::new(0);
    let waiter = std::thread::current();
    std::thread::scope(|s| {
        let worker = s.spawn(|| {
            let report = |d: usize, t: usize| {
                done.fetch_max(d, Ordering::Relaxed);
                total.store(t, Ordering::Relaxed);
            };
            let out = work(&cancel, &report);
            finished.store(true, Ordering::Release);
            waiter.unpark();
            out
        });
        let mut failure: Option<PyErr> = None;
        let mut reported = (0, 0);
        loop {
            let end = py.detach(|| {
                if !finished.load(Ordering::Acquire) {
                    std::thread::park_timeout(POLL);
                }
                finished.load(Ordering::Acquire)
            });
            if failure.is_none()
                && let Err(e) = py.check_signals()
            {
                failure = Some(e);
                cancel.store(true, Ordering::Relaxed);
            }
            if let (None, Some(callback)) = (&failure, progress) {
                let now = (done.load(Ordering::Relaxed), total.load(Ordering::Relaxed));
                if now != reported && now.1 > 0 {
                    reported = now;
                    if let Err(e) = callback.call1(now) {
                        failure = Some(e);
                        cancel.store(true, Ordering::Relaxed);
                    }
                }
            }
            if end {
                break;
            }
        }
        let out = py
            .detach(|| worker.join())
            .map_err(|_| PyRuntimeError::new_err("the renderer stopped on an internal error"))?;
        match failure {
            Some(e) => Err(e),
            None => Ok(out),
        }
    })
}

fn pool(threads: Option<usize>) -> PyResult<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start worker threads: {e}")))
}

#[pymethods]
impl PyScene {
    /// Reads a scene file (``.toml``) or a model (``.obj``, ``.ply``, ``.gltf``, ``.glb``:
    /// its own camera and lights, or a framing camera and a default light), as
    /// ``whitted render PATH`` does. Raises ``SceneError`` where the CLI reports an error;
    /// the loader's repairs (skipped faces, missing textures) become ``warnings``.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let desc = py
            .detach(|| whitted::io::load(&path))
            .map_err(|e| match e {
                LoadError::Scene(e) => scene_file_error(py, &e),
                LoadError::Model(e) => mesh_file_error(py, &e),
            })?;
        PyScene::new(py, desc, path.display().to_string())
    }

    /// Parses scene text in the TOML format (docs/scene-format.md). ``path`` names it in
    /// messages and anchors relative paths (meshes, textures); by default ``<string>`` in
    /// the current folder.
    #[staticmethod]
    #[pyo3(signature = (text, path = None))]
    fn from_toml(py: Python<'_>, text: &str, path: Option<PathBuf>) -> PyResult<Self> {
        let path = path.unwrap_or_else(|| PathBuf::from("<string>"));
        let desc = parse_scene(text, &path).map_err(|e| scene_file_error(py, &e))?;
        PyScene::new(py, desc, path.display().to_string())
    }

    /// A scene from a dict with the keys of the TOML format: ``{"camera": {...},
    /// "materials": {"glass": {...}}, "objects": [{...}], ...}``; lists and tuples are
    /// arrays, numpy arrays and numbers are welcome. It is checked as a file is: a
    /// ``SceneError`` locates the problem in the dict's TOML form (``path``, by default
    /// ``<dict>``) and shows the offending line.
    #[staticmethod]
    #[pyo3(signature = (d, path = None))]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyAny>, path: Option<PathBuf>) -> PyResult<Self> {
        let toml::Value::Table(table) = py_to_toml(d, "")? else {
            return Err(PyTypeError::new_err("a scene is a dict of tables"));
        };
        let text = toml::to_string(&table)
            .map_err(|e| PyValueError::new_err(format!("cannot write the dict as TOML: {e}")))?;
        let path = path.unwrap_or_else(|| PathBuf::from("<dict>"));
        let desc = parse_scene(&text, &path).map_err(|e| scene_file_error(py, &e))?;
        PyScene::new(py, desc, path.display().to_string())
    }

    /// An independent copy: changes to one do not reach the other.
    fn copy(&self) -> Self {
        PyScene {
            desc: self.desc.clone(),
            name: self.name.clone(),
            generation: 0,
            cache: None,
            last_stats: None,
        }
    }

    fn __copy__(&self) -> Self {
        self.copy()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.copy()
    }

    /// The file the scene came from (``<string>`` or ``<dict>`` otherwise).
    #[getter]
    fn path(&self) -> &str {
        &self.name
    }

    /// The camera (a live view: changing it changes the scene).
    #[getter]
    fn camera(slf: &Bound<'_, Self>) -> Camera {
        Camera {
            scene: slf.clone().unbind(),
        }
    }

    /// The render settings (a live view).
    #[getter]
    fn settings(slf: &Bound<'_, Self>) -> Settings {
        Settings {
            scene: slf.clone().unbind(),
        }
    }

    /// The named materials, by name (live views).
    #[getter]
    fn materials(slf: &Bound<'_, Self>) -> Materials {
        Materials {
            scene: slf.clone().unbind(),
        }
    }

    /// The objects, by index or name (live views).
    #[getter]
    fn objects(slf: &Bound<'_, Self>) -> Objects {
        Objects {
            scene: slf.clone().unbind(),
        }
    }

    /// The number of lights (point, spot, directional and area).
    #[getter]
    fn light_count(&self) -> usize {
        self.desc.lights.len() + self.desc.extended_lights.len()
    }

    /// Builds the scene as a render would, raising ``SceneError`` if it cannot be built
    /// (a degenerate camera, say), as ``whitted validate`` does.
    fn validate(slf: &Bound<'_, Self>) -> PyResult<()> {
        PyScene::built(slf, Overrides::default()).map(|_| ())
    }

    /// Renders the scene and returns an ``Image``; the keywords override the scene's
    /// settings for this render as the CLI's flags do (``samples`` also turns adaptive
    /// sampling off). The pixels are those ``whitted render`` writes, bit for bit: the SIMD
    /// wavefront's, or with ``reference=True`` the scalar recursion's (``--reference``), the
    /// path ``explain`` and ``aov`` trace; the two agree within float rounding.
    ///
    /// The GIL is released while rendering. Ctrl-C (``KeyboardInterrupt``) stops the
    /// render within a tile and is raised. ``progress``, if given, is called from this
    /// thread as ``progress(pixels_done, pixels_total)`` (after each tile) while the render goes on; an
    /// exception it raises stops the render and is raised.
    #[pyo3(signature = (*, width = None, height = None, samples = None, max_depth = None, threads = None, progress = None, reference = false))]
    #[allow(clippy::too_many_arguments)]
    fn render(
        slf: &Bound<'_, Self>,
        width: Option<i64>,
        height: Option<i64>,
        samples: Option<i64>,
        max_depth: Option<i64>,
        threads: Option<i64>,
        progress: Option<Bound<'_, PyAny>>,
        reference: bool,
    ) -> PyResult<PyImage> {
        let py = slf.py();
        let ov = Overrides::new(width, height, samples, max_depth)?;
        let threads = thread_count(threads)?;
        if let Some(p) = &progress
            && !p.is_callable()
        {
            return Err(PyTypeError::new_err(
                "`progress` must be callable as progress(done, total)",
            ));
        }
        let scene = PyScene::built(slf, ov)?;
        let out = run_polled(py, progress.as_ref(), |cancel, report| {
            let options = RenderOptions {
                threads,
                progress: Some(report),
                cancel: Some(cancel),
                reference,
                ..Default::default()
            };
            render(&scene, &options)
        })?;
        let elapsed = out.elapsed.as_secs_f64();
        slf.borrow_mut().last_stats = Some((out.stats, elapsed));
        Ok(PyImage::new(out.image, out.stats, elapsed))
    }

    /// The ray tree of pixel (x, y) (column, row from the top left, from 0) as plain dicts
    /// and lists: the JSON of ``whitted explain --format json`` (schema in docs/explain.md).
    /// The pixel's centre sample is traced, so ``tree["color"]`` is, bit for bit, the pixel
    /// of ``render(samples=1)`` at the same size. The keywords override the settings.
    #[pyo3(signature = (x, y, *, width = None, height = None, max_depth = None))]
    fn explain<'py>(
        slf: &Bound<'py, Self>,
        x: u32,
        y: u32,
        width: Option<i64>,
        height: Option<i64>,
        max_depth: Option<i64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let ov = Overrides::new(width, height, None, max_depth)?;
        let scene = PyScene::built(slf, ov)?;
        let e = py
            .detach(|| explain_pixel(&scene, x, y))
            .map_err(|e| PyIndexError::new_err(e.to_string()))?;
        json_to_py(py, &to_json(&e))
    }

    /// An arbitrary output variable as a numpy float32 array of shape (height, width, 3),
    /// the raw values ``--aov NAME`` writes to ``NAME.exr``: depth, normal, albedo,
    /// object-id, material-id, tree-depth, tests or shadow-rays (docs/explain.md).
    #[pyo3(signature = (name, *, width = None, height = None, samples = None, max_depth = None, threads = None))]
    #[allow(clippy::too_many_arguments)]
    fn aov<'py>(
        slf: &Bound<'py, Self>,
        name: &str,
        width: Option<i64>,
        height: Option<i64>,
        samples: Option<i64>,
        max_depth: Option<i64>,
        threads: Option<i64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let kind: AovKind = name.parse().map_err(PyValueError::new_err)?;
        let ov = Overrides::new(width, height, samples, max_depth)?;
        let pool = pool(thread_count(threads)?)?;
        let scene = PyScene::built(slf, ov)?;
        let aovs = py.detach(|| pool.install(|| render_aovs(&scene, &[kind])));
        let aov = aovs
            .first()
            .ok_or_else(|| PyRuntimeError::new_err("no AOV came back"))?;
        image_array(py, &aov.raw)
    }

    /// The ray counts of this scene's last render (primary, shadow, reflected, refracted,
    /// total, primitive_tests, node_tests, seconds), or None before the first.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.last_stats
            .as_ref()
            .map(|(s, t)| stats_dict(py, s, Some(*t)))
            .transpose()
    }

    fn __repr__(&self) -> String {
        let r = &self.desc.render;
        let samples = match r.adaptive {
            Some(_) => "adaptive sampling".to_string(),
            None => format!("{} spp", r.samples),
        };
        format!(
            "<whitted.Scene {:?}: {} objects, {} lights, {} materials, {}x{}, {samples}, depth {}>",
            self.name,
            object_count(self),
            self.light_count(),
            self.desc.materials.len(),
            r.width,
            r.height,
            r.max_depth
        )
    }
}

/// The built-in default scene's TOML text (what ``whitted render`` with no scene draws).
#[pyfunction]
fn default_scene_toml() -> &'static str {
    whitted::scene::default_scene_toml()
}

/// whitted: a Whitted-style ray tracer (reflection, refraction, shadows), from Python.
///
/// ``Scene.load(path)``, ``Scene.from_toml(text)`` or ``Scene.from_dict(d)`` make a
/// scene; ``scene.render()`` an ``Image`` whose ``array`` is a numpy float32 array
/// (height, width, 3) of linear RGB; ``scene.explain(x, y)`` the ray tree of a pixel.
#[pymodule(name = "whitted")]
fn whitted_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScene>()?;
    m.add_class::<PyImage>()?;
    m.add_class::<Camera>()?;
    m.add_class::<Settings>()?;
    m.add_class::<Materials>()?;
    m.add_class::<MaterialView>()?;
    m.add_class::<Objects>()?;
    m.add_class::<ObjectView>()?;
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add_function(wrap_pyfunction!(default_scene_toml, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
