//! The ranges a comparison spec is checked against, field by field, each
//! refusal naming the field, the value and what is allowed.

use super::error::{invalid, CompareError};
use flatloops_sim::disturb::{DisturbError, Feedback};
use flatloops_sim::estimate::{EstimateError, EstimatorSettings};
use flatloops_sim::setting::SettingError;

use super::{airframe, ActuationSpec, CompareSpec, ControllerChoice, ATTITUDE_OFFSET_MAX};

impl CompareSpec {
    /// Checks every field; the error names the field, its value and the
    /// allowed range.
    pub fn validate(&self) -> Result<(), CompareError> {
        let settings = |error| CompareError::Settings {
            path: String::new(),
            error,
        };
        match &self.controllers {
            None => {}
            Some(ControllerChoice::Names(names)) => {
                if names.is_empty() {
                    return Err(invalid("controllers", "[]", "at least one controller"));
                }
                for (i, c) in names.iter().enumerate() {
                    crate::controllers::controller_name(c).map_err(settings)?;
                    if names[..i].contains(c) {
                        return Err(invalid(
                            format!("controllers[{i}]"),
                            c,
                            "each controller at most once",
                        ));
                    }
                }
            }
            Some(ControllerChoice::Tables(t)) => {
                if t.is_empty() {
                    return Err(invalid("controllers", "{}", "at least one controller"));
                }
                for name in t.keys() {
                    self.controller_settings(name)?;
                }
            }
        }
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= 3600.0) {
            return Err(invalid("duration", self.duration, "in (0, 3600] s"));
        }
        if !(self.step.is_finite() && self.step >= 1e-6 && self.step <= 0.01) {
            return Err(invalid("step", self.step, "in [1e-6, 0.01] s"));
        }
        let steps = (self.duration / self.step).round();
        if (steps * self.step - self.duration).abs() > 1e-9 * self.duration || steps > 1e8 {
            return Err(invalid(
                "duration",
                self.duration,
                "a whole number of steps, at most 1e8 of them",
            ));
        }
        let n = (self.control_period / self.step).round();
        if !(self.control_period.is_finite()
            && self.control_period <= 0.1
            && n >= 1.0
            && (n * self.step - self.control_period).abs() <= 1e-9 * self.control_period)
        {
            return Err(invalid(
                "control_period",
                self.control_period,
                "a whole multiple of step, <= 0.1 s",
            ));
        }
        if self.flights.is_empty() {
            return Err(invalid("flights", "[]", "at least one flight"));
        }
        for (i, f) in self.flights.iter().enumerate() {
            if f.name.trim().is_empty() || f.name.starts_with('.') || f.name.contains(['/', '\\']) {
                return Err(invalid(
                    format!("flights[{i}].name"),
                    format!("{:?}", f.name),
                    "a non-empty name without '/' or '\\', not starting with '.'",
                ));
            }
            unique_name(
                format!("flights[{i}].name"),
                &f.name,
                self.flights[..i].iter().map(|g| g.name.as_str()),
                "a name not used by another flight",
            )?;
            if let Err((field, value)) = f.path.check() {
                return Err(invalid(
                    format!("flights[{i}].path.{field}"),
                    value,
                    flatloops::trajectory::Path::ALLOWED,
                ));
            }
            if let Err((field, value)) = f.yaw.check() {
                return Err(invalid(
                    format!("flights[{i}].yaw.{field}"),
                    value,
                    "finite; period > 0",
                ));
            }
            for k in 0..3 {
                let v = f.initial_offset[k];
                if !(v.is_finite() && v.abs() <= 100.0) {
                    return Err(invalid(
                        format!("flights[{i}].initial_offset[{k}]"),
                        v,
                        "in [-100, 100] m",
                    ));
                }
                let v = f.initial_velocity[k];
                if !(v.is_finite() && v.abs() <= 100.0) {
                    return Err(invalid(
                        format!("flights[{i}].initial_velocity[{k}]"),
                        v,
                        "in [-100, 100] m/s",
                    ));
                }
                let (v, max, allowed) = match k {
                    2 => (
                        f.initial_attitude[k],
                        core::f64::consts::PI,
                        "in [-pi, pi] rad (yaw)",
                    ),
                    _ => (
                        f.initial_attitude[k],
                        ATTITUDE_OFFSET_MAX,
                        "in [-(pi/2 - 0.01), pi/2 - 0.01] rad (roll and pitch, short of the Euler singularity)",
                    ),
                };
                if !(v.is_finite() && v.abs() <= max) {
                    return Err(invalid(
                        format!("flights[{i}].initial_attitude[{k}]"),
                        v,
                        allowed,
                    ));
                }
            }
        }
        if self.disturbances.is_empty() {
            return Err(invalid("disturbances", "[]", "at least one disturbance"));
        }
        for (i, d) in self.disturbances.iter().enumerate() {
            if d.name.trim().is_empty() {
                return Err(invalid(
                    format!("disturbances[{i}].name"),
                    "\"\"",
                    "a non-empty name",
                ));
            }
            unique_name(
                format!("disturbances[{i}].name"),
                &d.name,
                self.disturbances[..i].iter().map(|g| g.name.as_str()),
                "a name not used by another disturbance",
            )?;
            for (field, v, lo, hi, allowed) in [
                ("kx", d.kx, -100.0, 500.0, "in [-100, 500] %"),
                ("ky", d.ky, -100.0, 500.0, "in [-100, 500] %"),
                ("kz", d.kz, -100.0, 500.0, "in [-100, 500] %"),
                ("mass", d.mass, -50.0, 100.0, "in [-50, 100] %"),
                ("inertia", d.inertia, -50.0, 100.0, "in [-50, 100] %"),
                ("arm_length", d.arm_length, -50.0, 100.0, "in [-50, 100] %"),
                (
                    "thrust_coefficient",
                    d.thrust_coefficient,
                    -50.0,
                    100.0,
                    "in [-50, 100] %",
                ),
                (
                    "torque_coefficient",
                    d.torque_coefficient,
                    -50.0,
                    100.0,
                    "in [-50, 100] %",
                ),
            ] {
                if !(v.is_finite() && v >= lo && v <= hi) {
                    return Err(invalid(format!("disturbances[{i}].{field}"), v, allowed));
                }
            }
            let rotors = self.actuation != ActuationSpec::Wrench;
            if !rotors && d.rotor_truth(&airframe(self.vehicle)).is_some() {
                return Err(invalid(
                    format!("disturbances[{i}].arm_length"),
                    d.arm_length,
                    "0 unless actuation is through rotors (rotor parameters need rotors)",
                ));
            }
            if let Some(w) = &d.wind {
                w.validate().map_err(|e| CompareError::Invalid {
                    path: String::new(),
                    field: format!("disturbances[{i}].wind.{}", e.field),
                    value: e.value,
                    allowed: e.allowed,
                })?;
            }
            if let Some(f) = &d.rotor_fault {
                if let Err(DisturbError::Setting(SettingError {
                    field,
                    value,
                    allowed,
                    ..
                })) = f.validate()
                {
                    return Err(invalid(
                        format!("disturbances[{i}].{field}"),
                        value,
                        allowed,
                    ));
                }
                if !rotors {
                    return Err(invalid(
                        format!("disturbances[{i}].rotor_fault"),
                        "set",
                        "only with actuation through rotors",
                    ));
                }
            }
        }
        if let Some(fb) = &self.feedback {
            if fb.is_empty() {
                return Err(invalid(
                    "feedback",
                    "[]",
                    "at least one of true, ekf, hinf, dkf",
                ));
            }
            for (i, f) in fb.iter().enumerate() {
                if fb[..i].contains(f) {
                    return Err(invalid(
                        format!("feedback[{i}]"),
                        f.name(),
                        "each feedback source at most once",
                    ));
                }
            }
        }
        if let Some(seeds) = &self.seeds {
            if seeds.is_empty() || seeds.len() > 10_000 {
                return Err(invalid("seeds", "[]", "1 to 10000 seeds"));
            }
            for (i, s) in seeds.iter().enumerate() {
                if seeds[..i].contains(s) {
                    return Err(invalid(format!("seeds[{i}]"), s, "each seed at most once"));
                }
            }
        }
        if let Some(sn) = &self.sensors {
            let sensor = |e: flatloops_sim::sensors::SensorError| CompareError::Invalid {
                path: String::new(),
                field: format!("sensors.{}", e.field),
                value: e.value,
                allowed: e.allowed,
            };
            sn.validate().map_err(sensor)?;
            sn.period_steps(self.control_period).map_err(sensor)?;
            if let Some(suite) = &sn.suite {
                suite
                    .resolve()
                    .timing(self.control_period)
                    .map_err(sensor)?;
                let filtered = self.feedback_axis().iter().any(|f| f.estimator().is_some());
                if filtered && self.estimator.and_then(|e| e.disturbance).is_none() {
                    return Err(invalid(
                        "estimator.disturbance".to_string(),
                        "none",
                        "set with [sensors.suite]: the filter on the vehicle's sensors carries the force and torque states",
                    ));
                }
            }
        }
        if let Some(es) = &self.estimator {
            // Once per filter on the feedback axis (the kind comes from
            // it), once as given if no filter flies.
            let mut kinds: Vec<_> = self
                .feedback_axis()
                .into_iter()
                .filter_map(Feedback::estimator)
                .collect();
            if kinds.is_empty() {
                kinds.push(es.kind);
            }
            for kind in kinds {
                let es = EstimatorSettings { kind, ..*es };
                if let Err(EstimateError::Setting(SettingError {
                    field,
                    value,
                    allowed,
                    ..
                })) = es.validate()
                {
                    return Err(invalid(format!("estimator.{field}"), value, allowed));
                }
            }
        }
        Ok(())
    }
}

/// A range error of field `field` when `name` is one of the `earlier`
/// names (a flight's or disturbance's name names its output files).
fn unique_name<'a>(
    field: String,
    name: &str,
    mut earlier: impl Iterator<Item = &'a str>,
    allowed: &'static str,
) -> Result<(), CompareError> {
    if earlier.any(|g| g == name) {
        return Err(invalid(field, name, allowed));
    }
    Ok(())
}
