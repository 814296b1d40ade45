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
