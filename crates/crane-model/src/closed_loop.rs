//! The native sampled-data loop of §5 (Gauss–Seidel, zero-order hold): the reference the FMU
//! co-simulations are compared with.

use crate::controller::{
    ControlOutput, Controller, ControllerParams, ControllerState, ExponentRule, InputError, Law,
    Measurement,
};
use crate::disturbance::{Disturbance, Profile};
use crate::error::ParamError;
use crate::integrator::{Dopri5, IntegrationError, IntegratorStats, advance_plant};
pub use crate::metrics::Sample;
use crate::metrics::{Metrics, MetricsRecorder, SettlingTime};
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
    /// Gain on the profile, any sign: d = disturbance_gain · profile(t) + d_ext (the plant
    /// FMU's `disturbance_gain`; −1 mirrors the profile).
    #[serde(default = "unit_gain")]
    pub disturbance_gain: f64,
    /// Constant extra disturbance (N) added to the profile.
    pub d_ext: f64,
    /// Sample the profile at the start of each step, d = gain · profile(t_k) + d_ext, and hold it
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

/// The plant FMU's start value of `disturbance_gain`, for configurations saved without it.
const fn unit_gain() -> f64 {
    crate::start_values::plant::disturbance_gain
}

impl ClosedLoopConfig {
    /// The disturbance profile with its gain.
    pub const fn disturbance(&self) -> Disturbance {
        Disturbance {
            profile: self.profile,
            gain: self.disturbance_gain,
        }
    }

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
            disturbance_gain: unit_gain(),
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
    /// The Table 1 measures ([`MetricsRecorder::new`]: 2 cm band, residuals from 10 s).
    pub metrics: Metrics,
    /// [`SettlingTime`] with its default bands.
    pub settling_time: Option<f64>,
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
    /// h or t_end unusable (non-finite, h ≤ 0, t_end < 0, or more than
    /// [`Grid::MAX_STEPS`] steps).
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

/// The time grid of a run, shared by every master of this project: t_k = k·h for k < n and
/// the run ends on t_end exactly, the last step shortened when t_end/h is not a whole number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    h: f64,
    t_end: f64,
    steps: u64,
    whole: bool,
}

/// Why a time grid was refused.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum GridError {
    /// h or t_end non-finite, h ≤ 0 or t_end < 0.
    Unusable {
        /// Step size.
        h: f64,
        /// End time.
        t_end: f64,
    },
    /// t_end/h is more than [`Grid::MAX_STEPS`].
    TooManySteps {
        /// t_end / h.
        ratio: f64,
    },
}

impl fmt::Display for GridError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Unusable { h, t_end } => {
                write!(f, "unusable time grid h = {h}, t_end = {t_end}")
            }
            Self::TooManySteps { ratio } => write!(
                f,
                "t_end / h = {ratio:.3e} steps is more than one run may take ({:.0e}); use a \
                 larger h or a shorter t_end",
                Grid::MAX_STEPS as f64
            ),
        }
    }
}

impl std::error::Error for GridError {}

/// One step of a [`Grid`]: from `t` to `t_next`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Index k of the step.
    pub k: u64,
    /// Communication point t_k = k·h.
    pub t: f64,
    /// Where the step ends: t_{k+1} = (k+1)·h, or t_end exactly for the last step.
    pub t_next: f64,
    /// The communication step size an FMI master passes to fmi2DoStep: h, or t_end − t_k on
    /// a shortened last step (a constant h, because t_next − t jitters by ulps).
    pub h: f64,
}

impl Grid {
    /// Largest number of steps a run may take, to refuse grids that would never finish.
    pub const MAX_STEPS: u64 = 1_000_000_000;

    /// The grid of step `h` up to `t_end` (t_end = 0 is a run of no step).
    pub fn new(h: f64, t_end: f64) -> Result<Self, GridError> {
        if !(h.is_finite() && h > 0.0 && t_end.is_finite() && t_end >= 0.0) {
            return Err(GridError::Unusable { h, t_end });
        }
        let ratio = t_end / h;
        if ratio > Self::MAX_STEPS as f64 {
            return Err(GridError::TooManySteps { ratio });
        }
        // Tolerate k·h rounding so t_end = 20, h = 1e-3 gives exactly 20 000 steps.
        let steps = (ratio - 1e-9 * ratio.max(1.0)).ceil().max(0.0) as u64;
        let whole = (steps as f64 * h - t_end).abs() <= 1e-9 * t_end.max(1.0);
        Ok(Self {
            h,
            t_end,
            steps,
            whole,
        })
    }

    /// Number of steps n.
    pub const fn steps(&self) -> u64 {
        self.steps
    }

    /// The nominal step h.
    pub const fn h(&self) -> f64 {
        self.h
    }

    /// The end time.
    pub const fn t_end(&self) -> f64 {
        self.t_end
    }

    /// Step `k` (< [`Grid::steps`]).
    pub fn step(&self, k: u64) -> Step {
        let t = k as f64 * self.h;
        let last = k + 1 == self.steps;
        Step {
            k,
            t,
            t_next: if last {
                self.t_end
            } else {
                (k + 1) as f64 * self.h
            },
            h: if last && !self.whole {
                self.t_end - t
            } else {
                self.h
            },
        }
    }
}

/// What the plant side reports at a communication point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlantOutputs {
    /// Plant state.
    pub state: PlantState,
    /// Total disturbance d (N) acting there.
    pub d: f64,
    /// The true φd there.
    pub phi_d: f64,
}

/// What the controller side reports for one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControllerOutputs {
    /// Force command F (N).
    pub force: f64,
    /// Observer estimate φ̂d.
    pub phi_d_hat: f64,
    /// Estimated disturbance force d̂ (N).
    pub d_hat: f64,
}

impl From<ControlOutput> for ControllerOutputs {
    fn from(o: ControlOutput) -> Self {
        Self {
            force: o.force,
            phi_d_hat: o.phi_d_hat,
            d_hat: o.d_hat,
        }
    }
}

/// The controller in a [`couple`] loop: the native [`Controller`] or a controller FMU.
pub trait ControllerSide {
    /// Why a call failed.
    type Error;
    /// The outputs before the first step, from the initial plant outputs (Jacobi applies
    /// their F over the first step).
    fn initial(&mut self, plant: &PlantOutputs) -> Result<ControllerOutputs, Self::Error>;
    /// One sample at `step.t` from `plant`, advancing the controller over the step.
    fn step(&mut self, step: &Step, plant: &PlantOutputs)
    -> Result<ControllerOutputs, Self::Error>;
    /// The outputs at the end of the run `t` (what the controller would command there);
    /// `h` is the grid's nominal step, for a side that must take a step to report them.
    fn finish(
        &mut self,
        t: f64,
        h: f64,
        plant: &PlantOutputs,
    ) -> Result<ControllerOutputs, Self::Error>;
}

/// The plant in a [`couple`] loop: the native plant model or a plant FMU.
pub trait PlantSide {
    /// Why a call failed.
    type Error;
    /// The outputs at the communication point `t` the plant has reached.
    fn outputs(&mut self, t: f64) -> Result<PlantOutputs, Self::Error>;
    /// Advances over `step` with `force` held.
    fn step(&mut self, step: &Step, force: f64) -> Result<(), Self::Error>;
}

/// One communication point of a coupled run: the metrics sample and the controller's d̂.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Point {
    /// The plant outputs at t_k, the force applied from t_k and the φ̂d computed there.
    pub sample: Sample,
    /// d̂ computed at t_k.
    pub d_hat: f64,
}

/// What [`couple`] measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Coupled {
    /// The Table 1 measures of every point.
    pub metrics: Metrics,
    /// [`SettlingTime`] with its default bands.
    pub settling_time: Option<f64>,
    /// Steps taken.
    pub steps: u64,
}

/// The master loop of §5 over `grid`, the same for the native models and the FMUs: at each
/// t_k read the plant, take one controller sample, report the point (to `recorder`, a
/// [`SettlingTime`] and `on_point`), hold the applied F over the step and advance the plant
/// (Gauss–Seidel: the F of t_k; Jacobi: the F of t_{k−1}, at t_0 [`ControllerSide::initial`]).
/// A final point at t_end carries [`ControllerSide::finish`]'s outputs. Allocates nothing.
pub fn couple<C, P, E>(
    grid: &Grid,
    coupling: Coupling,
    mut recorder: MetricsRecorder,
    controller: &mut C,
    plant: &mut P,
    mut on_point: impl FnMut(&Point),
) -> Result<Coupled, E>
where
    C: ControllerSide<Error = E>,
    P: PlantSide<Error = E>,
{
    let mut settling = SettlingTime::new(recorder.target());
    let mut report = |t: f64, y: &PlantOutputs, force: f64, c: &ControllerOutputs| {
        let point = Point {
            sample: Sample {
                t,
                state: y.state,
                force,
                phi_d_hat: c.phi_d_hat,
                phi_d: y.phi_d,
                d: y.d,
            },
            d_hat: c.d_hat,
        };
        recorder.record(&point.sample);
        settling.record(&point.sample);
        on_point(&point);
    };
    // Jacobi: the outputs of the previous communication point.
    let mut delayed = match coupling {
        Coupling::GaussSeidel => None,
        Coupling::Jacobi => Some(controller.initial(&plant.outputs(0.0)?)?),
    };
    for k in 0..grid.steps() {
        let step = grid.step(k);
        let y = plant.outputs(step.t)?;
        let computed = controller.step(&step, &y)?;
        let applied = match delayed.as_mut() {
            None => computed.force,
            Some(previous) => core::mem::replace(previous, computed).force,
        };
        // φ̂d is the estimate at t_k, whichever force the plant gets.
        report(step.t, &y, applied, &computed);
        plant.step(&step, applied)?;
    }
    let t_end = grid.t_end();
    let y = plant.outputs(t_end)?;
    let last = controller.finish(t_end, grid.h(), &y)?;
    report(t_end, &y, last.force, &last);
    Ok(Coupled {
        metrics: recorder.metrics(),
        settling_time: settling.time(),
        steps: grid.steps(),
    })
}

/// [`Controller`] as the controller side of [`couple`]: the measurement's p_d is `target`,
/// each step advances it over t_{k+1} − t_k.
#[derive(Clone, Copy, Debug)]
pub struct NativeController {
    /// The law.
    pub controller: Controller,
    /// Its state.
    pub state: ControllerState,
    /// Target trolley position pd (m).
    pub target: f64,
}

/// The controller's measurement of the plant state `[x, x_dot, theta, theta_dot]`, with the
/// target `p_d`.
pub fn measurement(state: &[f64; 4], p_d: f64) -> Measurement {
    let [x, x_dot, theta, theta_dot] = *state;
    Measurement {
        x,
        x_dot,
        theta,
        theta_dot,
        p_d,
    }
}

impl NativeController {
    fn measure(&self, y: &PlantOutputs) -> Measurement {
        measurement(&y.state.to_array(), self.target)
    }

    fn output(&self, t: f64, y: &PlantOutputs) -> Result<ControllerOutputs, SimulationError> {
        self.controller
            .output(&self.state, &self.measure(y))
            .map(ControllerOutputs::from)
            .map_err(|error| SimulationError::Input { t, error })
    }
}

impl ControllerSide for NativeController {
    type Error = SimulationError;

    fn initial(&mut self, plant: &PlantOutputs) -> Result<ControllerOutputs, SimulationError> {
        self.output(0.0, plant)
    }

    fn step(
        &mut self,
        step: &Step,
        plant: &PlantOutputs,
    ) -> Result<ControllerOutputs, SimulationError> {
        let m = self.measure(plant);
        self.controller
            .step(&mut self.state, &m, step.t_next - step.t)
            .map(ControllerOutputs::from)
            .map_err(|error| SimulationError::Input { t: step.t, error })
    }

    fn finish(
        &mut self,
        t: f64,
        _h: f64,
        plant: &PlantOutputs,
    ) -> Result<ControllerOutputs, SimulationError> {
        self.output(t, plant)
    }
}

/// The plant model of a [`ClosedLoopConfig`] as the plant side of [`couple`], integrated by
/// [`advance_plant`] from t_k to t_{k+1}.
#[derive(Clone, Copy, Debug)]
pub struct NativePlant<'a> {
    /// The crane, its disturbance and tolerances.
    pub config: &'a ClosedLoopConfig,
    /// The integrator and its step memory.
    pub integrator: Dopri5,
    /// The state [x, x_dot, theta, theta_dot].
    pub state: [f64; 4],
}

impl PlantSide for NativePlant<'_> {
    type Error = SimulationError;

    fn outputs(&mut self, t: f64) -> Result<PlantOutputs, SimulationError> {
        let c = self.config;
        let d = c.disturbance().value(t) + c.d_ext;
        Ok(PlantOutputs {
            state: PlantState::from_array(self.state),
            d,
            phi_d: phi_d(&c.plant, self.state[2], d),
        })
    }

    fn step(&mut self, step: &Step, force: f64) -> Result<(), SimulationError> {
        let c = self.config;
        // Held: the profile's value at t_k acts as a constant extra force over the step.
        let (disturbance, extra) = if c.disturbance_hold {
            (
                Profile::None.into(),
                c.d_ext + c.disturbance().value(step.t),
            )
        } else {
            (c.disturbance(), c.d_ext)
        };
        self.state = advance_plant(
            &c.plant,
            disturbance,
            extra,
            force,
            &mut self.integrator,
            step.t,
            self.state,
            step.t_next,
        )
        .map_err(|error| SimulationError::Integration { t: step.t, error })?;
        Ok(())
    }
}

/// Runs the loop of §5 on the native models from t = 0 to `t_end` with communication step
/// `h` ([`couple`] over [`Grid::new`]`(h, t_end)`, [`NativeController`] and [`NativePlant`];
/// with [`ClosedLoopConfig::disturbance_hold`] the plant sees the constant
/// `d_ext + profile(t_k)` over each step, as the plant FMU does). `on_sample` sees every t_k
/// with the force applied from it and d(t_k), φd(t_k) either way; a final sample at t_end
/// carries the force the controller would command there ([`Controller::output`], not
/// applied). The metrics use the tables' definitions ([`MetricsRecorder::new`]).
pub fn simulate<C: FnMut(&Sample)>(
    config: &ClosedLoopConfig,
    h: f64,
    t_end: f64,
    mut on_sample: C,
) -> Result<SimulationOutcome, SimulationError> {
    config.plant.validate().map_err(SimulationError::Plant)?;
    let controller = Controller::new(config.controller).map_err(SimulationError::Controller)?;
    let grid = Grid::new(h, t_end).map_err(|_| SimulationError::Grid { h, t_end })?;
    let mut controller = NativeController {
        controller,
        state: ControllerState::default(),
        target: config.target,
    };
    let mut plant = NativePlant {
        config,
        integrator: Dopri5::new(config.rtol, config.atol),
        state: config.initial_state.to_array(),
    };
    let coupled = couple(
        &grid,
        config.coupling,
        MetricsRecorder::new(config.target),
        &mut controller,
        &mut plant,
        |p| on_sample(&p.sample),
    )?;
    Ok(SimulationOutcome {
        t: t_end,
        state: PlantState::from_array(plant.state),
        controller_state: controller.state,
        integrator_stats: plant.integrator.stats,
        steps: coupled.steps,
        metrics: coupled.metrics,
        settling_time: coupled.settling_time,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_counts_whole_and_shortened_runs() {
        // 20 s at 1 ms: k·h rounding must not add a 20 001st sliver step.
        let g = Grid::new(1e-3, 20.0).unwrap();
        assert_eq!(g.steps(), 20_000);
        let last = g.step(19_999);
        assert_eq!((last.t_next, last.h), (20.0, 1e-3));
        assert_eq!(g.step(3).t, 3.0 * 1e-3);
        assert_eq!(g.step(3).t_next, 4.0 * 1e-3);
        // 2 s at 0.3 s: six whole steps and a last one of 0.2 s that ends on t_end exactly.
        let g = Grid::new(0.3, 2.0).unwrap();
        assert_eq!(g.steps(), 7);
        let last = g.step(6);
        assert_eq!(last.t, 6.0 * 0.3);
        assert_eq!(last.t_next, 2.0);
        assert_eq!(last.h, 2.0 - 6.0 * 0.3);
        assert_eq!(g.step(5).h, 0.3);
        // A step longer than the run is one shortened step; t_end = 0 is no step.
        assert_eq!(Grid::new(5.0, 2.0).unwrap().step(0).h, 2.0);
        assert_eq!(Grid::new(1.0, 0.0).unwrap().steps(), 0);
    }

    #[test]
    fn grid_refuses_unusable_and_endless_runs() {
        for (h, t_end) in [(0.0, 1.0), (-1e-3, 1.0), (f64::NAN, 1.0), (1e-3, -1.0)] {
            let e = Grid::new(h, t_end).unwrap_err();
            assert!(
                matches!(e, GridError::Unusable { .. }),
                "h {h}, t_end {t_end}: {e}"
            );
        }
        assert_eq!(Grid::new(1e-3, f64::INFINITY).map(|g| g.steps()).ok(), None);
        assert!(Grid::new(1.0, 1e9).is_ok());
        let e = Grid::new(1e-10, 1.0).unwrap_err();
        assert!(matches!(e, GridError::TooManySteps { ratio } if ratio > 9e9));
        assert!(
            e.to_string().contains("more than one run may take (1e9)"),
            "{e}"
        );
    }

    /// A plant whose x integrates the applied force exactly, and that logs each step.
    struct Integrating {
        x: f64,
        steps: Vec<(f64, f64, f64)>,
    }

    impl PlantSide for Integrating {
        type Error = String;
        fn outputs(&mut self, _t: f64) -> Result<PlantOutputs, String> {
            Ok(PlantOutputs {
                state: PlantState {
                    x: self.x,
                    ..PlantState::default()
                },
                d: 0.5,
                phi_d: 0.25,
            })
        }
        fn step(&mut self, step: &Step, force: f64) -> Result<(), String> {
            self.steps.push((step.t, step.t_next, force));
            self.x += force * (step.t_next - step.t);
            Ok(())
        }
    }

    /// A controller that commands 10 + k at sample k (100 before the first, 99 at the end)
    /// and fails at `fail_at`.
    struct Counting {
        k: u64,
        fail_at: Option<u64>,
    }

    impl ControllerSide for Counting {
        type Error = String;
        fn initial(&mut self, _: &PlantOutputs) -> Result<ControllerOutputs, String> {
            Ok(ControllerOutputs {
                force: 100.0,
                ..ControllerOutputs::default()
            })
        }
        fn step(&mut self, step: &Step, _: &PlantOutputs) -> Result<ControllerOutputs, String> {
            if self.fail_at == Some(step.k) {
                return Err(format!("refused at {}", step.t));
            }
            self.k += 1;
            Ok(ControllerOutputs {
                force: 10.0 + step.k as f64,
                phi_d_hat: step.k as f64,
                d_hat: -(step.k as f64),
            })
        }
        fn finish(
            &mut self,
            _: f64,
            _: f64,
            _: &PlantOutputs,
        ) -> Result<ControllerOutputs, String> {
            Ok(ControllerOutputs {
                force: 99.0,
                ..ControllerOutputs::default()
            })
        }
    }

    fn run(
        coupling: Coupling,
        fail_at: Option<u64>,
    ) -> (Result<Coupled, String>, Integrating, Vec<Point>) {
        let grid = Grid::new(0.5, 1.25).unwrap();
        let mut plant = Integrating {
            x: 0.0,
            steps: Vec::new(),
        };
        let mut points = Vec::new();
        let r = couple(
            &grid,
            coupling,
            MetricsRecorder::with_settings(100.0, 0.02, 1.0),
            &mut Counting { k: 0, fail_at },
            &mut plant,
            |p| points.push(*p),
        );
        (r, plant, points)
    }

    #[test]
    fn gauss_seidel_applies_each_force_over_its_own_step() {
        let (r, plant, points) = run(Coupling::GaussSeidel, None);
        let c = r.unwrap();
        assert_eq!(
            plant.steps,
            [(0.0, 0.5, 10.0), (0.5, 1.0, 11.0), (1.0, 1.25, 12.0)]
        );
        let t: Vec<f64> = points.iter().map(|p| p.sample.t).collect();
        assert_eq!(t, [0.0, 0.5, 1.0, 1.25]);
        let f: Vec<f64> = points.iter().map(|p| p.sample.force).collect();
        assert_eq!(f, [10.0, 11.0, 12.0, 99.0]);
        assert_eq!(points[2].sample.phi_d_hat, 2.0);
        assert_eq!(points[2].d_hat, -2.0);
        assert_eq!((points[2].sample.d, points[2].sample.phi_d), (0.5, 0.25));
        // x after the steps: 10·0.5, + 11·0.5, + 12·0.25.
        assert_eq!(points[3].sample.state.x, 5.0 + 5.5 + 3.0);
        assert_eq!(c.steps, 3);
        assert_eq!(c.metrics.samples, 4);
        assert_eq!(c.metrics.force_max, 99.0);
        assert_eq!(c.metrics.phi_d_error_max, 1.75);
        assert_eq!(c.metrics.position_error_max, 100.0 - 10.5);
    }

    #[test]
    fn jacobi_applies_the_previous_force() {
        let (r, plant, points) = run(Coupling::Jacobi, None);
        r.unwrap();
        assert_eq!(
            plant.steps,
            [(0.0, 0.5, 100.0), (0.5, 1.0, 10.0), (1.0, 1.25, 11.0)]
        );
        let f: Vec<f64> = points.iter().map(|p| p.sample.force).collect();
        assert_eq!(f, [100.0, 10.0, 11.0, 99.0]);
        // The estimate reported at t_k is still the one computed there.
        assert_eq!(points[1].sample.phi_d_hat, 1.0);
    }

    #[test]
    fn an_error_stops_the_loop_before_the_plant_step() {
        let (r, plant, points) = run(Coupling::GaussSeidel, Some(1));
        assert_eq!(r.unwrap_err(), "refused at 0.5");
        assert_eq!(plant.steps.len(), 1);
        assert_eq!(points.len(), 1);
    }
}
