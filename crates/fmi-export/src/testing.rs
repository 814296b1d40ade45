//! Test support for FMUs built on this layer (feature `testing`): a logger callback that
//! records messages, and a driver that makes FMI calls on one instance of a model through the
//! same functions the exported symbols forward to.

use std::ffi::{CStr, c_char, c_int, c_void};
use std::sync::Mutex;

use std::ffi::CString;
use std::marker::PhantomData;
use std::ptr::{null, null_mut};

use crate::ffi;
use crate::instance::{Model, Snapshot};
use crate::state::{Call, Interface};
use crate::types::*;

/// One message the FMU sent to the logger.
#[derive(Debug, Clone)]
pub struct Message {
    pub instance: String,
    pub status: c_int,
    pub category: String,
    pub text: String,
}

/// Where the callback records; passed as componentEnvironment so instances stay independent.
#[derive(Default)]
pub struct Recorder {
    pub messages: Mutex<Vec<Message>>,
}

impl Recorder {
    pub fn take(&self) -> Vec<Message> {
        std::mem::take(&mut *self.messages.lock().unwrap())
    }
    pub fn any(&self, needle: &str) -> bool {
        self.messages
            .lock()
            .unwrap()
            .iter()
            .any(|m| m.text.contains(needle))
    }
}

/// The logger as a fixed-arity function: the FMU always calls it as `(env, name, status,
/// category, "%s", text)`, so the sixth argument is the text.
unsafe extern "C" fn record(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    format: *const c_char,
    text: *const c_char,
) {
    // SAFETY: the FMU passes NUL-terminated strings valid for the call and the environment
    // pointer the test gave it (a live Recorder).
    unsafe {
        let fmt = CStr::from_ptr(format).to_string_lossy();
        assert_eq!(fmt, "%s", "messages must go through a %s format");
        let recorder = &*(env as *const Recorder);
        recorder.messages.lock().unwrap().push(Message {
            instance: CStr::from_ptr(instance).to_string_lossy().into_owned(),
            status,
            category: CStr::from_ptr(category).to_string_lossy().into_owned(),
            text: CStr::from_ptr(text).to_string_lossy().into_owned(),
        });
    }
}

/// Callbacks that record into `recorder`.
pub fn callbacks(recorder: &Recorder) -> Fmi2CallbackFunctions {
    type Fixed = unsafe extern "C" fn(
        *mut c_void,
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const c_char,
    );
    let fixed: Fixed = record;
    // SAFETY: on x86-64 System V (the only platform this project builds for) a variadic call
    // passes its first six integer arguments in the same registers as a fixed-arity call, so a
    // fixed-arity callee that reads exactly the six arguments the FMU passes sees them all.
    // Stable Rust cannot define a C-variadic function, which is why the test does this.
    let logger: Fmi2CallbackLogger =
        unsafe { std::mem::transmute::<Fixed, Fmi2CallbackLogger>(fixed) };
    Fmi2CallbackFunctions {
        logger: Some(logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: recorder as *const Recorder as *mut c_void,
    }
}

/// An FMU state made by a [`Driver`]; only the driver's own calls make one, so every handle
/// passed back to the FMU is a real state of this model.
#[derive(Debug, PartialEq, Eq)]
pub struct FmuState(Fmi2FmuState);

impl FmuState {
    /// The raw pointer, for calls the driver does not wrap.
    pub fn as_ptr(&self) -> Fmi2FmuState {
        self.0
    }
}

/// One instance of `M` with its own recorder; freed on drop.
pub struct Driver<M: Model> {
    pub c: Fmi2Component,
    pub log: Box<Recorder>,
    pub interface: Interface,
    model: PhantomData<M>,
}

impl<M: Model> Driver<M> {
    /// A Co-Simulation instance with the model's own GUID and logging on.
    pub fn new() -> Self {
        Self::for_interface(Interface::CoSimulation)
    }

    /// A Model Exchange instance with the model's own GUID and logging on.
    pub fn new_me() -> Self {
        Self::for_interface(Interface::ModelExchange)
    }

    /// An instance of `interface` with the model's own GUID and logging on.
    pub fn for_interface(interface: Interface) -> Self {
        Self::instantiate(M::info().guid, interface).expect("fmi2Instantiate returned NULL")
    }

    /// A Co-Simulation instance with the given GUID; `None` if the FMU refused.
    pub fn with_guid(guid: &str) -> Option<Self> {
        Self::instantiate(guid, Interface::CoSimulation)
    }

    /// An instance of `interface` with the given GUID; `None` if the FMU refused.
    pub fn instantiate(guid: &str, interface: Interface) -> Option<Self> {
        let log = Box::new(Recorder::default());
        let f = callbacks(&log);
        let guid = CString::new(guid).ok()?;
        let ty = match interface {
            Interface::ModelExchange => FMI2_MODEL_EXCHANGE,
            Interface::CoSimulation => FMI2_CO_SIMULATION,
        };
        // SAFETY: valid strings and callbacks for the duration of the call.
        let c = unsafe {
            ffi::instantiate::<M>(
                c"instance1".as_ptr(),
                ty,
                guid.as_ptr(),
                c"file:///tmp/fmu/resources".as_ptr(),
                &f,
                0,
                1,
            )
        };
        (!c.is_null()).then_some(Driver {
            c,
            log,
            interface,
            model: PhantomData,
        })
    }

    /// fmi2SetTime.
    pub fn set_time(&self, t: f64) -> Fmi2Status {
        // SAFETY: live instance.
        unsafe { ffi::set_time::<M>(self.c, t) }
    }

    /// fmi2EnterEventMode.
    pub fn enter_event_mode(&self) -> Fmi2Status {
        // SAFETY: live instance.
        unsafe { ffi::enter_mode::<M>(self.c, Call::EnterEventMode) }
    }

    /// fmi2EnterContinuousTimeMode.
    pub fn enter_continuous_time_mode(&self) -> Fmi2Status {
        // SAFETY: live instance.
        unsafe { ffi::enter_mode::<M>(self.c, Call::EnterContinuousTimeMode) }
    }

    /// fmi2NewDiscreteStates once: the status and the event info.
    pub fn new_discrete_states(&self) -> (Fmi2Status, Fmi2EventInfo) {
        let mut info = Fmi2EventInfo {
            new_discrete_states_needed: -1,
            terminate_simulation: -1,
            nominals_of_continuous_states_changed: -1,
            values_of_continuous_states_changed: -1,
            next_event_time_defined: -1,
            next_event_time: f64::NAN,
        };
        // SAFETY: live instance; a writable event info.
        let st = unsafe { ffi::new_discrete_states::<M>(self.c, &mut info) };
        (st, info)
    }

    /// fmi2CompletedIntegratorStep: the status and (enterEventMode, terminateSimulation).
    pub fn completed_integrator_step(&self) -> (Fmi2Status, (Fmi2Boolean, Fmi2Boolean)) {
        let (mut enter, mut terminate) = (-1, -1);
        // SAFETY: live instance; writable booleans.
        let st =
            unsafe { ffi::completed_integrator_step::<M>(self.c, 1, &mut enter, &mut terminate) };
        (st, (enter, terminate))
    }

    /// fmi2SetContinuousStates.
    pub fn set_continuous_states(&self, x: &[f64]) -> Fmi2Status {
        // SAFETY: live instance; `x.len()` elements.
        unsafe { ffi::set_continuous_states::<M>(self.c, x.as_ptr(), x.len()) }
    }

    /// One of the four ME array getters into `out`.
    pub fn get_array(&self, call: Call, out: &mut [f64]) -> Fmi2Status {
        // SAFETY: live instance; `out.len()` writable elements.
        unsafe { ffi::get_real_array::<M>(self.c, call, out.as_mut_ptr(), out.len()) }
    }

    /// One Model Exchange "step" as a simple importer makes it, from Event Mode at the current
    /// time to Event Mode at `t + h`: the inputs set, fmi2NewDiscreteStates until no more are
    /// needed, Continuous-Time Mode, one explicit Euler step of the continuous states
    /// (fmi2GetContinuousStates, fmi2GetDerivatives, fmi2SetTime(t + h),
    /// fmi2SetContinuousStates), fmi2CompletedIntegratorStep, fmi2EnterEventMode. The first
    /// status that is not OK, or OK.
    pub fn me_step(&self, inputs: &[u32], values: &[f64], h: f64) -> Fmi2Status {
        let t = {
            // SAFETY: live instance, read only, no FMI call while the reference is held.
            let inst = unsafe { crate::instance::Instance::<M>::from_component(self.c) };
            inst.expect("a live instance").core.clock.now
        };
        let n = M::info().continuous_states.len();
        let mut x = vec![0.0; n];
        let mut dx = vec![0.0; n];
        macro_rules! ok {
            ($e:expr) => {
                match $e {
                    Fmi2Status::Ok => {}
                    st => return st,
                }
            };
        }
        ok!(self.set_reals(inputs, values));
        let mut updates = 0;
        loop {
            let (st, info) = self.new_discrete_states();
            ok!(st);
            updates += 1;
            if info.new_discrete_states_needed == FMI2_FALSE || updates == 10 {
                break;
            }
        }
        ok!(self.enter_continuous_time_mode());
        ok!(self.get_array(Call::GetContinuousStates, &mut x));
        ok!(self.get_array(Call::GetDerivatives, &mut dx));
        ok!(self.set_time(t + h));
        for (x, dx) in x.iter_mut().zip(&dx) {
            *x += h * dx;
        }
        ok!(self.set_continuous_states(&x));
        ok!(self.completed_integrator_step().0);
        self.enter_event_mode()
    }

    /// fmi2SetupExperiment(start, optional stop).
    pub fn setup(&self, start: f64, stop: Option<f64>) -> Fmi2Status {
        // SAFETY: live instance.
        unsafe {
            ffi::setup_experiment::<M>(
                self.c,
                0,
                0.0,
                start,
                stop.is_some() as i32,
                stop.unwrap_or(0.0),
            )
        }
    }

    /// fmi2EnterInitializationMode.
    pub fn enter_init(&self) -> Fmi2Status {
        // SAFETY: live instance.
        unsafe { ffi::enter_initialization_mode::<M>(self.c) }
    }

    /// fmi2ExitInitializationMode.
    pub fn exit_init(&self) -> Fmi2Status {
        // SAFETY: live instance.
        unsafe { ffi::exit_initialization_mode::<M>(self.c) }
    }

    /// Setup at t = 0 without stop time, enter and exit initialization, with `configure` run in
    /// Initialization Mode; returns the exit status.
    pub fn initialize(&self, configure: impl FnOnce(&Self)) -> Fmi2Status {
        assert_eq!(self.setup(0.0, None), Fmi2Status::Ok);
        assert_eq!(self.enter_init(), Fmi2Status::Ok);
        configure(self);
        self.exit_init()
    }

    /// fmi2SetReal.
    pub fn set_reals(&self, vrs: &[u32], values: &[f64]) -> Fmi2Status {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: live instance, arrays of equal length.
        unsafe { ffi::set_real::<M>(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    /// fmi2SetInteger.
    pub fn set_integers(&self, vrs: &[u32], values: &[i32]) -> Fmi2Status {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: live instance, arrays of equal length.
        unsafe { ffi::set_integer::<M>(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    /// fmi2GetReal into `out`.
    pub fn get_reals(&self, vrs: &[u32], out: &mut [f64]) -> Fmi2Status {
        assert_eq!(vrs.len(), out.len());
        // SAFETY: live instance, arrays of equal length.
        unsafe { ffi::get_real::<M>(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) }
    }

    /// One Real value; panics if the FMU refuses.
    pub fn real(&self, vr: u32) -> f64 {
        let mut v = [f64::NAN];
        assert_eq!(
            self.get_reals(&[vr], &mut v),
            Fmi2Status::Ok,
            "{:?}",
            self.log.take()
        );
        v[0]
    }

    /// fmi2DoStep.
    pub fn step(&self, t: f64, h: f64) -> Fmi2Status {
        // SAFETY: live instance.
        unsafe { ffi::do_step::<M>(self.c, t, h, 1) }
    }

    /// fmi2Reset.
    pub fn reset(&self) -> Fmi2Status {
        // SAFETY: live instance.
        unsafe { ffi::reset::<M>(self.c) }
    }

    /// fmi2GetFMUstate into a new state.
    pub fn snapshot(&self) -> FmuState {
        let mut s: Fmi2FmuState = null_mut();
        // SAFETY: live instance, out-pointer to a null state.
        assert_eq!(
            unsafe { ffi::get_fmu_state::<M>(self.c, &mut s) },
            Fmi2Status::Ok
        );
        FmuState(s)
    }

    /// fmi2SetFMUstate.
    pub fn restore(&self, s: &FmuState) -> Fmi2Status {
        // SAFETY: live instance and a state of this model (FmuState is only made here).
        unsafe { ffi::set_fmu_state::<M>(self.c, s.0) }
    }

    /// The captured core of a state this model made, for comparisons.
    pub fn peek(s: &FmuState) -> &Snapshot<M> {
        // SAFETY: an FmuState is only made from this model's fmi2GetFMUstate or
        // fmi2DeSerializeFMUstate and lives until free_state consumes it.
        unsafe { &*(s.0 as *const Snapshot<M>) }
    }

    /// fmi2SerializedFMUstateSize + fmi2SerializeFMUstate.
    pub fn serialize(&self, s: &FmuState) -> Vec<u8> {
        let s = s.0;
        let mut size = 0usize;
        // SAFETY: live instance and state; buffer of the reported size.
        unsafe {
            assert_eq!(
                ffi::serialized_fmu_state_size::<M>(self.c, s, &mut size),
                Fmi2Status::Ok
            );
            let mut buf = vec![0u8; size];
            assert_eq!(
                ffi::serialize_fmu_state::<M>(self.c, s, buf.as_mut_ptr() as *mut Fmi2Byte, size),
                Fmi2Status::Ok
            );
            buf
        }
    }

    /// fmi2DeSerializeFMUstate into a new state.
    pub fn deserialize(&self, blob: &[u8]) -> (Fmi2Status, Option<FmuState>) {
        let mut s: Fmi2FmuState = null_mut();
        // SAFETY: live instance; buffer of the given size.
        let st = unsafe {
            ffi::deserialize_fmu_state::<M>(
                self.c,
                blob.as_ptr() as *const Fmi2Byte,
                blob.len(),
                &mut s,
            )
        };
        (st, (!s.is_null()).then_some(FmuState(s)))
    }

    /// fmi2FreeFMUstate.
    pub fn free_state(&self, s: FmuState) {
        let mut p = s.0;
        // SAFETY: live instance and a state of this model, consumed here.
        assert_eq!(
            unsafe { ffi::free_fmu_state::<M>(self.c, &mut p) },
            Fmi2Status::Ok
        );
    }

    /// Takes the instance's state, serializes it, deserializes and restores it: a round trip
    /// that must change nothing (the callers compare the run with one that made none).
    pub fn round_trip_state(&self) {
        let s = self.snapshot();
        let (st, restored) = self.deserialize(&self.serialize(&s));
        assert_eq!(st, Fmi2Status::Ok);
        let restored = restored.expect("a state");
        assert_eq!(self.restore(&restored), Fmi2Status::Ok);
        self.free_state(restored);
        self.free_state(s);
    }

    /// fmi2GetString with no references (the layer has no String variables).
    pub fn get_no_strings(&self) -> Fmi2Status {
        let mut s: Fmi2String = null();
        // SAFETY: live instance; nvr = 0.
        unsafe { ffi::get_string::<M>(self.c, null(), 0, &mut s) }
    }
}

impl<M: Model> Default for Driver<M> {
    fn default() -> Self {
        Self::new()
    }
}

impl<M: Model> Drop for Driver<M> {
    fn drop(&mut self) {
        // SAFETY: the instance is live and freed once.
        unsafe { ffi::free_instance::<M>(self.c) };
    }
}

/// The layer's own test model, shared by its C-function tests and its fuzz run: it integrates
/// its input (y' = k·u) and, so that the layer's failure paths run too, panics when
/// u = [`toy::FORCED`] and fails fatally when u = -[`toy::FORCED`].
pub mod toy {
    use serde::{Deserialize, Serialize};

    use crate::{
        BooleanRef, Causality, Initial, IntegerRef, Logger, Model, ModelInfo, RealRef, Reject,
        Variability, VariableInfo, Variables,
    };

    pub const U: RealRef = RealRef(0);
    pub const Y: RealRef = RealRef(1);
    pub const K: RealRef = RealRef(2);
    pub const STEPS: IntegerRef = IntegerRef(0);
    pub const FLAG: BooleanRef = BooleanRef(0);
    /// A value the fuzzer passes, so that it reaches the forced failures.
    pub const FORCED: f64 = 3.15;

    const fn variable<T: Copy>(
        name: &'static str,
        causality: Causality,
        variability: Variability,
        initial: Option<Initial>,
        start: Option<T>,
    ) -> VariableInfo<T> {
        VariableInfo {
            name,
            causality,
            variability,
            initial,
            start,
            min: None,
            max: None,
        }
    }

    const fn reals(k: Variability) -> [VariableInfo<f64>; 3] {
        [
            variable(
                "u",
                Causality::Input,
                Variability::Continuous,
                None,
                Some(0.0),
            ),
            variable(
                "y",
                Causality::Output,
                Variability::Continuous,
                Some(Initial::Calculated),
                None,
            ),
            variable(
                "k",
                Causality::Parameter,
                k,
                Some(Initial::Exact),
                Some(1.0),
            ),
        ]
    }

    const FIXED_K_REALS: &[VariableInfo<f64>] = &reals(Variability::Fixed);
    const TUNABLE_K_REALS: &[VariableInfo<f64>] = &reals(Variability::Tunable);
    const INTEGERS: &[VariableInfo<i32>] = &[variable(
        "steps",
        Causality::Output,
        Variability::Discrete,
        Some(Initial::Calculated),
        None,
    )];
    const BOOLEANS: &[VariableInfo<bool>] = &[variable(
        "flag",
        Causality::Parameter,
        Variability::Fixed,
        Some(Initial::Exact),
        Some(false),
    )];

    /// Each flavour keeps the identity it had as a separate model: the seeded fuzz run depends
    /// on these strings.
    const fn info(
        reals: &'static [VariableInfo<f64>],
        model_identifier: &'static str,
        guid: &'static str,
        model_exchange: bool,
    ) -> ModelInfo {
        ModelInfo {
            model_identifier,
            guid,
            model_exchange,
            co_simulation: true,
            reals,
            integers: INTEGERS,
            booleans: BOOLEANS,
            continuous_states: &[],
            event_indicators: 0,
            log_categories: &[
                "logEvents",
                "logStatusWarning",
                "logStatusDiscard",
                "logStatusError",
                "logStatusFatal",
                "logAll",
            ],
        }
    }

    /// The fixed-k flavour is Co-Simulation only (so that refusing the other interface is
    /// tested); the tunable one declares both, without continuous states or events.
    static FIXED_K_INFO: ModelInfo = info(FIXED_K_REALS, "Toy", "{toy-guid}", false);
    static TUNABLE_K_INFO: ModelInfo =
        info(TUNABLE_K_REALS, "Integrator", "{fuzz-integrator}", true);

    /// With `TUNABLE_K` (what the fuzzer drives) k may change while stepping, and initialization
    /// refuses a non-finite k or flag = true; otherwise k is fixed and must be > 0.
    #[derive(Debug, Clone, Serialize, Deserialize)]
    pub struct Toy<const TUNABLE_K: bool> {
        pub y: f64,
        pub steps: i32,
    }

    impl<const TUNABLE_K: bool> Toy<TUNABLE_K> {
        fn publish(&self, vars: &mut Variables) {
            vars.set_real(Y, self.y);
            vars.set_integer(STEPS, self.steps);
        }
    }

    impl<const TUNABLE_K: bool> Model for Toy<TUNABLE_K> {
        fn info() -> &'static ModelInfo {
            if TUNABLE_K {
                &TUNABLE_K_INFO
            } else {
                &FIXED_K_INFO
            }
        }
        fn new() -> Self {
            Toy { y: 0.0, steps: 0 }
        }
        fn calculate_outputs(
            &self,
            vars: &mut Variables,
            _: f64,
            _: &mut Logger,
        ) -> Result<(), Reject> {
            self.publish(vars);
            Ok(())
        }
        fn exit_initialization(
            &mut self,
            vars: &mut Variables,
            _: f64,
            log: &mut Logger,
        ) -> Result<(), Reject> {
            let k = vars.real(K);
            if TUNABLE_K && (!k.is_finite() || vars.boolean(FLAG)) {
                return Err(log.error(format_args!("k = {k} must be finite and flag false")));
            }
            if !TUNABLE_K && k <= 0.0 {
                return Err(log.error(format_args!("parameter k = {k} violates k > 0")));
            }
            self.publish(vars);
            Ok(())
        }
        fn do_step(
            &mut self,
            vars: &mut Variables,
            t: f64,
            h: f64,
            log: &mut Logger,
        ) -> Result<(), Reject> {
            let u = vars.real(U);
            if u == FORCED {
                panic!("forced panic at t = {t}");
            }
            if u == -FORCED {
                return Err(log.fatal(format_args!("forced fatal at t = {t}")));
            }
            if !u.is_finite() {
                return Err(log.error(format_args!("input u = {u} is not finite")));
            }
            let y = self.y + vars.real(K) * u * h;
            if !y.is_finite() {
                return Err(log.error(format_args!("y would become {y}; nothing changed")));
            }
            self.y = y;
            self.steps = self.steps.wrapping_add(1);
            self.publish(vars);
            Ok(())
        }
    }
}

/// A counting global allocator for hot-path tests. Each test binary installs it with
/// `#[global_allocator] static ALLOCATOR: Counting = Counting;` (a library cannot).
pub mod alloc {
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::cell::Cell;

    thread_local! {
        static COUNTING: Cell<bool> = const { Cell::new(false) };
        static COUNT: Cell<u64> = const { Cell::new(0) };
    }

    /// Counts allocations made on the current thread while [`counted`] runs.
    pub struct Counting;

    fn note() {
        // `try_with`: the allocator may run while thread-locals are being torn down.
        let _ = COUNTING.try_with(|c| {
            if c.get() {
                let _ = COUNT.try_with(|n| n.set(n.get() + 1));
            }
        });
    }

    // SAFETY: every method forwards to the system allocator with the caller's arguments
    // unchanged, so the GlobalAlloc contract is System's; the counting touches only
    // const-initialised thread-locals, which never allocate.
    unsafe impl GlobalAlloc for Counting {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            note();
            // SAFETY: forwarded as received (see the impl).
            unsafe { System.alloc(layout) }
        }
        unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
            note();
            // SAFETY: forwarded as received.
            unsafe { System.alloc_zeroed(layout) }
        }
        unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
            note();
            // SAFETY: forwarded as received.
            unsafe { System.realloc(ptr, layout, new_size) }
        }
        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            // SAFETY: forwarded as received.
            unsafe { System.dealloc(ptr, layout) }
        }
    }

    /// Runs `f` with counting on.
    pub fn counted<R>(f: impl FnOnce() -> R) -> R {
        COUNTING.with(|c| c.set(true));
        let r = f();
        COUNTING.with(|c| c.set(false));
        r
    }

    /// Allocations counted so far on this thread.
    pub fn allocations() -> u64 {
        COUNT.with(Cell::get)
    }
}

/// Checks that instances share nothing across threads, for any model: each FMU crate supplies
/// its own runs.
pub mod threads {
    use std::fmt::Debug;
    use std::sync::Barrier;
    use std::thread;

    /// Runs `run(i, start)` for `i` in `0..threads` one after the other, then all at once on
    /// their own threads (released together through `start`), and asserts that the runs differ
    /// from each other (or the comparison would mean nothing) and that each parallel run equals
    /// its serial one.
    pub fn assert_parallel_runs_equal_serial<T: PartialEq + Debug + Send>(
        threads: usize,
        run: impl Fn(usize, Option<&Barrier>) -> T + Sync,
    ) {
        let serial: Vec<T> = (0..threads).map(|i| run(i, None)).collect();
        for i in 1..threads {
            assert_ne!(
                serial[i], serial[0],
                "the runs must differ for the comparison to mean anything"
            );
        }
        let start = Barrier::new(threads);
        let parallel: Vec<T> = thread::scope(|s| {
            let handles: Vec<_> = (0..threads)
                .map(|i| {
                    let (start, run) = (&start, &run);
                    s.spawn(move || run(i, Some(start)))
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("no panic"))
                .collect()
        });
        for i in 0..threads {
            assert!(
                parallel[i] == serial[i],
                "run {i} differs on its own thread"
            );
        }
    }

    /// Calls `once` (which makes, uses and frees an instance) `rounds` times on each of
    /// `threads` threads at once, and asserts that every call gives what one call on this
    /// thread gave first.
    pub fn assert_same_on_many_threads<T: PartialEq + Debug + Sync>(
        threads: usize,
        rounds: usize,
        once: impl Fn() -> T + Sync,
    ) {
        let clean = once();
        thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(|| {
                    for _ in 0..rounds {
                        assert_eq!(once(), clean);
                    }
                });
            }
        });
    }
}

/// Generic hardening checks for any model on this layer: every (state, call) pair of the
/// Co-Simulation state table with legal arguments, and seeded random call sequences with hostile
/// arguments. An FMU crate calls them with a [`hardening::Fixture`] that says what a clean run of
/// its model looks like.
pub mod hardening {
    use std::ffi::{CStr, CString, c_char, c_int};
    use std::fmt;
    use std::ops::Range;
    use std::ptr::{null, null_mut};

    use super::{Driver, FmuState, Message, Recorder, callbacks};
    use crate::ffi;
    use crate::info::ModelInfo;
    use crate::instance::{Clock, Core, Instance, Model, Snapshot};
    use crate::logger::MESSAGE_CAPACITY;
    use crate::state::{Call, Interface, State};
    use crate::types::*;
    use crate::variables::check_set;
    use crate::{BooleanRef, IntegerRef, RealRef};

    impl<M: Model> Driver<M> {
        /// Runs `f` on the instance's core, read only. `f` must not make FMI calls on this
        /// instance.
        pub fn with_core<R>(&self, f: impl FnOnce(&Core<M>) -> R) -> R {
            // SAFETY: `c` is the live `Box<Instance<M>>` leaked by `ffi::instantiate::<M>` and
            // freed only when the driver drops; no FMI call runs while `f` holds the reference
            // (the driver is not Sync and `f` is told not to call the FMU).
            let inst = unsafe { Instance::<M>::from_component(self.c) };
            f(&inst.expect("a live instance").core)
        }

        /// The instance's place in the state machine.
        pub fn state(&self) -> State {
            self.with_core(|c| c.state)
        }

        /// The instance's experiment clock.
        pub fn clock(&self) -> Clock {
            self.with_core(|c| c.clock)
        }

        /// Puts the instance into the fatal state, as a model returning fmi2Fatal would. The
        /// crane FMUs never fail fatally, so their fatal row of the table is reached this way.
        pub fn force_fatal(&self) {
            // SAFETY: as in `with_core`; this is the only reference for the call's duration.
            let inst = unsafe { Instance::<M>::from_component(self.c) };
            inst.expect("a live instance")
                .enter_failure(Fmi2Status::Fatal);
        }

        /// [`model_bytes`] of an FMU state taken now with fmi2GetFMUstate (of the core itself in
        /// the fatal state, where fmi2GetFMUstate is refused).
        pub fn model_bytes(&self) -> Vec<u8> {
            if self.state() == State::Fatal {
                return self.with_core(model_bytes);
            }
            let s = self.snapshot();
            let bytes = model_bytes(Self::peek(&s).core());
            self.free_state(s);
            bytes
        }
    }

    /// The serialized model, variables and clock of a core: what a refused call must leave
    /// exactly as it was (postcard writes an f64 as its bits, so NaN compares too).
    pub fn model_bytes<M: Model>(core: &Core<M>) -> Vec<u8> {
        let mut out = postcard::to_allocvec(&core.model).expect("the model serializes");
        out.extend(postcard::to_allocvec(&core.vars).expect("the variables serialize"));
        out.extend(postcard::to_allocvec(&core.clock).expect("the clock serializes"));
        out
    }

    /// SplitMix64: small, fast and reproducible from a seed.
    #[derive(Debug, Clone)]
    pub struct Rng(u64);

    impl Rng {
        pub fn new(seed: u64) -> Self {
            Rng(seed)
        }
        pub fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in `0..n` (`n > 0`).
        pub fn below(&mut self, n: usize) -> usize {
            (self.next_u64() % n as u64) as usize
        }
        /// True with probability `percent` / 100.
        pub fn chance(&mut self, percent: u32) -> bool {
            self.below(100) < percent as usize
        }
        pub fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
            xs[self.below(xs.len())]
        }
        /// Uniform in `[lo, hi)`.
        pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
        }
    }

    /// What the generic checks need to know about one model.
    pub struct Fixture<M: Model> {
        /// The interface every instance of the checks is made for. In Model Exchange a clean
        /// "step" is [`Driver::me_step`].
        pub interface: Interface,
        /// Called in Initialization Mode of every clean run: sets the parameters (and initial
        /// inputs) of a well-defined run. Must only make calls that succeed there.
        pub configure: fn(&Driver<M>),
        /// Real inputs set before each clean step.
        pub inputs: &'static [u32],
        /// Their values before clean step `k`.
        pub input_values: fn(usize) -> Vec<f64>,
        /// Real variables compared bit for bit after each clean step.
        pub outputs: &'static [u32],
        /// Communication step of clean runs (s).
        pub h: f64,
        /// A test model may panic or fail fatally on purpose; a real FMU must never.
        pub may_panic: bool,
        pub may_fail_fatally: bool,
        /// Of every 1000 fuzzed step sizes, how many are huge (1e300, f64::MAX, 1e6 s): a model
        /// that really integrates them spends its whole step budget before refusing.
        pub huge_steps_per_mille: usize,
    }

    impl<M: Model> Fixture<M> {
        /// SetupExperiment(t = 0, no stop time), EnterInitializationMode, `configure`,
        /// ExitInitializationMode; the exit status.
        pub fn try_init(&self, d: &Driver<M>) -> Fmi2Status {
            if d.setup(0.0, None) != Fmi2Status::Ok || d.enter_init() != Fmi2Status::Ok {
                return Fmi2Status::Error;
            }
            (self.configure)(d);
            d.exit_init()
        }

        /// [`Fixture::try_init`], which must succeed.
        pub fn init(&self, d: &Driver<M>) {
            let st = self.try_init(d);
            assert_eq!(
                st,
                Fmi2Status::Ok,
                "clean initialization: {:?}",
                d.log.take()
            );
        }

        /// The same for this fixture's interface: the same fixture, made for `interface`.
        pub fn for_interface(&self, interface: Interface) -> Self {
            Fixture {
                interface,
                configure: self.configure,
                inputs: self.inputs,
                input_values: self.input_values,
                outputs: self.outputs,
                h: self.h,
                may_panic: self.may_panic,
                may_fail_fatally: self.may_fail_fatally,
                huge_steps_per_mille: self.huge_steps_per_mille,
            }
        }

        /// A fresh instance for this fixture's interface.
        pub fn driver(&self) -> Driver<M> {
            Driver::for_interface(self.interface)
        }

        /// The state a clean run is in between steps: StepComplete, or Event Mode.
        pub fn running(&self) -> State {
            match self.interface {
                Interface::CoSimulation => State::StepComplete,
                Interface::ModelExchange => State::EventMode,
            }
        }

        /// One clean step from `t` over `h` with inputs `values`: fmi2DoStep, or
        /// [`Driver::me_step`].
        pub fn advance(&self, d: &Driver<M>, values: &[f64], t: f64, h: f64) -> Fmi2Status {
            match self.interface {
                Interface::CoSimulation => {
                    let st = d.set_reals(self.inputs, values);
                    if st != Fmi2Status::Ok {
                        return st;
                    }
                    d.step(t, h)
                }
                Interface::ModelExchange => d.me_step(self.inputs, values, h),
            }
        }

        /// Clean steps `k` in `ks` at t = k h: the output bits after each, concatenated.
        /// Panics unless every call succeeds.
        pub fn steps(&self, d: &Driver<M>, ks: Range<usize>) -> Vec<u64> {
            let mut out = Vec::with_capacity(ks.len() * self.outputs.len());
            let mut y = vec![0.0; self.outputs.len()];
            for k in ks {
                let t = k as f64 * self.h;
                let st = self.advance(d, &(self.input_values)(k), t, self.h);
                assert_eq!(st, Fmi2Status::Ok, "clean step {k}: {:?}", d.log.take());
                assert_eq!(d.get_reals(self.outputs, &mut y), Fmi2Status::Ok);
                out.extend(y.iter().map(|v| v.to_bits()));
            }
            out
        }

        /// A fresh instance initialized and stepped `n` times: its output bits.
        pub fn clean_run(&self, n: usize) -> Vec<u64> {
            let d = self.driver();
            self.init(&d);
            self.steps(&d, 0..n)
        }

        /// `n` clean steps continuing from wherever `d` is (its clock), shortened to fit a
        /// stop time: (status, output bits) of each step, up to the first that is not OK.
        fn continue_clean(&self, d: &Driver<M>, n: usize) -> Vec<(Fmi2Status, Vec<u64>)> {
            let clock = d.clock();
            let mut h = self.h;
            if let Some(stop) = clock.stop {
                let room = stop - clock.now;
                if room < (n + 1) as f64 * h {
                    h = room / (n + 1) as f64;
                }
            }
            let mut out = Vec::new();
            if !(h > 0.0 && h.is_finite()) {
                return out;
            }
            let mut t = clock.now;
            let mut y = vec![0.0; self.outputs.len()];
            for k in 0..n {
                let mut st = self.advance(d, &(self.input_values)(k), t, h);
                if st == Fmi2Status::Ok {
                    st = d.get_reals(self.outputs, &mut y);
                }
                out.push((st, y.iter().map(|v| v.to_bits()).collect()));
                if st != Fmi2Status::Ok {
                    break;
                }
                t += h;
            }
            out
        }

        /// A fresh instance brought into `state` through legal calls: set up (Instantiated),
        /// configured (InitializationMode), initialized and stepped [`WALK_STEPS`] times
        /// (StepComplete), then terminated, failed by a step of size -1 (Error) or forced
        /// fatal.
        pub fn in_state(&self, state: State) -> Driver<M> {
            let d = self.driver();
            match state {
                State::Instantiated => assert_eq!(d.setup(0.0, None), Fmi2Status::Ok),
                State::InitializationMode => {
                    assert_eq!(d.setup(0.0, None), Fmi2Status::Ok);
                    assert_eq!(d.enter_init(), Fmi2Status::Ok);
                    (self.configure)(&d);
                }
                _ => {
                    self.init(&d);
                    self.steps(&d, 0..WALK_STEPS);
                    match state {
                        State::ContinuousTimeMode => {
                            assert_eq!(d.new_discrete_states().0, Fmi2Status::Ok);
                            assert_eq!(d.enter_continuous_time_mode(), Fmi2Status::Ok);
                        }
                        State::Terminated => {
                            // SAFETY: live instance.
                            let st = unsafe { ffi::terminate::<M>(d.c) };
                            assert_eq!(st, Fmi2Status::Ok);
                        }
                        State::Error => match self.interface {
                            Interface::CoSimulation => {
                                assert_eq!(d.step(d.clock().now, -1.0), Fmi2Status::Error)
                            }
                            Interface::ModelExchange => {
                                assert_eq!(d.set_time(f64::NAN), Fmi2Status::Error)
                            }
                        },
                        State::Fatal => d.force_fatal(),
                        _ => {}
                    }
                }
            }
            assert_eq!(d.state(), state);
            d.log.take();
            d
        }
    }

    /// Clean steps made before a call in StepComplete, and after it.
    pub const WALK_STEPS: usize = 2;

    /// Calls this layer refuses wherever the table allows them (capability flags false).
    pub fn unsupported(call: Call) -> bool {
        matches!(
            call,
            Call::GetDirectionalDerivative
                | Call::SetRealInputDerivatives
                | Call::GetRealOutputDerivatives
        )
    }

    /// Calls that answer fmi2Discard where allowed (status kinds a synchronous FMU lacks).
    pub fn discards(call: Call) -> bool {
        matches!(
            call,
            Call::GetStatus | Call::GetIntegerStatus | Call::GetStringStatus
        )
    }

    /// The category a message of this status must be sent in.
    fn category_of(status: c_int) -> &'static str {
        match status {
            1 => "logStatusWarning",
            2 => "logStatusDiscard",
            3 => "logStatusError",
            4 => "logStatusFatal",
            _ => "logEvents",
        }
    }

    /// Problems with one logged message, if any: wrong instance name, a category that does not
    /// match the status, an unescaped `#`, an overlong text, or a caught panic of a model that
    /// must never panic.
    fn message_problem(m: &Message, may_panic: bool) -> Option<String> {
        if m.instance != "instance1" {
            return Some(format!("instance name {:?}", m.instance));
        }
        if m.category != category_of(m.status) {
            return Some(format!(
                "status {} sent in category {}",
                m.status, m.category
            ));
        }
        if m.text.len() > MESSAGE_CAPACITY {
            return Some(format!("{} bytes long", m.text.len()));
        }
        let lone_hash = m.text.split(|c| c != '#').any(|run| run.len() % 2 == 1);
        if lone_hash {
            return Some("an unescaped '#' (the FMI logger's escape character)".into());
        }
        if !may_panic && m.text.contains("internal error (panic") {
            return Some("the model panicked".into());
        }
        None
    }

    /// The first real (integer, boolean) variable settable in `state`, with its current value.
    fn settable<T>(info: &[crate::info::VariableInfo<T>], state: State) -> Option<u32> {
        (0..info.len() as u32).find(|vr| check_set(&info[*vr as usize], state).is_ok())
    }

    /// Makes `call` on `d` with arguments that are valid apart from the state.
    fn legal_call<M: Model>(fx: &Fixture<M>, d: &Driver<M>, call: Call) -> Fmi2Status {
        let info: &ModelInfo = M::info();
        let c = d.c;
        let state = d.state();
        let mut reals = vec![0.0; fx.outputs.len()];
        let mut int: c_int = 0;
        let mut real = 0.0;
        let mut boolean: Fmi2Boolean = 0;
        let mut string: Fmi2String = null();
        let first_int: Vec<u32> = (!info.integers.is_empty())
            .then_some(0)
            .into_iter()
            .collect();
        let first_bool: Vec<u32> = (!info.booleans.is_empty())
            .then_some(0)
            .into_iter()
            .collect();
        let cat = c"logEvents".as_ptr();
        // SAFETY: live instance; every pointer is to a local that outlives the call and holds
        // as many elements as the count passed with it.
        unsafe {
            match call {
                Call::SetDebugLogging => ffi::set_debug_logging::<M>(c, 1, 1, &cat),
                Call::FreeInstance => Fmi2Status::Ok, // ends the instance: checked separately
                Call::SetupExperiment => ffi::setup_experiment::<M>(c, 0, 0.0, 0.0, 0, 0.0),
                Call::EnterInitializationMode => ffi::enter_initialization_mode::<M>(c),
                Call::ExitInitializationMode => ffi::exit_initialization_mode::<M>(c),
                Call::Terminate => ffi::terminate::<M>(c),
                Call::Reset => ffi::reset::<M>(c),
                Call::GetReal => {
                    let n = fx.outputs.len();
                    ffi::get_real::<M>(c, fx.outputs.as_ptr(), n, reals.as_mut_ptr())
                }
                Call::GetInteger => {
                    let n = first_int.len();
                    ffi::get_integer::<M>(c, first_int.as_ptr(), n, &mut int)
                }
                Call::GetBoolean => {
                    let n = first_bool.len();
                    ffi::get_boolean::<M>(c, first_bool.as_ptr(), n, &mut boolean)
                }
                Call::GetString => ffi::get_string::<M>(c, null(), 0, &mut string),
                Call::SetReal => {
                    let vr = settable(info.reals, state).unwrap_or(fx.inputs[0]);
                    let v = d.with_core(|core| core.vars.real(RealRef(vr)));
                    ffi::set_real::<M>(c, &vr, 1, &v)
                }
                Call::SetInteger => match settable(info.integers, state) {
                    Some(vr) => {
                        let v = d.with_core(|core| core.vars.integer(IntegerRef(vr)));
                        ffi::set_integer::<M>(c, &vr, 1, &v)
                    }
                    None => ffi::set_integer::<M>(c, null(), 0, null()),
                },
                Call::SetBoolean => match settable(info.booleans, state) {
                    Some(vr) => {
                        let v = d
                            .with_core(|core| Fmi2Boolean::from(core.vars.boolean(BooleanRef(vr))));
                        ffi::set_boolean::<M>(c, &vr, 1, &v)
                    }
                    None => ffi::set_boolean::<M>(c, null(), 0, null()),
                },
                Call::SetString => ffi::set_string::<M>(c, null(), 0, null()),
                Call::GetFmuState => {
                    let mut s: Fmi2FmuState = null_mut();
                    let st = ffi::get_fmu_state::<M>(c, &mut s);
                    if !s.is_null() {
                        d.free_state(FmuState(s));
                    }
                    st
                }
                Call::SetFmuState
                | Call::FreeFmuState
                | Call::SerializedFmuStateSize
                | Call::SerializeFmuState
                | Call::DeSerializeFmuState => {
                    // A state of another instance of the same model is valid here.
                    let other = fx.in_state(fx.running());
                    let s = other.snapshot();
                    let blob = other.serialize(&s);
                    let st = match call {
                        Call::SetFmuState => ffi::set_fmu_state::<M>(c, s.0),
                        Call::FreeFmuState => {
                            let mut p = s.0;
                            let st = ffi::free_fmu_state::<M>(c, &mut p);
                            if p.is_null() {
                                // Freed by the call: not again below.
                                return st;
                            }
                            st
                        }
                        Call::SerializedFmuStateSize => {
                            let mut n = 0usize;
                            ffi::serialized_fmu_state_size::<M>(c, s.0, &mut n)
                        }
                        Call::SerializeFmuState => {
                            let mut buf = vec![0u8; blob.len()];
                            let p = buf.as_mut_ptr() as *mut Fmi2Byte;
                            ffi::serialize_fmu_state::<M>(c, s.0, p, buf.len())
                        }
                        _ => {
                            let mut out: Fmi2FmuState = null_mut();
                            let p = blob.as_ptr() as *const Fmi2Byte;
                            let st = ffi::deserialize_fmu_state::<M>(c, p, blob.len(), &mut out);
                            if !out.is_null() {
                                other.free_state(FmuState(out));
                            }
                            st
                        }
                    };
                    other.free_state(s);
                    st
                }
                Call::GetDirectionalDerivative => {
                    ffi::unsupported::<M>(c, call, "providesDirectionalDerivative=false")
                }
                Call::SetRealInputDerivatives => {
                    ffi::unsupported::<M>(c, call, "canInterpolateInputs=false")
                }
                Call::GetRealOutputDerivatives => {
                    ffi::unsupported::<M>(c, call, "maxOutputDerivativeOrder=0")
                }
                Call::DoStep => ffi::do_step::<M>(c, d.clock().now, fx.h, 1),
                Call::CancelStep => ffi::unsupported::<M>(c, call, "canRunAsynchronuously=false"),
                Call::GetStatus | Call::GetIntegerStatus | Call::GetStringStatus => {
                    ffi::get_other_status::<M>(c, call, FMI2_DO_STEP_STATUS)
                }
                Call::GetRealStatus => {
                    ffi::get_real_status::<M>(c, FMI2_LAST_SUCCESSFUL_TIME, &mut real)
                }
                Call::GetBooleanStatus => {
                    ffi::get_boolean_status::<M>(c, FMI2_TERMINATED, &mut boolean)
                }
                Call::EnterEventMode | Call::EnterContinuousTimeMode => {
                    ffi::enter_mode::<M>(c, call)
                }
                Call::NewDiscreteStates => d.new_discrete_states().0,
                Call::CompletedIntegratorStep => d.completed_integrator_step().0,
                Call::SetTime => ffi::set_time::<M>(c, d.clock().now),
                Call::SetContinuousStates => {
                    let x: Vec<f64> = d.with_core(|core| {
                        info.continuous_states
                            .iter()
                            .map(|s| core.vars.real(s.state))
                            .collect()
                    });
                    d.set_continuous_states(&x)
                }
                Call::GetDerivatives
                | Call::GetContinuousStates
                | Call::GetNominalsOfContinuousStates => {
                    let mut out = vec![0.0; info.continuous_states.len()];
                    d.get_array(call, &mut out)
                }
                Call::GetEventIndicators => {
                    let mut out = vec![0.0; info.event_indicators];
                    d.get_array(call, &mut out)
                }
            }
        }
    }

    /// Every (state, call) pair of the state table ([`State::ALL`] × [`Call::ALL`], judged by
    /// [`Call::allowed_in`]) on a fresh instance of `M` in that state, with arguments that are
    /// valid apart from the state. Legal calls succeed (or are refused or discarded for the
    /// documented capability reasons), illegal ones return fmi2Error and log "illegal call
    /// sequence"; a call that is not OK leaves the model, variables and clock exactly as they
    /// were; afterwards fmi2SetFMUstate to the state saved before the call gives back that
    /// state (and in StepComplete the same next steps as a run that never made the call), and
    /// fmi2Reset plus a clean initialization give the clean run. fmi2FreeInstance is checked in
    /// every state too. Returns the number of pairs checked.
    pub fn walk_state_table<M: Model>(fx: &Fixture<M>) -> usize {
        let expected = fx.clean_run(2 * WALK_STEPS);
        let per_step = fx.outputs.len();
        let mut checked = 0;
        for &state in fx.interface.states() {
            for call in Call::ALL {
                if call == Call::FreeInstance {
                    let d = fx.in_state(state);
                    // SAFETY: frees the live instance once; the driver is forgotten so that
                    // its Drop does not free it again.
                    unsafe { ffi::free_instance::<M>(d.c) };
                    std::mem::forget(d);
                    checked += 1;
                    continue;
                }
                let d = fx.in_state(state);
                let before = d.model_bytes();
                let saved = (state != State::Fatal).then(|| d.snapshot());
                d.log.take();
                let status = legal_call(fx, &d, call);
                let msgs = d.log.take();
                let what = format!("{call:?} in {state:?} returned {status:?}; log {msgs:?}");
                let illegal = msgs
                    .iter()
                    .any(|m| m.text.contains("illegal call sequence"));
                if !call.allowed(fx.interface, state) {
                    assert_eq!(status, Fmi2Status::Error, "{what}: must be refused");
                    assert!(illegal, "{what}: no 'illegal call sequence' logged");
                } else if unsupported(call) {
                    assert_eq!(status, Fmi2Status::Error, "{what}");
                    assert!(
                        msgs.iter().any(|m| m.text.contains("not supported")),
                        "{what}"
                    );
                } else if discards(call) {
                    assert_eq!(status, Fmi2Status::Discard, "{what}");
                    assert!(!msgs.is_empty(), "{what}: Discard without a logged reason");
                } else {
                    assert_eq!(status, Fmi2Status::Ok, "{what}: a legal call must succeed");
                    assert!(!illegal, "{what}");
                }
                for m in &msgs {
                    if let Some(p) = message_problem(m, fx.may_panic) {
                        panic!("{what}: message {m:?}: {p}");
                    }
                }
                if status != Fmi2Status::Ok {
                    assert!(
                        msgs.iter().any(|m| m.status == status as c_int),
                        "{what}: no message with the returned status"
                    );
                    assert!(d.model_bytes() == before, "{what}: the model state changed");
                    let now = d.state();
                    match status {
                        Fmi2Status::Discard => assert_eq!(now, state, "{what}"),
                        _ if state == State::Fatal => assert_eq!(now, State::Fatal, "{what}"),
                        _ => assert_eq!(now, State::Error, "{what}"),
                    }
                }
                match saved {
                    None => assert_eq!(d.reset(), Fmi2Status::Error, "{what}: reset in Fatal"),
                    Some(saved) => {
                        assert_eq!(d.restore(&saved), Fmi2Status::Ok, "{what}: SetFMUstate");
                        assert_eq!(d.state(), state, "{what}: after SetFMUstate");
                        assert!(d.model_bytes() == before, "{what}: after SetFMUstate");
                        if state == fx.running() {
                            let next = fx.steps(&d, WALK_STEPS..2 * WALK_STEPS);
                            assert!(
                                next == expected[WALK_STEPS * per_step..],
                                "{what}: the run continued after SetFMUstate differs from a clean run"
                            );
                        }
                        d.free_state(saved);
                        assert_eq!(d.reset(), Fmi2Status::Ok, "{what}: reset");
                        fx.init(&d);
                        let again = fx.steps(&d, 0..WALK_STEPS);
                        assert!(
                            again == expected[..WALK_STEPS * per_step],
                            "{what}: the run after fmi2Reset differs from a clean run"
                        );
                    }
                }
                checked += 1;
            }
        }
        checked
    }

    /// Clean steps before a rejected call in [`check_rejected_call`], and after it.
    pub const REJECT_STEPS: usize = 50;

    /// One call that must be refused, made in the middle of a clean run: [`REJECT_STEPS`] clean
    /// steps, an FMU state saved, `prepare` (which may change inputs, e.g. to NaN, and must
    /// succeed), then `bad`. Checks that `bad` returns fmi2Error with a logged reason, leaves
    /// model, variables and clock byte for byte as they were after `prepare` and puts the
    /// instance into the error state; that fmi2SetFMUstate to the saved state (allowed there)
    /// and [`REJECT_STEPS`] more clean steps give bit for bit what a run that never made the
    /// calls gives; and that fmi2Reset and a clean initialization give the clean run again.
    pub fn check_rejected_call<M: Model>(
        fx: &Fixture<M>,
        what: &str,
        prepare: impl Fn(&Driver<M>),
        bad: impl Fn(&Driver<M>) -> Fmi2Status,
    ) {
        let clean = fx.clean_run(2 * REJECT_STEPS);
        let split = REJECT_STEPS * fx.outputs.len();
        let d = fx.driver();
        fx.init(&d);
        assert!(
            fx.steps(&d, 0..REJECT_STEPS) == clean[..split],
            "{what}: clean start"
        );
        let saved = d.snapshot();
        prepare(&d);
        assert_eq!(d.state(), fx.running(), "{what}: prepare must succeed");
        let before = d.model_bytes();
        d.log.take();
        let st = bad(&d);
        let msgs = d.log.take();
        assert_eq!(
            st,
            Fmi2Status::Error,
            "{what}: must be refused; log {msgs:?}"
        );
        assert!(
            msgs.iter().any(|m| m.status == Fmi2Status::Error as c_int),
            "{what}: refused without a logged reason"
        );
        for m in &msgs {
            assert!(message_problem(m, false).is_none(), "{what}: {m:?}");
        }
        assert_eq!(d.state(), State::Error, "{what}");
        assert!(
            d.model_bytes() == before,
            "{what}: the refused call changed the model state"
        );
        assert_eq!(
            d.restore(&saved),
            Fmi2Status::Ok,
            "{what}: SetFMUstate in Error"
        );
        d.free_state(saved);
        let resumed = fx.steps(&d, REJECT_STEPS..2 * REJECT_STEPS);
        assert!(
            resumed == clean[split..],
            "{what}: after SetFMUstate the run differs from one that never made the call"
        );
        assert_eq!(d.step(d.clock().now + 1.0, fx.h), Fmi2Status::Error);
        assert_eq!(d.reset(), Fmi2Status::Ok, "{what}: fmi2Reset in Error");
        fx.init(&d);
        assert!(
            fx.steps(&d, 0..2 * REJECT_STEPS) == clean,
            "{what}: after fmi2Reset the run differs from a clean one"
        );
    }

    // -----------------------------------------------------------------------------------------
    // Random call sequences
    // -----------------------------------------------------------------------------------------

    /// How many sequences, from which seed. [`FuzzConfig::from_env`] lets `FUZZ_SEED`,
    /// `FUZZ_SEQUENCES` and `FUZZ_FIRST` (index of the first sequence, to replay one that
    /// failed) override the test's defaults.
    #[derive(Debug, Clone, Copy)]
    pub struct FuzzConfig {
        pub seed: u64,
        pub sequences: u64,
        pub first: u64,
        /// Calls per sequence: uniform in 1..=max_len.
        pub max_len: usize,
    }

    fn parse_u64(s: &str) -> Option<u64> {
        let s = s.trim().replace('_', "");
        match s.strip_prefix("0x") {
            Some(hex) => u64::from_str_radix(hex, 16).ok(),
            None => s.parse().ok(),
        }
    }

    impl FuzzConfig {
        pub fn from_env(seed: u64, sequences: u64) -> Self {
            let var = |n: &str| std::env::var(n).ok().and_then(|v| parse_u64(&v));
            FuzzConfig {
                seed: var("FUZZ_SEED").unwrap_or(seed),
                sequences: var("FUZZ_SEQUENCES").unwrap_or(sequences),
                first: var("FUZZ_FIRST").unwrap_or(0),
                max_len: 40,
            }
        }
    }

    /// [`walk_state_table`], asserting that it checked every (state, call) pair of the
    /// fixture's interface.
    pub fn assert_whole_state_table<M: Model>(fx: &Fixture<M>) {
        let n = walk_state_table(fx);
        assert_eq!(n, fx.interface.states().len() * Call::ALL.len());
    }

    /// [`fuzz`] for a model that neither panics nor fails fatally (an FMU crate's): nothing
    /// panicked or returned fmi2Fatal, and a run of at least `sequences` (what the environment
    /// does not override) made every pair but the unreachable fatal row and enough clean steps.
    pub fn assert_fuzz_clean<M: Model>(name: &str, fx: &Fixture<M>, seed: u64) {
        const SEQUENCES: u64 = 100_000;
        let report = fuzz(fx, FuzzConfig::from_env(seed, SEQUENCES));
        println!("{name}: {report}");
        assert_eq!(report.panics_caught, 0, "{report}");
        assert_eq!(report.by_status[Fmi2Status::Fatal as usize], 0, "{report}");
        if report.sequences >= SEQUENCES {
            let missing = report.missing_pairs();
            assert!(
                missing.iter().all(|(s, _)| *s == State::Fatal),
                "{missing:?}"
            );
            // A Model Exchange step takes six calls in the right states, a CS step two.
            let enough = match fx.interface {
                Interface::CoSimulation => 50_000,
                Interface::ModelExchange => 15_000,
            };
            assert!(report.steps_ok > enough, "{report}");
        }
    }

    /// What a fuzz run did.
    #[derive(Debug, Clone)]
    pub struct FuzzReport {
        pub interface: Interface,
        pub sequences: u64,
        pub calls: u64,
        /// Calls by returned status (OK, Warning, Discard, Error, Fatal, Pending).
        pub by_status: [u64; 6],
        /// Calls by (state before the call, call), indexed as State::ALL × Call::ALL.
        pub pairs: [[u64; 41]; 8],
        pub steps_ok: u64,
        pub restores_compared: u64,
        pub instantiations: u64,
        pub hostile_instantiations: u64,
        pub panics_caught: u64,
    }

    impl FuzzReport {
        fn new(interface: Interface) -> Self {
            FuzzReport {
                interface,
                sequences: 0,
                calls: 0,
                by_status: [0; 6],
                pairs: [[0; 41]; 8],
                steps_ok: 0,
                restores_compared: 0,
                instantiations: 0,
                hostile_instantiations: 0,
                panics_caught: 0,
            }
        }

        /// The (state, call) pairs of the fuzzed interface's states never made.
        pub fn missing_pairs(&self) -> Vec<(State, Call)> {
            let mut out = Vec::new();
            for (i, s) in State::ALL.iter().enumerate() {
                if !self.interface.states().contains(s) {
                    continue;
                }
                for (j, c) in Call::ALL.iter().enumerate() {
                    if self.pairs[i][j] == 0 {
                        out.push((*s, *c));
                    }
                }
            }
            out
        }
    }

    impl fmt::Display for FuzzReport {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            let all = self.interface.states().len() * Call::ALL.len();
            let covered = all - self.missing_pairs().len();
            write!(
                f,
                "{} sequences, {} calls (OK {}, Discard {}, Error {}, Fatal {}), {} successful steps, \
                 {} restores compared with a clean witness, {} instantiations + {} hostile \
                 fmi2Instantiate calls, {} panics caught, state-table pairs made {covered}/{all} ({:?})",
                self.sequences,
                self.calls,
                self.by_status[0],
                self.by_status[2],
                self.by_status[3],
                self.by_status[4],
                self.steps_ok,
                self.restores_compared,
                self.instantiations,
                self.hostile_instantiations,
                self.panics_caught,
                self.interface,
            )
        }
    }

    fn state_index(s: State) -> usize {
        State::ALL.iter().position(|x| *x == s).unwrap_or(0)
    }
    fn call_index(c: Call) -> usize {
        Call::ALL.iter().position(|x| *x == c).unwrap_or(0)
    }

    /// Relative frequency of each call among the random (not "progress") operations.
    const CALL_WEIGHTS: &[(Call, usize)] = &[
        (Call::DoStep, 12),
        (Call::SetReal, 10),
        (Call::GetReal, 5),
        (Call::SetInteger, 4),
        (Call::GetInteger, 2),
        (Call::SetBoolean, 2),
        (Call::GetBoolean, 2),
        (Call::SetString, 1),
        (Call::GetString, 1),
        (Call::GetFmuState, 4),
        (Call::SetFmuState, 4),
        (Call::FreeFmuState, 2),
        (Call::SerializedFmuStateSize, 2),
        (Call::SerializeFmuState, 3),
        (Call::DeSerializeFmuState, 4),
        (Call::SetDebugLogging, 2),
        (Call::SetupExperiment, 2),
        (Call::EnterInitializationMode, 2),
        (Call::ExitInitializationMode, 2),
        (Call::Terminate, 1),
        (Call::Reset, 1),
        (Call::GetDirectionalDerivative, 1),
        (Call::SetRealInputDerivatives, 1),
        (Call::GetRealOutputDerivatives, 1),
        (Call::CancelStep, 1),
        (Call::GetStatus, 1),
        (Call::GetRealStatus, 1),
        (Call::GetIntegerStatus, 1),
        (Call::GetBooleanStatus, 1),
        (Call::GetStringStatus, 1),
        (Call::EnterEventMode, 3),
        (Call::NewDiscreteStates, 5),
        (Call::EnterContinuousTimeMode, 3),
        (Call::CompletedIntegratorStep, 2),
        (Call::SetTime, 6),
        (Call::SetContinuousStates, 6),
        (Call::GetDerivatives, 5),
        (Call::GetEventIndicators, 2),
        (Call::GetContinuousStates, 2),
        (Call::GetNominalsOfContinuousStates, 2),
    ];

    /// Reals a hostile importer passes.
    const NASTY_REALS: &[f64] = &[
        f64::NAN,
        -f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e300,
        -1e300,
        f64::MAX,
        f64::MIN,
        0.0,
        -0.0,
        f64::MIN_POSITIVE,
        5e-324,
        -5e-324,
        1e-300,
        -1.0,
        1.0,
        2.0,
        1.5,
        3.15,
        -3.15,
        1e6,
    ];
    const NASTY_INTS: &[i32] = &[
        i32::MIN,
        i32::MIN + 1,
        -1,
        0,
        1,
        2,
        3,
        4,
        5,
        7,
        100,
        i32::MAX,
    ];
    /// Counts that cannot be real arrays: only ever passed with NULL pointers.
    const HUGE_COUNTS: &[usize] = &[
        1 << 20,
        1 << 40,
        isize::MAX as usize,
        isize::MAX as usize + 1,
        usize::MAX,
    ];
    const JUNK_CATEGORIES: &[&CStr] = &[
        c"logNonsense",
        c"%s%s%s%s%n",
        c"#r0# and ##",
        c"",
        c"logall",
        c"LOGEVENTS",
    ];

    /// How the arrays of a get or set call are passed.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum Arrays {
        /// Both arrays as long as the count.
        Valid,
        NullVr,
        NullValue,
        /// Count 0 with both NULL (legal: nothing to do).
        EmptyNull,
        /// A count no array can have, both NULL.
        HugeNull(usize),
    }

    struct Checkpoint {
        state: Fmi2FmuState,
        blob: Vec<u8>,
        bytes: Vec<u8>,
    }

    /// State of the call before it was made.
    struct Before {
        state: State,
        bytes: Vec<u8>,
    }

    struct Fuzzer<'a, M: Model> {
        fx: &'a Fixture<M>,
        cfg: FuzzConfig,
        rng: Rng,
        d: Driver<M>,
        /// Second instance: restores the checkpoints' serialized copies, and frees states.
        witness: Driver<M>,
        /// A persistent FMU state, overwritten in place by fmi2GetFMUstate to compare states.
        probe: Fmi2FmuState,
        /// Live FMU states made by the fuzzed instance.
        pool: Vec<Fmi2FmuState>,
        /// Serialized states made by the fuzzed instance.
        blobs: Vec<Vec<u8>>,
        checkpoint: Option<Checkpoint>,
        /// Which declared log categories are enabled (mirrors fmi2SetDebugLogging).
        log_on: Vec<bool>,
        /// The declared log categories as C strings.
        declared: Vec<CString>,
        /// Model bytes of a fresh instance.
        fresh: Vec<u8>,
        /// Output bits of a clean initialization and one clean step.
        expected: Vec<u64>,
        /// Clean steps made in this sequence (index into `input_values`).
        k: usize,
        seq: u64,
        trace: Vec<String>,
        report: FuzzReport,
    }

    /// Runs `cfg.sequences` seeded random call sequences on one instance of `M` (re-made only
    /// when a sequence frees it or it failed fatally). Every call is checked: an illegal one
    /// returns fmi2Error and logs "illegal call sequence"; a refused (Error) or discarded call
    /// leaves model, variables and clock unchanged (FMU states taken before and after compare
    /// equal byte for byte); state transitions of successful calls are the table's; values read
    /// back are the values stored; every non-OK status comes with a message in the matching
    /// category (when enabled), and no message is sent in a disabled category or contains an
    /// unescaped '#'. After each sequence: fmi2SetFMUstate to a checkpoint taken during it
    /// gives the same next steps as a second instance that deserialized the checkpoint's blob
    /// and never saw the sequence; fmi2Reset gives the fresh instance's state; a clean
    /// initialization and step give the clean result. Panics with the seed, the sequence and
    /// its calls at the first violation.
    pub fn fuzz<M: Model>(fx: &Fixture<M>, cfg: FuzzConfig) -> FuzzReport {
        let mut f = Fuzzer::new(fx, cfg);
        for i in cfg.first..cfg.first.saturating_add(cfg.sequences) {
            f.sequence(i);
        }
        f.close()
    }

    impl<'a, M: Model> Fuzzer<'a, M> {
        fn new(fx: &'a Fixture<M>, cfg: FuzzConfig) -> Self {
            let d = fx.driver();
            let fresh = d.model_bytes();
            let expected = fx.clean_run(1);
            let witness = fx.driver();
            let mut probe: Fmi2FmuState = null_mut();
            // SAFETY: live instance; out-pointer to a null state.
            let st = unsafe { ffi::get_fmu_state::<M>(witness.c, &mut probe) };
            assert_eq!(st, Fmi2Status::Ok);
            Fuzzer {
                fx,
                cfg,
                rng: Rng::new(cfg.seed),
                d,
                witness,
                probe,
                pool: Vec::new(),
                blobs: Vec::new(),
                checkpoint: None,
                log_on: vec![true; M::info().log_categories.len()],
                declared: M::info()
                    .log_categories
                    .iter()
                    .map(|c| CString::new(*c).expect("no NUL in a category name"))
                    .collect(),
                fresh,
                expected,
                k: 0,
                seq: 0,
                trace: Vec::new(),
                report: FuzzReport::new(fx.interface),
            }
        }

        fn close(self) -> FuzzReport {
            let mut p = self.probe;
            // SAFETY: live instance and a state this model made.
            let st = unsafe { ffi::free_fmu_state::<M>(self.witness.c, &mut p) };
            assert_eq!(st, Fmi2Status::Ok);
            self.report.clone()
        }

        #[track_caller]
        fn ensure(&self, ok: bool, what: impl FnOnce() -> String) {
            if !ok {
                let tail = self.trace.len().saturating_sub(80);
                panic!(
                    "fuzz violation in sequence {} (replay: FUZZ_SEED={:#x} FUZZ_FIRST={} FUZZ_SEQUENCES=1): {}\ncalls of the sequence:\n  {}",
                    self.seq,
                    self.cfg.seed,
                    self.seq,
                    what(),
                    self.trace[tail..].join("\n  ")
                );
            }
        }

        fn sequence(&mut self, i: u64) {
            self.seq = i;
            self.rng = Rng::new(self.cfg.seed ^ i.wrapping_mul(0xD1B5_4A32_D192_ED03));
            self.rng.next_u64();
            self.trace.clear();
            self.k = 0;
            let len = 1 + self.rng.below(self.cfg.max_len);
            for _ in 0..len {
                let state = self.d.state();
                let progress = match state {
                    State::StepComplete | State::EventMode | State::ContinuousTimeMode => 35,
                    // Rarely entered: stay long enough to make every call there.
                    State::Terminated => 30,
                    State::Fatal => 15,
                    _ => 55,
                };
                if self.rng.chance(progress) {
                    self.progress();
                } else if self.rng.below(1000) < 5 {
                    self.hostile_instantiate();
                } else if self.rng.below(1000) < 3 {
                    self.reinstantiate();
                } else {
                    // Mostly calls the table allows here, so that the deeper states are
                    // fuzzed too; the rest are anything.
                    // (In the fatal state nothing of the list is allowed: anything, then.)
                    let legal = self.rng.chance(70) && state != State::Fatal;
                    let choices: Vec<(Call, usize)> = CALL_WEIGHTS
                        .iter()
                        .copied()
                        .filter(|(c, _)| !legal || c.allowed(self.fx.interface, state))
                        // The other interface's functions are only refused: rarely made.
                        .map(|(c, w)| match c.interface() {
                            Some(i) if i != self.fx.interface => (c, 1),
                            _ => (c, w),
                        })
                        .collect();
                    let total: usize = choices.iter().map(|(_, w)| w).sum();
                    let mut r = self.rng.below(total);
                    for (call, w) in choices {
                        if r < w {
                            self.random_call(call);
                            break;
                        }
                        r -= w;
                    }
                }
            }
            self.finish();
            self.report.sequences += 1;
        }

        /// Model bytes of the fuzzed instance now, through the probe FMU state.
        fn bytes(&mut self) -> Vec<u8> {
            if self.d.state() == State::Fatal {
                return self.d.with_core(model_bytes);
            }
            // SAFETY: live instance; the probe is a live state of this model, overwritten.
            let st = unsafe { ffi::get_fmu_state::<M>(self.d.c, &mut self.probe) };
            self.ensure(st == Fmi2Status::Ok, || {
                format!("fmi2GetFMUstate for a comparison returned {st:?}")
            });
            // SAFETY: the probe is a live snapshot of this model.
            let snap = unsafe { &*(self.probe as *const Snapshot<M>) };
            model_bytes(snap.core())
        }

        /// The Integer values (or, unless `integers`, the Boolean ones as 0 or 1) the core holds
        /// at `vrs`.
        fn stored_ints(&self, integers: bool, vrs: &[u32]) -> Vec<c_int> {
            self.d.with_core(|core| {
                vrs.iter()
                    .map(|vr| {
                        if integers {
                            core.vars.integer(IntegerRef(*vr))
                        } else {
                            c_int::from(core.vars.boolean(BooleanRef(*vr)))
                        }
                    })
                    .collect()
            })
        }

        fn before(&mut self) -> Before {
            let bytes = self.bytes();
            self.d.log.take();
            Before {
                state: self.d.state(),
                bytes,
            }
        }

        fn logging(&self, category: &str) -> bool {
            let cats = M::info().log_categories;
            let on = |name: &str| {
                cats.iter()
                    .position(|c| *c == name)
                    .is_some_and(|i| self.log_on[i])
            };
            on(category) || on("logAll")
        }

        /// The checks every call gets. `expect` is the state a successful call leads to.
        fn after(&mut self, call: Call, pre: &Before, st: Fmi2Status, desc: String, expect: State) {
            self.trace
                .push(format!("[{:?}] {desc} -> {st:?}", pre.state));
            let msgs = self.d.log.take();
            let now = self.d.state();
            self.report.calls += 1;
            self.report.by_status[st as usize] += 1;
            self.report.pairs[state_index(pre.state)][call_index(call)] += 1;
            for m in &msgs {
                if m.text.contains("internal error (panic") {
                    self.report.panics_caught += 1;
                }
                let problem = message_problem(m, self.fx.may_panic).or_else(|| {
                    (!self.logging(&m.category))
                        .then(|| format!("sent although {} is disabled", m.category))
                });
                self.ensure(problem.is_none(), || format!("message {m:?}: {problem:?}"));
            }
            if st != Fmi2Status::Ok && self.logging(category_of(st as c_int)) {
                self.ensure(msgs.iter().any(|m| m.status == st as c_int), || {
                    format!("{st:?} without a logged reason: {msgs:?}")
                });
            }
            if !call.allowed(self.fx.interface, pre.state) {
                self.ensure(st == Fmi2Status::Error, || {
                    "an illegal call was not refused".into()
                });
                if self.logging("logStatusError") {
                    self.ensure(
                        msgs.iter()
                            .any(|m| m.text.contains("illegal call sequence")),
                        || format!("no 'illegal call sequence' logged: {msgs:?}"),
                    );
                }
            }
            match st {
                Fmi2Status::Ok => self.ensure(now == expect, || {
                    format!("state after success is {now:?}, expected {expect:?}")
                }),
                Fmi2Status::Discard => {
                    self.ensure(now == pre.state, || format!("Discard moved to {now:?}"))
                }
                Fmi2Status::Error => {
                    let want = if pre.state == State::Fatal {
                        State::Fatal
                    } else {
                        State::Error
                    };
                    self.ensure(now == want, || format!("state after Error is {now:?}"));
                }
                Fmi2Status::Fatal => {
                    self.ensure(self.fx.may_fail_fatally, || {
                        "fmi2Fatal from a model that must never fail fatally".into()
                    });
                    self.ensure(now == State::Fatal, || {
                        format!("state after Fatal is {now:?}")
                    });
                }
                _ => self.ensure(false, || format!("status {st:?} is never returned")),
            }
            let pure = matches!(
                call,
                Call::GetFmuState
                    | Call::FreeFmuState
                    | Call::SerializedFmuStateSize
                    | Call::SerializeFmuState
                    | Call::DeSerializeFmuState
                    | Call::SetDebugLogging
                    | Call::GetStatus
                    | Call::GetRealStatus
                    | Call::GetIntegerStatus
                    | Call::GetBooleanStatus
                    | Call::GetStringStatus
                    | Call::GetString
                    | Call::GetNominalsOfContinuousStates
                    | Call::GetEventIndicators
                    | Call::CompletedIntegratorStep
            ) || (matches!(
                call,
                Call::GetReal | Call::GetInteger | Call::GetBoolean | Call::GetContinuousStates
            ) && !matches!(
                // Reads there bring the calculated outputs up to date first.
                pre.state,
                State::InitializationMode | State::EventMode | State::ContinuousTimeMode
            ));
            if st != Fmi2Status::Ok || pure {
                let bytes = self.bytes();
                self.ensure(bytes == pre.bytes, || {
                    format!("the call returned {st:?} but changed the model, variables or clock")
                });
            }
        }

        fn real(&mut self) -> f64 {
            match self.rng.below(10) {
                0..=3 => self.rng.pick(NASTY_REALS),
                4..=6 => {
                    let v = (self.fx.input_values)(self.rng.below(100));
                    v[self.rng.below(v.len())]
                }
                _ => self.rng.uniform(-20.0, 20.0),
            }
        }

        fn int(&mut self) -> i32 {
            if self.rng.chance(60) {
                self.rng.pick(NASTY_INTS)
            } else {
                self.rng.next_u64() as i32
            }
        }

        /// Value references for a type with `n` variables: mostly valid, some just past the
        /// end or far out, repeats allowed.
        fn vrs(&mut self, n: usize) -> Vec<u32> {
            let len = self.rng.pick(&[0, 1, 1, 1, 2, 3, 5, 8]);
            (0..len)
                .map(|_| match self.rng.below(20) {
                    0..=15 if n > 0 => self.rng.below(n) as u32,
                    16 => n as u32,
                    17 => u32::MAX,
                    18 => 1 << 31,
                    _ => (n + 1 + self.rng.below(1000)) as u32,
                })
                .collect()
        }

        /// Value references for a set call: like [`Fuzzer::vrs`], but mostly of variables that
        /// may be set in the current state, so that sets get past the checks often enough.
        fn settable_vrs<T>(&mut self, info: &[crate::info::VariableInfo<T>]) -> Vec<u32> {
            let mut vrs = self.vrs(info.len());
            if self.rng.chance(60) {
                let state = self.d.state();
                let ok: Vec<u32> = (0..info.len() as u32)
                    .filter(|vr| check_set(&info[*vr as usize], state).is_ok())
                    .collect();
                if !ok.is_empty() {
                    for vr in vrs.iter_mut() {
                        if self.rng.chance(90) {
                            *vr = self.rng.pick(&ok);
                        }
                    }
                }
            }
            vrs
        }

        fn arrays(&mut self, len: usize) -> Arrays {
            match self.rng.below(20) {
                0 if len > 0 => Arrays::NullVr,
                1 if len > 0 => Arrays::NullValue,
                2 => Arrays::EmptyNull,
                3 => Arrays::HugeNull(self.rng.pick(HUGE_COUNTS)),
                _ => Arrays::Valid,
            }
        }

        /// Pointers and count for `vrs` and `values` as `mode` says.
        fn raw<T, U>(mode: Arrays, vrs: &[T], values: *mut U) -> (*const T, usize, *mut U) {
            match mode {
                Arrays::Valid => (vrs.as_ptr(), vrs.len(), values),
                Arrays::NullVr => (null(), vrs.len(), values),
                Arrays::NullValue => (vrs.as_ptr(), vrs.len(), null_mut()),
                Arrays::EmptyNull => (null(), 0, null_mut()),
                Arrays::HugeNull(n) => (null(), n, null_mut()),
            }
        }

        fn random_call(&mut self, call: Call) {
            let info = M::info();
            let c = self.d.c;
            match call {
                Call::GetReal => {
                    let vrs = self.vrs(info.reals.len());
                    let mode = self.arrays(vrs.len());
                    let mut out = vec![0.5f64; vrs.len()];
                    let (vp, n, op) = Self::raw(mode, &vrs, out.as_mut_ptr());
                    let pre = self.before();
                    // SAFETY: live instance; non-null arrays hold `n` elements.
                    let st = unsafe { ffi::get_real::<M>(c, vp, n, op) };
                    self.after(
                        call,
                        &pre,
                        st,
                        format!("GetReal {vrs:?} {mode:?}"),
                        pre.state,
                    );
                    if st == Fmi2Status::Ok && mode == Arrays::Valid {
                        let want: Vec<u64> = self.d.with_core(|core| {
                            vrs.iter()
                                .map(|vr| core.vars.real(RealRef(*vr)).to_bits())
                                .collect()
                        });
                        let got: Vec<u64> = out.iter().map(|v| v.to_bits()).collect();
                        self.ensure(got == want, || format!("read {out:?}"));
                    }
                }
                Call::GetInteger | Call::GetBoolean => {
                    let n_vars = if call == Call::GetInteger {
                        info.integers.len()
                    } else {
                        info.booleans.len()
                    };
                    let vrs = self.vrs(n_vars);
                    let mode = self.arrays(vrs.len());
                    let mut out = vec![-7 as c_int; vrs.len()];
                    let (vp, n, op) = Self::raw(mode, &vrs, out.as_mut_ptr());
                    let pre = self.before();
                    // SAFETY: live instance; non-null arrays hold `n` elements.
                    let st = unsafe {
                        if call == Call::GetInteger {
                            ffi::get_integer::<M>(c, vp, n, op)
                        } else {
                            ffi::get_boolean::<M>(c, vp, n, op)
                        }
                    };
                    self.after(
                        call,
                        &pre,
                        st,
                        format!("{call:?} {vrs:?} {mode:?}"),
                        pre.state,
                    );
                    if st == Fmi2Status::Ok && mode == Arrays::Valid {
                        let want = self.stored_ints(call == Call::GetInteger, &vrs);
                        self.ensure(out == want, || format!("read {out:?}, stored {want:?}"));
                    }
                }
                Call::SetReal => {
                    let vrs = self.settable_vrs(info.reals);
                    let mut values: Vec<f64> = (0..vrs.len()).map(|_| self.real()).collect();
                    self.set_reals(vrs, &mut values);
                }
                Call::SetInteger | Call::SetBoolean => {
                    let vrs = if call == Call::SetInteger {
                        self.settable_vrs(info.integers)
                    } else {
                        self.settable_vrs(info.booleans)
                    };
                    let mut values: Vec<c_int> = (0..vrs.len()).map(|_| self.int()).collect();
                    let mode = self.arrays(vrs.len());
                    let (vp, n, value) = Self::raw(mode, &vrs, values.as_mut_ptr());
                    let pre = self.before();
                    // SAFETY: live instance; non-null arrays hold `n` elements.
                    let st = unsafe {
                        if call == Call::SetInteger {
                            ffi::set_integer::<M>(c, vp, n, value)
                        } else {
                            ffi::set_boolean::<M>(c, vp, n, value)
                        }
                    };
                    self.after(
                        call,
                        &pre,
                        st,
                        format!("{call:?} {vrs:?}={values:?} {mode:?}"),
                        pre.state,
                    );
                    if st == Fmi2Status::Ok && mode == Arrays::Valid {
                        let stored = self.stored_ints(call == Call::SetInteger, &vrs);
                        for (i, vr) in vrs.iter().enumerate() {
                            let last = vrs.iter().rposition(|x| x == vr).unwrap_or(i);
                            let want = if call == Call::SetInteger {
                                values[last]
                            } else {
                                c_int::from(values[last] != 0)
                            };
                            self.ensure(stored[i] == want, || {
                                format!("stored {stored:?} after setting {values:?}")
                            });
                        }
                    }
                }
                Call::GetString | Call::SetString => {
                    let vrs = self.vrs(3);
                    let mut strings: Vec<Fmi2String> = vec![c"a %s #".as_ptr(); vrs.len()];
                    let mode = self.arrays(vrs.len());
                    let (vp, n, sp) = Self::raw(mode, &vrs, strings.as_mut_ptr());
                    let pre = self.before();
                    // SAFETY: live instance; non-null arrays hold `n` elements.
                    let st = unsafe {
                        if call == Call::GetString {
                            ffi::get_string::<M>(c, vp, n, sp)
                        } else {
                            ffi::set_string::<M>(c, vp, n, sp)
                        }
                    };
                    self.after(
                        call,
                        &pre,
                        st,
                        format!("{call:?} {vrs:?} {mode:?}"),
                        pre.state,
                    );
                }
                Call::DoStep => {
                    let now = self.d.clock().now;
                    let t = match self.rng.below(20) {
                        0 => self.rng.pick(NASTY_REALS),
                        1 => now + self.rng.pick(&[1.0, -1.0, 1e-6, -1e-6]) * self.fx.h,
                        2 => now + 1e-12 * now.abs().max(1.0),
                        _ => now,
                    };
                    let h = self.step_size();
                    self.step(t, h);
                }
                Call::GetFmuState => self.get_fmu_state(),
                Call::SetFmuState => {
                    let s = if self.pool.is_empty() || self.rng.chance(5) {
                        null_mut()
                    } else {
                        self.pool[self.rng.below(self.pool.len())]
                    };
                    self.set_fmu_state(s);
                }
                Call::FreeFmuState => self.free_fmu_state(),
                Call::SerializedFmuStateSize => {
                    let s = self.some_state();
                    let mut size = 0usize;
                    let size_ptr: *mut usize = if self.rng.chance(5) {
                        null_mut()
                    } else {
                        &mut size
                    };
                    let pre = self.before();
                    // SAFETY: live instance; `s` null or a live state; `size_ptr` null or valid.
                    let st = unsafe { ffi::serialized_fmu_state_size::<M>(c, s, size_ptr) };
                    let desc = format!("SerializedFMUstateSize {s:?} size_ptr {size_ptr:?}");
                    self.after(call, &pre, st, desc, pre.state);
                    if st == Fmi2Status::Ok {
                        self.ensure(size > 40, || format!("size {size}"));
                    }
                }
                Call::SerializeFmuState => self.serialize(),
                Call::DeSerializeFmuState => self.deserialize(),
                Call::SetDebugLogging => self.set_debug_logging(),
                Call::SetupExperiment => {
                    let tol_def = self.rng.below(2) as Fmi2Boolean;
                    let tol = self.real();
                    let start = if self.rng.chance(70) {
                        0.0
                    } else {
                        self.real()
                    };
                    let stop_def = self.rng.below(2) as Fmi2Boolean;
                    let stop = if self.rng.chance(70) {
                        start
                            + self
                                .rng
                                .pick(&[0.0, self.fx.h, 10.0 * self.fx.h, 1.0, 20.0, 1e6])
                    } else {
                        self.real()
                    };
                    self.setup_experiment(tol_def, tol, start, stop_def, stop);
                }
                Call::EnterInitializationMode => self.simple(call),
                Call::ExitInitializationMode => self.simple(call),
                Call::Terminate => self.simple(call),
                Call::Reset => self.simple(call),
                Call::FreeInstance => self.reinstantiate(),
                Call::GetDirectionalDerivative
                | Call::SetRealInputDerivatives
                | Call::GetRealOutputDerivatives
                | Call::CancelStep => {
                    let pre = self.before();
                    // SAFETY: live instance.
                    let st = unsafe { ffi::unsupported::<M>(c, call, "fuzz") };
                    self.after(call, &pre, st, format!("{call:?}"), pre.state);
                }
                Call::GetStatus
                | Call::GetRealStatus
                | Call::GetIntegerStatus
                | Call::GetBooleanStatus
                | Call::GetStringStatus => self.get_status(call),
                Call::EnterEventMode
                | Call::NewDiscreteStates
                | Call::EnterContinuousTimeMode
                | Call::CompletedIntegratorStep
                | Call::SetTime
                | Call::SetContinuousStates
                | Call::GetDerivatives
                | Call::GetEventIndicators
                | Call::GetContinuousStates
                | Call::GetNominalsOfContinuousStates => {
                    self.me_call(call, true);
                }
            }
        }

        /// The continuous states the core holds now.
        fn stored_states(&self) -> Vec<f64> {
            self.d.with_core(|core| {
                M::info()
                    .continuous_states
                    .iter()
                    .map(|s| core.vars.real(s.state))
                    .collect()
            })
        }

        /// An array length for an ME call that expects `n`: mostly `n`, sometimes wrong.
        fn me_len(&mut self, n: usize, hostile: bool) -> usize {
            if !hostile || self.rng.chance(80) {
                return n;
            }
            match self.rng.below(4) {
                0 => n + 1,
                1 => n.saturating_sub(1),
                2 => 0,
                _ => self.rng.pick(HUGE_COUNTS),
            }
        }

        /// One Model Exchange call with checked outcome; `hostile` arguments or those of a
        /// clean importer (whose time step is `fx.h`).
        fn me_call(&mut self, call: Call, hostile: bool) -> Fmi2Status {
            let info = M::info();
            let c = self.d.c;
            let nx = info.continuous_states.len();
            let now = self.d.clock().now;
            let h = self.fx.h;
            let no_ptr = hostile && self.rng.chance(5);
            let pre_state = self.d.state();
            let expect = match call {
                Call::EnterEventMode => State::EventMode,
                Call::EnterContinuousTimeMode => State::ContinuousTimeMode,
                _ => pre_state,
            };
            match call {
                Call::EnterEventMode | Call::EnterContinuousTimeMode => {
                    let pre = self.before();
                    // SAFETY: live instance.
                    let st = unsafe { ffi::enter_mode::<M>(c, call) };
                    self.after(call, &pre, st, format!("{call:?}"), expect);
                    st
                }
                Call::NewDiscreteStates => {
                    let mut ev = Fmi2EventInfo {
                        new_discrete_states_needed: -1,
                        terminate_simulation: -1,
                        nominals_of_continuous_states_changed: -1,
                        values_of_continuous_states_changed: -1,
                        next_event_time_defined: -1,
                        next_event_time: f64::NAN,
                    };
                    let p: *mut Fmi2EventInfo = if no_ptr { null_mut() } else { &mut ev };
                    let pre = self.before();
                    // SAFETY: live instance; `p` null or a writable event info.
                    let st = unsafe { ffi::new_discrete_states::<M>(c, p) };
                    self.after(
                        call,
                        &pre,
                        st,
                        format!("NewDiscreteStates null {no_ptr}"),
                        expect,
                    );
                    if st == Fmi2Status::Ok {
                        self.ensure(
                            ev.new_discrete_states_needed == FMI2_FALSE
                                && ev.terminate_simulation == FMI2_FALSE
                                && ev.nominals_of_continuous_states_changed == FMI2_FALSE
                                && (ev.next_event_time_defined == FMI2_FALSE
                                    || (ev.next_event_time_defined == FMI2_TRUE
                                        && ev.next_event_time > now)),
                            || format!("event info {ev:?} at t = {now}"),
                        );
                    }
                    st
                }
                Call::CompletedIntegratorStep => {
                    let (mut enter, mut term) = (-1, -1);
                    let pe: *mut Fmi2Boolean = if no_ptr { null_mut() } else { &mut enter };
                    let pre = self.before();
                    // SAFETY: live instance; `pe` null or writable, `term` writable.
                    let st = unsafe { ffi::completed_integrator_step::<M>(c, 1, pe, &mut term) };
                    self.after(
                        call,
                        &pre,
                        st,
                        format!("CompletedIntegratorStep null {no_ptr}"),
                        expect,
                    );
                    if st == Fmi2Status::Ok {
                        self.ensure(enter == FMI2_FALSE && term == FMI2_FALSE, || {
                            format!("enterEventMode {enter}, terminateSimulation {term}")
                        });
                    }
                    st
                }
                Call::SetTime => {
                    let t = if !hostile {
                        now + h
                    } else {
                        match self.rng.below(10) {
                            0..=1 => self.rng.pick(NASTY_REALS),
                            2 => now - h,
                            3 => now,
                            _ => now + h * self.rng.pick(&[1.0, 0.5, 2.0, 1e-6]),
                        }
                    };
                    let pre = self.before();
                    // SAFETY: live instance.
                    let st = unsafe { ffi::set_time::<M>(c, t) };
                    self.after(call, &pre, st, format!("SetTime {t:e}"), expect);
                    if st == Fmi2Status::Ok {
                        let got = self.d.clock().now;
                        self.ensure(got.to_bits() == t.to_bits(), || {
                            format!("clock {got} after SetTime {t}")
                        });
                    }
                    st
                }
                Call::SetContinuousStates => {
                    let mut x = self.stored_states();
                    if hostile {
                        for v in x.iter_mut() {
                            match self.rng.below(10) {
                                0 => *v = self.rng.pick(NASTY_REALS),
                                1..=3 => *v += self.rng.uniform(-1.0, 1.0),
                                _ => {}
                            }
                        }
                    }
                    let n = self.me_len(nx, hostile);
                    let mut buf = x.clone();
                    buf.resize(if n <= nx + 1 { n.max(nx) } else { nx }, 0.0);
                    let p = if no_ptr || n > buf.len() {
                        null()
                    } else {
                        buf.as_ptr()
                    };
                    let pre = self.before();
                    // SAFETY: live instance; `p` null or `n` readable elements.
                    let st = unsafe { ffi::set_continuous_states::<M>(c, p, n) };
                    self.after(
                        call,
                        &pre,
                        st,
                        format!("SetContinuousStates {x:?} n {n} null {}", p.is_null()),
                        expect,
                    );
                    if st == Fmi2Status::Ok {
                        let stored = self.stored_states();
                        let same = stored
                            .iter()
                            .zip(&buf)
                            .all(|(a, b)| a.to_bits() == b.to_bits());
                        self.ensure(same && n == nx, || {
                            format!("stored {stored:?} after setting {buf:?}")
                        });
                    }
                    st
                }
                _ => {
                    let want = if call == Call::GetEventIndicators {
                        info.event_indicators
                    } else {
                        nx
                    };
                    let n = self.me_len(want, hostile);
                    let mut out = vec![0.25f64; if n <= want + 1 { n } else { 0 }];
                    let p = if no_ptr || n > out.len() {
                        null_mut()
                    } else {
                        out.as_mut_ptr()
                    };
                    let pre = self.before();
                    // SAFETY: live instance; `p` null or `n` writable elements.
                    let st = unsafe { ffi::get_real_array::<M>(c, call, p, n) };
                    self.after(
                        call,
                        &pre,
                        st,
                        format!("{call:?} n {n} null {}", p.is_null()),
                        expect,
                    );
                    if st == Fmi2Status::Ok {
                        self.ensure(n == want, || {
                            format!("{call:?} accepted n = {n}, expected {want}")
                        });
                        match call {
                            Call::GetContinuousStates => {
                                let stored = self.stored_states();
                                self.ensure(stored == out, || {
                                    format!("read {out:?}, stored {stored:?}")
                                });
                            }
                            Call::GetNominalsOfContinuousStates => {
                                let nominal: Vec<f64> =
                                    info.continuous_states.iter().map(|s| s.nominal).collect();
                                self.ensure(nominal == out, || format!("nominals {out:?}"));
                            }
                            _ => self.ensure(out.iter().all(|v| v.is_finite()), || {
                                format!("{call:?} gave non-finite values {out:?}")
                            }),
                        }
                    }
                    st
                }
            }
        }

        /// A clean Model Exchange step as [`Driver::me_step`] makes it, call by call with every
        /// check: from Event Mode through Continuous-Time Mode back to Event Mode at t + h.
        fn me_progress(&mut self) {
            let fx = self.fx;
            match self.d.state() {
                State::EventMode => {
                    let mut values = (fx.input_values)(self.k);
                    if self.rng.chance(10) {
                        let i = self.rng.below(values.len());
                        values[i] = self.rng.pick(NASTY_REALS);
                    }
                    self.set_reals(fx.inputs.to_vec(), &mut values);
                    if self.d.state() == State::EventMode
                        && self.me_call(Call::NewDiscreteStates, false) == Fmi2Status::Ok
                    {
                        self.me_call(Call::EnterContinuousTimeMode, false);
                    }
                }
                State::ContinuousTimeMode => {
                    let nx = M::info().continuous_states.len();
                    let x = self.stored_states();
                    let mut dx = vec![0.0; nx];
                    let pre = self.before();
                    let st = self.d.get_array(Call::GetDerivatives, &mut dx);
                    self.after(
                        Call::GetDerivatives,
                        &pre,
                        st,
                        "GetDerivatives (clean)".into(),
                        pre.state,
                    );
                    if st != Fmi2Status::Ok {
                        return;
                    }
                    if self.me_call(Call::SetTime, false) != Fmi2Status::Ok {
                        return;
                    }
                    let next: Vec<f64> = x.iter().zip(&dx).map(|(x, d)| x + fx.h * d).collect();
                    let pre = self.before();
                    let st = self.d.set_continuous_states(&next);
                    self.after(
                        Call::SetContinuousStates,
                        &pre,
                        st,
                        format!("SetContinuousStates {next:?} (clean)"),
                        pre.state,
                    );
                    if st != Fmi2Status::Ok
                        || self.me_call(Call::CompletedIntegratorStep, false) != Fmi2Status::Ok
                        || self.me_call(Call::EnterEventMode, false) != Fmi2Status::Ok
                    {
                        return;
                    }
                    self.report.steps_ok += 1;
                    self.k += 1;
                    if self.checkpoint.is_none() && self.rng.chance(20) {
                        self.take_checkpoint();
                    }
                }
                _ => {}
            }
        }

        fn step_size(&mut self) -> f64 {
            let h = self.fx.h;
            if self.rng.below(1000) < self.fx.huge_steps_per_mille {
                return self.rng.pick(&[1e300, f64::MAX, 1e6]);
            }
            match self.rng.below(20) {
                0..=11 => h * self.rng.pick(&[1.0, 1.0, 1.0, 0.5, 2.0, 0.1, 1.0 + 1e-13]),
                _ => self.rng.pick(&[
                    0.0,
                    -0.0,
                    -h,
                    -1.0,
                    f64::NAN,
                    -f64::NAN,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    5e-324,
                    1e-300,
                    1e-12,
                    f64::MIN,
                ]),
            }
        }

        fn step(&mut self, t: f64, h: f64) {
            let pre = self.before();
            let clock = self.d.clock();
            // SAFETY: live instance.
            let st = unsafe { ffi::do_step::<M>(self.d.c, t, h, self.rng.below(2) as Fmi2Boolean) };
            self.after(
                Call::DoStep,
                &pre,
                st,
                format!("DoStep t={t:e} h={h:e}"),
                State::StepComplete,
            );
            if st == Fmi2Status::Ok {
                self.report.steps_ok += 1;
                let now = self.d.clock().now;
                self.ensure(now.to_bits() == (t + h).to_bits(), || {
                    format!(
                        "clock {now} after a step from {t} over {h} (was {})",
                        clock.now
                    )
                });
                self.ensure(h > 0.0 && h.is_finite(), || {
                    format!("step of size {h} accepted")
                });
                let outputs: Vec<f64> = self.d.with_core(|core| {
                    self.fx
                        .outputs
                        .iter()
                        .map(|vr| core.vars.real(RealRef(*vr)))
                        .collect()
                });
                self.ensure(outputs.iter().all(|v| v.is_finite()), || {
                    format!("a successful step left non-finite outputs {outputs:?}")
                });
            }
        }

        fn set_reals(&mut self, vrs: Vec<u32>, values: &mut [f64]) {
            let mode = self.arrays(vrs.len());
            let (vp, n, value) = Self::raw(mode, &vrs, values.as_mut_ptr());
            let pre = self.before();
            // SAFETY: live instance; non-null arrays hold `n` elements.
            let st = unsafe { ffi::set_real::<M>(self.d.c, vp, n, value) };
            let desc = format!("SetReal {vrs:?}={values:?} {mode:?}");
            self.after(Call::SetReal, &pre, st, desc, pre.state);
            if st == Fmi2Status::Ok && mode == Arrays::Valid {
                let stored: Vec<u64> = self.d.with_core(|core| {
                    vrs.iter()
                        .map(|vr| core.vars.real(RealRef(*vr)).to_bits())
                        .collect()
                });
                for (i, vr) in vrs.iter().enumerate() {
                    let last = vrs.iter().rposition(|x| x == vr).unwrap_or(i);
                    self.ensure(stored[i] == values[last].to_bits(), || {
                        format!("stored value of {vr} is not the last one set")
                    });
                }
            }
        }

        fn simple(&mut self, call: Call) {
            let c = self.d.c;
            let pre = self.before();
            // SAFETY: live instance.
            let st = unsafe {
                match call {
                    Call::EnterInitializationMode => ffi::enter_initialization_mode::<M>(c),
                    Call::ExitInitializationMode => ffi::exit_initialization_mode::<M>(c),
                    Call::Terminate => ffi::terminate::<M>(c),
                    _ => ffi::reset::<M>(c),
                }
            };
            let expect = match call {
                Call::EnterInitializationMode => State::InitializationMode,
                Call::ExitInitializationMode => self.fx.running(),
                Call::Terminate => State::Terminated,
                _ => State::Instantiated,
            };
            self.after(call, &pre, st, format!("{call:?}"), expect);
            if call == Call::Reset && st == Fmi2Status::Ok {
                let bytes = self.bytes();
                self.ensure(bytes == self.fresh, || {
                    "fmi2Reset did not give the fresh instance's state".into()
                });
            }
        }

        fn setup_experiment(
            &mut self,
            tol_def: Fmi2Boolean,
            tol: f64,
            start: f64,
            stop_def: Fmi2Boolean,
            stop: f64,
        ) {
            let pre = self.before();
            // SAFETY: live instance.
            let st = unsafe {
                ffi::setup_experiment::<M>(self.d.c, tol_def, tol, start, stop_def, stop)
            };
            let desc = format!(
                "SetupExperiment tol {tol_def}/{tol:e} start {start:e} stop {stop_def}/{stop:e}"
            );
            self.after(Call::SetupExperiment, &pre, st, desc, pre.state);
            if st == Fmi2Status::Ok {
                let clock = self.d.clock();
                self.ensure(
                    clock.experiment_set && clock.now.to_bits() == start.to_bits(),
                    || format!("clock {clock:?}"),
                );
            }
        }

        /// A live state of the pool, or (rarely, or when there is none) NULL.
        fn some_state(&mut self) -> Fmi2FmuState {
            if self.pool.is_empty() || self.rng.chance(5) {
                null_mut()
            } else {
                self.pool[self.rng.below(self.pool.len())]
            }
        }

        fn keep_or_free(&mut self, s: Fmi2FmuState) {
            if self.pool.len() < 4 {
                self.pool.push(s);
            } else {
                self.free_by_witness(s);
            }
        }

        fn free_by_witness(&mut self, s: Fmi2FmuState) {
            let mut p = s;
            // SAFETY: live instance and a live state of this model, freed once.
            let st = unsafe { ffi::free_fmu_state::<M>(self.witness.c, &mut p) };
            self.ensure(st == Fmi2Status::Ok && p.is_null(), || {
                format!("freeing a state through the witness: {st:?}")
            });
        }

        fn get_fmu_state(&mut self) {
            let reuse = !self.pool.is_empty() && self.rng.chance(35);
            let null_out = self.rng.chance(5);
            let mut s: Fmi2FmuState = if reuse {
                self.pool[self.rng.below(self.pool.len())]
            } else {
                null_mut()
            };
            let given = s;
            let out: *mut Fmi2FmuState = if null_out { null_mut() } else { &mut s };
            let pre = self.before();
            // SAFETY: live instance; `out` null or pointing to null or to a live state.
            let st = unsafe { ffi::get_fmu_state::<M>(self.d.c, out) };
            let desc = format!("GetFMUstate reuse {reuse} null_out {null_out}");
            self.after(Call::GetFmuState, &pre, st, desc, pre.state);
            if st == Fmi2Status::Ok {
                if reuse {
                    self.ensure(s == given, || "a reused state was replaced".into());
                } else {
                    self.ensure(!s.is_null(), || "OK without a state".into());
                    self.keep_or_free(s);
                }
            } else {
                self.ensure(s == given, || "a refused call handed out a state".into());
            }
        }

        fn set_fmu_state(&mut self, s: Fmi2FmuState) {
            let expect = if s.is_null() {
                State::Error
            } else {
                // SAFETY: a live state of this model from the pool or the checkpoint.
                unsafe { &*(s as *const Snapshot<M>) }.core().state
            };
            let want = (!s.is_null()).then(|| {
                // SAFETY: as above.
                model_bytes(unsafe { &*(s as *const Snapshot<M>) }.core())
            });
            let pre = self.before();
            // SAFETY: live instance; `s` null or a live state of this model.
            let st = unsafe { ffi::set_fmu_state::<M>(self.d.c, s) };
            self.after(
                Call::SetFmuState,
                &pre,
                st,
                format!("SetFMUstate {s:?}"),
                expect,
            );
            if st == Fmi2Status::Ok {
                let bytes = self.bytes();
                self.ensure(Some(bytes) == want, || {
                    "SetFMUstate did not restore the state".into()
                });
            }
        }

        fn free_fmu_state(&mut self) {
            let pick = (!self.pool.is_empty() && self.rng.chance(80))
                .then(|| self.rng.below(self.pool.len()));
            let null_out = self.rng.chance(5);
            let mut s: Fmi2FmuState = pick.map_or(null_mut(), |i| self.pool[i]);
            let out: *mut Fmi2FmuState = if null_out { null_mut() } else { &mut s };
            let pre = self.before();
            // SAFETY: live instance; `out` null or pointing to null or to a live state.
            let st = unsafe { ffi::free_fmu_state::<M>(self.d.c, out) };
            let desc = format!("FreeFMUstate {pick:?} null_out {null_out}");
            self.after(Call::FreeFmuState, &pre, st, desc, pre.state);
            if st == Fmi2Status::Ok && !null_out {
                self.ensure(s.is_null(), || {
                    "the freed state pointer was not set to NULL".into()
                });
                if let Some(i) = pick {
                    self.pool.swap_remove(i);
                }
            }
        }

        fn serialize(&mut self) {
            let s = self.some_state();
            let mut size = 0usize;
            if !s.is_null() && self.d.state() != State::Fatal {
                // SAFETY: live instance and state; `size` writable.
                unsafe { ffi::serialized_fmu_state_size::<M>(self.witness.c, s, &mut size) };
            }
            let (len, with_buffer) = match self.rng.below(10) {
                0 => (0, false),
                1 => (self.rng.pick(HUGE_COUNTS), false),
                2 => (size.saturating_sub(1), true),
                3 => (size + 7, true),
                _ => (size, true),
            };
            let mut buf = vec![0xA5u8; if with_buffer { len } else { 0 }];
            let p = if with_buffer {
                buf.as_mut_ptr() as *mut Fmi2Byte
            } else {
                null_mut()
            };
            let pre = self.before();
            // SAFETY: live instance; `s` null or live; `p` null or `len` writable bytes.
            let st = unsafe { ffi::serialize_fmu_state::<M>(self.d.c, s, p, len) };
            let desc = format!("SerializeFMUstate {s:?} buffer {with_buffer} {len} (needs {size})");
            self.after(Call::SerializeFmuState, &pre, st, desc, pre.state);
            if st == Fmi2Status::Ok {
                self.ensure(with_buffer && len >= size, || {
                    "OK into a too small buffer".into()
                });
                buf.truncate(size);
                if self.blobs.len() < 4 {
                    self.blobs.push(buf);
                } else {
                    let i = self.rng.below(4);
                    self.blobs[i] = buf;
                }
            }
        }

        fn deserialize(&mut self) {
            // (bytes, is a blob this FMU made unchanged)
            let (bytes, genuine): (Option<Vec<u8>>, bool) = match self.rng.below(20) {
                0 => (None, false),
                1..=9 if !self.blobs.is_empty() => (
                    Some(self.blobs[self.rng.below(self.blobs.len())].clone()),
                    true,
                ),
                _ if !self.blobs.is_empty() => {
                    let mut b = self.blobs[self.rng.below(self.blobs.len())].clone();
                    self.mutate(&mut b);
                    (Some(b), false)
                }
                _ => {
                    let n = self.rng.below(200);
                    (
                        Some((0..n).map(|_| self.rng.next_u64() as u8).collect()),
                        false,
                    )
                }
            };
            let reuse = genuine && !self.pool.is_empty() && self.rng.chance(30);
            let mut s: Fmi2FmuState = if reuse {
                self.pool[self.rng.below(self.pool.len())]
            } else {
                null_mut()
            };
            let given = s;
            let null_out = self.rng.chance(5);
            let out: *mut Fmi2FmuState = if null_out { null_mut() } else { &mut s };
            let (p, n) = match &bytes {
                Some(b) => (b.as_ptr() as *const Fmi2Byte, b.len()),
                None => (null(), self.rng.pick(&[0, 1, 64, usize::MAX])),
            };
            let pre = self.before();
            // SAFETY: live instance; `p` null or `n` readable bytes; `out` null or pointing to
            // null or to a live state.
            let st = unsafe { ffi::deserialize_fmu_state::<M>(self.d.c, p, n, out) };
            let desc = format!(
                "DeSerializeFMUstate {n} bytes genuine {genuine} reuse {reuse} null_out {null_out}"
            );
            self.after(Call::DeSerializeFmuState, &pre, st, desc, pre.state);
            if st == Fmi2Status::Ok {
                if reuse {
                    self.ensure(s == given, || "a reused state was replaced".into());
                } else if genuine {
                    self.keep_or_free(s);
                } else {
                    // Accepted altered bytes (the checksum was fixed up): never restored, as
                    // they may carry parameters no fmi2ExitInitializationMode validated.
                    self.free_by_witness(s);
                }
            } else {
                self.ensure(s == given, || "a refused call handed out a state".into());
            }
        }

        /// Alters a serialized state: a flipped bit, cut, extended, or an altered payload with
        /// the checksum recomputed (so only the decoder can refuse it).
        fn mutate(&mut self, b: &mut Vec<u8>) {
            if b.is_empty() {
                return;
            }
            match self.rng.below(5) {
                0 => {
                    let i = self.rng.below(b.len());
                    b[i] ^= 1 << self.rng.below(8);
                }
                1 => b.truncate(self.rng.below(b.len())),
                2 => b.extend((0..1 + self.rng.below(16)).map(|_| self.rng.next_u64() as u8)),
                _ => {
                    if b.len() > 8 {
                        let body = b.len() - 8;
                        for _ in 0..1 + self.rng.below(3) {
                            let i = self.rng.below(body);
                            b[i] = self.rng.next_u64() as u8;
                        }
                        let sum = fnv1a(&b[..body]).to_le_bytes();
                        b[body..].copy_from_slice(&sum);
                    }
                }
            }
        }

        fn set_debug_logging(&mut self) {
            let owned = self.declared.clone();
            let declared: Vec<&CStr> = owned.iter().map(CString::as_c_str).collect();
            let on = self.rng.below(3) as Fmi2Boolean; // 2: any non-zero means on
            let mut names: Vec<*const c_char> = Vec::new();
            let mut given: Vec<Option<&CStr>> = Vec::new();
            let (p, n) = match self.rng.below(10) {
                0 => (null(), 0),
                1 => (null(), self.rng.pick(HUGE_COUNTS)),
                2 => {
                    for i in 0..33 {
                        let c = declared[i % declared.len()];
                        names.push(c.as_ptr());
                        given.push(Some(c));
                    }
                    (names.as_ptr(), names.len())
                }
                _ => {
                    for _ in 0..self.rng.below(4) {
                        let c = match self.rng.below(10) {
                            0 => None,
                            1 | 2 => Some(self.rng.pick(JUNK_CATEGORIES)),
                            _ => Some(self.rng.pick(&declared)),
                        };
                        names.push(c.map_or(null(), CStr::as_ptr));
                        given.push(c);
                    }
                    (names.as_ptr(), names.len())
                }
            };
            let pre = self.before();
            // SAFETY: live instance; `p` null or `n` pointers, each null or NUL-terminated.
            let st = unsafe { ffi::set_debug_logging::<M>(self.d.c, on, n, p) };
            let desc = format!("SetDebugLogging on {on} n {n} {given:?}");
            self.after(Call::SetDebugLogging, &pre, st, desc, pre.state);
            if st == Fmi2Status::Ok {
                let on = on != 0;
                if n == 0 {
                    self.log_on.iter_mut().for_each(|e| *e = on);
                } else {
                    for c in given.iter().flatten() {
                        let i = declared.iter().position(|d| d == c);
                        self.ensure(i.is_some(), || format!("unknown category {c:?} accepted"));
                        if let Some(i) = i {
                            self.log_on[i] = on;
                        }
                    }
                }
            }
        }

        fn get_status(&mut self, call: Call) {
            let kind = self.rng.pick(&[-1, 0, 1, 2, 2, 3, 3, 4, 1000, c_int::MIN]);
            let null_value = self.rng.chance(10);
            let mut real = -1.0f64;
            let mut boolean: Fmi2Boolean = -1;
            let c = self.d.c;
            let pre = self.before();
            // SAFETY: live instance; value pointers null or to locals.
            let st = unsafe {
                match call {
                    Call::GetRealStatus => {
                        let v: *mut f64 = if null_value { null_mut() } else { &mut real };
                        ffi::get_real_status::<M>(c, kind, v)
                    }
                    Call::GetBooleanStatus => {
                        let v: *mut Fmi2Boolean =
                            if null_value { null_mut() } else { &mut boolean };
                        ffi::get_boolean_status::<M>(c, kind, v)
                    }
                    _ => ffi::get_other_status::<M>(c, call, kind),
                }
            };
            self.after(
                call,
                &pre,
                st,
                format!("{call:?} kind {kind} null {null_value}"),
                pre.state,
            );
            if st == Fmi2Status::Ok {
                match call {
                    Call::GetRealStatus => {
                        let now = self.d.clock().now;
                        self.ensure(
                            kind == FMI2_LAST_SUCCESSFUL_TIME && real.to_bits() == now.to_bits(),
                            || format!("lastSuccessfulTime {real}, clock {now}"),
                        )
                    }
                    Call::GetBooleanStatus => self
                        .ensure(kind == FMI2_TERMINATED && boolean == FMI2_FALSE, || {
                            format!("terminated = {boolean}")
                        }),
                    _ => self.ensure(false, || "a status kind this FMU lacks was OK".into()),
                }
            }
        }

        fn hostile_instantiate(&mut self) {
            let recorder = Box::new(Recorder::default());
            let mut functions = callbacks(&recorder);
            let guid_ok = CString::new(M::info().guid).expect("no NUL in the GUID");
            let guid_long = CString::new(format!("{}x", M::info().guid)).expect("no NUL");
            let name = self.rng.pick(&[
                Some(c"x"),
                None,
                Some(c""),
                Some(c"%s%n#"),
                Some(c"instance1"),
            ]);
            let ty = self.rng.pick(&[
                FMI2_CO_SIMULATION,
                FMI2_CO_SIMULATION,
                FMI2_MODEL_EXCHANGE,
                2,
                -1,
            ]);
            let guid: Option<&CStr> = match self.rng.below(5) {
                0 => None,
                1 => Some(c"{00000000-0000-0000-0000-000000000000}"),
                2 => Some(guid_long.as_c_str()),
                3 => Some(c""),
                _ => Some(guid_ok.as_c_str()),
            };
            let resources = self.rng.pick(&[
                None,
                Some(c"file:///tmp/x/resources"),
                Some(c"file:/tmp/x%20y/resources/"),
                Some(c"http://example.com/r"),
                Some(c"file://host/x"),
                Some(c"%zz%"),
                Some(c"file:"),
            ]);
            let fn_mode = self.rng.below(4);
            if fn_mode == 1 {
                functions.logger = None;
            }
            let fp: *const Fmi2CallbackFunctions = if fn_mode == 0 { null() } else { &functions };
            let ptr = |s: Option<&CStr>| s.map_or(null(), CStr::as_ptr);
            let supported = (ty == FMI2_CO_SIMULATION && M::info().co_simulation)
                || (ty == FMI2_MODEL_EXCHANGE && M::info().model_exchange);
            let valid = matches!(name, Some(n) if !n.is_empty())
                && supported
                && guid.is_some_and(|g| g.to_bytes() == M::info().guid.as_bytes())
                && fn_mode != 0;
            // SAFETY: every pointer is null or a NUL-terminated string / a callbacks struct
            // valid for the call; the recorder outlives the instance.
            let c = unsafe {
                ffi::instantiate::<M>(
                    ptr(name),
                    ty,
                    ptr(guid),
                    ptr(resources),
                    fp,
                    self.rng.below(2) as Fmi2Boolean,
                    self.rng.below(2) as Fmi2Boolean,
                )
            };
            self.report.hostile_instantiations += 1;
            self.trace.push(format!(
                "Instantiate name {name:?} type {ty} guid {guid:?} resources {resources:?} functions {fn_mode} -> {c:?}"
            ));
            self.ensure(c.is_null() != valid, || {
                format!("fmi2Instantiate returned {c:?}, valid arguments: {valid}")
            });
            if !c.is_null() {
                // SAFETY: the instance just made; a step in Instantiated is refused and logged
                // (or not, without a logger callback).
                unsafe {
                    let st = ffi::do_step::<M>(c, 0.0, 1.0, 0);
                    self.ensure(st == Fmi2Status::Error, || format!("{st:?}"));
                    ffi::free_instance::<M>(c);
                }
            }
            for m in recorder.take() {
                let problem = (m.category != category_of(m.status)).then_some("category");
                self.ensure(problem.is_none(), || format!("message {m:?}"));
            }
        }

        fn reinstantiate(&mut self) {
            let state = self.d.state();
            self.report.pairs[state_index(state)][call_index(Call::FreeInstance)] += 1;
            self.trace
                .push(format!("[{state:?}] FreeInstance; Instantiate"));
            self.d = self.fx.driver();
            self.report.instantiations += 1;
            self.log_on.iter_mut().for_each(|e| *e = true);
        }

        /// The next legal call towards stepping, or back from the error state.
        fn progress(&mut self) {
            let fx = self.fx;
            match self.d.state() {
                State::Instantiated => {
                    if !self.d.clock().experiment_set || self.rng.chance(20) {
                        let stop = self
                            .rng
                            .pick(&[None, None, Some(1000.0 * fx.h), Some(20.0)]);
                        self.setup_experiment(
                            0,
                            0.0,
                            0.0,
                            stop.is_some() as Fmi2Boolean,
                            stop.unwrap_or(0.0),
                        );
                    } else {
                        self.simple(Call::EnterInitializationMode);
                    }
                }
                State::InitializationMode => match self.rng.below(10) {
                    0..=3 => {
                        self.trace.push("configure".into());
                        (fx.configure)(&self.d);
                        self.d.log.take();
                    }
                    4 | 5 => {
                        let info = M::info();
                        let vr = self.rng.below(info.reals.len()) as u32;
                        let mut v = [self.real()];
                        self.set_reals(vec![vr], &mut v);
                    }
                    _ => {
                        self.simple(Call::ExitInitializationMode);
                        if self.d.state() == fx.running() && self.rng.chance(50) {
                            // Kept for coming back from the error state.
                            let mut s: Fmi2FmuState = null_mut();
                            let pre = self.before();
                            // SAFETY: live instance; out-pointer to a null state.
                            let st = unsafe { ffi::get_fmu_state::<M>(self.d.c, &mut s) };
                            self.after(
                                Call::GetFmuState,
                                &pre,
                                st,
                                "GetFMUstate (keep)".into(),
                                pre.state,
                            );
                            if st == Fmi2Status::Ok {
                                self.keep_or_free(s);
                            }
                        }
                    }
                },
                State::StepComplete => {
                    let mut values = (fx.input_values)(self.k);
                    if self.rng.chance(10) {
                        let i = self.rng.below(values.len());
                        values[i] = self.rng.pick(NASTY_REALS);
                    }
                    self.set_reals(fx.inputs.to_vec(), &mut values);
                    if self.d.state() == State::StepComplete {
                        let now = self.d.clock().now;
                        self.step(now, fx.h);
                        self.k += 1;
                        if self.d.state() == State::StepComplete
                            && self.checkpoint.is_none()
                            && self.rng.chance(20)
                        {
                            self.take_checkpoint();
                        }
                    }
                }
                State::EventMode | State::ContinuousTimeMode => self.me_progress(),
                State::Terminated => self.simple(Call::Reset),
                State::Error => {
                    let stepping: Vec<Fmi2FmuState> = self
                        .pool
                        .iter()
                        .copied()
                        // SAFETY: live states of this model.
                        .filter(|s| {
                            unsafe { &*(*s as *const Snapshot<M>) }.core().state == fx.running()
                        })
                        .collect();
                    if !stepping.is_empty() && self.rng.chance(60) {
                        let s = self.rng.pick(&stepping);
                        self.set_fmu_state(s);
                    } else if let Some(cp) =
                        self.checkpoint.as_ref().filter(|_| self.rng.chance(50))
                    {
                        let s = cp.state;
                        self.set_fmu_state(s);
                    } else {
                        self.simple(Call::Reset);
                    }
                }
                State::Fatal => self.reinstantiate(),
            }
        }

        fn take_checkpoint(&mut self) {
            let mut s: Fmi2FmuState = null_mut();
            // SAFETY: live instance; out-pointer to a null state.
            let st = unsafe { ffi::get_fmu_state::<M>(self.d.c, &mut s) };
            self.ensure(st == Fmi2Status::Ok, || format!("checkpoint: {st:?}"));
            let mut size = 0usize;
            // SAFETY: live instance and state; `size` writable; buffer of that size.
            let blob = unsafe {
                let st = ffi::serialized_fmu_state_size::<M>(self.d.c, s, &mut size);
                self.ensure(st == Fmi2Status::Ok, || format!("checkpoint size: {st:?}"));
                let mut buf = vec![0u8; size];
                let st = ffi::serialize_fmu_state::<M>(
                    self.d.c,
                    s,
                    buf.as_mut_ptr() as *mut Fmi2Byte,
                    size,
                );
                self.ensure(st == Fmi2Status::Ok, || format!("checkpoint blob: {st:?}"));
                buf
            };
            // SAFETY: a live state of this model.
            let bytes = model_bytes(unsafe { &*(s as *const Snapshot<M>) }.core());
            self.trace.push("checkpoint".into());
            self.checkpoint = Some(Checkpoint {
                state: s,
                blob,
                bytes,
            });
        }

        /// The checks after a sequence; leaves the instance reset, with all logging on.
        fn finish(&mut self) {
            if let Some(cp) = self.checkpoint.take() {
                if self.d.state() != State::Fatal {
                    self.set_fmu_state(cp.state);
                    let st = self.d.state();
                    self.ensure(st == self.fx.running(), || {
                        format!("restored the checkpoint into {st:?}")
                    });
                    let bytes = self.bytes();
                    self.ensure(bytes == cp.bytes, || {
                        "the checkpoint state was altered".into()
                    });
                    let ours = self.fx.continue_clean(&self.d, 3);
                    let (st, w) = self.witness.deserialize(&cp.blob);
                    self.ensure(st == Fmi2Status::Ok, || {
                        format!("witness deserialize: {st:?}")
                    });
                    let w = w.expect("a deserialized state");
                    let st = self.witness.restore(&w);
                    self.ensure(st == Fmi2Status::Ok, || format!("witness restore: {st:?}"));
                    let theirs = self.fx.continue_clean(&self.witness, 3);
                    self.witness.free_state(w);
                    self.ensure(ours == theirs, || {
                        format!("after SetFMUstate {ours:?}\nclean witness {theirs:?}")
                    });
                    self.report.restores_compared += 1;
                    self.witness.reset();
                    self.witness.log.take();
                }
                self.free_by_witness(cp.state);
            }
            if self.d.state() == State::Fatal {
                let st = self.d.reset();
                self.ensure(st == Fmi2Status::Error, || {
                    format!("fmi2Reset in Fatal: {st:?}")
                });
                self.reinstantiate();
            }
            self.simple(Call::Reset);
            self.ensure(self.d.state() == State::Instantiated, || {
                "reset failed".into()
            });
            // SAFETY: live instance; no categories.
            let st = unsafe { ffi::set_debug_logging::<M>(self.d.c, 1, 0, null()) };
            self.ensure(st == Fmi2Status::Ok, || format!("logging on: {st:?}"));
            self.log_on.iter_mut().for_each(|e| *e = true);
            let st = self.fx.try_init(&self.d);
            self.ensure(st == Fmi2Status::Ok, || {
                format!(
                    "clean init after the sequence: {st:?} {:?}",
                    self.d.log.take()
                )
            });
            let got = self.fx.continue_clean(&self.d, 1);
            let ok = got.len() == 1 && got[0].0 == Fmi2Status::Ok && got[0].1 == self.expected;
            self.ensure(ok, || format!("clean step after the sequence: {got:?}"));
            let st = self.d.reset();
            self.ensure(st == Fmi2Status::Ok, || format!("final reset: {st:?}"));
            self.d.log.take();
            for s in std::mem::take(&mut self.pool) {
                self.free_by_witness(s);
            }
            self.blobs.clear();
        }
    }

    /// 64-bit FNV-1a, as the layer checksums serialized states.
    fn fnv1a(data: &[u8]) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in data {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        h
    }
}
