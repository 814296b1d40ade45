//! No heap allocation in the controller's hot path: after initialization, 10 000 rounds of
//! fmi2SetReal (inputs) + fmi2DoStep + fmi2GetReal (outputs) allocate nothing.
//!
//! A counting global allocator (`fmi_export_testkit::alloc`) counts, on the test's own thread and
//! only while an FMI call of the loop runs, every alloc/realloc. The inputs come from the G1 closed
//! loop: the plant is integrated in the test (crane-model, outside the counted calls) with the
//! FMU's force.

use crane_controller_fmu::CraneController;
use crane_controller_fmu::md::vr;
use crane_model::disturbance::Profile;
use crane_model::integrator::{Dopri5, advance_plant};
use crane_model::plant::PlantParams;
use fmi_export::types::Fmi2Status;
use fmi_export_testkit::Driver;
use fmi_export_testkit::alloc::{Counting, allocations, counted};

#[global_allocator]
static ALLOCATOR: Counting = Counting;

const INPUTS: [u32; 5] = [
    vr::x.0,
    vr::x_dot.0,
    vr::theta.0,
    vr::theta_dot.0,
    vr::p_d.0,
];
const OUTPUTS: [u32; 3] = [vr::F.0, vr::phi_d_hat.0, vr::d_hat.0];

/// Published exponents, p_d = 15 m, through Initialization Mode (which may allocate).
fn initialize_published(c: &Driver<CraneController>) {
    let st = c.initialize(|c| {
        assert_eq!(c.set_integers(&[vr::exponent_rule.0], &[2]), Fmi2Status::Ok);
        assert_eq!(c.set_reals(&[vr::p_d.0], &[15.0]), Fmi2Status::Ok);
    });
    assert_eq!(st, Fmi2Status::Ok, "{:?}", c.log.take());
}

#[test]
fn set_step_get_allocate_nothing_after_initialization() {
    const STEPS: usize = 10_000;
    let h = 1e-3;
    let c = Driver::<CraneController>::new();
    initialize_published(&c);
    let (inputs, outputs) = (INPUTS, OUTPUTS);
    let plant = PlantParams::default();
    let mut integrator = Dopri5::new(1e-10, 1e-12);
    let mut state = [0.0f64; 4];
    let mut out = [0.0f64; 3];
    let before = allocations();
    for k in 0..STEPS {
        let t = k as f64 * h;
        let u = [state[0], state[1], state[2], state[3], 15.0];
        let (s1, s2, s3) = counted(|| {
            (
                c.set_reals(&inputs, &u),
                c.step(t, h),
                c.get_reals(&outputs, &mut out),
            )
        });
        assert_eq!(
            (s1, s2, s3),
            (Fmi2Status::Ok, Fmi2Status::Ok, Fmi2Status::Ok)
        );
        state = advance_plant(
            &plant,
            Profile::G1,
            0.0,
            out[0],
            &mut integrator,
            t,
            state,
            t + h,
        )
        .expect("plant step");
    }
    let n = allocations() - before;
    println!(
        "controller: {n} heap allocations in {STEPS} x (fmi2SetReal + fmi2DoStep + fmi2GetReal)"
    );
    // The loop really ran the law: the trolley moved most of the way to the target in 10 s.
    assert!(state[0] > 14.0, "x(10 s) = {}", state[0]);
    assert_eq!(n, 0, "allocations in the controller's step loop");
}

#[test]
fn the_counter_sees_allocations() {
    let before = allocations();
    let v = counted(|| vec![1u8; 100]);
    assert_eq!(v.len(), 100);
    assert_eq!(allocations() - before, 1);
}

/// The Model Exchange loop of a closed loop, per sample: inputs set, fmi2NewDiscreteStates,
/// outputs read, Continuous-Time Mode, fmi2SetTime, fmi2CompletedIntegratorStep, Event Mode.
#[test]
fn model_exchange_event_loop_allocates_nothing_after_initialization() {
    const STEPS: usize = 10_000;
    let h = 1e-3;
    let c = Driver::<CraneController>::new_me();
    initialize_published(&c);
    let (inputs, outputs) = (INPUTS, OUTPUTS);
    let plant = PlantParams::default();
    let mut integrator = Dopri5::new(1e-10, 1e-12);
    let mut state = [0.0f64; 4];
    let mut out = [0.0f64; 3];
    let before = allocations();
    for k in 0..STEPS {
        let t = k as f64 * h;
        let u = [state[0], state[1], state[2], state[3], 15.0];
        let statuses = counted(|| {
            [
                c.set_reals(&inputs, &u),
                c.new_discrete_states().0,
                c.get_reals(&outputs, &mut out),
                c.enter_continuous_time_mode(),
                c.set_time(t + h),
                c.completed_integrator_step().0,
                c.enter_event_mode(),
            ]
        });
        assert_eq!(statuses, [Fmi2Status::Ok; 7], "{:?}", c.log.take());
        state = advance_plant(
            &plant,
            Profile::G1,
            0.0,
            out[0],
            &mut integrator,
            t,
            state,
            t + h,
        )
        .expect("plant step");
    }
    let n = allocations() - before;
    println!("controller (Model Exchange): {n} heap allocations in {STEPS} sample events");
    assert!(state[0] > 14.0, "x(10 s) = {}", state[0]);
    assert_eq!(n, 0, "allocations in the controller's ME event loop");
}
