//! Fixtures shared by the simulation tests.

use flatloops::Vehicle;

/// The paper's vehicle with other principal inertias `ixx`, `iyy`, `izz`:
/// unequal ones make the gyroscopic and Coriolis terms matter.
pub fn paper_with_inertia(ixx: f64, iyy: f64, izz: f64) -> Vehicle {
    Vehicle {
        ixx,
        iyy,
        izz,
        ..Vehicle::paper()
    }
}
