//! # flatloops-experiments
//!
//! The experiments on top of `flatloops-sim`: scenario files, the paper's
//! Tables II and III ([`reproduce`]), controller comparisons ([`compare`]),
//! parameter sweeps ([`sweep`]), regions of attraction ([`roa`]), the
//! paper's claims judged from those ([`claims`]), the `flatloops bench` figures, and the
//! output schema and its writers ([`schema`], [`output`]).
//!
//! ```
//! use flatloops_experiments::compare::{run_compare, CompareSpec};
//! // Two controllers on a 2 s circle, exact model.
//! let spec = CompareSpec::from_toml(r#"
//! vehicle = "paper"
//! drag_model = "velocity"
//! controllers = ["flatness", "pid"]
//! duration = 2.0
//! [[flights]]
//! name = "circle"
//! path = { kind = "helix", center = [0.0, 0.0], semi_axes = [2.0, 2.0], period = 20.0, phase = 0.0, climb_rate = 0.0, start_height = 1.0 }
//! [[disturbances]]
//! name = "nominal"
//! "#, "doc.toml").unwrap();
//! let report = run_compare(&spec).unwrap();
//! assert_eq!(report.rows.len(), 2);
//! assert!(report.rows.iter().all(|r| r.ok));
//! ```

pub mod bench;
pub mod claims;
pub mod compare;
pub mod controllers;
pub mod flexjoint;
pub mod output;
pub mod reproduce;
pub mod roa;
pub mod scenario;
pub mod schema;
pub mod series;
pub mod sweep;
pub mod table;
pub mod tune;
