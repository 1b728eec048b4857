//! Numbers in the written tables and time series: a non-finite value is
//! never written as if it were a result.
//!
//! [`Finite`] formats like the `f64` it wraps (with the same precision and
//! exponent flags) when it is finite, and as an empty field otherwise: an
//! empty CSV field, a blank Markdown cell. JSON writers give `null` for the
//! same values (serde_json's rule), and a row or run with such a value is
//! reported as stopped, with a diagnostic.
//!
//! ```
//! use flatloops_experiments::schema::number::Finite;
//! assert_eq!(format!("{:.3e}", Finite(1234.5)), "1.234e3");
//! assert_eq!(format!("{:.2}", Finite(f64::INFINITY)), "");
//! assert_eq!(format!("{}", Finite(f64::NAN)), "");
//! ```

use core::fmt;

/// An `f64` as the writers write it: see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Finite(pub f64);

/// Each formatting trait of `Finite`: the `f64`'s own when finite,
/// nothing otherwise.
macro_rules! finite_as_f64 {
    ($($t:ident),*) => {$(
        impl fmt::$t for Finite {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                if self.0.is_finite() {
                    fmt::$t::fmt(&self.0, f)
                } else {
                    Ok(())
                }
            }
        }
    )*};
}
finite_as_f64!(Display, LowerExp);
