//! The 6-DOF quadrotor: attitude kinematics, Euler-Lagrange rotational
//! dynamics and the paper's fully actuated model (section 2 of the paper).

pub mod attitude;
pub mod drag;
pub mod mixer;
pub mod paper_form;
pub mod rotational;

pub use attitude::{is_singular, rotation, EulerTrig, SINGULAR_COS};
pub use drag::drag_acceleration;
pub use paper_form::{Input, PaperModel, Singular, State};
