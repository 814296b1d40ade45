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
    model: PhantomData<M>,
}

impl<M: Model> Driver<M> {
    /// Instantiates with the model's own GUID and logging on.
    pub fn new() -> Self {
        Self::with_guid(M::info().guid).expect("fmi2Instantiate returned NULL")
    }

    /// Instantiates with the given GUID; `None` if the FMU refused.
    pub fn with_guid(guid: &str) -> Option<Self> {
        let log = Box::new(Recorder::default());
        let f = callbacks(&log);
        let guid = CString::new(guid).ok()?;
        // SAFETY: valid strings and callbacks for the duration of the call.
        let c = unsafe {
            ffi::instantiate::<M>(
                c"instance1".as_ptr(),
                FMI2_CO_SIMULATION,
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
            model: PhantomData,
        })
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
