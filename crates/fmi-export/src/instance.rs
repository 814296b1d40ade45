//! One FMU instance: the model, its variables, its clock and its place in the state machine, and
//! the safe implementation of every FMI call. The `extern "C"` side ([`crate::ffi`]) only turns
//! raw pointers into references and slices.

use std::ffi::CStr;
use std::path::PathBuf;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::info::ModelInfo;
use crate::logger::{EvalError, Logger, Reject};
use crate::state::{Call, Interface, State};
use crate::types::Fmi2Status;
use crate::variables::{Variables, check_set};

/// What a model implements to become an FMU. Everything else (the C API, the state machine,
/// variable access, time keeping, FMU state) is the layer's.
pub trait Model: Clone + Serialize + DeserializeOwned + 'static {
    /// Version of the model's serialized layout; bump it when the fields change so that old
    /// blobs are refused instead of misread.
    const STATE_VERSION: u32 = 1;

    /// The variable table generated from the model description.
    fn info() -> &'static ModelInfo;

    /// A model at its start values (`fmi2Instantiate`, `fmi2Reset`).
    fn new() -> Self;

    /// Computes the outputs at the start time `t` from the current inputs and parameters,
    /// for reads in Initialization Mode. Must leave `self` unchanged.
    fn calculate_outputs(
        &mut self,
        vars: &mut Variables,
        t: f64,
        log: &mut Logger,
    ) -> Result<(), Reject>;

    /// `fmi2ExitInitializationMode`: validates the parameters and computes the outputs at the
    /// start time `t`.
    fn exit_initialization(
        &mut self,
        vars: &mut Variables,
        t: f64,
        log: &mut Logger,
    ) -> Result<(), Reject>;

    /// Checks a state decoded by `fmi2DeSerializeFMUstate` before it is accepted. The blob's
    /// checksum catches accidents, not a crafted state whose parameters no initialization
    /// validated; a model whose fixed setup could be invalid says why here.
    fn check_restored(&self) -> Result<(), String> {
        Ok(())
    }

    /// Advances from `t` to `t + h` (h > 0, already checked). On `Err` neither `self` nor `vars`
    /// may have changed. Must not allocate.
    fn do_step(
        &mut self,
        vars: &mut Variables,
        t: f64,
        h: f64,
        log: &mut Logger,
    ) -> Result<(), Reject>;

    // ---- Model Exchange (FMI 2.0 chapter 3). The defaults fit a model without continuous
    // ---- states, event indicators or events. None of these may allocate; on `Err` neither
    // ---- `self` nor `vars` may have changed.

    /// `fmi2ExitInitializationMode` of a Model Exchange instance: like
    /// [`Model::exit_initialization`] unless a parameter means something only in
    /// Co-Simulation.
    fn exit_initialization_me(
        &mut self,
        vars: &mut Variables,
        t: f64,
        log: &mut Logger,
    ) -> Result<(), Reject> {
        self.exit_initialization(vars, t, log)
    }

    /// Model Exchange, Event and Continuous-Time Mode: brings the outputs up to date after the
    /// time, the continuous states (the state variables of [`ModelInfo::continuous_states`],
    /// which the layer stores in `vars`) or the inputs changed.
    fn update_outputs(
        &mut self,
        _vars: &mut Variables,
        _t: f64,
        _log: &mut Logger,
    ) -> Result<(), Reject> {
        Ok(())
    }

    /// `fmi2GetDerivatives`: writes the derivative variables of
    /// [`ModelInfo::continuous_states`] for time `t` and the states in `vars`. A point the model
    /// cannot evaluate is an [`EvalError::Discard`].
    fn derivatives(
        &mut self,
        _vars: &mut Variables,
        _t: f64,
        _log: &mut Logger,
    ) -> Result<(), EvalError> {
        Ok(())
    }

    /// `fmi2GetEventIndicators`: `z` has [`ModelInfo::event_indicators`] elements.
    fn event_indicators(
        &mut self,
        _vars: &Variables,
        _t: f64,
        _z: &mut [f64],
        _log: &mut Logger,
    ) -> Result<(), EvalError> {
        Ok(())
    }

    /// `fmi2NewDiscreteStates` at time `t`: updates the discrete states and outputs and says
    /// when the next time event is. The importer may call it more than once at one instant
    /// and enter Event Mode at instants that are not the model's own events: a model must
    /// update at most once per own event.
    fn update_discrete_states(
        &mut self,
        _vars: &mut Variables,
        _t: f64,
        _log: &mut Logger,
    ) -> Result<EventUpdate, Reject> {
        Ok(EventUpdate::default())
    }
}

/// What a model's [`Model::update_discrete_states`] reports; the layer fills `fmi2EventInfo`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EventUpdate {
    /// The next time event (strictly after now), if any.
    pub next_event_time: Option<f64>,
    /// Whether a continuous state jumped (`valuesOfContinuousStatesChanged`).
    pub states_changed: bool,
}

/// Experiment time as set by `fmi2SetupExperiment` and advanced by `fmi2DoStep`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    pub start: f64,
    pub stop: Option<f64>,
    pub now: f64,
    pub experiment_set: bool,
}

impl Clock {
    fn new() -> Self {
        Clock {
            start: 0.0,
            stop: None,
            now: 0.0,
            experiment_set: false,
        }
    }

    /// How far a communication point may be from the expected one and still continue it:
    /// masters compute `t_n = n·h` or use integer nanoseconds, so the points drift from the
    /// summed steps by a few ulps of t.
    pub fn tolerance(at: f64) -> f64 {
        1e-9 * at.abs().max(1.0)
    }
}

/// Everything an FMU state captures.
#[derive(Debug, Serialize, Deserialize)]
#[serde(bound = "M: Model")]
pub struct Core<M: Model> {
    pub state: State,
    pub model: M,
    pub vars: Variables,
    pub clock: Clock,
    /// Inputs or parameters changed since the outputs were last computed (Initialization Mode).
    pub outputs_dirty: bool,
}

impl<M: Model> Clone for Core<M> {
    fn clone(&self) -> Self {
        Core {
            state: self.state,
            model: self.model.clone(),
            vars: self.vars.clone(),
            clock: self.clock,
            outputs_dirty: self.outputs_dirty,
        }
    }

    fn clone_from(&mut self, source: &Self) {
        self.state = source.state;
        self.model.clone_from(&source.model);
        self.vars.clone_from(&source.vars);
        self.clock = source.clock;
        self.outputs_dirty = source.outputs_dirty;
    }
}

impl<M: Model> Core<M> {
    fn fresh() -> Self {
        Core {
            state: State::Instantiated,
            model: M::new(),
            vars: Variables::at_start(M::info()),
            clock: Clock::new(),
            outputs_dirty: true,
        }
    }
}

/// Marks memory that holds an [`Instance`] or a [`Snapshot`], so a pointer from another FMU or
/// a freed one is refused where it can be detected.
const INSTANCE_TAG: u64 = 0x464d_4932_494e_5354;
const SNAPSHOT_TAG: u64 = 0x464d_4932_5354_4154;

/// An FMU state returned by `fmi2GetFMUstate`.
pub struct Snapshot<M: Model> {
    tag: u64,
    guid: &'static str,
    core: Core<M>,
}

impl<M: Model> Snapshot<M> {
    /// Whether this memory really is a snapshot of this model.
    pub fn is_valid(&self) -> bool {
        self.tag == SNAPSHOT_TAG && std::ptr::eq(self.guid, M::info().guid)
    }

    /// The captured core (for tests that compare states).
    pub fn core(&self) -> &Core<M> {
        &self.core
    }

    pub(crate) fn invalidate(&mut self) {
        self.tag = 0;
    }
}

/// One instance created by `fmi2Instantiate`.
pub struct Instance<M: Model> {
    tag: u64,
    /// Fixed at instantiation; not part of the FMU state, which is refused by an instance of
    /// the other interface.
    pub interface: Interface,
    pub core: Core<M>,
    pub logger: Logger,
    /// Local folder of the unzipped `resources/`, if the importer gave a usable one.
    pub resources: Option<PathBuf>,
}

const BLOB_MAGIC: &[u8; 8] = b"FMI2CORE";
/// 2: Model Exchange (Event and Continuous-Time Mode in the state machine).
const BLOB_FORMAT: u32 = 2;

impl<M: Model> Instance<M> {
    /// A new instance in the `Instantiated` state.
    pub fn new(logger: Logger, resources: Option<PathBuf>, interface: Interface) -> Self {
        Instance {
            tag: INSTANCE_TAG,
            interface,
            core: Core::fresh(),
            logger,
            resources,
        }
    }

    /// Whether this memory really is a live instance.
    pub fn is_valid(&self) -> bool {
        self.tag == INSTANCE_TAG
    }

    pub(crate) fn invalidate(&mut self) {
        self.tag = 0;
    }

    /// Refuses a call the state table does not allow here.
    pub fn check_state(&mut self, call: Call) -> Result<(), Reject> {
        if call.allowed(self.interface, self.core.state) {
            Ok(())
        } else if let Some(other) = call.interface().filter(|i| *i != self.interface) {
            Err(self.logger.error(format_args!(
                "{}: illegal call sequence: a {other:?} function, but this instance was instantiated for {:?}",
                call.name(),
                self.interface
            )))
        } else {
            let state = self.core.state;
            Err(self.logger.error(format_args!(
                "{}: illegal call sequence: not allowed in state {state:?}",
                call.name()
            )))
        }
    }

    /// Puts the instance into the state a failed call leaves it in.
    pub fn enter_failure(&mut self, status: Fmi2Status) {
        match status {
            Fmi2Status::Fatal => self.core.state = State::Fatal,
            Fmi2Status::Error if self.core.state != State::Fatal => self.core.state = State::Error,
            _ => {}
        }
    }

    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<(), Reject> {
        if !start.is_finite() {
            return Err(self.logger.error(format_args!(
                "fmi2SetupExperiment: startTime {start} is not finite"
            )));
        }
        if let Some(stop) = stop
            && !(stop.is_finite() && stop >= start)
        {
            return Err(self.logger.error(format_args!(
                "fmi2SetupExperiment: stopTime {stop} must be finite and not before startTime {start}"
            )));
        }
        if let Some(tol) = tolerance {
            self.logger.event(format_args!(
                "fmi2SetupExperiment: tolerance {tol} noted; this FMU's accuracy is set by its own parameters"
            ));
        }
        self.core.clock = Clock {
            start,
            stop,
            now: start,
            experiment_set: true,
        };
        Ok(())
    }

    pub fn enter_initialization_mode(&mut self) -> Result<(), Reject> {
        if !self.core.clock.experiment_set {
            return Err(self.logger.error(format_args!(
                "fmi2EnterInitializationMode: fmi2SetupExperiment must be called first"
            )));
        }
        self.core.state = State::InitializationMode;
        self.core.outputs_dirty = true;
        Ok(())
    }

    pub fn exit_initialization_mode(&mut self) -> Result<(), Reject> {
        let core = &mut self.core;
        let t = core.clock.now;
        match self.interface {
            Interface::CoSimulation => {
                core.model
                    .exit_initialization(&mut core.vars, t, &mut self.logger)?;
                core.state = State::StepComplete;
                self.logger
                    .event(format_args!("initialized at t = {t} s; ready to step"));
            }
            Interface::ModelExchange => {
                core.model
                    .exit_initialization_me(&mut core.vars, t, &mut self.logger)?;
                core.state = State::EventMode;
                self.logger.event(format_args!(
                    "initialized at t = {t} s; in Event Mode (Model Exchange)"
                ));
            }
        }
        core.outputs_dirty = false;
        Ok(())
    }

    pub fn terminate(&mut self) -> Result<(), Reject> {
        self.core.state = State::Terminated;
        Ok(())
    }

    pub fn reset(&mut self) -> Result<(), Reject> {
        self.core = Core::fresh();
        self.logger
            .event(format_args!("fmi2Reset: back to start values"));
        Ok(())
    }

    fn refresh_outputs(&mut self) -> Result<(), Reject> {
        if !self.core.outputs_dirty {
            return Ok(());
        }
        let core = &mut self.core;
        let t = core.clock.now;
        match core.state {
            State::InitializationMode => {
                core.model
                    .calculate_outputs(&mut core.vars, t, &mut self.logger)?;
            }
            State::EventMode | State::ContinuousTimeMode => {
                core.model
                    .update_outputs(&mut core.vars, t, &mut self.logger)?;
            }
            _ => return Ok(()),
        }
        core.outputs_dirty = false;
        Ok(())
    }

    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), Reject> {
        self.read("fmi2GetReal", Variables::reals, vrs, out, |v| v)
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), Reject> {
        self.read("fmi2GetInteger", Variables::integers, vrs, out, |v| v)
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), Reject> {
        self.read("fmi2GetBoolean", Variables::booleans, vrs, out, i32::from)
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), Reject> {
        let info = M::info().reals;
        self.write(
            "fmi2SetReal",
            info,
            Variables::reals_mut,
            vrs,
            values,
            |v| v,
        )
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), Reject> {
        let info = M::info().integers;
        self.write(
            "fmi2SetInteger",
            info,
            Variables::integers_mut,
            vrs,
            values,
            |v| v,
        )
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), Reject> {
        let info = M::info().booleans;
        self.write(
            "fmi2SetBoolean",
            info,
            Variables::booleans_mut,
            vrs,
            values,
            |v| v != 0,
        )
    }

    /// The get functions: unknown references are refused before the outputs are refreshed, so
    /// a refused call changes nothing.
    fn read<T: Copy, O>(
        &mut self,
        call: &str,
        select: fn(&Variables) -> &[T],
        vrs: &[u32],
        out: &mut [O],
        convert: impl Fn(T) -> O,
    ) -> Result<(), Reject> {
        let len = select(&self.core.vars).len();
        if let Some(vr) = vrs.iter().find(|vr| **vr as usize >= len) {
            return Err(self.logger.error(format_args!(
                "{call}: unknown value reference {vr} (this FMU has {len} of this type)"
            )));
        }
        self.refresh_outputs()?;
        let store = select(&self.core.vars);
        for (vr, o) in vrs.iter().zip(out.iter_mut()) {
            *o = convert(store[*vr as usize]);
        }
        Ok(())
    }

    /// The set functions: every reference is checked before anything is written, so a refused
    /// call changes nothing.
    fn write<T, I: Copy, V>(
        &mut self,
        call: &str,
        info: &[crate::info::VariableInfo<T>],
        select: fn(&mut Variables) -> &mut [V],
        vrs: &[u32],
        values: &[I],
        convert: impl Fn(I) -> V,
    ) -> Result<(), Reject> {
        check_all_settable(&mut self.logger, call, info, self.core.state, vrs)?;
        let store = select(&mut self.core.vars);
        for (vr, v) in vrs.iter().zip(values) {
            store[*vr as usize] = convert(*v);
        }
        self.core.outputs_dirty = true;
        Ok(())
    }

    /// This layer declares no String variables, so every reference is unknown.
    pub fn string_variable(&mut self, call: Call, vrs: &[u32]) -> Result<(), Reject> {
        match vrs.first() {
            None => Ok(()),
            Some(vr) => Err(self.logger.error(format_args!(
                "{}: unknown value reference {vr}: this FMU has no String variables",
                call.name()
            ))),
        }
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), Reject> {
        // `{:?}` keeps huge or tiny values short (1e300, not 301 digits).
        if !(h > 0.0 && h.is_finite()) {
            return Err(self.logger.error(format_args!(
                "fmi2DoStep: communicationStepSize must be positive and finite, got {h:?}"
            )));
        }
        let clock = self.core.clock;
        if !t.is_finite() || (t - clock.now).abs() > Clock::tolerance(clock.now) {
            return Err(self.logger.error(format_args!(
                "fmi2DoStep: currentCommunicationPoint {t:?} does not continue the last step, which ended at {:?} s",
                clock.now
            )));
        }
        let end = t + h;
        if end <= t || !end.is_finite() {
            return Err(self.logger.error(format_args!(
                "fmi2DoStep: a step of {h:?} s from t = {t:?} s does not advance time in double precision"
            )));
        }
        if let Some(stop) = clock.stop
            && end > stop + Clock::tolerance(stop)
        {
            return Err(self.logger.error(format_args!(
                "fmi2DoStep: the step from {t:?} s to {end:?} s ends after stopTime {stop:?} s"
            )));
        }
        let core = &mut self.core;
        core.model.do_step(&mut core.vars, t, h, &mut self.logger)?;
        // Re-synchronise on the master's time instead of summing steps (FMI 2.0 §4.2.2).
        core.clock.now = end;
        Ok(())
    }

    // ---- Model Exchange ----

    pub fn enter_event_mode(&mut self) -> Result<(), Reject> {
        self.core.state = State::EventMode;
        Ok(())
    }

    pub fn enter_continuous_time_mode(&mut self) -> Result<(), Reject> {
        self.core.state = State::ContinuousTimeMode;
        Ok(())
    }

    /// `fmi2NewDiscreteStates`: the model's update at the current time.
    pub fn new_discrete_states(&mut self) -> Result<EventUpdate, Reject> {
        let core = &mut self.core;
        let t = core.clock.now;
        let update = core
            .model
            .update_discrete_states(&mut core.vars, t, &mut self.logger)?;
        if let Some(next) = update
            .next_event_time
            .filter(|n| !(n.is_finite() && *n > t))
        {
            // A model bug, not the importer's; reported instead of announced.
            return Err(self.logger.error(format_args!(
                "fmi2NewDiscreteStates at t = {t:?} s: the model announced its next event at {next:?} s, which is not after now"
            )));
        }
        core.outputs_dirty = true;
        Ok(update)
    }

    /// `fmi2SetTime`. Any finite time: solvers evaluate trial points on both sides of the
    /// last accepted one, and past stopTime (CVODE overshoots and interpolates back).
    pub fn set_time(&mut self, t: f64) -> Result<(), Reject> {
        if !t.is_finite() {
            return Err(self
                .logger
                .error(format_args!("fmi2SetTime: time {t:?} is not finite")));
        }
        self.core.clock.now = t;
        self.core.outputs_dirty = true;
        Ok(())
    }

    /// Refuses an array whose length is not the model's number of states (or indicators).
    fn check_count(
        &mut self,
        call: Call,
        what: &str,
        n: usize,
        declared: usize,
    ) -> Result<(), Reject> {
        if n == declared {
            Ok(())
        } else {
            Err(self.logger.error(format_args!(
                "{}: {what} = {n}, but this FMU has {declared}",
                call.name()
            )))
        }
    }

    /// `fmi2SetContinuousStates`: stored in the state variables; any finite values are
    /// accepted (whether the model can evaluate them is `fmi2GetDerivatives`' question).
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), Reject> {
        let states = M::info().continuous_states;
        self.check_count(Call::SetContinuousStates, "nx", x.len(), states.len())?;
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            let name = M::info().reals[states[i].state.0 as usize].name;
            return Err(self.logger.error(format_args!(
                "fmi2SetContinuousStates: {name} = {:?} is not finite; nothing was changed",
                x[i]
            )));
        }
        for (s, v) in states.iter().zip(x) {
            self.core.vars.set_real(s.state, *v);
        }
        self.core.outputs_dirty = true;
        Ok(())
    }

    /// `fmi2GetContinuousStates`.
    pub fn get_continuous_states(&mut self, out: &mut [f64]) -> Result<(), Reject> {
        let states = M::info().continuous_states;
        self.check_count(Call::GetContinuousStates, "nx", out.len(), states.len())?;
        self.refresh_outputs()?;
        for (s, o) in states.iter().zip(out) {
            *o = self.core.vars.real(s.state);
        }
        Ok(())
    }

    /// `fmi2GetNominalsOfContinuousStates`: the XML's `nominal` of each state.
    pub fn get_nominals(&mut self, out: &mut [f64]) -> Result<(), Reject> {
        let states = M::info().continuous_states;
        self.check_count(
            Call::GetNominalsOfContinuousStates,
            "nx",
            out.len(),
            states.len(),
        )?;
        for (s, o) in states.iter().zip(out) {
            *o = s.nominal;
        }
        Ok(())
    }

    /// `fmi2GetDerivatives`: the model may discard a point it cannot evaluate.
    pub fn get_derivatives(&mut self, out: &mut [f64]) -> Result<(), Reject> {
        let states = M::info().continuous_states;
        self.check_count(Call::GetDerivatives, "nx", out.len(), states.len())?;
        let core = &mut self.core;
        let t = core.clock.now;
        core.model
            .derivatives(&mut core.vars, t, &mut self.logger)
            .map_err(EvalError::into_reject)?;
        for (s, o) in states.iter().zip(out) {
            *o = core.vars.real(s.derivative);
        }
        Ok(())
    }

    /// `fmi2GetEventIndicators`.
    pub fn get_event_indicators(&mut self, out: &mut [f64]) -> Result<(), Reject> {
        let n = M::info().event_indicators;
        self.check_count(Call::GetEventIndicators, "ni", out.len(), n)?;
        let core = &mut self.core;
        let t = core.clock.now;
        core.model
            .event_indicators(&core.vars, t, out, &mut self.logger)
            .map_err(EvalError::into_reject)
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn last_successful_time(&self) -> f64 {
        self.core.clock.now
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[&CStr]) -> Result<(), Reject> {
        if categories.is_empty() {
            self.logger.set_all(on);
            return Ok(());
        }
        let mut indices = [0usize; 32];
        if categories.len() > indices.len() {
            return Err(self.logger.error(format_args!(
                "fmi2SetDebugLogging: {} categories given, this FMU declares {}",
                categories.len(),
                M::info().log_categories.len()
            )));
        }
        for (slot, name) in indices.iter_mut().zip(categories) {
            match self.logger.category_index(name) {
                Some(i) => *slot = i,
                None => {
                    return Err(self.logger.error(format_args!(
                        "fmi2SetDebugLogging: unknown log category {:?}; declared: {}",
                        name.to_string_lossy(),
                        M::info().log_categories.join(", ")
                    )));
                }
            }
        }
        for i in &indices[..categories.len()] {
            self.logger.set_enabled(*i, on);
        }
        Ok(())
    }

    /// `fmi2GetFMUstate`: a new snapshot, or the given one overwritten in place.
    pub fn get_state(
        &mut self,
        reuse: Option<&mut Snapshot<M>>,
    ) -> Result<Option<Box<Snapshot<M>>>, Reject> {
        match reuse {
            Some(s) => {
                if !s.is_valid() {
                    return Err(self.logger.error(format_args!(
                        "fmi2GetFMUstate: the state to overwrite was not made by this FMU or was freed"
                    )));
                }
                s.core.clone_from(&self.core);
                Ok(None)
            }
            None => Ok(Some(Box::new(Snapshot {
                tag: SNAPSHOT_TAG,
                guid: M::info().guid,
                core: self.core.clone(),
            }))),
        }
    }

    /// `fmi2SetFMUstate`: restores everything, including the state-machine state.
    pub fn set_state(&mut self, s: &Snapshot<M>) -> Result<(), Reject> {
        if !s.is_valid() {
            return Err(self.logger.error(format_args!(
                "fmi2SetFMUstate: the state was not made by this FMU or was freed"
            )));
        }
        if !self.interface.states().contains(&s.core.state) {
            return Err(self.logger.error(format_args!(
                "fmi2SetFMUstate: the state is in {:?}, which an instance for {:?} cannot be in (it was taken from an instance of the other interface)",
                s.core.state, self.interface
            )));
        }
        self.core.clone_from(&s.core);
        Ok(())
    }

    /// The serialized form of a snapshot: magic, format and model versions, GUID, payload
    /// length, payload, checksum.
    pub fn serialize_state(&mut self, s: &Snapshot<M>) -> Result<Vec<u8>, Reject> {
        if !s.is_valid() {
            return Err(self.logger.error(format_args!(
                "fmi2SerializeFMUstate: the state was not made by this FMU or was freed"
            )));
        }
        let payload = match postcard::to_allocvec(&s.core) {
            Ok(p) => p,
            Err(e) => {
                return Err(self.logger.error(format_args!(
                    "fmi2SerializeFMUstate: cannot encode the state: {e}"
                )));
            }
        };
        let guid = M::info().guid.as_bytes();
        let mut blob = Vec::with_capacity(payload.len() + guid.len() + 40);
        blob.extend_from_slice(BLOB_MAGIC);
        blob.extend_from_slice(&BLOB_FORMAT.to_le_bytes());
        blob.extend_from_slice(&M::STATE_VERSION.to_le_bytes());
        blob.extend_from_slice(&(guid.len() as u32).to_le_bytes());
        blob.extend_from_slice(guid);
        blob.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        blob.extend_from_slice(&payload);
        let sum = fnv1a(&blob);
        blob.extend_from_slice(&sum.to_le_bytes());
        Ok(blob)
    }

    /// Parses and validates a serialized state; nothing is changed if any check fails.
    pub fn deserialize_state(&mut self, blob: &[u8]) -> Result<Core<M>, Reject> {
        let core = decode_blob::<M>(blob).map_err(|why| {
            self.logger
                .error(format_args!("fmi2DeSerializeFMUstate: {why}"))
        })?;
        core.model.check_restored().map_err(|why| {
            self.logger.error(format_args!(
                "fmi2DeSerializeFMUstate: the state is not one this FMU can be in: {why}"
            ))
        })?;
        Ok(core)
    }

    /// Wraps a decoded core as a snapshot, reusing `reuse` if given.
    pub fn snapshot_from(
        &mut self,
        core: Core<M>,
        reuse: Option<&mut Snapshot<M>>,
    ) -> Result<Option<Box<Snapshot<M>>>, Reject> {
        match reuse {
            Some(s) => {
                if !s.is_valid() {
                    return Err(self.logger.error(format_args!(
                        "fmi2DeSerializeFMUstate: the state to overwrite was not made by this FMU or was freed"
                    )));
                }
                s.core = core;
                Ok(None)
            }
            None => Ok(Some(Box::new(Snapshot {
                tag: SNAPSHOT_TAG,
                guid: M::info().guid,
                core,
            }))),
        }
    }
}

fn decode_blob<M: Model>(blob: &[u8]) -> Result<Core<M>, &'static str> {
    let mut r = Reader { data: blob };
    if blob.len() < 8 + 4 + 4 + 4 + 8 + 8 {
        return Err("the buffer is too short to be a state of this FMU");
    }
    let body = &blob[..blob.len() - 8];
    let sum = u64::from_le_bytes(blob[blob.len() - 8..].try_into().map_err(|_| "truncated")?);
    if r.take(8)? != BLOB_MAGIC {
        return Err("the buffer is not a serialized state of this FMU (bad magic)");
    }
    if fnv1a(body) != sum {
        return Err("the checksum does not match: the buffer was changed or cut");
    }
    if r.u32()? != BLOB_FORMAT {
        return Err("the state was written by another version of the FMI layer");
    }
    if r.u32()? != M::STATE_VERSION {
        return Err("the state was written by another version of this model");
    }
    let guid_len = r.u32()? as usize;
    if r.take(guid_len)? != M::info().guid.as_bytes() {
        return Err("the state belongs to another FMU (GUID differs)");
    }
    let payload_len = usize::try_from(r.u64()?).map_err(|_| "payload length too large")?;
    let payload = r.take(payload_len)?;
    if r.data.len() != 8 {
        return Err("the buffer has trailing bytes");
    }
    let core: Core<M> =
        postcard::from_bytes(payload).map_err(|_| "the payload cannot be decoded")?;
    if !core.vars.fits(M::info()) {
        return Err("the variable table does not match this FMU");
    }
    Ok(core)
}

struct Reader<'a> {
    data: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], &'static str> {
        if n > self.data.len() {
            return Err("the buffer ends early");
        }
        let (head, tail) = self.data.split_at(n);
        self.data = tail;
        Ok(head)
    }
    fn u32(&mut self) -> Result<u32, &'static str> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&mut self) -> Result<u64, &'static str> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
}

/// 64-bit FNV-1a, the checksum that ends a serialized FMU state: detects a cut or altered blob;
/// not a security measure. Public so that a test can alter a blob and fix the checksum up.
pub fn fnv1a(data: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in data {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Checks every reference before anything is written.
fn check_all_settable<T>(
    log: &mut Logger,
    call: &str,
    info: &[crate::info::VariableInfo<T>],
    state: State,
    vrs: &[u32],
) -> Result<(), Reject> {
    for vr in vrs {
        let Some(v) = info.get(*vr as usize) else {
            return Err(log.error(format_args!(
                "{call}: unknown value reference {vr} (this FMU has {} of this type)",
                info.len()
            )));
        };
        if let Err(why) = check_set(v, state) {
            return Err(log.error(format_args!(
                "{call}: cannot set {:?} ({:?}, {:?}) in state {state:?}: {why}",
                v.name, v.causality, v.variability
            )));
        }
    }
    Ok(())
}
