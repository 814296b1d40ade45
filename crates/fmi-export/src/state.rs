//! The Co-Simulation state machine of FMI 2.0 (section 4.2.4), as one table.
//!
//! `stepFailed`, `stepCanceled` and `stepInProgress` are absent on purpose: the export layer
//! never returns `fmi2Discard` from `fmi2DoStep` and never steps asynchronously, so those states
//! cannot be entered. Calls the standard allows only there (`fmi2CancelStep`) are refused.

use serde::{Deserialize, Serialize};

/// Where an instance is in its life cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum State {
    Instantiated,
    InitializationMode,
    StepComplete,
    Terminated,
    /// After a call returned `fmi2Error`: only inspection, `fmi2SetFMUstate`, `fmi2Reset` and
    /// `fmi2FreeInstance` remain.
    Error,
    /// After `fmi2Fatal`: nothing but `fmi2FreeInstance`.
    Fatal,
}

impl State {
    /// Every state, for tests that walk the whole table.
    pub const ALL: [State; 6] = [
        State::Instantiated,
        State::InitializationMode,
        State::StepComplete,
        State::Terminated,
        State::Error,
        State::Fatal,
    ];
}

/// An FMI 2.0 API function that acts on an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Call {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializedFmuStateSize,
    SerializeFmuState,
    DeSerializeFmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

impl Call {
    /// Every call, for tests that walk the whole table.
    pub const ALL: [Call; 31] = [
        Call::SetDebugLogging,
        Call::FreeInstance,
        Call::SetupExperiment,
        Call::EnterInitializationMode,
        Call::ExitInitializationMode,
        Call::Terminate,
        Call::Reset,
        Call::GetReal,
        Call::GetInteger,
        Call::GetBoolean,
        Call::GetString,
        Call::SetReal,
        Call::SetInteger,
        Call::SetBoolean,
        Call::SetString,
        Call::GetFmuState,
        Call::SetFmuState,
        Call::FreeFmuState,
        Call::SerializedFmuStateSize,
        Call::SerializeFmuState,
        Call::DeSerializeFmuState,
        Call::GetDirectionalDerivative,
        Call::SetRealInputDerivatives,
        Call::GetRealOutputDerivatives,
        Call::DoStep,
        Call::CancelStep,
        Call::GetStatus,
        Call::GetRealStatus,
        Call::GetIntegerStatus,
        Call::GetBooleanStatus,
        Call::GetStringStatus,
    ];

    /// The C name, for log messages.
    pub fn name(self) -> &'static str {
        match self {
            Call::SetDebugLogging => "fmi2SetDebugLogging",
            Call::FreeInstance => "fmi2FreeInstance",
            Call::SetupExperiment => "fmi2SetupExperiment",
            Call::EnterInitializationMode => "fmi2EnterInitializationMode",
            Call::ExitInitializationMode => "fmi2ExitInitializationMode",
            Call::Terminate => "fmi2Terminate",
            Call::Reset => "fmi2Reset",
            Call::GetReal => "fmi2GetReal",
            Call::GetInteger => "fmi2GetInteger",
            Call::GetBoolean => "fmi2GetBoolean",
            Call::GetString => "fmi2GetString",
            Call::SetReal => "fmi2SetReal",
            Call::SetInteger => "fmi2SetInteger",
            Call::SetBoolean => "fmi2SetBoolean",
            Call::SetString => "fmi2SetString",
            Call::GetFmuState => "fmi2GetFMUstate",
            Call::SetFmuState => "fmi2SetFMUstate",
            Call::FreeFmuState => "fmi2FreeFMUstate",
            Call::SerializedFmuStateSize => "fmi2SerializedFMUstateSize",
            Call::SerializeFmuState => "fmi2SerializeFMUstate",
            Call::DeSerializeFmuState => "fmi2DeSerializeFMUstate",
            Call::GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            Call::SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            Call::GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            Call::DoStep => "fmi2DoStep",
            Call::CancelStep => "fmi2CancelStep",
            Call::GetStatus => "fmi2GetStatus",
            Call::GetRealStatus => "fmi2GetRealStatus",
            Call::GetIntegerStatus => "fmi2GetIntegerStatus",
            Call::GetBooleanStatus => "fmi2GetBooleanStatus",
            Call::GetStringStatus => "fmi2GetStringStatus",
        }
    }

    /// The state table: may this call be made in this state? Per-variable conditions of the
    /// get and set functions are checked separately, in [`crate::variables`].
    pub fn allowed_in(self, state: State) -> bool {
        use Call as C;
        use State as S;
        match self {
            // Freeing must always be possible (masters need not call Terminate since 2.0.5).
            C::FreeInstance => true,
            _ if state == S::Fatal => false,
            C::SetDebugLogging | C::Reset => true,
            C::GetFmuState
            | C::SetFmuState
            | C::FreeFmuState
            | C::SerializedFmuStateSize
            | C::SerializeFmuState
            | C::DeSerializeFmuState => true,
            C::SetupExperiment | C::EnterInitializationMode => state == S::Instantiated,
            C::ExitInitializationMode => state == S::InitializationMode,
            C::Terminate => state == S::StepComplete,
            C::GetReal
            | C::GetInteger
            | C::GetBoolean
            | C::GetString
            | C::GetDirectionalDerivative => {
                matches!(
                    state,
                    S::InitializationMode | S::StepComplete | S::Terminated | S::Error
                )
            }
            C::SetReal
            | C::SetInteger
            | C::SetBoolean
            | C::SetString
            | C::SetRealInputDerivatives => {
                matches!(
                    state,
                    S::Instantiated | S::InitializationMode | S::StepComplete
                )
            }
            C::GetRealOutputDerivatives => {
                matches!(state, S::StepComplete | S::Terminated | S::Error)
            }
            C::DoStep => state == S::StepComplete,
            C::CancelStep => false,
            C::GetStatus
            | C::GetRealStatus
            | C::GetIntegerStatus
            | C::GetBooleanStatus
            | C::GetStringStatus => matches!(state, S::StepComplete | S::Terminated),
        }
    }
}
