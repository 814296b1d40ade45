//! Hardening of the controller FMU through its FMI functions, in process (shared checks in
//! `fmi_export_testkit::hardening`): every (state, call) pair of the Co-Simulation and Model
//! Exchange state tables, seeded random call sequences with hostile arguments, and refused calls
//! that must change nothing and leave the instance recoverable bit for bit.
//!
//! `FUZZ_SEQUENCES=10000000 cargo test --release -p crane-controller-fmu --test hardening`
//! runs a long fuzz; `FUZZ_SEED` changes the seed, `FUZZ_FIRST=i FUZZ_SEQUENCES=1` replays
//! sequence i of a failure report.

use std::ptr::{null, null_mut};

mod common;

use common::{Ctrl, H, INPUTS, OUTPUTS, measured, published};
use crane_controller_fmu::CraneController;
use crane_controller_fmu::md::vr;
use fmi_export::Interface;
use fmi_export::ffi;
use fmi_export::types::*;
use fmi_export_testkit::hardening::{Fixture, check_rejected_call, check_rejected_steps};

fn fixture() -> Fixture<CraneController> {
    Fixture {
        interface: Interface::CoSimulation,
        configure: published,
        inputs: &INPUTS,
        input_values: |k| measured(k as f64 * H).to_vec(),
        outputs: &OUTPUTS,
        h: H,
        may_panic: false,
        may_fail_fatally: false,
        huge_steps_per_mille: 20,
    }
}

fmi_export_testkit::hardening_tests!(
    fixture,
    "CraneController",
    cs_seed = 0xc0de_0001,
    me_seed = 0xc0de_0002
);

fn set(c: &Ctrl, vrs: &[u32], values: &[f64]) -> Fmi2Status {
    c.set_reals(vrs, values)
}

#[test]
fn refused_steps_change_nothing_and_the_run_recovers_bit_for_bit() {
    check_rejected_steps(
        &fixture(),
        &[
            ("x NaN", &[f64::NAN, 0.0, 0.0, 0.0, 15.0]),
            ("x_dot +Inf", &[0.0, f64::INFINITY, 0.0, 0.0, 15.0]),
            ("theta -Inf", &[0.0, 0.0, f64::NEG_INFINITY, 0.0, 15.0]),
            ("theta_dot NaN", &[0.0, 0.0, 0.0, f64::NAN, 15.0]),
            ("p_d NaN", &[0.0, 0.0, 0.0, 0.0, f64::NAN]),
            ("theta beyond theta_limit", &[0.0, 0.0, 1.45, 0.0, 15.0]),
            (
                "theta at -theta_limit",
                &[0.0, 0.0, -80f64.to_radians(), 0.0, 15.0],
            ),
            (
                "theta_dot 1e200 (F overflows)",
                &[0.0, 0.0, 0.0, 1e200, 15.0],
            ),
        ],
        &[],
    );
}

#[test]
fn refused_sets_gets_and_sequence_errors_change_nothing() {
    let fx = fixture();
    let nothing = |_: &Ctrl| {};
    check_rejected_call(&fx, "set a fixed parameter", nothing, |c| {
        set(c, &[vr::k1.0], &[2.0])
    });
    check_rejected_call(&fx, "set an output", nothing, |c| {
        set(c, &[vr::F.0], &[1.0])
    });
    check_rejected_call(&fx, "input then unknown vr", nothing, |c| {
        set(c, &[vr::x.0, 9999], &[5.0, 5.0])
    });
    check_rejected_call(&fx, "vr u32::MAX", nothing, |c| set(c, &[u32::MAX], &[5.0]));
    check_rejected_call(&fx, "set a fixed Integer", nothing, |c| {
        c.set_integers(&[vr::law.0], &[2])
    });
    check_rejected_call(&fx, "unknown Integer vr", nothing, |c| {
        c.set_integers(&[9999], &[1])
    });
    check_rejected_call(&fx, "get with unknown vr", nothing, |c| {
        let mut v = [0.0; 2];
        c.get_reals(&[vr::F.0, 9999], &mut v)
    });
    check_rejected_call(&fx, "SetReal NULL arrays", nothing, |c| {
        // SAFETY: live instance; the pointers are NULL or to locals of
        // the length passed (NULL with a count is what is tested).
        unsafe { ffi::set_real::<CraneController>(c.c, null(), 3, null()) }
    });
    check_rejected_call(&fx, "GetReal NULL value", nothing, |c| {
        // SAFETY: live instance; the pointers are NULL or to locals of
        // the length passed (NULL with a count is what is tested).
        unsafe { ffi::get_real::<CraneController>(c.c, INPUTS.as_ptr(), INPUTS.len(), null_mut()) }
    });
    check_rejected_call(&fx, "SetReal huge nvr, NULL", nothing, |c| {
        // SAFETY: live instance; the pointers are NULL or to locals of
        // the length passed (NULL with a count is what is tested).
        unsafe { ffi::set_real::<CraneController>(c.c, null(), usize::MAX, null()) }
    });
    check_rejected_call(&fx, "GetInteger huge nvr, NULL", nothing, |c| {
        // SAFETY: live instance; the pointers are NULL or to locals of
        // the length passed (NULL with a count is what is tested).
        unsafe { ffi::get_integer::<CraneController>(c.c, null(), 1 << 40, null_mut()) }
    });
    check_rejected_call(&fx, "SetFMUstate NULL", nothing, |c| {
        // SAFETY: live instance; the pointers are NULL or to locals of
        // the length passed (NULL with a count is what is tested).
        unsafe { ffi::set_fmu_state::<CraneController>(c.c, null_mut()) }
    });
    check_rejected_call(&fx, "DeSerializeFMUstate garbage", nothing, |c| {
        c.deserialize(b"FMI2CORE but not really a state of this FMU")
            .0
    });
    check_rejected_call(&fx, "EnterInitializationMode after init", nothing, |c| {
        c.enter_init()
    });
    check_rejected_call(&fx, "SetupExperiment after init", nothing, |c| {
        c.setup(0.0, None)
    });
    check_rejected_call(&fx, "SetDebugLogging unknown category", nothing, |c| {
        let cat = c"logEverything".as_ptr();
        // SAFETY: live instance; one category name, NUL-terminated.
        unsafe { ffi::set_debug_logging::<CraneController>(c.c, 1, 1, &cat) }
    });
}
