//! Error types shared by the plant, the controller and the selectors.

use core::fmt;
use serde::{Deserialize, Serialize};

/// A parameter outside its admissible range.
///
/// `parameter` is the variable name of the FMU interface (`M`, `k2`, `theta_limit`, …), or the
/// spec's symbol where the FMU has no such variable, so that a logged message points at the
/// value the user has to change.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamError {
    /// Name of the offending parameter.
    pub parameter: &'static str,
    /// The rule it violates, written as an inequality (or `finite`).
    pub rule: &'static str,
    /// The rejected value.
    pub value: f64,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "parameter {} = {} violates {}",
            self.parameter, self.value, self.rule
        )
    }
}

impl std::error::Error for ParamError {}

/// An integer selector (FMU `Integer` parameter) outside its enumeration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SelectorError {
    /// Name of the selector (`law`, `exponent_rule`, `disturbance`).
    pub selector: &'static str,
    /// The rejected value.
    pub value: i32,
    /// Smallest valid value.
    pub min: i32,
    /// Largest valid value.
    pub max: i32,
}

impl fmt::Display for SelectorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} = {} is not valid (valid values: {}..={})",
            self.selector, self.value, self.min, self.max
        )
    }
}

impl std::error::Error for SelectorError {}

/// An FMU `Integer` selector as an enum: the variants with their values, `const fn
/// from_value` (what the defaults use, so an invalid XML start value fails to compile),
/// `TryFrom<i32>` refusing other values with a [`SelectorError`] naming the selector, and
/// `From<Self> for i32`. Values are listed ascending.
macro_rules! selector {
    ($(#[$meta:meta])* pub enum $name:ident as $selector:literal {
        $($(#[$vmeta:meta])* $variant:ident = $value:literal,)+
    }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $value,)+
        }

        impl $name {
            /// The variant whose selector value is `value`, if any.
            pub const fn from_value(value: i32) -> Option<Self> {
                $(if value == $value {
                    return Some(Self::$variant);
                })+
                None
            }
        }

        impl TryFrom<i32> for $name {
            type Error = $crate::error::SelectorError;

            fn try_from(value: i32) -> Result<Self, Self::Error> {
                const VALUES: &[i32] = &[$($value),+];
                Self::from_value(value).ok_or($crate::error::SelectorError {
                    selector: $selector,
                    value,
                    min: VALUES[0],
                    max: VALUES[VALUES.len() - 1],
                })
            }
        }

        impl From<$name> for i32 {
            fn from(v: $name) -> Self {
                v as i32
            }
        }
    };
}
pub(crate) use selector;

/// Fails with `rule` unless `ok`; keeps the validators one line per rule.
pub(crate) fn require(
    ok: bool,
    parameter: &'static str,
    rule: &'static str,
    value: f64,
) -> Result<(), ParamError> {
    if ok {
        Ok(())
    } else {
        Err(ParamError {
            parameter,
            rule,
            value,
        })
    }
}

/// Fails on the first non-finite value, so later range rules never see NaN.
pub(crate) fn require_all_finite(values: &[(&'static str, f64)]) -> Result<(), ParamError> {
    for &(parameter, value) in values {
        require(value.is_finite(), parameter, "finite", value)?;
    }
    Ok(())
}
