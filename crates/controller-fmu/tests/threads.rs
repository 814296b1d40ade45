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
use fmi_export_testkit::threads::{
    assert_fresh_instances_agree, assert_parallel_runs_equal_serial,
};

const THREADS: usize = 8;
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
    if let Some(b) = start {
        b.wait();
    }
    let mut out = Vec::with_capacity(STEPS * OUTPUTS.len());
    let mut y = [0.0; 5];
    for k in 0..STEPS {
        let t = k as f64 * H;
        let u = [plant[0], plant[1], plant[2], plant[3], target];
        let st = c.set_step_get((&INPUTS, &u), (t, H), (&OUTPUTS, &mut y));
        assert_eq!(
            st,
            [Fmi2Status::Ok; 3],
            "run {i} step {k}: {:?}",
            c.log.take()
        );
        out.extend(y.map(f64::to_bits));
        plant = crane_step(&params, profile, &mut integrator, y[0], t, plant);
        if k % 5_000 == 4_999 {
            // A round trip through a serialized FMU state changes nothing.
            c.round_trip_state();
        }
    }
    assert!(
        (plant[0] - target).abs() < 0.1,
        "run {i} reached {plant:?}, target {target}"
    );
    out
}

#[test]
fn eight_instances_on_eight_threads_equal_serial_runs() {
    assert_parallel_runs_equal_serial(THREADS, run);
}

#[test]
fn instances_made_and_freed_on_many_threads_at_once() {
    let measured = [0.0, 0.0, 0.0, 0.0, 15.0];
    assert_fresh_instances_agree::<CraneController>(THREADS, 500, (&INPUTS, &measured), H, vr::F.0);
}
