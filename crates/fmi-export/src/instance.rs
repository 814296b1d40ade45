//! One FMU instance: the model, its variables, its clock and its place in the state machine, and
//! the safe implementation of every FMI call. The `extern "C"` side ([`crate::ffi`]) only turns
//! raw pointers into references and slices.

use std::ffi::{CStr, CString, c_int, c_void};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::info::ModelInfo;
use crate::logger::{EvalError, Logger, Reject};
use crate::state::{Call, Interface, State};
use crate::types::{Fmi2CallbackLogger, Fmi2Component, Fmi2FmuState, Fmi2Status};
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
    /// for reads in Initialization Mode (the model itself is set up only by
    /// [`Model::exit_initialization`]).
    fn calculate_outputs(
        &self,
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

    /// Checks the model part of a state before `fmi2DeSerializeFMUstate` accepts it or
    /// `fmi2SetFMUstate` restores it (the layer checks its own part, the clock included). The
    /// blob's checksum catches accidents, not a crafted state whose parameters no
    /// initialization validated; a model whose fixed setup could be invalid says why here.
    fn check_restored(&self) -> Result<(), String> {
        Ok(())
    }

    /// Advances from `t` to `t + h` (h > 0, already checked). A Co-Simulation step cannot be
    /// discarded: it fails only with fmi2Error or fmi2Fatal (a [`Reject`]), and the instance
    /// enters the Error or Fatal state. On `Err` neither `self` nor `vars` may have changed.
    /// Must not allocate.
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

    /// Whether the clock is one an instance in `state` can have (for a restored state).
    /// Before and during initialization the time is the start time; between Co-Simulation
    /// steps it lies within [startTime, stopTime] up to [`Clock::tolerance`]; Model Exchange
    /// (`fmi2SetTime`) may set any finite time, so the other states need only finite values.
    pub fn check(&self, state: State) -> Result<(), &'static str> {
        if !(self.start.is_finite() && self.now.is_finite()) {
            return Err("the times must be finite");
        }
        if let Some(stop) = self.stop
            && !(stop.is_finite() && stop >= self.start)
        {
            return Err("stopTime must be finite and not before startTime");
        }
        match state {
            State::Instantiated | State::InitializationMode if self.now != self.start => {
                Err("before initialization ends the time is the start time")
            }
            State::Instantiated | State::Error | State::Fatal => Ok(()),
            _ if !self.experiment_set => {
                Err("initialization is entered only after fmi2SetupExperiment")
            }
            State::StepComplete if self.now < self.start - Clock::tolerance(self.start) => {
                Err("the time is before startTime")
            }
            State::StepComplete
                if self
                    .stop
                    .is_some_and(|stop| self.now > stop + Clock::tolerance(stop)) =>
            {
                Err("the time is after stopTime")
            }
            _ => Ok(()),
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

/// The first bytes of every block the layer hands to the importer (an instance's
/// `fmi2Component`, an `fmi2FMUstate`): what kind of block it is and which model made it. A
/// handle is checked by reading only these 16 bytes, at offset 0 in every FMU built on this
/// layer, so a block of another FMU (whose layout differs) is refused before any of its
/// model-specific fields is read.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Header {
    /// [`INSTANCE_TAG`] or [`SNAPSHOT_TAG`] while the block is live, 0 once freed.
    tag: u64,
    /// The address of the model's [`ModelInfo`]: distinct for every model type in the process,
    /// including two FMUs that share this layer's code.
    model: usize,
}

const INSTANCE_TAG: u64 = 0x464d_4932_494e_5354;
const SNAPSHOT_TAG: u64 = 0x464d_4932_5354_4154;

impl Header {
    fn of<M: Model>(tag: u64) -> Self {
        Header {
            tag,
            model: std::ptr::from_ref(M::info()) as usize,
        }
    }

    /// Whether `p` points to a live block of kind `tag` made by model `M`.
    ///
    /// # Safety
    /// `p` must be null or point to at least 16 readable bytes (any block of any FMU on this
    /// layer has them; memory already freed cannot be detected).
    unsafe fn marks<M: Model>(p: *const c_void, tag: u64) -> bool {
        // SAFETY: 16 readable bytes by the caller's contract; unaligned in case an importer
        // passes a pointer that is not one of ours.
        !p.is_null() && unsafe { p.cast::<Header>().read_unaligned() } == Header::of::<M>(tag)
    }
}

/// An FMU state returned by `fmi2GetFMUstate` (a leaked box), [`Header`] first.
#[repr(C)]
pub struct Snapshot<M: Model> {
    header: Header,
    core: Core<M>,
}

impl<M: Model> Snapshot<M> {
    fn boxed(core: Core<M>) -> Box<Self> {
        Box::new(Snapshot {
            header: Header::of::<M>(SNAPSHOT_TAG),
            core,
        })
    }

    /// The snapshot behind an importer's `fmi2FMUstate`: `Ok(None)` for null, `Err(())` for
    /// memory whose header is not that of a live snapshot of this model.
    ///
    /// # Safety
    /// `p` must be null or point to a block of an FMU on this layer (see [`Header::marks`]); if
    /// it is a snapshot of `M`, nothing else may reference it for `'a`.
    pub(crate) unsafe fn from_handle<'a>(p: Fmi2FmuState) -> Result<Option<&'a mut Self>, ()> {
        // SAFETY: a non-null `p` is a block of this layer (caller contract), so its 16 header
        // bytes are readable.
        let ours = !p.is_null() && unsafe { Header::marks::<M>(p, SNAPSHOT_TAG) };
        if p.is_null() {
            Ok(None)
        } else if ours {
            // SAFETY: the header says this is a live Snapshot<M> made by `boxed`; exclusive by
            // the caller's contract.
            Ok(Some(unsafe { &mut *p.cast::<Self>() }))
        } else {
            Err(())
        }
    }

    /// Frees a snapshot returned by [`Snapshot::from_handle`].
    ///
    /// # Safety
    /// `s` must come from [`Snapshot::from_handle`] and not be used afterwards.
    pub(crate) unsafe fn free(s: &mut Self) {
        s.header.tag = 0;
        // SAFETY: every live snapshot is a leaked Box made by `boxed` (caller contract).
        drop(unsafe { Box::from_raw(std::ptr::from_mut(s)) });
    }

    /// The captured core (for tests that compare states).
    pub fn core(&self) -> &Core<M> {
        &self.core
    }

    /// Leaks the box as the importer's handle.
    pub(crate) fn into_handle(s: Box<Self>) -> Fmi2FmuState {
        Box::into_raw(s).cast()
    }
}

/// The re-entrancy guard of one instance, beside the instance in its block, so that a call
/// which arrives while another call of the same instance runs (from inside the importer's
/// logger callback, or from a second thread) is refused without forming a second reference to
/// the instance, and so without touching the logger's message buffer the first call's callback
/// may still be reading.
struct CallGuard {
    /// Set while a call runs; atomic so that two threads racing on one instance (an importer
    /// bug) are refused too instead of being a data race.
    busy: AtomicBool,
    /// Copies of the logger's callback, environment and instance name: the refusal is logged
    /// through them while the logger itself belongs to the call in progress.
    callback: Option<Fmi2CallbackLogger>,
    environment: *mut c_void,
    instance_name: CString,
}

/// Sent when a call is refused because another call of the same instance is in progress. A
/// constant, so that it cannot overwrite anything a callback is reading.
const NESTED_CALL: &CStr = c"refused with fmi2Error: another call of this instance is still in progress (the importer called it again from inside its logger callback, or from a second thread); the instance was not changed";

impl CallGuard {
    fn refuse_nested(&self) {
        let Some(callback) = self.callback else {
            return;
        };
        // SAFETY: the callback and environment are the importer's from fmi2Instantiate, valid
        // for the instance's lifetime; every string is NUL-terminated and outlives the call
        // (the message is a constant), and the message goes through "%s". `logStatusError` is
        // declared by every model description (`fmi-md` checks it). The logger's enabled
        // categories belong to the call in progress, so this refusal is always sent.
        unsafe {
            callback(
                self.environment,
                self.instance_name.as_ptr(),
                Fmi2Status::Error as c_int,
                c"logStatusError".as_ptr(),
                c"%s".as_ptr(),
                NESTED_CALL.as_ptr(),
            );
        }
    }
}

/// What an instance's `fmi2Component` points to (a leaked box): [`Header`] first, then the
/// re-entrancy guard, then the instance.
#[repr(C)]
struct InstanceBlock<M: Model> {
    header: Header,
    guard: CallGuard,
    instance: Instance<M>,
}

/// One call's exclusive access to an instance, given by [`Instance::enter`]; the guard is
/// released on drop.
pub struct Entry<'a, M: Model> {
    block: *mut InstanceBlock<M>,
    guard: &'a CallGuard,
}

impl<M: Model> Entry<'_, M> {
    /// The instance, for this call only.
    pub fn instance(&mut self) -> &mut Instance<M> {
        // SAFETY: `enter` checked the header and set `busy`, so this entry is the only path to
        // the instance until it drops; the reference covers the instance field only, not the
        // header or the guard that nested calls read.
        unsafe { &mut *std::ptr::addr_of_mut!((*self.block).instance) }
    }
}

impl<M: Model> Drop for Entry<'_, M> {
    fn drop(&mut self) {
        self.guard.busy.store(false, Ordering::Release);
    }
}

/// One instance created by `fmi2Instantiate`.
pub struct Instance<M: Model> {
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
            interface,
            core: Core::fresh(),
            logger,
            resources,
        }
    }

    /// Leaks the instance, in its block, as the importer's `fmi2Component`.
    pub fn into_component(self) -> Fmi2Component {
        let (callback, environment) = self.logger.callback();
        let block = Box::new(InstanceBlock {
            header: Header::of::<M>(INSTANCE_TAG),
            guard: CallGuard {
                busy: AtomicBool::new(false),
                callback,
                environment,
                instance_name: self.logger.instance_name().to_owned(),
            },
            instance: self,
        });
        Box::into_raw(block).cast()
    }

    /// Exclusive access to the instance behind `c` for one call: `None` if `c` is not a live
    /// instance of this model, or if another call of it is in progress (that refusal is
    /// logged).
    ///
    /// # Safety
    /// `c` must be null or point to a block of an FMU on this layer (see [`Header::marks`]).
    pub unsafe fn enter<'a>(c: Fmi2Component) -> Option<Entry<'a, M>> {
        // SAFETY: caller contract.
        if !unsafe { Header::marks::<M>(c, INSTANCE_TAG) } {
            return None;
        }
        let block = c.cast::<InstanceBlock<M>>();
        // SAFETY: the header says this is a live InstanceBlock<M>; the guard is only ever
        // borrowed shared.
        let guard = unsafe { &*std::ptr::addr_of!((*block).guard) };
        if guard.busy.swap(true, Ordering::Acquire) {
            guard.refuse_nested();
            return None;
        }
        Some(Entry { block, guard })
    }

    /// `fmi2FreeInstance`: frees the instance behind `c` unless it is not a live instance of
    /// this model or a call of it is in progress (then nothing happens; the latter is logged).
    ///
    /// # Safety
    /// As for [`Instance::enter`]; `c` is invalid afterwards.
    pub unsafe fn free(c: Fmi2Component) {
        // SAFETY: caller contract.
        let Some(entry) = (unsafe { Self::enter(c) }) else {
            return;
        };
        let block = entry.block;
        std::mem::forget(entry);
        // SAFETY: this call holds the guard, so nothing else uses the block; it was leaked by
        // `into_component` and is freed only here, after its tag is cleared.
        unsafe {
            (*block).header.tag = 0;
            drop(Box::from_raw(block));
        }
    }

    /// The instance behind `c` for a test that looks inside it between calls; `None` unless
    /// `c` is a live instance of this model. Reached through [`crate::inspect`] only.
    ///
    /// # Safety
    /// As for [`Instance::enter`]; no FMI call on this instance may run while the reference
    /// lives.
    #[cfg(feature = "inspect")]
    pub(crate) unsafe fn from_component<'a>(c: Fmi2Component) -> Option<&'a mut Instance<M>> {
        // SAFETY: caller contract.
        if !unsafe { Header::marks::<M>(c, INSTANCE_TAG) } {
            return None;
        }
        let block = c.cast::<InstanceBlock<M>>();
        // SAFETY: a live InstanceBlock<M>; exclusive by the caller's contract.
        Some(unsafe { &mut *std::ptr::addr_of_mut!((*block).instance) })
    }

    /// The snapshot behind an importer's `fmi2FMUstate` handle (`None` for null); refused and
    /// logged if the handle is not a live snapshot of this model.
    ///
    /// # Safety
    /// As for [`Snapshot::from_handle`].
    pub unsafe fn snapshot<'a>(
        &mut self,
        call: Call,
        p: Fmi2FmuState,
    ) -> Result<Option<&'a mut Snapshot<M>>, Reject> {
        // SAFETY: caller contract.
        unsafe { Snapshot::from_handle(p) }.map_err(|()| {
            self.logger.error(format_args!(
                "{}: the FMU state was not made by this FMU ({}) or was freed",
                call.name(),
                M::info().model_identifier
            ))
        })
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
        self.check_declared_ranges("fmi2ExitInitializationMode")?;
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

    /// Refuses, with the variable and its range logged, a parameter outside its declared
    /// `[min, max]`: the variable table is what the FMU accepts.
    fn check_declared_ranges(&mut self, call: &str) -> Result<(), Reject> {
        crate::variables::declared_ranges(M::info(), &self.core.vars)
            .map_err(|e| self.logger.error(format_args!("{call}: invalid {e}")))
    }

    pub fn terminate(&mut self) -> Result<(), Reject> {
        self.core.state = State::Terminated;
        Ok(())
    }

    pub fn reset(&mut self) -> Result<(), Reject> {
        self.core = Core::fresh();
        self.logger.forget_once();
        self.logger
            .event(format_args!("fmi2Reset: back to start values"));
        Ok(())
    }

    fn refresh_outputs(&mut self) -> Result<(), Reject> {
        if !self.core.outputs_dirty {
            return Ok(());
        }
        if self.core.state == State::InitializationMode {
            self.check_declared_ranges("initial output")?;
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
    pub fn get_derivatives(&mut self, out: &mut [f64]) -> Result<(), EvalError> {
        let states = M::info().continuous_states;
        self.check_count(Call::GetDerivatives, "nx", out.len(), states.len())?;
        let core = &mut self.core;
        let t = core.clock.now;
        core.model
            .derivatives(&mut core.vars, t, &mut self.logger)?;
        for (s, o) in states.iter().zip(out) {
            *o = core.vars.real(s.derivative);
        }
        Ok(())
    }

    /// `fmi2GetEventIndicators`.
    pub fn get_event_indicators(&mut self, out: &mut [f64]) -> Result<(), EvalError> {
        let n = M::info().event_indicators;
        self.check_count(Call::GetEventIndicators, "ni", out.len(), n)?;
        let core = &mut self.core;
        let t = core.clock.now;
        core.model
            .event_indicators(&core.vars, t, out, &mut self.logger)
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn last_successful_time(&self) -> f64 {
        self.core.clock.now
    }

    /// `fmi2SetDebugLogging`: every name is checked before any category changes, so a refused
    /// call changes nothing.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&CStr]) -> Result<(), Reject> {
        if categories.is_empty() {
            self.logger.set_all(on);
            return Ok(());
        }
        let logger = &self.logger;
        if let Some(name) = categories
            .iter()
            .find(|n| logger.category_index(n).is_none())
        {
            return Err(self.logger.error(format_args!(
                "fmi2SetDebugLogging: unknown log category {:?}; declared: {}",
                name.to_string_lossy(),
                M::info().log_categories.join(", ")
            )));
        }
        for name in categories {
            if let Some(i) = self.logger.category_index(name) {
                self.logger.set_enabled(i, on);
            }
        }
        Ok(())
    }

    /// `fmi2GetFMUstate`: a new snapshot, or the given one overwritten in place.
    pub fn get_state(&mut self, reuse: Option<&mut Snapshot<M>>) -> Option<Box<Snapshot<M>>> {
        match reuse {
            Some(s) => {
                s.core.clone_from(&self.core);
                None
            }
            None => Some(Snapshot::boxed(self.core.clone())),
        }
    }

    /// `fmi2SetFMUstate`: restores everything, including the state-machine state. A state
    /// may be deserialized by an instance of either interface, but restored only into one of
    /// the interface it was taken in.
    pub fn set_state(&mut self, s: &Snapshot<M>) -> Result<(), Reject> {
        if !self.interface.states().contains(&s.core.state) {
            return Err(self.logger.error(format_args!(
                "fmi2SetFMUstate: the state is in {:?}, which an instance for {:?} cannot be in (it was taken from an instance of the other interface)",
                s.core.state, self.interface
            )));
        }
        self.check_restored_core(Call::SetFmuState, &s.core)?;
        self.core.clone_from(&s.core);
        Ok(())
    }

    /// The one check of a state about to be restored (`fmi2SetFMUstate`) or accepted from a
    /// blob (`fmi2DeSerializeFMUstate`). A blob's checksum catches accidents, not a crafted
    /// state: its variable table, clock and model are checked here.
    fn check_restored_core(&mut self, call: Call, core: &Core<M>) -> Result<(), Reject> {
        if !core.vars.fits(M::info()) {
            return Err(self.logger.error(format_args!(
                "{}: the state's variable table does not match this FMU",
                call.name()
            )));
        }
        if let Err(why) = core.clock.check(core.state) {
            let c = core.clock;
            return Err(self.logger.error(format_args!(
                "{}: the state's clock (startTime {:?} s, stopTime {:?} s, time {:?} s, in {:?}) is not one this FMU can be in: {why}",
                call.name(),
                c.start,
                c.stop,
                c.now,
                core.state
            )));
        }
        core.model.check_restored().map_err(|why| {
            self.logger.error(format_args!(
                "{}: the state is not one this FMU can be in: {why}",
                call.name()
            ))
        })
    }

    /// The serialized form of a snapshot: magic, format and model versions, GUID, payload
    /// length, payload, checksum.
    pub fn serialize_state(&mut self, s: &Snapshot<M>) -> Result<Vec<u8>, Reject> {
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
        self.check_restored_core(Call::DeSerializeFmuState, &core)?;
        Ok(core)
    }

    /// Wraps a decoded core as a snapshot, reusing `reuse` if given.
    pub fn snapshot_from(
        &mut self,
        core: Core<M>,
        reuse: Option<&mut Snapshot<M>>,
    ) -> Option<Box<Snapshot<M>>> {
        match reuse {
            Some(s) => {
                s.core = core;
                None
            }
            None => Some(Snapshot::boxed(core)),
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
    postcard::from_bytes(payload).map_err(|_| "the payload cannot be decoded")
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

/// 64-bit FNV-1a, the checksum that ends a serialized state: detects a cut or altered blob;
/// not a security measure.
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
