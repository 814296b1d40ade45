//! The state format guard: a fixed run's serialized state is checked in, so any change of the
//! plant's state layout fails here until `STATE_VERSION` is bumped (and the file is
//! regenerated with `UPDATE_GOLDEN=1`).

use crane_plant_fmu::CranePlant;
use crane_plant_fmu::md::vr;
use fmi_export::testing::Driver;
use fmi_export::types::Fmi2Status;

const H: f64 = 0.01;

/// Step k at t = k H under a varying force, then the outputs x, x_dot, theta, theta_dot, d, phi_d.
fn step(p: &Driver<CranePlant>, k: usize) -> Vec<f64> {
    let t = k as f64 * H;
    assert_eq!(
        p.set_reals(&[vr::F.0], &[20.0 * (1.3 * t).cos()]),
        Fmi2Status::Ok
    );
    assert_eq!(p.step(t, H), Fmi2Status::Ok, "{:?}", p.log.take());
    let outputs = [vr::x, vr::x_dot, vr::theta, vr::theta_dot, vr::d, vr::phi_d];
    outputs.iter().map(|r| p.real(r.0)).collect()
}

#[test]
fn serialized_state_matches_the_golden_file() {
    let p = Driver::<CranePlant>::new();
    let st = p.initialize(|p| {
        let reals = [vr::b_x.0, vr::F_c.0, vr::v_eps.0, vr::theta0.0];
        assert_eq!(p.set_reals(&reals, &[0.5, 1.0, 0.02, 0.05]), Fmi2Status::Ok);
        assert_eq!(p.set_integers(&[vr::disturbance.0], &[1]), Fmi2Status::Ok);
    });
    assert_eq!(st, Fmi2Status::Ok, "{:?}", p.log.take());
    for k in 0..50 {
        step(&p, k);
    }
    let golden = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/golden/CranePlant.state.hex"
    );
    fmi_md::fmu_checks::golden_state(golden.as_ref(), &p, |p| {
        (50..53).flat_map(|k| step(p, k)).collect()
    });
}
