//! The state format guard: a fixed run's serialized state is checked in, so any change of the
//! controller's state layout fails here until `STATE_VERSION` is bumped (and the file is
//! regenerated with `UPDATE_GOLDEN=1`).

use crane_controller_fmu::CraneController;
use crane_controller_fmu::md::vr;
use fmi_export::testing::Driver;
use fmi_export::types::Fmi2Status;

const H: f64 = 0.01;
const INPUTS: [u32; 5] = [
    vr::x.0,
    vr::x_dot.0,
    vr::theta.0,
    vr::theta_dot.0,
    vr::p_d.0,
];

/// Step k at t = k H with a swinging measurement, then the outputs F, phi_d_hat, d_hat, w, e.
fn step(c: &Driver<CraneController>, k: usize) -> Vec<f64> {
    let t = k as f64 * H;
    let measured = [
        0.5 * t,
        0.5,
        0.05 * (2.0 * t).sin(),
        0.1 * (2.0 * t).cos(),
        10.0,
    ];
    assert_eq!(c.set_reals(&INPUTS, &measured), Fmi2Status::Ok);
    assert_eq!(c.step(t, H), Fmi2Status::Ok, "{:?}", c.log.take());
    let outputs = [vr::F.0, vr::phi_d_hat.0, vr::d_hat.0, vr::w.0, vr::e.0];
    outputs.iter().map(|&r| c.real(r)).collect()
}

#[test]
fn serialized_state_matches_the_golden_file() {
    let c = Driver::<CraneController>::new();
    let st = c.initialize(|c| {
        let reals = [vr::force_limit.0, vr::soft_start_time.0, vr::k_d.0];
        assert_eq!(c.set_reals(&reals, &[40.0, 1.5, 1.2]), Fmi2Status::Ok);
        assert_eq!(c.set_integers(&[vr::exponent_rule.0], &[2]), Fmi2Status::Ok);
    });
    assert_eq!(st, Fmi2Status::Ok, "{:?}", c.log.take());
    for k in 0..50 {
        step(&c, k);
    }
    let golden = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/golden/CraneController.state.hex"
    );
    fmi_md::fmu_checks::golden_state(golden.as_ref(), &c, |c| {
        (50..53).flat_map(|k| step(c, k)).collect()
    });
}
