//! Controllers built on the successive-loops chain, the interface that
//! every four-input flight controller implements, and the registry that
//! lists them (see [`registry`] for how to add one).

pub mod baseline;
pub mod flight;
pub mod paper;
pub mod paper_smc;
pub mod registry;
pub mod settings;

use crate::params::{DragModel, Vehicle};
use settings::SettingsError;

pub use flight::{
    Command, Disturbance, Fallback, FlatReference, FlightController, Limited, RigidState, Status,
    Wrench,
};
pub use paper::{PaperController, PaperReference};
pub use paper_smc::PaperSmcController;
pub use settings::FlightLimits;

registry::controllers! {
    /// Successive loops on the four-input quadrotor ([`flatness::FlatnessController`]).
    flatness => Flatness(FlatnessController, FlatnessSettings),
    /// PX4-style cascaded PID ([`pid::PidController`]).
    pid => Pid(PidController, PidSettings),
    /// Lee–Leok–McClamroch geometric control on SE(3) ([`se3::Se3Controller`]).
    se3 => Se3(Se3Controller, Se3Settings),
    /// Recursive backstepping ([`backstepping::BacksteppingController`]).
    backstepping => Backstepping(BacksteppingController, BacksteppingSettings),
    /// Sliding mode with a boundary layer, the paper's Remark 1 ([`smc::SmcController`]).
    smc => Smc(SmcController, SmcSettings),
    /// Nonlinear MPC on the rotor thrusts, solved by PANOC
    /// ([`nmpc::NmpcController`]; needs the `nmpc` feature).
    nmpc if "nmpc" => Nmpc(NmpcController, NmpcSettings),
}
