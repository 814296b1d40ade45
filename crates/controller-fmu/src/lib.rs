//! CraneController: the sampled-data DOBC anti-sway controller of Wu, Xu & He (2020) as an
//! FMI 2.0 FMU for Co-Simulation and Model Exchange, with the EDC and PSCDC comparison laws
//! selectable by `law`.
//!
//! Co-Simulation: one `fmi2DoStep(t_k, h)` samples the inputs once, outputs the force F_k
//! computed from them (held by the master over the step) and advances the observer and
//! integral states over h, by the implicit consistent scheme (`discretization = 2`, the
//! default) or by explicit Euler (`discretization = 1`), both specified in
//! `docs/controller.md` §5. The step size is the sample period: any h > 0 is accepted; a step
//! that differs from `sample_period` is logged once per instance, with fmi2Warning (the
//! instance's logger keeps the flag, outside the FMU state; `fmi2Reset` clears it).
//!
//! Model Exchange: no continuous states; time events at t_k = startTime + k·sample_period. At
//! each, `fmi2NewDiscreteStates` makes exactly the update one `fmi2DoStep(t_k, sample_period)`
//! makes (the same `Controller::step`), once: the next k is part of the FMU state, so Event
//! Mode entered at other instants and repeated calls at one instant change nothing.

use crane_model::controller::{
    ControlOutput, Controller, ControllerParams, ControllerState, Discretization, ExponentRule,
    Law, Measurement,
};
use fmi_export::{Call, Clock, EventUpdate, Logger, Model, ModelInfo, Reject, Variables};
use serde::{Deserialize, Serialize};

/// The variable table generated from `modelDescription/CraneController.xml`.
pub mod md {
    include!(concat!(env!("OUT_DIR"), "/model_description.rs"));
}

/// The model behind the FMU: the validated law (fixed after initialization) and its states.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CraneController {
    controller: Option<Controller>,
    state: ControllerState,
    /// Model Exchange only: the sample times are `start + k·period`, `next_sample` the next k.
    sampling: Option<Sampling>,
    /// Test-only mutant (mutant-late-force): the F computed by the previous sample.
    #[cfg(feature = "mutant-late-force")]
    previous_force: Option<f64>,
}

/// The outputs of a sample as this build reports them: in the late-force mutant F is the
/// previous sample's (a macro, so that it borrows only the field, not the whole model).
macro_rules! reported {
    ($model:ident, $out:expr) => {{
        #[cfg(feature = "mutant-late-force")]
        let out = {
            let out = $out;
            let late = $model
                .previous_force
                .replace(out.force)
                .unwrap_or(out.force);
            ControlOutput { force: late, ..out }
        };
        #[cfg(not(feature = "mutant-late-force"))]
        let out = $out;
        out
    }};
}

/// The sample clock of a Model Exchange instance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Sampling {
    start: f64,
    period: f64,
    next_sample: u64,
}

impl Sampling {
    fn time(&self, k: u64) -> f64 {
        self.start + k as f64 * self.period
    }

    /// The first k whose sample time is after `t` (within the clock tolerance, so that an
    /// importer's rounding of t_k does not count as being before it); `None` where sample times
    /// are no longer apart by more than that tolerance.
    fn first_after(&self, t: f64) -> Option<u64> {
        let target = t + Clock::tolerance(t);
        let k = ((target - self.start) / self.period).floor().max(0.0);
        // Beyond 2^52 samples the sample times are no longer distinct doubles (NaN: none).
        let distinct = k < 4.5e15;
        if !distinct {
            return None;
        }
        // floor() may land one or two samples early after rounding; look a few further.
        (k as u64..k as u64 + 4).find(|&k| self.time(k) > target)
    }

    fn check(&self) -> Result<(), String> {
        let ok = self.start.is_finite()
            && self.period.is_finite()
            && self.period > 0.0
            && self.start + self.period > self.start
            && self.time(self.next_sample).is_finite();
        if ok {
            Ok(())
        } else {
            Err(format!("sample clock {self:?} is not valid"))
        }
    }
}

/// The law's parameters from the FMU's, refused (and logged) where they break the law's own
/// conditions; the layer has refused any outside the XML's ranges before.
fn validated(vars: &Variables, log: &mut Logger) -> Result<Controller, Reject> {
    let p = md::Parameters::read(vars);
    let invalid = |log: &mut Logger, e: &dyn std::fmt::Display| {
        log.error(format_args!("invalid parameter: {e}"))
    };
    let selectors = (
        Law::try_from(p.law),
        ExponentRule::try_from(p.exponent_rule),
        Discretization::try_from(p.discretization),
    );
    let (law, exponent_rule, discretization) = match selectors {
        (Ok(l), Ok(r), Ok(d)) => (l, r, d),
        (Err(e), _, _) | (_, Err(e), _) | (_, _, Err(e)) => return Err(invalid(log, &e)),
    };
    // Test-only mutants (features mutant-*): one wrong parameter each.
    let exponent_rule = if cfg!(feature = "mutant-theory-rule") {
        ExponentRule::Theory
    } else {
        exponent_rule
    };
    let mutated = |v: f64, on: bool| if on { v * 1.1 } else { v };
    Controller::new(ControllerParams {
        law,
        exponent_rule,
        discretization,
        force_limit: p.force_limit,
        soft_start_time: p.soft_start_time,
        trolley_mass: p.M,
        payload_mass: p.m,
        cable_length: p.l,
        gravity: p.g,
        kappa: mutated(p.kappa, cfg!(feature = "mutant-kappa")),
        k1: mutated(p.k1, cfg!(feature = "mutant-k1")),
        k2: p.k2,
        k3: p.k3,
        k4: p.k4,
        alpha: p.alpha,
        rho_d: p.rho_d,
        k_d: p.k_d,
        c1d: p.c1d,
        c2d: p.c2d,
        a1d: p.a1d,
        a2d: p.a2d,
        edc_kp: p.edc_kp,
        edc_kd: p.edc_kd,
        edc_ke: p.edc_kE,
        edc_lambda: p.edc_lambda,
        pscdc_kp: p.pscdc_kp,
        pscdc_kd: p.pscdc_kd,
        theta_limit: p.theta_limit,
    })
    .map_err(|e| invalid(log, &e))
}

/// The validated law, with the outputs at the start state written to `vars`; a failure is
/// logged under `call`.
fn initialized(vars: &mut Variables, log: &mut Logger, call: &str) -> Result<Controller, Reject> {
    let controller = validated(vars, log)?;
    let out = controller
        .output(&ControllerState::default(), &measurement(vars))
        .map_err(|e| log.error(format_args!("{call}: {e}")))?;
    write_outputs(vars, &out);
    Ok(controller)
}

fn measurement(vars: &Variables) -> Measurement {
    let u = md::Inputs::read(vars);
    Measurement {
        x: u.x,
        x_dot: u.x_dot,
        theta: u.theta,
        theta_dot: u.theta_dot,
        p_d: u.p_d,
    }
}

fn write_outputs(vars: &mut Variables, out: &ControlOutput) {
    let outputs = md::Outputs {
        F: out.force,
        phi_d_hat: out.phi_d_hat,
        d_hat: out.d_hat,
    };
    outputs.write(vars);
    md::Locals { w: out.w, e: out.e }.write(vars);
}

impl Model for CraneController {
    /// 2: the implicit scheme's and the soft start's memories and the Model Exchange sample
    /// clock joined the state.
    const STATE_VERSION: u32 = 2;

    fn info() -> &'static ModelInfo {
        &md::MODEL_INFO
    }

    fn new() -> Self {
        CraneController {
            controller: None,
            state: ControllerState::default(),
            sampling: None,
            #[cfg(feature = "mutant-late-force")]
            previous_force: None,
        }
    }

    fn calculate_outputs(
        &self,
        vars: &mut Variables,
        _t: f64,
        log: &mut Logger,
    ) -> Result<(), Reject> {
        initialized(vars, log, "initial output").map(|_| ())
    }

    fn exit_initialization(
        &mut self,
        vars: &mut Variables,
        _t: f64,
        log: &mut Logger,
    ) -> Result<(), Reject> {
        let call = log.api(Call::ExitInitializationMode);
        let controller = initialized(vars, log, call)?;
        let p = controller.params();
        let a = controller.exponents();
        log.event(format_args!(
            "law {:?}, exponent_rule {:?} (mu exponents a1..a4 = {:.4}, {:.4}, {:.4}, {:.4}; Hurwitz margin of the k1..k4 polynomial {:.4} 1/s), discretization {:?}, force_limit {} N (0 = off), soft_start_time {} s (0 = off), M {} kg, m {} kg, l {} m, g {} m/s2",
            p.law, p.exponent_rule, a[0], a[1], a[2], a[3],
            crane_model::controller::hurwitz_margin(p.k1, p.k2, p.k3, p.k4), p.discretization,
            p.force_limit, p.soft_start_time, p.trolley_mass, p.payload_mass, p.cable_length, p.gravity
        ));
        self.controller = Some(controller);
        self.state = ControllerState::default();
        Ok(())
    }

    fn exit_initialization_me(
        &mut self,
        vars: &mut Variables,
        t: f64,
        log: &mut Logger,
    ) -> Result<(), Reject> {
        let sampling = Sampling {
            start: t,
            period: md::Parameters::read(vars).sample_period,
            next_sample: 0,
        };
        if let Err(why) = sampling.check() {
            return Err(log.error(format_args!(
                "invalid parameter: sample_period = {} must be finite, > 0 and advance time from startTime {t} s ({why})",
                sampling.period
            )));
        }
        self.exit_initialization(vars, t, log)?;
        self.sampling = Some(sampling);
        Ok(())
    }

    fn check_restored(&self) -> Result<(), String> {
        self.sampling.as_ref().map_or(Ok(()), Sampling::check)
    }

    fn update_discrete_states(
        &mut self,
        vars: &mut Variables,
        t: f64,
        log: &mut Logger,
    ) -> Result<EventUpdate, Reject> {
        // fmi2NewDiscreteStates or fmi3UpdateDiscreteStates, as the importer called it
        let call = log.api(Call::NewDiscreteStates);
        let (Some(controller), Some(sampling)) = (&self.controller, self.sampling) else {
            return Err(log.error(format_args!("{call}: the controller was not initialized")));
        };
        let Some(after) = sampling.first_after(t) else {
            return Err(log.error(format_args!(
                "{call}: at t = {t:?} s the sample times startTime {} s + k {} s are no longer apart in double precision",
                sampling.start, sampling.period
            )));
        };
        let due = sampling.time(sampling.next_sample);
        if t + Clock::tolerance(due) >= due {
            // The sample t_k: exactly one fmi2DoStep(t_k, sample_period).
            let out = controller
                .step(&mut self.state, &measurement(vars), sampling.period)
                .map_err(|e| {
                    log.error(format_args!(
                        "{call} at sample {} (t = {t} s): {e}; nothing was changed",
                        sampling.next_sample
                    ))
                })?;
            let out = reported!(self, out);
            write_outputs(vars, &out);
            let next = after.max(sampling.next_sample + 1);
            if next > sampling.next_sample + 1 {
                log.warning(format_args!(
                    "{call} at t = {t} s: samples {}..{} were passed without an event; the controller samples once now",
                    sampling.next_sample + 1,
                    next - 1
                ));
            }
            self.sampling = Some(Sampling {
                next_sample: next,
                ..sampling
            });
        }
        let next = self.sampling.map(|s| s.time(s.next_sample));
        Ok(EventUpdate {
            next_event_time: next,
            states_changed: false,
        })
    }

    fn do_step(
        &mut self,
        vars: &mut Variables,
        t: f64,
        h: f64,
        log: &mut Logger,
    ) -> Result<(), Reject> {
        let call = log.api(Call::DoStep);
        let Some(controller) = &self.controller else {
            return Err(log.error(format_args!("{call}: the controller was not initialized")));
        };
        let out = controller
            .step(&mut self.state, &measurement(vars), h)
            .map_err(|e| {
                log.error(format_args!(
                    "{call} at t = {t} s: {e}; nothing was changed"
                ))
            })?;
        let out = reported!(self, out);
        write_outputs(vars, &out);
        let period = md::Parameters::read(vars).sample_period;
        if (h - period).abs() > 1e-9 * h.max(period) {
            let p = controller.params();
            let (observer, euler) = match (p.law, p.discretization) {
                (Law::Dobc, Discretization::Explicit) => (
                    "the observer and the integral of mu",
                    "; with discretization = 1 (explicit Euler) a long step can make the observer diverge",
                ),
                (Law::Dobc, _) => ("the observer and the integral of mu", ""),
                _ => ("the law's integral state", ""),
            };
            log.warning_once(
                WARN_STEP_IS_NOT_THE_SAMPLE_PERIOD,
                format_args!(
                    "{call} at t = {t} s: the communication step h = {h} s differs from sample_period = {period} s. In Co-Simulation this controller samples its inputs once per communication step and holds F over it, so it runs with a sample period of {h} s: {observer} advance over each whole step on that one sample of the measurements, and the estimate phi_d_hat lags the disturbance by up to a step{euler}. Set sample_period to the communication step to confirm the period; this is logged once per instance"
                ),
            );
        }
        Ok(())
    }
}

/// The [`Logger::warning_once`] key of "a communication step differs from sample_period".
const WARN_STEP_IS_NOT_THE_SAMPLE_PERIOD: u32 = 0;

fmi_export::export_fmi2!(crate::CraneController);
fmi_export::export_fmi3!(crate::CraneController);
