//! What every controller's settings share: the one error type, the range
//! checks that produce it, the thrust and tilt limits, and the [`Settings`]
//! trait (defaults for a vehicle, one `validate`).
//!
//! Units agree across controllers: thrust limits are multiples of the
//! nominal weight m·g, angles are in rad, rates in rad/s.

use crate::params::Vehicle;
use core::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// A setting (or a vehicle parameter) outside its allowed range.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("setting `{field}` = {value} is out of range: allowed {allowed}")]
pub struct SettingsError {
    /// The setting's name as in the settings struct, with the index of an
    /// array element (`"vel_p[2]"`) and the path of a nested one
    /// (`"limits.tilt_max"`); a vehicle parameter by its [`Vehicle`] field
    /// (`"mass"`), with `allowed` saying it is the vehicle's.
    pub field: &'static str,
    /// The offending value.
    pub value: f64,
    /// The allowed range, in words.
    pub allowed: &'static str,
}

impl SettingsError {
    /// `field` = `value` is not `allowed`.
    pub const fn new(field: &'static str, value: f64, allowed: &'static str) -> Self {
        Self {
            field,
            value,
            allowed,
        }
    }
}

/// `Ok` if `v` is finite and > 0, else a [`SettingsError`] naming `field`.
pub fn positive(field: &'static str, v: f64) -> Result<(), SettingsError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SettingsError::new(field, v, "finite and > 0"))
    }
}

/// `Ok` if `v` is finite and ≥ 0, else a [`SettingsError`] naming `field`.
pub fn non_negative(field: &'static str, v: f64) -> Result<(), SettingsError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(SettingsError::new(field, v, "finite and >= 0"))
    }
}

/// `Ok` if `lo < v < hi` (so `v` is finite), else a [`SettingsError`]
/// naming `field` with `allowed` as the range in words.
pub fn open_interval(
    field: &'static str,
    v: f64,
    lo: f64,
    hi: f64,
    allowed: &'static str,
) -> Result<(), SettingsError> {
    if v > lo && v < hi {
        Ok(())
    } else {
        Err(SettingsError::new(field, v, allowed))
    }
}

/// Checks each element of `v` with `check`, naming them `names[i]`.
pub fn each3(
    names: [&'static str; 3],
    v: [f64; 3],
    check: fn(&'static str, f64) -> Result<(), SettingsError>,
) -> Result<(), SettingsError> {
    for i in 0..3 {
        check(names[i], v[i])?;
    }
    Ok(())
}

/// The names `["f[0]", "f[1]", "f[2]"]` of a three-element field `f`, as
/// `&'static str` for [`each3`]: `field3!(vel_p)`.
macro_rules! field3 {
    ($f:ident) => {
        [
            concat!(stringify!($f), "[0]"),
            concat!(stringify!($f), "[1]"),
            concat!(stringify!($f), "[2]"),
        ]
    };
}
pub(crate) use field3;

/// Rejects a nominal vehicle that fails [`Vehicle::check`].
pub fn vehicle_ok(v: &Vehicle) -> Result<(), SettingsError> {
    v.check().map_err(|(field, value)| {
        SettingsError::new(
            field,
            value,
            "vehicle parameter: finite; mass, gravity, inertia > 0; drag >= 0",
        )
    })
}

/// The settings of a controller in the registry: defaults for a vehicle
/// and one check of every field.
pub trait Settings: Copy + PartialEq + core::fmt::Debug + Default {
    /// The documented defaults for `vehicle` (the gains of the preset
    /// vehicle nearest to it, [`Preset::nearest`](crate::params::Preset::nearest)).
    fn for_vehicle(vehicle: &Vehicle) -> Self;
    /// Checks every field against its allowed range; the error names the
    /// field, the value and the range.
    fn validate(&self) -> Result<(), SettingsError>;
}

/// Implements [`Settings`] for settings types by their inherent
/// `for_vehicle` and `validate`, so both can be called without the trait in
/// scope.
macro_rules! inherent_settings {
    ($($t:ty),+ $(,)?) => {
        $(impl $crate::control::settings::Settings for $t {
            fn for_vehicle(vehicle: &$crate::params::Vehicle) -> Self {
                <$t>::for_vehicle(vehicle)
            }
            fn validate(&self) -> Result<(), $crate::control::settings::SettingsError> {
                <$t>::validate(self)
            }
        })+
    };
}
pub(crate) use inherent_settings;

/// Implements `Default` for settings types as their inherent `for_vehicle`
/// of the paper's vehicle.
macro_rules! paper_default {
    ($($t:ty),+ $(,)?) => {
        $(impl Default for $t {
            /// The gains for the paper's vehicle.
            fn default() -> Self {
                <$t>::for_vehicle(&$crate::params::Vehicle::paper())
            }
        })+
    };
}
pub(crate) use paper_default;

/// Declares a controller's settings struct from the list of its fields,
/// with what the registry needs of it: the struct itself (`Debug`, `Clone`,
/// `Copy`, `PartialEq`; with the `serde` feature `Serialize`, `Deserialize`,
/// `deny_unknown_fields` and missing fields from `Default`), a `validate`
/// that checks the marked fields in the order listed, `Default` as the
/// paper vehicle's defaults ([`paper_default!`]) and [`Settings`]
/// ([`inherent_settings!`]). The file writes only the inherent
/// `for_vehicle`: its table of defaults.
///
/// A field is its doc comment (passed through to the struct), `name: type`
/// and, if `validate` checks it, `= check`:
///
/// * `= positive` or `= non_negative` on an `f64`: that function of this
///   module, the error naming the field (`"vel_max_z"`);
/// * `= each positive` or `= each non_negative` on an `[f64; 3]`: each
///   element by [`each3`], named `"k1[0]"`, `"k1[1]"`, `"k1[2]"`;
/// * `= validate` on a nested settings type: its own `validate()`, which
///   names its fields with their path (`"limits.tilt_max"`).
///
/// A list that ends in `..nominal_model` gets, after its own fields, the
/// three that configure the baselines'
/// [`NominalModel`](crate::control::baseline::NominalModel) (the same for
/// each of them, documented here once): `compensate_drag: bool`,
/// `compensate_disturbance: bool` and `limits: FlightLimits = validate`,
/// and the method `nominal_model(&self, vehicle, drag)` that checks the
/// settings and builds that model from them. Its `for_vehicle` writes the
/// type's own fields and leaves those three to [`nominal_defaults!`].
///
/// ```text
/// controller_settings! {
///     /// Gains and limits of [`HoverController`].
///     pub struct HoverSettings {
///         /// Rate damping gain per body axis \[1/s\], > 0.
///         k_rate: [f64; 3] = each positive,
///         /// Whether the drag of the model is compensated \[–\].
///         compensate_drag: bool,
///         /// Thrust (multiples of m·g) and tilt (rad) limits.
///         limits: FlightLimits = validate,
///     }
/// }
///
/// impl HoverSettings {
///     /// The defaults for `vehicle`.
///     pub fn for_vehicle(_vehicle: &Vehicle) -> Self {
///         Self { k_rate: [5.0; 3], compensate_drag: true, limits: FlightLimits::DEFAULT }
///     }
/// }
/// ```
///
/// declares `HoverSettings` with those three fields, and a `validate` that
/// is `each3(field3!(k_rate), self.k_rate, positive)?; self.limits.validate()`.
/// This module's tests declare it and check both.
macro_rules! controller_settings {
    (
        $(#[$doc:meta])*
        pub struct $name:ident {
            $(
                $(#[$field_doc:meta])*
                $field:ident: $ty:ty $(= $($check:ident)+)?,
            )+
            ..nominal_model $(,)?
        }
    ) => {
        $crate::control::settings::controller_settings! {
            $(#[$doc])*
            pub struct $name {
                $(
                    $(#[$field_doc])*
                    $field: $ty $(= $($check)+)?,
                )+
                /// Whether the translational loop compensates the nominal
                /// drag of the controller's model \[–\]. Default true.
                compensate_drag: bool,
                /// Whether the disturbance estimate handed over by
                /// [`FlightController::set_disturbance`](crate::control::FlightController::set_disturbance)
                /// enters the law: the thrust acceleration less F̂/m, the
                /// torque less τ̂ \[–\]. Default false.
                compensate_disturbance: bool,
                /// Thrust (multiples of m·g) and tilt (rad) limits.
                limits: $crate::control::settings::FlightLimits = validate,
            }
        }

        impl $name {
            /// Checks the settings (`validate`), then the nominal model
            /// `vehicle`, compensating the drag model `drag` if
            /// `compensate_drag`, the disturbance estimate if
            /// `compensate_disturbance`, limited by `limits`.
            fn nominal_model(
                &self,
                vehicle: $crate::params::Vehicle,
                drag: $crate::params::DragModel,
            ) -> Result<
                $crate::control::baseline::NominalModel,
                $crate::control::settings::SettingsError,
            > {
                self.validate()?;
                let drag = self.compensate_drag.then_some(drag);
                Ok($crate::control::baseline::NominalModel::new(vehicle, drag, self.limits)?
                    .compensating(self.compensate_disturbance))
            }
        }
    };
    (
        $(#[$doc:meta])*
        pub struct $name:ident {
            $(
                $(#[$field_doc:meta])*
                $field:ident: $ty:ty $(= $($check:ident)+)?
            ),+ $(,)?
        }
    ) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        #[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
        pub struct $name {
            $(
                $(#[$field_doc])*
                pub $field: $ty,
            )+
        }

        impl $name {
            /// Checks every field against the range stated on it; the error
            /// names the field, the value and the range.
            pub fn validate(&self) -> Result<(), $crate::control::settings::SettingsError> {
                $($($crate::control::settings::controller_settings!(
                    @check self.$field, $($check)+
                );)?)+
                Ok(())
            }
        }

        $crate::control::settings::paper_default!($name);
        $crate::control::settings::inherent_settings!($name);
    };
    (@check $s:ident.$field:ident, validate) => {
        $s.$field.validate()?
    };
    (@check $s:ident.$field:ident, each $check:ident) => {
        $crate::control::settings::each3(
            $crate::control::settings::field3!($field),
            $s.$field,
            $crate::control::settings::$check,
        )?
    };
    (@check $s:ident.$field:ident, $check:ident) => {
        $crate::control::settings::$check(stringify!($field), $s.$field)?
    };
}
pub(crate) use controller_settings;

/// A settings value of a type declared with `..nominal_model`
/// ([`controller_settings!`]) from its own fields, the three it shares with
/// the other baselines at their documented defaults: drag compensated, no
/// disturbance compensation, [`FlightLimits::DEFAULT`].
///
/// ```text
/// nominal_defaults!(Self { kp, kv, kr: [kr; 3], kw: [kw; 3] })
/// ```
///
/// is `Self { kp, kv, kr: [kr; 3], kw: [kw; 3], compensate_drag: true,
/// compensate_disturbance: false, limits: FlightLimits::DEFAULT }`.
macro_rules! nominal_defaults {
    ($t:ident { $($field:ident $(: $value:expr)?),+ $(,)? }) => {
        $t {
            $($field $(: $value)?,)+
            compensate_drag: true,
            compensate_disturbance: false,
            limits: $crate::control::settings::FlightLimits::DEFAULT,
        }
    };
}
pub(crate) use nominal_defaults;

/// Thrust and tilt limits of a flight controller, relative to the nominal
/// weight m·g so one setting fits every vehicle size.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct FlightLimits {
    /// Largest tilt of the commanded thrust (body z axis) from the vertical
    /// \[rad\], in (0, π/2). Default π/4 = 45° (PX4's `MPC_TILTMAX_AIR`).
    pub tilt_max: f64,
    /// Smallest collective thrust as a fraction of m·g \[–\], in (0, 1).
    /// Default 0.1.
    pub thrust_min_ratio: f64,
    /// Largest collective thrust as a multiple of m·g \[–\], finite and > 1.
    /// Default 2 (thrust-to-weight 2).
    pub thrust_max_ratio: f64,
}

impl Default for FlightLimits {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl FlightLimits {
    /// The defaults stated on the fields: 45°, `[0.1, 2]·m·g`.
    pub const DEFAULT: Self = Self {
        tilt_max: FRAC_PI_4,
        thrust_min_ratio: 0.1,
        thrust_max_ratio: 2.0,
    };

    /// Checks the ranges stated on each field (named `limits.<field>`).
    pub fn validate(&self) -> Result<(), SettingsError> {
        open_interval(
            "limits.tilt_max",
            self.tilt_max,
            0.0,
            FRAC_PI_2,
            "in (0, pi/2) rad",
        )?;
        open_interval(
            "limits.thrust_min_ratio",
            self.thrust_min_ratio,
            0.0,
            1.0,
            "in (0, 1) (a fraction of m g)",
        )?;
        open_interval(
            "limits.thrust_max_ratio",
            self.thrust_max_ratio,
            1.0,
            f64::INFINITY,
            "finite and > 1 (a multiple of m g)",
        )
    }

    /// The thrust bounds `[min, max]` \[N\] for the weight `weight` = m·g \[N\].
    #[inline]
    pub fn thrust_bounds(&self, weight: f64) -> (f64, f64) {
        (
            self.thrust_min_ratio * weight,
            self.thrust_max_ratio * weight,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    controller_settings! {
        /// The example of [`controller_settings!`].
        pub struct HoverSettings {
            /// Rate damping gain per body axis \[1/s\], > 0.
            k_rate: [f64; 3] = each positive,
            /// A bound \[–\], ≥ 0.
            bound: f64 = non_negative,
            /// Whether the drag of the model is compensated \[–\].
            compensate_drag: bool,
            /// Thrust (multiples of m·g) and tilt (rad) limits.
            limits: FlightLimits = validate,
        }
    }

    impl HoverSettings {
        fn for_vehicle(vehicle: &Vehicle) -> Self {
            Self {
                k_rate: [vehicle.mass; 3],
                bound: 0.0,
                compensate_drag: true,
                limits: FlightLimits::DEFAULT,
            }
        }
    }

    #[test]
    fn declared_settings_check_the_marked_fields_in_order() {
        let ok = HoverSettings::default();
        assert_eq!(ok, HoverSettings::for_vehicle(&Vehicle::paper()));
        assert_eq!(<HoverSettings as Settings>::validate(&ok), Ok(()));
        let err = |s: HoverSettings| s.validate().unwrap_err();
        assert_eq!(
            err(HoverSettings {
                k_rate: [1.0, 1.0, 0.0],
                ..ok
            }),
            SettingsError::new("k_rate[2]", 0.0, "finite and > 0")
        );
        assert_eq!(
            err(HoverSettings { bound: -1.0, ..ok }),
            SettingsError::new("bound", -1.0, "finite and >= 0")
        );
        let limits = FlightLimits {
            tilt_max: 0.0,
            ..ok.limits
        };
        assert_eq!(err(HoverSettings { limits, ..ok }).field, "limits.tilt_max");
        // The first field listed is reported first.
        assert_eq!(
            err(HoverSettings {
                k_rate: [f64::NAN; 3],
                bound: f64::NAN,
                limits,
                ..ok
            })
            .field,
            "k_rate[0]"
        );
    }

    controller_settings! {
        /// A baseline's settings: one gain and the nominal model's three.
        pub struct BaselineSettings {
            /// A gain \[1/s\], > 0.
            k: f64 = positive,
            ..nominal_model
        }
    }

    impl BaselineSettings {
        fn for_vehicle(_vehicle: &Vehicle) -> Self {
            nominal_defaults!(Self { k: 1.0 })
        }
    }

    /// `nominal_defaults!` gives the defaults documented on the three
    /// fields; `nominal_model` checks the settings before the vehicle and
    /// builds the model from them.
    #[test]
    fn nominal_model_settings_default_and_build_the_model() {
        use crate::params::DragModel;
        let s = BaselineSettings::default();
        assert_eq!(s.k, 1.0);
        assert!(s.compensate_drag);
        assert!(!s.compensate_disturbance);
        assert_eq!(s.limits, FlightLimits::DEFAULT);
        let v = Vehicle::paper();
        let m = s.nominal_model(v, DragModel::Velocity).unwrap();
        assert_eq!(m.vehicle, v);
        assert_eq!(m.drag, Some(DragModel::Velocity));
        assert_eq!(m.estimate, None);
        let on = BaselineSettings {
            compensate_drag: false,
            compensate_disturbance: true,
            ..s
        };
        let m = on.nominal_model(v, DragModel::Velocity).unwrap();
        assert_eq!(m.drag, None);
        assert!(m.estimate.is_some());
        let bad_vehicle = Vehicle { mass: -1.0, ..v };
        let bad = BaselineSettings { k: 0.0, ..s };
        let err = |s: BaselineSettings, v| s.nominal_model(v, DragModel::Position).unwrap_err();
        assert_eq!(
            err(bad, bad_vehicle),
            SettingsError::new("k", 0.0, "finite and > 0")
        );
        assert_eq!(err(s, bad_vehicle).field, "mass");
        let limits = FlightLimits {
            thrust_max_ratio: 0.5,
            ..s.limits
        };
        assert_eq!(
            err(BaselineSettings { limits, ..s }, v).field,
            "limits.thrust_max_ratio"
        );
    }

    #[test]
    fn limits_validate_names_field() {
        let ok = FlightLimits::default();
        assert!(ok.validate().is_ok());
        let cases = [
            (
                FlightLimits {
                    tilt_max: 2.0,
                    ..ok
                },
                "limits.tilt_max",
            ),
            (
                FlightLimits {
                    tilt_max: f64::NAN,
                    ..ok
                },
                "limits.tilt_max",
            ),
            (
                FlightLimits {
                    thrust_min_ratio: 0.0,
                    ..ok
                },
                "limits.thrust_min_ratio",
            ),
            (
                FlightLimits {
                    thrust_max_ratio: f64::INFINITY,
                    ..ok
                },
                "limits.thrust_max_ratio",
            ),
        ];
        for (l, field) in cases {
            let e = l.validate().unwrap_err();
            assert_eq!(e.field, field);
        }
    }

    #[test]
    fn error_names_field_value_and_range() {
        let e = each3(field3!(k_rate), [1.0, -2.0, 1.0], positive).unwrap_err();
        assert_eq!(e, SettingsError::new("k_rate[1]", -2.0, "finite and > 0"));
        #[cfg(feature = "std")]
        assert_eq!(
            std::string::ToString::to_string(&e),
            "setting `k_rate[1]` = -2 is out of range: allowed finite and > 0"
        );
    }
}
