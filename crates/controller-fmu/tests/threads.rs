//! Eight controller instances stepping in parallel on eight threads give bit-identical results
//! to the same runs made one after the other: instances share nothing (no statics), and the
//! FMU-state functions are safe in parallel too. Each controller closes the loop with the
//! native crane of `crane-model` (the plant FMU's own dynamics), so 20 s runs stay meaningful.

use std::sync::Barrier;

mod common;

use common::{Ctrl, H, INPUTS, OUTPUTS, crane_step};
use crane_controller_fmu::CraneController;
use crane_controller_fmu::md::vr;
use crane_model::disturbance::Profile;
use crane_model::integrator::Dopri5;
use crane_model::plant::PlantParams;
use fmi_export::Interface;
use fmi_export::types::Fmi2Status;
use fmi_export_testkit::threads::recorded_run;

const STEPS: usize = 20_000;

/// Run `i`: its own payload, target, disturbance profile and law settings.
fn run(i: usize, start: Option<&Barrier>) -> Vec<u64> {
    let payload = 10.0 + i as f64;
    let target = 5.0 + i as f64;
    let c = Ctrl::initialized(Interface::CoSimulation, |c| {
        let rule = 1 + (i % 2) as i32;
        assert_eq!(
            c.set_integers(&[vr::exponent_rule.0], &[rule]),
            Fmi2Status::Ok
        );
        assert_eq!(
            c.set_reals(&[vr::m.0, vr::p_d.0], &[payload, target]),
            Fmi2Status::Ok
        );
    });
    let params = PlantParams {
        payload_mass: payload,
        ..PlantParams::default()
    };
    let profile = Profile::try_from((i % 4) as i32).expect("a profile");
    let mut integrator = Dopri5::new(1e-9, 1e-9);
    let mut plant = [0.0, 0.0, 0.01 * i as f64, 0.0];
    let io = (&INPUTS[..], &OUTPUTS[..]);
    let out = recorded_run(&c, start, (STEPS, H), io, |k, t, y| {
        if k > 0 {
            // The crane moved over the last step under the force the controller gave.
            plant = crane_step(&params, profile, &mut integrator, y[0], t - H, plant);
        }
        vec![plant[0], plant[1], plant[2], plant[3], target]
    });
    assert!(
        (plant[0] - target).abs() < 0.1,
        "run {i} reached {plant:?}, target {target}"
    );
    out
}

fmi_export_testkit::thread_tests!(
    CraneController,
    run,
    fresh = (&INPUTS, &[0.0, 0.0, 0.0, 0.0, 15.0], H, vr::F.0)
);
