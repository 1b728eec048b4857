//! Controllers built on the successive-loops chain, and the interface that
//! every four-input flight controller implements.

pub mod backstepping;
pub mod baseline;
pub mod flatness;
pub mod flight;
pub mod paper;
pub mod pid;
pub mod se3;

pub use flight::{Command, FlatReference, FlightController, Limited, RigidState, Wrench};
pub use paper::{PaperController, PaperReference};
