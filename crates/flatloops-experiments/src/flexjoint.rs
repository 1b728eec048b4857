//! Scenario files of the flexible-joint arm (Spong's reduced model, one
//! link or two; see [`flatloops::flexjoint`]) under the four-block
//! successive loops, and their flights and outputs.
//!
//! ```toml
//! kind = "flexible_joint"   # this form; without `kind`, a paper-form scenario
//! name = "flexible_joint"
//! description = "two links on elastic joints, swinging about a raised pose"
//!
//! [system]
//! links = 2                 # 1 or 2; every field below defaults to the preset
//! stiffness = [100.0, 100.0]  # N·m/rad, one per joint
//! motor_inertia = [0.1, 0.1]  # kg·m², reflected through the gear
//! # mass = [1.0, 1.0]  com = [0.5, 0.5]  inertia = [0.0833, 0.0833]  gravity = 9.81
//! # length = [1.0, 1.0]     # two links only (only l₁ enters the dynamics)
//!
//! [gains]                   # per block, one entry per joint, each in (0, 1e6]
//! k0 = [3.0, 3.0]           # link angle q₁      (default 3)
//! k1 = [4.0, 4.0]           # link rate q̇₁       (default 4)
//! k2 = [6.0, 6.0]           # motor angle q₂     (default 6)
//! k3 = [8.0, 8.0]           # motor rate q̇₂      (default 8)
//!
//! [[reference]]             # q₁* of each joint (default: the example's)
//! kind = "sine"
//! offset = -1.0707963
//! amplitude = 0.3
//! period = 2.5
//! phase = 0.0
//!
//! [initial_error]           # block errors at t = 0, default 0
//! link_angle = [0.1, -0.1]  # rad
//! # link_rate, motor_angle (rad), motor_rate (rad/s)
//!
//! [simulation]              # as in a paper-form scenario
//! duration = 6.0
//! step = 0.001
//! control = "continuous"
//! sample_interval = 0.01
//! ```
//!
//! The flight starts from the state whose block errors are
//! `[initial_error]` (each block's setpoint the chain's, given the blocks
//! before it). Its time series has the state `x = [q₁, q̇₁, q₂, q̇₂]` stacked
//! joint by joint in each block (x1…x4N), the block setpoints (x1_ref…,
//! the reference q₁* then the chain's virtual controls) and the motor
//! torques u1…uN.

use crate::output::{write_flight_files, FlightConditions, FlightSummary, SummaryHead};
use crate::scenario::{check_name, ScenarioError, Simulation};
use crate::series::{chain_csv, ChainRow};
use core::f64::consts::TAU;
use flatloops::arm::TwoLinkArm;
use flatloops::chain::SuccessiveLoops;
use flatloops::flexjoint::{FlexibleJoint, RigidLinks, SingleLink, TWO_LINK_REFERENCE};
use flatloops::trajectory::Signal;
use flatloops_sim::chain::{BlockStates, ChainSample};
use flatloops_sim::flexjoint::fly_flexible_joint;
use flatloops_sim::setting::number;
use flatloops_sim::simulate::Outcome;
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The `kind` of a flexible-joint scenario file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlexKind {
    /// Spong's flexible-joint arm.
    FlexibleJoint,
}

/// The `[system]` table: the number of links and any parameter that
/// differs from the preset ([`FlexibleJoint::single_link`],
/// [`FlexibleJoint::two_link`]). Vectors hold one entry per link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSpec {
    /// 1 or 2.
    pub links: usize,
    /// Joint stiffnesses \[N·m/rad\].
    pub stiffness: Option<Vec<f64>>,
    /// Motor inertias reflected through the gear \[kg·m²\].
    pub motor_inertia: Option<Vec<f64>>,
    /// Link masses \[kg\].
    pub mass: Option<Vec<f64>>,
    /// Joint-to-centre-of-mass distances \[m\].
    pub com: Option<Vec<f64>>,
    /// Link inertias about their centres of mass \[kg·m²\].
    pub inertia: Option<Vec<f64>>,
    /// Link lengths \[m\] (two links only).
    pub length: Option<Vec<f64>>,
    /// Gravity \[m/s²\].
    pub gravity: Option<f64>,
}

/// The `[gains]` table: the diagonal of each block's gain Kᵢ.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlexGains {
    /// Link angle block.
    pub k0: Option<Vec<f64>>,
    /// Link rate block.
    pub k1: Option<Vec<f64>>,
    /// Motor angle block.
    pub k2: Option<Vec<f64>>,
    /// Motor rate block.
    pub k3: Option<Vec<f64>>,
}

/// The `[initial_error]` table: the block errors at t = 0.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlexInitialError {
    /// q₁ − q₁* \[rad\].
    pub link_angle: Option<Vec<f64>>,
    /// q̇₁ − q̇₁* \[rad/s\].
    pub link_rate: Option<Vec<f64>>,
    /// q₂ − q₂* \[rad\].
    pub motor_angle: Option<Vec<f64>>,
    /// q̇₂ − q̇₂* \[rad/s\].
    pub motor_rate: Option<Vec<f64>>,
}

/// One flexible-joint scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlexScenario {
    /// `"flexible_joint"`.
    pub kind: FlexKind,
    /// Name, used for output file names (letters, digits, `-`, `_`).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The arm.
    pub system: SystemSpec,
    /// Gains per block.
    #[serde(default)]
    pub gains: FlexGains,
    /// The link-angle reference, one signal per joint.
    pub reference: Option<Vec<Signal>>,
    /// Block errors at t = 0.
    #[serde(default)]
    pub initial_error: FlexInitialError,
    /// Timing.
    pub simulation: Simulation,
}

/// The example's gains per block (`examples/flexible_joint.rs`).
const DEFAULT_GAINS: [f64; 4] = [3.0, 4.0, 6.0, 8.0];

/// A parameter's allowed range: (lowest, lowest allowed, highest, text).
type Range = (f64, bool, f64, &'static str);
const POSITIVE: Range = (0.0, false, 1e6, "in (0, 1e6]");
const LENGTH: Range = (0.0, true, 1e3, "in [0, 1e3] m");
const GRAVITY: Range = (0.0, true, 100.0, "in [0, 100] m/s^2");
const ANGLE: Range = (-TAU, true, TAU, "in [-2pi, 2pi] rad");
const RATE: Range = (-1e3, true, 1e3, "in [-1e3, 1e3] rad/s");

fn in_range(v: f64, (lo, closed, hi, _): Range) -> bool {
    v.is_finite() && v <= hi && if closed { v >= lo } else { v > lo }
}

/// The parameters of the arm flown, every field resolved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlexParameters {
    /// Number of links.
    pub links: usize,
    /// Joint stiffnesses \[N·m/rad\].
    pub stiffness: Vec<f64>,
    /// Motor inertias \[kg·m²\].
    pub motor_inertia: Vec<f64>,
    /// Link masses \[kg\].
    pub mass: Vec<f64>,
    /// Centre-of-mass distances \[m\].
    pub com: Vec<f64>,
    /// Link inertias \[kg·m²\].
    pub inertia: Vec<f64>,
    /// Link lengths \[m\] (two links).
    pub length: Vec<f64>,
    /// Gravity \[m/s²\].
    pub gravity: f64,
    /// The gains' diagonals, blocks 0 … 3.
    pub gains: [Vec<f64>; 4],
    /// The link-angle reference.
    pub reference: Vec<Signal>,
    /// The block errors at t = 0.
    pub initial_error: [Vec<f64>; 4],
}

impl FlexScenario {
    /// Parses TOML text; `path` names the source in messages.
    pub fn from_toml(text: &str, path: &str) -> Result<Self, ScenarioError> {
        let s: FlexScenario = ScenarioError::parse(text, path)?;
        s.parameters(path)?;
        Ok(s)
    }

    /// Checks every value and resolves the defaults; the error names the
    /// field, the value and what is allowed.
    pub fn parameters(&self, path: &str) -> Result<FlexParameters, ScenarioError> {
        let bad = |field: &str, value: String, allowed: &str| {
            ScenarioError::invalid(path, field, value, allowed)
        };
        check_name(&self.name).map_err(|(value, allowed)| bad("name", value, &allowed))?;
        let sys = &self.system;
        let n = sys.links;
        if !(1..=2).contains(&n) {
            return Err(bad("system.links", n.to_string(), "1 or 2"));
        }
        let (one, two) = (FlexibleJoint::single_link(), FlexibleJoint::two_link());
        let preset: [Vec<f64>; 6] = if n == 1 {
            let l = one.links;
            [
                one.stiffness.as_slice().to_vec(),
                one.motor_inertia.as_slice().to_vec(),
                vec![l.mass],
                vec![l.com],
                vec![l.inertia],
                vec![],
            ]
        } else {
            let l = two.links;
            [
                two.stiffness.as_slice().to_vec(),
                two.motor_inertia.as_slice().to_vec(),
                l.mass.to_vec(),
                l.com.to_vec(),
                l.inertia.to_vec(),
                l.length.to_vec(),
            ]
        };
        // One vector per joint: given (checked entry by entry) or the preset's.
        let vector = |field: &str, given: &Option<Vec<f64>>, default: Vec<f64>, range: Range| {
            let v = given.clone().unwrap_or(default);
            if v.len() != n {
                return Err(bad(
                    field,
                    format!("{} entries", v.len()),
                    &format!("one entry per link ({n})"),
                ));
            }
            match v.iter().position(|&x| !in_range(x, range)) {
                Some(i) => Err(bad(&format!("{field}[{i}]"), number(v[i]), range.3)),
                None => Ok(v),
            }
        };
        let [k, j, m, c, i, l] = preset;
        let stiffness = vector("system.stiffness", &sys.stiffness, k, POSITIVE)?;
        let motor_inertia = vector("system.motor_inertia", &sys.motor_inertia, j, POSITIVE)?;
        let mass = vector("system.mass", &sys.mass, m, POSITIVE)?;
        let com = vector("system.com", &sys.com, c, LENGTH)?;
        let inertia = vector("system.inertia", &sys.inertia, i, POSITIVE)?;
        let length = if n == 1 {
            if let Some(v) = &sys.length {
                return Err(bad(
                    "system.length",
                    format!("{v:?}"),
                    "absent for one link (its length does not enter the dynamics)",
                ));
            }
            Vec::new()
        } else {
            vector("system.length", &sys.length, l, LENGTH)?
        };
        let gravity = sys.gravity.unwrap_or(9.81);
        if !in_range(gravity, GRAVITY) {
            return Err(bad("system.gravity", number(gravity), GRAVITY.3));
        }
        let g = &self.gains;
        let mut gains: [Vec<f64>; 4] = Default::default();
        for (b, (name, given)) in [("k0", &g.k0), ("k1", &g.k1), ("k2", &g.k2), ("k3", &g.k3)]
            .into_iter()
            .enumerate()
        {
            gains[b] = vector(
                &format!("gains.{name}"),
                given,
                vec![DEFAULT_GAINS[b]; n],
                POSITIVE,
            )?;
        }
        let reference = self
            .reference
            .clone()
            .unwrap_or_else(|| TWO_LINK_REFERENCE[..n].to_vec());
        if reference.len() != n {
            return Err(bad(
                "reference",
                format!("{} signals", reference.len()),
                &format!("one signal per link ({n})"),
            ));
        }
        for (q, sig) in reference.iter().enumerate() {
            sig.check().map_err(|(f, v)| {
                bad(
                    &format!("reference[{q}].{f}"),
                    number(v),
                    "finite (period > 0)",
                )
            })?;
        }
        let ie = &self.initial_error;
        let z = vec![0.0; n];
        let initial_error = [
            vector("initial_error.link_angle", &ie.link_angle, z.clone(), ANGLE)?,
            vector("initial_error.link_rate", &ie.link_rate, z.clone(), RATE)?,
            vector(
                "initial_error.motor_angle",
                &ie.motor_angle,
                z.clone(),
                ANGLE,
            )?,
            vector("initial_error.motor_rate", &ie.motor_rate, z, RATE)?,
        ];
        self.simulation
            .check()
            .map_err(|(f, v, allowed)| bad(&format!("simulation.{f}"), v, allowed))?;
        Ok(FlexParameters {
            links: n,
            stiffness,
            motor_inertia,
            mass,
            com,
            inertia,
            length,
            gravity,
            gains,
            reference,
            initial_error,
        })
    }
}

/// One logged instant of a flexible-joint flight, blocks stacked.
#[derive(Debug, Clone, PartialEq)]
pub struct FlexRow {
    /// Time \[s\].
    pub t: f64,
    /// `[q₁, q̇₁, q₂, q̇₂]`, joint by joint in each block.
    pub x: Vec<f64>,
    /// The block setpoints, in the same order.
    pub x_ref: Vec<f64>,
    /// Motor torques \[N·m\].
    pub u: Vec<f64>,
}

/// The metrics of a flexible-joint flight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlexMetrics {
    /// Number of samples the RMSE is taken over.
    pub samples: usize,
    /// RMSE of each state against its block setpoint (x1…x4N).
    pub rmse: Vec<f64>,
    /// |x − x_ref| of each state at the last sample.
    pub final_error: Vec<f64>,
    /// Peak |u| of each motor torque \[N·m\].
    pub peak_u: Vec<f64>,
}

impl FlexMetrics {
    fn of(rows: &[FlexRow]) -> Self {
        let states = rows.first().map_or(0, |r| r.x.len());
        let inputs = rows.first().map_or(0, |r| r.u.len());
        let mut sq = vec![0.0; states];
        let mut peak_u = vec![0.0f64; inputs];
        for r in rows {
            for (s, (x, x_ref)) in sq.iter_mut().zip(r.x.iter().zip(&r.x_ref)) {
                *s += (x - x_ref) * (x - x_ref);
            }
            for (p, u) in peak_u.iter_mut().zip(&r.u) {
                *p = p.max(u.abs());
            }
        }
        let n = rows.len().max(1) as f64;
        Self {
            samples: rows.len(),
            rmse: sq.iter().map(|s| (s / n).sqrt()).collect(),
            final_error: rows.last().map_or_else(Vec::new, |r| {
                r.x.iter()
                    .zip(&r.x_ref)
                    .map(|(x, x_ref)| (x - x_ref).abs())
                    .collect()
            }),
            peak_u,
        }
    }
}

/// One flown flexible-joint scenario.
#[derive(Debug, Clone)]
pub struct FlexRun {
    /// The scenario flown.
    pub scenario: FlexScenario,
    /// Its resolved parameters.
    pub parameters: FlexParameters,
    /// Logged samples (up to the stop, if any).
    pub rows: Vec<FlexRow>,
    /// Metrics over the samples.
    pub metrics: FlexMetrics,
    /// How the flight ended; the state is `[q₁, q̇₁, q₂, q̇₂]` stacked.
    pub outcome: Outcome<Vec<f64>>,
}

fn stacked<const N: usize>(x: &BlockStates<N, 4>) -> Vec<f64> {
    x.iter().flat_map(|b| b.iter().copied()).collect()
}

fn vector<const N: usize>(v: &[f64]) -> SVector<f64, N> {
    SVector::from_fn(|j, _| v[j])
}

/// Flies one arm of N links (D = 4N).
fn fly_arm<L: RigidLinks<N>, const N: usize, const D: usize>(
    arm: &FlexibleJoint<L, N>,
    p: &FlexParameters,
    s: &Simulation,
    path: &str,
) -> Result<(Vec<FlexRow>, Outcome<Vec<f64>>), ScenarioError> {
    let invalid = |field: &str, value: String, allowed: &str| {
        ScenarioError::invalid(path, field, value, allowed)
    };
    let ctl = SuccessiveLoops::new(p.gains.clone().map(|k| vector::<N>(&k)))
        .map_err(|e| invalid("gains", e.to_string(), "finite and > 0"))?;
    let reference: [Signal; N] = core::array::from_fn(|j| p.reference[j]);
    let e0 = p.initial_error.clone().map(|e| vector::<N>(&e));
    let timing = s.timing();
    let mut rows = Vec::with_capacity(timing.steps / timing.steps_per_sample + 1);
    let outcome = fly_flexible_joint::<L, N, D>(
        arm,
        &ctl,
        &reference,
        &e0,
        &timing.clock(),
        timing.steps_per_sample,
        |c: &ChainSample<N, 4>| {
            rows.push(FlexRow {
                t: c.t,
                x: stacked(&c.x),
                x_ref: stacked(&c.setpoints),
                u: c.u.as_slice().to_vec(),
            })
        },
    )
    .map_err(|e| {
        invalid(
            "initial_error",
            e.to_string(),
            "block errors from which the chain's setpoints exist at t = 0",
        )
    })?;
    Ok((rows, outcome.map(|x| stacked(&x))))
}

/// Flies a scenario (validating it first), keeping every sample.
pub fn fly(scenario: &FlexScenario) -> Result<FlexRun, ScenarioError> {
    let path = scenario.name.as_str();
    let p = scenario.parameters(path)?;
    let s = &scenario.simulation;
    let (rows, outcome) = if p.links == 1 {
        let arm = FlexibleJoint {
            links: SingleLink {
                mass: p.mass[0],
                com: p.com[0],
                inertia: p.inertia[0],
                gravity: p.gravity,
            },
            stiffness: vector(&p.stiffness),
            motor_inertia: vector(&p.motor_inertia),
        };
        fly_arm::<_, 1, 4>(&arm, &p, s, path)?
    } else {
        let arm = FlexibleJoint {
            links: TwoLinkArm {
                mass: [p.mass[0], p.mass[1]],
                length: [p.length[0], p.length[1]],
                com: [p.com[0], p.com[1]],
                inertia: [p.inertia[0], p.inertia[1]],
                gravity: p.gravity,
            },
            stiffness: vector(&p.stiffness),
            motor_inertia: vector(&p.motor_inertia),
        };
        fly_arm::<_, 2, 8>(&arm, &p, s, path)?
    };
    Ok(FlexRun {
        scenario: scenario.clone(),
        parameters: p,
        metrics: FlexMetrics::of(&rows),
        rows,
        outcome,
    })
}

#[derive(Serialize)]
struct Conditions<'a> {
    system: &'a str,
    parameters: &'a FlexParameters,
    state_order: &'a str,
}

#[derive(Serialize)]
struct Results<'a> {
    metrics: &'a FlexMetrics,
}

/// The JSON summary of a flight.
pub fn summary_json(r: &FlexRun) -> String {
    let sc = &r.scenario;
    FlightSummary {
        head: SummaryHead::of(&sc.name, &sc.description, &r.outcome),
        conditions: FlightConditions::of(
            Conditions {
                system: "flexible-joint arm (Spong's reduced model)",
                parameters: &r.parameters,
                state_order: "x = [q1 (link angles), dq1/dt, q2 (motor angles), dq2/dt], joint by joint in each block; x_ref = the block setpoints",
            },
            &sc.simulation,
            r.metrics.samples,
            &r.outcome,
        ),
        results: Results {
            metrics: &r.metrics,
        },
        scenario: sc,
    }
    .json()
}

/// Writes `DIR/flights/<name>.csv` and `.json`; returns the paths.
pub fn write_flight(dir: &Path, r: &FlexRun) -> std::io::Result<[PathBuf; 2]> {
    let rows: Vec<ChainRow<'_>> = r
        .rows
        .iter()
        .map(|s| (s.t, &s.x[..], &s.x_ref[..], &s.u[..]))
        .collect();
    write_flight_files(
        dir,
        &r.scenario.name,
        &chain_csv(4 * r.parameters.links, r.parameters.links, &rows),
        &summary_json(r),
    )
}
