//! The 2-D overhead crane with constant cable length, eqs. (1)-(2), without small-angle
//! approximation.

use crate::error::{ParamError, require, require_all_finite};
use serde::{Deserialize, Serialize};

/// Physical parameters of the crane the plant simulates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantParams {
    /// Trolley mass M (kg).
    pub trolley_mass: f64,
    /// Payload mass m (kg).
    pub payload_mass: f64,
    /// Cable length l (m).
    pub cable_length: f64,
    /// Gravitational acceleration g (m/s²).
    pub gravity: f64,
    /// Viscous trolley friction b_x (N·s/m).
    pub viscous_friction: f64,
    /// Coulomb trolley friction level F_c (N).
    pub coulomb_friction: f64,
    /// Velocity scale v_eps (m/s) of the tanh that smooths Coulomb friction, keeping the ODE
    /// Lipschitz so the adaptive integrator does not stall at x' = 0.
    pub coulomb_velocity: f64,
}

impl Default for PlantParams {
    /// The FMU's start values: the paper's simulation crane (Section 4), frictionless.
    fn default() -> Self {
        use crate::start_values::plant::{F_c, M, b_x, g, l, m, v_eps};
        Self {
            trolley_mass: M,
            payload_mass: m,
            cable_length: l,
            gravity: g,
            viscous_friction: b_x,
            coulomb_friction: F_c,
            coulomb_velocity: v_eps,
        }
    }
}

impl PlantParams {
    /// Every parameter with the name of the plant FMU variable it is read from.
    pub fn named_values(&self) -> [(&'static str, f64); 7] {
        [
            ("M", self.trolley_mass),
            ("m", self.payload_mass),
            ("l", self.cable_length),
            ("g", self.gravity),
            ("b_x", self.viscous_friction),
            ("F_c", self.coulomb_friction),
            ("v_eps", self.coulomb_velocity),
        ]
    }

    /// Rejects parameters for which the dynamics are undefined or unphysical.
    ///
    /// Names in the error are the plant FMU's variables (`M`, `m`, `l`, `g`, `b_x`, `F_c`,
    /// `v_eps`).
    pub fn validate(&self) -> Result<(), ParamError> {
        require_all_finite(&self.named_values())?;
        require(self.trolley_mass > 0.0, "M", "M > 0", self.trolley_mass)?;
        require(self.payload_mass >= 0.0, "m", "m >= 0", self.payload_mass)?;
        require(self.cable_length > 0.0, "l", "l > 0", self.cable_length)?;
        require(self.gravity > 0.0, "g", "g > 0", self.gravity)?;
        require(
            self.viscous_friction >= 0.0,
            "b_x",
            "b_x >= 0",
            self.viscous_friction,
        )?;
        require(
            self.coulomb_friction >= 0.0,
            "F_c",
            "F_c >= 0",
            self.coulomb_friction,
        )?;
        require(
            self.coulomb_velocity > 0.0,
            "v_eps",
            "v_eps > 0",
            self.coulomb_velocity,
        )
    }
}

/// Plant state; the integrator works on the `[x, x', θ, θ']` array form.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantState {
    /// Trolley position x (m).
    pub x: f64,
    /// Trolley velocity x' (m/s).
    pub x_dot: f64,
    /// Payload swing angle θ from the vertical (rad).
    pub theta: f64,
    /// Swing rate θ' (rad/s).
    pub theta_dot: f64,
}

impl PlantState {
    /// Array form `[x, x', θ, θ']` used by [`derivatives`] and the integrator.
    pub const fn to_array(&self) -> [f64; 4] {
        [self.x, self.x_dot, self.theta, self.theta_dot]
    }

    /// Inverse of [`PlantState::to_array`].
    pub const fn from_array(a: [f64; 4]) -> Self {
        Self {
            x: a[0],
            x_dot: a[1],
            theta: a[2],
            theta_dot: a[3],
        }
    }
}

impl From<[f64; 4]> for PlantState {
    fn from(a: [f64; 4]) -> Self {
        Self::from_array(a)
    }
}

impl From<PlantState> for [f64; 4] {
    fn from(s: PlantState) -> Self {
        s.to_array()
    }
}

/// Trolley friction force (N) opposing x'; tanh-smoothed Coulomb part plus viscous part.
pub fn friction_force(p: &PlantParams, x_dot: f64) -> f64 {
    let viscous = p.viscous_friction * x_dot;
    // Without Coulomb friction (the paper's crane) skip the tanh: it is evaluated 7 times per
    // integrator step and was about a sixth of a closed-loop run's time.
    if p.coulomb_friction == 0.0 {
        return viscous;
    }
    viscous + p.coulomb_friction * (x_dot / p.coulomb_velocity).tanh()
}

/// Time derivative of `[x, x', θ, θ']` under force `force` and disturbance `disturbance` (N).
///
/// Solves (1)-(2) for the accelerations exactly:
/// `(M + m sin²θ) x'' = F + d − friction + m sinθ (g cosθ + l θ'²)`,
/// `θ'' = −(x'' cosθ + g sinθ) / l`.
pub fn derivatives(p: &PlantParams, s: &[f64; 4], force: f64, disturbance: f64) -> [f64; 4] {
    let [_, x_dot, theta, theta_dot] = *s;
    let (sin, cos) = theta.sin_cos();
    let m = p.payload_mass;
    let l = p.cable_length;
    let g = p.gravity;
    let inertia = p.trolley_mass + m * sin * sin;
    let x_ddot = (force + disturbance - friction_force(p, x_dot)
        + m * sin * (g * cos + l * theta_dot * theta_dot))
        / inertia;
    let theta_ddot = -(x_ddot * cos + g * sin) / l;
    [x_dot, x_ddot, theta_dot, theta_ddot]
}

/// The disturbance as the swing dynamics see it, eq. (6): `φd = −d cosθ / ((M + m sin²θ) l)`;
/// the observer estimates exactly this quantity.
pub fn phi_d(p: &PlantParams, theta: f64, disturbance: f64) -> f64 {
    let (sin, cos) = theta.sin_cos();
    -disturbance * cos / ((p.trolley_mass + p.payload_mass * sin * sin) * p.cable_length)
}

/// Total mechanical energy (J), payload height `−l cosθ`; conserved when F = d = friction = 0.
pub fn energy(p: &PlantParams, s: &[f64; 4]) -> f64 {
    let [_, x_dot, theta, theta_dot] = *s;
    let (sin, cos) = theta.sin_cos();
    let l = p.cable_length;
    let payload_vx = x_dot + l * theta_dot * cos;
    let payload_vy = l * theta_dot * sin;
    0.5 * p.trolley_mass * x_dot * x_dot
        + 0.5 * p.payload_mass * (payload_vx * payload_vx + payload_vy * payload_vy)
        - p.payload_mass * p.gravity * l * cos
}

/// Horizontal momentum (kg·m/s) `(M + m) x' + m l θ' cosθ`; conserved without horizontal force.
pub fn horizontal_momentum(p: &PlantParams, s: &[f64; 4]) -> f64 {
    let [_, x_dot, theta, theta_dot] = *s;
    (p.trolley_mass + p.payload_mass) * x_dot
        + p.payload_mass * p.cable_length * theta_dot * theta.cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrator::Dopri5;

    fn rubbing_crane() -> PlantParams {
        PlantParams {
            trolley_mass: 9.5,
            payload_mass: 3.0,
            cable_length: 0.7,
            gravity: 9.81,
            viscous_friction: 2.0,
            coulomb_friction: 1.5,
            coulomb_velocity: 0.05,
        }
    }

    #[test]
    fn accelerations_satisfy_both_equations_of_motion() {
        let p = rubbing_crane();
        for (i, s) in [
            [0.0, 0.3, 0.4, -1.1],
            [2.0, -0.7, -1.2, 0.5],
            [-1.0, 0.0, 0.0, 0.0],
            [0.5, 0.02, 1.5, 2.0],
        ]
        .iter()
        .enumerate()
        {
            let (force, d) = (10.0 * i as f64 - 7.0, 0.3 * i as f64);
            let [_, x_ddot, _, theta_ddot] = derivatives(&p, s, force, d);
            let (m, l, g) = (p.payload_mass, p.cable_length, p.gravity);
            let (sin, cos) = s[2].sin_cos();
            let friction = friction_force(&p, s[1]);
            // (1) with friction as part of the horizontal force, and (2).
            let eq1 = (p.trolley_mass + m) * x_ddot + m * l * theta_ddot * cos
                - m * l * s[3] * s[3] * sin
                - (force + d - friction);
            let eq2 = m * l * l * theta_ddot + m * l * x_ddot * cos + m * g * l * sin;
            assert!(eq1.abs() < 1e-12 && eq2.abs() < 1e-12, "{eq1} {eq2}");
        }
    }

    #[test]
    fn phi_d_is_the_disturbance_share_of_theta_ddot() {
        let p = PlantParams::default();
        for s in [[0.0, 0.3, 0.4, -1.1], [1.0, 0.0, -0.9, 0.2]] {
            let with = derivatives(&p, &s, 12.0, 7.5)[3];
            let without = derivatives(&p, &s, 12.0, 0.0)[3];
            assert!((with - without - phi_d(&p, s[2], 7.5)).abs() < 1e-12);
        }
    }

    #[test]
    fn power_balance_matches_energy_derivative() {
        // dE/dt = (F + d − friction) x' along the flow.
        let p = rubbing_crane();
        let s = [0.1, 0.8, 0.6, -0.9];
        let (force, d) = (4.0, -1.5);
        let ds = derivatives(&p, &s, force, d);
        let eps = 1e-6;
        let shifted = |k: f64| core::array::from_fn::<f64, 4, _>(|i| s[i] + k * eps * ds[i]);
        let de_dt = (energy(&p, &shifted(1.0)) - energy(&p, &shifted(-1.0))) / (2.0 * eps);
        let power = (force + d - friction_force(&p, s[1])) * s[1];
        assert!((de_dt - power).abs() < 1e-6, "{de_dt} vs {power}");
    }

    #[test]
    fn free_swing_conserves_energy_and_momentum() {
        let p = PlantParams::default();
        let y0 = [0.0, 0.5, 10f64.to_radians(), 0.0];
        let mut integrator = Dopri5::new(1e-11, 1e-13);
        let e0 = energy(&p, &y0);
        let p0 = horizontal_momentum(&p, &y0);
        let mut y = y0;
        let mut worst = (0.0f64, 0.0f64);
        for k in 0..200 {
            let (t0, t1) = (k as f64 * 0.1, (k + 1) as f64 * 0.1);
            y = integrator
                .integrate(|_, s| derivatives(&p, s, 0.0, 0.0), t0, y, t1)
                .unwrap();
            worst.0 = worst.0.max(((energy(&p, &y) - e0) / e0).abs());
            worst.1 = worst.1.max(((horizontal_momentum(&p, &y) - p0) / p0).abs());
        }
        assert!(worst.0 < 1e-8 && worst.1 < 1e-8, "{worst:?}");
        // The run must really have swung (guards against a frozen state).
        assert!(y[0] > 5.0);
    }

    #[test]
    fn small_swing_frequency_on_free_trolley() {
        let p = PlantParams::default();
        let expected = (p.gravity * (p.trolley_mass + p.payload_mass)
            / (p.trolley_mass * p.cable_length))
            .sqrt();
        let mut integrator = Dopri5::new(1e-12, 1e-15);
        let mut y = [0.0, 0.0, 0.1f64.to_radians(), 0.0];
        let dt = 1e-3;
        let mut crossings = [0.0; 12];
        let mut found = 0;
        let mut k = 0u32;
        while found < crossings.len() && k < 100_000 {
            let t0 = f64::from(k) * dt;
            let y1 = integrator
                .integrate(|_, s| derivatives(&p, s, 0.0, 0.0), t0, y, t0 + dt)
                .unwrap();
            if y[2] != 0.0 && y[2].signum() != y1[2].signum() {
                crossings[found] = t0 + dt * y[2] / (y[2] - y1[2]);
                found += 1;
            }
            y = y1;
            k += 1;
        }
        assert_eq!(found, crossings.len());
        // Zero crossings are half a period apart.
        let period = 2.0 * (crossings[found - 1] - crossings[0]) / (found - 1) as f64;
        let measured = 2.0 * core::f64::consts::PI / period;
        assert!(
            ((measured - expected) / expected).abs() < 1e-4,
            "{measured} vs {expected}"
        );
    }

    #[test]
    fn validation_names_the_offending_parameter() {
        assert_eq!(PlantParams::default().validate(), Ok(()));
        type Edit = fn(&mut PlantParams);
        let cases: [(Edit, &str, &str); 10] = [
            (|p| p.trolley_mass = 0.0, "M", "M > 0"),
            (|p| p.payload_mass = -1.0, "m", "m >= 0"),
            (|p| p.cable_length = -2.0, "l", "l > 0"),
            (|p| p.gravity = 0.0, "g", "g > 0"),
            (|p| p.viscous_friction = -0.1, "b_x", "b_x >= 0"),
            (|p| p.coulomb_friction = -3.0, "F_c", "F_c >= 0"),
            (|p| p.coulomb_velocity = 0.0, "v_eps", "v_eps > 0"),
            (|p| p.gravity = f64::NAN, "g", "finite"),
            (|p| p.trolley_mass = f64::INFINITY, "M", "finite"),
            (
                |p| p.coulomb_velocity = f64::NEG_INFINITY,
                "v_eps",
                "finite",
            ),
        ];
        for (edit, name, rule) in cases {
            let mut p = PlantParams::default();
            edit(&mut p);
            let err = p.validate().unwrap_err();
            assert_eq!((err.parameter, err.rule), (name, rule));
        }
        let p = PlantParams {
            payload_mass: 0.0,
            ..PlantParams::default()
        };
        assert_eq!(p.validate(), Ok(()), "a massless payload is allowed");
    }

    #[test]
    fn state_array_round_trip() {
        let s = PlantState {
            x: 1.0,
            x_dot: 2.0,
            theta: 3.0,
            theta_dot: 4.0,
        };
        assert_eq!(s.to_array(), [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(PlantState::from_array(s.to_array()), s);
    }
}
