//! What the controller's test binaries share: its inputs and outputs, the published law, a
//! measurement to feed it, and one closed-loop step of the native crane.

#![allow(dead_code)] // each test binary uses a part

use crane_controller_fmu::CraneController;
use crane_controller_fmu::md::vr;
use crane_model::disturbance::Profile;
use crane_model::integrator::{Dopri5, advance_plant};
use crane_model::plant::PlantParams;
use fmi_export::types::Fmi2Status;
use fmi_export_testkit::Driver;

pub type Ctrl = Driver<CraneController>;

/// Communication step (s).
pub const H: f64 = 1e-3;

/// The measured trolley and rope states and the target, in the order of [`measured`].
pub const INPUTS: [u32; 5] = [
    vr::x.0,
    vr::x_dot.0,
    vr::theta.0,
    vr::theta_dot.0,
    vr::p_d.0,
];
/// The force, the two estimates, the observer's internal state and the tracking error.
pub const OUTPUTS: [u32; 5] = [vr::F.0, vr::phi_d_hat.0, vr::d_hat.0, vr::w.0, vr::e.0];

/// The published exponents (exponent_rule = 2); set in Initialization Mode.
pub fn published(c: &Ctrl) {
    assert_eq!(c.set_integers(&[vr::exponent_rule.0], &[2]), Fmi2Status::Ok);
}

/// A smooth, swinging, moving measurement at time `t`, target 15 m (not a closed loop: any
/// inputs will do).
pub fn measured(t: f64) -> [f64; 5] {
    [
        2.0 * t + 0.3 * t.sin(),
        2.0 + 0.3 * t.cos(),
        0.12 * (1.7 * t).sin(),
        0.204 * (1.7 * t).cos(),
        15.0,
    ]
}

/// The native crane (the plant FMU's own dynamics) under `profile`, moved from `t` to `t + H`
/// by the force `f`.
pub fn crane_step(
    params: &PlantParams,
    profile: Profile,
    integrator: &mut Dopri5,
    f: f64,
    t: f64,
    state: [f64; 4],
) -> [f64; 4] {
    advance_plant(params, profile, 0.0, f, integrator, t, state, t + H).expect("the crane moves")
}
