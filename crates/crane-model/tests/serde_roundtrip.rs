//! State that an FMU snapshot must carry survives serialization exactly, and a deserialized
//! controller is validated.

use crane_model::controller::{
    Controller, ControllerParams, ControllerState, Discretization, ExponentRule, Law,
};
use crane_model::integrator::Dopri5;
use crane_model::plant::{PlantParams, PlantState};

fn round_trip<T: serde::Serialize + serde::de::DeserializeOwned>(value: &T) -> T {
    postcard::from_bytes(&postcard::to_allocvec(value).unwrap()).unwrap()
}

#[test]
fn snapshots_round_trip() {
    let mut integrator = Dopri5::new(1e-9, 1e-12);
    integrator
        .integrate(|_, y: &[f64; 1]| [-y[0]], 0.0, [1.0], 0.3)
        .unwrap();
    assert!(integrator.h_next.is_some());
    assert_eq!(round_trip(&integrator), integrator);
    let state = ControllerState {
        started: true,
        zeta: -0.1,
        e_prev: 1e-7,
        h_prev: 1e-3,
        integral_mu: 0.25,
        phi_d_hat: 0.031,
        integral_sin: 0.0,
        fe_applied: -2e-4,
        c2g_prev: 0.1,
        phi_d_hat_prev: 0.03,
        start_x: -1.5,
        elapsed: 2.25,
    };
    assert_eq!(round_trip(&state), state);
    let params = ControllerParams {
        law: Law::Pscdc,
        exponent_rule: ExponentRule::Published,
        discretization: Discretization::Explicit,
        force_limit: 40.0,
        soft_start_time: 6.5,
        ..ControllerParams::default()
    };
    assert_eq!(round_trip(&params), params);
    let controller = Controller::new(params).unwrap();
    assert_eq!(round_trip(&controller), controller);
    let plant = PlantParams::default();
    assert_eq!(round_trip(&plant), plant);
    let s = PlantState {
        x: 1.0,
        x_dot: 2.0,
        theta: 0.1,
        theta_dot: -0.2,
    };
    assert_eq!(round_trip(&s), s);
}

#[test]
fn deserializing_a_controller_validates_it() {
    let bad = ControllerParams {
        k2: -1.0,
        ..ControllerParams::default()
    };
    let bytes = postcard::to_allocvec(&bad).unwrap();
    assert!(postcard::from_bytes::<Controller>(&bytes).is_err());
    assert!(postcard::from_bytes::<ControllerParams>(&bytes).is_ok());
}
