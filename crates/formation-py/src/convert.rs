//! Conversions from Python values: dicts to TOML tables (`Simulation.from_dict`, overrides)
//! and array-likes to points (`set_leader_path`, `set_leader_velocity`).

use numpy::PyReadonlyArrayDyn;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::errors;

/// Deepest nesting of dicts and lists a value may have: a scenario has a few levels, and a
/// container that holds itself would otherwise recurse until the stack overflows.
const MAX_DEPTH: usize = 32;

/// Converts a Python value to a TOML value; `key` is the dotted path and `file` what holds
/// it (`<dict>`, `overrides`), for messages. A value TOML cannot hold (an integer beyond 64
/// bits, nesting past [`MAX_DEPTH`]) is a `ScenarioError` naming the key; a type it has no
/// spelling for, a `TypeError`.
///
/// `bool`, `int`, `float`, `str`, `os.PathLike` (as a string), dicts with string keys,
/// lists and tuples, nested at most [`MAX_DEPTH`] deep; anything with `tolist()` (NumPy
/// arrays and scalars) is converted through it. `None` has no TOML spelling: leave the key
/// out instead.
pub fn to_toml(value: &Bound<'_, PyAny>, file: &str, key: &str) -> PyResult<toml::Value> {
    to_toml_at(value, file, key, 0)
}

/// [`to_toml`] of a value `depth` containers down.
fn to_toml_at(value: &Bound<'_, PyAny>, file: &str, key: &str, depth: usize) -> PyResult<toml::Value> {
    let name = if key.is_empty() { "the value" } else { key };
    let invalid = |message: String| errors::invalid(value.py(), file, name, message);
    if depth > MAX_DEPTH {
        return Err(invalid(format!("nested more than {MAX_DEPTH} deep (a dict or list that contains itself?)")));
    }
    // `bool` before `int`: in Python a bool is an int.
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if value.is_instance_of::<PyInt>() {
        return match value.extract::<i64>() {
            Ok(i) => Ok(toml::Value::Integer(i)),
            Err(_) => {
                // Python's str() of an int past 4 300 digits raises: show a long one by its size.
                let bits: u64 = value.call_method0("bit_length")?.extract()?;
                let shown = if bits <= 128 { value.to_string() } else { format!("of {bits} bits") };
                Err(invalid(format!("integer {shown} does not fit in a signed 64-bit integer")))
            }
        };
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(value.extract::<f64>()?));
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_str()?.to_string()));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        return Ok(toml::Value::Table(table_at(d, file, key, depth + 1)?));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items = value
            .try_iter()?
            .enumerate()
            .map(|(i, item)| to_toml_at(&item?, file, &format!("{key}[{i}]"), depth + 1))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(toml::Value::Array(items));
    }
    if value.hasattr("__fspath__")? {
        let os = value.py().import("os")?;
        let path = os.call_method1("fspath", (value,))?;
        if let Ok(s) = path.cast::<PyString>() {
            return Ok(toml::Value::String(s.to_str()?.to_string()));
        }
    }
    if value.hasattr("tolist")? {
        let plain = value.call_method0("tolist")?;
        // Guard against a `tolist` that returns an object of the same kind forever.
        if !plain.is(value) && !plain.hasattr("tolist")? {
            return to_toml_at(&plain, file, key, depth);
        }
    }
    let kind = value.get_type().name()?;
    let hint = if value.is_none() { " (leave the key out to use the default)" } else { "" };
    Err(PyTypeError::new_err(format!("{name}: a value of type {kind} has no TOML equivalent{hint}")))
}

/// Converts a dict with string keys to a TOML table (`file` names it in messages).
pub fn dict_to_table(d: &Bound<'_, PyDict>, file: &str) -> PyResult<toml::Table> {
    table_at(d, file, "", 0)
}

/// [`dict_to_table`] of a dict `depth` containers down.
fn table_at(d: &Bound<'_, PyDict>, file: &str, prefix: &str, depth: usize) -> PyResult<toml::Table> {
    let mut table = toml::Table::new();
    for (k, v) in d.iter() {
        let Ok(k) = k.cast::<PyString>() else {
            let kind = k.get_type().name()?;
            let at = if prefix.is_empty() { String::new() } else { format!(" in `{prefix}`") };
            return Err(PyTypeError::new_err(format!("scenario keys must be str, got {kind} ({k}){at}")));
        };
        let k = k.to_str()?.to_string();
        let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        table.insert(k, to_toml_at(&v, file, &path, depth)?);
    }
    Ok(table)
}

/// An override `value` as the TOML text the core's `KEY=VALUE` parser reads: strings are
/// quoted, bools lowercase, numbers exact (shortest round-trip).
pub fn override_text(value: &Bound<'_, PyAny>, key: &str) -> PyResult<String> {
    Ok(to_toml(value, "overrides", key)?.to_string())
}

/// Reads an array-like of real numbers as a float64 array; `what` names the argument and
/// `expected` the shape, for messages. Non-numeric data is a `TypeError`; ragged nesting a
/// `ValueError`.
fn real_array<'py>(value: &Bound<'py, PyAny>, what: &str, expected: &str) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let py = value.py();
    let np = py.import("numpy")?;
    let array = np.call_method1("asarray", (value,)).map_err(|e| {
        if e.is_instance_of::<PyValueError>(py) {
            PyValueError::new_err(format!("{what}: expected an array of shape {expected}: {}", e.value(py)))
        } else {
            PyTypeError::new_err(format!("{what}: expected an array of shape {expected}: {}", e.value(py)))
        }
    })?;
    let dtype = array.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected real numbers (a float or integer array of shape {expected}), got dtype {}",
            dtype.str()?
        )));
    }
    let array = array.call_method1("astype", ("float64",))?;
    array.extract::<PyReadonlyArrayDyn<'py, f64>>()
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")),
    }
}

/// A 2-vector from a sequence or array of two real numbers.
pub fn vector2(value: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; 2]> {
    let array = real_array(value, what, "(2,)")?;
    let view = array.as_array();
    if view.shape() != [2] {
        return Err(PyValueError::new_err(format!("{what}: expected shape (2,), got {}", shape_text(view.shape()))));
    }
    let flat: Vec<f64> = view.iter().copied().collect();
    let v = [flat[0], flat[1]];
    if !(v[0].is_finite() && v[1].is_finite()) {
        return Err(PyValueError::new_err(format!("{what}: expected finite numbers, got [{}, {}]", v[0], v[1])));
    }
    Ok(v)
}

/// Points from a (K, 2) array-like; an empty sequence is no points.
pub fn points(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[f64; 2]>> {
    let array = real_array(value, what, "(K, 2)")?;
    let view = array.as_array();
    if view.is_empty() && view.ndim() == 1 {
        return Ok(Vec::new());
    }
    if view.ndim() != 2 || view.shape()[1] != 2 {
        return Err(PyValueError::new_err(format!("{what}: expected shape (K, 2), got {}", shape_text(view.shape()))));
    }
    // Logical (row-major) order whatever the strides.
    let flat: Vec<f64> = view.iter().copied().collect();
    let out: Vec<[f64; 2]> = flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
    if let Some((k, p)) = out.iter().enumerate().find(|(_, p)| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(PyValueError::new_err(format!(
            "{what}: expected finite numbers, got [{}, {}] in row {k}",
            p[0], p[1]
        )));
    }
    Ok(out)
}

/// Actions: an array of shape `shape` whose last axis is 2, as rows of 2-vectors in
/// row-major order; a non-finite entry is refused, naming its index.
pub fn actions(value: &Bound<'_, PyAny>, shape: &[usize]) -> PyResult<Vec<[f64; 2]>> {
    let expected = shape_text(shape);
    let array = real_array(value, "actions", &expected)?;
    let view = array.as_array();
    if view.shape() != shape {
        return Err(PyValueError::new_err(format!(
            "actions: expected shape {expected}, got {}",
            shape_text(view.shape())
        )));
    }
    let flat: Vec<f64> = view.iter().copied().collect();
    if let Some(k) = flat.iter().position(|v| !v.is_finite()) {
        // The index of the bad entry along every axis.
        let mut index = Vec::with_capacity(shape.len());
        let mut rest = k;
        for d in shape.iter().rev() {
            index.push(rest % d);
            rest /= d;
        }
        index.reverse();
        let at = index.iter().map(usize::to_string).collect::<Vec<_>>().join(", ");
        return Err(PyValueError::new_err(format!("actions: expected finite numbers, got {} at [{at}]", flat[k])));
    }
    Ok(flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect())
}
