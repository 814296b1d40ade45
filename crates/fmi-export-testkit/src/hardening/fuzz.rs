//! Seeded random call sequences with hostile arguments, every call checked against the state
//! table and the layer's guarantees.

use std::ffi::{CStr, CString, c_char, c_int};
use std::fmt;
use std::ptr::{null, null_mut};

use fmi_export::ffi;
use fmi_export::inspect;
use fmi_export::instance::{Model, Snapshot};
use fmi_export::state::{Call, Interface, State};
use fmi_export::types::*;
use fmi_export::variables::check_set;
use fmi_export::{BooleanRef, IntegerRef, RealRef, fnv1a};

use super::{Fixture, category_of, message_problem};
use crate::driver::{Driver, UNSET_EVENT_INFO, model_bytes};
use crate::recorder::{Recorder, callbacks};
use crate::rng::Rng;

/// How many sequences, from which seed. [`FuzzConfig::from_env`] lets `FUZZ_SEED`,
/// `FUZZ_SEQUENCES` and `FUZZ_FIRST` (index of the first sequence, to replay one that
/// failed) override the test's defaults.
#[derive(Debug, Clone, Copy)]
pub struct FuzzConfig {
    pub seed: u64,
    pub sequences: u64,
    pub first: u64,
    /// Calls per sequence: uniform in 1..=max_len.
    pub max_len: usize,
}

fn parse_u64(s: &str) -> Option<u64> {
    let s = s.trim().replace('_', "");
    match s.strip_prefix("0x") {
        Some(hex) => u64::from_str_radix(hex, 16).ok(),
        None => s.parse().ok(),
    }
}

impl FuzzConfig {
    pub fn from_env(seed: u64, sequences: u64) -> Self {
        let var = |n: &str| std::env::var(n).ok().and_then(|v| parse_u64(&v));
        FuzzConfig {
            seed: var("FUZZ_SEED").unwrap_or(seed),
            sequences: var("FUZZ_SEQUENCES").unwrap_or(sequences),
            first: var("FUZZ_FIRST").unwrap_or(0),
            max_len: 40,
        }
    }
}

/// [`fuzz`] for a model that neither panics nor fails fatally (an FMU crate's): nothing
/// panicked or returned fmi2Fatal, and a run of at least `sequences` (what the environment
/// does not override) made every pair but the unreachable fatal row and enough clean steps.
pub fn assert_fuzz_clean<M: Model>(name: &str, fx: &Fixture<M>, seed: u64) {
    const SEQUENCES: u64 = 100_000;
    let report = fuzz(fx, FuzzConfig::from_env(seed, SEQUENCES));
    println!("{name}: {report}");
    assert_eq!(report.panics_caught, 0, "{report}");
    assert_eq!(report.by_status[Fmi2Status::Fatal as usize], 0, "{report}");
    if report.sequences >= SEQUENCES {
        let missing = report.missing_pairs();
        assert!(
            missing.iter().all(|(s, _)| *s == State::Fatal),
            "{missing:?}"
        );
        // A Model Exchange step takes six calls in the right states, a CS step two.
        let enough = match fx.interface {
            Interface::CoSimulation => 50_000,
            Interface::ModelExchange => 15_000,
        };
        assert!(report.steps_ok > enough, "{report}");
    }
}

/// What a fuzz run did.
#[derive(Debug, Clone)]
pub struct FuzzReport {
    pub interface: Interface,
    pub sequences: u64,
    pub calls: u64,
    /// Calls by returned status (OK, Warning, Discard, Error, Fatal, Pending).
    pub by_status: [u64; 6],
    /// Calls by (state before the call, call), indexed as State::ALL × Call::ALL.
    pub pairs: [[u64; Call::ALL.len()]; State::ALL.len()],
    pub steps_ok: u64,
    pub restores_compared: u64,
    pub instantiations: u64,
    pub hostile_instantiations: u64,
    pub panics_caught: u64,
}

impl FuzzReport {
    fn new(interface: Interface) -> Self {
        FuzzReport {
            interface,
            sequences: 0,
            calls: 0,
            by_status: [0; 6],
            pairs: [[0; Call::ALL.len()]; State::ALL.len()],
            steps_ok: 0,
            restores_compared: 0,
            instantiations: 0,
            hostile_instantiations: 0,
            panics_caught: 0,
        }
    }

    /// The (state, call) pairs of the fuzzed interface's states never made.
    pub fn missing_pairs(&self) -> Vec<(State, Call)> {
        let mut out = Vec::new();
        for (i, s) in State::ALL.iter().enumerate() {
            if !self.interface.states().contains(s) {
                continue;
            }
            for (j, c) in Call::ALL.iter().enumerate() {
                if self.pairs[i][j] == 0 {
                    out.push((*s, *c));
                }
            }
        }
        out
    }
}

impl fmt::Display for FuzzReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let all = self.interface.states().len() * Call::ALL.len();
        let covered = all - self.missing_pairs().len();
        write!(
            f,
            "{} sequences, {} calls (OK {}, Warning {}, Discard {}, Error {}, Fatal {}), {} successful steps, \
             {} restores compared with a clean witness, {} instantiations + {} hostile \
             fmi2Instantiate calls, {} panics caught, state-table pairs made {covered}/{all} ({:?})",
            self.sequences,
            self.calls,
            self.by_status[0],
            self.by_status[1],
            self.by_status[2],
            self.by_status[3],
            self.by_status[4],
            self.steps_ok,
            self.restores_compared,
            self.instantiations,
            self.hostile_instantiations,
            self.panics_caught,
            self.interface,
        )
    }
}

/// `buf`'s pointer for a call that passes `n` elements, or NULL when the call is to pass none
/// or `n` is more than `buf` holds.
fn array_ptr<T>(null: bool, buf: &mut [T], n: usize) -> *mut T {
    if null || n > buf.len() {
        null_mut()
    } else {
        buf.as_mut_ptr()
    }
}

/// A live FMU state the fuzzer made (its pool, its checkpoint, its probe), for comparisons.
/// Only states this model's fmi2GetFMUstate or fmi2DeSerializeFMUstate made, and not yet
/// freed, are passed here.
fn snapshot<'s, M: Model>(s: Fmi2FmuState) -> &'s Snapshot<M> {
    // SAFETY: see above; the fuzzer frees a state only after its last use here.
    unsafe { inspect::snapshot::<M>(s) }.expect("a live FMU state of this model")
}

fn state_index(s: State) -> usize {
    State::ALL.iter().position(|x| *x == s).unwrap_or(0)
}
fn call_index(c: Call) -> usize {
    Call::ALL.iter().position(|x| *x == c).unwrap_or(0)
}

/// Relative frequency of each call among the random (not "progress") operations.
const CALL_WEIGHTS: &[(Call, usize)] = &[
    (Call::DoStep, 12),
    (Call::SetReal, 10),
    (Call::GetReal, 5),
    (Call::SetInteger, 4),
    (Call::GetInteger, 2),
    (Call::SetBoolean, 2),
    (Call::GetBoolean, 2),
    (Call::SetString, 1),
    (Call::GetString, 1),
    (Call::GetFmuState, 4),
    (Call::SetFmuState, 4),
    (Call::FreeFmuState, 2),
    (Call::SerializedFmuStateSize, 2),
    (Call::SerializeFmuState, 3),
    (Call::DeSerializeFmuState, 4),
    (Call::SetDebugLogging, 2),
    (Call::SetupExperiment, 2),
    (Call::EnterInitializationMode, 2),
    (Call::ExitInitializationMode, 2),
    (Call::Terminate, 1),
    (Call::Reset, 1),
    (Call::GetDirectionalDerivative, 1),
    (Call::SetRealInputDerivatives, 1),
    (Call::GetRealOutputDerivatives, 1),
    (Call::CancelStep, 1),
    (Call::GetStatus, 1),
    (Call::GetRealStatus, 1),
    (Call::GetIntegerStatus, 1),
    (Call::GetBooleanStatus, 1),
    (Call::GetStringStatus, 1),
    (Call::EnterEventMode, 3),
    (Call::NewDiscreteStates, 5),
    (Call::EnterContinuousTimeMode, 3),
    (Call::CompletedIntegratorStep, 2),
    (Call::SetTime, 6),
    (Call::SetContinuousStates, 6),
    (Call::GetDerivatives, 5),
    (Call::GetEventIndicators, 2),
    (Call::GetContinuousStates, 2),
    (Call::GetNominalsOfContinuousStates, 2),
];

/// Reals a hostile importer passes.
const NASTY_REALS: &[f64] = &[
    f64::NAN,
    -f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e300,
    -1e300,
    f64::MAX,
    f64::MIN,
    0.0,
    -0.0,
    f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    1e-300,
    -1.0,
    1.0,
    2.0,
    1.5,
    3.15,
    -3.15,
    1e6,
];
const NASTY_INTS: &[i32] = &[
    i32::MIN,
    i32::MIN + 1,
    -1,
    0,
    1,
    2,
    3,
    4,
    5,
    7,
    100,
    i32::MAX,
];
/// Counts that cannot be real arrays: only ever passed with NULL pointers.
const HUGE_COUNTS: &[usize] = &[
    1 << 20,
    1 << 40,
    isize::MAX as usize,
    isize::MAX as usize + 1,
    usize::MAX,
];
const JUNK_CATEGORIES: &[&CStr] = &[
    c"logNonsense",
    c"%s%s%s%s%n",
    c"#r0# and ##",
    c"",
    c"logall",
    c"LOGEVENTS",
];

/// How the arrays of a get or set call are passed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Arrays {
    /// Both arrays as long as the count.
    Valid,
    NullVr,
    NullValue,
    /// Count 0 with both NULL (legal: nothing to do).
    EmptyNull,
    /// A count no array can have, both NULL.
    HugeNull(usize),
}

struct Checkpoint {
    state: Fmi2FmuState,
    blob: Vec<u8>,
    bytes: Vec<u8>,
}

/// State of the call before it was made.
struct Before {
    state: State,
    bytes: Vec<u8>,
}

struct Fuzzer<'a, M: Model> {
    fx: &'a Fixture<M>,
    cfg: FuzzConfig,
    rng: Rng,
    d: Driver<M>,
    /// Second instance: restores the checkpoints' serialized copies, and frees states.
    witness: Driver<M>,
    /// A persistent FMU state, overwritten in place by fmi2GetFMUstate to compare states.
    probe: Fmi2FmuState,
    /// Live FMU states made by the fuzzed instance.
    pool: Vec<Fmi2FmuState>,
    /// Serialized states made by the fuzzed instance.
    blobs: Vec<Vec<u8>>,
    checkpoint: Option<Checkpoint>,
    /// Which declared log categories are enabled (mirrors fmi2SetDebugLogging).
    log_on: Vec<bool>,
    /// The declared log categories as C strings.
    declared: Vec<CString>,
    /// Model bytes of a fresh instance.
    fresh: Vec<u8>,
    /// Output bits of a clean initialization and one clean step.
    expected: Vec<u64>,
    /// Clean steps made in this sequence (index into `input_values`).
    k: usize,
    seq: u64,
    trace: Vec<String>,
    report: FuzzReport,
}

/// Runs `cfg.sequences` seeded random call sequences on one instance of `M` (re-made only
/// when a sequence frees it or it failed fatally). Every call is checked: an illegal one
/// returns fmi2Error and logs "illegal call sequence"; a refused (Error) or discarded call
/// leaves model, variables and clock unchanged (FMU states taken before and after compare
/// equal byte for byte); state transitions of successful calls are the table's; values read
/// back are the values stored; every non-OK status comes with a message in the matching
/// category (when enabled), and no message is sent in a disabled category or contains an
/// unescaped '#'. After each sequence: fmi2SetFMUstate to a checkpoint taken during it
/// gives the same next steps as a second instance that deserialized the checkpoint's blob
/// and never saw the sequence; fmi2Reset gives the fresh instance's state; a clean
/// initialization and step give the clean result. Panics with the seed, the sequence and
/// its calls at the first violation.
pub fn fuzz<M: Model>(fx: &Fixture<M>, cfg: FuzzConfig) -> FuzzReport {
    let mut f = Fuzzer::new(fx, cfg);
    for i in cfg.first..cfg.first.saturating_add(cfg.sequences) {
        f.sequence(i);
    }
    f.close()
}

impl<'a, M: Model> Fuzzer<'a, M> {
    fn new(fx: &'a Fixture<M>, cfg: FuzzConfig) -> Self {
        let d = fx.driver();
        let fresh = d.model_bytes();
        let expected = fx.clean_run(1);
        let witness = fx.driver();
        let mut probe: Fmi2FmuState = null_mut();
        // SAFETY: live instance; out-pointer to a null state.
        let st = unsafe { ffi::get_fmu_state::<M>(witness.c, &mut probe) };
        assert_eq!(st, Fmi2Status::Ok);
        Fuzzer {
            fx,
            cfg,
            rng: Rng::new(cfg.seed),
            d,
            witness,
            probe,
            pool: Vec::new(),
            blobs: Vec::new(),
            checkpoint: None,
            log_on: vec![true; M::info().log_categories.len()],
            declared: M::info()
                .log_categories
                .iter()
                .map(|c| CString::new(*c).expect("no NUL in a category name"))
                .collect(),
            fresh,
            expected,
            k: 0,
            seq: 0,
            trace: Vec::new(),
            report: FuzzReport::new(fx.interface),
        }
    }

    fn close(self) -> FuzzReport {
        let mut p = self.probe;
        // SAFETY: live instance and a state this model made.
        let st = unsafe { ffi::free_fmu_state::<M>(self.witness.c, &mut p) };
        assert_eq!(st, Fmi2Status::Ok);
        self.report.clone()
    }

    #[track_caller]
    fn ensure(&self, ok: bool, what: impl FnOnce() -> String) {
        if !ok {
            let tail = self.trace.len().saturating_sub(80);
            panic!(
                "fuzz violation in sequence {} (replay: FUZZ_SEED={:#x} FUZZ_FIRST={} FUZZ_SEQUENCES=1): {}\ncalls of the sequence:\n  {}",
                self.seq,
                self.cfg.seed,
                self.seq,
                what(),
                self.trace[tail..].join("\n  ")
            );
        }
    }

    fn sequence(&mut self, i: u64) {
        self.seq = i;
        self.rng = Rng::new(self.cfg.seed ^ i.wrapping_mul(0xD1B5_4A32_D192_ED03));
        self.rng.next_u64();
        self.trace.clear();
        self.k = 0;
        let len = 1 + self.rng.below(self.cfg.max_len);
        for _ in 0..len {
            let state = self.d.state();
            let progress = match state {
                State::StepComplete | State::EventMode | State::ContinuousTimeMode => 35,
                // Rarely entered: stay long enough to make every call there.
                State::Terminated => 30,
                State::Fatal => 15,
                _ => 55,
            };
            if self.rng.chance(progress) {
                self.progress();
            } else if self.rng.below(1000) < 5 {
                self.hostile_instantiate();
            } else if self.rng.below(1000) < 3 {
                self.reinstantiate();
            } else {
                // Mostly calls the table allows here, so that the deeper states are
                // fuzzed too; the rest are anything.
                // (In the fatal state nothing of the list is allowed: anything, then.)
                let legal = self.rng.chance(70) && state != State::Fatal;
                let choices: Vec<(Call, usize)> = CALL_WEIGHTS
                    .iter()
                    .copied()
                    .filter(|(c, _)| !legal || c.allowed(self.fx.interface, state))
                    // The other interface's functions are only refused: rarely made.
                    .map(|(c, w)| match c.interface() {
                        Some(i) if i != self.fx.interface => (c, 1),
                        _ => (c, w),
                    })
                    .collect();
                let total: usize = choices.iter().map(|(_, w)| w).sum();
                let mut r = self.rng.below(total);
                for (call, w) in choices {
                    if r < w {
                        self.random_call(call);
                        break;
                    }
                    r -= w;
                }
            }
        }
        self.finish();
        self.report.sequences += 1;
    }

    /// Model bytes of the fuzzed instance now, through the probe FMU state.
    fn bytes(&mut self) -> Vec<u8> {
        if self.d.state() == State::Fatal {
            return self.d.with_core(model_bytes);
        }
        // SAFETY: live instance; the probe is a live state of this model, overwritten.
        let st = unsafe { ffi::get_fmu_state::<M>(self.d.c, &mut self.probe) };
        self.ensure(st == Fmi2Status::Ok, || {
            format!("fmi2GetFMUstate for a comparison returned {st:?}")
        });
        model_bytes(snapshot::<M>(self.probe).core())
    }

    /// The Integer values (or, unless `integers`, the Boolean ones as 0 or 1) the core holds
    /// at `vrs`.
    fn stored_ints(&self, integers: bool, vrs: &[u32]) -> Vec<c_int> {
        self.d.with_core(|core| {
            vrs.iter()
                .map(|vr| {
                    if integers {
                        core.vars.integer(IntegerRef(*vr))
                    } else {
                        c_int::from(core.vars.boolean(BooleanRef(*vr)))
                    }
                })
                .collect()
        })
    }

    fn before(&mut self) -> Before {
        let bytes = self.bytes();
        self.d.log.take();
        Before {
            state: self.d.state(),
            bytes,
        }
    }

    fn logging(&self, category: &str) -> bool {
        let cats = M::info().log_categories;
        let on = |name: &str| {
            cats.iter()
                .position(|c| *c == name)
                .is_some_and(|i| self.log_on[i])
        };
        on(category) || on("logAll")
    }

    /// The checks every call gets. `expect` is the state a successful call leads to.
    fn after(&mut self, call: Call, pre: &Before, st: Fmi2Status, desc: String, expect: State) {
        self.trace
            .push(format!("[{:?}] {desc} -> {st:?}", pre.state));
        let msgs = self.d.log.take();
        let now = self.d.state();
        self.report.calls += 1;
        self.report.by_status[st as usize] += 1;
        self.report.pairs[state_index(pre.state)][call_index(call)] += 1;
        for m in &msgs {
            if m.text.contains("internal error (panic") {
                self.report.panics_caught += 1;
            }
            let problem = message_problem(m, self.fx.may_panic).or_else(|| {
                (!self.logging(&m.category))
                    .then(|| format!("sent although {} is disabled", m.category))
            });
            self.ensure(problem.is_none(), || format!("message {m:?}: {problem:?}"));
        }
        if st != Fmi2Status::Ok && self.logging(category_of(st as c_int)) {
            self.ensure(msgs.iter().any(|m| m.status == st as c_int), || {
                format!("{st:?} without a logged reason: {msgs:?}")
            });
        }
        if !call.allowed(self.fx.interface, pre.state) {
            self.ensure(st == Fmi2Status::Error, || {
                "an illegal call was not refused".into()
            });
            if self.logging("logStatusError") {
                self.ensure(
                    msgs.iter()
                        .any(|m| m.text.contains("illegal call sequence")),
                    || format!("no 'illegal call sequence' logged: {msgs:?}"),
                );
            }
        }
        match st {
            // fmi2Warning is a success that logged why (checked above), e.g. the controller's
            // first communication step that differs from its sample_period.
            Fmi2Status::Ok | Fmi2Status::Warning => self.ensure(now == expect, || {
                format!("state after success ({st:?}) is {now:?}, expected {expect:?}")
            }),
            Fmi2Status::Discard => {
                self.ensure(now == pre.state, || format!("Discard moved to {now:?}"))
            }
            Fmi2Status::Error => {
                let want = if pre.state == State::Fatal {
                    State::Fatal
                } else {
                    State::Error
                };
                self.ensure(now == want, || format!("state after Error is {now:?}"));
            }
            Fmi2Status::Fatal => {
                self.ensure(self.fx.may_fail_fatally, || {
                    "fmi2Fatal from a model that must never fail fatally".into()
                });
                self.ensure(now == State::Fatal, || {
                    format!("state after Fatal is {now:?}")
                });
            }
            _ => self.ensure(false, || format!("status {st:?} is never returned")),
        }
        let pure = matches!(
            call,
            Call::GetFmuState
                | Call::FreeFmuState
                | Call::SerializedFmuStateSize
                | Call::SerializeFmuState
                | Call::DeSerializeFmuState
                | Call::SetDebugLogging
                | Call::GetStatus
                | Call::GetRealStatus
                | Call::GetIntegerStatus
                | Call::GetBooleanStatus
                | Call::GetStringStatus
                | Call::GetString
                | Call::GetNominalsOfContinuousStates
                | Call::GetEventIndicators
                | Call::CompletedIntegratorStep
        ) || (matches!(
            call,
            Call::GetReal | Call::GetInteger | Call::GetBoolean | Call::GetContinuousStates
        ) && !matches!(
            // Reads there bring the calculated outputs up to date first.
            pre.state,
            State::InitializationMode | State::EventMode | State::ContinuousTimeMode
        ));
        let succeeded = matches!(st, Fmi2Status::Ok | Fmi2Status::Warning);
        if !succeeded || pure {
            let bytes = self.bytes();
            self.ensure(bytes == pre.bytes, || {
                format!("the call returned {st:?} but changed the model, variables or clock")
            });
        }
    }

    /// Makes one call with the checks every call gets ([`Fuzzer::after`]): if it succeeds, the
    /// instance must be in `expect` (`None`: where it was). Its status.
    fn checked(
        &mut self,
        call: Call,
        desc: String,
        expect: Option<State>,
        make: impl FnOnce() -> Fmi2Status,
    ) -> Fmi2Status {
        let pre = self.before();
        let st = make();
        self.after(call, &pre, st, desc, expect.unwrap_or(pre.state));
        st
    }

    fn real(&mut self) -> f64 {
        match self.rng.below(10) {
            0..=3 => self.rng.pick(NASTY_REALS),
            4..=6 => {
                let v = (self.fx.input_values)(self.rng.below(100));
                v[self.rng.below(v.len())]
            }
            _ => self.rng.uniform(-20.0, 20.0),
        }
    }

    fn int(&mut self) -> i32 {
        if self.rng.chance(60) {
            self.rng.pick(NASTY_INTS)
        } else {
            self.rng.next_u64() as i32
        }
    }

    /// Value references for a type with `n` variables: mostly valid, some just past the
    /// end or far out, repeats allowed.
    fn vrs(&mut self, n: usize) -> Vec<u32> {
        let len = self.rng.pick(&[0, 1, 1, 1, 2, 3, 5, 8]);
        (0..len)
            .map(|_| match self.rng.below(20) {
                0..=15 if n > 0 => self.rng.below(n) as u32,
                16 => n as u32,
                17 => u32::MAX,
                18 => 1 << 31,
                _ => (n + 1 + self.rng.below(1000)) as u32,
            })
            .collect()
    }

    /// Value references for a set call: like [`Fuzzer::vrs`], but mostly of variables that
    /// may be set in the current state, so that sets get past the checks often enough.
    fn settable_vrs<T>(&mut self, info: &[fmi_export::info::VariableInfo<T>]) -> Vec<u32> {
        let mut vrs = self.vrs(info.len());
        if self.rng.chance(60) {
            let state = self.d.state();
            let ok: Vec<u32> = (0..info.len() as u32)
                .filter(|vr| check_set(&info[*vr as usize], state).is_ok())
                .collect();
            if !ok.is_empty() {
                for vr in vrs.iter_mut() {
                    if self.rng.chance(90) {
                        *vr = self.rng.pick(&ok);
                    }
                }
            }
        }
        vrs
    }

    fn arrays(&mut self, len: usize) -> Arrays {
        match self.rng.below(20) {
            0 if len > 0 => Arrays::NullVr,
            1 if len > 0 => Arrays::NullValue,
            2 => Arrays::EmptyNull,
            3 => Arrays::HugeNull(self.rng.pick(HUGE_COUNTS)),
            _ => Arrays::Valid,
        }
    }

    /// Pointers and count for `vrs` and `values` as `mode` says.
    fn raw<T, U>(mode: Arrays, vrs: &[T], values: *mut U) -> (*const T, usize, *mut U) {
        match mode {
            Arrays::Valid => (vrs.as_ptr(), vrs.len(), values),
            Arrays::NullVr => (null(), vrs.len(), values),
            Arrays::NullValue => (vrs.as_ptr(), vrs.len(), null_mut()),
            Arrays::EmptyNull => (null(), 0, null_mut()),
            Arrays::HugeNull(n) => (null(), n, null_mut()),
        }
    }

    fn random_call(&mut self, call: Call) {
        let info = M::info();
        let c = self.d.c;
        match call {
            Call::GetReal => {
                let vrs = self.vrs(info.reals.len());
                let mode = self.arrays(vrs.len());
                let mut out = vec![0.5f64; vrs.len()];
                let (vp, n, op) = Self::raw(mode, &vrs, out.as_mut_ptr());
                let desc = format!("GetReal {vrs:?} {mode:?}");
                // SAFETY: live instance; non-null arrays hold `n` elements.
                let st = self.checked(call, desc, None, || unsafe {
                    ffi::get_real::<M>(c, vp, n, op)
                });
                if st == Fmi2Status::Ok && mode == Arrays::Valid {
                    let want: Vec<u64> = self.d.with_core(|core| {
                        vrs.iter()
                            .map(|vr| core.vars.real(RealRef(*vr)).to_bits())
                            .collect()
                    });
                    let got: Vec<u64> = out.iter().map(|v| v.to_bits()).collect();
                    self.ensure(got == want, || format!("read {out:?}"));
                }
            }
            Call::GetInteger | Call::GetBoolean => {
                let n_vars = if call == Call::GetInteger {
                    info.integers.len()
                } else {
                    info.booleans.len()
                };
                let vrs = self.vrs(n_vars);
                let mode = self.arrays(vrs.len());
                let mut out = vec![-7 as c_int; vrs.len()];
                let (vp, n, op) = Self::raw(mode, &vrs, out.as_mut_ptr());
                let pre = self.before();
                // SAFETY: live instance; non-null arrays hold `n` elements.
                let st = unsafe {
                    if call == Call::GetInteger {
                        ffi::get_integer::<M>(c, vp, n, op)
                    } else {
                        ffi::get_boolean::<M>(c, vp, n, op)
                    }
                };
                self.after(
                    call,
                    &pre,
                    st,
                    format!("{call:?} {vrs:?} {mode:?}"),
                    pre.state,
                );
                if st == Fmi2Status::Ok && mode == Arrays::Valid {
                    let want = self.stored_ints(call == Call::GetInteger, &vrs);
                    self.ensure(out == want, || format!("read {out:?}, stored {want:?}"));
                }
            }
            Call::SetReal => {
                let vrs = self.settable_vrs(info.reals);
                let mut values: Vec<f64> = (0..vrs.len()).map(|_| self.real()).collect();
                self.set_reals(vrs, &mut values);
            }
            Call::SetInteger | Call::SetBoolean => {
                let vrs = if call == Call::SetInteger {
                    self.settable_vrs(info.integers)
                } else {
                    self.settable_vrs(info.booleans)
                };
                let mut values: Vec<c_int> = (0..vrs.len()).map(|_| self.int()).collect();
                let mode = self.arrays(vrs.len());
                let (vp, n, value) = Self::raw(mode, &vrs, values.as_mut_ptr());
                let desc = format!("{call:?} {vrs:?}={values:?} {mode:?}");
                // SAFETY: live instance; non-null arrays hold `n` elements.
                let st = self.checked(call, desc, None, || unsafe {
                    if call == Call::SetInteger {
                        ffi::set_integer::<M>(c, vp, n, value)
                    } else {
                        ffi::set_boolean::<M>(c, vp, n, value)
                    }
                });
                if st == Fmi2Status::Ok && mode == Arrays::Valid {
                    let stored = self.stored_ints(call == Call::SetInteger, &vrs);
                    for (i, vr) in vrs.iter().enumerate() {
                        let last = vrs.iter().rposition(|x| x == vr).unwrap_or(i);
                        let want = if call == Call::SetInteger {
                            values[last]
                        } else {
                            c_int::from(values[last] != 0)
                        };
                        self.ensure(stored[i] == want, || {
                            format!("stored {stored:?} after setting {values:?}")
                        });
                    }
                }
            }
            Call::GetString | Call::SetString => {
                let vrs = self.vrs(3);
                let mut strings: Vec<Fmi2String> = vec![c"a %s #".as_ptr(); vrs.len()];
                let mode = self.arrays(vrs.len());
                let (vp, n, sp) = Self::raw(mode, &vrs, strings.as_mut_ptr());
                let desc = format!("{call:?} {vrs:?} {mode:?}");
                // SAFETY: live instance; non-null arrays hold `n` elements.
                self.checked(call, desc, None, || unsafe {
                    if call == Call::GetString {
                        ffi::get_string::<M>(c, vp, n, sp)
                    } else {
                        ffi::set_string::<M>(c, vp, n, sp)
                    }
                });
            }
            Call::DoStep => {
                let now = self.d.clock().now;
                let t = match self.rng.below(20) {
                    0 => self.rng.pick(NASTY_REALS),
                    1 => now + self.rng.pick(&[1.0, -1.0, 1e-6, -1e-6]) * self.fx.h,
                    2 => now + 1e-12 * now.abs().max(1.0),
                    _ => now,
                };
                let h = self.step_size();
                self.step(t, h);
            }
            Call::GetFmuState => self.get_fmu_state(),
            Call::SetFmuState => {
                let s = if self.pool.is_empty() || self.rng.chance(5) {
                    null_mut()
                } else {
                    self.pool[self.rng.below(self.pool.len())]
                };
                self.set_fmu_state(s);
            }
            Call::FreeFmuState => self.free_fmu_state(),
            Call::SerializedFmuStateSize => {
                let s = self.some_state();
                let mut size = 0usize;
                let size_ptr: *mut usize = if self.rng.chance(5) {
                    null_mut()
                } else {
                    &mut size
                };
                let pre = self.before();
                // SAFETY: live instance; `s` null or a live state; `size_ptr` null or valid.
                let st = unsafe { ffi::serialized_fmu_state_size::<M>(c, s, size_ptr) };
                let desc = format!("SerializedFMUstateSize {s:?} size_ptr {size_ptr:?}");
                self.after(call, &pre, st, desc, pre.state);
                if st == Fmi2Status::Ok {
                    self.ensure(size > 40, || format!("size {size}"));
                }
            }
            Call::SerializeFmuState => self.serialize(),
            Call::DeSerializeFmuState => self.deserialize(),
            Call::SetDebugLogging => self.set_debug_logging(),
            Call::SetupExperiment => {
                let tol_def = self.rng.below(2) as Fmi2Boolean;
                let tol = self.real();
                let start = if self.rng.chance(70) {
                    0.0
                } else {
                    self.real()
                };
                let stop_def = self.rng.below(2) as Fmi2Boolean;
                let stop = if self.rng.chance(70) {
                    start
                        + self
                            .rng
                            .pick(&[0.0, self.fx.h, 10.0 * self.fx.h, 1.0, 20.0, 1e6])
                } else {
                    self.real()
                };
                self.setup_experiment(tol_def, tol, start, stop_def, stop);
            }
            Call::EnterInitializationMode => self.simple(call),
            Call::ExitInitializationMode => self.simple(call),
            Call::Terminate => self.simple(call),
            Call::Reset => self.simple(call),
            Call::FreeInstance => self.reinstantiate(),
            Call::GetDirectionalDerivative
            | Call::SetRealInputDerivatives
            | Call::GetRealOutputDerivatives
            | Call::CancelStep => {
                let pre = self.before();
                // SAFETY: live instance.
                let st = unsafe { ffi::not_implemented::<M>(c, call) };
                self.after(call, &pre, st, format!("{call:?}"), pre.state);
            }
            Call::GetStatus
            | Call::GetRealStatus
            | Call::GetIntegerStatus
            | Call::GetBooleanStatus
            | Call::GetStringStatus => self.get_status(call),
            Call::EnterEventMode
            | Call::NewDiscreteStates
            | Call::EnterContinuousTimeMode
            | Call::CompletedIntegratorStep
            | Call::SetTime
            | Call::SetContinuousStates
            | Call::GetDerivatives
            | Call::GetEventIndicators
            | Call::GetContinuousStates
            | Call::GetNominalsOfContinuousStates => {
                self.me_call(call, true);
            }
        }
    }

    /// The continuous states the core holds now.
    fn stored_states(&self) -> Vec<f64> {
        self.d.with_core(|core| {
            M::info()
                .continuous_states
                .iter()
                .map(|s| core.vars.real(s.state))
                .collect()
        })
    }

    /// An array length for an ME call that expects `n`: mostly `n`, sometimes wrong.
    fn me_len(&mut self, n: usize, hostile: bool) -> usize {
        if !hostile || self.rng.chance(80) {
            return n;
        }
        match self.rng.below(4) {
            0 => n + 1,
            1 => n.saturating_sub(1),
            2 => 0,
            _ => self.rng.pick(HUGE_COUNTS),
        }
    }

    /// One Model Exchange call with checked outcome; `hostile` arguments or those of a
    /// clean importer (whose time step is `fx.h`).
    fn me_call(&mut self, call: Call, hostile: bool) -> Fmi2Status {
        let info = M::info();
        let c = self.d.c;
        let nx = info.continuous_states.len();
        let now = self.d.clock().now;
        let h = self.fx.h;
        let no_ptr = hostile && self.rng.chance(5);
        let pre_state = self.d.state();
        let expect = match call {
            Call::EnterEventMode => State::EventMode,
            Call::EnterContinuousTimeMode => State::ContinuousTimeMode,
            _ => pre_state,
        };
        match call {
            Call::EnterEventMode | Call::EnterContinuousTimeMode => {
                let pre = self.before();
                // SAFETY: live instance.
                let st = unsafe { ffi::enter_mode::<M>(c, call) };
                self.after(call, &pre, st, format!("{call:?}"), expect);
                st
            }
            Call::NewDiscreteStates => {
                let mut ev = UNSET_EVENT_INFO;
                let p: *mut Fmi2EventInfo = if no_ptr { null_mut() } else { &mut ev };
                let desc = format!("NewDiscreteStates null {no_ptr}");
                // SAFETY: live instance; `p` null or a writable event info.
                let st = self.checked(call, desc, Some(expect), || unsafe {
                    ffi::new_discrete_states::<M>(c, p)
                });
                if st == Fmi2Status::Ok {
                    self.ensure(
                        ev.new_discrete_states_needed == FMI2_FALSE
                            && ev.terminate_simulation == FMI2_FALSE
                            && ev.nominals_of_continuous_states_changed == FMI2_FALSE
                            && (ev.next_event_time_defined == FMI2_FALSE
                                || (ev.next_event_time_defined == FMI2_TRUE
                                    && ev.next_event_time > now)),
                        || format!("event info {ev:?} at t = {now}"),
                    );
                }
                st
            }
            Call::CompletedIntegratorStep => {
                let (mut enter, mut term) = (-1, -1);
                let pe: *mut Fmi2Boolean = if no_ptr { null_mut() } else { &mut enter };
                let desc = format!("CompletedIntegratorStep null {no_ptr}");
                // SAFETY: live instance; `pe` null or writable, `term` writable.
                let st = self.checked(call, desc, Some(expect), || unsafe {
                    ffi::completed_integrator_step::<M>(c, 1, pe, &mut term)
                });
                if st == Fmi2Status::Ok {
                    self.ensure(enter == FMI2_FALSE && term == FMI2_FALSE, || {
                        format!("enterEventMode {enter}, terminateSimulation {term}")
                    });
                }
                st
            }
            Call::SetTime => {
                let t = if !hostile {
                    now + h
                } else {
                    match self.rng.below(10) {
                        0..=1 => self.rng.pick(NASTY_REALS),
                        2 => now - h,
                        3 => now,
                        _ => now + h * self.rng.pick(&[1.0, 0.5, 2.0, 1e-6]),
                    }
                };
                let pre = self.before();
                // SAFETY: live instance.
                let st = unsafe { ffi::set_time::<M>(c, t) };
                self.after(call, &pre, st, format!("SetTime {t:e}"), expect);
                if st == Fmi2Status::Ok {
                    let got = self.d.clock().now;
                    self.ensure(got.to_bits() == t.to_bits(), || {
                        format!("clock {got} after SetTime {t}")
                    });
                }
                st
            }
            Call::SetContinuousStates => {
                let mut x = self.stored_states();
                if hostile {
                    for v in x.iter_mut() {
                        match self.rng.below(10) {
                            0 => *v = self.rng.pick(NASTY_REALS),
                            1..=3 => *v += self.rng.uniform(-1.0, 1.0),
                            _ => {}
                        }
                    }
                }
                let n = self.me_len(nx, hostile);
                let mut buf = x.clone();
                buf.resize(if n <= nx + 1 { n.max(nx) } else { nx }, 0.0);
                let p = array_ptr(no_ptr, &mut buf, n).cast_const();
                let desc = format!("SetContinuousStates {x:?} n {n} null {}", p.is_null());
                // SAFETY: live instance; `p` null or `n` readable elements.
                let st = self.checked(call, desc, Some(expect), || unsafe {
                    ffi::set_continuous_states::<M>(c, p, n)
                });
                if st == Fmi2Status::Ok {
                    let stored = self.stored_states();
                    let same = stored
                        .iter()
                        .zip(&buf)
                        .all(|(a, b)| a.to_bits() == b.to_bits());
                    self.ensure(same && n == nx, || {
                        format!("stored {stored:?} after setting {buf:?}")
                    });
                }
                st
            }
            _ => {
                let want = if call == Call::GetEventIndicators {
                    info.event_indicators
                } else {
                    nx
                };
                let n = self.me_len(want, hostile);
                let mut out = vec![0.25f64; if n <= want + 1 { n } else { 0 }];
                let p = array_ptr(no_ptr, &mut out, n);
                let desc = format!("{call:?} n {n} null {}", p.is_null());
                // SAFETY: live instance; `p` null or `n` writable elements.
                let st = self.checked(call, desc, Some(expect), || unsafe {
                    ffi::get_real_array::<M>(c, call, p, n)
                });
                if st == Fmi2Status::Ok {
                    self.ensure(n == want, || {
                        format!("{call:?} accepted n = {n}, expected {want}")
                    });
                    match call {
                        Call::GetContinuousStates => {
                            let stored = self.stored_states();
                            self.ensure(stored == out, || {
                                format!("read {out:?}, stored {stored:?}")
                            });
                        }
                        Call::GetNominalsOfContinuousStates => {
                            let nominal: Vec<f64> =
                                info.continuous_states.iter().map(|s| s.nominal).collect();
                            self.ensure(nominal == out, || format!("nominals {out:?}"));
                        }
                        _ => self.ensure(out.iter().all(|v| v.is_finite()), || {
                            format!("{call:?} gave non-finite values {out:?}")
                        }),
                    }
                }
                st
            }
        }
    }

    /// Sets the inputs of clean step `k`, one of them (one time in ten) replaced by a hostile
    /// value.
    fn set_step_inputs(&mut self) {
        let mut values = (self.fx.input_values)(self.k);
        if self.rng.chance(10) {
            let i = self.rng.below(values.len());
            values[i] = self.rng.pick(NASTY_REALS);
        }
        self.set_reals(self.fx.inputs.to_vec(), &mut values);
    }

    /// A clean Model Exchange step as [`Driver::me_step`] makes it, call by call with every
    /// check: from Event Mode through Continuous-Time Mode back to Event Mode at t + h.
    fn me_progress(&mut self) {
        let fx = self.fx;
        match self.d.state() {
            State::EventMode => {
                self.set_step_inputs();
                if self.d.state() == State::EventMode
                    && matches!(
                        self.me_call(Call::NewDiscreteStates, false),
                        Fmi2Status::Ok | Fmi2Status::Warning
                    )
                {
                    self.me_call(Call::EnterContinuousTimeMode, false);
                }
            }
            State::ContinuousTimeMode => {
                let nx = M::info().continuous_states.len();
                let x = self.stored_states();
                let mut dx = vec![0.0; nx];
                let pre = self.before();
                let st = self.d.get_array(Call::GetDerivatives, &mut dx);
                self.after(
                    Call::GetDerivatives,
                    &pre,
                    st,
                    "GetDerivatives (clean)".into(),
                    pre.state,
                );
                if st != Fmi2Status::Ok {
                    return;
                }
                if self.me_call(Call::SetTime, false) != Fmi2Status::Ok {
                    return;
                }
                let next: Vec<f64> = x.iter().zip(&dx).map(|(x, d)| x + fx.h * d).collect();
                let pre = self.before();
                let st = self.d.set_continuous_states(&next);
                self.after(
                    Call::SetContinuousStates,
                    &pre,
                    st,
                    format!("SetContinuousStates {next:?} (clean)"),
                    pre.state,
                );
                if st != Fmi2Status::Ok
                    || self.me_call(Call::CompletedIntegratorStep, false) != Fmi2Status::Ok
                    || self.me_call(Call::EnterEventMode, false) != Fmi2Status::Ok
                {
                    return;
                }
                self.report.steps_ok += 1;
                self.k += 1;
                if self.checkpoint.is_none() && self.rng.chance(20) {
                    self.take_checkpoint();
                }
            }
            _ => {}
        }
    }

    fn step_size(&mut self) -> f64 {
        let h = self.fx.h;
        if self.rng.below(1000) < self.fx.huge_steps_per_mille {
            return self.rng.pick(&[1e300, f64::MAX, 1e6]);
        }
        match self.rng.below(20) {
            0..=11 => h * self.rng.pick(&[1.0, 1.0, 1.0, 0.5, 2.0, 0.1, 1.0 + 1e-13]),
            _ => self.rng.pick(&[
                0.0,
                -0.0,
                -h,
                -1.0,
                f64::NAN,
                -f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                5e-324,
                1e-300,
                1e-12,
                f64::MIN,
            ]),
        }
    }

    fn step(&mut self, t: f64, h: f64) {
        let pre = self.before();
        let clock = self.d.clock();
        // SAFETY: live instance.
        let st = unsafe { ffi::do_step::<M>(self.d.c, t, h, self.rng.below(2) as Fmi2Boolean) };
        self.after(
            Call::DoStep,
            &pre,
            st,
            format!("DoStep t={t:e} h={h:e}"),
            State::StepComplete,
        );
        if matches!(st, Fmi2Status::Ok | Fmi2Status::Warning) {
            self.report.steps_ok += 1;
            let now = self.d.clock().now;
            self.ensure(now.to_bits() == (t + h).to_bits(), || {
                format!(
                    "clock {now} after a step from {t} over {h} (was {})",
                    clock.now
                )
            });
            self.ensure(h > 0.0 && h.is_finite(), || {
                format!("step of size {h} accepted")
            });
            let outputs: Vec<f64> = self.d.with_core(|core| {
                self.fx
                    .outputs
                    .iter()
                    .map(|vr| core.vars.real(RealRef(*vr)))
                    .collect()
            });
            self.ensure(outputs.iter().all(|v| v.is_finite()), || {
                format!("a successful step left non-finite outputs {outputs:?}")
            });
        }
    }

    fn set_reals(&mut self, vrs: Vec<u32>, values: &mut [f64]) {
        let mode = self.arrays(vrs.len());
        let (vp, n, value) = Self::raw(mode, &vrs, values.as_mut_ptr());
        let pre = self.before();
        // SAFETY: live instance; non-null arrays hold `n` elements.
        let st = unsafe { ffi::set_real::<M>(self.d.c, vp, n, value) };
        let desc = format!("SetReal {vrs:?}={values:?} {mode:?}");
        self.after(Call::SetReal, &pre, st, desc, pre.state);
        if st == Fmi2Status::Ok && mode == Arrays::Valid {
            let stored: Vec<u64> = self.d.with_core(|core| {
                vrs.iter()
                    .map(|vr| core.vars.real(RealRef(*vr)).to_bits())
                    .collect()
            });
            for (i, vr) in vrs.iter().enumerate() {
                let last = vrs.iter().rposition(|x| x == vr).unwrap_or(i);
                self.ensure(stored[i] == values[last].to_bits(), || {
                    format!("stored value of {vr} is not the last one set")
                });
            }
        }
    }

    fn simple(&mut self, call: Call) {
        let c = self.d.c;
        let pre = self.before();
        // SAFETY: live instance.
        let st = unsafe {
            match call {
                Call::EnterInitializationMode => ffi::enter_initialization_mode::<M>(c),
                Call::ExitInitializationMode => ffi::exit_initialization_mode::<M>(c),
                Call::Terminate => ffi::terminate::<M>(c),
                _ => ffi::reset::<M>(c),
            }
        };
        let expect = match call {
            Call::EnterInitializationMode => State::InitializationMode,
            Call::ExitInitializationMode => self.fx.running(),
            Call::Terminate => State::Terminated,
            _ => State::Instantiated,
        };
        self.after(call, &pre, st, format!("{call:?}"), expect);
        if call == Call::Reset && st == Fmi2Status::Ok {
            let bytes = self.bytes();
            self.ensure(bytes == self.fresh, || {
                "fmi2Reset did not give the fresh instance's state".into()
            });
        }
    }

    fn setup_experiment(
        &mut self,
        tol_def: Fmi2Boolean,
        tol: f64,
        start: f64,
        stop_def: Fmi2Boolean,
        stop: f64,
    ) {
        let pre = self.before();
        // SAFETY: live instance.
        let st =
            unsafe { ffi::setup_experiment::<M>(self.d.c, tol_def, tol, start, stop_def, stop) };
        let desc = format!(
            "SetupExperiment tol {tol_def}/{tol:e} start {start:e} stop {stop_def}/{stop:e}"
        );
        self.after(Call::SetupExperiment, &pre, st, desc, pre.state);
        if st == Fmi2Status::Ok {
            let clock = self.d.clock();
            self.ensure(
                clock.experiment_set && clock.now.to_bits() == start.to_bits(),
                || format!("clock {clock:?}"),
            );
        }
    }

    /// A live state of the pool, or (rarely, or when there is none) NULL.
    fn some_state(&mut self) -> Fmi2FmuState {
        if self.pool.is_empty() || self.rng.chance(5) {
            null_mut()
        } else {
            self.pool[self.rng.below(self.pool.len())]
        }
    }

    fn keep_or_free(&mut self, s: Fmi2FmuState) {
        if self.pool.len() < 4 {
            self.pool.push(s);
        } else {
            self.free_by_witness(s);
        }
    }

    fn free_by_witness(&mut self, s: Fmi2FmuState) {
        let mut p = s;
        // SAFETY: live instance and a live state of this model, freed once.
        let st = unsafe { ffi::free_fmu_state::<M>(self.witness.c, &mut p) };
        self.ensure(st == Fmi2Status::Ok && p.is_null(), || {
            format!("freeing a state through the witness: {st:?}")
        });
    }

    fn get_fmu_state(&mut self) {
        let reuse = !self.pool.is_empty() && self.rng.chance(35);
        let null_out = self.rng.chance(5);
        let mut s: Fmi2FmuState = if reuse {
            self.pool[self.rng.below(self.pool.len())]
        } else {
            null_mut()
        };
        let given = s;
        let out: *mut Fmi2FmuState = if null_out { null_mut() } else { &mut s };
        let pre = self.before();
        // SAFETY: live instance; `out` null or pointing to null or to a live state.
        let st = unsafe { ffi::get_fmu_state::<M>(self.d.c, out) };
        let desc = format!("GetFMUstate reuse {reuse} null_out {null_out}");
        self.after(Call::GetFmuState, &pre, st, desc, pre.state);
        if st == Fmi2Status::Ok {
            if reuse {
                self.ensure(s == given, || "a reused state was replaced".into());
            } else {
                self.ensure(!s.is_null(), || "OK without a state".into());
                self.keep_or_free(s);
            }
        } else {
            self.ensure(s == given, || "a refused call handed out a state".into());
        }
    }

    fn set_fmu_state(&mut self, s: Fmi2FmuState) {
        let expect = if s.is_null() {
            State::Error
        } else {
            snapshot::<M>(s).core().state
        };
        let want = (!s.is_null()).then(|| model_bytes(snapshot::<M>(s).core()));
        let pre = self.before();
        // SAFETY: live instance; `s` null or a live state of this model.
        let st = unsafe { ffi::set_fmu_state::<M>(self.d.c, s) };
        self.after(
            Call::SetFmuState,
            &pre,
            st,
            format!("SetFMUstate {s:?}"),
            expect,
        );
        if st == Fmi2Status::Ok {
            let bytes = self.bytes();
            self.ensure(Some(bytes) == want, || {
                "SetFMUstate did not restore the state".into()
            });
        }
    }

    fn free_fmu_state(&mut self) {
        let pick =
            (!self.pool.is_empty() && self.rng.chance(80)).then(|| self.rng.below(self.pool.len()));
        let null_out = self.rng.chance(5);
        let mut s: Fmi2FmuState = pick.map_or(null_mut(), |i| self.pool[i]);
        let out: *mut Fmi2FmuState = if null_out { null_mut() } else { &mut s };
        let pre = self.before();
        // SAFETY: live instance; `out` null or pointing to null or to a live state.
        let st = unsafe { ffi::free_fmu_state::<M>(self.d.c, out) };
        let desc = format!("FreeFMUstate {pick:?} null_out {null_out}");
        self.after(Call::FreeFmuState, &pre, st, desc, pre.state);
        if st == Fmi2Status::Ok && !null_out {
            self.ensure(s.is_null(), || {
                "the freed state pointer was not set to NULL".into()
            });
            if let Some(i) = pick {
                self.pool.swap_remove(i);
            }
        }
    }

    fn serialize(&mut self) {
        let s = self.some_state();
        let mut size = 0usize;
        if !s.is_null() && self.d.state() != State::Fatal {
            // SAFETY: live instance and state; `size` writable.
            unsafe { ffi::serialized_fmu_state_size::<M>(self.witness.c, s, &mut size) };
        }
        let (len, with_buffer) = match self.rng.below(10) {
            0 => (0, false),
            1 => (self.rng.pick(HUGE_COUNTS), false),
            2 => (size.saturating_sub(1), true),
            3 => (size + 7, true),
            _ => (size, true),
        };
        let mut buf = vec![0xA5u8; if with_buffer { len } else { 0 }];
        let p = if with_buffer {
            buf.as_mut_ptr() as *mut Fmi2Byte
        } else {
            null_mut()
        };
        let pre = self.before();
        // SAFETY: live instance; `s` null or live; `p` null or `len` writable bytes.
        let st = unsafe { ffi::serialize_fmu_state::<M>(self.d.c, s, p, len) };
        let desc = format!("SerializeFMUstate {s:?} buffer {with_buffer} {len} (needs {size})");
        self.after(Call::SerializeFmuState, &pre, st, desc, pre.state);
        if st == Fmi2Status::Ok {
            self.ensure(with_buffer && len >= size, || {
                "OK into a too small buffer".into()
            });
            buf.truncate(size);
            if self.blobs.len() < 4 {
                self.blobs.push(buf);
            } else {
                let i = self.rng.below(4);
                self.blobs[i] = buf;
            }
        }
    }

    fn deserialize(&mut self) {
        // (bytes, is a blob this FMU made unchanged)
        let (bytes, genuine): (Option<Vec<u8>>, bool) = match self.rng.below(20) {
            0 => (None, false),
            1..=9 if !self.blobs.is_empty() => (
                Some(self.blobs[self.rng.below(self.blobs.len())].clone()),
                true,
            ),
            _ if !self.blobs.is_empty() => {
                let mut b = self.blobs[self.rng.below(self.blobs.len())].clone();
                self.mutate(&mut b);
                (Some(b), false)
            }
            _ => {
                let n = self.rng.below(200);
                (
                    Some((0..n).map(|_| self.rng.next_u64() as u8).collect()),
                    false,
                )
            }
        };
        let reuse = genuine && !self.pool.is_empty() && self.rng.chance(30);
        let mut s: Fmi2FmuState = if reuse {
            self.pool[self.rng.below(self.pool.len())]
        } else {
            null_mut()
        };
        let given = s;
        let null_out = self.rng.chance(5);
        let out: *mut Fmi2FmuState = if null_out { null_mut() } else { &mut s };
        let (p, n) = match &bytes {
            Some(b) => (b.as_ptr() as *const Fmi2Byte, b.len()),
            None => (null(), self.rng.pick(&[0, 1, 64, usize::MAX])),
        };
        let pre = self.before();
        // SAFETY: live instance; `p` null or `n` readable bytes; `out` null or pointing to
        // null or to a live state.
        let st = unsafe { ffi::deserialize_fmu_state::<M>(self.d.c, p, n, out) };
        let desc = format!(
            "DeSerializeFMUstate {n} bytes genuine {genuine} reuse {reuse} null_out {null_out}"
        );
        self.after(Call::DeSerializeFmuState, &pre, st, desc, pre.state);
        if st == Fmi2Status::Ok {
            if reuse {
                self.ensure(s == given, || "a reused state was replaced".into());
            } else if genuine {
                self.keep_or_free(s);
            } else {
                // Accepted altered bytes (the checksum was fixed up): never restored, as
                // they may carry parameters no fmi2ExitInitializationMode validated.
                self.free_by_witness(s);
            }
        } else {
            self.ensure(s == given, || "a refused call handed out a state".into());
        }
    }

    /// Alters a serialized state: a flipped bit, cut, extended, or an altered payload with
    /// the checksum recomputed (so only the decoder can refuse it).
    fn mutate(&mut self, b: &mut Vec<u8>) {
        if b.is_empty() {
            return;
        }
        match self.rng.below(5) {
            0 => {
                let i = self.rng.below(b.len());
                b[i] ^= 1 << self.rng.below(8);
            }
            1 => b.truncate(self.rng.below(b.len())),
            2 => b.extend((0..1 + self.rng.below(16)).map(|_| self.rng.next_u64() as u8)),
            _ => {
                if b.len() > 8 {
                    let body = b.len() - 8;
                    for _ in 0..1 + self.rng.below(3) {
                        let i = self.rng.below(body);
                        b[i] = self.rng.next_u64() as u8;
                    }
                    let sum = fnv1a(&b[..body]).to_le_bytes();
                    b[body..].copy_from_slice(&sum);
                }
            }
        }
    }

    fn set_debug_logging(&mut self) {
        let owned = self.declared.clone();
        let declared: Vec<&CStr> = owned.iter().map(CString::as_c_str).collect();
        let on = self.rng.below(3) as Fmi2Boolean; // 2: any non-zero means on
        let mut names: Vec<*const c_char> = Vec::new();
        let mut given: Vec<Option<&CStr>> = Vec::new();
        let (p, n) = match self.rng.below(10) {
            0 => (null(), 0),
            1 => (null(), self.rng.pick(HUGE_COUNTS)),
            2 => {
                for i in 0..33 {
                    let c = declared[i % declared.len()];
                    names.push(c.as_ptr());
                    given.push(Some(c));
                }
                (names.as_ptr(), names.len())
            }
            _ => {
                for _ in 0..self.rng.below(4) {
                    let c = match self.rng.below(10) {
                        0 => None,
                        1 | 2 => Some(self.rng.pick(JUNK_CATEGORIES)),
                        _ => Some(self.rng.pick(&declared)),
                    };
                    names.push(c.map_or(null(), CStr::as_ptr));
                    given.push(c);
                }
                (names.as_ptr(), names.len())
            }
        };
        let pre = self.before();
        // SAFETY: live instance; `p` null or `n` pointers, each null or NUL-terminated.
        let st = unsafe { ffi::set_debug_logging::<M>(self.d.c, on, n, p) };
        let desc = format!("SetDebugLogging on {on} n {n} {given:?}");
        self.after(Call::SetDebugLogging, &pre, st, desc, pre.state);
        if st == Fmi2Status::Ok {
            let on = on != 0;
            if n == 0 {
                self.log_on.iter_mut().for_each(|e| *e = on);
            } else {
                for c in given.iter().flatten() {
                    let i = declared.iter().position(|d| d == c);
                    self.ensure(i.is_some(), || format!("unknown category {c:?} accepted"));
                    if let Some(i) = i {
                        self.log_on[i] = on;
                    }
                }
            }
        }
    }

    fn get_status(&mut self, call: Call) {
        let kind = self.rng.pick(&[-1, 0, 1, 2, 2, 3, 3, 4, 1000, c_int::MIN]);
        let null_value = self.rng.chance(10);
        let mut real = -1.0f64;
        let mut boolean: Fmi2Boolean = -1;
        let c = self.d.c;
        let pre = self.before();
        // SAFETY: live instance; value pointers null or to locals.
        let st = unsafe {
            match call {
                Call::GetRealStatus => {
                    let v: *mut f64 = if null_value { null_mut() } else { &mut real };
                    ffi::get_real_status::<M>(c, kind, v)
                }
                Call::GetBooleanStatus => {
                    let v: *mut Fmi2Boolean = if null_value { null_mut() } else { &mut boolean };
                    ffi::get_boolean_status::<M>(c, kind, v)
                }
                _ => ffi::get_other_status::<M>(c, call, kind),
            }
        };
        self.after(
            call,
            &pre,
            st,
            format!("{call:?} kind {kind} null {null_value}"),
            pre.state,
        );
        if st == Fmi2Status::Ok {
            match call {
                Call::GetRealStatus => {
                    let now = self.d.clock().now;
                    self.ensure(
                        ffi::status_available(call, kind) && real.to_bits() == now.to_bits(),
                        || format!("lastSuccessfulTime {real}, clock {now}"),
                    )
                }
                Call::GetBooleanStatus => self.ensure(
                    ffi::status_available(call, kind) && boolean == FMI2_FALSE,
                    || format!("terminated = {boolean}"),
                ),
                _ => self.ensure(false, || "a status kind this FMU lacks was OK".into()),
            }
        }
    }

    fn hostile_instantiate(&mut self) {
        let recorder = Box::new(Recorder::default());
        let mut functions = callbacks(&recorder);
        let guid_ok = CString::new(M::info().guid).expect("no NUL in the GUID");
        let guid_long = CString::new(format!("{}x", M::info().guid)).expect("no NUL");
        let name = self.rng.pick(&[
            Some(c"x"),
            None,
            Some(c""),
            Some(c"%s%n#"),
            Some(c"instance1"),
        ]);
        let ty = self.rng.pick(&[
            FMI2_CO_SIMULATION,
            FMI2_CO_SIMULATION,
            FMI2_MODEL_EXCHANGE,
            2,
            -1,
        ]);
        let guid: Option<&CStr> = match self.rng.below(5) {
            0 => None,
            1 => Some(c"{00000000-0000-0000-0000-000000000000}"),
            2 => Some(guid_long.as_c_str()),
            3 => Some(c""),
            _ => Some(guid_ok.as_c_str()),
        };
        let resources = self.rng.pick(&[
            None,
            Some(c"file:///tmp/x/resources"),
            Some(c"file:/tmp/x%20y/resources/"),
            Some(c"http://example.com/r"),
            Some(c"file://host/x"),
            Some(c"%zz%"),
            Some(c"file:"),
        ]);
        let fn_mode = self.rng.below(4);
        if fn_mode == 1 {
            functions.logger = None;
        }
        let fp: *const Fmi2CallbackFunctions = if fn_mode == 0 { null() } else { &functions };
        let ptr = |s: Option<&CStr>| s.map_or(null(), CStr::as_ptr);
        let supported = (ty == FMI2_CO_SIMULATION && M::info().co_simulation.is_some())
            || (ty == FMI2_MODEL_EXCHANGE && M::info().model_exchange.is_some());
        let valid = matches!(name, Some(n) if !n.is_empty())
            && supported
            && guid.is_some_and(|g| g.to_bytes() == M::info().guid.as_bytes())
            && fn_mode != 0;
        // SAFETY: every pointer is null or a NUL-terminated string / a callbacks struct
        // valid for the call; the recorder outlives the instance.
        let c = unsafe {
            ffi::instantiate::<M>(
                ptr(name),
                ty,
                ptr(guid),
                ptr(resources),
                fp,
                self.rng.below(2) as Fmi2Boolean,
                self.rng.below(2) as Fmi2Boolean,
            )
        };
        self.report.hostile_instantiations += 1;
        self.trace.push(format!(
            "Instantiate name {name:?} type {ty} guid {guid:?} resources {resources:?} functions {fn_mode} -> {c:?}"
        ));
        self.ensure(c.is_null() != valid, || {
            format!("fmi2Instantiate returned {c:?}, valid arguments: {valid}")
        });
        if !c.is_null() {
            // SAFETY: the instance just made; a step in Instantiated is refused and logged
            // (or not, without a logger callback).
            unsafe {
                let st = ffi::do_step::<M>(c, 0.0, 1.0, 0);
                self.ensure(st == Fmi2Status::Error, || format!("{st:?}"));
                ffi::free_instance::<M>(c);
            }
        }
        for m in recorder.take() {
            let problem = (m.category != category_of(m.status)).then_some("category");
            self.ensure(problem.is_none(), || format!("message {m:?}"));
        }
    }

    fn reinstantiate(&mut self) {
        let state = self.d.state();
        self.report.pairs[state_index(state)][call_index(Call::FreeInstance)] += 1;
        self.trace
            .push(format!("[{state:?}] FreeInstance; Instantiate"));
        self.d = self.fx.driver();
        self.report.instantiations += 1;
        self.log_on.iter_mut().for_each(|e| *e = true);
    }

    /// The next legal call towards stepping, or back from the error state.
    fn progress(&mut self) {
        let fx = self.fx;
        match self.d.state() {
            State::Instantiated => {
                if !self.d.clock().experiment_set || self.rng.chance(20) {
                    let stop = self
                        .rng
                        .pick(&[None, None, Some(1000.0 * fx.h), Some(20.0)]);
                    self.setup_experiment(
                        0,
                        0.0,
                        0.0,
                        stop.is_some() as Fmi2Boolean,
                        stop.unwrap_or(0.0),
                    );
                } else {
                    self.simple(Call::EnterInitializationMode);
                }
            }
            State::InitializationMode => match self.rng.below(10) {
                0..=3 => {
                    self.trace.push("configure".into());
                    (fx.configure)(&self.d);
                    self.d.log.take();
                }
                4 | 5 => {
                    let info = M::info();
                    let vr = self.rng.below(info.reals.len()) as u32;
                    let mut v = [self.real()];
                    self.set_reals(vec![vr], &mut v);
                }
                _ => {
                    self.simple(Call::ExitInitializationMode);
                    if self.d.state() == fx.running() && self.rng.chance(50) {
                        // Kept for coming back from the error state.
                        let mut s: Fmi2FmuState = null_mut();
                        let pre = self.before();
                        // SAFETY: live instance; out-pointer to a null state.
                        let st = unsafe { ffi::get_fmu_state::<M>(self.d.c, &mut s) };
                        self.after(
                            Call::GetFmuState,
                            &pre,
                            st,
                            "GetFMUstate (keep)".into(),
                            pre.state,
                        );
                        if st == Fmi2Status::Ok {
                            self.keep_or_free(s);
                        }
                    }
                }
            },
            State::StepComplete => {
                self.set_step_inputs();
                if self.d.state() == State::StepComplete {
                    let now = self.d.clock().now;
                    self.step(now, fx.h);
                    self.k += 1;
                    if self.d.state() == State::StepComplete
                        && self.checkpoint.is_none()
                        && self.rng.chance(20)
                    {
                        self.take_checkpoint();
                    }
                }
            }
            State::EventMode | State::ContinuousTimeMode => self.me_progress(),
            State::Terminated => self.simple(Call::Reset),
            State::Error => {
                let stepping: Vec<Fmi2FmuState> = self
                    .pool
                    .iter()
                    .copied()
                    .filter(|s| snapshot::<M>(*s).core().state == fx.running())
                    .collect();
                if !stepping.is_empty() && self.rng.chance(60) {
                    let s = self.rng.pick(&stepping);
                    self.set_fmu_state(s);
                } else if let Some(cp) = self.checkpoint.as_ref().filter(|_| self.rng.chance(50)) {
                    let s = cp.state;
                    self.set_fmu_state(s);
                } else {
                    self.simple(Call::Reset);
                }
            }
            State::Fatal => self.reinstantiate(),
        }
    }

    fn take_checkpoint(&mut self) {
        let mut s: Fmi2FmuState = null_mut();
        // SAFETY: live instance; out-pointer to a null state.
        let st = unsafe { ffi::get_fmu_state::<M>(self.d.c, &mut s) };
        self.ensure(st == Fmi2Status::Ok, || format!("checkpoint: {st:?}"));
        let mut size = 0usize;
        // SAFETY: live instance and state; `size` writable; buffer of that size.
        let blob = unsafe {
            let st = ffi::serialized_fmu_state_size::<M>(self.d.c, s, &mut size);
            self.ensure(st == Fmi2Status::Ok, || format!("checkpoint size: {st:?}"));
            let mut buf = vec![0u8; size];
            let st =
                ffi::serialize_fmu_state::<M>(self.d.c, s, buf.as_mut_ptr() as *mut Fmi2Byte, size);
            self.ensure(st == Fmi2Status::Ok, || format!("checkpoint blob: {st:?}"));
            buf
        };
        let bytes = model_bytes(snapshot::<M>(s).core());
        self.trace.push("checkpoint".into());
        self.checkpoint = Some(Checkpoint {
            state: s,
            blob,
            bytes,
        });
    }

    /// The checks after a sequence; leaves the instance reset, with all logging on.
    fn finish(&mut self) {
        if let Some(cp) = self.checkpoint.take() {
            if self.d.state() != State::Fatal {
                self.set_fmu_state(cp.state);
                let st = self.d.state();
                self.ensure(st == self.fx.running(), || {
                    format!("restored the checkpoint into {st:?}")
                });
                let bytes = self.bytes();
                self.ensure(bytes == cp.bytes, || {
                    "the checkpoint state was altered".into()
                });
                let ours = self.fx.continue_clean(&self.d, 3);
                let (st, w) = self.witness.deserialize(&cp.blob);
                self.ensure(st == Fmi2Status::Ok, || {
                    format!("witness deserialize: {st:?}")
                });
                let w = w.expect("a deserialized state");
                let st = self.witness.restore(&w);
                self.ensure(st == Fmi2Status::Ok, || format!("witness restore: {st:?}"));
                let theirs = self.fx.continue_clean(&self.witness, 3);
                self.witness.free_state(w);
                self.ensure(ours == theirs, || {
                    format!("after SetFMUstate {ours:?}\nclean witness {theirs:?}")
                });
                self.report.restores_compared += 1;
                self.witness.reset();
                self.witness.log.take();
            }
            self.free_by_witness(cp.state);
        }
        if self.d.state() == State::Fatal {
            let st = self.d.reset();
            self.ensure(st == Fmi2Status::Error, || {
                format!("fmi2Reset in Fatal: {st:?}")
            });
            self.reinstantiate();
        }
        self.simple(Call::Reset);
        self.ensure(self.d.state() == State::Instantiated, || {
            "reset failed".into()
        });
        // SAFETY: live instance; no categories.
        let st = unsafe { ffi::set_debug_logging::<M>(self.d.c, 1, 0, null()) };
        self.ensure(st == Fmi2Status::Ok, || format!("logging on: {st:?}"));
        self.log_on.iter_mut().for_each(|e| *e = true);
        let st = self.fx.try_init(&self.d);
        self.ensure(st == Fmi2Status::Ok, || {
            format!(
                "clean init after the sequence: {st:?} {:?}",
                self.d.log.take()
            )
        });
        let got = self.fx.continue_clean(&self.d, 1);
        let ok = got.len() == 1 && got[0].0 == Fmi2Status::Ok && got[0].1 == self.expected;
        self.ensure(ok, || format!("clean step after the sequence: {got:?}"));
        let st = self.d.reset();
        self.ensure(st == Fmi2Status::Ok, || format!("final reset: {st:?}"));
        self.d.log.take();
        for s in std::mem::take(&mut self.pool) {
            self.free_by_witness(s);
        }
        self.blobs.clear();
    }
}
