//! `no_std` link check for the `flatloops` core.
//!
//! A static library with its own panic handler: it builds only if the core
//! and everything it depends on are free of `std`. The exported function
//! runs the paper's controller, so its code is really compiled and linked,
//! not only type-checked.

#![no_std]

use core::panic::PanicInfo;
use flatloops::control::{PaperController, PaperReference};
use flatloops::quadrotor::{PaperModel, State};
use flatloops::trajectory::{Attitude, EllipseHelix, Path};
use flatloops::{DragModel, Vehicle};
use nalgebra::Vector6;

#[panic_handler]
fn panic(_info: &PanicInfo) -> ! {
    loop {}
}

/// One evaluation of the paper's controller (eqs. 28–29, corrected) for the
/// paper's vehicle on a helix, at time `t` \[s\] and state `x` (the paper's
/// order, eq. 20). Writes `u = [v1, v2, v3, τφ, τθ, τψ]` and returns 0, or
/// returns 1 (leaving `u` untouched) where the model is singular.
#[no_mangle]
pub extern "C" fn flatloops_paper_control(x: &[f64; 12], t: f64, u: &mut [f64; 6]) -> i32 {
    let model = PaperModel::new(Vehicle::paper(), DragModel::Position);
    let Ok(ctl) = PaperController::new(model, Vector6::repeat(2.0), Vector6::repeat(4.0)) else {
        return 1;
    };
    let reference = PaperReference {
        path: Path::Helix(EllipseHelix::circle(2.0, 20.0, 0.1, 1.0)),
        attitude: Attitude::default(),
    };
    match ctl.control(&State::from_column_slice(x), &reference.setpoint(t)) {
        Ok(out) => {
            u.copy_from_slice(out.u.as_slice());
            0
        }
        Err(_) => 1,
    }
}
