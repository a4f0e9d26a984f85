//! Plain values between Python and the library: JSON trees to dicts and lists, Python
//! mappings to TOML tables, vectors, and images to numpy arrays.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyByteArray, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use whitted::math::Vec3;
use whitted::sampling::Image;

/// A JSON value as the Python value `json.loads` would give.
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else {
                PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any()
            }
        }
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(json_to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, item) in map {
                dict.set_item(k, json_to_py(py, item)?)?;
            }
            dict.into_any()
        }
    })
}

/// A Python mapping with the scene format's keys as a TOML table. `at` names the key
/// being converted, for messages.
pub fn py_to_toml(v: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        let i: i64 = v
            .extract()
            .map_err(|_| PyValueError::new_err(format!("`{at}`: the integer is too large")))?;
        return Ok(toml::Value::Integer(i));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, item) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!("`{at}`: keys must be strings, found {k:?}"))
            })?;
            let path = if at.is_empty() {
                key.clone()
            } else {
                format!("{at}.{key}")
            };
            table.insert(key, py_to_toml(&item, &path)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (i, item) in v.try_iter()?.enumerate() {
            items.push(py_to_toml(&item?, &format!("{at}[{i}]"))?);
        }
        return Ok(toml::Value::Array(items));
    }
    if v.is_none() {
        return Err(PyTypeError::new_err(format!(
            "`{at}`: None has no value in the scene format: leave the key out"
        )));
    }
    // numpy arrays and scalars, and anything else that turns into plain values.
    if v.hasattr("tolist")? {
        return py_to_toml(&v.call_method0("tolist")?, at);
    }
    if v.hasattr("items")? {
        let d = PyDict::new(v.py());
        for pair in v.call_method0("items")?.try_iter()? {
            let (k, item): (Bound<PyAny>, Bound<PyAny>) = pair?.extract()?;
            d.set_item(k, item)?;
        }
        return py_to_toml(d.as_any(), at);
    }
    Err(PyTypeError::new_err(format!(
        "`{at}`: cannot use a {} in a scene (use dicts, lists, strings, numbers and booleans)",
        v.get_type().name()?
    )))
}

/// Three finite numbers from any sequence (a tuple, a list, a numpy array).
pub fn vec3(v: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec3> {
    let items: Vec<f64> = v
        .try_iter()
        .and_then(|it| it.map(|x| x?.extract::<f64>()).collect())
        .map_err(|_| PyTypeError::new_err(format!("`{what}` must be three numbers")))?;
    match items[..] {
        [x, y, z] if items.iter().all(|c| c.is_finite()) => {
            Ok(Vec3::new(x as f32, y as f32, z as f32))
        }
        [_, _, _] => Err(PyValueError::new_err(format!(
            "`{what}` must be finite, found {items:?}"
        ))),
        _ => Err(PyValueError::new_err(format!(
            "`{what}` must be three numbers, found {}",
            items.len()
        ))),
    }
}

pub fn tuple3(v: Vec3) -> (f32, f32, f32) {
    (v.x, v.y, v.z)
}

/// The image as a writable numpy `float32` array of shape `(height, width, 3)`.
pub fn image_array<'py>(py: Python<'py>, image: &Image) -> PyResult<Bound<'py, PyAny>> {
    let mut bytes = Vec::with_capacity(image.pixels.len() * 12);
    for c in &image.pixels {
        for v in c.to_array() {
            bytes.extend_from_slice(&v.to_ne_bytes());
        }
    }
    let buffer = PyByteArray::new(py, &bytes);
    let np = py.import("numpy")?;
    let flat = np.call_method1("frombuffer", (buffer, np.getattr("float32")?))?;
    flat.call_method1(
        "reshape",
        ((image.height as usize, image.width as usize, 3usize),),
    )
}

/// An `(height, width, 3)` array of numbers back into an image.
pub fn array_image(array: &Bound<'_, PyAny>) -> PyResult<Image> {
    let py = array.py();
    let np = py.import("numpy")?;
    let a = np.call_method1("ascontiguousarray", (array, np.getattr("float32")?))?;
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    let [h, w, 3] = shape[..] else {
        return Err(PyValueError::new_err(format!(
            "the image array must have shape (height, width, 3), found {shape:?}"
        )));
    };
    let bytes: Vec<u8> = a.call_method0("tobytes")?.extract()?;
    let mut image = Image::new(w as u32, h as u32);
    for (p, px) in image.pixels.iter_mut().zip(bytes.chunks_exact(12)) {
        let f = |k: usize| f32::from_ne_bytes([px[k], px[k + 1], px[k + 2], px[k + 3]]);
        *p = Vec3::new(f(0), f(4), f(8));
    }
    Ok(image)
}
