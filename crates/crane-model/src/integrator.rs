//! Adaptive embedded Dormand–Prince 5(4) (FSAL) on fixed-size states, with step-size memory so
//! that many short communication steps do not each restart from a tiny initial guess.

use crate::disturbance::Disturbance;
use crate::plant::{PlantParams, derivatives};
use core::fmt;
use nalgebra::{SVector, Vector4};
use serde::{Deserialize, Serialize};

// Dormand & Prince (1980) coefficients, as tabulated by Hairer, Nørsett & Wanner (DOPRI5):
// the nodes c2..c5 (c6 = c7 = 1), row i of A for stage i = 2..6, and row 7 (the fifth-order
// weights: first same as last, b2 = 0).
const C: [f64; 4] = [1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0];
const A2: [f64; 1] = [1.0 / 5.0];
const A3: [f64; 2] = [3.0 / 40.0, 9.0 / 40.0];
const A4: [f64; 3] = [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0];
const A5: [f64; 4] = [
    19372.0 / 6561.0,
    -25360.0 / 2187.0,
    64448.0 / 6561.0,
    -212.0 / 729.0,
];
const A6: [f64; 5] = [
    9017.0 / 3168.0,
    -355.0 / 33.0,
    46732.0 / 5247.0,
    49.0 / 176.0,
    -5103.0 / 18656.0,
];
const A7: [f64; 5] = [
    35.0 / 384.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
];
// Error weights (stages 1, 3..7): fifth-order minus fourth-order
// (5179/57600, 0, 7571/16695, 393/640, −92097/339200, 187/2100, 1/40).
const E: [f64; 6] = [
    71.0 / 57600.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

const SAFETY: f64 = 0.9;
const MIN_FACTOR: f64 = 0.2;
const MAX_FACTOR: f64 = 5.0;
/// Exponent 1/(q+1) for the 4th-order error estimate.
const ERROR_EXPONENT: f64 = 0.2;
/// A step within 1 % of the remaining interval is stretched to land on t1, avoiding a sliver.
const STRETCH: f64 = 1.01;

/// Work counters; cumulative over calls so a caller can report cost per run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct IntegratorStats {
    /// Steps whose error estimate passed.
    pub accepted_steps: u64,
    /// Steps redone with a smaller h (error too large or non-finite stage values).
    pub rejected_steps: u64,
    /// Right-hand-side evaluations.
    pub function_evaluations: u64,
}

/// Why an integration did not reach t1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum IntegrationError {
    /// rtol/atol negative, non-finite, or both zero.
    InvalidTolerance {
        /// Relative tolerance given.
        rtol: f64,
        /// Absolute tolerance given.
        atol: f64,
    },
    /// t0 or t1 non-finite, or t1 < t0.
    InvalidInterval {
        /// Start time.
        t0: f64,
        /// End time.
        t1: f64,
    },
    /// The state, an input, or the right-hand side was not finite at `t`.
    NonFinite {
        /// Time of the last accepted state.
        t: f64,
    },
    /// The per-call step budget ran out (stiffness or a singularity).
    TooManySteps {
        /// Time reached.
        t: f64,
        /// The budget.
        max_steps: u64,
    },
    /// The step size needed fell below the floating-point resolution of t.
    StepSizeUnderflow {
        /// Time reached.
        t: f64,
        /// Step size that was too small.
        h: f64,
    },
}

impl fmt::Display for IntegrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::InvalidTolerance { rtol, atol } => write!(
                f,
                "invalid tolerances rtol = {rtol}, atol = {atol} (need finite, >= 0, not both 0)"
            ),
            Self::InvalidInterval { t0, t1 } => {
                write!(f, "invalid interval [{t0}, {t1}] (need finite t0 <= t1)")
            }
            Self::NonFinite { t } => write!(f, "non-finite state or derivative at t = {t}"),
            Self::TooManySteps { t, max_steps } => {
                write!(f, "more than {max_steps} steps needed, stopped at t = {t}")
            }
            Self::StepSizeUnderflow { t, h } => {
                write!(f, "step size {h} too small at t = {t}")
            }
        }
    }
}

impl std::error::Error for IntegrationError {}

/// Dormand–Prince 5(4) integrator with its step-size memory; serializable so an FMU state
/// snapshot restores the exact same future step sequence.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dopri5 {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Step budget per [`Dopri5::integrate`] call (accepted plus rejected steps).
    pub max_steps_per_call: u64,
    /// Step size to try first on the next call; `None` means estimate one.
    pub h_next: Option<f64>,
    /// Cumulative work counters.
    pub stats: IntegratorStats,
}

impl Default for Dopri5 {
    /// rtol 1e-9 (the plant FMU's default), atol 1e-12.
    fn default() -> Self {
        Self::new(1e-9, 1e-12)
    }
}

/// The state vectors the integrator computes with: fixed size, on the stack.
type State<const N: usize> = SVector<f64, N>;

fn all_finite<const N: usize>(v: &State<N>) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Scaled RMS norm `sqrt(mean((v_i / scale_i)²))`.
fn rms<const N: usize>(v: &State<N>, scale: &State<N>) -> f64 {
    if N == 0 {
        return 0.0;
    }
    // Summed in index order: nalgebra's `norm_squared` adds a 4-vector's squares pairwise,
    // which rounds differently, and every step-size decision hangs on this number.
    let sum = v.zip_fold(scale, 0.0, |acc, a, s| {
        let r = a / s;
        acc + r * r
    });
    (sum / N as f64).sqrt()
}

impl Dopri5 {
    /// Default per-call step budget.
    pub const DEFAULT_MAX_STEPS: u64 = 100_000;

    /// Integrator with the given tolerances, no step memory and zeroed counters.
    pub const fn new(rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol,
            max_steps_per_call: Self::DEFAULT_MAX_STEPS,
            h_next: None,
            stats: IntegratorStats {
                accepted_steps: 0,
                rejected_steps: 0,
                function_evaluations: 0,
            },
        }
    }

    /// Forgets the remembered step, e.g. after a state reset that invalidates it.
    pub fn reset_step_memory(&mut self) {
        self.h_next = None;
    }

    fn tolerances_valid(&self) -> bool {
        self.rtol.is_finite()
            && self.atol.is_finite()
            && self.rtol >= 0.0
            && self.atol >= 0.0
            && self.rtol + self.atol > 0.0
    }

    /// Hairer–Nørsett–Wanner starting-step heuristic (II.4, "Starting step size").
    fn initial_step<const N: usize, F>(
        &mut self,
        f: &mut F,
        t0: f64,
        y0: &State<N>,
        f0: &State<N>,
        span: f64,
    ) -> f64
    where
        F: FnMut(f64, &State<N>) -> State<N>,
    {
        let scale = y0.map(|y| self.atol + self.rtol * y.abs());
        let d0 = rms(y0, &scale);
        let d1 = rms(f0, &scale);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        }
        .min(span);
        let f1 = f(t0 + h0, &(y0 + f0 * h0));
        self.stats.function_evaluations += 1;
        if !all_finite(&f1) {
            return h0;
        }
        let d2 = rms(&(f1 - f0), &scale) / h0;
        let dmax = d1.max(d2);
        let h1 = if dmax <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / dmax).powf(ERROR_EXPONENT)
        };
        (100.0 * h0).min(h1).min(span)
    }

    /// Integrates `y' = f(t, y)` from `(t0, y0)` to exactly `t1` and returns `y(t1)`.
    ///
    /// Error control: scaled RMS norm with `atol + rtol·max(|y|, |y_new|)`, safety factor 0.9,
    /// step change limited to [0.2, 5] (no growth right after a rejection). The last step is
    /// shortened (or stretched by at most 1 %) to land on t1; a shortened last step never
    /// lowers the remembered `h_next` below the step it replaced. The state `S` is an
    /// `SVector<f64, N>` or anything that converts to and from one (`[f64; N]`); the stages
    /// are computed on `SVector`s. Allocates nothing.
    pub fn integrate<const N: usize, S, F>(
        &mut self,
        mut f: F,
        t0: f64,
        y0: S,
        t1: f64,
    ) -> Result<S, IntegrationError>
    where
        S: Copy + From<State<N>> + Into<State<N>>,
        F: FnMut(f64, &S) -> S,
    {
        let rhs = |t: f64, y: &State<N>| f(t, &S::from(*y)).into();
        self.integrate_vector(rhs, t0, y0.into(), t1).map(S::from)
    }

    fn integrate_vector<const N: usize, F>(
        &mut self,
        mut f: F,
        t0: f64,
        y0: State<N>,
        t1: f64,
    ) -> Result<State<N>, IntegrationError>
    where
        F: FnMut(f64, &State<N>) -> State<N>,
    {
        if !self.tolerances_valid() {
            return Err(IntegrationError::InvalidTolerance {
                rtol: self.rtol,
                atol: self.atol,
            });
        }
        if !t0.is_finite() || !t1.is_finite() || t1 < t0 {
            return Err(IntegrationError::InvalidInterval { t0, t1 });
        }
        if !all_finite(&y0) {
            return Err(IntegrationError::NonFinite { t: t0 });
        }
        if t1 == t0 {
            return Ok(y0);
        }
        let span = t1 - t0;
        let mut t = t0;
        let mut y = y0;
        let mut k1 = f(t, &y);
        self.stats.function_evaluations += 1;
        if !all_finite(&k1) {
            return Err(IntegrationError::NonFinite { t });
        }
        let mut h = match self.h_next {
            Some(h) if h.is_finite() && h > 0.0 => h,
            _ => self.initial_step(&mut f, t, &y, &k1, span),
        };
        let mut steps: u64 = 0;
        let mut previous_rejected = false;
        let mut last_failure_non_finite = false;
        loop {
            if steps >= self.max_steps_per_call {
                return Err(IntegrationError::TooManySteps {
                    t,
                    max_steps: self.max_steps_per_call,
                });
            }
            steps += 1;
            let h_intended = h;
            let last = t + STRETCH * h >= t1;
            let h_step = if last { t1 - t } else { h };
            let h_min = 16.0 * f64::EPSILON * t.abs().max(t1.abs()).max(f64::MIN_POSITIVE);
            let resolvable = h_step >= h_min; // false for NaN too
            if !resolvable {
                return Err(if last_failure_non_finite {
                    IntegrationError::NonFinite { t }
                } else {
                    IntegrationError::StepSizeUnderflow { t, h: h_step }
                });
            }
            let t_new = if last { t1 } else { t + h_step };

            let y2 = y + (k1 * A2[0]) * h_step;
            let k2 = f(t + C[0] * h_step, &y2);
            let y3 = y + (k1 * A3[0] + k2 * A3[1]) * h_step;
            let k3 = f(t + C[1] * h_step, &y3);
            let y4 = y + (k1 * A4[0] + k2 * A4[1] + k3 * A4[2]) * h_step;
            let k4 = f(t + C[2] * h_step, &y4);
            let y5 = y + (k1 * A5[0] + k2 * A5[1] + k3 * A5[2] + k4 * A5[3]) * h_step;
            let k5 = f(t + C[3] * h_step, &y5);
            let y6 = y + (k1 * A6[0] + k2 * A6[1] + k3 * A6[2] + k4 * A6[3] + k5 * A6[4]) * h_step;
            let k6 = f(t_new, &y6);
            let y_new =
                y + (k1 * A7[0] + k3 * A7[1] + k4 * A7[2] + k5 * A7[3] + k6 * A7[4]) * h_step;
            let k7 = f(t_new, &y_new);
            self.stats.function_evaluations += 6;

            let err_vec =
                (k1 * E[0] + k3 * E[1] + k4 * E[2] + k5 * E[3] + k6 * E[4] + k7 * E[5]) * h_step;
            let scale = y.zip_map(&y_new, |a, b| self.atol + self.rtol * a.abs().max(b.abs()));
            let err = rms(&err_vec, &scale);

            if !err.is_finite() || !all_finite(&y_new) || !all_finite(&k7) {
                self.stats.rejected_steps += 1;
                previous_rejected = true;
                last_failure_non_finite = true;
                h = h_step * MIN_FACTOR;
                continue;
            }
            if err <= 1.0 {
                self.stats.accepted_steps += 1;
                let mut factor = if err == 0.0 {
                    MAX_FACTOR
                } else {
                    (SAFETY * err.powf(-ERROR_EXPONENT)).clamp(MIN_FACTOR, MAX_FACTOR)
                };
                if previous_rejected {
                    factor = factor.min(1.0);
                }
                let h_proposed = h_step * factor;
                t = t_new;
                y = y_new;
                k1 = k7;
                previous_rejected = false;
                last_failure_non_finite = false;
                if last {
                    let remembered = if h_step < h_intended {
                        h_proposed.max(h_intended)
                    } else {
                        h_proposed
                    };
                    self.h_next = Some(remembered);
                    return Ok(y);
                }
                h = h_proposed;
            } else {
                self.stats.rejected_steps += 1;
                previous_rejected = true;
                last_failure_non_finite = false;
                let factor = (SAFETY * err.powf(-ERROR_EXPONENT)).clamp(MIN_FACTOR, 1.0);
                h = h_step * factor;
            }
        }
    }
}

/// Relative coincidence tolerance for breakpoints against interval ends.
fn coincides(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(1.0)
}

/// Advances the plant state `[x, x_dot, theta, theta_dot]` (an array, as the FMU state
/// stores it; a `Vector4` while integrating) from `t0` to `t1` with `force` held (zero-order hold) under
/// `disturbance + d_ext` (a [`Profile`](crate::disturbance::Profile) is its own disturbance, gain 1), stopping at every
/// profile breakpoint strictly inside (t0, t1) so each
/// sub-interval integrates one smooth piece (a breakpoint within 1e-12·max(1,|t|) of t0 or t1
/// is not a split).
#[allow(clippy::too_many_arguments)]
pub fn advance_plant(
    p: &PlantParams,
    disturbance: impl Into<Disturbance>,
    d_ext: f64,
    force: f64,
    integrator: &mut Dopri5,
    t0: f64,
    state: [f64; 4],
    t1: f64,
) -> Result<[f64; 4], IntegrationError> {
    if !force.is_finite() || !d_ext.is_finite() {
        return Err(IntegrationError::NonFinite { t: t0 });
    }
    let disturbance: Disturbance = disturbance.into();
    let mut piece = |a: f64, b: f64, y: Vector4<f64>| {
        let seg = disturbance.segment(0.5 * (a + b));
        integrator.integrate(
            |t, s: &Vector4<f64>| {
                let d = disturbance.value_on_segment(t, seg) + d_ext;
                Vector4::from(derivatives(p, &(*s).into(), force, d))
            },
            a,
            y,
            b,
        )
    };
    let mut a = t0;
    let mut y = Vector4::from(state);
    for &b in disturbance.breakpoints() {
        if b > t0 && b < t1 && !coincides(t0, b) && !coincides(t1, b) {
            y = piece(a, b, y)?;
            a = b;
        }
    }
    piece(a, t1, y).map(Into::into)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::disturbance::Profile;

    #[test]
    fn exponential_decay_matches_analytic_solution() {
        for rtol in [1e-6, 1e-9, 1e-12] {
            let mut integrator = Dopri5::new(rtol, 0.0);
            let y = integrator
                .integrate(|_, y: &[f64; 1]| [-y[0]], 0.0, [1.0], 5.0)
                .unwrap();
            let exact = (-5.0f64).exp();
            // Local control gives a global error of a few rtol for this stable problem.
            assert!(
                ((y[0] - exact) / exact).abs() < 20.0 * rtol,
                "rtol {rtol}: {}",
                y[0]
            );
        }
    }

    #[test]
    fn harmonic_oscillator_over_many_periods() {
        let mut integrator = Dopri5::new(1e-11, 1e-13);
        let t1 = 20.0 * core::f64::consts::PI + 0.3;
        let y = integrator
            .integrate(|_, y: &[f64; 2]| [y[1], -y[0]], 0.0, [1.0, 0.0], t1)
            .unwrap();
        assert!(
            (y[0] - t1.cos()).abs() < 1e-8 && (y[1] + t1.sin()).abs() < 1e-8,
            "{y:?}"
        );
        let accepted = integrator.stats.accepted_steps;
        assert!(accepted > 50, "adaptive steps actually taken: {accepted}");
        assert_eq!(
            integrator.stats.function_evaluations,
            2 + 6 * (accepted + integrator.stats.rejected_steps),
            "FSAL: one evaluation to start, one for the initial guess, six per step"
        );
    }

    #[test]
    fn an_array_state_and_an_svector_state_integrate_alike() {
        let array = Dopri5::new(1e-9, 1e-12)
            .integrate(|_, y: &[f64; 2]| [y[1], -y[0]], 0.0, [1.0, 0.0], 3.0)
            .unwrap();
        let vector = Dopri5::new(1e-9, 1e-12)
            .integrate(
                |_, y: &nalgebra::Vector2<f64>| nalgebra::Vector2::new(y[1], -y[0]),
                0.0,
                nalgebra::Vector2::new(1.0, 0.0),
                3.0,
            )
            .unwrap();
        assert_eq!(array, <[f64; 2]>::from(vector));
        assert!((array[0] - 3f64.cos()).abs() < 1e-8, "{array:?}");
    }

    #[test]
    fn lands_exactly_on_t1() {
        let t1 = 0.1 + 0.2; // not representable as a sum of the steps taken
        let mut latest = f64::NEG_INFINITY;
        let mut integrator = Dopri5::new(1e-8, 1e-10);
        integrator
            .integrate(
                |t, y: &[f64; 1]| {
                    latest = latest.max(t);
                    [y[0].cos()]
                },
                0.0,
                [0.0],
                t1,
            )
            .unwrap();
        assert_eq!(latest.to_bits(), t1.to_bits());
        // Zero-length interval returns the initial value untouched.
        assert_eq!(
            integrator.integrate(|_, _: &[f64; 1]| [f64::NAN], 1.0, [3.0], 1.0),
            Ok([3.0])
        );
    }

    #[test]
    fn step_memory_survives_short_calls() {
        let f = |_: f64, y: &[f64; 2]| [y[1], -y[0]];
        let mut integrator = Dopri5::new(1e-6, 1e-9);
        let mut y = integrator.integrate(f, 0.0, [1.0, 0.0], 2.0).unwrap();
        let natural = integrator.h_next.unwrap();
        assert!(natural > 0.01, "smooth problem takes long steps: {natural}");
        // Communication steps far below the natural step: each is one shortened step, and the
        // memory must stay at the natural size instead of collapsing to 1e-3.
        for k in 0..100 {
            let t0 = 2.0 + f64::from(k) * 1e-3;
            y = integrator.integrate(f, t0, y, t0 + 1e-3).unwrap();
            assert!(integrator.h_next.unwrap() >= natural, "call {k}");
        }
        assert!((y[0] - 2.1f64.cos()).abs() < 1e-6);
        // With memory, a later call does not run the initial-step heuristic (one evaluation
        // fewer than a fresh integrator) and takes a single step.
        let before = integrator.stats;
        integrator.integrate(f, 2.1, y, 2.101).unwrap();
        assert_eq!(
            integrator.stats.function_evaluations - before.function_evaluations,
            7
        );
        let mut fresh = Dopri5::new(1e-6, 1e-9);
        fresh.integrate(f, 2.1, y, 2.101).unwrap();
        assert!(fresh.stats.function_evaluations > 7);
        integrator.reset_step_memory();
        assert_eq!(integrator.h_next, None);
    }

    #[test]
    fn shrinks_memory_when_the_problem_gets_harder() {
        let mut integrator = Dopri5::new(1e-8, 1e-10);
        integrator.h_next = Some(10.0);
        let y = integrator
            .integrate(
                |_, y: &[f64; 2]| [y[1], -400.0 * y[0]],
                0.0,
                [1.0, 0.0],
                1.0,
            )
            .unwrap();
        assert!((y[0] - 20f64.cos()).abs() < 1e-6);
        assert!(integrator.stats.rejected_steps > 0);
        assert!(integrator.h_next.unwrap() < 0.1);
    }

    #[test]
    fn errors_instead_of_panicking() {
        let mut integrator = Dopri5::new(1e-8, 1e-10);
        let decay = |_: f64, y: &[f64; 1]| [-y[0]];
        assert_eq!(
            integrator.integrate(decay, 0.0, [f64::NAN], 1.0),
            Err(IntegrationError::NonFinite { t: 0.0 })
        );
        assert_eq!(
            integrator.integrate(|_, _: &[f64; 1]| [f64::NAN], 0.0, [1.0], 1.0),
            Err(IntegrationError::NonFinite { t: 0.0 })
        );
        // Blows up (finite-time singularity y' = y², y(0)=1 at t = 1): non-finite stages
        // shrink h until nothing is left.
        let r = integrator.integrate(|_, y: &[f64; 1]| [y[0] * y[0]], 0.0, [1.0], 2.0);
        assert!(
            matches!(
                r,
                Err(IntegrationError::StepSizeUnderflow { .. }
                    | IntegrationError::NonFinite { .. }
                    | IntegrationError::TooManySteps { .. })
            ),
            "{r:?}"
        );
        // NaN appearing mid-interval.
        let r = integrator.integrate(
            |t, y: &[f64; 1]| if t > 0.5 { [f64::NAN] } else { [-y[0]] },
            0.0,
            [1.0],
            1.0,
        );
        assert!(
            matches!(r, Err(IntegrationError::NonFinite { t }) if t <= 0.5),
            "{r:?}"
        );
        assert_eq!(
            integrator.integrate(decay, 1.0, [1.0], 0.0),
            Err(IntegrationError::InvalidInterval { t0: 1.0, t1: 0.0 })
        );
        assert!(matches!(
            integrator.integrate(decay, 0.0, [1.0], f64::INFINITY),
            Err(IntegrationError::InvalidInterval { .. })
        ));
        let mut budget = Dopri5::new(1e-12, 1e-14);
        budget.max_steps_per_call = 5;
        assert!(matches!(
            budget.integrate(|_, y: &[f64; 2]| [y[1], -y[0]], 0.0, [1.0, 0.0], 100.0),
            Err(IntegrationError::TooManySteps { max_steps: 5, .. })
        ));
        for (rtol, atol) in [(0.0, 0.0), (-1.0, 1e-9), (f64::NAN, 1e-9)] {
            let mut bad = Dopri5::new(rtol, atol);
            assert!(matches!(
                bad.integrate(decay, 0.0, [1.0], 1.0),
                Err(IntegrationError::InvalidTolerance { .. })
            ));
        }
    }

    /// `x(t)` and `x'(t)` of a payload-free trolley (m = 0, so M x'' = d) under G2.2 from rest,
    /// from the closed-form double integral of each piece.
    fn trolley_under_g22(t: f64, trolley_mass: f64) -> (f64, f64) {
        // Antiderivatives (first, second) of each piece, from its start a.
        type Antiderivatives = fn(f64, f64) -> (f64, f64);
        let pieces: [(f64, f64, Antiderivatives); 4] = [
            (0.0, 2.0, |_, _| (0.0, 0.0)),
            (2.0, 8.0, |a, s| (5.0 * (s - a), 2.5 * (s - a) * (s - a))),
            (8.0, 12.0, |a, s| {
                let i1 = -0.25 * (s * s - a * a) + 5.0 * (s - a);
                let i2 = -0.25 * ((s * s * s - a * a * a) / 3.0 - a * a * (s - a))
                    + 2.5 * (s - a) * (s - a);
                (i1, i2)
            }),
            (12.0, 20.0, |a, s| {
                let w = 0.2 * core::f64::consts::PI;
                let i1 = -5.0 / w * ((w * s).cos() - (w * a).cos()) + 5.0 * (s - a);
                let i2 = -5.0 / (w * w) * ((w * s).sin() - (w * a).sin())
                    + 5.0 / w * (w * a).cos() * (s - a)
                    + 2.5 * (s - a) * (s - a);
                (i1, i2)
            }),
        ];
        let (mut v, mut x) = (0.0, 0.0);
        for (a, b, antiderivatives) in pieces {
            if t <= a {
                break;
            }
            let s = t.min(b);
            let (i1, i2) = antiderivatives(a, s);
            x += v * (s - a) + i2 / trolley_mass;
            v += i1 / trolley_mass;
        }
        (x, v)
    }

    /// A payload-free trolley started at `t0` in the exact state of `trolley_under_g22` at
    /// `start`, advanced under G2.2 (no force) to `t1` with tolerances `(rtol, atol)`: the state reached,
    /// the exact (x, x') at t1, and the integrator.
    fn advance_free_trolley(
        start: f64,
        t0: f64,
        t1: f64,
        (rtol, atol): (f64, f64),
    ) -> ([f64; 4], (f64, f64), Dopri5) {
        let p = PlantParams {
            payload_mass: 0.0,
            ..PlantParams::default()
        };
        let (x0, v0) = trolley_under_g22(start, p.trolley_mass);
        let mut integrator = Dopri5::new(rtol, atol);
        let y = advance_plant(
            &p,
            Profile::G2_2,
            0.0,
            0.0,
            &mut integrator,
            t0,
            [x0, v0, 0.0, 0.0],
            t1,
        )
        .unwrap();
        (y, trolley_under_g22(t1, p.trolley_mass), integrator)
    }

    #[test]
    fn advance_plant_splits_at_breakpoints() {
        for (t0, t1) in [(0.0, 20.0), (1.5, 13.0), (8.0, 12.0), (11.9995, 12.0005)] {
            let (y, (x1, v1), _) = advance_free_trolley(t0, t0, t1, (1e-10, 1e-12));
            assert!(
                (y[0] - x1).abs() < 1e-8 * x1.abs().max(1.0),
                "[{t0}, {t1}]: x {} vs {x1}",
                y[0]
            );
            assert!(
                (y[1] - v1).abs() < 1e-8 * v1.abs().max(1.0),
                "[{t0}, {t1}]: v {} vs {v1}",
                y[1]
            );
        }
    }

    #[test]
    fn split_pieces_are_integrated_without_jump_error() {
        // On [1.5, 11.5] the G2.2 pieces are constant or linear, so x is piecewise cubic,
        // which a 5th-order step reproduces to rounding. Only stepping across a jump (no
        // split, or the wrong piece's formula) leaves an error of the order of the loose
        // tolerance used here.
        let (y, (x1, v1), _) = advance_free_trolley(1.5, 1.5, 11.5, (1e-3, 1e-3));
        assert!(
            (y[0] - x1).abs() < 1e-12 && (y[1] - v1).abs() < 1e-12,
            "{y:?} vs {x1} {v1}"
        );
    }

    #[test]
    fn advance_plant_adds_d_ext_and_holds_force() {
        // With m = 0 and no profile, x'' = (F + d_ext) / M exactly.
        let p = PlantParams {
            payload_mass: 0.0,
            ..PlantParams::default()
        };
        let mut integrator = Dopri5::new(1e-10, 1e-12);
        let mut advance = |force: f64| {
            advance_plant(
                &p,
                Profile::None,
                2.0,
                force,
                &mut integrator,
                0.0,
                [0.0; 4],
                2.0,
            )
        };
        let y = advance(10.0).unwrap();
        let a = 12.0 / p.trolley_mass;
        assert!((y[0] - 0.5 * a * 4.0).abs() < 1e-9 && (y[1] - 2.0 * a).abs() < 1e-9);
        assert!(matches!(
            advance(f64::NAN),
            Err(IntegrationError::NonFinite { .. })
        ));
    }

    #[test]
    fn breakpoint_next_to_an_end_is_not_a_split() {
        // t0 a hair below 12 (k·h rounding): the step must use the piece after 12 only if it
        // covers real time after 12, which it does; the near-coincident breakpoint must not
        // produce a sub-interval of 1e-15 s.
        let (y, (x1, v1), integrator) =
            advance_free_trolley(12.0, 12.0 - 1e-15, 12.001, (1e-10, 1e-12));
        assert!((y[0] - x1).abs() < 1e-9 && (y[1] - v1).abs() < 1e-9);
        assert_eq!(integrator.stats.accepted_steps, 1);
    }
}
