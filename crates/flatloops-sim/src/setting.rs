//! A setting out of range, as the sensor, wind, estimator and disturbance
//! settings report it, and the one way every message of a bad setting shows
//! its value.

/// A value as an error message shows it: numbers in their shortest form
/// that reads back to the same bits, in exponent form when very large or
/// very small (`1e308`, not 309 digits), text as given.
pub trait Shown {
    /// The value for a message.
    fn shown(&self) -> String;
}

/// A number for a message: the shortest form that reads back to the same
/// bits, with an exponent when its magnitude is at least 1e16 or below 1e-5.
///
/// ```
/// use flatloops_sim::setting::number;
/// assert_eq!(number(1e308), "1e308");
/// assert_eq!(number(-2.5e-9), "-2.5e-9");
/// assert_eq!(number(40.0), "40");
/// assert_eq!(number(0.001), "0.001");
/// assert_eq!(number(f64::INFINITY), "inf");
/// ```
pub fn number(x: f64) -> String {
    let a = x.abs();
    if x.is_finite() && x != 0.0 && !(1e-5..1e16).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

impl Shown for f64 {
    fn shown(&self) -> String {
        number(*self)
    }
}

macro_rules! shown_as_display {
    ($($t:ty),*) => {$(
        impl Shown for $t {
            fn shown(&self) -> String {
                self.to_string()
            }
        }
    )*};
}
shown_as_display!(u8, u16, u32, u64, usize, i32, i64, bool, str, String);

impl<T: Shown + ?Sized> Shown for &T {
    fn shown(&self) -> String {
        (**self).shown()
    }
}

/// A bad setting of one part of a scenario (`part` is `"sensor"`, `"wind"`,
/// `"estimator"` or `"disturbance"`): the field, its value and what is
/// allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{part} setting `{field}` = {value}: allowed {allowed}")]
pub struct SettingError {
    /// The part the setting belongs to.
    pub part: &'static str,
    /// Dotted name of the field within the part.
    pub field: String,
    /// The value given.
    pub value: String,
    /// The allowed range.
    pub allowed: &'static str,
}

impl SettingError {
    /// The error for `field` of `part` set to `value`.
    pub fn new(
        part: &'static str,
        field: impl Into<String>,
        value: impl Shown,
        allowed: &'static str,
    ) -> Self {
        Self {
            part,
            field: field.into(),
            value: value.shown(),
            allowed,
        }
    }
}

/// Defines `fn bad(field, value, allowed)`, the [`SettingError`] of one
/// part (`bad_setting!("wind")`), for a module whose settings are all of
/// that part.
macro_rules! bad_setting {
    ($part:literal) => {
        fn bad(
            field: impl Into<String>,
            value: impl $crate::setting::Shown,
            allowed: &'static str,
        ) -> $crate::setting::SettingError {
            $crate::setting::SettingError::new($part, field, value, allowed)
        }
    };
}
pub(crate) use bad_setting;
