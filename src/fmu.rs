//! Loading a packed FMU through the rust-fmi importer (`fmi` crate), as an FMI 2.0 or an
//! FMI 3.0 FMU ([`FmiVersion`]), and addressing its variables by name, so the command line and
//! scenario files can set any variable the model description declares. The master sees both
//! versions through the same [`Fmu`] and [`crate::instance::Instance`].

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::schema::{Fmi2ModelDescription, ScalarVariableElement};
use fmi::fmi3::Fmi3Model;
use fmi::fmi3::import::Fmi3Import;
use fmi::fmi3::schema::{Fmi3ModelDescription, Variable};
use fmi::schema::fmi3::{AbstractVariableTrait, InitializableVariableTrait};
use fmi::traits::FmiImport;

use crate::instance::{Instance, MeInstance};

/// The FMI interface an FMU is run through.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Interface {
    /// Co-Simulation: the FMU integrates itself between communication points.
    #[default]
    Cs,
    /// Model Exchange: the importer integrates the FMU's continuous states.
    Me,
}

impl Interface {
    /// The interface's option spelling (`cs`, `me`).
    pub fn name(self) -> &'static str {
        match self {
            Interface::Cs => "cs",
            Interface::Me => "me",
        }
    }

    /// The interface an option names: `cs` or `me`.
    pub fn parse(text: &str) -> Result<Interface> {
        match text {
            "cs" => Ok(Interface::Cs),
            "me" => Ok(Interface::Me),
            _ => bail!("interface `{text}` is not one of cs, me"),
        }
    }

    /// The interface's element in the model description.
    pub fn element(self) -> &'static str {
        match self {
            Interface::Cs => "CoSimulation",
            Interface::Me => "ModelExchange",
        }
    }
}

/// What a master needs to know of an FMU's interfaces besides its variables.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Shape {
    /// Number of continuous states (Model Exchange).
    pub states: usize,
    /// Number of event indicators, i.e. of state events the importer must locate.
    pub event_indicators: usize,
    /// The Model Exchange interface needs fmi2/3CompletedIntegratorStep after every step.
    pub completed_step_needed: bool,
    /// The Co-Simulation interface accepts communication steps of different sizes.
    pub variable_step: bool,
}

/// The FMI version an FMU is imported as: the `fmi`, `controller_fmi` and `plant_fmi` run
/// options choose it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FmiVersion {
    /// FMI 2.0 (`target/fmu/<Name>.fmu`).
    #[default]
    V2,
    /// FMI 3.0 (`target/fmu/fmi3/<Name>.fmu`).
    V3,
}

impl FmiVersion {
    /// The version an option value names: 2 or 3.
    pub fn from_option(v: i32) -> Result<FmiVersion> {
        match v {
            2 => Ok(FmiVersion::V2),
            3 => Ok(FmiVersion::V3),
            _ => bail!("FMI version {v} is not one this master imports: use 2 or 3"),
        }
    }

    /// The major version as a number (2 or 3), as the options give it.
    pub fn number(self) -> i32 {
        match self {
            FmiVersion::V2 => 2,
            FmiVersion::V3 => 3,
        }
    }
}

impl fmt::Display for FmiVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FmiVersion::V2 => f.write_str("FMI 2.0"),
            FmiVersion::V3 => f.write_str("FMI 3.0"),
        }
    }
}

/// The importer of one version.
enum Import {
    V2(Fmi2Import),
    V3(Fmi3Import),
}

/// The FMI type of a variable, which decides the fmi2Set* function used for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    /// fmi2Real.
    Real,
    /// fmi2Integer (also used for Enumeration).
    Integer,
    /// fmi2Boolean.
    Boolean,
}

/// One variable of the model description, as far as the master needs it.
#[derive(Clone, Debug)]
pub struct VarInfo {
    /// Value reference.
    pub vr: u32,
    /// Type.
    pub ty: VarType,
    /// Causality as the XML spells it (`parameter`, `input`, `output`, `local`, ...).
    pub causality: String,
    /// Start value, if declared (Integers and Booleans as numbers).
    pub start: Option<f64>,
}

/// A value to set, typed after the variable it goes to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// A Real value.
    Real(f64),
    /// An Integer value.
    Integer(i32),
    /// A Boolean value.
    Boolean(bool),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Real(v) => write!(f, "{v}"),
            Value::Integer(v) => write!(f, "{v}"),
            Value::Boolean(v) => write!(f, "{v}"),
        }
    }
}

impl Value {
    /// The value as a number (Booleans as 0/1), for tables and metrics rows.
    pub fn as_f64(self) -> f64 {
        match self {
            Value::Real(v) => v,
            Value::Integer(v) => f64::from(v),
            Value::Boolean(v) => f64::from(u8::from(v)),
        }
    }

    /// Converts a number to the variable's type; Integers must be whole numbers and Booleans
    /// 0 or 1, so a typo is an error instead of a silent truncation.
    pub fn from_f64(ty: VarType, v: f64) -> Result<Value> {
        match ty {
            VarType::Real => Ok(Value::Real(v)),
            VarType::Integer => {
                if v.fract() == 0.0 && v >= f64::from(i32::MIN) && v <= f64::from(i32::MAX) {
                    Ok(Value::Integer(v as i32))
                } else {
                    bail!("{v} is not an Integer")
                }
            }
            VarType::Boolean => match v {
                0.0 => Ok(Value::Boolean(false)),
                1.0 => Ok(Value::Boolean(true)),
                _ => bail!("{v} is not a Boolean (use 0/1 or false/true)"),
            },
        }
    }

    /// Parses text for a variable of type `ty` (`1.2`, `3`, `true`).
    pub fn parse(ty: VarType, text: &str) -> Result<Value> {
        let t = text.trim();
        match (ty, t) {
            (VarType::Boolean, "true") => return Ok(Value::Boolean(true)),
            (VarType::Boolean, "false") => return Ok(Value::Boolean(false)),
            _ => {}
        }
        let v: f64 = t.parse().map_err(|_| anyhow!("`{t}` is not a number"))?;
        Value::from_f64(ty, v)
    }
}

/// A packed FMU, extracted once and shareable between threads; each run instantiates it.
pub struct Fmu {
    path: PathBuf,
    import: Import,
    vars: BTreeMap<String, VarInfo>,
    model_identifier: String,
    guid: String,
    interface: Interface,
    shape: Shape,
    /// Keeps the extraction folder while this FMU can be instantiated (dropped last).
    _scratch: crate::scratch::Use,
}

/// The variables of a model description by name, as the master addresses them (String
/// variables are left out: nothing here sets them).
pub fn variables(md: &Fmi2ModelDescription) -> BTreeMap<String, VarInfo> {
    let mut vars = BTreeMap::new();
    for v in &md.model_variables.variables {
        let start = match &v.elem {
            ScalarVariableElement::Real(r) => r.start,
            ScalarVariableElement::Integer(i) => i.start.map(f64::from),
            ScalarVariableElement::Boolean(b) => b.start.map(|b| f64::from(u8::from(b))),
            _ => None,
        };
        let ty = match v.elem {
            ScalarVariableElement::Real(_) => VarType::Real,
            ScalarVariableElement::Integer(_) | ScalarVariableElement::Enumeration => {
                VarType::Integer
            }
            ScalarVariableElement::Boolean(_) => VarType::Boolean,
            ScalarVariableElement::String => continue,
        };
        vars.insert(
            v.name.clone(),
            VarInfo {
                vr: v.value_reference,
                ty,
                // The XML spelling (the importer's Display of the attribute).
                causality: v.causality.to_string(),
                start,
            },
        );
    }
    vars
}

/// The variables of an FMI 3.0 model description by name, as [`variables`] gives them for
/// 2.0: Float64 as Real, Int32 as Integer, Boolean as Boolean, each with the value reference
/// of the 3.0 description (other types and array variables are left out: the crane FMUs
/// declare none the master sets).
pub fn variables3(md: &Fmi3ModelDescription) -> BTreeMap<String, VarInfo> {
    let mut vars = BTreeMap::new();
    for v in &md.model_variables.variables {
        let scalar = |s: Option<&[f64]>| match s {
            Some([x]) => Some(*x),
            _ => None,
        };
        let (ty, start, var): (VarType, Option<f64>, &dyn AbstractVariableTrait) = match v {
            Variable::Float64(f) => (VarType::Real, scalar(f.start()), f),
            Variable::Int32(i) => (
                VarType::Integer,
                match i.start() {
                    Some([x]) => Some(f64::from(*x)),
                    _ => None,
                },
                i,
            ),
            Variable::Boolean(b) => (
                VarType::Boolean,
                match b.start() {
                    Some([x]) => Some(f64::from(u8::from(*x))),
                    _ => None,
                },
                b,
            ),
            _ => continue,
        };
        vars.insert(
            var.name().to_owned(),
            VarInfo {
                vr: var.value_reference(),
                ty,
                causality: var.causality().to_string(),
                start,
            },
        );
    }
    vars
}

impl fmt::Debug for Fmu {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Fmu")
            .field("path", &self.path)
            .field("model_identifier", &self.model_identifier)
            .finish()
    }
}

impl Fmu {
    /// Extracts and reads `path`. A missing file is reported with the command that builds it,
    /// because that is the usual cause.
    pub fn load(path: &Path) -> Result<Fmu> {
        Fmu::load_as(path, FmiVersion::V2)
    }

    /// Extracts and reads `path` as an FMU of `version`; an archive of the other version is
    /// refused with the option that chooses it.
    pub fn load_as(path: &Path, version: FmiVersion) -> Result<Fmu> {
        Fmu::load_for(path, version, Interface::Cs)
    }

    /// Extracts and reads `path` as the FMI version its model description declares.
    pub fn load_declared(path: &Path, interface: Interface) -> Result<Fmu> {
        let version = match declared_version(path) {
            Some(v) if v.starts_with("3.") => FmiVersion::V3,
            Some(v) if v.starts_with("2.") => FmiVersion::V2,
            Some(v) => bail!(
                "{} is an FMI {v} FMU; only FMI 2.0 and 3.0 FMUs can be run",
                path.display()
            ),
            // Missing or unreadable: the importer says what is wrong with the archive.
            None => FmiVersion::V2,
        };
        Fmu::load_for(path, version, interface)
    }

    /// Extracts and reads `path` as an FMU of `version` to be run through `interface`.
    pub fn load_for(path: &Path, version: FmiVersion, interface: Interface) -> Result<Fmu> {
        if !path.is_file() {
            bail!(
                "FMU not found: {} (build and pack the FMUs with `cargo build --release` in the \
                 repository root, or pass its path with --controller-fmu / --plant-fmu)",
                path.display()
            );
        }
        if let Some(declared) = declared_version(path)
            && !declared.starts_with(&format!("{}.", version.number()))
        {
            bail!(
                "{} is an FMI {declared} FMU (its modelDescription.xml says fmiVersion=\"{declared}\"), \
                 but this run imports it as an {version} FMU (the options --fmi, --controller-fmi \
                 and --plant-fmi choose the version each FMU is imported as)",
                path.display()
            );
        }
        // The importer extracts into a folder of this process's own (see `scratch`).
        let (_, scratch) = crate::scratch::enter()?;
        let wrong = |e: anyhow::Error| {
            anyhow!(
                "cannot import {} as an FMI 3.0 FMU: {e:#} (an FMI 2.0 FMU runs with fmi = 2, \
                 the default; --controller-fmi / --plant-fmi choose the version of one of the \
                 two)",
                path.display()
            )
        };
        let (import, model_identifier, vars, guid, shape) = match version {
            FmiVersion::V2 => {
                let import: Fmi2Import = fmi::import::from_path(path).with_context(|| {
                    format!("cannot import {} as an FMI 2.0 FMU", path.display())
                })?;
                let md = import.model_description();
                let id = match interface {
                    Interface::Cs => md
                        .co_simulation
                        .as_ref()
                        .map(|i| i.model_identifier.clone()),
                    Interface::Me => md
                        .model_exchange
                        .as_ref()
                        .map(|i| i.model_identifier.clone()),
                };
                let shape = Shape {
                    states: md.num_states(),
                    event_indicators: md.num_event_indicators(),
                    completed_step_needed: md.model_exchange.as_ref().is_some_and(|me| {
                        !me.completed_integrator_step_not_needed.unwrap_or(false)
                    }),
                    variable_step: md.co_simulation.as_ref().is_some_and(|cs| {
                        cs.can_handle_variable_communication_step_size
                            .unwrap_or(false)
                    }),
                };
                let (vars, guid) = (variables(md), md.guid.clone());
                (Import::V2(import), id, vars, guid, shape)
            }
            FmiVersion::V3 => {
                let import = crate::import3::import(path).map_err(wrong)?;
                let md = import.model_description();
                let id = match interface {
                    Interface::Cs => md
                        .co_simulation
                        .as_ref()
                        .map(|i| i.model_identifier.clone()),
                    Interface::Me => md
                        .model_exchange
                        .as_ref()
                        .map(|i| i.model_identifier.clone()),
                };
                let shape = Shape {
                    states: md.model_structure.continuous_state_derivatives().count(),
                    event_indicators: md.model_structure.event_indicators().count(),
                    completed_step_needed: md
                        .model_exchange
                        .as_ref()
                        .is_some_and(|me| me.needs_completed_integrator_step.unwrap_or(false)),
                    variable_step: md.co_simulation.as_ref().is_some_and(|cs| {
                        cs.can_handle_variable_communication_step_size
                            .unwrap_or(false)
                    }),
                };
                let (vars, guid) = (variables3(md), md.instantiation_token.clone());
                (Import::V3(import), id, vars, guid, shape)
            }
        };
        let model_identifier = model_identifier.ok_or_else(|| {
            anyhow!(
                "{} has no {} interface (no <{}> in its model description)",
                path.display(),
                match interface {
                    Interface::Cs => "Co-Simulation",
                    Interface::Me => "Model Exchange",
                },
                interface.element()
            )
        })?;
        // The binary is loaded at the first instantiation; a damaged one would crash the
        // process inside dlopen, so it is checked now.
        let (lib, archive) = match &import {
            Import::V2(i) => (i.shared_lib_path(&model_identifier)?, i.archive_path()),
            Import::V3(i) => (i.shared_lib_path(&model_identifier)?, i.archive_path()),
        };
        let extracted = archive.join(&lib);
        if !extracted.is_file() {
            bail!(
                "{} has no binary for this platform: {} is missing from the archive",
                path.display(),
                lib.display()
            );
        }
        if let Err(e) = crate::elf::check_file(&extracted) {
            bail!(
                "{}: its binary {} cannot be loaded: it is {e}; nothing was loaded (rebuild the \
                 FMU, or copy it again)",
                path.display(),
                lib.display()
            );
        }
        Ok(Fmu {
            path: path.to_owned(),
            import,
            vars,
            model_identifier,
            guid,
            interface,
            shape,
            _scratch: scratch,
        })
    }

    /// The interface this FMU was loaded for.
    pub fn interface(&self) -> Interface {
        self.interface
    }

    /// States, event indicators and capability flags of the model description.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// The FMI version this FMU was imported as.
    pub fn version(&self) -> FmiVersion {
        match self.import {
            Import::V2(_) => FmiVersion::V2,
            Import::V3(_) => FmiVersion::V3,
        }
    }

    /// The GUID of the model description (`guid` attribute; a 3.0 description's
    /// `instantiationToken`), which a saved run records.
    pub fn guid(&self) -> &str {
        &self.guid
    }

    /// Where the FMU was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The modelIdentifier of the interface this FMU was loaded for.
    pub fn model_identifier(&self) -> &str {
        &self.model_identifier
    }

    /// Names of all variables, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.vars.keys().map(String::as_str)
    }

    /// The variable called `name`, or `None`.
    pub fn var(&self, name: &str) -> Option<&VarInfo> {
        self.vars.get(name)
    }

    /// The variable called `name`; the error lists what exists, so a misspelling is easy to fix.
    pub fn require(&self, name: &str) -> Result<&VarInfo> {
        self.vars.get(name).ok_or_else(|| {
            anyhow!(
                "{} has no variable `{name}`; it has: {}",
                self.model_identifier,
                self.vars.keys().cloned().collect::<Vec<_>>().join(", ")
            )
        })
    }

    /// Value references of Real variables, in the given order.
    pub fn real_vrs<const N: usize>(&self, names: [&str; N]) -> Result<[u32; N]> {
        let mut out = [0u32; N];
        for (o, n) in out.iter_mut().zip(names) {
            let v = self.require(n)?;
            if v.ty != VarType::Real {
                bail!("{}.{n} is not a Real variable", self.model_identifier);
            }
            *o = v.vr;
        }
        Ok(out)
    }

    /// A new Co-Simulation instance (logging off: the FMUs still report errors; FMI 3.0:
    /// no Event Mode, no early return, no intermediate update).
    pub fn instantiate(&self, instance_name: &str) -> Result<Instance> {
        let what = |call: &str| self.failed(call);
        match &self.import {
            Import::V2(i) => i
                .instantiate_cs(instance_name, false, false)
                .map(|i| Instance::V2(Box::new(i)))
                .with_context(|| what("fmi2Instantiate")),
            Import::V3(i) => i
                .instantiate_cs(instance_name, false, false, false, false, &[])
                .map(|i| Instance::V3(Box::new(i)))
                .with_context(|| what("fmi3InstantiateCoSimulation")),
        }
    }
}

impl Fmu {
    /// "`call` of <model> (<file>) failed", the context of a failed instantiation.
    fn failed(&self, call: &str) -> String {
        format!(
            "{call} of {} ({}) failed",
            self.model_identifier,
            self.path.display()
        )
    }

    /// A new Model Exchange instance (logging off, as [`Fmu::instantiate`]).
    pub fn instantiate_me(&self, instance_name: &str) -> Result<MeInstance> {
        let what = |call: &str| self.failed(call);
        match &self.import {
            Import::V2(i) => i
                .instantiate_me(instance_name, false, false)
                .map(|i| MeInstance::V2(Box::new(i)))
                .with_context(|| what("fmi2Instantiate")),
            Import::V3(i) => i
                .instantiate_me(instance_name, false, false)
                .map(|i| MeInstance::V3(Box::new(i)))
                .with_context(|| what("fmi3InstantiateModelExchange")),
        }
    }
}

/// The `fmiVersion` attribute of the archive's modelDescription.xml (None when it cannot be
/// read: the importer then says what is wrong with the archive).
fn declared_version(path: &Path) -> Option<String> {
    let mut archive = zip::ZipArchive::new(std::fs::File::open(path).ok()?).ok()?;
    let mut text = String::new();
    std::io::Read::read_to_string(
        &mut archive.by_name("modelDescription.xml").ok()?,
        &mut text,
    )
    .ok()?;
    let rest = &text[text.find("fmiVersion")? + "fmiVersion".len()..];
    let rest = rest.trim_start().strip_prefix('=')?.trim_start();
    let quote = rest.chars().next().filter(|c| *c == '"' || *c == '\'')?;
    let value = &rest[1..];
    Some(value[..value.find(quote)?].to_owned())
}
