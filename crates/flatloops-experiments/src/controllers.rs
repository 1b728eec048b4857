//! Controller settings from files: the `[controllers.<name>]` tables of
//! compare and sweep specs, and the sweep parameters that set one setting.
//!
//! Every controller of the registry ([`CONTROLLER_NAMES`]) can be given a
//! table. A table holds any of the fields of that controller's settings
//! struct; the fields it leaves out keep the controller's defaults for the
//! flight's nominal vehicle ([`ControllerSettings::for_vehicle`]): the table
//! is merged over the serialized defaults, nested tables (`limits`) field by
//! field. The result is checked by the settings' `validate`.
//!
//! ```
//! use flatloops_experiments::controllers::{resolve, set_path, SetMode};
//! use flatloops::control::ControllerSettings;
//! use flatloops::Vehicle;
//!
//! let table: toml::Table = toml::from_str("k_position = [3.0, 3.0, 1.5]\nlimits = { tilt_max = 0.5 }").unwrap();
//! let s = resolve("flatness", &Vehicle::crazyflie(), Some(&table)).unwrap();
//! let ControllerSettings::Flatness(f) = s else { unreachable!() };
//! assert_eq!(f.k_position, [3.0, 3.0, 1.5]);
//! assert_eq!(f.limits.tilt_max, 0.5);
//! assert_eq!(f.limits.thrust_max_ratio, 2.0); // the vehicle's default
//!
//! // One component, or a scale of the whole field, as a sweep sets them.
//! let s = set_path(s, "k_position[2]", SetMode::Set(toml::Value::Float(2.0))).unwrap();
//! let s = set_path(s, "k_velocity", SetMode::Scale(0.5)).unwrap();
//! let ControllerSettings::Flatness(f) = s else { unreachable!() };
//! assert_eq!((f.k_position[2], f.k_velocity), (2.0, [2.0; 3]));
//!
//! let bad: toml::Table = toml::from_str("k_pos = [1.0, 1.0, 1.0]").unwrap();
//! let e = resolve("flatness", &Vehicle::paper(), Some(&bad)).unwrap_err();
//! assert_eq!(e.to_string().split(':').next(), Some("[controllers.flatness] `k_pos`"));
//! ```

use flatloops::control::{ControllerSettings, CONTROLLER_NAMES};
use flatloops::Vehicle;
use std::collections::BTreeMap;
use toml::{Table, Value};

/// The `[controllers]` tables of a file: controller name → its fields.
pub type ControllerTables = BTreeMap<String, Table>;

/// A controller table that cannot be used: which table, which field and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("[controllers.{table}] `{field}`: {message}")]
pub struct TableError {
    /// The controller's name as written.
    pub table: String,
    /// The field's dotted path in the table (`limits.tilt_max`,
    /// `k_rate[1]`); empty for the table itself.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl TableError {
    fn new(table: &str, field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            table: table.to_string(),
            field: field.into(),
            message: message.into(),
        }
    }
}

/// The registry's name `name`, or an error listing the names allowed.
pub fn controller_name(name: &str) -> Result<&'static str, TableError> {
    CONTROLLER_NAMES
        .iter()
        .copied()
        .find(|n| *n == name)
        .ok_or_else(|| {
            TableError::new(
                name,
                "",
                format!(
                    "not a controller of the registry (allowed: {})",
                    CONTROLLER_NAMES.join(", ")
                ),
            )
        })
}

/// `over` merged into `base`: nested tables field by field, any other
/// value of `over` replacing `base`'s (no check: the settings'
/// [`resolve`] checks the result).
pub fn overlay(base: &mut Table, over: &Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(Value::Table(b)), Value::Table(o)) => overlay(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// `settings` as the fields of its table.
pub fn to_table(settings: &ControllerSettings) -> Table {
    let name = settings.name();
    match Value::try_from(settings) {
        Ok(Value::Table(mut t)) => match t.remove(name) {
            Some(Value::Table(inner)) => inner,
            _ => unreachable!("a controller's settings serialize as a table"),
        },
        _ => unreachable!("the settings enum serializes as a table keyed by name"),
    }
}

/// The fields of `table` as dotted paths (nested tables expanded).
fn field_paths(table: &Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in table {
        let path = format!("{prefix}{k}");
        match v {
            Value::Table(t) => field_paths(t, &format!("{path}."), out),
            _ => out.push(path),
        }
    }
}

/// The setting fields of controller `name` (dotted paths, in the order of
/// its table), or `None` if no controller has that name.
pub fn fields(name: &str) -> Option<Vec<String>> {
    let s = ControllerSettings::for_vehicle(name, &Vehicle::paper())?;
    let mut out = Vec::new();
    field_paths(&to_table(&s), "", &mut out);
    Some(out)
}

fn merge(base: &mut Table, over: &Table, name: &str, prefix: &str) -> Result<(), TableError> {
    for (k, v) in over {
        let path = format!("{prefix}{k}");
        match base.get_mut(k) {
            None => {
                let mut allowed = Vec::new();
                field_paths(base, prefix, &mut allowed);
                return Err(TableError::new(
                    name,
                    path,
                    format!("unknown field (allowed: {})", allowed.join(", ")),
                ));
            }
            Some(Value::Table(b)) => match v {
                Value::Table(o) => merge(b, o, name, &format!("{path}."))?,
                _ => {
                    return Err(TableError::new(
                        name,
                        path,
                        format!("{v} is not a table (allowed: a table of its fields)"),
                    ))
                }
            },
            Some(slot) => *slot = v.clone(),
        }
    }
    Ok(())
}

/// Reads `fields` back as settings of controller `name`, then checks them.
fn from_table(name: &'static str, fields: Table) -> Result<ControllerSettings, TableError> {
    let mut outer = Table::new();
    outer.insert(name.to_string(), Value::Table(fields));
    let s: ControllerSettings = Value::Table(outer)
        .try_into()
        .map_err(|e: toml::de::Error| TableError::new(name, "", e.message().to_string()))?;
    s.validate().map_err(|e| {
        TableError::new(
            name,
            e.field,
            format!("{} is out of range (allowed: {})", e.value, e.allowed),
        )
    })?;
    Ok(s)
}

/// The settings of controller `name` for a flight whose nominal vehicle is
/// `vehicle`: `table` (if any) merged over the defaults for `vehicle`, then
/// validated. Errors name the table, the field and what is allowed.
pub fn resolve(
    name: &str,
    vehicle: &Vehicle,
    table: Option<&Table>,
) -> Result<ControllerSettings, TableError> {
    let name = controller_name(name)?;
    let defaults = ControllerSettings::for_vehicle(name, vehicle).expect("a registry name");
    let Some(table) = table else {
        return Ok(defaults);
    };
    let mut fields = to_table(&defaults);
    merge(&mut fields, table, name, "")?;
    from_table(name, fields)
}

/// `settings` with `table` merged over them, validated: a second table
/// over the settings a first one gave.
pub fn merge_over(
    settings: ControllerSettings,
    table: &Table,
) -> Result<ControllerSettings, TableError> {
    let name = settings.name();
    let mut fields = to_table(&settings);
    merge(&mut fields, table, name, "")?;
    from_table(name, fields)
}

/// How [`set_path`] changes a setting.
#[derive(Debug, Clone, PartialEq)]
pub enum SetMode {
    /// Sets the field (every element of an array field) to the value.
    Set(Value),
    /// Multiplies the numeric field (every element of an array field) by
    /// the factor.
    Scale(f64),
}

/// `settings` with the field at `path` (`k_position`, `k_position[1]`,
/// `limits.tilt_max`) changed by `mode`, then validated.
pub fn set_path(
    settings: ControllerSettings,
    path: &str,
    mode: SetMode,
) -> Result<ControllerSettings, TableError> {
    let name = settings.name();
    let mut fields = to_table(&settings);
    let unknown = |fields: &Table| {
        let mut allowed = Vec::new();
        field_paths(fields, "", &mut allowed);
        TableError::new(
            name,
            path,
            format!(
                "unknown field (allowed: {}, an array's element as `field[i]`)",
                allowed.join(", ")
            ),
        )
    };
    let (head, index) = match path.strip_suffix(']').and_then(|p| p.rsplit_once('[')) {
        Some((head, i)) => match i.parse::<usize>() {
            Ok(i) => (head, Some(i)),
            Err(_) => return Err(unknown(&fields)),
        },
        None => (path, None),
    };
    let copy = fields.clone();
    let parts: Vec<&str> = head.split('.').collect();
    let Some(field) = field_at(&mut fields, &parts) else {
        return Err(unknown(&copy));
    };
    let slot = match (index, field) {
        (None, v) => v,
        (Some(i), Value::Array(a)) => {
            let n = a.len();
            match a.get_mut(i) {
                Some(v) => v,
                None => {
                    return Err(TableError::new(
                        name,
                        path,
                        format!("index {i} is out of range (allowed: 0 to {})", n - 1),
                    ))
                }
            }
        }
        (Some(_), _) => return Err(unknown(&copy)),
    };
    let change = |v: &mut Value| -> Result<(), TableError> {
        match &mode {
            SetMode::Set(x) => {
                if let (Value::Float(_) | Value::Integer(_), Value::Float(_) | Value::Integer(_))
                | (Value::Boolean(_), Value::Boolean(_))
                | (Value::String(_), Value::String(_)) = (&*v, x)
                {
                    *v = x.clone();
                    Ok(())
                } else {
                    Err(TableError::new(
                        name,
                        path,
                        format!("{x} is not of the field's type (it holds {v})"),
                    ))
                }
            }
            SetMode::Scale(k) => match v {
                Value::Float(f) => {
                    *f *= k;
                    Ok(())
                }
                Value::Integer(n) => {
                    *v = Value::Float(*n as f64 * k);
                    Ok(())
                }
                _ => Err(TableError::new(
                    name,
                    path,
                    format!("cannot be scaled (allowed: a numeric field; it holds {v})"),
                )),
            },
        }
    };
    match slot {
        Value::Array(a) => a.iter_mut().try_for_each(change)?,
        v => change(v)?,
    }
    from_table(name, fields)
}

/// The field at the dotted path `parts` of `table` (not a table itself).
fn field_at<'a>(table: &'a mut Table, parts: &[&str]) -> Option<&'a mut Value> {
    let (first, rest) = parts.split_first()?;
    match (table.get_mut(*first)?, rest.is_empty()) {
        (Value::Table(_), true) => None,
        (v, true) => Some(v),
        (Value::Table(t), false) => field_at(t, rest),
        (_, false) => None,
    }
}

/// The settings as JSON, keyed by the controller's name (`{"pid": {…}}`):
/// what a flight's summary records.
pub fn to_json(settings: &ControllerSettings) -> serde_json::Value {
    serde_json::to_value(settings).expect("settings serialize")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn every_controller_has_a_table_form() {
        for name in CONTROLLER_NAMES {
            for v in [Vehicle::paper(), Vehicle::crazyflie()] {
                let d = ControllerSettings::for_vehicle(name, &v).unwrap();
                assert_eq!(resolve(name, &v, None).unwrap(), d);
                assert_eq!(resolve(name, &v, Some(&Table::new())).unwrap(), d);
                // The defaults read back from their own table.
                assert_eq!(from_table(name, to_table(&d)).unwrap(), d, "{name}");
            }
            let f = fields(name).unwrap();
            assert!(f.iter().any(|f| f == "limits.tilt_max"), "{name}: {f:?}");
        }
    }

    #[test]
    fn a_partial_table_keeps_the_vehicles_defaults() {
        let cf = Vehicle::crazyflie();
        let s = resolve("pid", &cf, Some(&table("vel_i_max = 0.5"))).unwrap();
        let d = ControllerSettings::for_vehicle("pid", &cf).unwrap();
        let (ControllerSettings::Pid(s), ControllerSettings::Pid(d)) = (s, d) else {
            panic!()
        };
        assert_eq!(s.vel_i_max, 0.5);
        assert_eq!(s.pos_p, d.pos_p);
        assert_ne!(
            d,
            ControllerSettings::for_vehicle("pid", &Vehicle::paper())
                .map(|p| match p {
                    ControllerSettings::Pid(p) => p,
                    _ => unreachable!(),
                })
                .unwrap()
        );
    }

    #[test]
    fn errors_name_table_field_and_what_is_allowed() {
        let v = Vehicle::paper();
        let e = resolve("lqr", &v, None).unwrap_err();
        assert!(
            e.to_string().contains("flatness, pid, se3, backstepping"),
            "{e}"
        );
        let e = resolve("se3", &v, Some(&table("kp = [1.0, 1.0]\nk_x = 1.0"))).unwrap_err();
        assert!(e.field == "k_x" && e.message.contains("kp, kr, kv"), "{e}");
        let e = resolve("se3", &v, Some(&table("limits = { tilt = 1.0 }"))).unwrap_err();
        assert!(
            e.field == "limits.tilt" && e.message.contains("limits.tilt_max"),
            "{e}"
        );
        let e = resolve("flatness", &v, Some(&table("k_rate = [1.0, -2.0, 1.0]"))).unwrap_err();
        assert_eq!(e.field, "k_rate[1]");
        assert!(e.message.contains("-2") && e.message.contains("> 0"), "{e}");
        let e = resolve("flatness", &v, Some(&table("k_rate = \"fast\""))).unwrap_err();
        assert!(e.to_string().contains("flatness"), "{e}");
    }

    #[test]
    fn set_path_sets_and_scales() {
        let d = resolve("flatness", &Vehicle::paper(), None).unwrap();
        let s = set_path(d, "limits.tilt_max", SetMode::Set(Value::Float(0.3))).unwrap();
        let ControllerSettings::Flatness(f) = s else {
            panic!()
        };
        assert_eq!(f.limits.tilt_max, 0.3);
        let s = set_path(
            d,
            "derivatives",
            SetMode::Set(Value::String("feed_forward".into())),
        );
        assert!(s.is_ok(), "{s:?}");
        for (path, mode, field) in [
            ("k_pos", SetMode::Scale(2.0), "k_pos"),
            ("k_rate[3]", SetMode::Scale(2.0), "k_rate[3]"),
            ("k_rate", SetMode::Scale(-1.0), "k_rate[0]"),
            ("derivatives", SetMode::Scale(2.0), "derivatives"),
            ("k_rate[0]", SetMode::Set(Value::Boolean(true)), "k_rate[0]"),
        ] {
            let e = set_path(d, path, mode).unwrap_err();
            assert_eq!(e.field, field, "{path}: {e}");
        }
    }
}
