//! Scenes from Python: read, built from a dict, changed field by field, always through the
//! runtime's own parser and [`Scene::validate`], so that a scene that Python accepts is one
//! the CLI accepts, with the same error messages. A scene crosses into Python as its TOML
//! text (what the CLI writes back after `--step-deg`-style overrides): Python objects stay
//! plain data that pickle to Dask workers.

use ked_runtime::scene::{Scene, SceneError};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// What a [`SceneError`] carries, as the keyword arguments of `ked.errors.SceneError`.
struct Parts {
    file: String,
    line: Option<usize>,
    column: Option<usize>,
    field: Option<String>,
    value: Option<String>,
    problem: String,
}

/// The `table.key` and the value written on line `line` (1-based) of TOML `text`, if it is a
/// `key = value` line (the field a syntax error at that line is about).
fn field_at(text: &str, line: usize) -> Option<(String, String)> {
    let lines: Vec<&str> = text.lines().collect();
    let here = lines.get(line.checked_sub(1)?)?.trim();
    let (key, value) = here.split_once('=')?;
    let table = lines[..line - 1]
        .iter()
        .rev()
        .map(|l| l.trim())
        .find(|l| l.starts_with('['))
        .map(|h| h.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    let key = key.trim().trim_matches('"');
    let field = table.map_or(key.to_string(), |t| format!("{t}.{key}"));
    Some((field, value.trim().trim_matches('"').to_string()))
}

fn parts(e: &SceneError, text: Option<&str>) -> Parts {
    match e {
        SceneError::Read { file, source } => Parts {
            file: file.clone(),
            line: None,
            column: None,
            field: None,
            value: None,
            problem: format!("cannot read: {source}"),
        },
        SceneError::Syntax { file, line, column, message } => {
            // The runtime names the field itself when the error points at a table header.
            let is_field = |f: &str| f.contains('.') && f.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.');
            let named = message.split_once(": ").filter(|(f, _)| is_field(f)).map(|(f, _)| f.to_string());
            let at = text.and_then(|t| field_at(t, *line));
            Parts {
                file: file.clone(),
                line: Some(*line),
                column: Some(*column),
                field: named.or_else(|| at.as_ref().map(|a| a.0.clone())),
                value: at.map(|a| a.1),
                problem: message.clone(),
            }
        }
        SceneError::Invalid { file, field, value, problem } => Parts {
            file: file.clone(),
            line: None,
            column: None,
            field: Some(field.clone()),
            value: Some(value.clone()),
            problem: problem.clone(),
        },
    }
}

/// A `ked.errors.SceneError` with the runtime's message (the CLI's, less its `ked: `).
fn raise(py: Python<'_>, message: String, p: Parts) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let class = py.import("ked.errors")?.getattr("SceneError")?;
        let kw = PyDict::new(py);
        kw.set_item("file", p.file)?;
        kw.set_item("line", p.line)?;
        kw.set_item("column", p.column)?;
        kw.set_item("field", p.field)?;
        kw.set_item("value", p.value)?;
        kw.set_item("problem", p.problem)?;
        Ok(PyErr::from_value(class.call((message,), Some(&kw))?))
    };
    build().unwrap_or_else(|e| e)
}

pub fn scene_error(py: Python<'_>, e: &SceneError, text: Option<&str>) -> PyErr {
    raise(py, e.to_string(), parts(e, text))
}

/// Parses and validates scene text, raising `ked.errors.SceneError`.
pub fn parse(py: Python<'_>, text: &str, file: &str) -> PyResult<Scene> {
    Scene::parse(text, file).map_err(|e| scene_error(py, &e, Some(text)))
}

/// The canonical text of a validated scene (SI numbers), which [`parse`] reads back to it.
fn canonical(scene: &Scene) -> PyResult<String> {
    toml::to_string(scene).map_err(|e| PyValueError::new_err(format!("the scene does not serialise to TOML: {e}")))
}

/// `ked.Scene.load`: reads and validates a scene file; returns its canonical text.
#[pyfunction]
pub fn scene_load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<String> {
    let scene = Scene::load(&path).map_err(|e| {
        let text = std::fs::read_to_string(&path).ok();
        scene_error(py, &e, text.as_deref())
    })?;
    canonical(&scene)
}

/// `ked.Scene.from_text`: parses and validates TOML text; returns its canonical text.
#[pyfunction]
pub fn scene_from_text(py: Python<'_>, text: &str, file: &str) -> PyResult<String> {
    canonical(&parse(py, text, file)?)
}

/// A Python value as TOML: dicts (a None value is an absent key), lists and tuples, str, bool,
/// int, float; `field` names it in errors.
fn to_toml(py: Python<'_>, value: &Bound<'_, PyAny>, field: &str, file: &str) -> PyResult<toml::Value> {
    let bad = |problem: &str| {
        let value_text = value.repr().map(|r| r.to_string()).unwrap_or_default();
        let message = format!("{file}: {field} = {value_text}: {problem}");
        raise(
            py,
            message,
            Parts {
                file: file.to_string(),
                line: None,
                column: None,
                field: Some(field.to_string()),
                value: Some(value_text),
                problem: problem.to_string(),
            },
        )
    };
    if value.is_instance_of::<PyBool>() {
        Ok(toml::Value::Boolean(value.extract()?))
    } else if value.is_instance_of::<PyInt>() {
        value.extract::<i64>().map(toml::Value::Integer).map_err(|_| bad("is not a 64-bit integer"))
    } else if value.is_instance_of::<PyFloat>() {
        Ok(toml::Value::Float(value.extract()?))
    } else if value.is_instance_of::<PyString>() {
        Ok(toml::Value::String(value.extract()?))
    } else if let Ok(d) = value.downcast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| bad("has a key that is not a string"))?;
            if v.is_none() {
                continue; // None is an absent field (its default), as `Scene.to_dict` writes it
            }
            let sub = if field.is_empty() { key.clone() } else { format!("{field}.{key}") };
            table.insert(key, to_toml(py, &v, &sub, file)?);
        }
        Ok(toml::Value::Table(table))
    } else if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = value.try_iter()?.collect::<PyResult<_>>()?;
        let mut array = Vec::with_capacity(items.len());
        for (i, v) in items.iter().enumerate() {
            array.push(to_toml(py, v, &format!("{field}[{i}]"), file)?);
        }
        Ok(toml::Value::Array(array))
    } else if value.is_none() {
        Err(bad("None has no value in a list"))
    } else {
        // NumPy scalars and other numbers.
        value
            .extract::<f64>()
            .map(toml::Value::Float)
            .map_err(|_| bad("is not a number, string, bool, list or table"))
    }
}

/// Renders a TOML document, naming the scene in the error.
fn render(table: &toml::Table, file: &str) -> PyResult<String> {
    toml::to_string(table).map_err(|e| PyValueError::new_err(format!("{file}: not a TOML document: {e}")))
}

/// `ked.Scene.from_dict`: a scene from nested dicts, validated as a scene file; returns its
/// canonical text.
#[pyfunction]
pub fn scene_from_dict(py: Python<'_>, dict: &Bound<'_, PyDict>, file: &str) -> PyResult<String> {
    let toml::Value::Table(table) = to_toml(py, dict.as_any(), "", file)? else {
        unreachable!("a dict converts to a table")
    };
    let text = render(&table, file)?;
    scene_from_text(py, &text, file)
}

/// `Scene.set`: the scene with the field at a dotted `path` set to `value` (with units where
/// the field has them; None removes it), re-validated; returns the new canonical text. An
/// error names `path` and `value`.
#[pyfunction]
pub fn scene_set(py: Python<'_>, text: &str, file: &str, path: &str, value: &Bound<'_, PyAny>) -> PyResult<String> {
    let value_text = value.repr().map(|r| r.to_string()).unwrap_or_default();
    let fail = |problem: String| {
        raise(
            py,
            format!("{file}: {path} = {value_text}: {problem}"),
            Parts {
                file: file.to_string(),
                line: None,
                column: None,
                field: Some(path.to_string()),
                value: Some(value_text.clone()),
                problem,
            },
        )
    };
    let keys: Vec<&str> = path.split('.').collect();
    if keys.iter().any(|k| k.trim().is_empty()) {
        return Err(fail("is not a dotted field path (e.g. \"drive.speed\")".into()));
    }
    // None removes the field (back to its default, or an error if the scene needs it).
    let new = if value.is_none() { None } else { Some(to_toml(py, value, path, file)?) };
    let mut doc: toml::Table = toml::from_str(text).map_err(|e| fail(format!("the scene's own text does not read back: {e}")))?;
    let mut table = &mut doc;
    for (i, key) in keys[..keys.len() - 1].iter().enumerate() {
        let entry = table.entry(key.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        table = match entry {
            toml::Value::Table(t) => t,
            _ => return Err(fail(format!("{} is a value, not a table", keys[..=i].join(".")))),
        };
    }
    let last = keys[keys.len() - 1].to_string();
    match new {
        Some(v) => table.insert(last, v),
        None => table.remove(&last),
    };
    let changed = render(&doc, file)?;
    let scene = Scene::parse(&changed, file).map_err(|e| match e {
        // The validation names its own field (a change can make another field inconsistent).
        SceneError::Invalid { .. } => scene_error(py, &e, None),
        // A syntax error is in the new value: the rest was valid text.
        SceneError::Syntax { message, .. } => fail(message),
        SceneError::Read { .. } => scene_error(py, &e, None),
    })?;
    canonical(&scene)
}

/// `Scene.to_dict`: the validated scene as JSON, every quantity in SI.
#[pyfunction]
pub fn scene_json(py: Python<'_>, text: &str, file: &str) -> PyResult<String> {
    let scene = parse(py, text, file)?;
    serde_json::to_string(&scene).map_err(|e| PyValueError::new_err(e.to_string()))
}
