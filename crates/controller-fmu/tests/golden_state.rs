//! The state format guard: a fixed run's serialized state is checked in, so any change of the
//! controller's state layout fails here until `STATE_VERSION` is bumped (and the file is
//! regenerated with `UPDATE_GOLDEN=1`).

use crane_controller_fmu::CraneController;
use crane_controller_fmu::md::{self, vr};
use fmi_export::types::Fmi2Status;
use fmi_export_testkit::Driver;

/// Step k of 10 ms with a swinging measurement; returns F, phi_d_hat, d_hat, w and e.
fn step(c: &Driver<CraneController>, k: usize) -> Vec<f64> {
    let t = k as f64 * 0.01;
    let measured = [
        0.5 * t,
        0.5,
        0.05 * (2.0 * t).sin(),
        0.1 * (2.0 * t).cos(),
        10.0,
    ];
    assert_eq!(
        c.set_reals(&md::Inputs::VALUE_REFERENCES, &measured),
        Fmi2Status::Ok
    );
    // 10 ms against the default sample_period of 1 ms: the first step of each instance says
    // so with fmi2Warning (the flag is the instance's, not in the state, so the instance the
    // golden state is restored into warns on its first step too); every other step is fmi2OK.
    let status = c.step(t, 0.01);
    let log = c.log.take();
    let warned = log
        .iter()
        .any(|m| m.status == 1 && m.text.contains("differs from sample_period"));
    let want = if warned {
        Fmi2Status::Warning
    } else {
        Fmi2Status::Ok
    };
    assert_eq!(status, want, "step {k}: {log:?}");
    let outputs = md::Outputs::VALUE_REFERENCES.into_iter();
    outputs
        .chain(md::Locals::VALUE_REFERENCES)
        .map(|r| c.real(r))
        .collect()
}

#[test]
fn serialized_state_matches_the_golden_file() {
    // The force limit and the soft start make their memories part of the state.
    let reals = [
        (vr::force_limit.0, 40.0),
        (vr::soft_start_time.0, 1.5),
        (vr::k_d.0, 1.2),
    ];
    let integers = [(vr::exponent_rule.0, 2)];
    fmi_export_testkit::fmu_checks::golden_state::<CraneController>(
        env!("CARGO_MANIFEST_DIR"),
        &reals,
        &integers,
        step,
    );
}
