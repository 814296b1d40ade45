//! The parts of an FMI 2.0 `modelDescription.xml` that this project reads.
//!
//! Only what the checks, the code generator and the packer need is modelled; unknown
//! attributes and elements are ignored by the reader and caught by FMPy's XSD check in the
//! test suite instead.

use serde::Deserialize;

/// Root element `fmiModelDescription`.
#[derive(Debug, Clone, Deserialize)]
pub struct ModelDescription {
    #[serde(rename = "@fmiVersion")]
    pub fmi_version: String,
    #[serde(rename = "@modelName")]
    pub model_name: String,
    #[serde(rename = "@guid")]
    pub guid: String,
    #[serde(rename = "@description", default)]
    pub description: Option<String>,
    #[serde(rename = "@version", default)]
    pub version: Option<String>,
    #[serde(rename = "@numberOfEventIndicators", default)]
    pub number_of_event_indicators: Option<usize>,
    #[serde(rename = "CoSimulation")]
    pub co_simulation: Option<CoSimulation>,
    #[serde(rename = "ModelExchange")]
    pub model_exchange: Option<ModelExchange>,
    #[serde(rename = "UnitDefinitions", default)]
    pub unit_definitions: UnitDefinitions,
    #[serde(rename = "LogCategories", default)]
    pub log_categories: LogCategories,
    #[serde(rename = "DefaultExperiment")]
    pub default_experiment: Option<DefaultExperiment>,
    #[serde(rename = "ModelVariables")]
    pub model_variables: ModelVariables,
    #[serde(rename = "ModelStructure")]
    pub model_structure: ModelStructure,
}

/// `CoSimulation` capability flags (all of FMI 2.0's; absent ones take the standard's default).
#[derive(Debug, Clone, Deserialize)]
pub struct CoSimulation {
    #[serde(rename = "@modelIdentifier")]
    pub model_identifier: String,
    #[serde(rename = "@needsExecutionTool", default)]
    pub needs_execution_tool: bool,
    #[serde(rename = "@canHandleVariableCommunicationStepSize", default)]
    pub can_handle_variable_communication_step_size: bool,
    #[serde(rename = "@canInterpolateInputs", default)]
    pub can_interpolate_inputs: bool,
    #[serde(rename = "@maxOutputDerivativeOrder", default)]
    pub max_output_derivative_order: u32,
    /// The standard's spelling.
    #[serde(rename = "@canRunAsynchronuously", default)]
    pub can_run_asynchronuously: bool,
    #[serde(rename = "@canGetAndSetFMUstate", default)]
    pub can_get_and_set_fmu_state: bool,
    #[serde(rename = "@canSerializeFMUstate", default)]
    pub can_serialize_fmu_state: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions", default)]
    pub can_not_use_memory_management_functions: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess", default)]
    pub can_be_instantiated_only_once_per_process: bool,
    #[serde(rename = "@providesDirectionalDerivative", default)]
    pub provides_directional_derivative: bool,
}

/// `ModelExchange` capability flags (all of FMI 2.0's; absent ones take the standard's default).
#[derive(Debug, Clone, Deserialize)]
pub struct ModelExchange {
    #[serde(rename = "@modelIdentifier")]
    pub model_identifier: String,
    #[serde(rename = "@needsExecutionTool", default)]
    pub needs_execution_tool: bool,
    #[serde(rename = "@completedIntegratorStepNotNeeded", default)]
    pub completed_integrator_step_not_needed: bool,
    #[serde(rename = "@canGetAndSetFMUstate", default)]
    pub can_get_and_set_fmu_state: bool,
    #[serde(rename = "@canSerializeFMUstate", default)]
    pub can_serialize_fmu_state: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions", default)]
    pub can_not_use_memory_management_functions: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess", default)]
    pub can_be_instantiated_only_once_per_process: bool,
    #[serde(rename = "@providesDirectionalDerivative", default)]
    pub provides_directional_derivative: bool,
}

impl CoSimulation {
    /// The flags as the export layer holds them.
    pub fn capabilities(&self) -> fmi_export::Capabilities {
        let CoSimulation {
            model_identifier: _,
            needs_execution_tool,
            can_handle_variable_communication_step_size,
            can_interpolate_inputs,
            max_output_derivative_order,
            can_run_asynchronuously,
            can_get_and_set_fmu_state,
            can_serialize_fmu_state,
            can_not_use_memory_management_functions,
            can_be_instantiated_only_once_per_process,
            provides_directional_derivative,
        } = *self;
        fmi_export::Capabilities {
            needs_execution_tool,
            can_be_instantiated_only_once_per_process,
            can_not_use_memory_management_functions,
            can_get_and_set_fmu_state,
            can_serialize_fmu_state,
            provides_directional_derivative,
            can_handle_variable_communication_step_size,
            can_interpolate_inputs,
            max_output_derivative_order,
            can_run_asynchronuously,
            completed_integrator_step_not_needed: false,
        }
    }
}

impl ModelExchange {
    /// The flags as the export layer holds them (the Co-Simulation ones false or 0).
    pub fn capabilities(&self) -> fmi_export::Capabilities {
        fmi_export::Capabilities {
            needs_execution_tool: self.needs_execution_tool,
            can_be_instantiated_only_once_per_process: self
                .can_be_instantiated_only_once_per_process,
            can_not_use_memory_management_functions: self.can_not_use_memory_management_functions,
            can_get_and_set_fmu_state: self.can_get_and_set_fmu_state,
            can_serialize_fmu_state: self.can_serialize_fmu_state,
            provides_directional_derivative: self.provides_directional_derivative,
            completed_integrator_step_not_needed: self.completed_integrator_step_not_needed,
            ..fmi_export::Capabilities::default()
        }
    }
}

/// `UnitDefinitions`.
#[derive(Debug, Clone, Default, Deserialize)]
pub struct UnitDefinitions {
    #[serde(rename = "Unit", default)]
    pub units: Vec<Unit>,
}

/// One `Unit` with its display units.
#[derive(Debug, Clone, Deserialize)]
pub struct Unit {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "DisplayUnit", default)]
    pub display_units: Vec<DisplayUnit>,
}

/// One `DisplayUnit`.
#[derive(Debug, Clone, Deserialize)]
pub struct DisplayUnit {
    #[serde(rename = "@name")]
    pub name: String,
}

/// `LogCategories`.
#[derive(Debug, Clone, Default, Deserialize)]
pub struct LogCategories {
    #[serde(rename = "Category", default)]
    pub categories: Vec<Category>,
}

/// One log `Category`.
#[derive(Debug, Clone, Deserialize)]
pub struct Category {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@description", default)]
    pub description: Option<String>,
}

/// `DefaultExperiment`.
#[derive(Debug, Clone, Deserialize)]
pub struct DefaultExperiment {
    #[serde(rename = "@startTime", default)]
    pub start_time: Option<f64>,
    #[serde(rename = "@stopTime", default)]
    pub stop_time: Option<f64>,
    #[serde(rename = "@stepSize", default)]
    pub step_size: Option<f64>,
}

/// `ModelVariables`.
#[derive(Debug, Clone, Deserialize)]
pub struct ModelVariables {
    #[serde(rename = "ScalarVariable", default)]
    pub variables: Vec<ScalarVariable>,
}

/// One `ScalarVariable` with its type element.
#[derive(Debug, Clone, Deserialize)]
pub struct ScalarVariable {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@valueReference")]
    pub value_reference: u32,
    #[serde(rename = "@description", default)]
    pub description: Option<String>,
    #[serde(rename = "@causality", default)]
    pub causality: Option<String>,
    #[serde(rename = "@variability", default)]
    pub variability: Option<String>,
    #[serde(rename = "@initial", default)]
    pub initial: Option<String>,
    #[serde(rename = "Real")]
    pub real: Option<TypeAttributes>,
    #[serde(rename = "Integer")]
    pub integer: Option<TypeAttributes>,
    #[serde(rename = "Boolean")]
    pub boolean: Option<TypeAttributes>,
    #[serde(rename = "String")]
    pub string: Option<TypeAttributes>,
    #[serde(rename = "Enumeration")]
    pub enumeration: Option<TypeAttributes>,
}

/// Attributes of the type element (`Real`, `Integer`, ...); kept as text so that each type
/// parses its own start value.
#[derive(Debug, Clone, Deserialize)]
pub struct TypeAttributes {
    #[serde(rename = "@start", default)]
    pub start: Option<String>,
    #[serde(rename = "@unit", default)]
    pub unit: Option<String>,
    #[serde(rename = "@displayUnit", default)]
    pub display_unit: Option<String>,
    #[serde(rename = "@min", default)]
    pub min: Option<String>,
    #[serde(rename = "@max", default)]
    pub max: Option<String>,
    #[serde(rename = "@nominal", default)]
    pub nominal: Option<String>,
    /// `derivative` of a Real: the 1-based index of the state it is the derivative of.
    #[serde(rename = "@derivative", default)]
    pub derivative: Option<usize>,
}

/// `ModelStructure`.
#[derive(Debug, Clone, Default, Deserialize)]
pub struct ModelStructure {
    #[serde(rename = "Outputs", default)]
    pub outputs: UnknownList,
    #[serde(rename = "Derivatives", default)]
    pub derivatives: UnknownList,
    #[serde(rename = "InitialUnknowns", default)]
    pub initial_unknowns: UnknownList,
}

/// A list of `Unknown` elements.
#[derive(Debug, Clone, Default, Deserialize)]
pub struct UnknownList {
    #[serde(rename = "Unknown", default)]
    pub unknowns: Vec<Unknown>,
}

/// One `Unknown`.
#[derive(Debug, Clone, Deserialize)]
pub struct Unknown {
    #[serde(rename = "@index")]
    pub index: usize,
    #[serde(rename = "@dependencies", default)]
    pub dependencies: Option<String>,
    #[serde(rename = "@dependenciesKind", default)]
    pub dependencies_kind: Option<String>,
}
