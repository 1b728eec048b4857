//! The controller registry: every four-input flight controller, listed
//! once, so that every flight, comparison, sweep, file format and the
//! conformance test can run any of them.
//!
//! A controller is one file in `control/` plus one line in the
//! `controllers!` list of `control/mod.rs`. From that list come, without
//! allocation and with static dispatch:
//!
//! * [`ControllerSettings`](super::ControllerSettings): one variant per
//!   controller holding its settings; with the `serde` feature it is
//!   externally tagged by the controller's name (`{"pid": {…}}`);
//! * [`ControllerTable`](super::ControllerTable): one optional settings
//!   table per controller, the form a file holds
//!   (`[controllers.flatness] k_position = [2.0, 2.0, 2.0]`);
//! * [`AnyController`](super::AnyController): one variant per controller,
//!   implementing [`FlightController`] by a `match`;
//! * [`CONTROLLER_NAMES`](super::CONTROLLER_NAMES),
//!   [`ControllerSettings::for_vehicle`](super::ControllerSettings::for_vehicle)
//!   (defaults by name for a vehicle),
//!   [`ControllerSettings::all_for_vehicle`](super::ControllerSettings::all_for_vehicle)
//!   (every controller's defaults, in table order) and
//!   [`ControllerSettings::build`](super::ControllerSettings::build).
//!
//! The name of a controller is its module's name; it is its serde tag, its
//! key in a [`ControllerTable`](super::ControllerTable), and its
//! [`Controller::NAME`] (the registry line sets it).
//!
//! # How to add a controller
//!
//! 1. Write `control/hover.rs`: a settings struct (serde behind the
//!    `serde` feature, `deny_unknown_fields`, `default`, a unit on every
//!    field) implementing [`Settings`], and the controller implementing
//!    [`FlightController`], with the inherent constructor
//!    `new(Vehicle, DragModel, Settings)` and accessor `settings()` from
//!    which the registry line implements [`Controller`]:
//!
//! ```
//! use flatloops::control::settings::{
//!     each3, positive, vehicle_ok, FlightLimits, Settings, SettingsError,
//! };
//! use flatloops::control::{Command, FlatReference, FlightController, RigidState, Status, Wrench};
//! use flatloops::{DragModel, Vehicle};
//! use nalgebra::Vector3;
//!
//! /// Settings of [`HoverController`].
//! #[derive(Debug, Clone, Copy, PartialEq)]
//! #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
//! #[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
//! pub struct HoverSettings {
//!     /// Rate damping gain per body axis \[1/s\], > 0.
//!     pub k_rate: [f64; 3],
//!     /// Thrust (multiples of m·g) and tilt (rad) limits.
//!     pub limits: FlightLimits,
//! }
//!
//! impl Default for HoverSettings {
//!     fn default() -> Self {
//!         Self::for_vehicle(&Vehicle::paper())
//!     }
//! }
//!
//! impl Settings for HoverSettings {
//!     fn for_vehicle(_: &Vehicle) -> Self {
//!         Self { k_rate: [5.0; 3], limits: FlightLimits::DEFAULT }
//!     }
//!     fn validate(&self) -> Result<(), SettingsError> {
//!         each3(["k_rate[0]", "k_rate[1]", "k_rate[2]"], self.k_rate, positive)?;
//!         self.limits.validate()
//!     }
//! }
//!
//! /// Holds the weight and damps the body rates.
//! #[derive(Debug, Clone, Copy, PartialEq)]
//! pub struct HoverController {
//!     vehicle: Vehicle,
//!     s: HoverSettings,
//! }
//!
//! impl HoverController {
//!     /// The registry's one constructor: nominal model, drag model (unused
//!     /// here), settings; checks the settings and the vehicle.
//!     pub fn new(vehicle: Vehicle, _drag: DragModel, s: HoverSettings) -> Result<Self, SettingsError> {
//!         s.validate()?;
//!         vehicle_ok(&vehicle)?;
//!         Ok(Self { vehicle, s })
//!     }
//!     /// The settings in use.
//!     pub fn settings(&self) -> &HoverSettings {
//!         &self.s
//!     }
//! }
//!
//! impl FlightController for HoverController {
//!     fn name(&self) -> &'static str {
//!         "hover"
//!     }
//!     fn reset(&mut self) {}
//!     fn control(&mut self, _t: f64, _dt: f64, x: &RigidState, _r: &FlatReference) -> Command {
//!         let j = Vector3::from(self.vehicle.inertia());
//!         let torque = -j.component_mul(&Vector3::from(self.s.k_rate).component_mul(&x.omega));
//!         let thrust = self.vehicle.mass * self.vehicle.gravity;
//!         Command { wrench: Wrench { thrust, torque }, status: Status::Nominal }
//!     }
//! }
//!
//! // What the registry does with it:
//! let v = Vehicle::crazyflie();
//! let mut c = HoverController::new(v, DragModel::Velocity, HoverSettings::for_vehicle(&v))?;
//! let bad = HoverSettings { k_rate: [1.0, -1.0, 1.0], ..Default::default() };
//! assert_eq!(bad.validate().unwrap_err().field, "k_rate[1]");
//! # let r = FlatReference { position: flatloops::trajectory::Jet::constant(Vector3::zeros()), yaw: [0.0; 5] };
//! # let x = RigidState { position: Vector3::zeros(), velocity: Vector3::zeros(),
//! #     attitude: nalgebra::UnitQuaternion::identity(), omega: Vector3::new(0.1, 0.0, 0.0) };
//! assert!(c.control(0.0, 1e-3, &x, &r).wrench.torque[0] < 0.0);
//! # Ok::<(), SettingsError>(())
//! ```
//!
//! 2. Add its line to the list in `control/mod.rs`:
//!
//! ```text
//! controllers! {
//!     …
//!     /// Holds the weight and damps the body rates.
//!     hover => Hover(HoverController, HoverSettings),
//! }
//! ```
//!
//! That line declares the module, implements [`Controller`] for
//! `HoverController` (its `NAME` is the module's name, `"hover"`), and
//! `ControllerSettings::Hover`,
//! `AnyController::Hover`, `ControllerTable::hover`, the name `"hover"` in
//! [`CONTROLLER_NAMES`](super::CONTROLLER_NAMES) and the conformance test's
//! checks follow from it.

use super::flight::FlightController;
use super::settings::{Settings, SettingsError};
use crate::params::{DragModel, Vehicle};

/// A controller in the registry: a name, a settings type, and a constructor
/// from the nominal model and the settings.
pub trait Controller: FlightController + Sized {
    /// The name in files and tables: the module's name (snake case).
    const NAME: &'static str;
    /// Its settings.
    type Settings: Settings;
    /// A controller whose nominal model is `vehicle` with drag model `drag`
    /// (a controller whose law has no drag term ignores it), after checking
    /// `settings` and the vehicle.
    fn from_settings(
        vehicle: Vehicle,
        drag: DragModel,
        settings: Self::Settings,
    ) -> Result<Self, SettingsError>;
    /// The settings in use.
    fn settings(&self) -> &Self::Settings;
}

/// Generates the registry from the list of controllers; see the module doc.
/// Each entry is `module => Variant(ControllerType, SettingsType)`, the
/// types named inside `module`; `module if "feature" => …` compiles the
/// entry only with that cargo feature of the core (a controller that needs
/// `std`, such as `nmpc`), everything else unchanged.
macro_rules! controllers {
    ($( $(#[$doc:meta])* $m:ident $(if $feat:literal)? => $v:ident($c:ident, $s:ident) ),+ $(,)?) => {
        $( $(#[cfg(feature = $feat)])? pub mod $m; )+

        // Each entry's registry trait, from its inherent constructor and
        // settings accessor: the name is the module's, by construction.
        $($(#[cfg(feature = $feat)])?
        impl $crate::control::registry::Controller for $m::$c {
            const NAME: &'static str = stringify!($m);
            type Settings = $m::$s;
            fn from_settings(
                vehicle: $crate::params::Vehicle,
                drag: $crate::params::DragModel,
                settings: $m::$s,
            ) -> Result<Self, SettingsError> {
                <$m::$c>::new(vehicle, drag, settings)
            }
            fn settings(&self) -> &$m::$s {
                <$m::$c>::settings(self)
            }
        })+

        /// The names of every controller in the registry, in table order.
        pub const CONTROLLER_NAMES: [&str; [$($(#[cfg(feature = $feat)])? stringify!($m)),+].len()] =
            [$($(#[cfg(feature = $feat)])? stringify!($m)),+];

        /// The settings of one controller of the registry.
        #[derive(Debug, Clone, Copy, PartialEq)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        #[cfg_attr(feature = "serde", serde(rename_all = "snake_case", deny_unknown_fields))]
        pub enum ControllerSettings {
            $( $(#[$doc])* $(#[cfg(feature = $feat)])? $v($m::$s), )+
        }

        /// One controller of the registry, with static dispatch.
        // Held by value: the core does not allocate, so no variant is boxed.
        #[allow(clippy::large_enum_variant)]
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub enum AnyController {
            $( $(#[$doc])* $(#[cfg(feature = $feat)])? $v($m::$c), )+
        }

        /// Settings a file gives, per controller (a table each, all
        /// optional): `[controllers.<name>]`. A controller without a table
        /// flies with its defaults for the vehicle ([`ControllerTable::get`]).
        /// Within a table, a field left out takes the settings type's
        /// `Default`, the paper vehicle's value; a reader that knows the
        /// vehicle first and wants its defaults instead merges the file's
        /// table over the serialized `ControllerSettings::for_vehicle`.
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        #[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
        pub struct ControllerTable {
            $(
                $(#[$doc])*
                $(#[cfg(feature = $feat)])?
                #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
                pub $m: Option<$m::$s>,
            )+
        }

        impl ControllerSettings {
            /// The controller's name.
            pub const fn name(&self) -> &'static str {
                match self { $( $(#[cfg(feature = $feat)])? Self::$v(_) => stringify!($m), )+ }
            }

            /// The defaults of controller `name` for `vehicle`; `None` if no
            /// controller has that name.
            pub fn for_vehicle(name: &str, vehicle: &Vehicle) -> Option<Self> {
                use $crate::control::settings::Settings;
                match name {
                    $( $(#[cfg(feature = $feat)])? stringify!($m) => Some(Self::$v(<$m::$s as Settings>::for_vehicle(vehicle))), )+
                    _ => None,
                }
            }

            /// Every controller's defaults for `vehicle`, in the order of
            /// [`CONTROLLER_NAMES`].
            pub fn all_for_vehicle(vehicle: &Vehicle) -> [Self; CONTROLLER_NAMES.len()] {
                use $crate::control::settings::Settings;
                [$( $(#[cfg(feature = $feat)])? Self::$v(<$m::$s as Settings>::for_vehicle(vehicle)), )+]
            }

            /// Checks every field; the error names the field, the value and
            /// the allowed range.
            pub fn validate(&self) -> Result<(), SettingsError> {
                use $crate::control::settings::Settings;
                match self { $( $(#[cfg(feature = $feat)])? Self::$v(s) => Settings::validate(s), )+ }
            }

            /// The controller with these settings, whose nominal model is
            /// `vehicle` with drag model `drag`.
            pub fn build(&self, vehicle: Vehicle, drag: DragModel) -> Result<AnyController, SettingsError> {
                use $crate::control::registry::Controller;
                Ok(match *self {
                    $( $(#[cfg(feature = $feat)])? Self::$v(s) => AnyController::$v(<$m::$c as Controller>::from_settings(vehicle, drag, s)?), )+
                })
            }
        }

        $($(#[cfg(feature = $feat)])? impl From<$m::$s> for ControllerSettings {
            fn from(s: $m::$s) -> Self {
                Self::$v(s)
            }
        })+

        impl AnyController {
            /// The settings in use.
            pub fn settings(&self) -> ControllerSettings {
                use $crate::control::registry::Controller;
                match self { $( $(#[cfg(feature = $feat)])? Self::$v(c) => ControllerSettings::$v(*Controller::settings(c)), )+ }
            }
        }

        impl FlightController for AnyController {
            #[inline]
            fn name(&self) -> &'static str {
                match self { $( $(#[cfg(feature = $feat)])? Self::$v(c) => c.name(), )+ }
            }
            #[inline]
            fn reset(&mut self) {
                match self { $( $(#[cfg(feature = $feat)])? Self::$v(c) => c.reset(), )+ }
            }
            #[inline]
            fn control(&mut self, t: f64, dt: f64, x: &RigidState, r: &FlatReference) -> Command {
                match self { $( $(#[cfg(feature = $feat)])? Self::$v(c) => c.control(t, dt, x, r), )+ }
            }
            #[inline]
            fn set_disturbance(&mut self, estimate: &$crate::control::Disturbance) {
                match self { $( $(#[cfg(feature = $feat)])? Self::$v(c) => c.set_disturbance(estimate), )+ }
            }
        }

        impl ControllerTable {
            /// The settings of controller `name`: the table's if it has them,
            /// else the defaults for `vehicle`; `None` if no controller has
            /// that name.
            pub fn get(&self, name: &str, vehicle: &Vehicle) -> Option<ControllerSettings> {
                use $crate::control::settings::Settings;
                match name {
                    $( $(#[cfg(feature = $feat)])? stringify!($m) => Some(ControllerSettings::$v(
                        self.$m.unwrap_or_else(|| <$m::$s as Settings>::for_vehicle(vehicle)),
                    )), )+
                    _ => None,
                }
            }

            /// Sets the table of `settings`' controller.
            pub fn set(&mut self, settings: ControllerSettings) {
                match settings { $( $(#[cfg(feature = $feat)])? ControllerSettings::$v(s) => self.$m = Some(s), )+ }
            }

            /// Checks every table that is set.
            pub fn validate(&self) -> Result<(), SettingsError> {
                use $crate::control::settings::Settings;
                $( $(#[cfg(feature = $feat)])? if let Some(s) = &self.$m { Settings::validate(s)?; } )+
                Ok(())
            }
        }
    };
}
pub(crate) use controllers;
