//! The one error type of the crate.

use std::path::PathBuf;

/// What can go wrong while reading a results folder or writing figures and
/// the report. Every variant names the file it is about.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A CSV file could not be parsed.
    #[error("{path}: {message}")]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// What was wrong, with the row when known.
        message: String,
    },
    /// A JSON summary could not be parsed.
    #[error("{path}: invalid JSON: {source}")]
    Json {
        /// The JSON file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },
    /// The folder holds nothing a report can be made from.
    #[error("{path}: no flights (flights/*.csv), tables (table*.md|csv) or compare.csv found")]
    Empty {
        /// The results folder.
        path: PathBuf,
    },
    /// Drawing a figure failed.
    #[error("figure {figure}: {message}")]
    Plot {
        /// The figure's file stem, e.g. `test1_states_1_6`.
        figure: String,
        /// The plotting backend's message.
        message: String,
    },
    /// Encoding a PNG image failed.
    #[error("{path}: PNG encoding: {message}")]
    Png {
        /// The PNG file.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}

impl ReportError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ReportError::Io {
            path: path.into(),
            source,
        }
    }
}
