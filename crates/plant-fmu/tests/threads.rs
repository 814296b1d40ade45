//! Eight plant instances stepping in parallel on eight threads give bit-identical results to
//! the same runs made one after the other: instances share nothing (no statics), and the
//! FMU-state functions are safe in parallel too.

use std::sync::Barrier;

use crane_plant_fmu::CranePlant;
use crane_plant_fmu::md::vr;
use fmi_export::types::Fmi2Status;
use fmi_export_testkit::Driver;
use fmi_export_testkit::threads::{assert_parallel_runs_equal_serial, assert_same_on_many_threads};

type Plant = Driver<CranePlant>;

const THREADS: usize = 8;
const STEPS: usize = 20_000;
const H: f64 = 1e-3;
const OUTPUTS: [u32; 6] = [
    vr::x.0,
    vr::x_dot.0,
    vr::theta.0,
    vr::theta_dot.0,
    vr::d.0,
    vr::phi_d.0,
];

/// Run `i`: its own disturbance profile, initial swing and force history.
fn run(i: usize, start: Option<&Barrier>) -> Vec<u64> {
    let p = Plant::new();
    let st = p.initialize(|p| {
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
    assert_eq!(st, Fmi2Status::Ok, "{:?}", p.log.take());
    if let Some(b) = start {
        b.wait();
    }
    let mut out = Vec::with_capacity(STEPS * OUTPUTS.len());
    let mut y = [0.0; 6];
    for k in 0..STEPS {
        let t = k as f64 * H;
        let force = (10.0 + i as f64) * (0.7 * t + i as f64).sin();
        assert_eq!(p.set_reals(&[vr::F.0], &[force]), Fmi2Status::Ok);
        assert_eq!(
            p.step(t, H),
            Fmi2Status::Ok,
            "run {i} step {k}: {:?}",
            p.log.take()
        );
        assert_eq!(p.get_reals(&OUTPUTS, &mut y), Fmi2Status::Ok);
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
    assert_same_on_many_threads(THREADS, 500, || {
        let p = Plant::new();
        assert_eq!(p.initialize(|_| {}), Fmi2Status::Ok);
        assert_eq!(p.set_reals(&[vr::F.0], &[3.0]), Fmi2Status::Ok);
        assert_eq!(p.step(0.0, H), Fmi2Status::Ok);
        p.real(vr::x_dot.0).to_bits()
    });
}
