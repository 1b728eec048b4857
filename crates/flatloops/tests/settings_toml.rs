//! Controller settings in files: every controller's settings round-trip
//! through TOML, as one tagged value and as a table per controller
//! (`[controllers.flatness] k_position = [2.0, 2.0, 2.0]`), unknown fields
//! are refused, and a bad value is named with its range.

use flatloops::control::flatness::FlatnessSettings;
use flatloops::control::{ControllerSettings, ControllerTable, CONTROLLER_NAMES};
use flatloops::Vehicle;
use serde::{Deserialize, Serialize};

/// The shape a scenario file gives the settings: a `controllers` table.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(default)]
    controllers: ControllerTable,
}

#[test]
fn every_controllers_settings_round_trip_as_a_tagged_value() {
    for v in [Vehicle::paper(), Vehicle::crazyflie()] {
        for s in ControllerSettings::all_for_vehicle(&v) {
            let text = toml::to_string(&s).unwrap();
            assert!(
                text.starts_with(&format!("[{}]", s.name())),
                "{}: {text}",
                s.name()
            );
            let back: ControllerSettings = toml::from_str(&text).unwrap();
            assert_eq!(back, s, "{text}");
        }
    }
}

#[test]
fn a_table_per_controller_round_trips() {
    for v in [Vehicle::paper(), Vehicle::crazyflie()] {
        let mut file = File {
            controllers: ControllerTable::default(),
        };
        for s in ControllerSettings::all_for_vehicle(&v) {
            file.controllers.set(s);
        }
        let text = toml::to_string(&file).unwrap();
        for name in CONTROLLER_NAMES {
            assert!(
                text.contains(&format!("[controllers.{name}]")),
                "{name}: {text}"
            );
        }
        let back: File = toml::from_str(&text).unwrap();
        assert_eq!(back, file, "{text}");
        for name in CONTROLLER_NAMES {
            assert_eq!(
                back.controllers.get(name, &v),
                ControllerSettings::for_vehicle(name, &v)
            );
        }
    }
}

#[test]
fn a_partial_table_sets_those_fields_and_leaves_the_defaults() {
    let text = "
[controllers.flatness]
k_position = [3.0, 3.0, 1.5]
derivatives = \"feed_forward\"

[controllers.flatness.limits]
thrust_max_ratio = 1.6
";
    let file: File = toml::from_str(text).unwrap();
    let d = FlatnessSettings::default();
    let s = file.controllers.flatness.unwrap();
    assert_eq!(s.k_position, [3.0, 3.0, 1.5]);
    assert_eq!(s.k_rate, d.k_rate);
    assert_eq!(s.limits.thrust_max_ratio, 1.6);
    assert_eq!(s.limits.tilt_max, d.limits.tilt_max);
    assert!(file.controllers.pid.is_none());
    let v = Vehicle::crazyflie();
    assert_eq!(
        file.controllers.get("pid", &v),
        ControllerSettings::for_vehicle("pid", &v)
    );
    assert_eq!(file.controllers.get("lqr", &v), None);
    assert!(file.controllers.validate().is_ok());
}

#[test]
fn unknown_fields_and_controllers_are_refused() {
    for text in [
        "[controllers.flatness]\nk_positon = [1.0, 1.0, 1.0]\n",
        "[controllers.flatness.limits]\nthrust_max = 40.0\n",
        "[controllers.pdi]\n",
    ] {
        let e = toml::from_str::<File>(text).unwrap_err().to_string();
        assert!(e.contains("unknown"), "{text}: {e}");
    }
}

#[test]
fn a_bad_value_is_named_with_its_range() {
    let text = "[controllers.se3]\nkv = [4.0, -1.0, 5.0]\n";
    let file: File = toml::from_str(text).unwrap();
    let e = file.controllers.validate().unwrap_err();
    assert_eq!((e.field, e.value), ("kv[1]", -1.0));
    assert_eq!(
        e.to_string(),
        "setting `kv[1]` = -1 is out of range: allowed finite and > 0"
    );
    let s = file.controllers.get("se3", &Vehicle::paper()).unwrap();
    assert_eq!(
        s.build(Vehicle::paper(), flatloops::DragModel::Position)
            .unwrap_err(),
        e
    );
}
