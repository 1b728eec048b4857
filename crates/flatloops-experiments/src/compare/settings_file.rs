//! A file of controller settings: the tables a comparison, sweep or tune
//! reads or writes, checked against the registry.

use super::error::CompareError;
use super::read_labelled;
use crate::controllers::ControllerTables;
use flatloops::params::Preset;
use serde::{Deserialize, Serialize};

/// A file of controller settings tables for one vehicle: what `flatloops
/// tune` writes as `tuned.toml`, and what the `settings` key of a compare
/// spec reads.
///
/// ```toml
/// vehicle = "paper"
///
/// [controllers.flatness]
/// k_position = [2.5, 2.5, 2.5]
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettingsFile {
    /// The vehicle preset the settings are for.
    pub vehicle: Preset,
    /// The settings tables by controller name (fields over the vehicle's defaults).
    pub controllers: ControllerTables,
}

impl SettingsFile {
    /// Parses `text` (`path` labels messages) and checks every table
    /// against the registry and the settings' ranges.
    pub fn from_toml(text: &str, path: &str) -> Result<Self, CompareError> {
        let file: SettingsFile = toml::from_str(text).map_err(|e| CompareError::Parse {
            path: path.to_string(),
            message: e.to_string(),
        })?;
        for (name, t) in &file.controllers {
            crate::controllers::resolve(name, &file.vehicle.vehicle(), Some(t)).map_err(
                |error| CompareError::Settings {
                    path: path.to_string(),
                    error,
                },
            )?;
        }
        Ok(file)
    }

    /// Reads and checks a settings file.
    pub fn load(path: &std::path::Path) -> Result<Self, CompareError> {
        let (text, label) = read_labelled(path)?;
        Self::from_toml(&text, &label)
    }

    /// The file as TOML text, after `header` (comment lines, each with its `#`).
    pub fn to_toml(&self, header: &str) -> String {
        let body = toml::to_string(self).expect("a settings file serializes");
        format!("{header}{body}")
    }
}
