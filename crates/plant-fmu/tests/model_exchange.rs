//! The plant in Model Exchange through its FMI functions: the profile breakpoints are time
//! events and d jumps exactly there, a trial state beyond 90 degrees is discarded (and the run
//! goes on), `disturbance_hold` is refused, and the derivatives agree with a finite difference
//! of the Co-Simulation plant over a tiny step.

use crane_plant_fmu::CranePlant;
use crane_plant_fmu::md::vr;
use fmi_export::types::*;
use fmi_export::{Call, State};
use fmi_export_testkit::Driver;
use fmi_export_testkit::hardening::model_bytes;

type Plant = Driver<CranePlant>;

fn init(p: &Plant, profile: i32, hold: i32) -> Fmi2Status {
    assert_eq!(p.setup(0.0, Some(30.0)), Fmi2Status::Ok);
    assert_eq!(p.enter_init(), Fmi2Status::Ok);
    assert_eq!(
        p.set_integers(
            &[vr::disturbance.0, vr::disturbance_hold.0],
            &[profile, hold]
        ),
        Fmi2Status::Ok
    );
    assert_eq!(p.set_reals(&[vr::theta0.0], &[0.05]), Fmi2Status::Ok);
    p.exit_init()
}

#[test]
fn g2_2_breakpoints_are_time_events_and_d_jumps_exactly_there() {
    let p = Plant::new_me();
    assert_eq!(init(&p, 3, 0), Fmi2Status::Ok);
    let (st, info) = p.new_discrete_states();
    assert_eq!(st, Fmi2Status::Ok);
    assert_eq!(info.next_event_time_defined, FMI2_TRUE);
    assert_eq!(info.values_of_continuous_states_changed, FMI2_FALSE);
    let mut next = info.next_event_time;
    assert_eq!(p.enter_continuous_time_mode(), Fmi2Status::Ok);
    // (event time, d just before, d at and after); the profile of eq. (62).
    let expected = [
        (2.0, 0.0, 5.0),
        (8.0, 5.0, 1.0),
        (12.0, -1.0, 5.0 * (2.4 * std::f64::consts::PI).sin() + 5.0),
        (20.0, 5.0 * (4.0 * std::f64::consts::PI).sin() + 5.0, 0.0),
    ];
    for (t_event, before, after) in expected {
        assert_eq!(next, t_event, "announced event");
        assert_eq!(p.set_time(t_event), Fmi2Status::Ok);
        let d_before = p.real(vr::d.0);
        assert!(
            (d_before - before).abs() < 1e-12,
            "d({t_event}-) = {d_before}"
        );
        assert_eq!(p.enter_event_mode(), Fmi2Status::Ok);
        p.log.take();
        let (st, info) = p.new_discrete_states();
        assert_eq!(st, Fmi2Status::Ok);
        assert!(p.log.any("time event"), "the event is logged");
        let d_after = p.real(vr::d.0);
        assert!((d_after - after).abs() < 1e-12, "d({t_event}+) = {d_after}");
        // A second update at the same instant changes nothing and announces the same.
        let bytes = p.with_core(model_bytes);
        let (st2, info2) = p.new_discrete_states();
        assert_eq!(st2, Fmi2Status::Ok);
        assert_eq!(info2, info);
        assert!(p.with_core(model_bytes) == bytes);
        assert_eq!(p.enter_continuous_time_mode(), Fmi2Status::Ok);
        next = if info.next_event_time_defined == FMI2_TRUE {
            info.next_event_time
        } else {
            f64::NAN
        };
    }
    assert!(next.is_nan(), "no event after 20 s");
}

#[test]
fn a_state_beyond_90_degrees_is_discarded_not_an_error() {
    let p = Plant::new_me();
    assert_eq!(init(&p, 1, 0), Fmi2Status::Ok);
    assert_eq!(p.new_discrete_states().0, Fmi2Status::Ok);
    assert_eq!(p.enter_continuous_time_mode(), Fmi2Status::Ok);
    let mut x = [0.0; 4];
    assert_eq!(
        p.get_array(Call::GetContinuousStates, &mut x),
        Fmi2Status::Ok
    );
    assert_eq!(x, [0.0, 0.0, 0.05, 0.0]);
    let mut dx = [0.0; 4];
    assert_eq!(p.get_array(Call::GetDerivatives, &mut dx), Fmi2Status::Ok);
    let good = dx;
    for theta in [std::f64::consts::FRAC_PI_2, -1.6, 3.0] {
        assert_eq!(
            p.set_continuous_states(&[0.0, 0.0, theta, 0.0]),
            Fmi2Status::Ok
        );
        let bytes = p.with_core(model_bytes);
        p.log.take();
        let mut out = [7.0; 4];
        assert_eq!(
            p.get_array(Call::GetDerivatives, &mut out),
            Fmi2Status::Discard
        );
        let msgs = p.log.take();
        assert!(
            msgs.iter()
                .any(|m| m.category == "logStatusDiscard" && m.text.contains("90 degrees")),
            "{msgs:?}"
        );
        assert_eq!(
            p.state(),
            State::ContinuousTimeMode,
            "a discard is not an error"
        );
        assert!(
            p.with_core(model_bytes) == bytes,
            "a discard changed the instance"
        );
    }
    // The solver retries from the good state.
    assert_eq!(p.set_continuous_states(&x), Fmi2Status::Ok);
    assert_eq!(p.get_array(Call::GetDerivatives, &mut dx), Fmi2Status::Ok);
    assert_eq!(dx, good);
    // A non-finite state is an error, as is a wrong count.
    assert_eq!(p.set_continuous_states(&[0.0, 0.0, 0.0]), Fmi2Status::Error);
    assert!(p.log.any("nx = 3, but this FMU has 4"));
}

#[test]
fn disturbance_hold_is_refused_in_model_exchange_only() {
    let me = Plant::new_me();
    assert_eq!(init(&me, 3, 1), Fmi2Status::Error);
    assert!(
        me.log
            .any("disturbance_hold = 1 holds d over a communication step")
    );
    let cs = Plant::new();
    assert_eq!(init(&cs, 3, 1), Fmi2Status::Ok);
}

#[test]
fn derivatives_match_a_finite_difference_of_the_co_simulation_plant() {
    let me = Plant::new_me();
    assert_eq!(init(&me, 2, 0), Fmi2Status::Ok);
    let cs = Plant::new();
    assert_eq!(init(&cs, 2, 0), Fmi2Status::Ok);
    let inputs = [vr::F.0, vr::d_ext.0];
    for (t, u) in [(0.0, [10.0, 0.0]), (0.0, [-30.0, 2.5])] {
        assert_eq!(me.set_reals(&inputs, &u), Fmi2Status::Ok);
        assert_eq!(cs.set_reals(&inputs, &u), Fmi2Status::Ok);
        let mut dx = [0.0; 4];
        if me.state() == State::EventMode {
            assert_eq!(me.new_discrete_states().0, Fmi2Status::Ok);
            assert_eq!(me.enter_continuous_time_mode(), Fmi2Status::Ok);
        }
        assert_eq!(me.set_time(t), Fmi2Status::Ok);
        assert_eq!(me.get_array(Call::GetDerivatives, &mut dx), Fmi2Status::Ok);
        let states = [vr::x.0, vr::x_dot.0, vr::theta.0, vr::theta_dot.0];
        let mut before = [0.0; 4];
        assert_eq!(cs.get_reals(&states, &mut before), Fmi2Status::Ok);
        let h = 1e-6;
        let snapshot = cs.snapshot();
        assert_eq!(cs.step(t, h), Fmi2Status::Ok);
        let mut after = [0.0; 4];
        assert_eq!(cs.get_reals(&states, &mut after), Fmi2Status::Ok);
        assert_eq!(cs.restore(&snapshot), Fmi2Status::Ok);
        cs.free_state(snapshot);
        for i in 0..4 {
            let fd = (after[i] - before[i]) / h;
            // Forward difference: O(h) error, with h = 1e-6 and accelerations of order 1.
            assert!(
                (fd - dx[i]).abs() < 1e-5 * dx[i].abs().max(1.0),
                "state {i}: ME {} vs CS difference {fd}",
                dx[i]
            );
        }
    }
}
