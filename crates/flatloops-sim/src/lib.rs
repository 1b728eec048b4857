//! # flatloops-sim
//!
//! Simulation around the `flatloops` core: integrators, plants, flights,
//! metrics, scenario files and outputs.

pub mod arm;
pub mod compare;
pub mod bench;
pub mod flight;
pub mod integrate;
pub mod metrics;
pub mod output;
pub mod plant;
pub mod reproduce;
pub mod scenario;
pub mod rng;
pub mod wind;
pub mod sensors;
pub mod estimate;
pub mod sweep;
