//! The layer's hardening checks on a small test model (`testing::hardening`, which the FMU crates
//! run on the real controller and plant): the state table as transcribed from the spec, every
//! (state, call) pair, and seeded random call sequences with hostile arguments. The model
//! integrates its input (y' = k·u) and, so that the layer's own failure paths are fuzzed too,
//! panics when u = 3.15 and fails fatally when u = -3.15 (both values the fuzzer passes).
//!
//! `FUZZ_SEQUENCES=10000000 cargo test --release -p fmi-export --test fuzz` runs a long fuzz;
//! `FUZZ_SEED` changes the seed, `FUZZ_FIRST=i FUZZ_SEQUENCES=1` replays sequence i.

use fmi_export::testing::Driver;
use fmi_export::testing::hardening::{Fixture, FuzzConfig, fuzz, walk_state_table};
use fmi_export::types::Fmi2Status;
use fmi_export::{
    BooleanRef, Call, Causality, Initial, IntegerRef, Logger, Model, ModelInfo, RealRef, Reject,
    State, Variability, VariableInfo, Variables,
};
use serde::{Deserialize, Serialize};

const U: RealRef = RealRef(0);
const Y: RealRef = RealRef(1);
const K: RealRef = RealRef(2);
const STEPS: IntegerRef = IntegerRef(0);
const FLAG: BooleanRef = BooleanRef(0);

const fn real(
    name: &'static str,
    causality: Causality,
    variability: Variability,
    initial: Option<Initial>,
    start: Option<f64>,
) -> VariableInfo<f64> {
    VariableInfo {
        name,
        causality,
        variability,
        initial,
        start,
        min: None,
        max: None,
    }
}

static INFO: ModelInfo = ModelInfo {
    model_identifier: "Integrator",
    guid: "{fuzz-integrator}",
    reals: &[
        real(
            "u",
            Causality::Input,
            Variability::Continuous,
            None,
            Some(0.0),
        ),
        real(
            "y",
            Causality::Output,
            Variability::Continuous,
            Some(Initial::Calculated),
            None,
        ),
        real(
            "k",
            Causality::Parameter,
            Variability::Tunable,
            Some(Initial::Exact),
            Some(1.0),
        ),
    ],
    integers: &[VariableInfo {
        name: "steps",
        causality: Causality::Output,
        variability: Variability::Discrete,
        initial: Some(Initial::Calculated),
        start: None,
        min: None,
        max: None,
    }],
    booleans: &[VariableInfo {
        name: "flag",
        causality: Causality::Parameter,
        variability: Variability::Fixed,
        initial: Some(Initial::Exact),
        start: Some(false),
        min: None,
        max: None,
    }],
    log_categories: &[
        "logEvents",
        "logStatusWarning",
        "logStatusDiscard",
        "logStatusError",
        "logStatusFatal",
        "logAll",
    ],
};

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Integrator {
    y: f64,
    steps: i32,
}

impl Integrator {
    fn publish(&self, vars: &mut Variables) {
        vars.set_real(Y, self.y);
        vars.set_integer(STEPS, self.steps);
    }
}

impl Model for Integrator {
    fn info() -> &'static ModelInfo {
        &INFO
    }
    fn new() -> Self {
        Integrator { y: 0.0, steps: 0 }
    }
    fn calculate_outputs(
        &mut self,
        v: &mut Variables,
        _: f64,
        _: &mut Logger,
    ) -> Result<(), Reject> {
        self.publish(v);
        Ok(())
    }
    fn exit_initialization(
        &mut self,
        v: &mut Variables,
        _: f64,
        log: &mut Logger,
    ) -> Result<(), Reject> {
        let k = v.real(K);
        if !k.is_finite() || v.boolean(FLAG) {
            return Err(log.error(format_args!("k = {k} must be finite and flag false")));
        }
        self.publish(v);
        Ok(())
    }
    fn do_step(
        &mut self,
        v: &mut Variables,
        t: f64,
        h: f64,
        log: &mut Logger,
    ) -> Result<(), Reject> {
        let u = v.real(U);
        if u == 3.15 {
            panic!("forced panic at t = {t}");
        }
        if u == -3.15 {
            return Err(log.reject(Fmi2Status::Fatal, format_args!("forced fatal at t = {t}")));
        }
        let y = self.y + v.real(K) * u * h;
        if !y.is_finite() {
            return Err(log.error(format_args!("y would become {y}; nothing changed")));
        }
        self.y = y;
        self.steps = self.steps.wrapping_add(1);
        self.publish(v);
        Ok(())
    }
}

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

/// Table B2 of `shared/spec/fmi2-cs.md`, transcribed by hand for the states this layer has
/// (stepFailed, stepCanceled and stepInProgress cannot be entered): instantiated,
/// initializationMode, stepComplete, terminated, error. In the fatal state only
/// fmi2FreeInstance remains.
const B2: &[(&[Call], &str)] = &[
    (
        &[Call::SetDebugLogging, Call::FreeInstance, Call::Reset],
        "xxxxx",
    ),
    (
        &[Call::SetupExperiment, Call::EnterInitializationMode],
        "x....",
    ),
    (&[Call::ExitInitializationMode], ".x..."),
    (&[Call::Terminate], "..x.."),
    (
        &[
            Call::GetReal,
            Call::GetInteger,
            Call::GetBoolean,
            Call::GetString,
        ],
        ".xxxx",
    ),
    (
        &[
            Call::SetReal,
            Call::SetInteger,
            Call::SetBoolean,
            Call::SetString,
        ],
        "xxx..",
    ),
    (
        &[
            Call::GetFmuState,
            Call::SetFmuState,
            Call::FreeFmuState,
            Call::SerializedFmuStateSize,
            Call::SerializeFmuState,
            Call::DeSerializeFmuState,
        ],
        "xxxxx",
    ),
    (&[Call::GetDirectionalDerivative], ".xxxx"),
    (&[Call::SetRealInputDerivatives], "xxx.."),
    (&[Call::GetRealOutputDerivatives], "..xxx"),
    (&[Call::DoStep], "..x.."),
    (&[Call::CancelStep], "....."),
    (
        &[
            Call::GetStatus,
            Call::GetRealStatus,
            Call::GetIntegerStatus,
            Call::GetBooleanStatus,
            Call::GetStringStatus,
        ],
        "..xx.",
    ),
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
                    call.allowed_in(*state),
                    mark == 'x',
                    "{call:?} in {state:?}"
                );
            }
            assert_eq!(
                call.allowed_in(State::Fatal),
                *call == Call::FreeInstance,
                "{call:?} in Fatal"
            );
        }
    }
    assert_eq!(
        seen,
        Call::ALL.len(),
        "every call is in the transcription once"
    );
}

#[test]
fn every_state_and_call_of_the_table_on_the_test_model() {
    let n = walk_state_table(&fixture());
    assert_eq!(n, State::ALL.len() * Call::ALL.len());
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
