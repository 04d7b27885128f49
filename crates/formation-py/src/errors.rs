//! The exception tree and the mapping of core errors onto it.
//!
//! `FormationError(Exception)` is the root; `ScenarioError` and `WorldError` are also
//! `ValueError`s (bad configuration is a bad value), and `UnknownKeyError` is the
//! `ScenarioError` of a key the format does not have. A scenario or map file that does not
//! exist raises the builtin `FileNotFoundError` (other I/O failures the matching `OSError`
//! subclass), with `filename` set, so that `except FileNotFoundError` works as everywhere
//! else in Python. Every one of them carries `key`, `path`, `line` and `pixel` attributes,
//! `None` where the error does not say.

use std::path::Path;

use formation_core::error::{WITH_OVERRIDES, printable};
use formation_core::{Error, ScenarioError, WorldError};
use pyo3::exceptions::{PyException, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

/// Where the exception classes live once the module has created them.
static FORMATION_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static SCENARIO_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static WORLD_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static UNKNOWN_KEY_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// The public module the classes say they belong to (`formation.ScenarioError`).
const PUBLIC_MODULE: &str = "formation";

/// Creates a class `name(*bases)` with a docstring, as `type(name, bases, dict)` would.
fn new_class<'py>(
    py: Python<'py>,
    name: &str,
    bases: &[Bound<'py, PyType>],
    doc: &str,
) -> PyResult<Bound<'py, PyType>> {
    let dict = PyDict::new(py);
    dict.set_item("__module__", PUBLIC_MODULE)?;
    dict.set_item("__doc__", doc)?;
    let bases = PyTuple::new(py, bases)?;
    let class = py.get_type::<PyType>().call1((name, bases, dict))?;
    Ok(class.cast_into::<PyType>()?)
}

/// Creates the exception classes (once per process) and adds them to module `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let root = FORMATION_ERROR.get_or_try_init(py, || {
        new_class(
            py,
            "FormationError",
            &[py.get_type::<PyException>()],
            "Base class of the errors raised by formation.",
        )
        .map(Bound::unbind)
    })?;
    let value_error = py.get_type::<PyValueError>();
    let scenario = SCENARIO_ERROR.get_or_try_init(py, || {
        new_class(
            py,
            "ScenarioError",
            &[root.bind(py).clone(), value_error.clone()],
            "A scenario that cannot be read or is invalid: a TOML syntax error, an unknown key, \
             an impossible value. The message names the file, key or line.",
        )
        .map(Bound::unbind)
    })?;
    let unknown = UNKNOWN_KEY_ERROR.get_or_try_init(py, || {
        new_class(
            py,
            "UnknownKeyError",
            &[scenario.bind(py).clone()],
            "A scenario key the format does not have (a misspelling, a table that does not take \
             it); `key` is the dotted key.",
        )
        .map(Bound::unbind)
    })?;
    let world = WORLD_ERROR.get_or_try_init(py, || {
        new_class(
            py,
            "WorldError",
            &[root.bind(py).clone(), value_error.clone()],
            "A world (map) that cannot be used: a malformed file, a pixel colour outside the \
             palette, a robot placed on an obstacle. The message names the file and pixel.",
        )
        .map(Bound::unbind)
    })?;
    m.add("FormationError", root.bind(py))?;
    m.add("ScenarioError", scenario.bind(py))?;
    m.add("UnknownKeyError", unknown.bind(py))?;
    m.add("WorldError", world.bind(py))?;
    Ok(())
}

/// Where in the input an error lies, as the exception's attributes: `key` (the dotted
/// scenario key), `path` (the file), `line` (1-based) and `pixel` (`(x, y)` from the
/// top-left), each `None` where the error does not say.
#[derive(Default)]
struct Place {
    key: Option<String>,
    path: Option<String>,
    line: Option<usize>,
    pixel: Option<(u32, u32)>,
}

impl Place {
    fn of_scenario(e: &ScenarioError) -> Self {
        // The file, without the note that overrides were applied.
        let file = |f: &str| Some(f.strip_suffix(WITH_OVERRIDES).unwrap_or(f).to_string());
        match e {
            ScenarioError::Io { path, .. } => Self { path: Some(path.display().to_string()), ..Self::default() },
            ScenarioError::Parse { file: f, line, .. } => Self { path: file(f), line: *line, ..Self::default() },
            ScenarioError::UnknownKey { file: f, line, key, .. } => {
                Self { key: Some(key.clone()), path: file(f), line: *line, ..Self::default() }
            }
            ScenarioError::Invalid { file: f, key, .. } => {
                Self { key: Some(key.clone()), path: file(f), ..Self::default() }
            }
            ScenarioError::Override(_) => Self::default(),
        }
    }

    fn of_world(e: &WorldError) -> Self {
        let path = |p: &Path| Some(p.display().to_string());
        match e {
            WorldError::Io { path: p, .. } => Self { path: path(p), ..Self::default() },
            WorldError::Named { key, path: p, .. } => {
                Self { key: Some(key.to_string()), path: path(p), ..Self::default() }
            }
            WorldError::Format { path: p, line, .. } => Self { path: path(p), line: *line, ..Self::default() },
            WorldError::Pixel { path: p, x, y, .. } => Self { path: path(p), pixel: Some((*x, *y)), ..Self::default() },
            WorldError::Geometry(_) => Self::default(),
        }
    }

    /// Sets the attributes on the exception `err` carries.
    fn attach(self, py: Python<'_>, err: PyErr) -> PyErr {
        let value = err.value(py);
        let set = || -> PyResult<()> {
            value.setattr("key", self.key)?;
            value.setattr("path", self.path)?;
            value.setattr("line", self.line)?;
            value.setattr("pixel", self.pixel)
        };
        // An exception object always takes attributes; if it did not, the message still names the place.
        let _ = set();
        err
    }
}

/// An instance of one of our classes, or a plain `ValueError` before the module is set up
/// (which cannot happen once `import` has succeeded).
fn raise(py: Python<'_>, class: &PyOnceLock<Py<PyType>>, message: String) -> PyErr {
    let message = printable(&message);
    match class.get(py) {
        Some(t) => PyErr::from_type(t.bind(py).clone(), message),
        None => PyValueError::new_err(message),
    }
}

/// An `OSError` of the subclass matching `source` (e.g. `FileNotFoundError`), with `errno`,
/// `strerror` and `filename` set when the operating system gave a code.
fn os_error(py: Python<'_>, path: &Path, source: &std::io::Error) -> PyErr {
    let class = PyErr::from(std::io::Error::from(source.kind())).get_type(py);
    let class = if class.is_subclass_of::<PyOSError>().unwrap_or(false) { class } else { py.get_type::<PyOSError>() };
    match source.raw_os_error() {
        Some(errno) => {
            // "No such file or directory (os error 2)" → "No such file or directory".
            let text = source.to_string();
            let strerror = text.split(" (os error").next().unwrap_or(&text).to_string();
            PyErr::from_type(class, (errno, strerror, path.display().to_string()))
        }
        None => PyErr::from_type(class, format!("{}: {source}", path.display())),
    }
}

/// The `ScenarioError` of an impossible value at `key` of `file`, with `key` and `path` set.
pub fn invalid(py: Python<'_>, file: &str, key: &str, message: String) -> PyErr {
    to_py(py, ScenarioError::Invalid { file: file.into(), key: key.into(), message }.into())
}

/// Maps a core error onto the exception tree; every exception carries its [`Place`].
pub fn to_py(py: Python<'_>, error: Error) -> PyErr {
    match error {
        Error::Scenario(e) => {
            let err = match &e {
                // Bytes read but not text: the file's content is wrong, not the system.
                ScenarioError::Io { source, .. } if source.kind() == std::io::ErrorKind::InvalidData => {
                    raise(py, &SCENARIO_ERROR, e.to_string())
                }
                ScenarioError::Io { path, source } => os_error(py, path, source),
                e @ ScenarioError::UnknownKey { .. } => raise(py, &UNKNOWN_KEY_ERROR, e.to_string()),
                e => raise(py, &SCENARIO_ERROR, e.to_string()),
            };
            Place::of_scenario(&e).attach(py, err)
        }
        Error::World(e) => {
            let err = match &e {
                WorldError::Io { path, source } | WorldError::Named { path, source, .. } => os_error(py, path, source),
                e => raise(py, &WORLD_ERROR, e.to_string()),
            };
            Place::of_world(&e).attach(py, err)
        }
        Error::Command(message) => PyValueError::new_err(message),
    }
}
