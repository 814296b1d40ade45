//! The paper's DOBC law (39)-(46) with the observer (24)-(27) it feeds: the μ exponents, the
//! coordinates (9)/(16) in which the crane is a chain of integrators, and one sample of §5.

use super::observer::implicit_observer_error;
use super::soft_start::soft_start_reference;
use super::{
    ControlOutput, Controller, ControllerParams, ControllerState, Discretization, Evaluation,
    ExponentRule, InputError, Measurement, finite,
};
use serde::{Deserialize, Serialize};

/// Exponents `[a1, a2, a3, a4]` of μ (40) for `a4 = alpha`.
///
/// `Theory` is eq. (42): `a3 = a/(2−a)`, `a2 = a/(3−2a)`, `a1 = a/(4−3a)`;
/// `Published` replaces a1 by a3, which is what Table 1 was computed with.
pub fn exponents(alpha: f64, rule: ExponentRule) -> [f64; 4] {
    let a = alpha;
    let a3 = a / (2.0 - a);
    let a2 = a / (3.0 - 2.0 * a);
    let a1 = match rule {
        ExponentRule::Theory => a / (4.0 - 3.0 * a),
        ExponentRule::Published => a3,
    };
    [a1, a2, a3, a]
}

/// `sgn(y)|y|^a` with `sgn(0) = 0`; NaN propagates so a bad input cannot hide.
pub fn sig(y: f64, a: f64) -> f64 {
    if y == 0.0 {
        0.0
    } else {
        y.signum() * y.abs().powf(a)
    }
}

/// The direction the observer moves φ̂d: +1, or −1 in the test-only mutant that `verify` must
/// catch (the product multiplies by exactly 1.0, which changes no bit).
const OBSERVER_SIGN: f64 = if cfg!(feature = "mutant-observer-sign") {
    -1.0
} else {
    1.0
};

/// `sgn(y)` with `sgn(0) = 0` (unlike `f64::signum`); NaN propagates.
pub(super) fn sgn(y: f64) -> f64 {
    if y == 0.0 { 0.0 } else { y.signum() }
}

/// The transformed coordinates (9)/(16) and the trigonometric factors the law reuses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transformed {
    /// ξ1..ξ4 of (16).
    pub xi: [f64; 4],
    /// sec θ.
    pub sec: f64,
    /// tan θ.
    pub tan: f64,
    /// cos² θ.
    pub cos2: f64,
}

/// Coordinates in which the crane is a chain of integrators, eqs. (9) and (16):
/// `ξ1 = x + l ln(secθ + tanθ) − pd`, `ξ2 = x' + l θ' secθ`, `ξ3 = −g tanθ`,
/// `ξ4 = −g sec²θ θ'`.
pub fn transform(params: &ControllerParams, m: &Measurement) -> Transformed {
    let (sin, cos) = m.theta.sin_cos();
    let sec = 1.0 / cos;
    let tan = sin / cos;
    let l = params.cable_length;
    let g = params.gravity;
    Transformed {
        xi: [
            m.x + l * (sec + tan).ln() - m.p_d,
            m.x_dot + l * m.theta_dot * sec,
            -g * tan,
            -g * sec * sec * m.theta_dot,
        ],
        sec,
        tan,
        cos2: cos * cos,
    }
}

impl Controller {
    pub(super) fn evaluate_dobc(
        &self,
        state: &ControllerState,
        m: &Measurement,
        h: Option<f64>,
    ) -> Result<Evaluation, InputError> {
        let p = &self.params;
        let [a1, a2, a3, a4] = self.exponents;
        let g = p.gravity;
        let implicit = p.discretization == Discretization::Implicit;
        let (start_x, elapsed) = if state.started {
            (state.start_x, state.elapsed)
        } else {
            (m.x, 0.0)
        };
        // Soft start: the transformed states track the moving target p_r and its derivatives
        // (ξ1 = χ1 − p_r, ξ2 = χ2 − ṗ_r, ξ3 = χ3 − p̈_r, ξ4 = χ4 − p⃛_r); off, p_r = p_d.
        let soft = p.soft_start_time > 0.0 && elapsed < p.soft_start_time;
        let reference = soft_start_reference(p.soft_start_time, start_x, m.p_d, elapsed);
        let tr = transform(
            p,
            &Measurement {
                p_d: reference[0],
                ..*m
            },
        );
        // The observer works on χ4, which does not depend on the target.
        let chi4 = tr.xi[3];
        let [xi1, xi2, xi3, xi4] = if soft {
            let [xi1, chi2, chi3, chi4] = tr.xi;
            [
                xi1,
                chi2 - reference[1],
                chi3 - reference[2],
                chi4 - reference[3],
            ]
        } else {
            tr.xi
        };

        // Step 2: first-step initialisation (virtual until committed).
        let (zeta, e_prev, integral_mu, phi_d_hat) = if state.started {
            (state.zeta, state.e_prev, state.integral_mu, state.phi_d_hat)
        } else {
            (chi4, 0.0, 0.0, 0.0)
        };

        // Step 3: observer error and the sliding variable ed. The implicit scheme's ed adds the
        // correction the last step really applied, which makes it consistent
        // (docs/controller.md §5.4).
        let e = zeta - chi4;
        let fe = if implicit {
            0.0 // not needed: its ζ update solves for the new correction
        } else {
            p.c1d * sig(e, p.a1d) + p.c2d * sig(e, p.a2d)
        };
        let e_dot = if state.started {
            if !(state.h_prev.is_finite() && state.h_prev > 0.0) {
                return Err(InputError::StepSize { h: state.h_prev });
            }
            (e - e_prev) / state.h_prev
        } else {
            0.0
        };
        let ed = e_dot + if implicit { state.fe_applied } else { fe };

        // Step 4: control law (39)-(46) with the current estimate.
        let mu =
            -p.k4 * sig(xi4, a4) - p.k3 * sig(xi3, a3) - p.k2 * sig(xi2, a2) - p.k1 * sig(xi1, a1);
        let w = xi4 - integral_mu;
        let c2g = tr.cos2 / g;
        let curvature = 2.0 * m.theta_dot * m.theta_dot * tr.tan;
        let mut u = -phi_d_hat - curvature + p.kappa * c2g * w - c2g * mu;
        if soft {
            // w' = −κw − ed needs ξ4' = χ4' − p⁗_r, so u also feeds the target's snap forward.
            u -= c2g * reference[4];
        }
        let sin = m.theta.sin();
        let inertia = p.trolley_mass + p.payload_mass * sin * sin;
        let phi_u = -inertia * p.cable_length * tr.sec;
        let swing = p.payload_mass * p.cable_length * m.theta_dot * m.theta_dot * sin;
        let gravity = (p.trolley_mass + p.payload_mass) * g * tr.tan;
        let force_cmd = finite(phi_u * u - swing - gravity, "F")?;

        // Actuator limit: the observer must see the u of the force actually applied, or it
        // reads the cut-off part as disturbance; ∫μ must not wind further into the limit
        // (∂F/∂I = −φu κ cos²θ/g > 0, so μ of the limit's sign deepens it).
        let limit = p.force_limit;
        let (force, u_applied, integrate) = if limit > 0.0 && force_cmd.abs() > limit {
            let force = limit.copysign(force_cmd);
            (
                force,
                (force + swing + gravity) / phi_u,
                mu * force_cmd <= 0.0,
            )
        } else {
            (force_cmd, u, true)
        };

        let output = ControlOutput {
            force,
            phi_d_hat,
            d_hat: finite(phi_d_hat * phi_u, "d_hat")?,
            w: finite(w, "w")?,
            e: finite(e, "e")?,
        };

        // Step 5: advance the states over h with this step's applied u and φ̂d.
        let Some(h) = h else {
            return Ok(Evaluation {
                output,
                next: *state,
            });
        };
        let predicted_rate = -g * tr.sec * tr.sec * (u_applied + phi_d_hat + curvature);
        let integral_mu = if integrate {
            integral_mu + h * mu
        } else {
            integral_mu
        };
        let gain = p.rho_d + p.k_d;
        let next = if implicit {
            // ζ' = b − fe(ζ − ξ4) by implicit Euler with ξ4 frozen at t_k: e* + h fe(e*) = r.
            let r = e + h * predicted_rate;
            let e_star = implicit_observer_error(r, h, p.c1d, p.a1d, p.c2d, p.a2d);
            // φd − φ̂d as the last step measured it, minus how far φ̂d has moved since.
            let phi_gap = if state.started {
                state.phi_d_hat_prev + state.c2g_prev * ed - phi_d_hat
            } else {
                0.0
            };
            ControllerState {
                started: true,
                zeta: finite(chi4 + e_star, "zeta")?,
                e_prev: e,
                h_prev: h,
                integral_mu: finite(integral_mu, "integral_mu")?,
                phi_d_hat: finite(
                    phi_d_hat + OBSERVER_SIGN * phi_gap.clamp(-h * gain, h * gain),
                    "phi_d_hat",
                )?,
                integral_sin: state.integral_sin,
                fe_applied: finite((r - e_star) / h, "fe_applied")?,
                c2g_prev: c2g,
                phi_d_hat_prev: phi_d_hat,
                start_x,
                elapsed: elapsed + h,
            }
        } else {
            let zeta_dot = predicted_rate - fe;
            ControllerState {
                started: true,
                zeta: finite(zeta + h * zeta_dot, "zeta")?,
                e_prev: e,
                h_prev: h,
                integral_mu: finite(integral_mu, "integral_mu")?,
                phi_d_hat: finite(
                    phi_d_hat + OBSERVER_SIGN * (h * gain * sgn(ed)),
                    "phi_d_hat",
                )?,
                start_x,
                elapsed: elapsed + h,
                ..*state
            }
        };
        Ok(Evaluation { output, next })
    }
}
