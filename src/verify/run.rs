//! Running one experiment through Co-Simulation or Model Exchange and recording the reference
//! signals at every communication point.
//!
//! The convention of both is the Co-Simulation one: the value recorded at communication point
//! t is what the FMU reports after the step that ends at t. In Model Exchange that is the value
//! before the events at t are handled (a sampled controller updates its output at the start of
//! the next step); a jump of a stimulus at t belongs to the next step as well.

use anyhow::{Result, anyhow, bail};
use crane_model::integrator::Dopri5;
use fmi::EventFlags;

use super::material::Experiment;
use super::table::{Side, Table, same_instant};
use crate::fmu::{Fmu, Interface, Value, VarInfo, VarType};
use crate::instance::{CallError, Instance, MeInstance};

/// The most continuous states the Model Exchange solver is compiled for.
pub const MAX_STATES: usize = 32;
/// Event iterations allowed at one instant before the run is stopped.
pub const MAX_EVENT_ITERATIONS: usize = 100;
/// The solver tolerance of a Model Exchange run when the experiment states none.
pub const DEFAULT_TOLERANCE: f64 = 1e-6;

/// What a run recorded.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    /// Communication points.
    pub time: Vec<f64>,
    /// One column per reference signal.
    pub columns: Vec<Vec<f64>>,
    /// Why the run stopped before the stop time.
    pub failure: Option<String>,
}

/// The variables a run sets and reads.
struct Ports {
    input_vrs: Vec<u32>,
    input_values: Vec<f64>,
    output_vrs: Vec<u32>,
    output_values: Vec<f64>,
}

impl Ports {
    fn of(fmu: &Fmu, exp: &Experiment) -> Result<Ports> {
        let real = |name: &str, what: &str, input: bool| -> Result<u32> {
            let v = fmu.var(name).ok_or_else(|| {
                anyhow!(
                    "experiment {}: {what} `{name}` is not a variable of {}",
                    exp.name,
                    fmu.model_identifier()
                )
            })?;
            if v.ty != VarType::Real {
                bail!(
                    "experiment {}: {what} `{name}` is not a Real variable; verify reads and sets Real (Float64) signals only",
                    exp.name
                );
            }
            if input && v.causality != "input" {
                bail!(
                    "experiment {}: stimulus `{name}` has causality {}; only inputs can be driven by stimuli",
                    exp.name,
                    v.causality
                );
            }
            Ok(v.vr)
        };
        let input_vrs = match &exp.stimuli {
            Some(s) => s
                .names
                .iter()
                .map(|n| real(n, "stimulus", true))
                .collect::<Result<_>>()?,
            None => Vec::new(),
        };
        let output_vrs: Vec<u32> = exp
            .references
            .names
            .iter()
            .map(|n| real(n, "reference signal", false))
            .collect::<Result<_>>()?;
        Ok(Ports {
            input_values: vec![0.0; input_vrs.len()],
            output_values: vec![0.0; output_vrs.len()],
            input_vrs,
            output_vrs,
        })
    }

    fn read_inputs(&mut self, stimuli: Option<&Table>, t: f64, side: Side) {
        if let Some(s) = stimuli {
            for (c, v) in self.input_values.iter_mut().enumerate() {
                *v = s.value(c, t, side);
            }
        }
    }
}

/// One value of an experiment's parameter set or of the user's `--set`, typed after its
/// variable.
struct Setting {
    name: String,
    var: VarInfo,
    value: Value,
}

/// Sets every setting through `set` (the instance's typed setter), in order.
fn apply(
    settings: &[Setting],
    mut set: impl FnMut(&VarInfo, Value) -> Result<(), String>,
) -> Result<()> {
    for s in settings {
        set(&s.var, s.value).map_err(|e| anyhow!("setting {} = {}: {e}", s.name, s.value))?;
    }
    Ok(())
}

/// The parameter set and the user's settings, typed after each variable.
fn settings(fmu: &Fmu, exp: &Experiment, set: &[(String, String)]) -> Result<Vec<Setting>> {
    let mut out = Vec::new();
    let given = exp
        .parameters
        .iter()
        .map(|p| (p.name.as_str(), p.text.as_str(), "its parameter set"))
        .chain(set.iter().map(|(n, v)| (n.as_str(), v.as_str(), "--set")));
    for (name, text, from) in given {
        let var = fmu
            .require(name)
            .map_err(|e| anyhow!("experiment {} ({from}): {e}", exp.name))?;
        let value = Value::parse(var.ty, text)
            .map_err(|e| anyhow!("experiment {} ({from}): {name} = {text}: {e}", exp.name))?;
        out.push(Setting {
            name: name.to_owned(),
            var: var.clone(),
            value,
        });
    }
    Ok(out)
}

impl Recording {
    fn new(n: usize) -> Recording {
        Recording {
            columns: vec![Vec::new(); n],
            ..Recording::default()
        }
    }

    fn push(&mut self, t: f64, values: &[f64]) {
        self.time.push(t);
        for (c, v) in self.columns.iter_mut().zip(values) {
            c.push(*v);
        }
    }
}

fn failed(call: CallError, t: f64) -> String {
    format!("{} at t = {t} s {}", call.call, call.status)
}

/// Runs `exp` on `fmu` through its interface; `set` overrides the parameter set.
pub fn run(fmu: &Fmu, exp: &Experiment, set: &[(String, String)]) -> Result<Recording> {
    let settings = settings(fmu, exp, set)?;
    let ports = Ports::of(fmu, exp)?;
    // what the FMU logs during this run goes with its failure, if it fails
    crate::capture::clear();
    let mut rec = match fmu.interface() {
        Interface::Cs => run_cs(fmu, exp, &settings, ports),
        Interface::Me => {
            let shape = fmu.shape();
            if shape.event_indicators > 0 {
                bail!(
                    "{} cannot be verified in Model Exchange: it declares {} event indicators (state events), which verify does not locate; only time events and completed-step events are handled (run it with --interface cs)",
                    fmu.model_identifier(),
                    shape.event_indicators
                );
            }
            if shape.states > MAX_STATES {
                bail!(
                    "{} has {} continuous states; verify's Model Exchange solver handles up to {MAX_STATES}",
                    fmu.model_identifier(),
                    shape.states
                );
            }
            run_me(fmu, exp, &settings, ports)
        }
    }?;
    let logged = crate::capture::take();
    if let Some(f) = &mut rec.failure
        && !logged.is_empty()
    {
        f.push_str(&format!("; the FMU logged: {}", logged.join(" | ")));
    }
    Ok(rec)
}

fn run_cs(
    fmu: &Fmu,
    exp: &Experiment,
    settings: &[Setting],
    mut ports: Ports,
) -> Result<Recording> {
    let mut inst: Instance = fmu.instantiate(&format!("verify-{}", exp.name))?;
    let stimuli = exp.stimuli.as_ref();
    let mut rec = Recording::new(ports.output_vrs.len());
    apply(settings, |var, value| inst.set_value(var, value))?;
    let mut t = exp.start;
    ports.read_inputs(stimuli, t, Side::Right);
    let setup = (|| {
        inst.set_real(&ports.input_vrs, &ports.input_values)?;
        inst.enter_initialization_at(exp.tolerance, exp.start, Some(exp.stop))?;
        inst.exit_initialization()?;
        inst.get_real(&ports.output_vrs, &mut ports.output_values)
    })();
    if let Err(e) = setup {
        rec.failure = Some(failed(e, t));
        return Ok(rec);
    }
    rec.push(t, &ports.output_values);
    let variable = fmu.shape().variable_step;
    let mut k: u64 = 0;
    while t < exp.stop && !same_instant(t, exp.stop) {
        let grid = exp.start + (k + 1) as f64 * exp.step;
        let mut next = if same_instant(grid, exp.stop) {
            exp.stop
        } else {
            grid
        };
        if variable
            && let Some(jump) = stimuli.and_then(|s| s.next_jump_after(t))
            && jump < next
            && !same_instant(jump, next)
        {
            next = jump;
        }
        if next > exp.stop {
            if !variable {
                rec.failure = Some(format!(
                    "the stop time {} is not a multiple of the step {} and the FMU cannot vary its step",
                    exp.stop, exp.step
                ));
                break;
            }
            next = exp.stop;
        }
        ports.read_inputs(stimuli, t, Side::Right);
        let stepped = (|| {
            inst.set_real(&ports.input_vrs, &ports.input_values)?;
            inst.do_step(t, next - t)?;
            inst.get_real(&ports.output_vrs, &mut ports.output_values)
        })();
        if let Err(e) = stepped {
            rec.failure = Some(failed(e, t));
            break;
        }
        if same_instant(next, grid) {
            k += 1;
        }
        t = next;
        rec.push(t, &ports.output_values);
    }
    // after an error the instance may only be freed (or reset): fmi2Terminate would be an
    // illegal call
    if rec.failure.is_none() {
        let _ = inst.terminate();
    }
    Ok(rec)
}

/// The event iteration at the current instant: fmi2NewDiscreteStates / fmi3UpdateDiscreteStates
/// until no further one is needed; returns the next time event and whether the FMU asked to
/// terminate.
fn event_iteration(inst: &mut MeInstance, t: f64) -> Result<(Option<f64>, bool), String> {
    let mut flags = EventFlags::default();
    for _ in 0..MAX_EVENT_ITERATIONS {
        flags.reset();
        inst.update_discrete_states(&mut flags)
            .map_err(|e| failed(e, t))?;
        if flags.terminate_simulation {
            return Ok((None, true));
        }
        if !flags.discrete_states_need_update {
            return Ok((flags.next_event_time, false));
        }
    }
    Err(format!(
        "the event iteration at t = {t} s did not converge in {MAX_EVENT_ITERATIONS} iterations"
    ))
}

fn run_me(fmu: &Fmu, exp: &Experiment, settings: &[Setting], ports: Ports) -> Result<Recording> {
    macro_rules! dispatch {
        ($($n:literal)*) => {
            match fmu.shape().states {
                $($n => run_me_n::<$n>(fmu, exp, settings, ports),)*
                n => bail!("{n} continuous states: more than {MAX_STATES}"),
            }
        };
    }
    dispatch!(0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32)
}

fn run_me_n<const N: usize>(
    fmu: &Fmu,
    exp: &Experiment,
    settings: &[Setting],
    mut ports: Ports,
) -> Result<Recording> {
    let mut inst = fmu.instantiate_me(&format!("verify-{}", exp.name))?;
    let stimuli = exp.stimuli.as_ref();
    let mut rec = Recording::new(ports.output_vrs.len());
    apply(settings, |var, value| inst.set_value(var, value))?;
    let tol = exp.tolerance.unwrap_or(DEFAULT_TOLERANCE);
    let mut solver = Dopri5::new(tol, tol);
    let completed_needed = fmu.shape().completed_step_needed;
    let mut t = exp.start;
    let mut x = [0.0; N];
    let mut next_event: Option<f64>;
    ports.read_inputs(stimuli, t, Side::Right);
    let setup = (|| -> Result<Option<f64>, String> {
        let at = |e| failed(e, exp.start);
        inst.set_real(&ports.input_vrs, &ports.input_values)
            .map_err(at)?;
        inst.enter_initialization_at(Some(tol), exp.start, Some(exp.stop))
            .map_err(at)?;
        inst.exit_initialization().map_err(at)?;
        let (next, terminate) = event_iteration(&mut inst, exp.start)?;
        if terminate {
            return Err(format!(
                "the FMU asked to terminate at the start time {}",
                exp.start
            ));
        }
        inst.enter_continuous_time_mode().map_err(at)?;
        if N > 0 {
            inst.get_continuous_states(&mut x).map_err(at)?;
        }
        inst.get_real(&ports.output_vrs, &mut ports.output_values)
            .map_err(at)?;
        Ok(next)
    })();
    match setup {
        Ok(next) => next_event = next,
        Err(e) => {
            rec.failure = Some(e);
            return Ok(rec);
        }
    }
    rec.push(t, &ports.output_values);
    let mut k: u64 = 0;
    'run: while t < exp.stop && !same_instant(t, exp.stop) {
        let grid = exp.start + (k + 1) as f64 * exp.step;
        let point = if same_instant(grid, exp.stop) || grid > exp.stop {
            exp.stop
        } else {
            grid
        };
        while t < point && !same_instant(t, point) {
            // the segment ends at the communication point, a time event or a stimulus jump
            let mut end = point;
            if let Some(te) = next_event
                && te < end
                && !same_instant(te, end)
                && !same_instant(te, t)
                && te > t
            {
                end = te;
            }
            if let Some(tj) = stimuli.and_then(|s| s.next_jump_after(t))
                && tj < end
                && !same_instant(tj, end)
            {
                end = tj;
            }
            if N > 0 {
                let mut call_error: Option<String> = None;
                let seg_start = t;
                let rhs = |tau: f64, y: &[f64; N]| -> [f64; N] {
                    let side = if tau == seg_start {
                        Side::Right
                    } else {
                        Side::Left
                    };
                    ports.read_inputs(stimuli, tau, side);
                    let mut dx = [0.0; N];
                    let r = inst
                        .set_time(tau)
                        .and_then(|_| inst.set_real(&ports.input_vrs, &ports.input_values))
                        .and_then(|_| inst.set_continuous_states(y))
                        .and_then(|_| inst.get_derivatives(&mut dx));
                    match r {
                        Ok(()) => dx,
                        // fmi2Discard / fmi3Discard: the trial point is refused; a smaller step
                        Err(e) if e.status.contains("Discard") => [f64::NAN; N],
                        Err(e) => {
                            call_error.get_or_insert_with(|| failed(e, tau));
                            [f64::NAN; N]
                        }
                    }
                };
                match solver.integrate(rhs, t, x, end) {
                    Ok(y) => x = y,
                    Err(e) => {
                        rec.failure = Some(call_error.unwrap_or_else(|| {
                            format!("the Model Exchange solver stopped between t = {t} s and {end} s: {e}")
                        }));
                        break 'run;
                    }
                }
            }
            t = if same_instant(end, point) { point } else { end };
            ports.read_inputs(stimuli, t, Side::Left);
            let settled = (|| -> Result<bool, CallError> {
                inst.set_time(t)?;
                inst.set_real(&ports.input_vrs, &ports.input_values)?;
                if N > 0 {
                    inst.set_continuous_states(&x)?;
                }
                let mut step_event = false;
                if completed_needed {
                    let (event, terminate) = inst.completed_integrator_step()?;
                    if terminate {
                        return Ok(true);
                    }
                    step_event = event;
                }
                if t == point {
                    inst.get_real(&ports.output_vrs, &mut ports.output_values)?;
                }
                Ok(step_event)
            })();
            let step_event = match settled {
                Ok(e) => e,
                Err(e) => {
                    rec.failure = Some(failed(e, t));
                    break 'run;
                }
            };
            if t == point {
                rec.push(t, &ports.output_values);
            }
            let time_event = next_event.is_some_and(|te| same_instant(te, t) || te < t);
            let jump = stimuli.is_some_and(|s| s.jumps_at(t));
            if time_event || jump || step_event {
                ports.read_inputs(stimuli, t, Side::Right);
                let handled = (|| -> Result<(Option<f64>, bool), String> {
                    let at = |e| failed(e, t);
                    inst.enter_event_mode().map_err(at)?;
                    inst.set_real(&ports.input_vrs, &ports.input_values)
                        .map_err(at)?;
                    let (next, terminate) = event_iteration(&mut inst, t)?;
                    if terminate {
                        return Ok((next, true));
                    }
                    inst.enter_continuous_time_mode().map_err(at)?;
                    if N > 0 {
                        inst.get_continuous_states(&mut x).map_err(at)?;
                    }
                    Ok((next, false))
                })();
                match handled {
                    Ok((_, true)) => {
                        rec.failure = Some(format!("the FMU asked to terminate at t = {t} s"));
                        break 'run;
                    }
                    Ok((next, false)) => next_event = next,
                    Err(e) => {
                        rec.failure = Some(e);
                        break 'run;
                    }
                }
                solver.reset_step_memory();
            }
        }
        if same_instant(point, grid) {
            k += 1;
        }
    }
    // after an error the instance may only be freed (or reset): fmi2Terminate would be an
    // illegal call
    if rec.failure.is_none() {
        let _ = inst.terminate();
    }
    Ok(rec)
}
