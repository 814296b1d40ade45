//! The controller FMU through the FMI functions, in process.

use crane_controller_fmu::CraneController;
use crane_controller_fmu::md::vr;
use crane_model::controller::{
    Controller, ControllerParams, ControllerState, Discretization, ExponentRule, Measurement,
};
use fmi_export::State;
use fmi_export::types::Fmi2Status;
use fmi_export_testkit::Driver;

type Ctrl = Driver<CraneController>;

const INPUTS: [u32; 4] = [vr::x.0, vr::x_dot.0, vr::theta.0, vr::theta_dot.0];
const OUTPUTS: [u32; 5] = [vr::F.0, vr::phi_d_hat.0, vr::d_hat.0, vr::w.0, vr::e.0];

/// A smooth, swinging measurement trajectory (not a closed loop, just varied inputs).
fn measured(t: f64) -> [f64; 4] {
    [
        2.0 * t + 0.3 * t.sin(),
        2.0 + 0.3 * t.cos(),
        0.12 * (1.7 * t).sin(),
        0.204 * (1.7 * t).cos(),
    ]
}

fn outputs(c: &Ctrl) -> [f64; 5] {
    let mut out = [0.0; 5];
    assert_eq!(c.get_reals(&OUTPUTS, &mut out), Fmi2Status::Ok);
    out
}

fn run(c: &Ctrl, from: usize, to: usize, h: f64) -> Vec<[u64; 5]> {
    (from..to)
        .map(|k| {
            let t = k as f64 * h;
            assert_eq!(c.set_reals(&INPUTS, &measured(t)), Fmi2Status::Ok);
            assert_eq!(c.step(t, h), Fmi2Status::Ok, "{:?}", c.log.take());
            outputs(c).map(f64::to_bits)
        })
        .collect()
}

fn published() -> Ctrl {
    let c = Ctrl::new();
    let st = c.initialize(|c| {
        assert_eq!(c.set_integers(&[vr::exponent_rule.0], &[2]), Fmi2Status::Ok);
    });
    assert_eq!(st, Fmi2Status::Ok, "{:?}", c.log.take());
    c
}

#[test]
fn wrong_guid_is_refused() {
    assert!(Ctrl::with_guid("{00000000-0000-0000-0000-000000000000}").is_none());
}

/// Every combination of the observer scheme, the force limit and the soft start, through the
/// FMU's parameters, equals the model crate's law bit for bit (so the FMU reads all three).
#[test]
fn outputs_follow_the_model_crate_step_by_step() {
    for (discretization, force_limit, soft_start_time) in [
        (Discretization::Implicit, 0.0, 0.0),
        (Discretization::Explicit, 0.0, 0.0),
        (Discretization::Implicit, 20.0, 0.0),
        (Discretization::Explicit, 20.0, 0.0),
        (Discretization::Implicit, 0.0, 1.5),
        (Discretization::Explicit, 20.0, 1.5),
    ] {
        let c = Ctrl::new();
        let st = c.initialize(|c| {
            assert_eq!(
                c.set_integers(
                    &[vr::exponent_rule.0, vr::discretization.0],
                    &[2, i32::from(discretization)]
                ),
                Fmi2Status::Ok
            );
            assert_eq!(
                c.set_reals(
                    &[vr::force_limit.0, vr::soft_start_time.0],
                    &[force_limit, soft_start_time]
                ),
                Fmi2Status::Ok
            );
        });
        assert_eq!(st, Fmi2Status::Ok, "{:?}", c.log.take());
        let params = ControllerParams {
            exponent_rule: ExponentRule::Published,
            discretization,
            force_limit,
            soft_start_time,
            ..ControllerParams::default()
        };
        let law = Controller::new(params).unwrap();
        let mut state = ControllerState::default();
        let h = 1e-3;
        let mut clipped = 0;
        for k in 0..2000 {
            let t = k as f64 * h;
            let m = measured(t);
            c.set_reals(&INPUTS, &m);
            assert_eq!(c.step(t, h), Fmi2Status::Ok);
            let meas = Measurement {
                x: m[0],
                x_dot: m[1],
                theta: m[2],
                theta_dot: m[3],
                p_d: 15.0,
            };
            let want = law.step(&mut state, &meas, h).unwrap();
            let got = outputs(&c);
            assert_eq!(
                got,
                [want.force, want.phi_d_hat, want.d_hat, want.w, want.e],
                "{discretization:?}, limit {force_limit}: step {k}"
            );
            if force_limit > 0.0 {
                assert!(got[0].abs() <= force_limit);
                clipped += usize::from(got[0].abs() == force_limit);
            }
        }
        assert!(force_limit == 0.0 || clipped > 100, "the limit acted");
    }
}

#[test]
fn outputs_after_initialization_reflect_init_mode_inputs() {
    // What the law of crane-model computes from the inputs set in Initialization Mode.
    let mut m = Measurement::default();
    (m.x, m.theta, m.p_d) = (1.0, 0.1, 5.0);
    let law = Controller::new(ControllerParams::default()).unwrap();
    let want = law.output(&ControllerState::default(), &m).unwrap();
    let c = Ctrl::new();
    let st = c.initialize(|c| {
        assert_eq!(
            c.set_reals(&[vr::theta.0, vr::x.0, vr::p_d.0], &[0.1, 1.0, 5.0]),
            Fmi2Status::Ok
        );
        // Reading in Initialization Mode computes from what was set so far.
        assert_eq!(c.real(vr::F.0), want.force);
    });
    assert_eq!(st, Fmi2Status::Ok);
    assert_eq!(c.real(vr::F.0), want.force);
    assert!(want.force.abs() > 1.0, "a non-trivial initial force");
}

#[test]
fn invalid_parameters_are_refused_with_their_name() {
    let cases: [(&str, u32, f64); 8] = [
        ("force_limit", vr::force_limit.0, -1.0),
        ("soft_start_time", vr::soft_start_time.0, -2.0),
        ("k2", vr::k2.0, -1.0),
        ("alpha", vr::alpha.0, 1.5),
        ("a2d", vr::a2d.0, 1.0),
        ("M", vr::M.0, 0.0),
        ("theta_limit", vr::theta_limit.0, 2.0),
        ("k1", vr::k1.0, 100.0), // breaks k4 k3 k2 > k2² + k4² k1
    ];
    for (name, r, v) in cases {
        let c = Ctrl::new();
        let st = c.initialize(|c| assert_eq!(c.set_reals(&[r], &[v]), Fmi2Status::Ok));
        assert_eq!(st, Fmi2Status::Error, "{name} = {v}");
        assert!(
            c.log.any(&format!("parameter {name} = ")),
            "{name}: {:?}",
            c.log.take()
        );
    }
    for (name, r, v) in [
        ("law", vr::law.0, 4),
        ("exponent_rule", vr::exponent_rule.0, 0),
        ("discretization", vr::discretization.0, 3),
    ] {
        let c = Ctrl::new();
        let st = c.initialize(|c| assert_eq!(c.set_integers(&[r], &[v]), Fmi2Status::Ok));
        assert_eq!(st, Fmi2Status::Error);
        assert!(
            c.log.any(&format!("parameter {name} = {v} violates ")),
            "{:?}",
            c.log.take()
        );
    }
}

#[test]
fn bad_step_input_is_refused_and_changes_nothing() {
    for (what, bad) in [
        ("theta_limit", [0.0, 0.0, 1.45, 0.0]),
        ("not finite", [f64::NAN, 0.0, 0.0, 0.0]),
        ("not finite", [0.0, f64::INFINITY, 0.0, 0.0]),
    ] {
        let c = published();
        run(&c, 0, 50, 1e-3);
        let before = c.snapshot();
        c.set_reals(&INPUTS, &bad);
        assert_eq!(c.step(0.05, 1e-3), Fmi2Status::Error);
        assert!(c.log.any(what), "{what}: {:?}", c.log.take());
        let after = c.snapshot();
        let (b, a) = (Ctrl::peek(&before).core(), Ctrl::peek(&after).core());
        assert_eq!(a.state, State::Error);
        assert_eq!(
            debug_text(&b.model),
            debug_text(&a.model),
            "the model state must be untouched"
        );
        // Restoring the saved state makes the instance usable again, as if nothing happened.
        assert_eq!(c.restore(&before), Fmi2Status::Ok);
        let resumed = run(&c, 50, 60, 1e-3);
        let clean = published();
        run(&clean, 0, 50, 1e-3);
        assert_eq!(resumed, run(&clean, 50, 60, 1e-3));
        c.free_state(before);
        c.free_state(after);
    }
}

fn debug_text(m: &CraneController) -> String {
    format!("{m:?}")
}

#[test]
fn fmu_state_round_trip_continues_bit_identically() {
    let h = 1e-3;
    let c = published();
    run(&c, 0, 500, h);
    let s = c.snapshot();
    let blob = c.serialize(&s);
    let first = run(&c, 500, 1000, h);
    assert_eq!(c.restore(&s), Fmi2Status::Ok);
    assert_eq!(run(&c, 500, 1000, h), first, "after fmi2SetFMUstate");

    let other = Ctrl::new();
    let (st, t) = other.deserialize(&blob);
    assert_eq!(st, Fmi2Status::Ok, "{:?}", other.log.take());
    let t = t.expect("a state");
    assert_eq!(other.restore(&t), Fmi2Status::Ok);
    assert_eq!(
        run(&other, 500, 1000, h),
        first,
        "after serialize/deserialize into another instance"
    );
    other.free_state(t);
    c.free_state(s);
}

/// Every variable step is taken; the first one that differs from sample_period (default 1 ms)
/// returns fmi2Warning with one message under logStatusWarning, and no later one does.
#[test]
fn variable_step_sizes_and_time_continuity() {
    let c = published();
    c.log.take();
    let mut t = 0.0;
    for k in 0..100 {
        let h = if k % 2 == 0 { 1e-3 } else { 2e-3 };
        c.set_reals(&INPUTS, &measured(t));
        let want = if k == 1 {
            Fmi2Status::Warning
        } else {
            Fmi2Status::Ok
        };
        assert_eq!(c.step(t, h), want, "step {k}");
        t += h;
    }
    let warnings: Vec<_> = c.log.take().into_iter().filter(|m| m.status == 1).collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    let w = &warnings[0];
    assert_eq!(w.category, "logStatusWarning");
    for part in [
        "fmi2DoStep at t = 0.001 s",
        "h = 0.002 s differs from sample_period = 0.001 s",
        "samples its inputs once per communication step",
        "the observer and the integral of mu advance over each whole step",
    ] {
        assert!(w.text.contains(part), "{part:?} not in {:?}", w.text);
    }
    assert_eq!(c.step(t + 0.01, 1e-3), Fmi2Status::Error);
    assert!(c.log.any("does not continue"));
}

fn warnings(c: &Ctrl) -> usize {
    c.log.take().iter().filter(|m| m.status == 1).count()
}

/// At h = sample_period nothing is logged as a warning, also when both are not the default;
/// the explicit Euler observer's warning says it may diverge.
#[test]
fn a_step_equal_to_the_sample_period_warns_never() {
    let c = Ctrl::new();
    let st = c.initialize(|c| {
        assert_eq!(c.set_reals(&[vr::sample_period.0], &[0.01]), Fmi2Status::Ok);
        assert_eq!(
            c.set_integers(&[vr::discretization.0], &[1]),
            Fmi2Status::Ok
        );
    });
    assert_eq!(st, Fmi2Status::Ok, "{:?}", c.log.take());
    c.log.take();
    // (the explicit observer diverges on these made-up inputs after about 0.9 s)
    for k in 0..50 {
        let t = k as f64 * 0.01;
        c.set_reals(&INPUTS, &measured(t));
        assert_eq!(c.step(t, 0.01), Fmi2Status::Ok, "step {k}");
    }
    assert_eq!(warnings(&c), 0);
    assert_eq!(c.step(0.5, 0.011), Fmi2Status::Warning);
    assert!(
        c.log
            .any("explicit Euler) a long step can make the observer diverge")
    );
}

/// The "warned once" flag is the instance's, not the FMU state's: a state restored from before
/// the warning does not warn again; fmi2Reset (a new run) does.
#[test]
fn the_warning_flag_survives_set_state_and_is_cleared_by_reset() {
    let c = published();
    let before = c.snapshot();
    c.log.take();
    assert_eq!(c.step(0.0, 5e-3), Fmi2Status::Warning);
    assert_eq!(warnings(&c), 1);
    assert_eq!(c.restore(&before), Fmi2Status::Ok);
    assert_eq!(
        c.step(0.0, 5e-3),
        Fmi2Status::Ok,
        "warned again after fmi2SetFMUstate"
    );
    let blob = c.serialize(&before);
    let (st, again) = c.deserialize(&blob);
    assert_eq!(st, Fmi2Status::Ok);
    let again = again.expect("a state");
    assert_eq!(c.restore(&again), Fmi2Status::Ok);
    assert_eq!(
        c.step(0.0, 5e-3),
        Fmi2Status::Ok,
        "warned again after deserialize"
    );
    assert_eq!(warnings(&c), 0);
    c.free_state(again);
    c.free_state(before);
    assert_eq!(c.reset(), Fmi2Status::Ok);
    let st = c.initialize(|c| {
        assert_eq!(c.set_integers(&[vr::exponent_rule.0], &[2]), Fmi2Status::Ok);
    });
    assert_eq!(st, Fmi2Status::Ok);
    c.log.take();
    assert_eq!(
        c.step(0.0, 5e-3),
        Fmi2Status::Warning,
        "not warned after fmi2Reset"
    );
    assert_eq!(warnings(&c), 1);
}

#[test]
fn no_string_variables_but_empty_calls_succeed() {
    let c = published();
    assert_eq!(c.get_no_strings(), Fmi2Status::Ok);
}
