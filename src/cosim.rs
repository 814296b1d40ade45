//! The native co-simulation master: CraneController and CranePlant, each loaded through the
//! FMI 2.0 importer, coupled in the Gauss–Seidel order of controller.md §5.
//!
//! At each t_k = k·h: read the plant outputs → set the controller inputs (x, x_dot, theta,
//! theta_dot, p_d) → controller fmi2DoStep(t_k, h) → read F, phi_d_hat, d_hat → set plant F →
//! plant fmi2DoStep(t_k, h). As in `fmu-tests/cosim.py`, the controller is stepped once more
//! at t_N = t_end so that the last row is complete; the plant is stepped N times. The loop
//! makes no heap allocation per step, so its cost is that of the FMUs and the FFI calls.

use std::fmt;

use crane_model::metrics::{Metrics, MetricsRecorder, Sample, SettlingTime};
use crane_model::plant::PlantState;
use fmi::fmi2::Fmi2Error;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};

use crate::capture;
use crate::fmu::{Fmu, Value, set_value};

/// One communication point of a run: the plant's outputs at t_k and the controller's outputs
/// of the step from t_k (F_k, held over [t_k, t_k + h], and the φ̂d and d̂ it was computed with).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Row {
    /// t_k (s).
    pub t: f64,
    /// Trolley position (m).
    pub x: f64,
    /// Trolley velocity (m/s).
    pub x_dot: f64,
    /// Swing angle (rad).
    pub theta: f64,
    /// Swing rate (rad/s).
    pub theta_dot: f64,
    /// Force command F_k (N).
    pub force: f64,
    /// Observer estimate φ̂d (1/s²).
    pub phi_d_hat: f64,
    /// The plant's true φd (1/s²).
    pub phi_d: f64,
    /// Total disturbance d (N).
    pub d: f64,
    /// Estimated disturbance force d̂ (N).
    pub d_hat: f64,
}

impl Row {
    /// CSV column names, the same as `fmu-tests/reference.py` CSV_COLUMNS.
    pub const COLUMNS: [&'static str; 10] = [
        "t",
        "x",
        "x_dot",
        "theta",
        "theta_dot",
        "F",
        "phi_d_hat",
        "phi_d",
        "d",
        "d_hat",
    ];

    /// Units of [`Row::COLUMNS`], in the same order (the CSV header says `theta [rad]`).
    pub const UNITS: [&'static str; 10] = [
        "s", "m", "m/s", "rad", "rad/s", "N", "1/s2", "1/s2", "N", "N",
    ];

    /// The values in [`Row::COLUMNS`] order.
    pub fn values(&self) -> [f64; 10] {
        [
            self.t,
            self.x,
            self.x_dot,
            self.theta,
            self.theta_dot,
            self.force,
            self.phi_d_hat,
            self.phi_d,
            self.d,
            self.d_hat,
        ]
    }

    /// The metrics sample of this row.
    pub fn sample(&self) -> Sample {
        Sample {
            t: self.t,
            state: PlantState {
                x: self.x,
                x_dot: self.x_dot,
                theta: self.theta,
                theta_dot: self.theta_dot,
            },
            force: self.force,
            phi_d_hat: self.phi_d_hat,
            phi_d: self.phi_d,
            d: self.d,
        }
    }
}

/// What one run sets on the FMUs before initialization ends, by variable name, and its grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// Controller parameters and inputs (p_d is re-set at every step).
    pub controller: Vec<(String, Value)>,
    /// Plant parameters and inputs.
    pub plant: Vec<(String, Value)>,
    /// Communication step h (s).
    pub h: f64,
    /// Stop time (s).
    pub t_end: f64,
    /// Start of the residual window of θres and emax (s); the paper's tables use 10 s.
    pub settle_from: f64,
}

/// Most communication points one run may have (t_end / h).
pub const MAX_STEPS: f64 = 1e9;

impl Config {
    /// Number of plant steps: t_end/h rounded up, tolerating k·h rounding so that 20 s at
    /// 1 ms is exactly 20 000 (the last step is shortened when t_end/h is not whole, as in
    /// `crane_model::closed_loop::simulate`).
    pub fn steps(&self) -> Result<u64, String> {
        let (h, t_end) = (self.h, self.t_end);
        if !(h.is_finite() && h > 0.0) {
            return Err(format!("the step h = {h} s must be a positive number"));
        }
        if !(t_end.is_finite() && t_end > 0.0) {
            return Err(format!(
                "the stop time t_end = {t_end} s must be a positive number (a run needs at \
                 least one step)"
            ));
        }
        if h > t_end {
            return Err(format!(
                "the step h = {h} s is longer than the run (t_end = {t_end} s); the run would \
                 be one clamped step: choose h <= t_end"
            ));
        }
        if !self.settle_from.is_finite() || self.settle_from > t_end {
            return Err(format!(
                "the residual window start settle_from = {} s is not within the run \
                 (t_end = {t_end} s), so θres and emax would cover no sample: set settle_from \
                 (--settle-from) to a time within the run",
                self.settle_from
            ));
        }
        let ratio = t_end / h;
        if ratio > MAX_STEPS {
            return Err(format!(
                "t_end / h = {ratio:.3e} steps is more than one run may take ({MAX_STEPS:.0e}); \
                 use a larger h or a shorter t_end"
            ));
        }
        Ok((ratio - 1e-9 * ratio.max(1.0)).ceil().max(0.0) as u64)
    }
}

/// Which FMU failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// CraneController.
    Controller,
    /// CranePlant.
    Plant,
}

impl fmt::Display for Side {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Side::Controller => "controller",
            Side::Plant => "plant",
        })
    }
}

/// Why a run stopped: the FMI call, its time and status, and what the FMU logged.
#[derive(Clone, Debug, PartialEq)]
pub struct RunError {
    /// The FMU that refused, if an FMI call did.
    pub side: Option<Side>,
    /// The call (`fmi2DoStep`, ...) or stage that failed.
    pub call: String,
    /// Communication point of the failing step, if inside the loop.
    pub t: Option<f64>,
    /// The status or a description of the problem.
    pub status: String,
    /// Messages the FMUs logged on this thread during the run.
    pub messages: Vec<String>,
}

impl RunError {
    fn setup(status: String) -> Self {
        RunError {
            side: None,
            call: "setup".into(),
            t: None,
            status,
            messages: Vec::new(),
        }
    }

    /// A one-line reason, for sweep tables: the FMU's last message if it gave one.
    pub fn reason(&self) -> String {
        match self.messages.last() {
            Some(m) => m.clone(),
            None => self.to_string(),
        }
    }
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(side) = self.side {
            write!(f, "{side} ")?;
        }
        write!(f, "{}", self.call)?;
        if let Some(t) = self.t {
            write!(f, " at t = {t} s")?;
        }
        write!(f, ": {}", self.status)?;
        for m in &self.messages {
            write!(f, "\n  {m}")?;
        }
        Ok(())
    }
}

impl std::error::Error for RunError {}

/// Result of a completed run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// The §7 measures, from `crane_model::metrics::MetricsRecorder`.
    pub metrics: Metrics,
    /// Settling time (s): from when on |x − p_d| < 2 cm and |θ| < 0.5° hold to the end of the
    /// run (`crane_model::metrics::SettlingTime`); `None` if the last sample is outside.
    pub settling_time: Option<f64>,
    /// Plant steps taken.
    pub steps: u64,
    /// The target p_d the errors refer to.
    pub target: f64,
    /// Whether the control law has a disturbance observer (DOBC, `law` 1): EDC and PSCDC
    /// have none, so their φ̃max means nothing.
    pub observer: bool,
}

/// The loaded controller and plant FMUs, with the value references the loop uses.
#[derive(Debug)]
pub struct Master {
    controller: Fmu,
    plant: Fmu,
    plant_out: [u32; 6],
    ctrl_in: [u32; 5],
    ctrl_out: [u32; 3],
    plant_in: [u32; 1],
    /// Start value of the controller's p_d input, the target when a run does not set it.
    target_start: f64,
}

fn status(e: Fmi2Error) -> String {
    format!("returned fmi2{e}")
}

impl Master {
    /// Checks that the two FMUs have the variables the loop couples.
    pub fn new(controller: Fmu, plant: Fmu) -> anyhow::Result<Master> {
        Ok(Master {
            plant_out: plant.real_vrs(["x", "x_dot", "theta", "theta_dot", "d", "phi_d"])?,
            ctrl_in: controller.real_vrs(["x", "x_dot", "theta", "theta_dot", "p_d"])?,
            ctrl_out: controller.real_vrs(["F", "phi_d_hat", "d_hat"])?,
            plant_in: plant.real_vrs(["F"])?,
            target_start: controller
                .require("p_d")?
                .start
                .ok_or_else(|| anyhow::anyhow!("the controller's p_d input has no start value"))?,
            controller,
            plant,
        })
    }

    /// Loads both FMUs from their paths.
    pub fn load(controller: &std::path::Path, plant: &std::path::Path) -> anyhow::Result<Master> {
        Master::new(Fmu::load(controller)?, Fmu::load(plant)?)
    }

    /// The controller FMU.
    pub fn controller(&self) -> &Fmu {
        &self.controller
    }

    /// The plant FMU.
    pub fn plant(&self) -> &Fmu {
        &self.plant
    }

    /// Checks every name and value of `cfg` against the model descriptions, so a sweep
    /// refuses a typo before it starts instead of failing every run.
    pub fn check(&self, cfg: &Config) -> Result<(), String> {
        cfg.steps()?;
        for (fmu, list) in [
            (&self.controller, &cfg.controller),
            (&self.plant, &cfg.plant),
        ] {
            for (name, value) in list {
                let v = fmu.require(name).map_err(|e| e.to_string())?;
                if !matches!(v.causality.as_str(), "parameter" | "input") {
                    return Err(format!(
                        "{}.{name} is {} (only parameters and inputs can be set)",
                        fmu.model_identifier(),
                        v.causality
                    ));
                }
                let ok = matches!(
                    (v.ty, value),
                    (crate::fmu::VarType::Real, Value::Real(_))
                        | (crate::fmu::VarType::Integer, Value::Integer(_))
                        | (crate::fmu::VarType::Boolean, Value::Boolean(_))
                );
                if !ok {
                    return Err(format!(
                        "{}.{name} is {:?}, the value {value} is not",
                        fmu.model_identifier(),
                        v.ty
                    ));
                }
            }
        }
        Ok(())
    }

    /// Runs one closed loop; `on_row` sees every communication point. Instance names carry
    /// `tag` so that logged messages say which run they belong to.
    pub fn run(
        &self,
        cfg: &Config,
        tag: &str,
        mut on_row: impl FnMut(&Row),
    ) -> Result<Outcome, RunError> {
        capture::clear();
        let result = self.run_inner(cfg, tag, &mut on_row);
        result.map_err(|mut e| {
            e.messages = capture::take();
            e
        })
    }

    fn run_inner(
        &self,
        cfg: &Config,
        tag: &str,
        on_row: &mut dyn FnMut(&Row),
    ) -> Result<Outcome, RunError> {
        self.check(cfg).map_err(RunError::setup)?;
        let n = cfg.steps().map_err(RunError::setup)?;
        let (h, t_end) = (cfg.h, cfg.t_end);
        let init_err = |side: Side, call: &str| {
            let call = call.to_owned();
            move |e: Fmi2Error| RunError {
                side: Some(side),
                call,
                t: None,
                status: status(e),
                messages: Vec::new(),
            }
        };
        let inst_err = |side: Side| {
            move |e: anyhow::Error| RunError {
                side: Some(side),
                call: "fmi2Instantiate".into(),
                t: None,
                status: format!("{e:#}"),
                messages: Vec::new(),
            }
        };
        let mut plant = self
            .plant
            .instantiate(&format!("plant{tag}"))
            .map_err(inst_err(Side::Plant))?;
        let mut ctrl = self
            .controller
            .instantiate(&format!("controller{tag}"))
            .map_err(inst_err(Side::Controller))?;

        // Plant: parameters in Initialization Mode, stop time t_end.
        plant
            .setup_experiment(None, 0.0, Some(t_end))
            .map_err(init_err(Side::Plant, "fmi2SetupExperiment"))?;
        plant
            .enter_initialization_mode()
            .map_err(init_err(Side::Plant, "fmi2EnterInitializationMode"))?;
        set_all(&mut plant, &self.plant, &cfg.plant, Side::Plant)?;
        plant
            .exit_initialization_mode()
            .map_err(init_err(Side::Plant, "fmi2ExitInitializationMode"))?;
        let mut y = [0.0f64; 6];
        plant
            .get_real(&self.plant_out, &mut y)
            .map_err(init_err(Side::Plant, "fmi2GetReal"))?;

        // Controller: parameters and the plant's initial outputs as inputs; no stop time,
        // because it is stepped once more at t_end.
        ctrl.setup_experiment(None, 0.0, None)
            .map_err(init_err(Side::Controller, "fmi2SetupExperiment"))?;
        ctrl.enter_initialization_mode()
            .map_err(init_err(Side::Controller, "fmi2EnterInitializationMode"))?;
        set_all(
            &mut ctrl,
            &self.controller,
            &cfg.controller,
            Side::Controller,
        )?;
        let target = match cfg.controller.iter().rev().find(|(n, _)| n == "p_d") {
            Some((_, v)) => v.as_f64(),
            None => self.target_start,
        };
        let mut u = [y[0], y[1], y[2], y[3], target];
        ctrl.set_real(&self.ctrl_in, &u)
            .map_err(init_err(Side::Controller, "fmi2SetReal"))?;
        ctrl.exit_initialization_mode()
            .map_err(init_err(Side::Controller, "fmi2ExitInitializationMode"))?;

        let mut recorder =
            MetricsRecorder::with_settings(target, MetricsRecorder::DEFAULT_BAND, cfg.settle_from);
        let mut settling = SettlingTime::new(target);
        let mut c = [0.0f64; 3];
        let step_err = |side: Side, call: &'static str, t: f64| {
            move |e: Fmi2Error| RunError {
                side: Some(side),
                call: call.into(),
                t: Some(t),
                status: status(e),
                messages: Vec::new(),
            }
        };
        // With t_end/h whole (the usual case) every step is h and t_k = k·h exactly as in
        // cosim.py; otherwise the last plant step is shortened to end on t_end.
        let whole = (n as f64 * h - t_end).abs() <= 1e-9 * t_end.max(1.0);
        for k in 0..=n {
            let t = if k == n && !whole {
                t_end
            } else {
                k as f64 * h
            };
            let hk = if k + 1 == n && !whole { t_end - t } else { h };
            if k > 0 {
                plant.get_real(&self.plant_out, &mut y).map_err(step_err(
                    Side::Plant,
                    "fmi2GetReal",
                    t,
                ))?;
            }
            u[..4].copy_from_slice(&y[..4]);
            ctrl.set_real(&self.ctrl_in, &u).map_err(step_err(
                Side::Controller,
                "fmi2SetReal",
                t,
            ))?;
            ctrl.do_step(t, hk, true)
                .map_err(step_err(Side::Controller, "fmi2DoStep", t))?;
            ctrl.get_real(&self.ctrl_out, &mut c).map_err(step_err(
                Side::Controller,
                "fmi2GetReal",
                t,
            ))?;
            let row = Row {
                t,
                x: y[0],
                x_dot: y[1],
                theta: y[2],
                theta_dot: y[3],
                force: c[0],
                phi_d_hat: c[1],
                phi_d: y[5],
                d: y[4],
                d_hat: c[2],
            };
            let sample = row.sample();
            recorder.record(&sample);
            settling.record(&sample);
            on_row(&row);
            if k < n {
                plant.set_real(&self.plant_in, &c[..1]).map_err(step_err(
                    Side::Plant,
                    "fmi2SetReal",
                    t,
                ))?;
                plant
                    .do_step(t, hk, true)
                    .map_err(step_err(Side::Plant, "fmi2DoStep", t))?;
            }
        }
        ctrl.terminate()
            .map_err(init_err(Side::Controller, "fmi2Terminate"))?;
        plant
            .terminate()
            .map_err(init_err(Side::Plant, "fmi2Terminate"))?;
        let law = match cfg.controller.iter().rev().find(|(n, _)| n == "law") {
            Some((_, v)) => Some(v.as_f64()),
            None => self.controller.var("law").and_then(|v| v.start),
        };
        Ok(Outcome {
            metrics: recorder.metrics(),
            settling_time: settling.time(),
            steps: n,
            target,
            observer: law.is_none_or(|l| l == 1.0),
        })
    }
}

fn set_all(
    inst: &mut InstanceCS,
    fmu: &Fmu,
    values: &[(String, Value)],
    side: Side,
) -> Result<(), RunError> {
    for (name, value) in values {
        let var = fmu
            .require(name)
            .map_err(|e| RunError::setup(e.to_string()))?;
        set_value(inst, var, *value).map_err(|e| RunError {
            side: Some(side),
            call: format!("setting {name} = {value}"),
            t: None,
            status: format!("returned fmi2{e}"),
            messages: Vec::new(),
        })?;
    }
    Ok(())
}
