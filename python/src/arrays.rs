//! numpy arrays in and out: colour and depth images, intrinsics, 4x4 transforms, and JSON values
//! as Python objects.

use crate::errors::value_error;
use dispick::core::{CameraIntrinsics, DepthImage, RgbImage};
use numpy::ndarray::{Array2, Array3};
use numpy::{
    IntoPyArray, PyArray2, PyArray3, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use pyo3::{IntoPyObjectExt, PyTypeInfo};

/// `obj` as a numpy array: itself when it is one, else `numpy.asarray(obj)`.
pub fn as_ndarray<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    if obj.is_instance_of::<PyUntypedArray>() {
        return Ok(obj.clone());
    }
    let np = obj.py().import("numpy")?;
    np.getattr("asarray")?
        .call1((obj,))
        .map_err(|e| value_error(format!("not convertible to a numpy array: {e}")))
}

/// "dtype D and shape S" of an array, for messages.
fn describe(a: &Bound<'_, PyAny>) -> String {
    let dtype = a
        .getattr("dtype")
        .and_then(|d| d.str().map(|s| s.to_string()))
        .unwrap_or_else(|_| "?".into());
    let shape = a
        .getattr("shape")
        .and_then(|d| d.str().map(|s| s.to_string()))
        .unwrap_or_else(|_| "?".into());
    format!("dtype {dtype} and shape {shape}")
}

fn side(n: usize, what: &str) -> PyResult<u32> {
    u32::try_from(n).map_err(|_| value_error(format!("{what}: {n} pixels is too large a side")))
}

/// The elements of `a` in row-major order: one `memcpy` when it is C-contiguous (numpy's
/// `as_slice` also accepts Fortran order, whose memory order is not row-major), else `logical`,
/// the elements gathered through the strides.
fn row_major<T, D>(a: &numpy::PyReadonlyArray<'_, T, D>, logical: impl Iterator<Item = T>) -> Vec<T>
where
    T: numpy::Element + Copy,
    D: numpy::ndarray::Dimension,
{
    if a.is_c_contiguous()
        && let Ok(s) = a.as_slice()
    {
        return s.to_vec();
    }
    logical.collect()
}

/// A uint8 H x W x 3 array as an RGB image. C-contiguous arrays are copied with one `memcpy`
/// (the frame owns its pixels); Fortran-order, strided and negative-stride views are gathered
/// element by element in row-major order.
pub fn color_image(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<RgbImage> {
    let arr = as_ndarray(obj)?;
    let a = arr.cast::<PyArray3<u8>>().map_err(|_| {
        value_error(format!(
            "{what} must be a uint8 array of shape (H, W, 3), got {}",
            describe(&arr)
        ))
    })?;
    let ro = a.readonly();
    let view = ro.as_array();
    let (h, w, c) = view.dim();
    if c != 3 {
        return Err(value_error(format!(
            "{what} must have shape (H, W, 3) (RGB), got {}",
            describe(&arr)
        )));
    }
    let (w32, h32) = (side(w, what)?, side(h, what)?);
    let data = row_major(&ro, view.iter().copied());
    RgbImage::from_raw(w32, h32, data)
        .ok_or_else(|| value_error(format!("{what}: {w}x{h} image has a wrong pixel count")))
}

/// An H x W float32 (or float64, converted) array in metres, NaN or 0 = missing.
pub fn depth_values(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(u32, u32, Vec<f32>)> {
    let arr = as_ndarray(obj)?;
    if let Ok(a) = arr.cast::<PyArray2<f32>>() {
        let ro = a.readonly();
        let view = ro.as_array();
        let (h, w) = view.dim();
        let data = row_major(&ro, view.iter().copied());
        return Ok((side(w, what)?, side(h, what)?, data));
    }
    if let Ok(a) = arr.cast::<PyArray2<f64>>() {
        let ro = a.readonly();
        let view = ro.as_array();
        let (h, w) = view.dim();
        let data = view.iter().map(|&x| x as f32).collect();
        return Ok((side(w, what)?, side(h, what)?, data));
    }
    Err(value_error(format!(
        "{what} must be a float32 (or float64) array of shape (H, W) in metres, got {}",
        describe(&arr)
    )))
}

/// The depth image of `obj` (see [`depth_values`]); 0 and NaN become missing, negative or
/// infinite values are errors.
pub fn depth_image(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<DepthImage> {
    let (w, h, data) = depth_values(obj, what)?;
    DepthImage::from_metres(w, h, data).map_err(|e| value_error(format!("{what}: {e}")))
}

fn float_of(v: &Bound<'_, PyAny>, what: &str) -> PyResult<f64> {
    v.extract::<f64>()
        .map_err(|_| value_error(format!("{what} must be a number")))
}

/// Intrinsics from a 3x3 matrix `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]` or a dict with `fx`,
/// `fy`, `cx`, `cy` (and optionally `width`, `height`, which must then match the image).
pub fn intrinsics(k: &Bound<'_, PyAny>, width: u32, height: u32) -> PyResult<CameraIntrinsics> {
    let (fx, fy, cx, cy) = if let Ok(d) = k.cast::<PyDict>() {
        let get = |key: &str| -> PyResult<f64> {
            let v = d
                .get_item(key)?
                .ok_or_else(|| value_error(format!("K: the dict has no `{key}`")))?;
            float_of(&v, &format!("K[{key:?}]"))
        };
        for (key, want) in [("width", width), ("height", height)] {
            if let Some(v) = d.get_item(key)? {
                let got: u64 = v
                    .extract()
                    .map_err(|_| value_error(format!("K[{key:?}] must be a whole number")))?;
                if got != u64::from(want) {
                    return Err(value_error(format!(
                        "K[{key:?}] = {got} but the image is {width}x{height}"
                    )));
                }
            }
        }
        (get("fx")?, get("fy")?, get("cx")?, get("cy")?)
    } else {
        let np = k.py().import("numpy")?;
        let arr = np
            .getattr("asarray")?
            .call((k,), Some(&[("dtype", "float64")].into_py_dict(k.py())?))
            .map_err(|e| {
                value_error(format!(
                    "K must be a 3x3 matrix or a dict of fx, fy, cx, cy: {e}"
                ))
            })?;
        let a = arr.cast::<PyArray2<f64>>().map_err(|_| {
            value_error(format!(
                "K must be a 3x3 matrix or a dict of fx, fy, cx, cy, got {}",
                describe(&arr)
            ))
        })?;
        let ro = a.readonly();
        let m = ro.as_array();
        if m.dim() != (3, 3) {
            return Err(value_error(format!(
                "K must be a 3x3 matrix, got {}",
                describe(&arr)
            )));
        }
        let structural = [
            (0, 1, 0.0),
            (1, 0, 0.0),
            (2, 0, 0.0),
            (2, 1, 0.0),
            (2, 2, 1.0),
        ];
        for (r, c, want) in structural {
            if m[(r, c)] != want {
                return Err(value_error(format!(
                    "K[{r}][{c}] = {} but a pinhole matrix without skew has {want} there",
                    m[(r, c)]
                )));
            }
        }
        (m[(0, 0)], m[(1, 1)], m[(0, 2)], m[(1, 2)])
    };
    CameraIntrinsics::new(fx, fy, cx, cy, width, height).map_err(crate::errors::core_error)
}

/// Intrinsics as the 3x3 matrix K.
pub fn k_matrix<'py>(py: Python<'py>, k: &CameraIntrinsics) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec(
        (3, 3),
        vec![k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
    )
    .unwrap_or_else(|_| Array2::eye(3))
    .into_pyarray(py)
}

/// An RGB image as a uint8 H x W x 3 array (the pixels move, no copy).
pub fn color_array<'py>(py: Python<'py>, img: RgbImage) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let (w, h) = img.dimensions();
    Array3::from_shape_vec((h as usize, w as usize, 3), img.into_raw())
        .map(|a| a.into_pyarray(py))
        .map_err(|e| value_error(format!("colour image: {e}")))
}

/// Row-major `width` x `height` float32 values as an H x W array.
pub fn f32_array<'py>(
    py: Python<'py>,
    width: u32,
    height: u32,
    data: Vec<f32>,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    Array2::from_shape_vec((height as usize, width as usize), data)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| value_error(format!("image: {e}")))
}

/// A 4x4 array-like as a row-major matrix of finite values.
pub fn matrix4(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[[f64; 4]; 4]> {
    let np = obj.py().import("numpy")?;
    let arr = np
        .getattr("asarray")?
        .call(
            (obj,),
            Some(&[("dtype", "float64")].into_py_dict(obj.py())?),
        )
        .map_err(|e| value_error(format!("{what} must be a 4x4 matrix: {e}")))?;
    let a = arr.cast::<PyArray2<f64>>().map_err(|_| {
        value_error(format!(
            "{what} must be a 4x4 matrix, got {}",
            describe(&arr)
        ))
    })?;
    let ro = a.readonly();
    let m = ro.as_array();
    if m.dim() != (4, 4) {
        return Err(value_error(format!(
            "{what} must be a 4x4 matrix, got {}",
            describe(&arr)
        )));
    }
    let mut out = [[0.0; 4]; 4];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, x) in row.iter_mut().enumerate() {
            *x = m[(r, c)];
        }
    }
    Ok(out)
}

/// A row-major 4x4 matrix as a float64 array.
pub fn matrix4_array<'py>(py: Python<'py>, m: &[[f64; 4]; 4]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = m.iter().flatten().copied().collect();
    Array2::from_shape_vec((4, 4), flat)
        .unwrap_or_else(|_| Array2::eye(4))
        .into_pyarray(py)
}

/// Six joint angles (radians) from a sequence.
pub fn joints(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; 6]> {
    let v: Vec<f64> = obj.extract().map_err(|_| {
        value_error(format!(
            "{what} must be a sequence of six angles in radians"
        ))
    })?;
    let q: [f64; 6] = v.as_slice().try_into().map_err(|_| {
        value_error(format!(
            "{what} must hold six angles in radians, got {}",
            v.len()
        ))
    })?;
    if let Some(x) = q.iter().find(|x| !x.is_finite()) {
        return Err(value_error(format!("{what}: {x} is not a finite angle")));
    }
    Ok(q)
}

/// A JSON value as the Python object `json.loads` would give.
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    match v {
        Value::Null => Ok(py.None().into_bound(py)),
        Value::Bool(b) => b.into_bound_py_any(py),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_bound_py_any(py)
            } else if let Some(u) = n.as_u64() {
                u.into_bound_py_any(py)
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_bound_py_any(py)
            }
        }
        Value::String(s) => s.into_bound_py_any(py),
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| json_to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            Ok(PyList::new(py, items)?.into_any())
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            Ok(d.into_any())
        }
    }
}

/// A serde value as a Python object (through its JSON form).
pub fn to_py<'py, T: serde::Serialize>(py: Python<'py>, x: &T) -> PyResult<Bound<'py, PyAny>> {
    let v = serde_json::to_value(x).map_err(|e| value_error(format!("cannot encode: {e}")))?;
    json_to_py(py, &v)
}

/// A Python dict of parameters (str keys; bool, int, float, str, list and dict values) as a
/// TOML value, the form of a parameter file.
pub fn py_to_toml(obj: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        let i: i64 = obj
            .extract()
            .map_err(|_| value_error(format!("`{at}`: integer out of range")))?;
        return Ok(toml::Value::Integer(i));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(obj.extract()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| value_error(format!("`{at}`: keys must be strings")))?;
            let path = if at.is_empty() {
                key.clone()
            } else {
                format!("{at}.{key}")
            };
            t.insert(key, py_to_toml(&v, &path)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items = obj
            .try_iter()?
            .map(|x| py_to_toml(&x?, at))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(toml::Value::Array(items));
    }
    // numpy scalars and other numbers.
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    Err(value_error(format!(
        "`{at}`: a {} is not a parameter value (bool, int, float, str, list or dict)",
        obj.get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "?".into())
    )))
}

/// A parameter document from `config`: `None`, a dict of tables, or the path of a TOML file
/// (str or `os.PathLike`). Returns the table and the file it came from.
pub fn config_table(
    config: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<(toml::Table, Option<std::path::PathBuf>)>> {
    let Some(c) = config else { return Ok(None) };
    if c.is_none() {
        return Ok(None);
    }
    if c.is_instance_of::<PyDict>() {
        return match py_to_toml(c, "")? {
            toml::Value::Table(t) => Ok(Some((t, None))),
            _ => Err(value_error("config must be a dict of tables")),
        };
    }
    let path: std::path::PathBuf = c.extract().map_err(|_| {
        value_error("config must be None, a dict or the path of a TOML file (str or os.PathLike)")
    })?;
    let text = dispick::core::read_text_capped(&path, "parameter file")
        .map_err(crate::errors::core_error)?;
    let t: toml::Table = toml::from_str(&text)
        .map_err(|e| value_error(format!("{}: not TOML: {}", path.display(), e.message())))?;
    Ok(Some((t, Some(path))))
}

/// `true` when `obj` is a str.
pub fn is_str(obj: &Bound<'_, PyAny>) -> bool {
    PyString::is_type_of(obj)
}

use pyo3::types::IntoPyDict;
