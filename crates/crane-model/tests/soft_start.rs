//! The soft cart start of Remark 4 (`soft_start_time`): the target profile and its effect on
//! the swing.
//!
//! `cargo test -p crane-model --release --test soft_start -- --nocapture` prints the
//! distance table.

use crane_model::closed_loop::{ClosedLoopConfig, simulate};
use crane_model::controller::{
    Controller, ControllerParams, ControllerState, ExponentRule, Law, Measurement,
    soft_start_reference,
};
use crane_model::metrics::MetricsRecorder;
use crane_model::scenario::Scenario;

/// The profile's derivatives are those of its position, by central differences, and all of
/// them but the position vanish at both ends.
#[test]
fn reference_derivatives_match_finite_differences() {
    let (ts, x0, pd) = (7.0, -2.0, 28.0);
    let step = 1e-4;
    for k in 1..70 {
        let t = k as f64 * 0.1;
        let r = soft_start_reference(ts, x0, pd, t);
        for (order, derivative) in r.iter().enumerate().skip(1) {
            let f = |t: f64| soft_start_reference(ts, x0, pd, t)[order - 1];
            let fd = (f(t + step) - f(t - step)) / (2.0 * step);
            let scale = 30.0 / ts.powi(order as i32) * 10.0;
            assert!(
                (fd - derivative).abs() < 1e-6 * scale,
                "t {t}, derivative {order}: {derivative} vs {fd}"
            );
        }
    }
    let start = soft_start_reference(ts, x0, pd, 0.0);
    assert_eq!(start, [x0, 0.0, 0.0, 0.0, 0.0]);
    let end = soft_start_reference(ts, x0, pd, ts * (1.0 - 1e-12));
    assert!((end[0] - pd).abs() < 1e-9 && end[1..].iter().all(|v| v.abs() < 1e-6));
    assert_eq!(
        soft_start_reference(ts, x0, pd, ts),
        [pd, 0.0, 0.0, 0.0, 0.0]
    );
    assert_eq!(
        soft_start_reference(0.0, x0, pd, 1.0),
        [pd, 0.0, 0.0, 0.0, 0.0]
    );
}

/// Ts = 0 is the paper's law bit for bit. A soft start whose target does not move (the trolley
/// starts at p_d) runs every soft-start term with zero values: its outputs must equal Ts = 0
/// exactly, which they could not if a term were mis-wired into the law.
#[test]
fn soft_start_without_distance_is_the_plain_law() {
    let plain = Controller::new(ControllerParams::default()).unwrap();
    let soft = Controller::new(ControllerParams {
        soft_start_time: 3.0,
        ..ControllerParams::default()
    })
    .unwrap();
    let (mut s_plain, mut s_soft) = (ControllerState::default(), ControllerState::default());
    for k in 0..5000 {
        let t = k as f64 * 1e-3;
        let m = Measurement {
            x: 15.0 + 0.3 * (0.7 * t).sin(),
            x_dot: 0.21 * (0.7 * t).cos(),
            theta: 0.1 * (2.0 * t).sin(),
            theta_dot: 0.2 * (2.0 * t).cos(),
            p_d: 15.0,
        };
        let a = plain.step(&mut s_plain, &m, 1e-3).unwrap();
        let b = soft.step(&mut s_soft, &m, 1e-3).unwrap();
        assert_eq!(a, b, "step {k}");
    }
    // and with a distance to go, the soft start does change the force
    let mut s = ControllerState::default();
    let m = Measurement {
        p_d: 15.0,
        ..Measurement::default()
    };
    let first = soft.step(&mut s, &m, 1e-3).unwrap().force;
    let plain_first = plain.output(&ControllerState::default(), &m).unwrap().force;
    assert!(
        first.abs() < 1e-9 && plain_first.abs() > 1.0,
        "{first} {plain_first}"
    );
}

struct Transfer {
    theta_max_deg: f64,
    x_at_25: f64,
    settle: f64,
    step_at_0: f64,
    step_at_ts: f64,
}

fn transfer(pd: f64, ts: f64) -> Transfer {
    let mut config =
        ClosedLoopConfig::for_scenario(Scenario::G1, Law::Dobc, ExponentRule::Published);
    config.target = pd;
    config.controller.soft_start_time = ts;
    let h = 1e-3;
    let mut recorder = MetricsRecorder::new(pd);
    let mut forces = Vec::new();
    let mut x_at_25 = f64::NAN;
    let mut last_outside = 0.0f64;
    simulate(&config, h, 30.0, |s| {
        recorder.record(s);
        forces.push(s.force);
        if (s.t - 25.0).abs() < 0.5 * h {
            x_at_25 = s.state.x;
        }
        if (s.state.x - pd).abs() >= 0.02 || s.state.theta.abs().to_degrees() >= 0.5 {
            last_outside = s.t;
        }
    })
    .unwrap();
    let k_ts = (ts / h).round() as usize;
    let jump = |k: usize| (forces[k + 1] - forces[k]).abs();
    Transfer {
        theta_max_deg: recorder.metrics().theta_max_deg,
        x_at_25,
        settle: last_outside,
        step_at_0: jump(0),
        step_at_ts: if ts > 0.0 {
            jump(k_ts - 1).max(jump(k_ts))
        } else {
            0.0
        },
    }
}

/// Remark 4's effect and its cure (G1 disturbance, published rule): without a soft start θmax
/// grows with the distance; with Ts = 10 s at p_d = 30 m it is at least 40 % lower, the trolley
/// is within 2 cm at 25 s, and the force has no step above 1 N at t = 0 or t = Ts.
#[test]
fn soft_start_cuts_the_swing_of_a_long_transfer() {
    println!("p_d (m)  Ts (s)  θmax off (°)  θmax on (°)  settle off (s)  settle on (s)");
    for pd in [5.0, 10.0, 15.0, 20.0, 30.0] {
        let ts = 10.0 * (pd / 30.0f64).sqrt();
        let off = transfer(pd, 0.0);
        let on = transfer(pd, ts);
        println!(
            "{pd:>6} {ts:>7.2} {:>13.3} {:>12.3} {:>15.3} {:>14.3}",
            off.theta_max_deg, on.theta_max_deg, off.settle, on.settle
        );
    }
    let off = transfer(30.0, 0.0);
    let on = transfer(30.0, 10.0);
    println!(
        "p_d 30 m, Ts 10 s: θmax {:.3}° -> {:.3}°, x(25) - p_d = {:.4} m, force steps at 0 / Ts: {:.4} / {:.4} N",
        off.theta_max_deg,
        on.theta_max_deg,
        on.x_at_25 - 30.0,
        on.step_at_0,
        on.step_at_ts
    );
    assert!(on.theta_max_deg <= 0.6 * off.theta_max_deg);
    assert!((on.x_at_25 - 30.0).abs() < 0.02);
    assert!(on.step_at_0 < 1.0 && on.step_at_ts < 1.0);
}
