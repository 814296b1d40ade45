//! The defaults are the FMUs' start values: each parameter of `ControllerParams::default()` and
//! `PlantParams::default()` equals the start value of the variable of the same name, read here
//! from modelDescription/*.xml at test time (the build script generated the defaults from it).

use crane_model::closed_loop::ClosedLoopConfig;
use crane_model::controller::{ControllerParams, ExponentRule, Law};
use crane_model::plant::PlantParams;
use crane_model::scenario::Scenario;
use fmi_md::Value;

/// The start values of `model`'s parameters by name, from its XML.
fn starts(model: &str) -> Vec<(String, f64)> {
    let xml = format!(
        "{}/../../modelDescription/{model}.xml",
        env!("CARGO_MANIFEST_DIR")
    );
    let md = fmi_md::load(xml.as_ref()).unwrap();
    let value = |v: Value| match v {
        Value::Real(x) => x,
        Value::Integer(i) => f64::from(i),
        Value::Boolean(b) => f64::from(u8::from(b)),
    };
    let parameters = md
        .variables
        .iter()
        .filter(|v| v.causality == fmi_md::Causality::Parameter);
    parameters
        .map(|v| (v.name.clone(), value(v.start.unwrap())))
        .collect()
}

/// Checks every named default against the XML; returns the XML parameters it did not cover.
fn compare(model: &str, defaults: &[(&str, f64)]) -> Vec<String> {
    let xml = starts(model);
    for (name, value) in defaults {
        let start = xml.iter().find(|(n, _)| n == name).map(|(_, s)| *s);
        assert_eq!(start, Some(*value), "{model}: default of {name}");
    }
    let covered = |n: &String| defaults.iter().any(|(d, _)| d == n);
    xml.into_iter()
        .map(|(n, _)| n)
        .filter(|n| !covered(n))
        .collect()
}

#[test]
fn controller_defaults_are_the_xml_start_values() {
    let p = ControllerParams::default();
    let mut named = p.named_values().to_vec();
    named.push(("law", f64::from(i32::from(p.law))));
    named.push(("exponent_rule", f64::from(i32::from(p.exponent_rule))));
    named.push(("discretization", f64::from(i32::from(p.discretization))));
    // sample_period is the FMU's (Model Exchange sampling), not the law's.
    assert_eq!(compare("CraneController", &named), ["sample_period"]);
    // The selectors' own defaults (what `..Default::default()` of a struct holding one gives)
    // are the start values too.
    use crane_model::controller::{Discretization, ExponentRule, Law};
    assert_eq!(
        (
            Law::default(),
            ExponentRule::default(),
            Discretization::default()
        ),
        (p.law, p.exponent_rule, p.discretization)
    );
}

#[test]
fn plant_defaults_are_the_xml_start_values() {
    let not_the_crane = compare("CranePlant", &PlantParams::default().named_values());
    // The initial state, the profile, its gain and the integrator tolerance are the FMU's setup.
    let setup = [
        "x0",
        "x_dot0",
        "theta0",
        "theta_dot0",
        "rtol",
        "disturbance",
        "disturbance_hold",
        "disturbance_gain",
    ];
    assert_eq!(not_the_crane, setup);
    // The native loop's disturbance gain starts where the FMU's does (compare asserts it).
    let config = ClosedLoopConfig::for_scenario(Scenario::G1, Law::Dobc, ExponentRule::Published);
    compare(
        "CranePlant",
        &[("disturbance_gain", config.disturbance_gain)],
    );
}
