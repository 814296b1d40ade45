//! One observer update, term by term, against the equations written out here. Two controllers
//! that differ only in the observer gains (c1d, a1d, c2d, a2d) take a step from the same state
//! and measurement: everything but the correction fe(e) = c1d sig(e)^a1d + c2d sig(e)^a2d is
//! the same in both, so the difference of their ζ is that of their corrections alone. This
//! sees a dropped, swapped or mis-weighted term of fe in either discretization, and the
//! denominator of the backward difference e' (the previous step's h, not this one's).

use crane_model::controller::{
    Controller, ControllerParams, ControllerState, Discretization, Measurement,
};

const H1: f64 = 1e-3;
/// A sign-update bound h(ρd + kd) wide enough that the implicit update below is not clamped
/// (the second measurement is far from the first step's prediction, so e' is large).
const RHO_D: f64 = 4e4;
const K_D: f64 = 6e4;
/// A second step longer than the first, so e' over this step's h would differ.
const H2: f64 = 2.5e-3;

fn sig(y: f64, a: f64) -> f64 {
    y.abs().powf(a) * y.signum()
}

#[derive(Clone, Copy)]
struct Gains {
    c1d: f64,
    a1d: f64,
    c2d: f64,
    a2d: f64,
}

impl Gains {
    fn fe(&self, e: f64) -> f64 {
        self.c1d * sig(e, self.a1d) + self.c2d * sig(e, self.a2d)
    }
}

/// c1d ≠ c2d and a1d ≠ a2d in both sets, and no gain shared between them.
const A: Gains = Gains {
    c1d: 1.5,
    a1d: 1.7,
    c2d: 4.0,
    a2d: 0.4,
};
const B: Gains = Gains {
    c1d: 0.7,
    a1d: 2.5,
    c2d: 0.9,
    a2d: 0.8,
};

fn controller(discretization: Discretization, g: Gains) -> Controller {
    Controller::new(ControllerParams {
        discretization,
        c1d: g.c1d,
        a1d: g.a1d,
        c2d: g.c2d,
        a2d: g.a2d,
        rho_d: RHO_D,
        k_d: K_D,
        ..ControllerParams::default()
    })
    .expect("valid parameters")
}

const FIRST: Measurement = Measurement {
    x: 0.0,
    x_dot: 0.0,
    theta: 0.05,
    theta_dot: 0.1,
    p_d: 1.0,
};
/// Not where the first step's prediction put the crane, so the observer error e is not 0.
const SECOND: Measurement = Measurement {
    x: 0.002,
    x_dot: 0.3,
    theta: 0.06,
    theta_dot: 0.25,
    p_d: 1.0,
};

/// The state after a first step of `A`, and the outputs and states of `A` and `B` after a
/// second step from it.
fn second_steps(d: Discretization) -> (ControllerState, [(f64, ControllerState); 2]) {
    let mut first = ControllerState::default();
    controller(d, A)
        .step(&mut first, &FIRST, H1)
        .expect("first step");
    let step = |g: Gains| {
        let mut s = first;
        let out = controller(d, g)
            .step(&mut s, &SECOND, H2)
            .expect("second step");
        (out.e, s)
    };
    (first, [step(A), step(B)])
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-12 * scale.max(1.0)
}

#[test]
fn explicit_zeta_moves_by_minus_h_times_the_correction() {
    let (first, [(e_a, a), (e_b, b)]) = second_steps(Discretization::Explicit);
    assert_eq!(e_a, e_b, "e = ζ − ξ4 does not depend on the observer gains");
    let e = e_a;
    assert!(
        e.abs() > 1e-4,
        "the test needs a non-zero observer error, got {e}"
    );
    let expected = -H2 * (A.fe(e) - B.fe(e));
    let got = a.zeta - b.zeta;
    assert!(
        close(got, expected, first.zeta.abs()),
        "ζ_A − ζ_B = {got}, −h (fe_A(e) − fe_B(e)) = {expected}"
    );
    // The corrections differ far beyond the tolerance, so each term is seen.
    assert!(expected.abs() > 1e6 * 1e-12 * first.zeta.abs().max(1.0));
}

#[test]
fn implicit_zeta_solves_e_star_plus_h_fe_of_e_star_for_one_r() {
    let (first, [(e_a, a), (e_b, b)]) = second_steps(Discretization::Implicit);
    assert_eq!(e_a, e_b);
    let e = e_a;
    assert!(
        e.abs() > 1e-4,
        "the test needs a non-zero observer error, got {e}"
    );
    // ξ4 at the second sample is ζ − e; e* = ζ_next − ξ4.
    let chi4 = first.zeta - e;
    let r_a = (a.zeta - chi4) + H2 * A.fe(a.zeta - chi4);
    let r_b = (b.zeta - chi4) + H2 * B.fe(b.zeta - chi4);
    assert!(
        close(r_a, r_b, e.abs()),
        "e* + h fe(e*) must be the same r for both gain sets: {r_a} vs {r_b}"
    );
    assert!(
        ((a.zeta - chi4) - (b.zeta - chi4)).abs() > 1e-6 * e.abs(),
        "the two gain sets must give different e*"
    );
    // The correction the step applied, kept for the next step's consistent e_d.
    assert!(close(a.fe_applied, A.fe(a.zeta - chi4), A.fe(e).abs()));
}

#[test]
fn implicit_sign_update_uses_the_backward_difference_over_the_previous_step() {
    let (first, [(e, next), _]) = second_steps(Discretization::Implicit);
    assert!(
        (e - first.e_prev).abs() > 1e-4,
        "the test needs e to move between the samples"
    );
    // e_d = (e − e_prev)/h_prev + fe*_prev, and φ̂d moves to φ̂d_prev + cos²θ/g|_prev e_d,
    // within ±h(ρd + kd).
    let ed = (e - first.e_prev) / first.h_prev + first.fe_applied;
    let gap = first.phi_d_hat_prev + first.c2g_prev * ed - first.phi_d_hat;
    let bound = H2 * (RHO_D + K_D);
    assert!(
        gap.abs() < bound,
        "the update must not be clamped: {gap} vs {bound}"
    );
    let expected = first.phi_d_hat + gap;
    assert!(
        close(next.phi_d_hat, expected, expected.abs()),
        "φ̂d = {}, expected {expected}",
        next.phi_d_hat
    );
    // Over this step's h instead the estimate would be elsewhere.
    let over_h = first.phi_d_hat_prev
        + first.c2g_prev * ((e - first.e_prev) / H2 + first.fe_applied)
        - first.phi_d_hat;
    assert!((over_h - gap).abs() > 1e6 * 1e-12 * expected.abs().max(1.0));
}
