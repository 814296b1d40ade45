//! A generic FMI 2.0 Co-Simulation export layer.
//!
//! A model implements [`Model`] (start values come from the generated [`ModelInfo`]); the
//! [`export_fmi2_cs!`] macro then exports the 34 common and Co-Simulation functions that every
//! importer resolves. The layer knows nothing of any particular model: the state machine,
//! variable access rules, time keeping, logging and FMU state are the same for every FMU built
//! on it.

pub mod ffi;
pub mod info;
pub mod instance;
pub mod logger;
pub mod state;
#[cfg(feature = "testing")]
pub mod testing;
pub mod types;
pub mod uri;
pub mod variables;

pub use info::{
    BooleanRef, Causality, Initial, IntegerRef, ModelInfo, RealRef, Variability, VariableInfo,
};
pub use instance::{Clock, Core, Instance, Model, Snapshot};
pub use logger::{Category, Logger, Reject};
pub use state::{Call, State};
pub use types::Fmi2Status;
pub use variables::Variables;
