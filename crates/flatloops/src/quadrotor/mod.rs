//! The 6-DOF quadrotor: attitude kinematics, Euler-Lagrange rotational
//! dynamics and the paper's fully actuated model (section 2 of the paper).

pub mod attitude;
pub mod mixer;
pub mod paper_form;
pub mod rotational;

pub use attitude::{rotation, EulerTrig};
pub use paper_form::{Input, PaperModel, Singular, State};
