//! The comparison as CSV and Markdown.

use super::{CompareReport, CompareRow};
use crate::schema::number::Finite as F;
use std::fmt::Write as _;

const DEG: f64 = 180.0 / core::f64::consts::PI;

const CSV_HEADER: &str = "flight,disturbance,controller,position_rmse_m,position_max_m,\
attitude_rmse_deg,attitude_max_deg,peak_thrust_n,peak_torque_x_nm,peak_torque_y_nm,\
peak_torque_z_nm,thrust_effort_n2s,torque_effort_n2m2s,saturation_s,thrust_limited_s,\
tilt_limited_s,max_tilt_deg,flown_s,completed,finite,ok";

/// The metrics of a row in the tables' column order, angles in degrees:
/// position RMSE and max, attitude RMSE and max, peak thrust, peak torque
/// x/y/z, thrust and torque effort, rotor saturation, thrust- and
/// tilt-limited time, max tilt, time flown.
fn metrics(r: &CompareRow) -> [f64; 15] {
    [
        r.position_rmse,
        r.position_max,
        r.attitude_rmse * DEG,
        r.attitude_max * DEG,
        r.peak_thrust,
        r.peak_torque[0],
        r.peak_torque[1],
        r.peak_torque[2],
        r.thrust_effort,
        r.torque_effort,
        r.saturation_time,
        r.thrust_limited_time,
        r.tilt_limited_time,
        r.max_tilt * DEG,
        r.flown,
    ]
}

/// Which CSV metric columns are written in exponent form (the others with
/// four decimals).
const CSV_EXPONENT: [bool; 15] = [
    true, true, true, true, true, true, true, true, true, true, false, false, false, false, false,
];

/// A CSV field: quoted (quotes doubled) when it holds a comma, a quote or
/// a line break.
pub(crate) fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

impl CompareReport {
    /// One line per row that stopped early or went non-finite (its flight
    /// is still in the table): flight, disturbance, controller and when.
    pub fn stopped(&self) -> Vec<String> {
        self.rows
            .iter()
            .filter(|r| !(r.completed && r.finite))
            .map(|r| {
                let why = r.stop.clone().unwrap_or_else(|| {
                    format!("stopped at t = {} s (finite: {})", r.flown, r.finite)
                });
                format!(
                    "flight `{}` / `{}` / `{}`: {why}",
                    r.flight, r.disturbance, r.controller
                )
            })
            .collect()
    }

    /// The table as CSV (header, then one line per row; angles in degrees).
    /// With the feedback axis ([`CompareSpec::extended`](super::CompareSpec::extended)) the columns
    /// `feedback`, `seed` and `estimate_rmse_m` follow `controller`.
    pub fn csv(&self) -> String {
        let ext = self.spec.extended();
        let mut out = if ext {
            CSV_HEADER.replacen(
                "controller,",
                "controller,feedback,seed,estimate_rmse_m,",
                1,
            )
        } else {
            String::from(CSV_HEADER)
        };
        out.push('\n');
        for r in &self.rows {
            let _ = write!(
                out,
                "{},{},{}",
                csv_field(&r.flight),
                csv_field(&r.disturbance),
                r.controller
            );
            if ext {
                let _ = write!(out, ",{},{},{:.6e}", r.feedback, r.seed, F(r.estimate_rmse));
            }
            for (v, exp) in metrics(r).iter().zip(CSV_EXPONENT) {
                let _ = if exp {
                    write!(out, ",{:.6e}", F(*v))
                } else {
                    write!(out, ",{:.4}", F(*v))
                };
            }
            let _ = writeln!(out, ",{},{},{}", r.completed, r.finite, r.ok);
        }
        out
    }

    /// The table as Markdown, with a heading stating the conditions.
    pub fn markdown(&self) -> String {
        let s = &self.spec;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "# Controller comparison\n\nVehicle `{:?}`, drag model `{:?}`, actuation `{:?}`, \
             {} s per flight, RK4 step {} s, control held over {} s.\n",
            s.vehicle, s.drag_model, s.actuation, s.duration, s.step, s.control_period
        );
        let ext = s.extended();
        if ext {
            let sn = s.sensors.unwrap_or_default();
            let es = s.estimator.unwrap_or_default();
            let names: Vec<&str> = s.feedback_axis().iter().map(|f| f.name()).collect();
            let rate = sn
                .rate_hz
                .map_or("every control step".to_string(), |r| format!("{r} Hz"));
            if let Some(suite) = &sn.suite {
                let r = suite.resolve();
                let (g, a) = r.imu_std();
                let yaw = r.yaw.map_or("no yaw source".to_string(), |y| {
                    format!(
                        "yaw σ {} rad at {} Hz, {} s latency",
                        y.noise, y.rate_hz, y.latency
                    )
                });
                let _ = writeln!(
                    out,
                    "Feedback {}, seeds {:?}. Sensors: the `{:?}` suite, gyro σ {g:.3e} rad/s at \
                     {} Hz (bias σ {} rad/s, walk {} rad/s/√s), accelerometer σ {a:.3e} m/s² at \
                     {} Hz, position σ {:?} m at {} Hz, {} s latency, {yaw}; control delay {} \
                     steps. H∞ θ = {}. `est RMSE` is the RMS of the estimate's position error.\n",
                    names.join(", "),
                    s.seed_axis(),
                    suite.preset,
                    r.gyro.rate_hz,
                    r.gyro.bias_std,
                    r.gyro.bias_walk,
                    r.accelerometer.rate_hz,
                    r.position.noise,
                    r.position.rate_hz,
                    r.position.latency,
                    sn.delay_steps,
                    es.theta
                );
            } else {
                let _ = writeln!(
                    out,
                    "Feedback {}, seeds {:?}. Sensor noise σ: position {:?} m, attitude {:?} rad, \
                 Euler rates {:?} rad/s; bias: position {:?} m, attitude {:?} rad, rates {:?} \
                 rad/s; measurements {}; control delay {} steps. H∞ θ = {}. `est RMSE` is \
                 the RMS of the estimate's position error.\n",
                    names.join(", "),
                    s.seed_axis(),
                    sn.position_noise,
                    sn.attitude_noise,
                    sn.rate_noise,
                    sn.position_bias,
                    sn.attitude_bias,
                    sn.rate_bias,
                    rate,
                    sn.delay_steps,
                    es.theta
                );
            }
        }
        let (head, rule) = if ext {
            ("| feedback | seed | est RMSE [m] |", "---|---:|---:|")
        } else {
            ("", "")
        };
        let _ = writeln!(
            out,
            "| flight | disturbance | controller |{head} pos RMSE [m] | pos max [m] | att RMSE [°] \
             | att max [°] | peak U1 [N] | peak τ x/y/z [N·m] | ∫U1² [N²s] | ∫τ² [N²m²s] \
             | rotor sat [s] | thrust lim [s] | tilt lim [s] | max tilt [°] | ok |",
            head = head.trim_start_matches('|'),
        );
        let _ = writeln!(
            out,
            "|---|---|---|{rule}---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---|"
        );
        for r in &self.rows {
            // A stopped flight is "stopped" whatever stopped it (the lines
            // after the table say why); a completed one with a metric that
            // is not a number, "non-finite".
            let ok = if r.ok {
                "yes".to_string()
            } else if !r.completed {
                format!("no (stopped at {:.3} s)", r.flown)
            } else if !r.finite {
                format!("no (non-finite at {:.3} s)", r.flown)
            } else {
                "no (tilt)".to_string()
            };
            let _ = write!(
                out,
                "| {} | {} | {} |",
                r.flight, r.disturbance, r.controller
            );
            if ext {
                let _ = write!(
                    out,
                    " {} | {} | {:.3e} |",
                    r.feedback,
                    r.seed,
                    F(r.estimate_rmse)
                );
            }
            let m = metrics(r);
            let _ = writeln!(
                out,
                " {:.3e} | {:.3e} | {:.3} | {:.3} | {:.4} | {:.3}/{:.3}/{:.3} | {:.4e} | {:.4e} | {:.3} | {:.3} | {:.3} | {:.2} | {} |",
                F(m[0]), F(m[1]), F(m[2]), F(m[3]), F(m[4]), F(m[5]), F(m[6]), F(m[7]),
                F(m[8]), F(m[9]), F(m[10]), F(m[11]), F(m[12]), F(m[13]), ok
            );
        }
        out
    }
}
