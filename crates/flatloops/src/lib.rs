//! # flatloops
//!
//! Flatness-based control in successive loops (Rigatos et al.): a nonlinear
//! system in strict-feedback form is split into a chain of blocks, each
//! stabilised by inverting its own dynamics; the virtual control that
//! stabilises block i is the setpoint of block i + 1, and the real input comes
//! out of the last block.
//!
//! This crate is the core: `#![no_std]` without the default `std` feature,
//! and nothing in it allocates. It holds
//!
//! * [`chain`] — the successive-loops law, written once for any number of
//!   blocks, with exact derivatives of every virtual control from Taylor jets;
//! * [`quadrotor`] — the 6-DOF model of the paper (R(η), W(η), M(η), C(η, η̇),
//!   eq. 19) with the errata applied;
//! * [`control`] — the paper's two-loop quadrotor controller;
//! * [`trajectory`] — references with analytic derivatives to 4th order;
//! * [`lyapunov`] — the paper's V and a correct certificate;
//! * [`flexjoint`] — arms with elastic joints (Spong), one and two links, in four blocks;
//! * [`arm`] — a two-link planar arm, a second instance of the chain.
//!
//! ## Example
//!
//! One control evaluation for the paper's vehicle on a helix:
//!
//! ```
//! use flatloops::control::{PaperController, PaperReference};
//! use flatloops::quadrotor::PaperModel;
//! use flatloops::trajectory::{Attitude, EllipseHelix, Path};
//! use flatloops::{DragModel, Vehicle};
//! use nalgebra::Vector6;
//!
//! let model = PaperModel::new(Vehicle::paper(), DragModel::Position);
//! let ctl = PaperController::new(model, Vector6::repeat(2.0), Vector6::repeat(4.0)).unwrap();
//! let reference = PaperReference {
//!     path: Path::Helix(EllipseHelix {
//!         center: [0.0, 0.0], semi_axes: [2.0, 2.0], period: 20.0,
//!         phase: 0.0, climb_rate: 0.1, start_height: 1.0,
//!     }),
//!     attitude: Attitude::default(),
//! };
//! let x = reference.state(0.0); // start on the reference
//! let out = ctl.control(&x, &reference.setpoint(0.0)).unwrap();
//! assert!(out.errors.iter().all(|e| e.norm() == 0.0));
//! ```

#![cfg_attr(not(feature = "std"), no_std)]

pub mod arm;
pub mod chain;
pub mod control;
pub mod flexjoint;
pub mod lyapunov;
pub mod math;
pub mod params;
pub mod quadrotor;
pub mod trajectory;

pub use params::{DragModel, Vehicle};
