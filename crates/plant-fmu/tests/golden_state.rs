//! The state format guard: a fixed run's serialized state is checked in, so any change of the
//! plant's state layout fails here until `STATE_VERSION` is bumped (and the file is
//! regenerated with `UPDATE_GOLDEN=1`).

use crane_plant_fmu::CranePlant;
use crane_plant_fmu::md::{self, vr};
use fmi_export::types::Fmi2Status;
use fmi_export_testkit::Driver;

/// Step k of 10 ms under a varying force; returns x, x_dot, theta, theta_dot, d and phi_d.
fn step(p: &Driver<CranePlant>, k: usize) -> Vec<f64> {
    let t = k as f64 * 0.01;
    assert_eq!(
        p.set_reals(&[vr::F.0], &[20.0 * (1.3 * t).cos()]),
        Fmi2Status::Ok
    );
    assert_eq!(p.step(t, 0.01), Fmi2Status::Ok, "{:?}", p.log.take());
    md::Outputs::VALUE_REFERENCES.map(|r| p.real(r)).to_vec()
}

#[test]
fn serialized_state_matches_the_golden_file() {
    // Friction, a smoothing velocity, a start swing and the G1 profile with a gain: every
    // setup field used.
    let reals = [
        (vr::b_x.0, 0.5),
        (vr::F_c.0, 1.0),
        (vr::v_eps.0, 0.02),
        (vr::theta0.0, 0.05),
        (vr::disturbance_gain.0, -1.5),
    ];
    fmi_export_testkit::fmu_checks::golden_state::<CranePlant>(
        env!("CARGO_MANIFEST_DIR"),
        &reals,
        &[(vr::disturbance.0, 1)],
        step,
    );
}
