//! The static description of an FMU that the code generator (`fmi-md`) emits from the XML.

/// FMI 2.0 causality of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
}

/// FMI 2.0 variability of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// FMI 2.0 `initial` of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

/// One variable of one base type; its value reference is its position in the type's table.
#[derive(Debug, Clone, Copy)]
pub struct VariableInfo<T: 'static> {
    pub name: &'static str,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    pub start: Option<T>,
    pub min: Option<T>,
    pub max: Option<T>,
}

/// One continuous state of a Model Exchange FMU: a Real variable and the variable that is its
/// time derivative (`derivative="..."` in the XML, in the order of `<Derivatives>`).
#[derive(Debug, Clone, Copy)]
pub struct ContinuousState {
    pub state: RealRef,
    pub derivative: RealRef,
    /// The state variable's `nominal` (1 if the XML gives none).
    pub nominal: f64,
}

/// Identity and variables of one FMU.
#[derive(Debug)]
pub struct ModelInfo {
    pub model_identifier: &'static str,
    pub guid: &'static str,
    /// Which interfaces the model description declares (`<ModelExchange>`, `<CoSimulation>`).
    pub model_exchange: bool,
    pub co_simulation: bool,
    pub reals: &'static [VariableInfo<f64>],
    pub integers: &'static [VariableInfo<i32>],
    pub booleans: &'static [VariableInfo<bool>],
    /// The continuous states, in the order of `<ModelStructure><Derivatives>`.
    pub continuous_states: &'static [ContinuousState],
    /// `numberOfEventIndicators`.
    pub event_indicators: usize,
    pub log_categories: &'static [&'static str],
}

impl ModelInfo {
    /// Position of a declared log category, if declared.
    pub fn log_category(&self, name: &str) -> Option<usize> {
        self.log_categories.iter().position(|c| *c == name)
    }
}

/// Value reference of a Real variable (typed, so a Real cannot be read as an Integer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RealRef(pub u32);
/// Value reference of an Integer variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IntegerRef(pub u32);
/// Value reference of a Boolean variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BooleanRef(pub u32);
