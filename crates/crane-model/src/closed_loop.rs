//! The native sampled-data loop of §5 (Gauss–Seidel, zero-order hold): the reference the FMU
//! co-simulations are compared with.

use crate::controller::{
    Controller, ControllerParams, ControllerState, ExponentRule, InputError, Law, Measurement,
};
use crate::disturbance::Profile;
use crate::error::ParamError;
use crate::integrator::{Dopri5, IntegrationError, IntegratorStats, advance_plant};
pub use crate::metrics::Sample;
use crate::plant::{PlantParams, PlantState, phi_d};
use crate::scenario::Scenario;
use core::fmt;
use serde::{Deserialize, Serialize};

/// In which order the master exchanges values at each communication point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Coupling {
    /// Controller first, its F applied over the same step (§5; what the tables were made with).
    #[default]
    GaussSeidel,
    /// Both step on the values of t_k: the plant applies the F computed at t_{k−1} (at t_0 the
    /// controller's initial output), one step of delay, as SSP masters and Modelica tools do.
    Jacobi,
}

/// Everything that defines one closed-loop run apart from the time grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoopConfig {
    /// The simulated crane.
    pub plant: PlantParams,
    /// Disturbance profile acting on the plant.
    pub profile: Profile,
    /// Constant extra disturbance (N) added to the profile.
    pub d_ext: f64,
    /// Sample the profile at the start of each step, d = profile(t_k) + d_ext, and hold it
    /// over [t_k, t_{k+1}] (like a Simulink discrete source), exactly as the plant FMU's
    /// `disturbance_hold = 1` does, instead of following d(t) within the step. The spec's
    /// G2.2 "equations" row and the paper's G2.2 θres are reproduced only with this; every
    /// other Table 1 cell is the same either way to the printed digits.
    #[serde(default)]
    pub disturbance_hold: bool,
    /// Master coupling order.
    #[serde(default)]
    pub coupling: Coupling,
    /// The controller and its model of the crane.
    pub controller: ControllerParams,
    /// Target trolley position pd (m).
    pub target: f64,
    /// Plant state at t = 0.
    pub initial_state: PlantState,
    /// Plant integrator relative tolerance.
    pub rtol: f64,
    /// Plant integrator absolute tolerance.
    pub atol: f64,
}

impl ClosedLoopConfig {
    /// The paper's run for `scenario` (§7): start at rest at 0, controller's payload mass equal
    /// to the plant's, rtol 1e-10, d(t) continuous (`disturbance_hold = false`, the plant
    /// FMU's default).
    pub fn for_scenario(scenario: Scenario, law: Law, exponent_rule: ExponentRule) -> Self {
        let plant = PlantParams {
            payload_mass: scenario.payload_mass(),
            ..PlantParams::default()
        };
        let controller = ControllerParams {
            law,
            exponent_rule,
            trolley_mass: plant.trolley_mass,
            payload_mass: plant.payload_mass,
            cable_length: plant.cable_length,
            gravity: plant.gravity,
            ..ControllerParams::default()
        };
        Self {
            plant,
            profile: scenario.profile(),
            d_ext: 0.0,
            disturbance_hold: false,
            coupling: Coupling::GaussSeidel,
            controller,
            target: scenario.target(),
            initial_state: PlantState::default(),
            rtol: 1e-10,
            atol: 1e-12,
        }
    }
}

/// Where a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimulationOutcome {
    /// Final time (= t_end).
    pub t: f64,
    /// Final plant state.
    pub state: PlantState,
    /// Final controller state.
    pub controller_state: ControllerState,
    /// Plant integrator work.
    pub integrator_stats: IntegratorStats,
    /// Number of controller steps taken.
    pub steps: u64,
}

/// Why a run stopped early.
///
/// Deserializable only from `'static` input, because the nested errors name their
/// parameters with `&'static str`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound(deserialize = "'de: 'static"))]
pub enum SimulationError {
    /// Invalid plant parameters.
    Plant(ParamError),
    /// Invalid controller parameters.
    Controller(ParamError),
    /// h or t_end unusable (non-finite, h ≤ 0, t_end < 0, or too many steps).
    Grid {
        /// Step size.
        h: f64,
        /// End time.
        t_end: f64,
    },
    /// The controller refused the sample at `t`.
    Input {
        /// Sample time.
        t: f64,
        /// Reason.
        error: InputError,
    },
    /// The plant integration failed on the step starting at `t`.
    Integration {
        /// Step start time.
        t: f64,
        /// Reason.
        error: IntegrationError,
    },
}

impl fmt::Display for SimulationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Plant(e) => write!(f, "plant: {e}"),
            Self::Controller(e) => write!(f, "controller: {e}"),
            Self::Grid { h, t_end } => write!(f, "unusable time grid h = {h}, t_end = {t_end}"),
            Self::Input { t, error } => write!(f, "controller at t = {t}: {error}"),
            Self::Integration { t, error } => write!(f, "plant step from t = {t}: {error}"),
        }
    }
}

impl std::error::Error for SimulationError {}

/// Largest number of steps a run may take, to refuse grids that would never finish.
const MAX_STEPS: f64 = 1e10;

/// Runs the loop of §5 from t = 0 to `t_end` with communication step `h` (t_k = k·h, the last
/// step shortened if `t_end/h` is not an integer): at each t_k read the plant state, take one
/// [`Controller::step`], hold F over [t_k, t_{k+1}] and advance the plant with
/// [`advance_plant`] (with [`ClosedLoopConfig::disturbance_hold`]: [`Profile::None`] and the
/// constant `d_ext + profile(t_k)`, as the plant FMU does). `on_sample` sees every t_k with
/// the force applied from it and d(t_k), φd(t_k) either way; a final
/// sample at t_end carries the force the controller would command there
/// ([`Controller::output`], not applied). Allocates nothing per step.
pub fn simulate<C: FnMut(&Sample)>(
    config: &ClosedLoopConfig,
    h: f64,
    t_end: f64,
    mut on_sample: C,
) -> Result<SimulationOutcome, SimulationError> {
    config.plant.validate().map_err(SimulationError::Plant)?;
    let controller = Controller::new(config.controller).map_err(SimulationError::Controller)?;
    let grid_error = SimulationError::Grid { h, t_end };
    if !(h.is_finite() && h > 0.0 && t_end.is_finite() && t_end >= 0.0) {
        return Err(grid_error);
    }
    let ratio = t_end / h;
    if ratio > MAX_STEPS {
        return Err(grid_error);
    }
    // Tolerate k·h rounding so t_end = 20, h = 1e-3 gives exactly 20 000 steps.
    let n_steps = (ratio - 1e-9 * ratio.max(1.0)).ceil().max(0.0) as u64;

    let mut integrator = Dopri5::new(config.rtol, config.atol);
    let mut controller_state = ControllerState::default();
    let mut state = config.initial_state.to_array();
    let sample_at = |t: f64, state: &[f64; 4], force: f64, phi_d_hat: f64| {
        let d = config.profile.value(t) + config.d_ext;
        Sample {
            t,
            state: PlantState::from_array(*state),
            force,
            phi_d_hat,
            phi_d: phi_d(&config.plant, state[2], d),
            d,
        }
    };
    let measure = |state: &[f64; 4]| Measurement {
        x: state[0],
        x_dot: state[1],
        theta: state[2],
        theta_dot: state[3],
        p_d: config.target,
    };

    // Jacobi: the force computed at the previous communication point, with its φ̂d.
    let mut delayed = match config.coupling {
        Coupling::GaussSeidel => None,
        Coupling::Jacobi => Some(
            controller
                .output(&controller_state, &measure(&state))
                .map_err(|error| SimulationError::Input { t: 0.0, error })?,
        ),
    };
    for k in 0..n_steps {
        let t = k as f64 * h;
        let t_next = if k + 1 == n_steps {
            t_end
        } else {
            (k + 1) as f64 * h
        };
        let computed = controller
            .step(&mut controller_state, &measure(&state), t_next - t)
            .map_err(|error| SimulationError::Input { t, error })?;
        let applied = match delayed.as_mut() {
            None => computed.force,
            Some(previous) => core::mem::replace(previous, computed).force,
        };
        // φ̂d is the estimate at t_k, whichever force the plant gets.
        on_sample(&sample_at(t, &state, applied, computed.phi_d_hat));
        // Held: the profile's value at t_k acts as a constant extra force over the step.
        let (profile, extra) = if config.disturbance_hold {
            (Profile::None, config.d_ext + config.profile.value(t))
        } else {
            (config.profile, config.d_ext)
        };
        state = advance_plant(
            &config.plant,
            profile,
            extra,
            applied,
            &mut integrator,
            t,
            state,
            t_next,
        )
        .map_err(|error| SimulationError::Integration { t, error })?;
    }
    let out = controller
        .output(&controller_state, &measure(&state))
        .map_err(|error| SimulationError::Input { t: t_end, error })?;
    on_sample(&sample_at(t_end, &state, out.force, out.phi_d_hat));
    Ok(SimulationOutcome {
        t: t_end,
        state: PlantState::from_array(state),
        controller_state,
        integrator_stats: integrator.stats,
        steps: n_steps,
    })
}
