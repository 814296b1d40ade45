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
use fmi_export_testkit::threads::{
    assert_fresh_instances_agree, assert_parallel_runs_equal_serial,
};

const THREADS: usize = 8;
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
    if let Some(b) = start {
        b.wait();
    }
    let mut out = Vec::with_capacity(STEPS * OUTPUTS.len());
    let mut y = [0.0; 6];
    for k in 0..STEPS {
        let t = k as f64 * H;
        let force = [(10.0 + i as f64) * (0.7 * t + i as f64).sin()];
        let st = p.set_step_get((&[vr::F.0], &force), (t, H), (&OUTPUTS, &mut y));
        assert_eq!(
            st,
            [Fmi2Status::Ok; 3],
            "run {i} step {k}: {:?}",
            p.log.take()
        );
        out.extend(y.map(f64::to_bits));
        if k % 5_000 == 4_999 {
            // A round trip through a serialized FMU state changes nothing (the integrator's
            // step-size memory is part of it).
            p.round_trip_state();
        }
    }
    out
}

#[test]
fn eight_instances_on_eight_threads_equal_serial_runs() {
    assert_parallel_runs_equal_serial(THREADS, run);
}

#[test]
fn instances_made_and_freed_on_many_threads_at_once() {
    assert_fresh_instances_agree::<CranePlant>(THREADS, 500, (&[vr::F.0], &[3.0]), H, vr::x_dot.0);
}
