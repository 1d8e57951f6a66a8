//! Typed plugin settings: one struct declares a plugin's parameters (name,
//! doc, default, range) and holds their values, so a misspelt parameter is
//! a compile error, not a run-time one.
//!
//! ```
//! use gantry_plugin_api::prelude::*;
//!
//! settings! {
//!     /// What `sine` is tuned by.
//!     pub struct SineSettings {
//!         /// Sine amplitude, rad.
//!         amplitude: f64 = 0.3, range(0.0, 10.0);
//!         /// Joints driven, from the first.
//!         joints: i64 = 3, range(1, 64);
//!         /// Drive velocities instead of positions.
//!         velocity: bool = false;
//!     }
//! }
//!
//! let manifest = Manifest::new("sine").settings::<SineSettings>();
//! assert_eq!(manifest.parameter_names(), ["amplitude", "joints", "velocity"]);
//! let defaults = SineSettings::default();
//! assert_eq!((defaults.amplitude, defaults.joints, defaults.velocity), (0.3, 3, false));
//! ```

use nalgebra::Vector3;

use crate::sdk::{Manifest, Parameters, PluginError};

/// A plugin's settings: the parameters it declares and the values an
/// instance was given. Written by [`settings!`](macro@crate::settings), not by
/// hand.
pub trait Settings: Sized {
    /// Declares every parameter on `manifest`.
    fn declare(manifest: Manifest) -> Manifest;

    /// The values of an instance's (host-validated) parameters.
    fn read(parameters: &Parameters) -> Result<Self, PluginError>;
}

/// A parameter's value as a manifest declares it (its default).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A real number.
    Number(f64),
    /// An integer.
    Integer(i64),
    /// A boolean.
    Flag(bool),
    /// A string.
    Text(String),
    /// A list of numbers.
    Numbers(Vec<f64>),
}

/// A type a setting can have: how its default is declared and its value
/// read back. Implement it for a plugin's own types (an enum read from a
/// string, say).
pub trait SettingValue: Sized {
    /// The parameter value of `default`.
    fn value(default: &Self) -> Value;

    /// The value of parameter `name`.
    fn read(parameters: &Parameters, name: &str) -> Result<Self, PluginError>;
}

impl SettingValue for f64 {
    fn value(default: &Self) -> Value {
        Value::Number(*default)
    }
    fn read(parameters: &Parameters, name: &str) -> Result<Self, PluginError> {
        parameters.number(name)
    }
}

impl SettingValue for i64 {
    fn value(default: &Self) -> Value {
        Value::Integer(*default)
    }
    fn read(parameters: &Parameters, name: &str) -> Result<Self, PluginError> {
        parameters.integer(name)
    }
}

/// Generates the impls of the unsigned integer types: declared as integers
/// (give them a `range` from 0 so the host refuses negative values at
/// load), read back checked.
macro_rules! unsigned {
    ($($t:ty),*) => {$(
        impl SettingValue for $t {
            fn value(default: &Self) -> Value {
                Value::Integer(i64::try_from(*default).unwrap_or(i64::MAX))
            }
            fn read(parameters: &Parameters, name: &str) -> Result<Self, PluginError> {
                let value = parameters.integer(name)?;
                <$t>::try_from(value).map_err(|_| {
                    PluginError(format!("parameter `{name}` must be 0 or more, not {value}"))
                })
            }
        }
    )*};
}

unsigned!(u32, u64, usize);

impl SettingValue for bool {
    fn value(default: &Self) -> Value {
        Value::Flag(*default)
    }
    fn read(parameters: &Parameters, name: &str) -> Result<Self, PluginError> {
        parameters.flag(name)
    }
}

impl SettingValue for String {
    fn value(default: &Self) -> Value {
        Value::Text(default.clone())
    }
    fn read(parameters: &Parameters, name: &str) -> Result<Self, PluginError> {
        parameters.text(name).map(str::to_owned)
    }
}

impl SettingValue for Vec<f64> {
    fn value(default: &Self) -> Value {
        Value::Numbers(default.clone())
    }
    fn read(parameters: &Parameters, name: &str) -> Result<Self, PluginError> {
        parameters.numbers(name).map(<[f64]>::to_vec)
    }
}

/// A vector: a list of exactly three numbers.
impl SettingValue for Vector3<f64> {
    fn value(default: &Self) -> Value {
        Value::Numbers(default.as_slice().to_vec())
    }
    fn read(parameters: &Parameters, name: &str) -> Result<Self, PluginError> {
        match parameters.numbers(name)? {
            [x, y, z] => Ok(Vector3::new(*x, *y, *z)),
            other => Err(PluginError(format!(
                "parameter `{name}` needs 3 numbers, not {}",
                other.len()
            ))),
        }
    }
}

/// A pair: a list of exactly two numbers.
impl SettingValue for (f64, f64) {
    fn value(default: &Self) -> Value {
        Value::Numbers(vec![default.0, default.1])
    }
    fn read(parameters: &Parameters, name: &str) -> Result<Self, PluginError> {
        match parameters.numbers(name)? {
            [a, b] => Ok((*a, *b)),
            other => Err(PluginError(format!(
                "parameter `{name}` needs 2 numbers, not {}",
                other.len()
            ))),
        }
    }
}

/// A doc comment's lines as one paragraph.
#[doc(hidden)]
pub fn paragraph(lines: &[&str]) -> String {
    lines
        .iter()
        .map(|l| l.trim())
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Declares a plugin's settings struct: each field's doc comment, type,
/// default and (for numbers, integers and lists of numbers) allowed range
/// become a manifest parameter of the field's name. Types: `f64`, `i64`,
/// `u32`, `u64`, `usize`, `bool`, `String`, `Vec<f64>`, `Vector3<f64>` and
/// `(f64, f64)` (the range bounds every element), and any type implementing
/// [`SettingValue`]. A default is an expression of the field's type
/// (`"tool".into()` for a `String`). The struct implements [`Settings`] and `Default` (the
/// defaults); declare it with [`Manifest::settings`] and read it with
/// [`CreateContext::settings`](crate::sdk::CreateContext::settings).
#[macro_export]
macro_rules! settings {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $(
                $(#[doc = $doc:literal])*
                $field:ident : $ty:ty = $default:expr $(, range($min:expr, $max:expr))?
            );* $(;)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq)]
        $vis struct $name {
            $(
                $(#[doc = $doc])*
                pub $field: $ty,
            )*
        }

        impl ::std::default::Default for $name {
            fn default() -> Self {
                $name {
                    $($field: $default,)*
                }
            }
        }

        impl $crate::settings::Settings for $name {
            fn declare(manifest: $crate::sdk::Manifest) -> $crate::sdk::Manifest {
                let defaults = <$name as ::std::default::Default>::default();
                manifest
                $(
                    .parameter(
                        stringify!($field),
                        &$crate::settings::paragraph(&[$($doc),*]),
                        <$ty as $crate::settings::SettingValue>::value(&defaults.$field),
                        $crate::settings!(@range $($min, $max)?),
                    )
                )*
            }

            fn read(
                parameters: &$crate::sdk::Parameters,
            ) -> ::std::result::Result<Self, $crate::sdk::PluginError> {
                Ok($name {
                    $(
                        $field: <$ty as $crate::settings::SettingValue>::read(
                            parameters,
                            stringify!($field),
                        )?,
                    )*
                })
            }
        }
    };
    (@range $min:expr, $max:expr) => {
        ($min as f64, $max as f64)
    };
    (@range) => {
        (f64::NEG_INFINITY, f64::INFINITY)
    };
}

/// Implements [`SettingValue`] for an enum of unit variants, each read from
/// its name in a string parameter (a misspelt name is an error listing
/// the names):
///
/// ```
/// use gantry_plugin_api::prelude::*;
///
/// #[derive(Debug, Clone, Copy, PartialEq)]
/// enum Mode {
///     Fast,
///     Careful,
/// }
///
/// choice_setting!(Mode {
///     Mode::Fast => "fast",
///     Mode::Careful => "careful",
/// });
///
/// assert_eq!(<Mode as SettingValue>::value(&Mode::Careful), Value::Text("careful".into()));
/// ```
#[macro_export]
macro_rules! choice_setting {
    ($ty:ty { $($variant:path => $name:literal),+ $(,)? }) => {
        impl $crate::settings::SettingValue for $ty {
            fn value(default: &Self) -> $crate::settings::Value {
                let name = match default {
                    $($variant => $name,)+
                };
                $crate::settings::Value::Text(name.to_owned())
            }

            fn read(
                parameters: &$crate::sdk::Parameters,
                name: &str,
            ) -> ::std::result::Result<Self, $crate::sdk::PluginError> {
                match parameters.text(name)? {
                    $($name => Ok($variant),)+
                    other => Err($crate::sdk::PluginError::new(format!(
                        "`{name}` is one of {}, not `{other}`",
                        [$($name),+].join(", ")
                    ))),
                }
            }
        }
    };
}
