//! The layer's hardening checks on a small test model (`fmi_export_testkit::hardening`, which the
//! FMU crates run on the real controller and plant): the state table as transcribed from the
//! FMI 2.0 standard, every (state, call) pair, and seeded random call sequences with hostile
//! arguments. The model is
//! `fmi_export_testkit::toy`, whose forced panic and fatal failure the fuzzer reaches too.
//!
//! `FUZZ_SEQUENCES=10000000 cargo test --release -p fmi-export --test fuzz` runs a long fuzz;
//! `FUZZ_SEED` changes the seed, `FUZZ_FIRST=i FUZZ_SEQUENCES=1` replays sequence i.

use fmi_export::types::Fmi2Status;
use fmi_export::{Call, Interface, State};
use fmi_export_testkit::Driver;
use fmi_export_testkit::hardening::{Fixture, FuzzConfig, assert_whole_state_table, fuzz};
use fmi_export_testkit::toy::{self, K, U, Y};

/// k tunable, so that the fuzzer also changes it while stepping.
type Integrator = toy::Toy<true>;

/// The model's forced panics are caught by the layer; keep the default hook from printing each
/// one (with a backtrace when RUST_BACKTRACE is set). Other panics are reported as usual.
fn quiet_forced_panics() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let forced = info
                .payload()
                .downcast_ref::<String>()
                .is_some_and(|m| m.starts_with("forced panic"));
            if !forced {
                default(info);
            }
        }));
    });
}

fn fixture() -> Fixture<Integrator> {
    quiet_forced_panics();
    Fixture {
        interface: Interface::CoSimulation,
        configure: |d: &Driver<Integrator>| {
            assert_eq!(d.set_reals(&[K.0], &[0.5]), Fmi2Status::Ok);
        },
        inputs: &[U.0],
        input_values: |k| vec![(k as f64 * 0.7).sin()],
        outputs: &[Y.0],
        h: 0.01,
        may_panic: true,
        may_fail_fatally: true,
        huge_steps_per_mille: 20,
    }
}

/// The FMI 2.0 Co-Simulation table (section 4.2.4 of the standard), transcribed by hand from the
/// specification whose notes `docs/fmi.md` now holds (its table B2, hence the name) for the
/// states this layer has
/// (stepFailed, stepCanceled and stepInProgress cannot be entered): instantiated,
/// initializationMode, stepComplete, terminated, error. In the fatal state only
/// fmi2FreeInstance remains.
#[rustfmt::skip]
const B2: &[(&[Call], &str)] = &[
    (&[Call::SetDebugLogging, Call::FreeInstance, Call::Reset], "xxxxx"),
    (&[Call::SetupExperiment, Call::EnterInitializationMode], "x...."),
    (&[Call::ExitInitializationMode], ".x..."),
    (&[Call::Terminate], "..x.."),
    (&[Call::GetReal, Call::GetInteger, Call::GetBoolean, Call::GetString], ".xxxx"),
    (&[Call::SetReal, Call::SetInteger, Call::SetBoolean, Call::SetString], "xxx.."),
    (&[Call::GetFmuState, Call::SetFmuState, Call::FreeFmuState], "xxxxx"),
    (&[Call::SerializedFmuStateSize, Call::SerializeFmuState, Call::DeSerializeFmuState], "xxxxx"),
    (&[Call::GetDirectionalDerivative], ".xxxx"),
    (&[Call::SetRealInputDerivatives], "xxx.."),
    (&[Call::GetRealOutputDerivatives], "..xxx"),
    (&[Call::DoStep], "..x.."),
    (&[Call::CancelStep], "....."),
    (&[Call::GetStatus, Call::GetRealStatus, Call::GetIntegerStatus], "..xx."),
    (&[Call::GetBooleanStatus, Call::GetStringStatus], "..xx."),
];

#[test]
fn allowed_in_is_the_spec_table() {
    let columns = [
        State::Instantiated,
        State::InitializationMode,
        State::StepComplete,
        State::Terminated,
        State::Error,
    ];
    let mut seen = 0;
    for (calls, row) in B2 {
        for call in *calls {
            seen += 1;
            for (state, mark) in columns.iter().zip(row.chars()) {
                assert_eq!(
                    call.allowed(Interface::CoSimulation, *state),
                    mark == 'x',
                    "{call:?} in {state:?}"
                );
            }
            assert_eq!(
                call.allowed(Interface::CoSimulation, State::Fatal),
                *call == Call::FreeInstance,
                "{call:?} in Fatal"
            );
        }
    }
    let cs_calls = Call::ALL
        .iter()
        .filter(|c| c.interface() != Some(Interface::ModelExchange))
        .count();
    assert_eq!(seen, cs_calls, "every CS call is in the transcription once");
}

#[test]
fn every_state_and_call_of_the_table_on_the_test_model() {
    assert_whole_state_table(&fixture());
}

#[test]
fn random_call_sequences_on_the_test_model() {
    let report = fuzz(&fixture(), FuzzConfig::from_env(0x1a7e_0001, 100_000));
    println!("fmi-export test model: {report}");
    // The model's forced failures were reached, were caught, and the layer recovered.
    assert!(report.panics_caught > 0, "{report}");
    assert!(report.by_status[Fmi2Status::Fatal as usize] > 0, "{report}");
    if report.sequences >= 100_000 {
        assert_eq!(report.missing_pairs(), vec![], "{report}");
    }
}

/// The FMI 2.0 Model Exchange table (section 3.2.3 of the standard, as the specification whose
/// notes `docs/fmi.md` now holds gave it),
/// transcribed by hand for the ME functions over instantiated, initializationMode, eventMode,
/// continuousTimeMode, terminated, error; and the common functions that differ from CS.
#[rustfmt::skip]
const ME: &[(&[Call], &str)] = &[
    (&[Call::EnterEventMode, Call::SetTime], "..xx.."),
    (&[Call::NewDiscreteStates, Call::EnterContinuousTimeMode], "..x..."),
    (&[Call::CompletedIntegratorStep, Call::SetContinuousStates], "...x.."),
    (&[Call::GetEventIndicators, Call::GetContinuousStates], ".xxxxx"),
    (&[Call::GetDerivatives], "..xxxx"),
    (&[Call::GetNominalsOfContinuousStates], "x.xxxx"),
    (&[Call::Terminate], "..xx.."),
    (&[Call::GetReal, Call::GetDirectionalDerivative], ".xxxxx"),
    (&[Call::SetReal], "xxxx.."),
    (&[Call::DoStep, Call::GetStatus, Call::SetRealInputDerivatives], "......"),
];

#[test]
fn allowed_is_the_spec_table_for_model_exchange() {
    let columns = Interface::ModelExchange.states();
    for (calls, row) in ME {
        for call in *calls {
            for (state, mark) in columns.iter().zip(row.chars()) {
                assert_eq!(
                    call.allowed(Interface::ModelExchange, *state),
                    mark == 'x',
                    "{call:?} in {state:?}"
                );
            }
            assert!(!call.allowed(Interface::ModelExchange, State::Fatal));
            // No ME function on a Co-Simulation instance.
            if call.interface() == Some(Interface::ModelExchange) {
                for state in Interface::CoSimulation.states() {
                    assert!(!call.allowed(Interface::CoSimulation, *state));
                }
            }
        }
    }
}

#[test]
fn every_state_and_call_of_the_model_exchange_table_on_the_test_model() {
    assert_whole_state_table(&fixture().for_interface(Interface::ModelExchange));
}

#[test]
fn random_model_exchange_call_sequences_on_the_test_model() {
    let fx = fixture().for_interface(Interface::ModelExchange);
    let report = fuzz(&fx, FuzzConfig::from_env(0x1a7e_0002, 100_000));
    println!("fmi-export test model (ME): {report}");
    if report.sequences >= 100_000 {
        let missing = report.missing_pairs();
        assert!(
            missing.iter().all(|(s, _)| *s == State::Fatal),
            "{missing:?}"
        );
    }
}
