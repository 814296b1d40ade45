//! Test support shared by the layer's tests: a logger callback that records messages.

#![allow(dead_code)]

use std::ffi::{CStr, c_char, c_int, c_void};
use std::sync::Mutex;

use fmi_export::types::{Fmi2CallbackFunctions, Fmi2CallbackLogger};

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
