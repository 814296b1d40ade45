//! Hardening of the plant FMU through its FMI functions, in process (shared checks in
//! `fmi_export_testkit::hardening`): every (state, call) pair of the Co-Simulation and Model
//! Exchange state tables, seeded random call sequences with hostile arguments, and refused calls
//! that must change nothing and leave the instance recoverable bit for bit.
//!
//! `FUZZ_SEQUENCES=10000000 cargo test --release -p crane-plant-fmu --test hardening` runs a
//! long fuzz; `FUZZ_SEED` changes the seed, `FUZZ_FIRST=i FUZZ_SEQUENCES=1` replays sequence i
//! of a failure report.

use std::ptr::{null, null_mut};

mod common;

use common::{H, OUTPUTS, Plant};
use crane_plant_fmu::CranePlant;
use crane_plant_fmu::md::vr;
use fmi_export::Interface;
use fmi_export::ffi;
use fmi_export::types::*;
use fmi_export_testkit::hardening::{Fixture, check_rejected_call, check_rejected_steps};

const INPUTS: [u32; 2] = [vr::F.0, vr::d_ext.0];

/// A force that pushes the trolley back and forth, and a small extra disturbance.
fn force(k: usize) -> Vec<f64> {
    let t = k as f64 * H;
    vec![20.0 * (0.8 * t).sin(), 0.5 * (3.0 * t).cos()]
}

fn fixture() -> Fixture<CranePlant> {
    Fixture {
        interface: Interface::CoSimulation,
        configure: |p: &Plant| {
            assert_eq!(p.set_integers(&[vr::disturbance.0], &[1]), Fmi2Status::Ok);
            assert_eq!(p.set_reals(&[vr::theta0.0], &[0.05]), Fmi2Status::Ok);
        },
        inputs: &INPUTS,
        input_values: force,
        outputs: &OUTPUTS,
        h: H,
        may_panic: false,
        may_fail_fatally: false,
        // Each one costs the integrator's whole step budget (100 000 steps) before it refuses.
        huge_steps_per_mille: 1,
    }
}

fmi_export_testkit::hardening_tests!(
    fixture,
    "CranePlant",
    cs_seed = 0x91a7_0001,
    me_seed = 0x91a7_0002
);

#[test]
fn refused_steps_change_nothing_and_the_run_recovers_bit_for_bit() {
    check_rejected_steps(
        &fixture(),
        &[
            ("F NaN", &[f64::NAN, 0.0]),
            ("F +Inf", &[f64::INFINITY, 0.0]),
            ("d_ext -Inf", &[0.0, f64::NEG_INFINITY]),
            ("d_ext NaN", &[0.0, f64::NAN]),
            ("F 1e300 (swing beyond 90 degrees)", &[1e300, 0.0]),
        ],
        &[("h 1e300 (step budget)", 1e300)],
    );
}

#[test]
fn refused_sets_gets_and_sequence_errors_change_nothing() {
    let fx = fixture();
    let nothing = |_: &Plant| {};
    check_rejected_call(&fx, "set a fixed parameter", nothing, |p| {
        p.set_reals(&[vr::rtol.0], &[1e-6])
    });
    check_rejected_call(&fx, "set the state output", nothing, |p| {
        p.set_reals(&[vr::x.0], &[1.0])
    });
    check_rejected_call(&fx, "input, input again, unknown vr", nothing, |p| {
        p.set_reals(&[vr::F.0, vr::F.0, 19], &[5.0, 6.0, 7.0])
    });
    check_rejected_call(&fx, "set the disturbance profile", nothing, |p| {
        p.set_integers(&[vr::disturbance.0], &[2])
    });
    check_rejected_call(&fx, "get with unknown Integer vr", nothing, |p| {
        // SAFETY: live instance; the pointers are NULL or to locals of
        // the length passed (NULL with a count is what is tested).
        unsafe {
            let mut v = 0;
            ffi::get_integer::<CranePlant>(p.c, &7, 1, &mut v)
        }
    });
    check_rejected_call(&fx, "SetReal NULL vr", nothing, |p| {
        // SAFETY: live instance; the pointers are NULL or to locals of
        // the length passed (NULL with a count is what is tested).
        unsafe { ffi::set_real::<CranePlant>(p.c, null(), 2, [1.0, 2.0].as_ptr()) }
    });
    check_rejected_call(&fx, "GetReal huge nvr, NULL", nothing, |p| {
        // SAFETY: live instance; the pointers are NULL or to locals of
        // the length passed (NULL with a count is what is tested).
        unsafe { ffi::get_real::<CranePlant>(p.c, null(), isize::MAX as usize, null_mut()) }
    });
    check_rejected_call(&fx, "SetBoolean (none declared)", nothing, |p| {
        // SAFETY: live instance; the pointers are NULL or to locals of
        // the length passed (NULL with a count is what is tested).
        unsafe { ffi::set_boolean::<CranePlant>(p.c, &0, 1, &1) }
    });
    check_rejected_call(&fx, "GetFMUstate NULL", nothing, |p| {
        // SAFETY: live instance; the pointers are NULL or to locals of
        // the length passed (NULL with a count is what is tested).
        unsafe { ffi::get_fmu_state::<CranePlant>(p.c, null_mut()) }
    });
    check_rejected_call(&fx, "DeSerializeFMUstate cut", nothing, |p| {
        let s = p.snapshot();
        let blob = p.serialize(&s);
        p.free_state(s);
        p.deserialize(&blob[..blob.len() - 3]).0
    });
    check_rejected_call(&fx, "ExitInitializationMode after init", nothing, |p| {
        p.exit_init()
    });
    check_rejected_call(&fx, "CancelStep", nothing, |p| {
        // SAFETY: live instance; the pointers are NULL or to locals of
        // the length passed (NULL with a count is what is tested).
        unsafe { ffi::not_implemented::<CranePlant>(p.c, fmi_export::Call::CancelStep) }
    });
}

/// Found by the fuzzer: at |t| near f64::MAX the G1 formula overflows to NaN and a step that
/// cannot advance t (t + h == t) used to report OK with d = phi_d = NaN.
#[test]
fn a_start_time_where_the_profile_is_not_finite_is_refused() {
    let p = Plant::new();
    assert_eq!(p.setup(f64::MIN, None), Fmi2Status::Ok);
    assert_eq!(p.enter_init(), Fmi2Status::Ok);
    (fixture().configure)(&p);
    assert_eq!(p.exit_init(), Fmi2Status::Error);
    assert!(p.log.any("the disturbance at t = "), "{:?}", p.log.take());
    assert_eq!(p.reset(), Fmi2Status::Ok);
    fixture().init(&p);
    assert_eq!(p.step(0.0, H), Fmi2Status::Ok);
}

/// Found by the fuzzer: l = 5e-324 passed l > 0, and with the payload at rest nothing refused
/// it, while phi_d = -d cos(theta) / ((M + m sin^2 theta) l) was 0/0 = NaN. The declared
/// range of l (from 1e-6 m) refuses it now, before phi_d is computed.
#[test]
fn a_cable_length_that_makes_phi_d_nan_is_refused() {
    let p = Plant::new();
    let st = p.initialize(|p| {
        assert_eq!(
            p.set_reals(&[vr::l.0, vr::M.0], &[5e-324, 0.49]),
            Fmi2Status::Ok
        );
    });
    assert_eq!(st, Fmi2Status::Error);
    assert!(
        p.log.any("parameter l = 5e-324 violates l >= 1e-6"),
        "{:?}",
        p.log.take()
    );
}
