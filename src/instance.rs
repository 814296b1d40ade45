//! A Co-Simulation instance of either FMI version behind the calls the master makes
//! ([`crate::cosim`]): initialize with a stop time, set and get Reals, set a typed value, step,
//! terminate. A failed call is a [`CallError`] that names the function of the instance's
//! version (`fmi2DoStep`, `fmi3DoStep`) and the status it returned, so messages read as the
//! standard of the FMU that failed. No call allocates except on the error path.

use fmi::EventFlags;
use fmi::fmi2::Fmi2Error;
use fmi::fmi2::instance::{
    CoSimulation as _, Common as _, InstanceCS as Instance2, InstanceME as Instance2Me,
};
use fmi::fmi3::instance::{InstanceCS as Instance3, InstanceME as Instance3Me};
use fmi::fmi3::{CoSimulation as _, Common as _, Fmi3Error, GetSet as _};
use fmi::traits::FmiModelExchange;

use crate::fmu::{FmiVersion, Value, VarInfo};

/// A Co-Simulation instance of an FMI 2.0 or an FMI 3.0 FMU (boxed: the importers' instance
/// types are large and of different sizes, and one box per instantiation costs nothing).
pub enum Instance {
    /// An FMI 2.0 instance.
    V2(Box<Instance2>),
    /// An FMI 3.0 instance (no Event Mode: after Initialization Mode it is in Step Mode).
    V3(Box<Instance3>),
}

/// A call of the master that did not return OK or Warning.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CallError {
    /// The FMI function, as the instance's standard names it.
    pub call: &'static str,
    /// What it returned (`returned fmi2Error`, `returned fmi3Discard`, or what a step
    /// that returned OK asked for).
    pub status: String,
}

/// The master's calls, by the name each version gives them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Call {
    /// fmi2SetupExperiment (FMI 3.0 has none: its arguments go to EnterInitializationMode).
    SetupExperiment,
    /// fmi2/3EnterInitializationMode.
    EnterInitializationMode,
    /// fmi2/3ExitInitializationMode.
    ExitInitializationMode,
    /// fmi2GetReal, fmi3GetFloat64.
    GetReal,
    /// fmi2SetReal, fmi3SetFloat64.
    SetReal,
    /// fmi2DoStep, fmi3DoStep.
    DoStep,
    /// fmi2/3Terminate.
    Terminate,
    /// fmi2/3EnterEventMode (Model Exchange).
    EnterEventMode,
    /// fmi2NewDiscreteStates, fmi3UpdateDiscreteStates.
    UpdateDiscreteStates,
    /// fmi2/3EnterContinuousTimeMode.
    EnterContinuousTimeMode,
    /// fmi2/3CompletedIntegratorStep.
    CompletedIntegratorStep,
    /// fmi2/3SetTime.
    SetTime,
    /// fmi2/3SetContinuousStates.
    SetContinuousStates,
    /// fmi2/3GetContinuousStates.
    GetContinuousStates,
    /// fmi2GetDerivatives, fmi3GetContinuousStateDerivatives.
    GetDerivatives,
}

impl Call {
    /// The function's name in `version`.
    pub fn name(self, version: FmiVersion) -> &'static str {
        use FmiVersion::{V2, V3};
        match (self, version) {
            (Call::SetupExperiment, V2) => "fmi2SetupExperiment",
            (Call::SetupExperiment, V3) => "fmi3EnterInitializationMode",
            (Call::EnterInitializationMode, V2) => "fmi2EnterInitializationMode",
            (Call::EnterInitializationMode, V3) => "fmi3EnterInitializationMode",
            (Call::ExitInitializationMode, V2) => "fmi2ExitInitializationMode",
            (Call::ExitInitializationMode, V3) => "fmi3ExitInitializationMode",
            (Call::GetReal, V2) => "fmi2GetReal",
            (Call::GetReal, V3) => "fmi3GetFloat64",
            (Call::SetReal, V2) => "fmi2SetReal",
            (Call::SetReal, V3) => "fmi3SetFloat64",
            (Call::DoStep, V2) => "fmi2DoStep",
            (Call::DoStep, V3) => "fmi3DoStep",
            (Call::Terminate, V2) => "fmi2Terminate",
            (Call::Terminate, V3) => "fmi3Terminate",
            (Call::EnterEventMode, V2) => "fmi2EnterEventMode",
            (Call::EnterEventMode, V3) => "fmi3EnterEventMode",
            (Call::UpdateDiscreteStates, V2) => "fmi2NewDiscreteStates",
            (Call::UpdateDiscreteStates, V3) => "fmi3UpdateDiscreteStates",
            (Call::EnterContinuousTimeMode, V2) => "fmi2EnterContinuousTimeMode",
            (Call::EnterContinuousTimeMode, V3) => "fmi3EnterContinuousTimeMode",
            (Call::CompletedIntegratorStep, V2) => "fmi2CompletedIntegratorStep",
            (Call::CompletedIntegratorStep, V3) => "fmi3CompletedIntegratorStep",
            (Call::SetTime, V2) => "fmi2SetTime",
            (Call::SetTime, V3) => "fmi3SetTime",
            (Call::SetContinuousStates, V2) => "fmi2SetContinuousStates",
            (Call::SetContinuousStates, V3) => "fmi3SetContinuousStates",
            (Call::GetContinuousStates, V2) => "fmi2GetContinuousStates",
            (Call::GetContinuousStates, V3) => "fmi3GetContinuousStates",
            (Call::GetDerivatives, V2) => "fmi2GetDerivatives",
            (Call::GetDerivatives, V3) => "fmi3GetContinuousStateDerivatives",
        }
    }
}

fn e2(call: Call) -> impl FnOnce(Fmi2Error) -> CallError {
    move |e| CallError {
        call: call.name(FmiVersion::V2),
        status: format!("returned fmi2{e}"),
    }
}

fn e3(call: Call) -> impl FnOnce(Fmi3Error) -> CallError {
    move |e| CallError {
        call: call.name(FmiVersion::V3),
        status: format!("returned fmi3{e}"),
    }
}

impl Instance {
    /// The version of the FMU this is an instance of.
    pub fn version(&self) -> FmiVersion {
        match self {
            Instance::V2(_) => FmiVersion::V2,
            Instance::V3(_) => FmiVersion::V3,
        }
    }

    /// Enters Initialization Mode at start time 0 with `stop_time` (2.0: fmi2SetupExperiment
    /// then fmi2EnterInitializationMode; 3.0: fmi3EnterInitializationMode with both).
    pub fn enter_initialization(&mut self, stop_time: Option<f64>) -> Result<(), CallError> {
        self.enter_initialization_at(None, 0.0, stop_time)
    }

    /// Enters Initialization Mode with an experiment's tolerance, start and stop time.
    pub fn enter_initialization_at(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop_time: Option<f64>,
    ) -> Result<(), CallError> {
        match self {
            Instance::V2(i) => {
                i.setup_experiment(tolerance, start, stop_time)
                    .map_err(e2(Call::SetupExperiment))?;
                i.enter_initialization_mode()
                    .map_err(e2(Call::EnterInitializationMode))?;
            }
            Instance::V3(i) => {
                i.enter_initialization_mode(tolerance, start, stop_time)
                    .map_err(e3(Call::EnterInitializationMode))?;
            }
        }
        Ok(())
    }

    /// Leaves Initialization Mode (3.0: into Step Mode).
    pub fn exit_initialization(&mut self) -> Result<(), CallError> {
        match self {
            Instance::V2(i) => i
                .exit_initialization_mode()
                .map(|_| ())
                .map_err(e2(Call::ExitInitializationMode)),
            Instance::V3(i) => i
                .exit_initialization_mode()
                .map(|_| ())
                .map_err(e3(Call::ExitInitializationMode)),
        }
    }

    /// Steps from `t` over `h`. A 3.0 step that returns OK but asks to terminate, returns
    /// early or needs Event Mode (which this master did not ask for) is an error too.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), CallError> {
        match self {
            Instance::V2(i) => i.do_step(t, h, true).map(|_| ()).map_err(e2(Call::DoStep)),
            Instance::V3(i) => {
                let (mut event, mut terminate, mut early) = (false, false, false);
                let mut last = t;
                i.do_step(
                    t,
                    h,
                    true,
                    &mut event,
                    &mut terminate,
                    &mut early,
                    &mut last,
                )
                .map_err(e3(Call::DoStep))?;
                let asked = if terminate {
                    Some("terminateSimulation")
                } else if early {
                    Some("earlyReturn")
                } else if event {
                    Some("eventHandlingNeeded")
                } else {
                    None
                };
                match asked {
                    None => Ok(()),
                    Some(flag) => Err(CallError {
                        call: Call::DoStep.name(FmiVersion::V3),
                        status: format!(
                            "returned fmi3OK with {flag} = true (lastSuccessfulTime {last})"
                        ),
                    }),
                }
            }
        }
    }

    /// Terminates the instance.
    pub fn terminate(&mut self) -> Result<(), CallError> {
        match self {
            Instance::V2(i) => i.terminate().map(|_| ()).map_err(e2(Call::Terminate)),
            Instance::V3(i) => i.terminate().map(|_| ()).map_err(e3(Call::Terminate)),
        }
    }
}

/// The Real and typed-value calls both enums share: the importers' Co-Simulation and Model
/// Exchange instances of one version have the same get/set functions.
macro_rules! values_io {
    ($enum:ident) => {
        impl $enum {
            /// Reads the Real (3.0: Float64) variables `vrs` into `values`.
            pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<(), CallError> {
                match self {
                    $enum::V2(i) => i
                        .get_real(vrs, values)
                        .map(|_| ())
                        .map_err(e2(Call::GetReal)),
                    $enum::V3(i) => i
                        .get_float64(vrs, values)
                        .map(|_| ())
                        .map_err(e3(Call::GetReal)),
                }
            }

            /// Sets the Real (3.0: Float64) variables `vrs` to `values`.
            pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), CallError> {
                match self {
                    $enum::V2(i) => i
                        .set_real(vrs, values)
                        .map(|_| ())
                        .map_err(e2(Call::SetReal)),
                    $enum::V3(i) => i
                        .set_float64(vrs, values)
                        .map(|_| ())
                        .map_err(e3(Call::SetReal)),
                }
            }

            /// Sets `value` on `var` through the setter of its type; the error is the status.
            pub fn set_value(&mut self, var: &VarInfo, value: Value) -> Result<(), String> {
                let vr = [var.vr];
                match self {
                    $enum::V2(i) => match value {
                        Value::Real(v) => i.set_real(&vr, &[v]),
                        Value::Integer(v) => i.set_integer(&vr, &[v]),
                        Value::Boolean(v) => i.set_boolean(&vr, &[i32::from(v)]),
                    }
                    .map(|_| ())
                    .map_err(|e| format!("returned fmi2{e}")),
                    $enum::V3(i) => match value {
                        Value::Real(v) => i.set_float64(&vr, &[v]),
                        Value::Integer(v) => i.set_int32(&vr, &[v]),
                        Value::Boolean(v) => i.set_boolean(&vr, &[v]),
                    }
                    .map(|_| ())
                    .map_err(|e| format!("returned fmi3{e}")),
                }
            }
        }
    };
}

values_io!(Instance);
values_io!(MeInstance);

/// A Model Exchange instance of an FMI 2.0 or an FMI 3.0 FMU, with the calls of an
/// importer that integrates its states ([`crate::verify`]).
pub enum MeInstance {
    /// An FMI 2.0 instance.
    V2(Box<Instance2Me>),
    /// An FMI 3.0 instance.
    V3(Box<Instance3Me>),
}

/// Runs the same generic Model Exchange call on either version's instance, mapping its error
/// to a [`CallError`] named after that version's function.
macro_rules! me_call {
    ($self:expr, $call:expr, |$i:ident| $body:expr) => {
        match $self {
            MeInstance::V2($i) => $body.map_err(e2($call)),
            MeInstance::V3($i) => $body.map_err(e3($call)),
        }
    };
}

impl MeInstance {
    /// Enters Initialization Mode with an experiment's tolerance, start and stop time.
    pub fn enter_initialization_at(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop_time: Option<f64>,
    ) -> Result<(), CallError> {
        me_call!(self, Call::EnterInitializationMode, |i| {
            fmi::traits::FmiInstance::enter_initialization_mode(
                &mut **i, tolerance, start, stop_time,
            )
            .map(|_| ())
        })
    }

    /// Leaves Initialization Mode (into Event Mode).
    pub fn exit_initialization(&mut self) -> Result<(), CallError> {
        me_call!(self, Call::ExitInitializationMode, |i| {
            fmi::traits::FmiInstance::exit_initialization_mode(&mut **i).map(|_| ())
        })
    }

    /// Enters Event Mode.
    pub fn enter_event_mode(&mut self) -> Result<(), CallError> {
        me_call!(self, Call::EnterEventMode, |i| {
            FmiModelExchange::enter_event_mode(&mut **i).map(|_| ())
        })
    }

    /// One event iteration (2.0: fmi2NewDiscreteStates); its flags go to `flags`.
    pub fn update_discrete_states(&mut self, flags: &mut EventFlags) -> Result<(), CallError> {
        me_call!(self, Call::UpdateDiscreteStates, |i| {
            FmiModelExchange::update_discrete_states(&mut **i, flags).map(|_| ())
        })
    }

    /// Enters Continuous-Time Mode.
    pub fn enter_continuous_time_mode(&mut self) -> Result<(), CallError> {
        me_call!(self, Call::EnterContinuousTimeMode, |i| i
            .enter_continuous_time_mode()
            .map(|_| ()))
    }

    /// Reports a completed integrator step; returns (enter event mode, terminate).
    pub fn completed_integrator_step(&mut self) -> Result<(bool, bool), CallError> {
        let (mut event, mut terminate) = (false, false);
        me_call!(self, Call::CompletedIntegratorStep, |i| i
            .completed_integrator_step(true, &mut event, &mut terminate)
            .map(|_| ()))?;
        Ok((event, terminate))
    }

    /// Sets the independent variable.
    pub fn set_time(&mut self, t: f64) -> Result<(), CallError> {
        me_call!(self, Call::SetTime, |i| i.set_time(t).map(|_| ()))
    }

    /// Sets the continuous states.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), CallError> {
        me_call!(self, Call::SetContinuousStates, |i| i
            .set_continuous_states(x)
            .map(|_| ()))
    }

    /// Reads the continuous states.
    pub fn get_continuous_states(&mut self, x: &mut [f64]) -> Result<(), CallError> {
        me_call!(self, Call::GetContinuousStates, |i| i
            .get_continuous_states(x)
            .map(|_| ()))
    }

    /// Reads the state derivatives.
    pub fn get_derivatives(&mut self, dx: &mut [f64]) -> Result<(), CallError> {
        me_call!(self, Call::GetDerivatives, |i| i
            .get_continuous_state_derivatives(dx)
            .map(|_| ()))
    }

    /// Terminates the instance.
    pub fn terminate(&mut self) -> Result<(), CallError> {
        me_call!(self, Call::Terminate, |i| {
            fmi::traits::FmiInstance::terminate(&mut **i).map(|_| ())
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::cosim::{FmiVersions, Master, Row};
    use crate::fmu::FmiVersion::{self, V2, V3};
    use crate::spec::{Options, RunRequest};

    fn master(controller: FmiVersion, plant: FmiVersion) -> Master {
        Master::load_as(
            &crate::controller_fmu_as(controller).unwrap(),
            &crate::plant_fmu_as(plant).unwrap(),
            FmiVersions { controller, plant },
        )
        .unwrap()
    }

    fn request(options: Options) -> RunRequest {
        RunRequest {
            scenario: Some("G2.2".into()),
            options,
            ..RunRequest::default()
        }
    }

    /// Every row of a G2.2 run (disturbance profile, observer, soft limits all active).
    fn rows(master: &Master, options: Options) -> Vec<[u64; 10]> {
        let cfg = request(options).spec().unwrap().resolve(master).unwrap();
        let mut out = Vec::new();
        master
            .run(&cfg, "", |r: &Row| out.push(r.values().map(f64::to_bits)))
            .unwrap();
        out
    }

    /// The 3.0 archives are the same model as the 2.0 ones behind another interface: the
    /// closed loop through either, and through both mixes, gives the same doubles at every
    /// communication point.
    #[test]
    fn every_mix_of_versions_gives_the_2_0_run_bit_for_bit() {
        let two = rows(&master(V2, V2), Options::default());
        assert_eq!(two.len(), 20_001);
        for (c, p) in [(V3, V3), (V2, V3), (V3, V2)] {
            let options = Options {
                controller_fmi: Some(c.number()),
                plant_fmi: Some(p.number()),
                ..Options::default()
            };
            let m = master(c, p);
            assert_eq!(
                m.versions(),
                FmiVersions {
                    controller: c,
                    plant: p
                }
            );
            assert!(rows(&m, options) == two, "controller {c}, plant {p}");
        }
    }

    /// `fmi` sets both versions and `controller_fmi` / `plant_fmi` override it; a run that
    /// asks for a version the loaded FMUs do not have is refused, and so is a version that
    /// does not exist.
    #[test]
    fn the_version_options_choose_and_are_checked() {
        let spec = |o: Options| request(o).spec().unwrap();
        let both = spec(Options {
            fmi: Some(3),
            plant_fmi: Some(2),
            ..Options::default()
        });
        assert_eq!(
            both.versions().unwrap(),
            FmiVersions {
                controller: V3,
                plant: V2
            }
        );
        assert_eq!(
            spec(Options::default()).versions().unwrap(),
            FmiVersions::default()
        );
        let e = spec(Options {
            fmi: Some(4),
            ..Options::default()
        })
        .versions()
        .unwrap_err();
        assert!(format!("{e:#}").contains("use 2 or 3"), "{e:#}");
        let e = both.resolve(&master(V2, V2)).unwrap_err().to_string();
        assert!(e.contains("controller as an FMI 3.0 FMU"), "{e}");
        // a 2.0 archive is not imported as 3.0 (nor the reverse), and the message says why
        let e = crate::fmu::Fmu::load_as(&crate::controller_fmu_as(V2).unwrap(), V3)
            .unwrap_err()
            .to_string();
        assert!(e.contains("as an FMI 3.0 FMU"), "{e}");
        assert!(crate::fmu::Fmu::load_as(&crate::controller_fmu_as(V3).unwrap(), V2).is_err());
    }
}
