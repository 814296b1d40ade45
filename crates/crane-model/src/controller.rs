//! The sampled-data anti-sway controllers: the paper's DOBC law (§2-§5: finite-time
//! disturbance observer plus the (39)-(46) manifold law) and the reconstructed comparison laws
//! EDC and PSCDC (§6). Section numbers are those of `docs/controller.md`.

pub use crate::error::ParamError;
use crate::error::{require, require_all_finite, selector};
use crate::plant::PlantParams;
use core::f64::consts::FRAC_PI_2;
use core::fmt;
use serde::{Deserialize, Serialize};

selector! {
    /// Which control law computes F; the discriminants are the controller FMU's `law` values.
    pub enum Law as "law" {
        /// The paper's disturbance-observer-based controller, (39)-(46).
        #[default]
        Dobc = 1,
        /// Enhanced damping-based control, (55) as reconstructed in §6.
        Edc = 2,
        /// Partially saturated coupled-dissipation control, (57) as reconstructed in §6.
        Pscdc = 3,
    }
}

selector! {
    /// How the ξ1..ξ4 exponents follow from α (§4): the paper's tables were made with
    /// `Published`, the FMU's start value (the derived default agrees with it).
    pub enum ExponentRule as "exponent_rule" {
        /// Eq. (42), what the finite-time proof needs; slower.
        Theory = 1,
        /// ξ1 exponent = a3, which reproduces Table 1.
        #[default]
        Published = 2,
    }
}

selector! {
    /// How one sample advances the observer; the discriminants are the FMU's `discretization`.
    pub enum Discretization as "discretization" {
        /// Explicit Euler, the spec's §5 reference algorithm: unstable for large h·|e|^(a1d−1)
        /// and chattering by (ρd + kd)·h.
        Explicit = 1,
        /// Implicit Euler of the stiff observer term and of the set-valued sign, driven by a
        /// consistent disturbance error: finite for every h > 0, no chatter.
        #[default]
        Implicit = 2,
    }
}

/// Everything the controller knows: the selected law, its model of the crane and the gains.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerParams {
    /// Control law.
    pub law: Law,
    /// Exponent rule for the DOBC law.
    pub exponent_rule: ExponentRule,
    /// How the observer is advanced over a sample.
    pub discretization: Discretization,
    /// Actuator limit on |F| (N); 0 means no limit.
    pub force_limit: f64,
    /// Soft cart start (Remark 4): the time Ts (s) over which the target moves from the initial
    /// trolley position to p_d; 0 means off (a step to p_d, the paper's law).
    pub soft_start_time: f64,
    /// Trolley mass M (kg) assumed by the law.
    pub trolley_mass: f64,
    /// Payload mass m (kg) assumed by the law.
    pub payload_mass: f64,
    /// Cable length l (m) assumed by the law.
    pub cable_length: f64,
    /// Gravity g (m/s²) assumed by the law.
    pub gravity: f64,
    /// Manifold convergence rate κ of (45).
    pub kappa: f64,
    /// Gain of sig(ξ1) in μ (40).
    pub k1: f64,
    /// Gain of sig(ξ2) in μ (40).
    pub k2: f64,
    /// Gain of sig(ξ3) in μ (40).
    pub k3: f64,
    /// Gain of sig(ξ4) in μ (40).
    pub k4: f64,
    /// α = a4, from which the other exponents follow.
    pub alpha: f64,
    /// Observer margin ρd of (27).
    pub rho_d: f64,
    /// Observer gain kd of (27), must exceed the bound on |φd'|.
    pub k_d: f64,
    /// Observer gain c1d of (25).
    pub c1d: f64,
    /// Observer gain c2d of (25).
    pub c2d: f64,
    /// Observer exponent a1d ≥ 1 of (25).
    pub a1d: f64,
    /// Observer exponent a2d ∈ (0, 1) of (25).
    pub a2d: f64,
    /// EDC kp.
    pub edc_kp: f64,
    /// EDC kd.
    pub edc_kd: f64,
    /// EDC kE.
    pub edc_ke: f64,
    /// EDC λ.
    pub edc_lambda: f64,
    /// PSCDC kp.
    pub pscdc_kp: f64,
    /// PSCDC kd.
    pub pscdc_kd: f64,
    /// Largest |θ| (rad) accepted; the transformation (9) is singular at 90°.
    pub theta_limit: f64,
}

impl Default for ControllerParams {
    /// The FMU's start values: the paper's simulation gains (Section 4) and interface defaults.
    fn default() -> Self {
        use crate::start_values::controller as xml;
        // Evaluated at compile time: a selector start value without a variant fails the build.
        const LAW: Law = Law::from_value(xml::law).expect("law start value");
        const RULE: ExponentRule =
            ExponentRule::from_value(xml::exponent_rule).expect("exponent_rule start value");
        const DISCRETIZATION: Discretization =
            Discretization::from_value(xml::discretization).expect("discretization start value");
        Self {
            law: LAW,
            exponent_rule: RULE,
            discretization: DISCRETIZATION,
            force_limit: xml::force_limit,
            soft_start_time: xml::soft_start_time,
            trolley_mass: xml::M,
            payload_mass: xml::m,
            cable_length: xml::l,
            gravity: xml::g,
            kappa: xml::kappa,
            k1: xml::k1,
            k2: xml::k2,
            k3: xml::k3,
            k4: xml::k4,
            alpha: xml::alpha,
            rho_d: xml::rho_d,
            k_d: xml::k_d,
            c1d: xml::c1d,
            c2d: xml::c2d,
            a1d: xml::a1d,
            a2d: xml::a2d,
            edc_kp: xml::edc_kp,
            edc_kd: xml::edc_kd,
            edc_ke: xml::edc_kE,
            edc_lambda: xml::edc_lambda,
            pscdc_kp: xml::pscdc_kp,
            pscdc_kd: xml::pscdc_kd,
            theta_limit: xml::theta_limit,
        }
    }
}

const RULE_K4_K3_K2: &str = "k4 k3 > k2";
const RULE_K4_K3_K2_K1: &str = "k4 k3 k2 > k2^2 + k4^2 k1";

/// First failing Routh condition as (parameter it bounds, rule, value).
fn routh_violation(
    k1: f64,
    k2: f64,
    k3: f64,
    k4: f64,
) -> Option<(&'static str, &'static str, f64)> {
    let gains = [
        ("k1", "k1 > 0", k1),
        ("k2", "k2 > 0", k2),
        ("k3", "k3 > 0", k3),
        ("k4", "k4 > 0", k4),
    ];
    if let Some(violation) = first_non_positive(&gains) {
        return Some(violation);
    }
    let second_row_positive = k4 * k3 > k2;
    if !second_row_positive {
        // Upper bound on k2 given k3, k4.
        return Some(("k2", RULE_K4_K3_K2, k2));
    }
    let third_row_positive = k4 * k3 * k2 > k2 * k2 + k4 * k4 * k1;
    if !third_row_positive {
        // Upper bound on k1 given k2..k4.
        return Some(("k1", RULE_K4_K3_K2_K1, k1));
    }
    None
}

/// The first of `values`, as (parameter, rule, value), that is not > 0 (NaN is not).
fn first_non_positive(
    values: &[(&'static str, &'static str, f64)],
) -> Option<(&'static str, &'static str, f64)> {
    values.iter().copied().find(|&(_, _, v)| {
        let positive = v > 0.0;
        !positive
    })
}

/// Routh test for `s⁴ + k4 s³ + k3 s² + k2 s + k1` being Hurwitz; `Err` names the first
/// failing inequality, so a user sees which gain to change.
pub fn routh_hurwitz(k1: f64, k2: f64, k3: f64, k4: f64) -> Result<(), &'static str> {
    match routh_violation(k1, k2, k3, k4) {
        None => Ok(()),
        Some((_, rule, _)) => Err(rule),
    }
}

/// The Hurwitz margin of `s⁴ + k4 s³ + k3 s² + k2 s + k1`: minus the largest real part of its
/// roots (the eigenvalues of its companion matrix). Positive exactly when the Routh test
/// passes; how far the slowest mode of the ideal chain ξ4' = μ is from instability (1/s).
pub fn hurwitz_margin(k1: f64, k2: f64, k3: f64, k4: f64) -> f64 {
    // Companion matrix of the monic quartic: ones on the subdiagonal, −coefficients in the
    // last column.
    let companion = nalgebra::Matrix4::new(
        0.0, 0.0, 0.0, -k1, //
        1.0, 0.0, 0.0, -k2, //
        0.0, 1.0, 0.0, -k3, //
        0.0, 0.0, 1.0, -k4,
    );
    let largest = companion
        .complex_eigenvalues()
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max);
    -largest
}

impl ControllerParams {
    /// The crane the law assumes, as the (frictionless) plant it models.
    pub fn crane(&self) -> PlantParams {
        PlantParams {
            trolley_mass: self.trolley_mass,
            payload_mass: self.payload_mass,
            cable_length: self.cable_length,
            gravity: self.gravity,
            ..PlantParams::default()
        }
    }

    /// Every Real parameter with the name of the controller FMU variable it is read from.
    pub fn named_values(&self) -> [(&'static str, f64); 25] {
        // M, m, l and g, named as the plant names them.
        let [m_t, m_p, l, g, ..] = self.crane().named_values();
        [
            m_t,
            m_p,
            l,
            g,
            ("kappa", self.kappa),
            ("k1", self.k1),
            ("k2", self.k2),
            ("k3", self.k3),
            ("k4", self.k4),
            ("alpha", self.alpha),
            ("rho_d", self.rho_d),
            ("k_d", self.k_d),
            ("c1d", self.c1d),
            ("c2d", self.c2d),
            ("a1d", self.a1d),
            ("a2d", self.a2d),
            ("edc_kp", self.edc_kp),
            ("edc_kd", self.edc_kd),
            ("edc_kE", self.edc_ke),
            ("edc_lambda", self.edc_lambda),
            ("pscdc_kp", self.pscdc_kp),
            ("pscdc_kd", self.pscdc_kd),
            ("theta_limit", self.theta_limit),
            ("force_limit", self.force_limit),
            ("soft_start_time", self.soft_start_time),
        ]
    }

    /// Rejects parameters outside the conditions of Theorem 1 and §4, or for which the law is
    /// undefined; names are the controller FMU's variables.
    pub fn validate(&self) -> Result<(), ParamError> {
        require_all_finite(&self.named_values())?;
        self.crane().validate()?;
        let gains = [
            ("kappa", "kappa > 0", self.kappa),
            ("rho_d", "rho_d > 0", self.rho_d),
            ("k_d", "k_d > 0", self.k_d),
            ("c1d", "c1d > 0", self.c1d),
            ("c2d", "c2d > 0", self.c2d),
            ("edc_kp", "edc_kp > 0", self.edc_kp),
            ("edc_kd", "edc_kd > 0", self.edc_kd),
            ("edc_kE", "edc_kE > 0", self.edc_ke),
            ("edc_lambda", "edc_lambda > 0", self.edc_lambda),
            ("pscdc_kp", "pscdc_kp > 0", self.pscdc_kp),
            ("pscdc_kd", "pscdc_kd > 0", self.pscdc_kd),
        ];
        let violation = routh_violation(self.k1, self.k2, self.k3, self.k4)
            .or_else(|| first_non_positive(&gains));
        if let Some((parameter, rule, value)) = violation {
            return Err(ParamError {
                parameter,
                rule,
                value,
            });
        }
        require(
            self.alpha > 0.0 && self.alpha < 1.0,
            "alpha",
            "0 < alpha < 1",
            self.alpha,
        )?;
        require(self.a1d >= 1.0, "a1d", "a1d >= 1", self.a1d)?;
        require(
            self.a2d > 0.0 && self.a2d < 1.0,
            "a2d",
            "0 < a2d < 1",
            self.a2d,
        )?;
        require(
            self.theta_limit > 0.0 && self.theta_limit < FRAC_PI_2,
            "theta_limit",
            "0 < theta_limit < pi/2",
            self.theta_limit,
        )?;
        require(
            self.force_limit >= 0.0,
            "force_limit",
            "force_limit >= 0 (0 = no limit)",
            self.force_limit,
        )?;
        require(
            self.soft_start_time == 0.0 || self.soft_start_time >= MIN_SOFT_START_TIME,
            "soft_start_time",
            "soft_start_time = 0 (off) or >= 1e-6 s",
            self.soft_start_time,
        )
    }
}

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

/// `sgn(y)` with `sgn(0) = 0` (unlike `f64::signum`); NaN propagates.
fn sgn(y: f64) -> f64 {
    if y == 0.0 { 0.0 } else { y.signum() }
}

/// The unique root `e*` of `e* + h (c1 sig(e*)^a1 + c2 sig(e*)^a2) = r` for h, c1, c2 > 0,
/// a1 ≥ 1, 0 < a2 < 1: one implicit Euler step of the observer's stiff term.
///
/// The left side is odd and strictly increasing, so `sgn e* = sgn r` and `|e*| ≤ |r|`. For
/// `y = |e*|` it is convex and increasing in `v = ln y`, so Newton's method in v started at the
/// upper bracket (each of the three terms alone reaching |r|) descends monotonically; the lower
/// bracket uses |r|/3 (at the root the largest term is at least |r|/3), and an iterate that
/// leaves the bracket (rounding) is replaced by bisection. Non-finite `r` gives NaN.
pub fn implicit_observer_error(r: f64, h: f64, c1: f64, a1: f64, c2: f64, a2: f64) -> f64 {
    if r == 0.0 || !r.is_finite() {
        return if r == 0.0 { 0.0 } else { f64::NAN };
    }
    let s = r.abs();
    let ln_s = s.ln();
    let ln_a = (h * c1).ln();
    let ln_b = (h * c2).ln();
    let bound = |l: f64| l.min((l - ln_a) / a1).min((l - ln_b) / a2);
    let mut hi = bound(ln_s);
    let mut lo = bound(ln_s - LN_3);
    let mut v = hi;
    for _ in 0..IMPLICIT_MAX_ITERATIONS {
        let t0 = v.exp();
        let t1 = (ln_a + a1 * v).exp();
        let t2 = (ln_b + a2 * v).exp();
        let excess = t0 + t1 + t2 - s;
        if excess > 0.0 {
            hi = v;
        } else if excess < 0.0 {
            lo = v;
        } else {
            break;
        }
        let slope = t0 + a1 * t1 + a2 * t2;
        let mut next = v - excess / slope;
        if !(next >= lo && next <= hi) {
            next = 0.5 * (lo + hi);
        }
        let converged = (next - v).abs() <= IMPLICIT_TOLERANCE;
        v = next;
        if converged || hi - lo <= IMPLICIT_TOLERANCE {
            break;
        }
    }
    r.signum() * v.exp()
}

/// ln 3, for the lower bracket.
const LN_3: f64 = 1.098_612_288_668_109_8;
/// A change of v = ln|e*| this small is a relative change of |e*| below 1e-14; Newton is then
/// past its quadratic phase, so the next iterate would not differ in f64.
const IMPLICIT_TOLERANCE: f64 = 1e-14;
/// Bisection alone would reach the tolerance within this many halvings of any f64 bracket.
const IMPLICIT_MAX_ITERATIONS: usize = 200;

/// Below this the profile's snap, (p_d − x0)/Ts⁴, is not a number a crane can follow (and
/// overflows f64 long before Ts reaches 0).
const MIN_SOFT_START_TIME: f64 = 1e-6;

/// The soft-start target and its first four time derivatives `[p_r, ṗ_r, p̈_r, p⃛_r, p⁗_r]`
/// at time `t` after the start: `p_r = x0 + (p_d − x0) s(t/Ts)` with the 9th-order
/// `s(τ) = 126τ⁵ − 420τ⁶ + 540τ⁷ − 315τ⁸ + 70τ⁹`, whose derivatives up to the fourth vanish at
/// τ = 0 and τ = 1, so that the law, which needs p⁗_r, starts and ends without a force step.
/// With `Ts = 0` or `t ≥ Ts` it is `[p_d, 0, 0, 0, 0]`.
pub fn soft_start_reference(ts: f64, x0: f64, p_d: f64, t: f64) -> [f64; 5] {
    if !(ts > 0.0 && t < ts) {
        return [p_d, 0.0, 0.0, 0.0, 0.0];
    }
    let tau = t.max(0.0) / ts;
    let q = tau * (1.0 - tau);
    let slope = 1.0 - 2.0 * tau;
    let d = p_d - x0;
    // With q = τ(1 − τ): s' = 630 q⁴, s'' = 2520 q³(1 − 2τ), s⁽³⁾ = 2520 q²(3 − 14q),
    // s⁽⁴⁾ = 15120 q(1 − 2τ)(1 − 7q); all vanish at both ends because q does.
    let s0 = tau.powi(5) * (126.0 + tau * (-420.0 + tau * (540.0 + tau * (-315.0 + tau * 70.0))));
    let s1 = 630.0 * q.powi(4);
    let s2 = 2520.0 * q.powi(3) * slope;
    let s3 = 2520.0 * q * q * (3.0 - 14.0 * q);
    let s4 = 15120.0 * q * slope * (1.0 - 7.0 * q);
    [
        x0 + d * s0,
        d * s1 / ts,
        d * s2 / (ts * ts),
        d * s3 / (ts * ts * ts),
        d * s4 / (ts * ts * ts * ts),
    ]
}

/// The sampled inputs of one controller step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Trolley position x (m).
    pub x: f64,
    /// Trolley velocity x' (m/s).
    pub x_dot: f64,
    /// Swing angle θ (rad).
    pub theta: f64,
    /// Swing rate θ' (rad/s).
    pub theta_dot: f64,
    /// Target trolley position pd (m).
    pub p_d: f64,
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

/// The controller's memory between samples (§5), serializable for FMU state snapshots.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    /// False until the first [`Controller::step`]; the next step then initialises (§5 step 2).
    pub started: bool,
    /// Observer state ζ of (25).
    pub zeta: f64,
    /// Observer error e of the previous step, for the backward difference e'.
    pub e_prev: f64,
    /// Previous step size, the denominator of that difference.
    pub h_prev: f64,
    /// I = ∫ μ dt of (39).
    pub integral_mu: f64,
    /// Observer estimate φ̂d, used by the next step.
    pub phi_d_hat: f64,
    /// ∫ sinθ dt for EDC and PSCDC.
    pub integral_sin: f64,
    /// Implicit scheme: the observer correction fe* the last step applied.
    pub fe_applied: f64,
    /// Implicit scheme: cos²θ/g of the last step, which turns its e_d into a φd error.
    pub c2g_prev: f64,
    /// Implicit scheme: the φ̂d the last step predicted with.
    pub phi_d_hat_prev: f64,
    /// Soft start: the trolley position at the first step, where the target starts.
    pub start_x: f64,
    /// Soft start: time since the first step (the sum of the step sizes).
    pub elapsed: f64,
}

/// What one sample produces.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControlOutput {
    /// Force command F (N), held until the next sample.
    pub force: f64,
    /// φ̂d used to compute `force` (the estimate at this sample; 0 for EDC/PSCDC).
    pub phi_d_hat: f64,
    /// Estimated disturbance force d̂ = φ̂d φu (N; 0 for EDC/PSCDC).
    pub d_hat: f64,
    /// Manifold value w = ξ4 − I of (39) (0 for EDC/PSCDC).
    pub w: f64,
    /// Observer error e = ζ − ξ4 of (24) (0 for EDC/PSCDC).
    pub e: f64,
}

/// Why a sample was refused; the controller state is then unchanged.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum InputError {
    /// An input was NaN or infinite.
    NonFinite {
        /// Input name (`x`, `x_dot`, `theta`, `theta_dot`, `p_d`).
        name: &'static str,
    },
    /// |θ| reached the limit near the transformation's singularity at 90°.
    ThetaLimit {
        /// Measured θ (rad).
        theta: f64,
        /// The limit (rad).
        limit: f64,
    },
    /// The step size (or the remembered previous one) is not finite and positive.
    StepSize {
        /// The rejected step size (s).
        h: f64,
    },
    /// The law produced a non-finite value (overflow, or a corrupted restored state).
    NonFiniteResult {
        /// Name of the quantity (`F`, `zeta`, `phi_d_hat`, …).
        name: &'static str,
    },
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::NonFinite { name } => write!(f, "input {name} is not finite"),
            Self::ThetaLimit { theta, limit } => write!(
                f,
                "|theta| = {} rad ({} deg) is not below theta_limit = {} rad ({} deg)",
                theta.abs(),
                theta.abs().to_degrees(),
                limit,
                limit.to_degrees()
            ),
            Self::StepSize { h } => write!(f, "step size h = {h} is not finite and positive"),
            Self::NonFiniteResult { name } => {
                write!(f, "the control law produced a non-finite {name}")
            }
        }
    }
}

impl std::error::Error for InputError {}

/// A validated controller; holds no mutable state so one instance can serve many runs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ControllerParams", into = "ControllerParams")]
pub struct Controller {
    params: ControllerParams,
    exponents: [f64; 4],
}

impl TryFrom<ControllerParams> for Controller {
    type Error = ParamError;

    fn try_from(params: ControllerParams) -> Result<Self, Self::Error> {
        Self::new(params)
    }
}

impl From<Controller> for ControllerParams {
    fn from(c: Controller) -> Self {
        c.params
    }
}

/// Intermediate values of one sample that `step` turns into the next state.
struct Evaluation {
    output: ControlOutput,
    next: ControllerState,
}

fn finite(value: f64, name: &'static str) -> Result<f64, InputError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(InputError::NonFiniteResult { name })
    }
}

impl Controller {
    /// Validates `params` and precomputes the μ exponents.
    pub fn new(params: ControllerParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            exponents: exponents(params.alpha, params.exponent_rule),
            params,
        })
    }

    /// The validated parameters.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// The μ exponents `[a1, a2, a3, a4]` in use.
    pub fn exponents(&self) -> [f64; 4] {
        self.exponents
    }

    /// The output for `m` without advancing the state (§5 steps 1–4); what an FMU reports in
    /// Initialization Mode. Before the first step it uses the first-step initialisation.
    pub fn output(
        &self,
        state: &ControllerState,
        m: &Measurement,
    ) -> Result<ControlOutput, InputError> {
        self.check_measurement(m)?;
        Ok(self.evaluate(state, m, None)?.output)
    }

    /// One sample of §5 (steps 1–5): computes F_k from `m` and advances the internal states
    /// over `h` by the scheme `discretization` selects (implicit and consistent by default,
    /// explicit Euler with [`Discretization::Explicit`]; `docs/controller.md` §5.3, §5.4). On
    /// error `state` is left untouched.
    pub fn step(
        &self,
        state: &mut ControllerState,
        m: &Measurement,
        h: f64,
    ) -> Result<ControlOutput, InputError> {
        self.check_measurement(m)?;
        if !(h.is_finite() && h > 0.0) {
            return Err(InputError::StepSize { h });
        }
        let evaluation = self.evaluate(state, m, Some(h))?;
        *state = evaluation.next;
        Ok(evaluation.output)
    }

    fn check_measurement(&self, m: &Measurement) -> Result<(), InputError> {
        for (name, value) in [
            ("x", m.x),
            ("x_dot", m.x_dot),
            ("theta", m.theta),
            ("theta_dot", m.theta_dot),
            ("p_d", m.p_d),
        ] {
            if !value.is_finite() {
                return Err(InputError::NonFinite { name });
            }
        }
        let inside = m.theta.abs() < self.params.theta_limit;
        if !inside {
            return Err(InputError::ThetaLimit {
                theta: m.theta,
                limit: self.params.theta_limit,
            });
        }
        Ok(())
    }

    /// Computes the output and, when `h` is given, the state after the update over `h`.
    fn evaluate(
        &self,
        state: &ControllerState,
        m: &Measurement,
        h: Option<f64>,
    ) -> Result<Evaluation, InputError> {
        match self.params.law {
            Law::Dobc => self.evaluate_dobc(state, m, h),
            Law::Edc | Law::Pscdc => self.evaluate_comparison(state, m, h),
        }
    }

    fn evaluate_dobc(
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
                phi_d_hat: finite(phi_d_hat + phi_gap.clamp(-h * gain, h * gain), "phi_d_hat")?,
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
                phi_d_hat: finite(phi_d_hat + h * gain * sgn(ed), "phi_d_hat")?,
                start_x,
                elapsed: elapsed + h,
                ..*state
            }
        };
        Ok(Evaluation { output, next })
    }

    fn evaluate_comparison(
        &self,
        state: &ControllerState,
        m: &Measurement,
        h: Option<f64>,
    ) -> Result<Evaluation, InputError> {
        let p = &self.params;
        let integral_sin = if state.started {
            state.integral_sin
        } else {
            0.0
        };
        let (sin, cos) = m.theta.sin_cos();
        let l = p.cable_length;
        let inertia = p.trolley_mass + p.payload_mass * sin * sin;
        let gravity_coupling =
            p.payload_mass * sin * (p.gravity * cos + l * m.theta_dot * m.theta_dot);
        let force = match p.law {
            Law::Edc => {
                let chi = p.edc_kp * (m.x - p.edc_lambda * integral_sin - m.p_d) - p.edc_ke * sin;
                let chi_dot = p.edc_kp * m.x_dot
                    - p.edc_lambda * p.edc_kp * sin
                    - p.edc_ke * m.theta_dot * cos;
                let v = -p.edc_kd * chi_dot - chi;
                inertia * v - gravity_coupling
            }
            _ => {
                let eps = m.x - l * integral_sin - m.p_d - sin / l;
                let eps_dot = m.x_dot - l * sin - cos * m.theta_dot / l;
                -p.pscdc_kp * inertia * eps.tanh()
                    - p.pscdc_kd * eps_dot / inertia
                    - gravity_coupling
            }
        };
        let output = ControlOutput {
            force: finite(force, "F")?,
            ..ControlOutput::default()
        };
        let next = match h {
            None => *state,
            Some(h) => ControllerState {
                started: true,
                h_prev: h,
                integral_sin: finite(integral_sin + h * sin, "integral_sin")?,
                ..*state
            },
        };
        Ok(Evaluation { output, next })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{derivatives, phi_d};

    /// xorshift64*, enough for reproducible test inputs.
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let bits = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
            lo + (hi - lo) * (bits as f64 / (1u64 << 53) as f64)
        }
    }

    #[derive(Clone, Copy, Debug)]
    struct C(f64, f64);
    impl C {
        fn add(self, o: C) -> C {
            C(self.0 + o.0, self.1 + o.1)
        }
        fn sub(self, o: C) -> C {
            C(self.0 - o.0, self.1 - o.1)
        }
        fn mul(self, o: C) -> C {
            C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
        }
        fn div(self, o: C) -> C {
            let n = o.0 * o.0 + o.1 * o.1;
            C(
                (self.0 * o.0 + self.1 * o.1) / n,
                (self.1 * o.0 - self.0 * o.1) / n,
            )
        }
    }

    /// Roots of the monic quartic s⁴ + c[3] s³ + c[2] s² + c[1] s + c[0] by Durand–Kerner.
    fn quartic_roots(c: [f64; 4]) -> [C; 4] {
        let eval = |z: C| {
            let mut acc = C(1.0, 0.0);
            for k in (0..4).rev() {
                acc = acc.mul(z).add(C(c[k], 0.0));
            }
            acc
        };
        let radius = 1.0 + c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut z: [C; 4] = core::array::from_fn(|k| {
            let a = 0.4 + k as f64 * core::f64::consts::FRAC_PI_2;
            C(0.5 * radius * a.cos(), 0.5 * radius * a.sin())
        });
        for _ in 0..500 {
            for i in 0..4 {
                let mut den = C(1.0, 0.0);
                for j in 0..4 {
                    if i != j {
                        den = den.mul(z[i].sub(z[j]));
                    }
                }
                z[i] = z[i].sub(eval(z[i]).div(den));
            }
        }
        z
    }

    #[test]
    fn durand_kerner_finds_known_roots() {
        // (s+1)(s+2)(s+3)(s+4) = s⁴ + 10 s³ + 35 s² + 50 s + 24
        let mut re: Vec<f64> = quartic_roots([24.0, 50.0, 35.0, 10.0])
            .iter()
            .map(|z| z.0)
            .collect();
        re.sort_by(f64::total_cmp);
        for (r, e) in re.iter().zip([-4.0, -3.0, -2.0, -1.0]) {
            assert!((r - e).abs() < 1e-9, "{re:?}");
        }
    }

    #[test]
    fn routh_agrees_with_polynomial_roots() {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        let (mut stable, mut unstable, mut skipped) = (0, 0, 0);
        for _ in 0..4000 {
            let k: [f64; 4] = core::array::from_fn(|_| rng.uniform(-0.5, 5.0));
            let roots = quartic_roots(k);
            let max_re = roots.iter().fold(f64::NEG_INFINITY, |m, z| m.max(z.0));
            if max_re.abs() < 1e-9 {
                skipped += 1;
                continue;
            }
            let hurwitz = routh_hurwitz(k[0], k[1], k[2], k[3]).is_ok();
            assert_eq!(hurwitz, max_re < 0.0, "k = {k:?}, max Re = {max_re}");
            let margin = hurwitz_margin(k[0], k[1], k[2], k[3]);
            assert!(
                (margin + max_re).abs() < 1e-6 * (1.0 + max_re.abs()),
                "k = {k:?}: margin {margin} vs Durand-Kerner max Re {max_re}"
            );
            if hurwitz {
                stable += 1;
            } else {
                unstable += 1;
            }
        }
        assert!(
            stable > 200 && unstable > 200,
            "{stable} {unstable} {skipped}"
        );
        assert!(
            routh_hurwitz(1.0, 3.0, 3.4, 1.7).is_ok(),
            "the paper's gains"
        );
        let paper = hurwitz_margin(1.0, 3.0, 3.4, 1.7);
        assert!(
            (0.05..0.5).contains(&paper),
            "the paper's gains: margin {paper}"
        );
        assert_eq!(routh_hurwitz(1.0, 6.0, 3.4, 1.7), Err("k4 k3 > k2"));
        assert_eq!(
            routh_hurwitz(3.0, 3.0, 3.4, 1.7),
            Err("k4 k3 k2 > k2^2 + k4^2 k1")
        );
        assert_eq!(routh_hurwitz(1.0, 3.0, 0.0, 1.7), Err("k3 > 0"));
    }

    #[test]
    fn exponents_of_eq_42() {
        let [a1, a2, a3, a4] = exponents(0.9, ExponentRule::Theory);
        for (got, want) in [(a1, 0.6923), (a2, 0.75), (a3, 0.8182), (a4, 0.9)] {
            assert!((got - want).abs() < 1e-4, "{got} vs {want}");
        }
        for alpha in [0.1, 0.5, 0.9, 0.99] {
            let a = exponents(alpha, ExponentRule::Theory);
            let chain = [a[0], a[1], a[2], a[3], 1.0];
            for i in 1..4 {
                let recurrence = chain[i] * chain[i + 1] / (2.0 * chain[i + 1] - chain[i]);
                assert!(
                    (chain[i - 1] - recurrence).abs() < 1e-14,
                    "alpha {alpha}, a{i}"
                );
            }
            let p = exponents(alpha, ExponentRule::Published);
            assert_eq!(p[0], p[2]);
            assert_eq!(p[1..], a[1..]);
        }
    }

    #[test]
    fn sig_and_sgn() {
        assert_eq!(sig(0.0, 0.5), 0.0);
        assert_eq!(sig(-0.0, 0.5), 0.0);
        assert!((sig(-8.0, 1.0 / 3.0) + 2.0).abs() < 1e-12);
        assert!((sig(4.0, 0.5) - 2.0).abs() < 1e-12);
        assert!(sig(f64::NAN, 0.5).is_nan());
        assert_eq!(sgn(0.0), 0.0);
        assert_eq!(sgn(-3.0), -1.0);
    }

    #[test]
    fn transformation_derivatives_along_a_trajectory() {
        let p = ControllerParams::default();
        let x = |t: f64| 3.0 * (0.7 * t).sin() + t;
        let theta = |t: f64| 0.6 * (1.3 * t).sin() + 0.2 * (0.4 * t).cos();
        let d = |f: &dyn Fn(f64) -> f64, t: f64| (f(t + 1e-6) - f(t - 1e-6)) / 2e-6;
        let measure = |t: f64| Measurement {
            x: x(t),
            x_dot: d(&x, t),
            theta: theta(t),
            theta_dot: d(&theta, t),
            p_d: 15.0,
        };
        let xi = |t: f64, i: usize| transform(&p, &measure(t)).xi[i];
        for k in 0..50 {
            let t = 0.37 * k as f64;
            let tr = transform(&p, &measure(t));
            let h = 1e-4;
            let dxi1 = (xi(t + h, 0) - xi(t - h, 0)) / (2.0 * h);
            let dxi3 = (xi(t + h, 2) - xi(t - h, 2)) / (2.0 * h);
            assert!(
                (dxi1 - tr.xi[1]).abs() < 1e-5,
                "xi1' at {t}: {dxi1} vs {}",
                tr.xi[1]
            );
            assert!(
                (dxi3 - tr.xi[3]).abs() < 1e-5,
                "xi3' at {t}: {dxi3} vs {}",
                tr.xi[3]
            );
            let th = theta(t);
            assert!((tr.sec * th.cos() - 1.0).abs() < 1e-14);
            assert!((tr.tan - th.tan()).abs() < 1e-12);
            assert!((tr.cos2 - th.cos().powi(2)).abs() < 1e-14);
        }
        // ξ1 is measured from the target.
        let m0 = Measurement {
            x: 15.0,
            ..Measurement::default()
        };
        let m = Measurement { p_d: 15.0, ..m0 };
        assert_eq!(transform(&p, &m).xi[0], 0.0);
    }

    /// A random measurement around a transfer to p_d = 15 m, with a large swing.
    fn random_measurement(rng: &mut Rng) -> Measurement {
        Measurement {
            x: rng.uniform(-2.0, 16.0),
            x_dot: rng.uniform(-1.0, 1.0),
            theta: rng.uniform(-0.8, 0.8),
            theta_dot: rng.uniform(-1.0, 1.0),
            p_d: 15.0,
        }
    }

    fn mu_of(p: &ControllerParams, xi: [f64; 4]) -> f64 {
        let a = exponents(p.alpha, p.exponent_rule);
        -p.k4 * sig(xi[3], a[3])
            - p.k3 * sig(xi[2], a[2])
            - p.k2 * sig(xi[1], a[1])
            - p.k1 * sig(xi[0], a[0])
    }

    #[test]
    fn dobc_force_gives_the_designed_xi4_rate() {
        // On the true plant, F of (46) must make ξ4' = μ − κ w + g sec²θ (φ̂d − φd), i.e.
        // w' = −κ w − ed (§4), whatever the state and estimate.
        let mut rng = Rng(42);
        for rule in [ExponentRule::Theory, ExponentRule::Published] {
            let p = ControllerParams {
                exponent_rule: rule,
                ..ControllerParams::default()
            };
            let (c, plant) = (Controller::new(p).unwrap(), p.crane());
            for _ in 0..200 {
                let m = random_measurement(&mut rng);
                let state = ControllerState {
                    started: true,
                    zeta: rng.uniform(-1.0, 1.0),
                    e_prev: rng.uniform(-0.1, 0.1),
                    h_prev: 1e-3,
                    integral_mu: rng.uniform(-1.0, 1.0),
                    phi_d_hat: rng.uniform(-0.2, 0.2),
                    ..ControllerState::default()
                };
                let d = rng.uniform(-10.0, 10.0);
                let out = c.output(&state, &m).unwrap();
                let s = [m.x, m.x_dot, m.theta, m.theta_dot];
                let theta_ddot = derivatives(&plant, &s, out.force, d)[3];
                let tr = transform(&p, &m);
                let sec2 = tr.sec * tr.sec;
                let xi4_dot = -p.gravity * sec2 * (theta_ddot + 2.0 * m.theta_dot.powi(2) * tr.tan);
                let phid = phi_d(&plant, m.theta, d);
                let designed = mu_of(&p, tr.xi) - p.kappa * out.w
                    + p.gravity * sec2 * (state.phi_d_hat - phid);
                assert!(
                    (xi4_dot - designed).abs() < 1e-9 * designed.abs().max(1.0),
                    "{xi4_dot} vs {designed}"
                );
                assert_eq!(out.w, tr.xi[3] - state.integral_mu);
                assert_eq!(out.e, state.zeta - tr.xi[3]);
                let phi_u = -(p.trolley_mass + p.payload_mass * m.theta.sin().powi(2))
                    * p.cable_length
                    * tr.sec;
                assert!((out.d_hat - state.phi_d_hat * phi_u).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn step_follows_section_5() {
        let p = ControllerParams {
            discretization: Discretization::Explicit,
            ..ControllerParams::default()
        };
        let c = Controller::new(p).unwrap();
        let m = Measurement {
            x: 0.3,
            x_dot: 0.2,
            theta: 0.1,
            theta_dot: -0.05,
            p_d: 15.0,
        };
        let tr = transform(&p, &m);
        let mut state = ControllerState::default();
        let virtual_out = c.output(&state, &m).unwrap();
        assert_eq!(state, ControllerState::default(), "output must not advance");
        let h = 2e-3;
        let first = c.step(&mut state, &m, h).unwrap();
        assert_eq!(first, virtual_out);
        assert_eq!((first.e, first.phi_d_hat, first.d_hat), (0.0, 0.0, 0.0));
        // e = 0 and e' = 0 on the first step, so ed = 0 and φ̂d does not move.
        assert_eq!(state.phi_d_hat, 0.0);
        assert!(state.started);
        assert_eq!((state.e_prev, state.h_prev), (0.0, h));
        let mu = mu_of(&p, tr.xi);
        assert!((state.integral_mu - h * mu).abs() < 1e-15);
        // ζ' = −g sec²θ (u + φ̂d + 2θ'² tanθ) − fe with fe = 0 here, and
        // u + φ̂d + 2θ'² tanθ = (cos²θ/g)(κ w − μ): ζ' = μ − κ w.
        let zeta_dot = mu - p.kappa * first.w;
        assert!((state.zeta - (tr.xi[3] + h * zeta_dot)).abs() < 1e-14);

        // Second step with the same measurement: e = h ζ', e' = e / h.
        let before = state;
        let second = c.step(&mut state, &m, h).unwrap();
        let e = before.zeta - tr.xi[3];
        assert!((second.e - e).abs() < 1e-15);
        let fe = p.c1d * sig(e, p.a1d) + p.c2d * sig(e, p.a2d);
        let ed = e / h + fe;
        assert_eq!(state.phi_d_hat, h * (p.rho_d + p.k_d) * ed.signum());
        assert_eq!(state.e_prev, second.e);
        // The estimate reported with a force is the one it was computed with.
        let third = c.step(&mut state, &m, h).unwrap();
        assert_eq!(third.phi_d_hat, h * (p.rho_d + p.k_d) * ed.signum());
    }

    #[test]
    fn refused_samples_leave_the_state_untouched() {
        let c = Controller::new(ControllerParams::default()).unwrap();
        let good = Measurement {
            x: 1.0,
            x_dot: 0.1,
            theta: 0.05,
            theta_dot: 0.0,
            p_d: 15.0,
        };
        let mut state = ControllerState::default();
        c.step(&mut state, &good, 1e-3).unwrap();
        c.step(&mut state, &Measurement { x: 1.01, ..good }, 1e-3)
            .unwrap();
        let snapshot = state;
        let limit = c.params().theta_limit;
        let with = |set: fn(&mut Measurement)| {
            let mut m = good;
            set(&mut m);
            m
        };
        let non_finite = |name| InputError::NonFinite { name };
        let at_limit = Measurement {
            theta: limit,
            ..good
        };
        let cases = [
            (with(|m| m.x = f64::NAN), 1e-3, non_finite("x")),
            (with(|m| m.x_dot = f64::INFINITY), 1e-3, non_finite("x_dot")),
            (
                with(|m| m.theta_dot = f64::NAN),
                1e-3,
                non_finite("theta_dot"),
            ),
            (with(|m| m.p_d = f64::NAN), 1e-3, non_finite("p_d")),
            (
                at_limit,
                1e-3,
                InputError::ThetaLimit {
                    theta: limit,
                    limit,
                },
            ),
            (
                with(|m| m.theta = -1.5),
                1e-3,
                InputError::ThetaLimit { theta: -1.5, limit },
            ),
            (good, 0.0, InputError::StepSize { h: 0.0 }),
            (good, -1e-3, InputError::StepSize { h: -1e-3 }),
        ];
        for (m, h, expected) in cases {
            assert_eq!(c.step(&mut state, &m, h), Err(expected));
            assert_eq!(state, snapshot);
        }
        assert!(matches!(
            c.step(&mut state, &good, f64::NAN),
            Err(InputError::StepSize { .. })
        ));
        assert_eq!(state, snapshot);
        // A corrupted restored state is refused too, not turned into NaN forces.
        let mut corrupted = ControllerState {
            zeta: f64::NAN,
            ..snapshot
        };
        let copy = corrupted;
        assert!(matches!(
            c.step(&mut corrupted, &good, 1e-3),
            Err(InputError::NonFiniteResult { .. })
        ));
        assert_eq!(corrupted.started, copy.started);
        assert!(corrupted.zeta.is_nan() && corrupted.integral_mu == copy.integral_mu);
        let mut zero_h = ControllerState {
            h_prev: 0.0,
            ..snapshot
        };
        assert_eq!(
            c.step(&mut zero_h, &good, 1e-3),
            Err(InputError::StepSize { h: 0.0 })
        );
        assert!(
            InputError::ThetaLimit { theta: 1.5, limit }
                .to_string()
                .contains("theta_limit")
        );
    }

    #[test]
    fn comparison_laws_linearise_the_trolley() {
        // With the law's model equal to the plant and d = 0, both laws make
        // (M + m sin²θ) x'' equal to the designed term.
        let mut rng = Rng(7);
        for law in [Law::Edc, Law::Pscdc] {
            let p = ControllerParams {
                law,
                ..ControllerParams::default()
            };
            let (c, plant) = (Controller::new(p).unwrap(), p.crane());
            for _ in 0..100 {
                let m = random_measurement(&mut rng);
                let integral = rng.uniform(-1.0, 1.0);
                let state = ControllerState {
                    started: true,
                    integral_sin: integral,
                    h_prev: 1e-3,
                    ..ControllerState::default()
                };
                let out = c.output(&state, &m).unwrap();
                assert_eq!(
                    (out.phi_d_hat, out.d_hat, out.w, out.e),
                    (0.0, 0.0, 0.0, 0.0)
                );
                let x_ddot = derivatives(
                    &plant,
                    &[m.x, m.x_dot, m.theta, m.theta_dot],
                    out.force,
                    0.0,
                )[1];
                let (s, co) = m.theta.sin_cos();
                let inertia = p.trolley_mass + p.payload_mass * s * s;
                let l = p.cable_length;
                let expected = match law {
                    Law::Edc => {
                        let chi = p.edc_kp * (m.x - p.edc_lambda * integral - m.p_d) - p.edc_ke * s;
                        let chi_dot = p.edc_kp * m.x_dot
                            - p.edc_lambda * p.edc_kp * s
                            - p.edc_ke * m.theta_dot * co;
                        -p.edc_kd * chi_dot - chi
                    }
                    _ => {
                        let eps = m.x - l * integral - m.p_d - s / l;
                        let eps_dot = m.x_dot - l * s - co * m.theta_dot / l;
                        -p.pscdc_kp * eps.tanh() - p.pscdc_kd * eps_dot / (inertia * inertia)
                    }
                };
                assert!(
                    (x_ddot - expected).abs() < 1e-10,
                    "{law:?}: {x_ddot} vs {expected}"
                );
            }
            let mut state = ControllerState::default();
            let m = Measurement {
                theta: 0.2,
                p_d: 1.0,
                ..Measurement::default()
            };
            c.step(&mut state, &m, 0.01).unwrap();
            c.step(&mut state, &m, 0.02).unwrap();
            assert!((state.integral_sin - 0.03 * 0.2f64.sin()).abs() < 1e-15);
            assert_eq!(
                (state.zeta, state.phi_d_hat, state.integral_mu),
                (0.0, 0.0, 0.0)
            );
        }
    }

    #[test]
    fn validation_names_the_offending_parameter() {
        assert_eq!(ControllerParams::default().validate(), Ok(()));
        type Edit = fn(&mut ControllerParams);
        let cases: [(Edit, &str, &str); 34] = [
            (|p| p.trolley_mass = 0.0, "M", "M > 0"),
            (|p| p.payload_mass = -1.0, "m", "m >= 0"),
            (|p| p.cable_length = 0.0, "l", "l > 0"),
            (|p| p.gravity = -9.8, "g", "g > 0"),
            (|p| p.k1 = 0.0, "k1", "k1 > 0"),
            (|p| p.k2 = -1.0, "k2", "k2 > 0"),
            (|p| p.k3 = -3.4, "k3", "k3 > 0"),
            (|p| p.k4 = 0.0, "k4", "k4 > 0"),
            (|p| p.k2 = 6.0, "k2", "k4 k3 > k2"),
            (|p| p.k1 = 3.0, "k1", "k4 k3 k2 > k2^2 + k4^2 k1"),
            (|p| p.alpha = 0.0, "alpha", "0 < alpha < 1"),
            (|p| p.alpha = 1.0, "alpha", "0 < alpha < 1"),
            (|p| p.kappa = 0.0, "kappa", "kappa > 0"),
            (|p| p.rho_d = 0.0, "rho_d", "rho_d > 0"),
            (|p| p.k_d = -1.0, "k_d", "k_d > 0"),
            (|p| p.c1d = 0.0, "c1d", "c1d > 0"),
            (|p| p.c2d = -2.0, "c2d", "c2d > 0"),
            (|p| p.a1d = 0.99, "a1d", "a1d >= 1"),
            (|p| p.a2d = 1.0, "a2d", "0 < a2d < 1"),
            (|p| p.a2d = 0.0, "a2d", "0 < a2d < 1"),
            (
                |p| p.theta_limit = 0.0,
                "theta_limit",
                "0 < theta_limit < pi/2",
            ),
            (
                |p| p.theta_limit = FRAC_PI_2,
                "theta_limit",
                "0 < theta_limit < pi/2",
            ),
            (|p| p.edc_kp = 0.0, "edc_kp", "edc_kp > 0"),
            (|p| p.edc_kd = 0.0, "edc_kd", "edc_kd > 0"),
            (|p| p.edc_ke = 0.0, "edc_kE", "edc_kE > 0"),
            (|p| p.edc_lambda = 0.0, "edc_lambda", "edc_lambda > 0"),
            (|p| p.pscdc_kp = -1.8, "pscdc_kp", "pscdc_kp > 0"),
            (|p| p.pscdc_kd = 0.0, "pscdc_kd", "pscdc_kd > 0"),
            (|p| p.kappa = f64::NAN, "kappa", "finite"),
            (|p| p.k3 = f64::INFINITY, "k3", "finite"),
            (|p| p.a1d = f64::NAN, "a1d", "finite"),
            (|p| p.theta_limit = f64::NAN, "theta_limit", "finite"),
            (|p| p.gravity = f64::NEG_INFINITY, "g", "finite"),
            (|p| p.edc_ke = f64::NAN, "edc_kE", "finite"),
        ];
        for (edit, name, rule) in cases {
            let mut p = ControllerParams::default();
            edit(&mut p);
            let err = p.validate().unwrap_err();
            assert_eq!((err.parameter, err.rule), (name, rule), "{err}");
            let refused = Controller::new(p).unwrap_err();
            assert_eq!((refused.parameter, refused.rule), (name, rule));
        }
        let p = ControllerParams {
            k2: -1.0,
            ..ControllerParams::default()
        };
        assert_eq!(
            p.validate().unwrap_err().to_string(),
            "parameter k2 = -1 violates k2 > 0"
        );
    }

    #[test]
    fn selectors_and_defaults() {
        assert_eq!(Law::try_from(1), Ok(Law::Dobc));
        assert_eq!(Law::try_from(2), Ok(Law::Edc));
        assert_eq!(Law::try_from(3), Ok(Law::Pscdc));
        assert!(Law::try_from(0).unwrap_err().to_string().contains("1..=3"));
        assert_eq!(ExponentRule::try_from(1), Ok(ExponentRule::Theory));
        assert_eq!(ExponentRule::try_from(2), Ok(ExponentRule::Published));
        assert!(
            ExponentRule::try_from(3)
                .unwrap_err()
                .to_string()
                .contains("1..=2")
        );
        assert_eq!(i32::from(Law::Pscdc), 3);
        assert_eq!(i32::from(ExponentRule::Published), 2);
        let p = ControllerParams::default();
        assert!((p.theta_limit - 1.396_263_401_595_463_6).abs() < 1e-15);
        // The default is the published rule (the paper's tables); the theory rule differs.
        assert_eq!(p.exponent_rule, ExponentRule::Published);
        let c = Controller::new(p).unwrap();
        assert_eq!(c.exponents(), exponents(0.9, ExponentRule::Published));
        assert_ne!(c.exponents(), exponents(0.9, ExponentRule::Theory));
    }
}
