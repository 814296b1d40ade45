//! The plant's equations of motion against two facts that do not use their form: the rigid
//! pendulum's constraint l θ'' + x'' cosθ + g sinθ = 0, and the energy balance
//! dE/dt = x' (F + d − b_x x' − F_c tanh(x'/v_eps)) with
//! E = ½(M + m) x'² + m l x' θ' cosθ + ½ m l² θ'² − m g l cosθ (the crane's kinetic and
//! potential energy, written from the payload's position (x + l sinθ, −l cosθ)). For x' ≠ 0 the
//! two fix x'' and θ'' uniquely, so a wrong sign or a missing term in either equation of
//! motion, in the friction or in the gravity coupling, breaks one of them.

use crane_model::plant::{PlantParams, derivatives};

/// A small deterministic generator, so the cases are the same on every run.
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

#[test]
fn equations_of_motion_keep_the_pendulum_constraint_and_the_energy_balance() {
    let mut rng = Lcg(0x5eed_c0de);
    for case in 0..500 {
        let p = PlantParams {
            trolley_mass: rng.uniform(1.0, 50.0),
            payload_mass: rng.uniform(0.5, 30.0),
            cable_length: rng.uniform(0.3, 8.0),
            gravity: rng.uniform(9.0, 10.5),
            viscous_friction: rng.uniform(0.0, 5.0),
            coulomb_friction: rng.uniform(0.0, 8.0),
            coulomb_velocity: rng.uniform(0.002, 0.2),
        };
        let x_dot = rng.uniform(-2.0, 2.0);
        let theta = rng.uniform(-1.2, 1.2);
        let theta_dot = rng.uniform(-2.0, 2.0);
        let (force, d) = (rng.uniform(-100.0, 100.0), rng.uniform(-20.0, 20.0));
        let [v, x_ddot, w, theta_ddot] = derivatives(&p, &[0.3, x_dot, theta, theta_dot], force, d);
        assert_eq!(
            (v, w),
            (x_dot, theta_dot),
            "case {case}: the rates are the states"
        );

        let (m, l, g) = (p.payload_mass, p.cable_length, p.gravity);
        let (sin, cos) = theta.sin_cos();
        let constraint = l * theta_ddot + x_ddot * cos + g * sin;
        let scale = l * theta_ddot.abs() + x_ddot.abs() + g;
        assert!(
            constraint.abs() <= 1e-12 * scale,
            "case {case}: pendulum constraint off by {constraint}"
        );

        let d_energy = (p.trolley_mass + m) * x_dot * x_ddot
            + m * l
                * (x_ddot * theta_dot * cos + x_dot * theta_ddot * cos
                    - x_dot * theta_dot * theta_dot * sin)
            + m * l * l * theta_dot * theta_ddot
            + m * g * l * sin * theta_dot;
        let friction =
            p.viscous_friction * x_dot + p.coulomb_friction * (x_dot / p.coulomb_velocity).tanh();
        let power = x_dot * (force + d - friction);
        let scale = (p.trolley_mass + m) * (x_dot * x_ddot).abs()
            + m * l * l * (theta_dot * theta_ddot).abs()
            + m * g * l * theta_dot.abs()
            + power.abs()
            + 1.0;
        assert!(
            (d_energy - power).abs() <= 1e-11 * scale,
            "case {case}: dE/dt = {d_energy}, power of F + d − friction = {power}"
        );
    }
}
