//! `disturbance_gain` through the plant's FMI functions: d = gain · profile(t) + d_ext in the
//! output d and in the dynamics, in Co-Simulation (continuous and held profile) and in Model
//! Exchange; gain −1 with the mirrored start and inputs gives the exactly mirrored run; a
//! non-finite gain is refused at initialization.

mod common;

use common::{H, OUTPUTS, Plant};
use crane_model::disturbance::Profile;
use crane_model::plant::{PlantParams, derivatives, phi_d};
use crane_plant_fmu::md::vr;
use fmi_export::Call;
use fmi_export::types::*;

/// Start time of the runs: G1 is 5 sin(0.4π · 1.25) = 5 N there, G2.1 far from 0.
const T0: f64 = 1.25;

/// A plant initialized at `T0` with `profile`, `hold`, `gain`, start swing `theta0`, d_ext.
fn plant(me: bool, profile: i32, hold: i32, gain: f64, theta0: f64, d_ext: f64) -> Plant {
    let p = if me { Plant::new_me() } else { Plant::new() };
    assert_eq!(p.setup(T0, Some(30.0)), Fmi2Status::Ok);
    assert_eq!(p.enter_init(), Fmi2Status::Ok);
    assert_eq!(
        p.set_integers(
            &[vr::disturbance.0, vr::disturbance_hold.0],
            &[profile, hold]
        ),
        Fmi2Status::Ok
    );
    assert_eq!(
        p.set_reals(
            &[vr::disturbance_gain.0, vr::theta0.0, vr::d_ext.0],
            &[gain, theta0, d_ext]
        ),
        Fmi2Status::Ok
    );
    assert_eq!(p.exit_init(), Fmi2Status::Ok, "{:?}", p.log.take());
    p
}

fn outputs(p: &Plant) -> [f64; 6] {
    let mut y = [0.0; 6];
    assert_eq!(p.get_reals(&OUTPUTS, &mut y), Fmi2Status::Ok);
    y
}

#[test]
fn the_output_d_is_the_gain_times_the_profile_plus_d_ext() {
    for me in [false, true] {
        for (profile, selector) in [(Profile::G1, 1), (Profile::G2_1, 2)] {
            for gain in [1.0, -1.0, 2.5, 0.0, -0.3] {
                let p = plant(me, selector, 0, gain, 0.05, 0.7);
                let y = outputs(&p);
                let d = gain * profile.value(T0) + 0.7;
                assert_eq!(y[4], d, "me {me}, {profile:?}, gain {gain}: d");
                let phi = phi_d(&PlantParams::default(), 0.05, d);
                assert_eq!(y[5], phi, "me {me}, {profile:?}, gain {gain}: phi_d");
            }
        }
    }
}

#[test]
fn model_exchange_derivatives_use_the_scaled_disturbance() {
    for gain in [1.0, -1.0, 3.0, 0.0] {
        let p = plant(true, 1, 0, gain, 0.05, 0.7);
        assert_eq!(p.new_discrete_states().0, Fmi2Status::Ok);
        assert_eq!(p.enter_continuous_time_mode(), Fmi2Status::Ok);
        assert_eq!(p.set_reals(&[vr::F.0], &[12.0]), Fmi2Status::Ok);
        let mut dx = [0.0; 4];
        assert_eq!(p.get_array(Call::GetDerivatives, &mut dx), Fmi2Status::Ok);
        let d = gain * Profile::G1.value(T0) + 0.7;
        let want = derivatives(&PlantParams::default(), &[0.0, 0.0, 0.05, 0.0], 12.0, d);
        assert_eq!(dx, want, "gain {gain}");
        // The d of 5 N at T0 is no small part of the acceleration: the gain shows.
        if gain != 1.0 {
            let unit = derivatives(
                &PlantParams::default(),
                &[0.0, 0.0, 0.05, 0.0],
                12.0,
                Profile::G1.value(T0) + 0.7,
            );
            assert!(
                (dx[1] - unit[1]).abs() > 0.01,
                "gain {gain}: {dx:?} {unit:?}"
            );
        }
    }
}

/// 1000 Co-Simulation steps of 1 ms from `T0` (past G2.2's step at 2 s) under F(t) = `sign` · 20 cos(1.3 t); the outputs
/// after each step.
fn run(p: &Plant, sign: f64) -> Vec<[f64; 6]> {
    (0..1000)
        .map(|k| {
            let t = T0 + k as f64 * H;
            let f = sign * 20.0 * (1.3 * t).cos();
            assert_eq!(p.set_reals(&[vr::F.0], &[f]), Fmi2Status::Ok);
            assert_eq!(p.step(t, H), Fmi2Status::Ok, "{:?}", p.log.take());
            outputs(p)
        })
        .collect()
}

#[test]
fn gain_minus_one_mirrors_the_co_simulation_run_exactly() {
    for profile in [1, 2, 3] {
        for hold in [0, 1] {
            let up = run(&plant(false, profile, hold, 1.0, 0.05, 0.7), 1.0);
            let down = run(&plant(false, profile, hold, -1.0, -0.05, -0.7), -1.0);
            for (k, (a, b)) in up.iter().zip(&down).enumerate() {
                let mirrored: Vec<f64> = b.iter().map(|v| -v).collect();
                assert_eq!(
                    a.as_slice(),
                    mirrored.as_slice(),
                    "profile {profile}, hold {hold}, step {k}"
                );
            }
            // Against gain 1 with the mirrored start and inputs, which is not the mirror: the
            // gain acts on the trajectory, not only on the output d.
            let unmirrored = run(&plant(false, profile, hold, 1.0, -0.05, -0.7), -1.0);
            let last = up.len() - 1;
            assert!(
                (unmirrored[last][0] + up[last][0]).abs() > 1e-6,
                "profile {profile}, hold {hold}: the disturbance moved nothing"
            );
        }
    }
}

#[test]
fn a_non_finite_gain_is_refused_at_initialization() {
    for me in [false, true] {
        for gain in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let p = if me { Plant::new_me() } else { Plant::new() };
            assert_eq!(p.setup(0.0, Some(30.0)), Fmi2Status::Ok);
            assert_eq!(p.enter_init(), Fmi2Status::Ok);
            assert_eq!(
                p.set_reals(&[vr::disturbance_gain.0], &[gain]),
                Fmi2Status::Ok
            );
            assert_eq!(p.exit_init(), Fmi2Status::Error, "gain {gain}");
            assert!(
                p.log
                    .any(&format!("disturbance_gain = {gain} is not finite")),
                "{:?}",
                p.log.take()
            );
        }
    }
}
