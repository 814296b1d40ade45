//! The recording logger is a real variadic C function: it formats what it is given printf-style,
//! as an importer's logger does, and the layer's messages arrive through it unchanged.

use std::ffi::{CString, c_int};

use fmi_export::ffi;
use fmi_export::types::*;
use fmi_export_testkit::toy::Toy;
use fmi_export_testkit::{Recorder, callbacks, recorder};

#[test]
fn the_shim_formats_printf_arguments() {
    let rec = Recorder::default();
    let f = callbacks(&rec);
    let log = recorder::logger();
    // SAFETY: the callback is the shim; every argument matches its conversion, and the
    // environment is the live recorder.
    unsafe {
        log(
            f.component_environment,
            c"inst".as_ptr(),
            3,
            c"logStatusError".as_ptr(),
            c"%s has %d states, %.2f%% done, %u left, %c%c".as_ptr(),
            c"the crane".as_ptr(),
            4 as c_int,
            12.5f64,
            7u32,
            b'o' as c_int,
            b'k' as c_int,
        );
        log(
            f.component_environment,
            c"inst".as_ptr(),
            0,
            c"logEvents".as_ptr(),
            c"%s".as_ptr(),
            c"100%d %s %% #r1# as text".as_ptr(),
        );
    }
    let msgs = rec.take();
    assert_eq!(msgs.len(), 2);
    assert_eq!(
        msgs[0].text,
        "the crane has 4 states, 12.50% done, 7 left, ok"
    );
    assert_eq!(
        msgs[0].format,
        "%s has %d states, %.2f%% done, %u left, %c%c"
    );
    assert_eq!(
        (
            msgs[0].instance.as_str(),
            msgs[0].status,
            msgs[0].category.as_str()
        ),
        ("inst", 3, "logStatusError")
    );
    // Through "%s" a text with conversions in it arrives as written.
    assert_eq!(msgs[1].text, "100%d %s %% #r1# as text");
}

#[test]
fn the_layers_messages_go_through_a_percent_s_format_and_arrive_verbatim() {
    let rec = Box::new(Recorder::default());
    let f = callbacks(&rec);
    // A GUID full of conversions: the layer quotes it in its refusal.
    let guid = CString::new("{%d%s%n%%}").unwrap();
    // SAFETY: valid strings and callbacks for the duration of the call.
    let c = unsafe {
        ffi::instantiate::<Toy<true>>(
            c"instance1".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            c"file:///tmp/x/resources".as_ptr(),
            &f,
            0,
            1,
        )
    };
    assert!(c.is_null(), "a wrong GUID is refused");
    let msgs = rec.take();
    assert_eq!(msgs.len(), 1, "{msgs:?}");
    assert_eq!(msgs[0].format, "%s");
    assert_eq!(msgs[0].status, Fmi2Status::Error as c_int);
    assert!(
        msgs[0]
            .text
            .starts_with("fmi2Instantiate (Integrator): wrong GUID {%d%s%n%%}; "),
        "{:?}",
        msgs[0].text
    );
}
