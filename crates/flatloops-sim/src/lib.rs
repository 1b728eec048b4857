//! # flatloops-sim
//!
//! Simulation around the `flatloops` core: integrators, plants, flights,
//! metrics, scenario files and outputs.

pub mod arm;
pub mod bench;
pub mod compare;
pub mod disturb;
pub mod estimate;
pub mod flight;
pub mod integrate;
pub mod metrics;
pub mod output;
pub mod plant;
pub mod reproduce;
pub mod rng;
pub mod scenario;
pub mod sensors;
pub mod sweep;
pub mod wind;
