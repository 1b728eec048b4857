//! Between numpy arrays and the library's fixed-size values.
//!
//! * a state is `[p (3), v (3), q = (w, x, y, z) (4), ω (3)]` (13), or the
//!   plant's 17 with the four rotor thrusts after it (ignored by
//!   controllers); the quaternion is normalised as the plant does;
//! * a reference is a (5, 4) array: row k holds the k-th time derivative,
//!   columns x, y, z \[m, m/s, …\] and yaw ψ \[rad, rad/s, …\].

use crate::errors::bad_value;
use flatloops::control::{FlatReference, RigidState};
use flatloops::trajectory::Jet;
use flatloops_sim::plant::rigid::{rigid_state, PlantVector};
use nalgebra::Vector3;
use numpy::ndarray::{Array2, ArrayView2};
use numpy::{
    AllowTypeChange, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2, PyArrayMethods,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;

/// The entries of a 1-D array-like of floats: a float64 numpy array is
/// copied as it is (the fast path of a control step), anything else goes
/// through `numpy.asarray(x, dtype=float64)`.
pub fn floats(x: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(a) = x.cast::<PyArray1<f64>>() {
        if let Ok(v) = a.to_vec() {
            return Ok(v);
        }
    }
    let a: PyArrayLike1<'_, f64, AllowTypeChange> = x.extract()?;
    Ok(a.as_array().iter().copied().collect())
}

/// A reference from a (5, 4) array-like (see [`reference`]), with the
/// fast path of [`floats`].
pub fn reference_of(x: &Bound<'_, PyAny>) -> PyResult<FlatReference> {
    if let Ok(a) = x.cast::<PyArray2<f64>>() {
        if a.shape() == [5, 4] {
            if let Ok(v) = a.to_vec() {
                let view = ArrayView2::from_shape((5, 4), &v)
                    .map_err(|e| bad_value("reference", &e.to_string()))?;
                return reference(view);
            }
        }
    }
    let a: PyArrayLike2<'_, f64, AllowTypeChange> = x.extract()?;
    reference(a.as_array())
}

/// The plant state vector of a 13- or 17-entry slice (rotors 0 if absent).
pub fn plant_vector(x: &[f64]) -> PyResult<PlantVector> {
    match x.len() {
        13 | 17 => {
            let mut v = PlantVector::zeros();
            v.as_mut_slice()[..x.len()].copy_from_slice(x);
            Ok(v)
        }
        n => Err(bad_value(
            &format!("a state of {n} entries"),
            "13 [p, v, q(w,x,y,z), ω] or 17 (the plant's, with 4 rotor thrusts)",
        )),
    }
}

/// The rigid-body state of a 13- or 17-entry slice.
pub fn rigid(x: &[f64]) -> PyResult<RigidState> {
    Ok(rigid_state(&plant_vector(x)?))
}

/// The 13 entries of a rigid-body state.
pub fn rigid_entries(s: &RigidState) -> [f64; 13] {
    let q = s.attitude.quaternion();
    let (p, v, w) = (&s.position, &s.velocity, &s.omega);
    [
        p[0], p[1], p[2], v[0], v[1], v[2], q.w, q.i, q.j, q.k, w[0], w[1], w[2],
    ]
}

/// A reference from a (5, 4) array.
pub fn reference(r: ArrayView2<'_, f64>) -> PyResult<FlatReference> {
    if r.shape() != [5, 4] {
        return Err(bad_value(
            &format!("a reference of shape {:?}", r.shape()),
            "(5, 4): derivatives 0..4 by [x, y, z, yaw]",
        ));
    }
    let d = core::array::from_fn(|k| Vector3::new(r[(k, 0)], r[(k, 1)], r[(k, 2)]));
    Ok(FlatReference {
        position: Jet { d },
        yaw: core::array::from_fn(|k| r[(k, 3)]),
    })
}

/// The (5, 4) array of a reference.
pub fn reference_array(r: &FlatReference) -> Array2<f64> {
    Array2::from_shape_fn(
        (5, 4),
        |(k, j)| {
            if j < 3 {
                r.position.d[k][j]
            } else {
                r.yaw[k]
            }
        },
    )
}
