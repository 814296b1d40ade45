//! The controller in Model Exchange against itself in Co-Simulation, through the FMI functions:
//! at each own sample time t_k = startTime + k·sample_period, fmi2NewDiscreteStates must make
//! exactly the update of one fmi2DoStep(t_k, sample_period) on the same inputs (bit for bit),
//! and extra Event Mode entries, repeated fmi2NewDiscreteStates and inputs set between events
//! must change nothing.

mod common;

use common::{Ctrl, INPUTS, OUTPUTS, published};
use crane_controller_fmu::md::vr;
use fmi_export::types::*;
use fmi_export::{Call, State};
use fmi_export_testkit::hardening::model_bytes;

const START: f64 = 0.25;
const N: usize = 3000;

/// [`common::measured`] at sample k.
fn measured(k: usize, period: f64) -> [f64; 5] {
    common::measured(k as f64 * period)
}

fn init(c: &Ctrl, period: f64) {
    assert_eq!(c.setup(START, None), Fmi2Status::Ok);
    assert_eq!(c.enter_init(), Fmi2Status::Ok);
    published(c);
    assert_eq!(
        c.set_reals(&[vr::sample_period.0], &[period]),
        Fmi2Status::Ok
    );
    assert_eq!(c.set_reals(&INPUTS, &measured(0, period)), Fmi2Status::Ok);
    assert_eq!(c.exit_init(), Fmi2Status::Ok, "{:?}", c.log.take());
}

fn outputs(c: &Ctrl) -> Vec<u64> {
    let mut y = [0.0; 5];
    assert_eq!(c.get_reals(&OUTPUTS, &mut y), Fmi2Status::Ok);
    y.iter().map(|v| v.to_bits()).collect()
}

/// The CS controller stepped at h = period from START: output bits after each step.
fn co_simulation(period: f64) -> Vec<Vec<u64>> {
    let c = Ctrl::new();
    init(&c, period);
    (0..N)
        .map(|k| {
            let t = START + k as f64 * period;
            assert_eq!(c.set_reals(&INPUTS, &measured(k, period)), Fmi2Status::Ok);
            assert_eq!(c.step(t, period), Fmi2Status::Ok, "{:?}", c.log.take());
            outputs(&c)
        })
        .collect()
}

/// The Co-Simulation reference run ([`co_simulation`]) and a Model Exchange instance initialized
/// for the same sample period.
fn with_reference(period: f64) -> (Vec<Vec<u64>>, Ctrl) {
    let cs = co_simulation(period);
    let c = Ctrl::new_me();
    init(&c, period);
    (cs, c)
}

/// One event at `t`: fmi2SetTime, Event Mode, fmi2NewDiscreteStates `repeat` times; back to
/// Continuous-Time Mode. The next event time it announced.
fn event(c: &Ctrl, t: f64, repeat: usize) -> f64 {
    assert_eq!(c.set_time(t), Fmi2Status::Ok);
    if c.state() == State::ContinuousTimeMode {
        assert_eq!(c.enter_event_mode(), Fmi2Status::Ok);
    }
    let mut next = f64::NAN;
    for _ in 0..repeat {
        let (st, info) = c.new_discrete_states();
        assert_eq!(st, Fmi2Status::Ok, "{:?}", c.log.take());
        assert_eq!(info.new_discrete_states_needed, FMI2_FALSE);
        assert_eq!(info.values_of_continuous_states_changed, FMI2_FALSE);
        assert_eq!(info.next_event_time_defined, FMI2_TRUE);
        next = info.next_event_time;
    }
    assert_eq!(c.enter_continuous_time_mode(), Fmi2Status::Ok);
    next
}

#[test]
fn each_sample_event_is_one_co_simulation_step_bit_for_bit() {
    // (Open loop the explicit observer diverges at 0.01 s on these inputs, as CS does.)
    for period in [1e-3, 2.5e-3] {
        let (cs, c) = with_reference(period);
        let mut t = START;
        for (k, want) in cs.iter().enumerate() {
            // The inputs set before the event are the ones sampled.
            assert_eq!(c.set_reals(&INPUTS, &measured(k, period)), Fmi2Status::Ok);
            let next = event(&c, t, 1);
            assert_eq!(&outputs(&c), want, "period {period}: sample {k} at t = {t}");
            assert_eq!(next, START + (k + 1) as f64 * period, "announced t_(k+1)");
            t = next;
        }
    }
}

#[test]
fn extra_event_mode_entries_and_repeated_updates_change_nothing() {
    let period = 1e-3;
    let (cs, c) = with_reference(period);
    for (k, want) in cs.iter().enumerate() {
        let t = START + k as f64 * period;
        assert_eq!(c.set_reals(&INPUTS, &measured(k, period)), Fmi2Status::Ok);
        // Three fmi2NewDiscreteStates at the sample instant, a second Event Mode entry at the
        // same instant, and one between samples with other inputs set in between.
        event(&c, t, 3);
        event(&c, t, 2);
        let after = outputs(&c);
        assert_eq!(&after, want, "sample {k}");
        let state = c.with_core(model_bytes);
        assert_eq!(
            c.set_reals(&INPUTS, &[9.0, -3.0, 0.5, 1.0, 2.0]),
            Fmi2Status::Ok
        );
        let next = event(&c, t + 0.4 * period, 2);
        let t_next = START + (k + 1) as f64 * period;
        assert_eq!(next, t_next, "an extra event still announces t_(k+1)");
        assert_eq!(outputs(&c), after, "an extra event moved the outputs");
        // Only the inputs and the time differ; the controller's own state did not move.
        assert_eq!(c.set_reals(&INPUTS, &measured(k, period)), Fmi2Status::Ok);
        assert_eq!(c.set_time(t), Fmi2Status::Ok);
        assert!(c.with_core(model_bytes) == state, "sample {k}: state moved");
        // Inputs set in Continuous-Time Mode change nothing until the next sample.
        assert_eq!(
            c.set_reals(&INPUTS, &[3.0, 3.0, 0.3, 0.3, 3.0]),
            Fmi2Status::Ok
        );
        assert_eq!(outputs(&c), after);
    }
}

#[test]
fn the_next_sample_is_part_of_the_fmu_state() {
    let period = 1e-3;
    let (cs, c) = with_reference(period);
    let half = N / 2;
    for k in 0..half {
        assert_eq!(c.set_reals(&INPUTS, &measured(k, period)), Fmi2Status::Ok);
        event(&c, START + k as f64 * period, 1);
    }
    // Serialize in Continuous-Time Mode, restore into a fresh ME instance, continue there.
    let s = c.snapshot();
    let blob = c.serialize(&s);
    c.free_state(s);
    let other = Ctrl::new_me();
    let (st, restored) = other.deserialize(&blob);
    assert_eq!(st, Fmi2Status::Ok);
    let restored = restored.expect("a state");
    assert_eq!(other.restore(&restored), Fmi2Status::Ok);
    other.free_state(restored);
    assert_eq!(other.state(), State::ContinuousTimeMode);
    for (k, want) in cs.iter().enumerate().skip(half) {
        assert_eq!(
            other.set_reals(&INPUTS, &measured(k, period)),
            Fmi2Status::Ok
        );
        event(&other, START + k as f64 * period, 1);
        assert_eq!(&outputs(&other), want, "sample {k} after the restore");
    }
    // A CS instance refuses a state taken in Model Exchange.
    let cs_instance = Ctrl::new();
    let (st, foreign) = cs_instance.deserialize(&blob);
    assert_eq!(st, Fmi2Status::Ok);
    let foreign = foreign.expect("a state");
    assert_eq!(cs_instance.restore(&foreign), Fmi2Status::Error);
    assert!(cs_instance.log.any("other interface"));
    cs_instance.free_state(foreign);
}

#[test]
fn no_continuous_states_and_invalid_sample_periods_are_refused() {
    let c = Ctrl::new_me();
    init(&c, 1e-3);
    let mut none: [f64; 0] = [];
    assert_eq!(
        c.get_array(Call::GetContinuousStates, &mut none),
        Fmi2Status::Ok
    );
    assert_eq!(c.get_array(Call::GetDerivatives, &mut none), Fmi2Status::Ok);
    let mut one = [0.0];
    assert_eq!(
        c.get_array(Call::GetDerivatives, &mut one),
        Fmi2Status::Error
    );
    assert!(c.log.any("nx = 1, but this FMU has 0"));
    for bad in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        let c = Ctrl::new_me();
        assert_eq!(c.setup(0.0, None), Fmi2Status::Ok);
        assert_eq!(c.enter_init(), Fmi2Status::Ok);
        assert_eq!(c.set_reals(&[vr::sample_period.0], &[bad]), Fmi2Status::Ok);
        assert_eq!(c.exit_init(), Fmi2Status::Error, "sample_period {bad}");
        assert!(c.log.any("sample_period"), "sample_period {bad}");
    }
}
