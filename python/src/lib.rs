//! `ked._ked`: the native half of the Python package `ked`. It evaluates the checked-in
//! kernels of `ked-kernels` by block name, with the inputs of `ked kernel --set`, and runs
//! the exact derivation of `ked-codegen` for `ked derive`'s JSON, reads and changes scenes
//! through `ked-runtime`'s parser and validation ([`scene`]) and runs them ([`analyses`]). The
//! Python half (`pysrc/ked/`) turns the results into NumPy arrays, result objects and tables.

mod analyses;
mod scene;

use std::collections::BTreeMap;

use pyo3::exceptions::{PyKeyError, PyValueError};
use pyo3::prelude::*;

type Evaluate = fn(&str, &dyn Fn(&str) -> f64, &mut [f64]) -> Option<(usize, usize)>;

/// The checked-in elements, by name.
fn module(element: &str) -> PyResult<(Evaluate, &'static [&'static str])> {
    Ok(match element {
        "cubic" => (ked_kernels::cubic::evaluate, &ked_kernels::cubic::BLOCKS),
        "quintic" => (ked_kernels::quintic::evaluate, &ked_kernels::quintic::BLOCKS),
        "septic" => (ked_kernels::septic::evaluate, &ked_kernels::septic::BLOCKS),
        other => {
            return Err(PyValueError::new_err(format!(
                "element: unknown element '{other}' (known: cubic, quintic, septic; other orders through ked.derive)"
            )))
        }
    })
}

/// The input names `ked kernel --set` accepts; `theta` gives c = cos θ and s = sin θ, and
/// the node-1 acceleration (ax1, ay1) comes from the rates of its rotating-frame velocity.
const INPUTS: [&str; 17] = [
    "L",
    "m",
    "EA",
    "EI",
    "thetadot",
    "thetaddot",
    "theta",
    "x1dot",
    "y1dot",
    "x1ddot",
    "y1ddot",
    "gX",
    "gY",
    "P0",
    "P1",
    "P2",
    "x",
];

/// Evaluates one block: returns (row-major values, rows, cols).
#[pyfunction]
fn kernel(element: &str, block: &str, frame: &str, values: BTreeMap<String, f64>) -> PyResult<(Vec<f64>, usize, usize)> {
    let (evaluate, blocks) = module(element)?;
    let function = match frame {
        "local" => block.to_string(),
        "global" => format!("{block}_global"),
        other => return Err(PyValueError::new_err(format!("frame: '{other}' is neither 'local' nor 'global'"))),
    };
    if block.ends_with("_global") {
        return Err(PyValueError::new_err(format!(
            "block: '{block}': name the block without _global and pass frame='global'"
        )));
    }
    if !blocks.contains(&function.as_str()) {
        let mut names: Vec<&str> = blocks.iter().map(|b| b.strip_suffix("_global").unwrap_or(b)).collect();
        names.sort_unstable();
        names.dedup();
        return Err(PyValueError::new_err(format!(
            "block: no block '{block}' in the {frame} frame of the {element} element (blocks: {})",
            names.join(", ")
        )));
    }
    for (k, v) in &values {
        if !INPUTS.contains(&k.as_str()) {
            return Err(PyKeyError::new_err(format!("{k}: unknown input (known: {})", INPUTS.join(", "))));
        }
        if !v.is_finite() {
            return Err(PyValueError::new_err(format!("{k}: {v} is not finite")));
        }
    }
    let get = |k: &str| values.get(k).copied().unwrap_or(0.0);
    let theta = get("theta");
    let value = |name: &str| -> f64 {
        match name {
            "c" => theta.cos(),
            "s" => theta.sin(),
            "ax1" => get("x1ddot") - get("thetadot") * get("y1dot"),
            "ay1" => get("y1ddot") + get("thetadot") * get("x1dot"),
            k => get(k),
        }
    };
    let mut out = vec![0.0; 32 * 32];
    let (rows, cols) = evaluate(&function, &value, &mut out).expect("a listed block with a large enough buffer");
    out.truncate(rows * cols);
    if let Some(bad) = out.iter().find(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!("{element} {function} is {bad} for these inputs (is L = 0?)")));
    }
    Ok((out, rows, cols))
}

/// The exact derivation of an element as `ked derive --format json` prints it.
#[pyfunction]
fn derive_json(continuity: u32, axial_continuity: u32) -> PyResult<String> {
    let spec = ked_codegen::ElementSpec::new(continuity, axial_continuity).map_err(PyValueError::new_err)?;
    let element = ked_codegen::derive(spec).map_err(PyValueError::new_err)?;
    Ok(ked_codegen::report::render(&element, ked_codegen::report::Format::Json))
}

#[pymodule]
fn _ked(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(kernel, m)?)?;
    m.add_function(wrap_pyfunction!(derive_json, m)?)?;
    m.add_function(wrap_pyfunction!(scene::scene_load, m)?)?;
    m.add_function(wrap_pyfunction!(scene::scene_from_text, m)?)?;
    m.add_function(wrap_pyfunction!(scene::scene_from_dict, m)?)?;
    m.add_function(wrap_pyfunction!(scene::scene_set, m)?)?;
    m.add_function(wrap_pyfunction!(scene::scene_json, m)?)?;
    m.add_function(wrap_pyfunction!(analyses::run, m)?)?;
    m.add_function(wrap_pyfunction!(analyses::modes, m)?)?;
    m.add_function(wrap_pyfunction!(analyses::effects, m)?)?;
    m.add("INPUTS", INPUTS.to_vec())?;
    Ok(())
}
