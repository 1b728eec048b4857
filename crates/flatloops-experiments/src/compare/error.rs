//! Why a comparison could not be read, is invalid, or could not be set up.

use crate::controllers::TableError;

/// A comparison could not be read, is invalid, or could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompareError {
    /// The TOML did not parse or has unknown or missing fields.
    #[error("{path}: {message}")]
    Parse {
        /// The file (or a label for a string).
        path: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// The file could not be read.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        message: String,
    },
    /// A field is out of its allowed range.
    #[error("{}`{field}` = {value} is out of range (allowed: {allowed})", file_prefix(.path))]
    Invalid {
        /// The file (empty when the spec was not read from one).
        path: String,
        /// The field's path in the spec, e.g. `flights[1].path.period`.
        field: String,
        /// The value as written.
        value: String,
        /// The allowed range.
        allowed: &'static str,
    },
    /// A controller rejected its settings.
    #[error("controller `{controller}`: {message}")]
    Controller {
        /// Which controller.
        controller: String,
        /// Its settings error.
        message: String,
    },
    /// A `[controllers.<name>]` table names no controller, holds an unknown
    /// field, or a value out of range.
    #[error("{path}: {error}")]
    Settings {
        /// The file (empty when the spec was not read from one).
        path: String,
        /// The table, the field and what is allowed.
        error: TableError,
    },
    /// The plant or the runner rejected a parameter.
    #[error("flight setup: {0}")]
    Setup(String),
}

impl CompareError {
    /// The same error naming the file `path` it was found in (settings and
    /// range errors; the others name their file already).
    pub fn in_file(self, path: &str) -> Self {
        match self {
            CompareError::Settings { error, .. } => CompareError::Settings {
                path: path.to_string(),
                error,
            },
            CompareError::Invalid {
                field,
                value,
                allowed,
                ..
            } => CompareError::Invalid {
                path: path.to_string(),
                field,
                value,
                allowed,
            },
            e => e,
        }
    }
}

/// A range error of field `field` (the file is named by the caller).
pub(crate) fn invalid(
    field: impl Into<String>,
    value: impl flatloops_sim::setting::Shown,
    allowed: &'static str,
) -> CompareError {
    CompareError::Invalid {
        path: String::new(),
        field: field.into(),
        value: value.shown(),
        allowed,
    }
}

/// `path: `, or nothing for an unnamed file.
fn file_prefix(path: &str) -> String {
    if path.is_empty() {
        String::new()
    } else {
        format!("{path}: ")
    }
}
