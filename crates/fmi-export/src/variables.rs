//! Values of an instance's variables, indexed by value reference, and the per-variable rules of
//! which variables may be read or written in which state (FMI 2.0 §4.2.4 conditions).

use serde::{Deserialize, Serialize};

use crate::info::{
    BooleanRef, Causality, Initial, IntegerRef, ModelInfo, RealRef, Variability, VariableInfo,
};
use crate::state::State;

/// Current values of every variable. The vectors are sized once from the model description;
/// nothing here allocates after that (`clone_from` reuses the storage).
#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub struct Variables {
    reals: Vec<f64>,
    integers: Vec<i32>,
    booleans: Vec<bool>,
}

impl Clone for Variables {
    fn clone(&self) -> Self {
        Variables {
            reals: self.reals.clone(),
            integers: self.integers.clone(),
            booleans: self.booleans.clone(),
        }
    }

    fn clone_from(&mut self, source: &Self) {
        self.reals.clone_from(&source.reals);
        self.integers.clone_from(&source.integers);
        self.booleans.clone_from(&source.booleans);
    }
}

impl Variables {
    /// Every variable at its start value; calculated ones at zero until the model computes them.
    pub fn at_start(info: &ModelInfo) -> Self {
        Variables {
            reals: info.reals.iter().map(|v| v.start.unwrap_or(0.0)).collect(),
            integers: info.integers.iter().map(|v| v.start.unwrap_or(0)).collect(),
            booleans: info
                .booleans
                .iter()
                .map(|v| v.start.unwrap_or(false))
                .collect(),
        }
    }

    /// Whether the vector sizes fit the model description (checked on deserialization).
    pub fn fits(&self, info: &ModelInfo) -> bool {
        self.reals.len() == info.reals.len()
            && self.integers.len() == info.integers.len()
            && self.booleans.len() == info.booleans.len()
    }

    /// A Real value. The references are generated from the same XML as the table, so they are
    /// in range.
    pub fn real(&self, r: RealRef) -> f64 {
        self.reals[r.0 as usize]
    }
    /// Sets a Real value.
    pub fn set_real(&mut self, r: RealRef, value: f64) {
        self.reals[r.0 as usize] = value;
    }
    /// An Integer value.
    pub fn integer(&self, r: IntegerRef) -> i32 {
        self.integers[r.0 as usize]
    }
    /// Sets an Integer value.
    pub fn set_integer(&mut self, r: IntegerRef, value: i32) {
        self.integers[r.0 as usize] = value;
    }
    /// A Boolean value.
    pub fn boolean(&self, r: BooleanRef) -> bool {
        self.booleans[r.0 as usize]
    }
    /// Sets a Boolean value.
    pub fn set_boolean(&mut self, r: BooleanRef, value: bool) {
        self.booleans[r.0 as usize] = value;
    }

    pub(crate) fn reals_mut(&mut self) -> &mut [f64] {
        &mut self.reals
    }
    pub(crate) fn integers_mut(&mut self) -> &mut [i32] {
        &mut self.integers
    }
    pub(crate) fn booleans_mut(&mut self) -> &mut [bool] {
        &mut self.booleans
    }
    pub(crate) fn reals(&self) -> &[f64] {
        &self.reals
    }
    pub(crate) fn integers(&self) -> &[i32] {
        &self.integers
    }
    pub(crate) fn booleans(&self) -> &[bool] {
        &self.booleans
    }
}

/// May this variable be set in this state? `Err` says why not, for the log.
pub fn check_set<T>(v: &VariableInfo<T>, state: State) -> Result<(), &'static str> {
    let input = v.causality == Causality::Input;
    let exact = v.initial == Some(Initial::Exact);
    let non_constant = v.variability != Variability::Constant;
    let ok = match state {
        // Condition 1 (initial exact or approx); inputs too, so their start can be overridden
        // before initialization as most masters do.
        State::Instantiated => {
            input
                || (non_constant
                    && matches!(v.initial, Some(Initial::Exact) | Some(Initial::Approx)))
        }
        // Condition 3.
        State::InitializationMode => input || (non_constant && exact),
        // Condition 6 (CS after initialization; ME Event Mode, ME condition 4).
        State::StepComplete | State::EventMode => {
            input || (v.causality == Causality::Parameter && v.variability == Variability::Tunable)
        }
        // ME condition 5: only continuous-time inputs between events.
        State::ContinuousTimeMode => input && v.variability == Variability::Continuous,
        _ => false,
    };
    if ok {
        Ok(())
    } else {
        Err(match state {
            State::StepComplete | State::EventMode => {
                "only inputs and tunable parameters can be set after initialization"
            }
            State::ContinuousTimeMode => {
                "only continuous-time inputs can be set in Continuous-Time Mode"
            }
            State::InitializationMode => {
                "only inputs and variables with initial=\"exact\" can be set in Initialization Mode"
            }
            _ => "this variable cannot be set before initialization (it is calculated or constant)",
        })
    }
}
