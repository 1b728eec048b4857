//! The Python exceptions, and the library's typed errors mapped onto them.
//!
//! Every bad input becomes [`ScenarioError`] (a `ValueError`) with the
//! attributes `field`, `value` and `allowed` (each `None` where the error
//! does not say); a file that cannot be read is an `OSError`.

use flatloops_experiments::compare::CompareError;
use flatloops_experiments::scenario::ScenarioError as Scenario;
use flatloops_experiments::sweep::SweepError;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    _flatloops,
    ScenarioError,
    PyValueError,
    "A scenario, spec or setting is invalid. Attributes: `field` (the dotted \
     field, or None), `value` (the value found, or None) and `allowed` (what \
     is allowed, or None); the message says all three."
);

/// A [`ScenarioError`] with its message and attributes.
pub fn scenario_error(
    message: String,
    field: Option<String>,
    value: Option<String>,
    allowed: Option<String>,
) -> PyErr {
    Python::attach(|py| {
        let err = ScenarioError::new_err(message);
        let v = err.value(py);
        // Setting attributes on a fresh exception instance cannot fail.
        let _ = v.setattr("field", field);
        let _ = v.setattr("value", value);
        let _ = v.setattr("allowed", allowed);
        err
    })
}

/// The field a TOML parser's message is about: the name in "unknown field
/// `x`" or "missing field `x`", else the key on the line it points at.
pub fn parsed_field(message: &str) -> Option<String> {
    for marker in ["unknown field `", "missing field `", "unknown variant `"] {
        if let Some(i) = message.find(marker) {
            let rest = &message[i + marker.len()..];
            if marker.starts_with("unknown variant") {
                break;
            }
            return rest.split('`').next().map(str::to_string);
        }
    }
    // The parser quotes the offending line as `N | key = value`.
    message.lines().find_map(|l| {
        let (num, text) = l.split_once(" | ")?;
        num.trim().parse::<usize>().ok()?;
        let (key, _) = text.split_once('=')?;
        let key = key.trim().trim_start_matches('[').trim_end_matches(']');
        (!key.is_empty()).then(|| key.trim_matches('"').to_string())
    })
}

/// A bad input given as a parser message.
pub fn parse_error(message: String) -> PyErr {
    let field = parsed_field(&message);
    scenario_error(message, field, None, None)
}

/// A scenario error as a Python exception.
pub fn from_scenario(e: Scenario) -> PyErr {
    let message = e.to_string();
    match e {
        Scenario::Io { .. } => PyOSError::new_err(message),
        Scenario::Parse { .. } => parse_error(message),
        Scenario::Invalid {
            field,
            value,
            allowed,
            ..
        } => scenario_error(message, Some(field), Some(value), Some(allowed)),
        Scenario::Missing { field, hint, .. } => {
            scenario_error(message, Some(field), None, Some(hint))
        }
    }
}

/// A comparison error as a Python exception.
pub fn from_compare(e: CompareError) -> PyErr {
    let message = e.to_string();
    match e {
        CompareError::Io { .. } => PyOSError::new_err(message),
        CompareError::Parse { .. } => parse_error(message),
        CompareError::Invalid {
            field,
            value,
            allowed,
            ..
        } => scenario_error(message, Some(field), Some(value), Some(allowed.into())),
        CompareError::Controller { controller, .. } => scenario_error(
            message,
            Some(format!("controllers.{controller}")),
            None,
            None,
        ),
        CompareError::Settings { error, .. } => {
            let field = if error.field.is_empty() {
                format!("controllers.{}", error.table)
            } else {
                format!("controllers.{}.{}", error.table, error.field)
            };
            scenario_error(message, Some(field), None, Some(error.message))
        }
        CompareError::Setup(_) => scenario_error(message, None, None, None),
    }
}

/// A sweep error as a Python exception.
pub fn from_sweep(e: SweepError) -> PyErr {
    let message = e.to_string();
    match e {
        SweepError::Io { .. } => PyOSError::new_err(message),
        SweepError::Parse(_) => parse_error(message),
        SweepError::Spec {
            field,
            value,
            allowed,
        } => scenario_error(message, Some(field), Some(value), Some(allowed.into())),
        SweepError::Runs(m) | SweepError::Controllers(m) => {
            let field = m.split('`').nth(1).map(str::to_string);
            scenario_error(message, field, None, None)
        }
        SweepError::Mismatch { .. }
        | SweepError::Corrupt { .. }
        | SweepError::InputsChanged { .. }
        | SweepError::Busy { .. }
        | SweepError::Conflict { .. } => scenario_error(message, Some("out".into()), None, None),
        // A variant added later is still a bad input, never a crash.
        #[allow(unreachable_patterns)]
        _ => scenario_error(message, None, None, None),
    }
}

/// A value that is not of the shape a function takes.
pub fn bad_value(what: &str, allowed: &str) -> PyErr {
    PyValueError::new_err(format!("{what}: allowed {allowed}"))
}
