//! Eight plant instances stepping in parallel on eight threads give bit-identical results to
//! the same runs made one after the other: instances share nothing (no statics), and the
//! FMU-state functions are safe in parallel too.

use std::sync::Barrier;

mod common;

use common::{H, OUTPUTS, Plant};
use crane_plant_fmu::CranePlant;
use crane_plant_fmu::md::vr;
use fmi_export::Interface;
use fmi_export::types::Fmi2Status;
use fmi_export_testkit::threads::recorded_run;

const STEPS: usize = 20_000;

/// Run `i`: its own disturbance profile, initial swing and force history.
fn run(i: usize, start: Option<&Barrier>) -> Vec<u64> {
    let p = Plant::initialized(Interface::CoSimulation, |p| {
        let profile = (i % 4) as i32;
        assert_eq!(
            p.set_integers(&[vr::disturbance.0], &[profile]),
            Fmi2Status::Ok
        );
        assert_eq!(
            p.set_reals(&[vr::theta0.0], &[0.02 * i as f64]),
            Fmi2Status::Ok
        );
    });
    // The integrator's step-size memory is part of the FMU state the run round-trips.
    recorded_run(&p, start, (STEPS, H), (&[vr::F.0], &OUTPUTS), |_, t, _| {
        vec![(10.0 + i as f64) * (0.7 * t + i as f64).sin()]
    })
}

fmi_export_testkit::thread_tests!(
    CranePlant,
    run,
    fresh = (&[vr::F.0], &[3.0], H, vr::x_dot.0)
);
