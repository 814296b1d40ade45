//! The observer and the manifold along real closed-loop trajectories (h = 1 ms).

use crane_model::closed_loop::{ClosedLoopConfig, measurement, simulate};
use crane_model::controller::{Controller, ControllerState, ExponentRule, Law};
use crane_model::integrator::{Dopri5, advance_plant};
use crane_model::plant::{derivatives, phi_d};
use crane_model::scenario::Scenario;

const H: f64 = 1e-3;

/// With a one-sample delay (e' is a backward difference, so sgn(ed_k) reflects φ̂d_{k−1}), the
/// relay φ̂d_{k+1} = φ̂d_k − q sgn(φ̂d_{k−1} − φd) settles into a period-6 cycle with
/// |φ̂d − φd| < 2q, q = (ρd + kd) h; a drift δ of φd per step widens it by at most 2δ. That is
/// the bound once the crane is at rest (t ≥ 10 s). During the transfer the neglected O(h) terms
/// of the discrete e' add up to about one more quantum, so 3q bounds the whole run.
#[test]
fn estimate_tracks_the_plants_phi_d() {
    for scenario in [Scenario::G1, Scenario::G2_1] {
        let config = ClosedLoopConfig::for_scenario(scenario, Law::Dobc, ExponentRule::Published);
        let q = (config.controller.rho_d + config.controller.k_d) * H;
        let (mut whole, mut at_rest, mut drift, mut largest) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let mut previous: Option<f64> = None;
        simulate(&config, H, 20.0, |s| {
            let err = (s.phi_d_hat - s.phi_d).abs();
            whole = whole.max(err);
            largest = largest.max(s.phi_d.abs());
            if s.t >= 10.0 {
                at_rest = at_rest.max(err);
                if let Some(p) = previous {
                    drift = drift.max((s.phi_d - p).abs());
                }
                previous = Some(s.phi_d);
            }
        })
        .unwrap();
        let name = scenario.name();
        assert!(
            largest > 30.0 * q,
            "{name}: φd must be far above the resolution"
        );
        assert!(
            at_rest < 2.0 * q + 2.0 * drift,
            "{name}: {at_rest} vs 2q + 2δ = {}",
            2.0 * q + 2.0 * drift
        );
        assert!(whole < 3.0 * q, "{name}: {whole} vs 3q = {}", 3.0 * q);
    }
}

/// (39)-(45) give w' = −κw − ed with ed = −g sec²θ (φ̂d − φd). In the sampled loop w' equals
/// this exactly at t_k (F_k was computed from the state at t_k); over the held step ξ4' drifts,
/// so (w_{k+1} − w_k)/h = w'(t_k) + (h/2) ξ4''(t_k) + O(h²), with ξ4'' the rate of change of
/// ξ4' along the plant flow under the held F_k. The test removes the (h/2) ξ4'' term and bounds
/// the rest by the next Taylor term (h²/6)|ξ4'''|; ξ4''' ≈ g ω² θ'' with ω² = g(M+m)/(Ml) ≈ 7.35
/// and |θ''| ≲ 1 rad/s² here, i.e. ≈ 12 h², so 40 h² has a 3× margin. A sign error in ed (or in
/// κ) would leave a residual of 2|ed| (up to 4.4 in G2.2), far above it.
#[test]
fn manifold_obeys_its_designed_dynamics() {
    for scenario in [Scenario::G1, Scenario::G2_2] {
        let config = ClosedLoopConfig::for_scenario(scenario, Law::Dobc, ExponentRule::Published);
        let (plant, profile, p) = (config.plant, config.profile, config.controller);
        let controller = Controller::new(p).unwrap();
        let mut state = ControllerState::default();
        let mut integrator = Dopri5::new(1e-10, 1e-12);
        let mut y = [0.0; 4];
        let xi4_rate = |s: &[f64; 4], force: f64, d: f64| {
            let theta_ddot = derivatives(&plant, s, force, d)[3];
            let sec = 1.0 / s[2].cos();
            -p.gravity * sec * sec * (theta_ddot + 2.0 * s[3] * s[3] * s[2].tan())
        };
        let mut previous: Option<(f64, f64, f64)> = None; // w, ed, ξ4'' at t_{k-1}
        let (mut worst, mut worst_wrong_sign) = (0.0f64, f64::INFINITY);
        let mut largest_ed = 0.0f64;
        for k in 0..20_000 {
            let t = f64::from(k) * H;
            let m = measurement(&y, config.target);
            let out = controller.step(&mut state, &m, H).unwrap();
            let sec = 1.0 / y[2].cos();
            let ed =
                -p.gravity * sec * sec * (out.phi_d_hat - phi_d(&plant, y[2], profile.value(t)));
            if let Some((w0, ed0, xi4_acc)) = previous {
                let slope = (out.w - w0) / H;
                let residual = slope - (-p.kappa * w0 - ed0) - 0.5 * H * xi4_acc;
                worst = worst.max(residual.abs());
                if ed0.abs() > 0.1 {
                    let wrong = slope - (-p.kappa * w0 + ed0) - 0.5 * H * xi4_acc;
                    worst_wrong_sign = worst_wrong_sign.min(wrong.abs());
                }
            }
            largest_ed = largest_ed.max(ed.abs());
            // ξ4'' along the flow under the held force, within this step's disturbance piece.
            let seg = profile.segment(t + 0.5 * H);
            let dt = 1e-7;
            let f0 = derivatives(&plant, &y, out.force, profile.value_on_segment(t, seg));
            let y_ahead = core::array::from_fn(|i| y[i] + dt * f0[i]);
            let xi4_acc = (xi4_rate(&y_ahead, out.force, profile.value_on_segment(t + dt, seg))
                - xi4_rate(&y, out.force, profile.value_on_segment(t, seg)))
                / dt;
            previous = Some((out.w, ed, xi4_acc));
            y = advance_plant(
                &plant,
                profile,
                0.0,
                out.force,
                &mut integrator,
                t,
                y,
                t + H,
            )
            .unwrap();
        }
        let name = scenario.name();
        assert!(
            worst < 40.0 * H * H,
            "{name}: residual {worst:e} vs {:e}",
            40.0 * H * H
        );
        if scenario == Scenario::G2_2 {
            assert!(largest_ed > 1.0, "the jumps make ed large");
            assert!(
                worst_wrong_sign > 0.1,
                "a sign flip would be caught: {worst_wrong_sign}"
            );
        }
    }
}
