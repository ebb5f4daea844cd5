//! `ssrao.AoParams`: a parameter set whose attributes are the knob table's knobs
//! ([`ssrao_core::params::KNOBS`]), named as on the command line with `_` for `-`, checked as
//! they are set.

use pyo3::exceptions::{PyAttributeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyString};
use ssrao_core::params::{knob, Domain, Knob, KnobValue, KNOBS};
use ssrao_core::{AoParams as CoreParams, Preset};

/// The knob a Python name (`depth_ratio`) or a command-line name (`depth-ratio`) names.
fn knob_named(name: &str) -> PyResult<&'static Knob> {
    knob(&name.replace('_', "-")).ok_or_else(|| {
        let names: Vec<String> = KNOBS.iter().map(python_name).collect();
        PyAttributeError::new_err(format!(
            "AoParams has no parameter '{name}'; the parameters are {}",
            names.join(", ")
        ))
    })
}

/// A knob's name as a Python attribute.
pub(crate) fn python_name(knob: &Knob) -> String {
    knob.name.replace('-', "_")
}

/// The preset named `name`, or a `ValueError` listing them.
pub(crate) fn preset_named(name: &str) -> PyResult<Preset> {
    Preset::ALL.into_iter().find(|p| p.name() == name).ok_or_else(|| {
        let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
        PyValueError::new_err(format!("no preset '{name}'; the presets are {}", names.join(", ")))
    })
}

/// A knob's value as Python holds it: int, float, bool or the option's name.
fn to_python<'py>(py: Python<'py>, knob: &Knob, value: KnobValue) -> PyResult<Bound<'py, PyAny>> {
    Ok(match (knob.domain, value) {
        (Domain::Choice(options), KnobValue::Choice(i)) => PyString::new(py, options[i].name).into_any(),
        (_, KnobValue::Count(v)) => v.into_pyobject(py)?.into_any(),
        // The f32's shortest decimal (0.1, not 0.10000000149011612).
        (_, KnobValue::Real(v)) => v
            .to_string()
            .parse::<f64>()
            .unwrap_or(v as f64)
            .into_pyobject(py)?
            .into_any(),
        (_, KnobValue::Flag(v)) => PyBool::new(py, v).to_owned().into_any(),
        (_, KnobValue::Choice(i)) => i.into_pyobject(py)?.into_any(),
    })
}

/// A Python value for `knob`, checked against its domain (a bool is not a number here).
fn from_python(knob: &Knob, value: &Bound<'_, PyAny>) -> PyResult<KnobValue> {
    let wrong = || {
        PyValueError::new_err(format!(
            "{} must be {}, got {}",
            python_name(knob),
            knob.expected(),
            value.repr().map_or_else(|_| "?".into(), |r| r.to_string())
        ))
    };
    let is_bool = value.is_instance_of::<PyBool>();
    let parsed = match knob.domain {
        Domain::Count { .. } if !is_bool => value.extract::<u32>().map(KnobValue::Count).map_err(|_| wrong())?,
        Domain::Real { .. } if !is_bool => value
            .extract::<f64>()
            .map(|v| KnobValue::Real(v as f32))
            .map_err(|_| wrong())?,
        Domain::Flag => value.extract::<bool>().map(KnobValue::Flag).map_err(|_| wrong())?,
        Domain::Choice(_) => {
            let text: String = value.extract().map_err(|_| wrong())?;
            knob.parse(&text)
                .map_err(|e| PyValueError::new_err(format!("{}: {e}", python_name(knob))))?
        }
        _ => return Err(wrong()),
    };
    knob.check_value(parsed)
        .map_err(|e| PyValueError::new_err(e.to_string().replace(knob.name, &python_name(knob))))?;
    Ok(parsed)
}

/// AO parameters: a preset and any of its knobs changed.
///
/// `AoParams(preset="default", **knobs)`: every knob of `ssrao render --help` is an attribute,
/// named with `_` for `-` (`depth_ratio`, `radius_world`), checked when set (`ValueError`
/// outside its range). Knobs not in effect read as `None` (the radius fraction under a world
/// radius); setting `radius_world = None` goes back to the preset's fraction.
/// `AoParams.knobs()` describes every knob; `AoParams.presets()` names the presets.
#[pyclass(module = "ssrao", name = "AoParams", eq, from_py_object)]
#[derive(Clone, PartialEq)]
pub struct AoParams {
    pub(crate) inner: CoreParams,
}

impl AoParams {
    /// A preset's parameters with `knobs` (Python names) applied.
    pub(crate) fn build(preset: &str, knobs: Option<&Bound<'_, PyDict>>) -> PyResult<AoParams> {
        let mut params = AoParams {
            inner: preset_named(preset)?.params(),
        };
        params.apply(knobs)?;
        Ok(params)
    }

    /// `knobs` (keyword arguments: an unknown name is a `ValueError` here) applied in turn. A
    /// `radius_world` given without `max_radius_px` lifts the clamp
    /// (`ssrao_core::params::WORLD_RADIUS_CLAMP`), as `--radius-world` does on the command line.
    fn apply(&mut self, knobs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let Some(knobs) = knobs else { return Ok(()) };
        let given = |name: &str| {
            knobs
                .get_item(name)
                .ok()
                .flatten()
                .is_some_and(|value| !value.is_none())
        };
        if given("radius_world") && !given("max_radius_px") {
            self.inner.max_radius_px = ssrao_core::params::WORLD_RADIUS_CLAMP;
        }
        for (name, value) in knobs.iter() {
            let name: String = name.extract()?;
            self.set(&name, &value).map_err(|e| {
                if e.is_instance_of::<PyAttributeError>(knobs.py()) {
                    PyValueError::new_err(e.value(knobs.py()).to_string())
                } else {
                    e
                }
            })?;
        }
        Ok(())
    }

    fn set(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let knob = knob_named(name)?;
        if value.is_none() {
            return if knob.unset(&mut self.inner) {
                Ok(())
            } else {
                Err(PyValueError::new_err(format!("{} cannot be None", python_name(knob))))
            };
        }
        let value = from_python(knob, value)?;
        knob.set(&mut self.inner, value)
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }
}

#[pymethods]
impl AoParams {
    #[new]
    #[pyo3(signature = (preset = "default", **knobs))]
    fn new(preset: &str, knobs: Option<&Bound<'_, PyDict>>) -> PyResult<AoParams> {
        AoParams::build(preset, knobs)
    }

    /// The names of the presets, fastest first.
    #[staticmethod]
    fn presets() -> Vec<&'static str> {
        Preset::ALL.iter().map(|p| p.name()).collect()
    }

    /// Every knob: a list of dicts with `name`, `kind` (`int`, `float`, `bool` or `choice`),
    /// `expected` (the values it takes, in words), `choices`, `summary` and `doc`.
    #[staticmethod]
    fn knobs(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
        KNOBS
            .iter()
            .map(|knob| {
                let entry = PyDict::new(py);
                entry.set_item("name", python_name(knob))?;
                let (kind, choices): (&str, Vec<&str>) = match knob.domain {
                    Domain::Count { .. } => ("int", vec![]),
                    Domain::Real { .. } => ("float", vec![]),
                    Domain::Flag => ("bool", vec![]),
                    Domain::Choice(options) => ("choice", options.iter().map(|o| o.name).collect()),
                };
                entry.set_item("kind", kind)?;
                entry.set_item("expected", knob.expected())?;
                entry.set_item("choices", choices)?;
                entry.set_item("optional", knob.is_optional())?;
                entry.set_item("summary", knob.summary)?;
                entry.set_item("doc", knob.doc)?;
                Ok(entry)
            })
            .collect()
    }

    /// The knobs in effect as a dict of Python names to values.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let values = PyDict::new(py);
        for knob in KNOBS {
            if let Some(value) = knob.get(&self.inner) {
                values.set_item(python_name(knob), to_python(py, knob, value)?)?;
            }
        }
        Ok(values)
    }

    /// A copy with `knobs` changed.
    #[pyo3(signature = (**knobs))]
    fn replace(&self, knobs: Option<&Bound<'_, PyDict>>) -> PyResult<AoParams> {
        let mut copy = self.clone();
        copy.apply(knobs)?;
        Ok(copy)
    }

    fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let knob = knob_named(name)?;
        match knob.get(&self.inner) {
            Some(value) => to_python(py, knob, value),
            None => Ok(py.None().into_bound(py)),
        }
    }

    fn __setattr__(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set(name, value)
    }

    fn __dir__(&self) -> Vec<String> {
        let methods = ["knobs", "presets", "replace", "to_dict"].map(String::from);
        KNOBS.iter().map(python_name).chain(methods).collect()
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let mut fields = Vec::new();
        for knob in KNOBS {
            if let Some(value) = knob.get(&self.inner) {
                fields.push(format!("{}={}", python_name(knob), to_python(py, knob, value)?.repr()?));
            }
        }
        Ok(format!("AoParams({})", fields.join(", ")))
    }
}
