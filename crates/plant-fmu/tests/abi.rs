//! The plant FMU through the FMI functions, in process.

use crane_model::plant::{PlantParams, energy};
use crane_plant_fmu::CranePlant;
use crane_plant_fmu::md::vr;
use fmi_export::types::Fmi2Status;
use fmi_export_testkit::Driver;

type Plant = Driver<CranePlant>;

const STATE: [u32; 4] = [vr::x.0, vr::x_dot.0, vr::theta.0, vr::theta_dot.0];

fn plant(disturbance: i32, theta0: f64) -> Plant {
    let p = Plant::new();
    let st = p.initialize(|p| {
        assert_eq!(
            p.set_integers(&[vr::disturbance.0], &[disturbance]),
            Fmi2Status::Ok
        );
        assert_eq!(p.set_reals(&[vr::theta0.0], &[theta0]), Fmi2Status::Ok);
    });
    assert_eq!(st, Fmi2Status::Ok, "{:?}", p.log.take());
    p
}

fn state(p: &Plant) -> [f64; 4] {
    let mut s = [0.0; 4];
    assert_eq!(p.get_reals(&STATE, &mut s), Fmi2Status::Ok);
    s
}

/// Steps from 0 to `t_end` with constant F and returns the final state.
fn run(p: &Plant, force: f64, h: f64, t_end: f64) -> [f64; 4] {
    let n = (t_end / h).round() as usize;
    for k in 0..n {
        assert_eq!(p.set_reals(&[vr::F.0], &[force]), Fmi2Status::Ok);
        assert_eq!(
            p.step(k as f64 * h, h),
            Fmi2Status::Ok,
            "{:?}",
            p.log.take()
        );
    }
    state(p)
}

#[test]
fn initial_outputs_are_the_initial_state_and_disturbance() {
    let p = plant(3, 0.05);
    assert_eq!(state(&p), [0.0, 0.0, 0.05, 0.0]);
    assert_eq!(p.real(vr::d.0), 0.0, "G2.2 is 0 before t = 2 s");
}

#[test]
fn state_does_not_depend_on_the_communication_step() {
    let reference = run(&plant(3, 0.0), 10.0, 1e-4, 5.0);
    for h in [1e-3, 1e-2, 0.1] {
        let s = run(&plant(3, 0.0), 10.0, h, 5.0);
        for i in 0..4 {
            assert!(
                (s[i] - reference[i]).abs() < 1e-7,
                "h {h}: {s:?} vs {reference:?}"
            );
        }
    }
}

#[test]
fn free_swing_keeps_its_energy_through_the_fmu() {
    let p = plant(0, 10f64.to_radians());
    let e0 = energy(&PlantParams::default(), &state(&p));
    let s = run(&p, 0.0, 0.01, 20.0);
    let e1 = energy(&PlantParams::default(), &s);
    assert!(((e1 - e0) / e0).abs() < 1e-8, "{e0} -> {e1}");
}

#[test]
fn rollback_repeats_a_step_bit_identically() {
    let p = plant(3, 0.0);
    run(&p, 20.0, 0.05, 1.95);
    let s = p.snapshot();
    let blob = p.serialize(&s);
    let once: Vec<u64> = (39..60)
        .flat_map(|k| {
            p.set_reals(&[vr::F.0], &[-15.0]);
            assert_eq!(p.step(k as f64 * 0.05, 0.05), Fmi2Status::Ok);
            state(&p).map(f64::to_bits)
        })
        .collect();
    let q = Plant::new();
    let (st, from_blob) = q.deserialize(&blob);
    assert_eq!(st, Fmi2Status::Ok);
    let from_blob = from_blob.expect("a state");
    for (source, target, restored) in [("state", &p, &s), ("blob", &q, &from_blob)] {
        assert_eq!(target.restore(restored), Fmi2Status::Ok);
        let again: Vec<u64> = (39..60)
            .flat_map(|k| {
                target.set_reals(&[vr::F.0], &[-15.0]);
                assert_eq!(target.step(k as f64 * 0.05, 0.05), Fmi2Status::Ok);
                state(target).map(f64::to_bits)
            })
            .collect();
        assert_eq!(again, once, "from the {source}");
    }
    q.free_state(from_blob);
    p.free_state(s);
}

#[test]
fn bad_parameters_and_inputs_are_refused() {
    for (name, r, v) in [
        ("rtol", vr::rtol.0, 0.0),
        ("rtol", vr::rtol.0, 0.01),
        ("M", vr::M.0, -1.0),
        ("b_x", vr::b_x.0, -0.5),
        ("theta0", vr::theta0.0, 2.0),
    ] {
        let p = Plant::new();
        let st = p.initialize(|p| assert_eq!(p.set_reals(&[r], &[v]), Fmi2Status::Ok));
        assert_eq!(st, Fmi2Status::Error, "{name} = {v}");
        assert!(p.log.any(name), "{name}: {:?}", p.log.take());
    }
    let p = Plant::new();
    let st =
        p.initialize(|p| assert_eq!(p.set_integers(&[vr::disturbance.0], &[7]), Fmi2Status::Ok));
    assert_eq!(st, Fmi2Status::Error);
    let p = plant(1, 0.0);
    p.set_reals(&[vr::F.0], &[f64::NAN]);
    assert_eq!(p.step(0.0, 0.01), Fmi2Status::Error);
    assert!(p.log.any("not finite"));
}

#[test]
fn held_disturbance_is_the_sampled_profile_as_a_constant_force() {
    // Held G1 over 0.5 s steps equals no profile with d_ext = the profile at each step start.
    let held = Plant::new();
    assert_eq!(
        held.initialize(|p| {
            p.set_integers(&[vr::disturbance.0, vr::disturbance_hold.0], &[1, 1]);
        }),
        Fmi2Status::Ok
    );
    let manual = plant(0, 0.0);
    let g1 = |t: f64| 5.0 * (0.4 * std::f64::consts::PI * t).sin();
    for k in 0..10 {
        let t = k as f64 * 0.5;
        held.set_reals(&[vr::F.0], &[3.0]);
        manual.set_reals(&[vr::F.0, vr::d_ext.0], &[3.0, g1(t)]);
        assert_eq!(held.step(t, 0.5), Fmi2Status::Ok);
        assert_eq!(manual.step(t, 0.5), Fmi2Status::Ok);
        assert_eq!(state(&held), state(&manual), "step {k}");
    }
    let continuous = plant(1, 0.0);
    run(&continuous, 3.0, 0.5, 5.0);
    assert_ne!(
        state(&continuous),
        state(&held),
        "holding must change the result"
    );
}
