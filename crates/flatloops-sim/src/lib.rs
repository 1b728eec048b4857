//! # flatloops-sim
//!
//! The simulation around the `flatloops` core: integrators, plants (the
//! paper's fully actuated form and a singularity-free rigid body on four
//! rotors), wind, sensors, state estimators, disturbances, seeded random
//! streams, metrics, and the flight loops. No files, no front-ends: scenario
//! files, tables and writers live in `flatloops-experiments`.
//!
//! ```
//! use flatloops_sim::bench::paper_setup;
//! // A 40 s paper-form helix at 1 kHz, held control, a sample every 10 ms.
//! let setup = paper_setup();
//! let mut samples = 0;
//! let (summary, outcome) = setup.flight.run(|_| samples += 1);
//! assert!(outcome.is_completed());
//! assert_eq!(samples, 4001);
//! assert!(summary.metrics.report().rmse[0] < 0.05);
//! ```

pub mod arm;
pub mod bench;
pub mod chain;
pub mod disturb;
pub mod estimate;
pub mod flexjoint;
pub mod flight;
pub mod integrate;
pub mod metrics;
pub mod plant;
pub mod rng;
pub mod sensors;
pub mod setting;
pub mod simulate;
pub mod task;
pub mod wind;
