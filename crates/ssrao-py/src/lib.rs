//! The Python package `ssrao` (built by maturin from `pyproject.toml`): `ssrao.ao` on NumPy
//! depth and normals, `ssrao.AoParams` over the knob table, `ssrao.load` and `Scene.render` /
//! `Scene.reference` on the CPU, and `ssrao.compare`. The Python side (`python/ssrao/`) adds the
//! documentation and the type stubs; everything computed is here, with the GIL released.

use numpy::PyUntypedArrayMethods;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use ssrao_core::AoImage;

mod depth;
mod params;
mod scene;

pyo3::create_exception!(
    ssrao,
    LoadError,
    PyOSError,
    "A file could not be loaded: its message names the file (and the line, where there is one)."
);

/// `ssrao.compare(estimate, reference, mask=None)`: MAE, RMSE, bias (mean of estimate -
/// reference) and SSIM (7x7 windows) over the pixels where `mask` is true (all without one), as
/// `ssrao eval` measures them. Returns a dict with `mae`, `rmse`, `bias`, `ssim` and `pixels`.
#[pyfunction]
#[pyo3(signature = (estimate, reference, mask = None))]
fn compare<'py>(
    py: Python<'py>,
    estimate: &Bound<'py, PyAny>,
    reference: &Bound<'py, PyAny>,
    mask: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let estimate = depth::float32_array(py, estimate, "estimate")?;
    let reference = depth::float32_array(py, reference, "reference")?;
    let shape = estimate.shape().to_vec();
    let [height, width] = shape[..] else {
        return Err(PyValueError::new_err(format!(
            "estimate: expected an image of shape (height, width), got {shape:?}"
        )));
    };
    if reference.shape() != shape.as_slice() {
        return Err(PyValueError::new_err(format!(
            "reference: shape {:?}, the estimate's is {shape:?}",
            reference.shape()
        )));
    }
    let mask: Vec<bool> = match mask {
        Some(mask) => {
            let mask = depth::float32_array(py, mask, "mask").or_else(|_| {
                // Boolean masks: as 0/1.
                let as_float = mask.call_method1("astype", ("float32",))?;
                depth::float32_array(py, &as_float, "mask")
            })?;
            if mask.shape() != shape.as_slice() {
                return Err(PyValueError::new_err(format!(
                    "mask: shape {:?}, the images' is {shape:?}",
                    mask.shape()
                )));
            }
            mask.as_slice()?.iter().map(|&m| m != 0.0).collect()
        }
        None => vec![true; width * height],
    };
    let image = |values: &[f32]| AoImage {
        width: width as u32,
        height: height as u32,
        data: values.to_vec(),
    };
    let (estimate, reference) = (image(estimate.as_slice()?), image(reference.as_slice()?));
    let metrics = py.detach(|| ssrao_core::compare(&estimate, &reference, &mask));
    let result = PyDict::new(py);
    result.set_item("mae", metrics.mae)?;
    result.set_item("rmse", metrics.rmse)?;
    result.set_item("bias", metrics.bias)?;
    result.set_item("ssim", metrics.ssim)?;
    result.set_item("pixels", metrics.pixels)?;
    Ok(result)
}

/// The extension module `ssrao._ssrao`.
#[pymodule]
fn _ssrao(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(depth::ao, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(scene::load, m)?)?;
    m.add_class::<params::AoParams>()?;
    m.add_class::<scene::Scene>()?;
    m.add("LoadError", m.py().get_type::<LoadError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
