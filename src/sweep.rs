//! The `sweep` command: many closed-loop runs over a grid and/or Monte Carlo samples of any
//! parameters, in parallel over the cores, one metrics row per run. A run whose FMU refuses a
//! call is recorded as failed with the FMU's reason; the sweep goes on.

use std::fmt::Write as _;
use std::time::{Duration, Instant};

use anyhow::{Result, anyhow, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::cosim::{Master, Outcome, RunError};
use crate::fmu::VarType;
use crate::output::exact;
use crate::spec::{RunSpec, Setting, Which, parse_name, qualified};

/// How an axis takes its values.
#[derive(Clone, Debug, PartialEq)]
pub enum Axis {
    /// Every listed value (a grid axis given as `V1,V2,...`).
    List(Vec<f64>),
    /// `count` evenly spaced values from `start` to `stop`, ends included (a grid axis given
    /// as `START:STOP:COUNT`), computed on demand so that no axis length costs memory.
    Linspace {
        /// First value.
        start: f64,
        /// Last value.
        stop: f64,
        /// Number of values (at least 1).
        count: u64,
    },
    /// Uniform samples in [lo, hi] (a Monte Carlo axis; whole numbers for Integer variables).
    Uniform {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
}

impl Axis {
    /// Whether this is a grid axis (its values are enumerated, not drawn).
    pub fn is_grid(&self) -> bool {
        !matches!(self, Axis::Uniform { .. })
    }

    /// Number of grid values (1 for a Monte Carlo axis, which does not multiply the grid).
    pub fn count(&self) -> u64 {
        match self {
            Axis::List(v) => v.len() as u64,
            Axis::Linspace { count, .. } => *count,
            Axis::Uniform { .. } => 1,
        }
    }

    /// Grid value `i` (< [`Axis::count`]); `start + (stop − start)·i/(count − 1)`, the
    /// formula the materialized list used, so lazy and listed values are the same doubles.
    pub fn value(&self, i: u64) -> f64 {
        match self {
            Axis::List(v) => v[i as usize],
            Axis::Linspace {
                start, count: 1, ..
            } => *start,
            Axis::Linspace { start, stop, count } => {
                start + (stop - start) * i as f64 / (count - 1) as f64
            }
            Axis::Uniform { lo, .. } => *lo,
        }
    }
}

/// One swept parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// Target FMU(s).
    pub which: Which,
    /// Variable name.
    pub name: String,
    /// Its values.
    pub axis: Axis,
}

impl Param {
    /// Column name in the runs table (`m`, `plant.m`, `controller.k1`).
    pub fn column(&self) -> String {
        qualified(self.which, &self.name)
    }
}

/// The forms of a grid axis, for messages.
const GRID_FORMS: &str = "NAME=START:STOP:COUNT or NAME=V1,V2,... (e.g. m=1:50:50 or m=10,12,14)";
/// The form of a Monte Carlo axis, for messages.
const RANDOM_FORM: &str = "NAME=LO..HI (e.g. m=10..14)";

/// `part` of the axis `axis` (`--grid`, `--random`) as a number; the message names the axis
/// and the form it takes.
fn number(flag: &str, axis: &str, part: &str, forms: &str) -> Result<f64> {
    let t = part.trim();
    t.parse::<f64>().map_err(|_| {
        if t.is_empty() {
            anyhow!("{flag} `{axis}`: a value is missing; expected {forms}")
        } else {
            anyhow!("{flag} `{axis}`: `{t}` is not a number; expected {forms}")
        }
    })
}

/// Parses a grid axis: `NAME=START:STOP:COUNT` (COUNT values, ends included) or
/// `NAME=V1,V2,...`.
pub fn parse_grid(s: &str) -> Result<Param> {
    let (name, values) = s
        .split_once('=')
        .ok_or_else(|| anyhow!("--grid `{s}`: expected {GRID_FORMS}"))?;
    let (which, name) = parse_name(name)?;
    let num = |part: &str| number("--grid", s, part, GRID_FORMS);
    let parts: Vec<&str> = values.split(':').collect();
    let list = match parts.as_slice() {
        [a, b, n] => {
            let (a, b) = (num(a)?, num(b)?);
            let count: u64 = n
                .trim()
                .parse()
                .map_err(|_| anyhow!("--grid `{s}`: COUNT must be a whole number"))?;
            if count == 0 {
                bail!("--grid `{s}`: COUNT must be at least 1");
            }
            return Ok(Param {
                which,
                name,
                axis: Axis::Linspace {
                    start: a,
                    stop: b,
                    count,
                },
            });
        }
        [one] => one.split(',').map(num).collect::<Result<Vec<_>>>()?,
        _ => bail!("--grid `{s}`: expected {GRID_FORMS}"),
    };
    Ok(Param {
        which,
        name,
        axis: Axis::List(list),
    })
}

/// Parses a Monte Carlo axis: `NAME=LO..HI`.
pub fn parse_random(s: &str) -> Result<Param> {
    let (name, range) = s
        .split_once('=')
        .ok_or_else(|| anyhow!("--random `{s}`: expected {RANDOM_FORM}"))?;
    let (which, name) = parse_name(name)?;
    let (lo, hi) = range
        .split_once("..")
        .ok_or_else(|| anyhow!("--random `{s}`: expected {RANDOM_FORM}"))?;
    let num = |part: &str| number("--random", s, part, RANDOM_FORM);
    let (lo, hi) = (num(lo)?, num(hi)?);
    // Finite, ordered bounds (NaN fails too).
    if !lo.is_finite() || !hi.is_finite() || lo > hi {
        bail!("--random `{s}`: LO and HI must be finite with LO <= HI");
    }
    Ok(Param {
        which,
        name,
        axis: Axis::Uniform { lo, hi },
    })
}

/// SplitMix64: a small, well-mixed generator, so a run's draws depend only on the seed and the
/// run index, not on which thread ran it.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform double in [0, 1).
fn unit(state: &mut u64) -> f64 {
    (splitmix64(state) >> 11) as f64 / (1u64 << 53) as f64
}

/// The runs of a sweep, enumerated lazily: run `index` ↦ its values, computed on demand, so a
/// plan of any size costs the memory of its axes only. The runs are the cartesian product of the
/// grid axes (the first varying slowest), each point repeated `samples` times with fresh draws
/// of the Monte Carlo axes (once if there are none); the draws of a run depend only on the seed
/// and its index.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Per parameter: its axis and whether it is an Integer variable (whole-number draws).
    axes: Vec<(Axis, bool)>,
    /// Draws per grid point.
    repeats: u64,
    seed: u64,
    len: u64,
}

impl Plan {
    /// The plan of `params` (`integer[i]`: parameter i is an Integer variable, its draws are
    /// whole numbers, both bounds included); refuses a run count beyond 2⁶⁴.
    pub fn new(params: &[Param], integer: &[bool], samples: usize, seed: u64) -> Result<Plan> {
        let has_random = params.iter().any(|p| !p.axis.is_grid());
        let repeats = if has_random { samples.max(1) as u64 } else { 1 };
        let mut len = repeats;
        for p in params {
            len = len.checked_mul(p.axis.count()).ok_or_else(|| {
                anyhow!(
                    "the sweep has more than 2^64 runs (the product of the grid axes' counts{}):                      use fewer values per axis",
                    if has_random { " times --samples" } else { "" }
                )
            })?;
        }
        Ok(Plan {
            axes: params
                .iter()
                .zip(integer)
                .map(|(p, &i)| (p.axis.clone(), i))
                .collect(),
            repeats,
            seed,
            len,
        })
    }

    /// Number of runs.
    pub fn len(&self) -> usize {
        self.len as usize
    }

    /// Whether the plan has no run (a grid axis without values).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether parameter `i` is an Integer variable (its values are whole numbers).
    pub fn is_integer(&self, i: usize) -> bool {
        self.axes[i].1
    }

    /// The values of run `index` (< [`Plan::len`]), one per parameter.
    pub fn point(&self, index: usize) -> Vec<f64> {
        let mut v = vec![0.0; self.axes.len()];
        self.point_into(index, &mut v);
        v
    }

    /// [`Plan::point`] into `out` (one slot per parameter), without allocating.
    pub fn point_into(&self, index: usize, out: &mut [f64]) {
        let index = index as u64;
        // Mixed-radix digits of the grid point, the first grid axis varying slowest.
        let mut rest = index / self.repeats;
        for ((axis, _), slot) in self.axes.iter().zip(out.iter_mut()).rev() {
            if axis.is_grid() {
                let n = axis.count();
                *slot = axis.value(rest % n);
                rest /= n;
            }
        }
        let mut state = self.seed ^ index.wrapping_mul(0xD6E8_FEB8_6659_FD93);
        for ((axis, integer), slot) in self.axes.iter().zip(out.iter_mut()) {
            if let Axis::Uniform { lo, hi } = *axis {
                let u = unit(&mut state);
                *slot = if *integer {
                    (lo.ceil() + (u * (hi.floor() - lo.ceil() + 1.0)).floor()).min(hi.floor())
                } else {
                    lo + u * (hi - lo)
                };
            }
        }
    }
}

/// The result of one run of a sweep.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// Index in the plan.
    pub index: usize,
    /// The swept values.
    pub values: Vec<f64>,
    /// Metrics or why it failed.
    pub result: Result<Outcome, RunError>,
}

/// A planned sweep: the base run, the swept parameters and one value list per run.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The run every point starts from.
    pub base: RunSpec,
    /// The axes, grid axes first, in the order given.
    pub params: Vec<Param>,
    /// The runs, one value per parameter in `params` order, enumerated on demand.
    pub plan: Plan,
}

/// Names that set the run's time grid or metrics rather than an FMU variable.
const GRID_NAMES: [&str; 3] = ["h", "t_end", "settle_from"];

impl Sweep {
    /// Parses the axes (`--grid`, `--random` syntax), types them against the FMUs and plans
    /// the runs; refuses an empty sweep, `samples == 0` and a first point that does not
    /// resolve (a typo fails at once instead of in every run).
    pub fn prepare(
        master: &Master,
        base: RunSpec,
        grid: &[String],
        random: &[String],
        samples: usize,
        seed: u64,
    ) -> Result<Sweep> {
        let mut params: Vec<Param> = Vec::new();
        for g in grid {
            params.push(parse_grid(g)?);
        }
        for r in random {
            params.push(parse_random(r)?);
        }
        if params.is_empty() {
            bail!("nothing to sweep: give at least one --grid or --random axis");
        }
        if samples == 0 {
            bail!(
                "--samples must be at least 1 (it is the number of Monte Carlo draws per grid point)"
            );
        }
        for (i, p) in params.iter().enumerate() {
            if params[..i].iter().any(|q| q.column() == p.column()) {
                bail!("`{}` is swept twice", p.column());
            }
            // `m` sets plant.m and controller.m: with `plant.m` as another axis, one variable
            // would take two values per run and the later one would silently win.
            if let Some(q) = params[..i]
                .iter()
                .find(|q| q.name == p.name && (q.which == Which::Both || p.which == Which::Both))
            {
                let (both, one) = if q.which == Which::Both {
                    (q, p)
                } else {
                    (p, q)
                };
                bail!(
                    "the axes `{}` and `{}` overlap: `{}` sets {} on every FMU that has it, \
                     {} included, so that variable would take both axes' values; sweep either \
                     `{}` or `{}` and `{}`",
                    q.column(),
                    p.column(),
                    both.name,
                    both.name,
                    one.column(),
                    both.name,
                    qualified(Which::Plant, &both.name),
                    qualified(Which::Controller, &both.name)
                );
            }
        }
        // Integer variables take whole-number draws; the type is the one of the first FMU that
        // has the variable as a parameter or input.
        let integer: Vec<bool> = params
            .iter()
            .map(|p| {
                !is_grid_name(p)
                    && [master.controller(), master.plant()]
                        .iter()
                        .filter_map(|f| f.var(&p.name))
                        .any(|v| v.ty == VarType::Integer)
            })
            .collect();
        let plan = Plan::new(&params, &integer, samples, seed)?;
        let sweep = Sweep { base, params, plan };
        base_check(master, &sweep)?;
        Ok(sweep)
    }

    /// Column names of the swept values (`m`, `plant.m`, `controller.k1`, `h`).
    pub fn columns(&self) -> Vec<String> {
        self.params.iter().map(Param::column).collect()
    }

    /// The run description of run `index`.
    pub fn spec(&self, index: usize) -> RunSpec {
        with_values(&self.base, &self.params, &self.plan.point(index))
    }

    /// Runs run `index` on the calling thread. A run that cannot be set up or whose FMU
    /// refuses a call is a failed result, never an error of the sweep.
    pub fn run_one(&self, master: &Master, index: usize) -> RunResult {
        let result = match self.spec(index).resolve(master) {
            Ok(cfg) => master.run(&cfg, &format!("-{index}"), |_| {}),
            Err(e) => Err(RunError {
                side: None,
                call: "setup".into(),
                t: None,
                status: format!("{e:#}"),
                messages: Vec::new(),
            }),
        };
        RunResult {
            index,
            values: self.plan.point(index),
            result,
        }
    }
}

fn is_grid_name(p: &Param) -> bool {
    p.which == Which::Both && GRID_NAMES.contains(&p.name.as_str())
}

fn base_check(master: &Master, sweep: &Sweep) -> Result<()> {
    if sweep.plan.is_empty() {
        sweep.base.resolve(master).map(|_| ())
    } else {
        sweep.spec(0).resolve(master).map(|_| ())
    }
}

/// Largest chunk of [`run`] (runs): its results take a few MB.
const MAX_CHUNK: usize = 1 << 16;

/// Wall time a chunk of [`run`] should last at least: the chunk grows until it does, so that
/// the pool's wait for its slowest thread at the end of each chunk (long on a loaded machine,
/// where a thread may wait a time slice to run) stays a small share.
const CHUNK_SECONDS: f64 = 1.0;

/// Seconds between two plain progress lines (stderr not a terminal).
const PROGRESS_EVERY: f64 = 2.0;

/// Runs the whole plan on the current rayon pool, one chunk of runs after the other in index
/// order (chunks that grow to a second's work, at most 65 536 runs); each chunk's results go
/// to `on_chunk` in run order and are then dropped, so the memory a sweep holds is one chunk
/// of results whatever its length (what `on_chunk` keeps
/// is its own). Progress: a bar on a terminal, else a plain `sweep progress: ...` line on
/// stderr after the first chunk and then every 2 s; nothing if `quiet`. Stops at the first
/// error of `on_chunk`.
pub fn run(
    master: &Master,
    sweep: &Sweep,
    quiet: bool,
    mut on_chunk: impl FnMut(&[RunResult]) -> Result<()>,
) -> Result<Duration> {
    use std::io::IsTerminal as _;
    let total = sweep.plan.len();
    let terminal = std::io::stderr().is_terminal();
    let bar = if quiet || !terminal {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} runs ({per_sec}, eta {eta}) {msg}",
        )
        .expect("valid progress template"),
    );
    // The first chunk is one run per thread, so that the first progress line comes after
    // about one run's time; the next ones double until one lasts CHUNK_SECONDS.
    let threads = rayon::current_num_threads().max(1);
    let mut chunk = threads;
    let start = Instant::now();
    let mut printed: Option<Instant> = None;
    let mut failed = 0usize;
    let mut done = 0usize;
    while done < total {
        let end = total.min(done + chunk);
        let chunk_start = Instant::now();
        let results: Vec<RunResult> = (done..end)
            .into_par_iter()
            .map(|index| {
                let r = sweep.run_one(master, index);
                if r.result.is_err() {
                    bar.set_message("(some runs failed)");
                }
                bar.inc(1);
                r
            })
            .collect();
        failed += results.iter().filter(|r| r.result.is_err()).count();
        if chunk_start.elapsed().as_secs_f64() < CHUNK_SECONDS {
            chunk = (2 * chunk).min(MAX_CHUNK);
        }
        on_chunk(&results)?;
        done = end;
        if !quiet
            && !terminal
            && printed.is_none_or(|t| t.elapsed().as_secs_f64() >= PROGRESS_EVERY)
        {
            let secs = start.elapsed().as_secs_f64();
            let rate = done as f64 / secs.max(1e-9);
            eprintln!(
                "sweep progress: {done}/{total} runs ({:.1} %), {failed} failed, {secs:.1} s, \
                 {rate:.1} runs/s, eta {:.0} s",
                100.0 * done as f64 / total as f64,
                (total - done) as f64 / rate
            );
            printed = Some(Instant::now());
        }
    }
    let wall = start.elapsed();
    bar.finish_and_clear();
    Ok(wall)
}

fn with_values(base: &RunSpec, params: &[Param], values: &[f64]) -> RunSpec {
    let mut spec = base.clone();
    for (p, v) in params.iter().zip(values) {
        if is_grid_name(p) {
            match p.name.as_str() {
                "h" => spec.h = *v,
                "t_end" => spec.t_end = *v,
                _ => spec.settle_from = *v,
            }
            continue;
        }
        spec.settings.push(Setting {
            which: p.which,
            name: p.name.clone(),
            value: exact(*v),
        });
    }
    spec
}

/// The metric columns of the runs table, in order (the names `crane_dobc` uses too): the
/// Table 1 measures, then the settling time ts that `tune` minimizes.
pub const METRIC_COLUMNS: [&str; 8] = [
    "tr",
    "tr_strict",
    "theta_max_deg",
    "theta_res_deg",
    "e_max",
    "F_max",
    "phi_err_max",
    "ts",
];

/// The metric values of an outcome in [`METRIC_COLUMNS`] order (`None`: never reached, never
/// settled, or φ̃max of a law without observer).
pub fn metric_values(o: &Outcome) -> [Option<f64>; METRIC_COLUMNS.len()] {
    let [tr, tr_strict, theta_max, theta_res, e_max, f_max, phi_err] = o.metrics.cells(o.observer);
    [
        tr,
        tr_strict,
        theta_max,
        theta_res,
        e_max,
        f_max,
        phi_err,
        o.settling_time,
    ]
}

/// The cells of a failed run's row in a runs table: every metric empty.
pub fn empty_metric_cells() -> String {
    ",".repeat(METRIC_COLUMNS.len())
}

/// File name of the axes sidecar that `sweep` writes beside `runs.csv`.
pub const AXES_FILE: &str = "runs.axes.json";

/// The axes sidecar of `runs.csv` (what a table reloaded from the CSV needs to be reported
/// again, e.g. by `crane_dobc.report(pd.read_csv(...), axes=folder)`): per swept column its
/// kind (`grid` or `random`) and type (`Integer` or `Real`), the run count, and the failed
/// runs grouped by cause (the CSV holds each failed run's reason, not its cause).
pub fn axes_json(sweep: &Sweep, table: &crate::report::Table) -> String {
    let axes: Vec<serde_json::Value> = sweep
        .params
        .iter()
        .enumerate()
        .map(|(i, p)| {
            serde_json::json!({
                "name": p.column(),
                "kind": if p.axis.is_grid() { "grid" } else { "random" },
                "type": if sweep.plan.is_integer(i) { "Integer" } else { "Real" },
            })
        })
        .collect();
    let mut causes = serde_json::Map::new();
    for (run, failure) in table.run.iter().zip(&table.failure) {
        if let Some((cause, _)) = failure {
            causes
                .entry(cause.clone())
                .or_insert_with(|| serde_json::Value::Array(Vec::new()))
                .as_array_mut()
                .expect("an array")
                .push((*run).into());
        }
    }
    let doc = serde_json::json!({
        "runs": table.run.len(),
        "axes": axes,
        "failure_causes": causes,
    });
    let mut text = serde_json::to_string_pretty(&doc).expect("JSON of plain values");
    text.push('\n');
    text
}

/// The header line of the runs table (`run,<axes>,status,<metrics>,reason`).
pub fn runs_csv_header(params: &[Param]) -> String {
    let mut out = String::from("run");
    for p in params {
        let _ = write!(out, ",{}", p.column());
    }
    out.push_str(",status");
    for c in METRIC_COLUMNS {
        let _ = write!(out, ",{c}");
    }
    out.push_str(",reason\n");
    out
}

/// Appends the rows of `results` to the runs table text `out`: the swept values, status,
/// metrics and reason.
pub fn push_runs_csv_rows(out: &mut String, results: &[RunResult]) {
    for r in results {
        let _ = write!(out, "{}", r.index);
        for v in &r.values {
            let _ = write!(out, ",{}", exact(*v));
        }
        match &r.result {
            Ok(o) => {
                out.push_str(",ok");
                for v in metric_values(o) {
                    let _ = write!(out, ",{}", v.map(exact).unwrap_or_default());
                }
                out.push_str(",\n");
            }
            Err(e) => {
                let _ = writeln!(
                    out,
                    ",failed{},\"{}\"",
                    empty_metric_cells(),
                    table_reason(e)
                );
            }
        }
    }
}

/// The runs table: one row per run with the swept values, status, metrics and reason.
pub fn runs_csv(params: &[Param], results: &[RunResult]) -> String {
    let mut out = runs_csv_header(params);
    push_runs_csv_rows(&mut out, results);
    out
}

/// Bytes the shortest round-trip text of a double takes at most (`-2.2250738585072014e-308`).
const NUMBER_BYTES: u128 = 24;

/// Bytes of memory the result table of `runs` runs over `params` axes takes
/// ([`crate::report::Table`], reserved to its length: the run id, one value per axis, the
/// seven metric cells and the failure cell of each run), not counting the text of failed
/// runs' reasons; the results themselves are held one chunk at a time ([`run`]).
pub fn table_bytes(runs: usize, params: usize) -> u128 {
    use std::mem::size_of;
    let per_run = size_of::<usize>()
        + params * size_of::<f64>()
        + METRIC_COLUMNS.len() * size_of::<Option<f64>>()
        + size_of::<Option<(String, String)>>();
    runs as u128 * per_run as u128
}

/// Bytes of `runs.csv` for `runs` runs over `params` axes, at most, if every run completes
/// (each number at its longest; a failed run's row holds its reason instead of the metrics).
pub fn runs_csv_bytes(runs: usize, params: usize) -> u128 {
    let header = 64 + 32 * params as u128;
    let per_row = 20 // run id
        + (1 + NUMBER_BYTES) * params as u128
        + ",failed".len() as u128
        + (1 + NUMBER_BYTES) * METRIC_COLUMNS.len() as u128
        + 2; // ",\n"
    header + runs as u128 * per_row
}

/// Bytes of memory a command that keeps every run's result (`envelope`) needs beyond the
/// table: the results (each with its values) and its CSV text, built whole.
pub fn kept_results_bytes(runs: usize, params: usize) -> u128 {
    let per_run = std::mem::size_of::<RunResult>() + params * std::mem::size_of::<f64>();
    runs as u128 * per_run as u128 + runs_csv_bytes(runs, params)
}

/// Refuses, before anything runs, a sweep of `runs` runs over `params` axes whose result
/// table ([`table_bytes`], plus [`kept_results_bytes`] if `keep_results`) exceeds half of the
/// available memory or whose `csv` file ([`runs_csv_bytes`]) exceeds the free disk of its
/// folder, naming the run count and the bytes needed and available. A machine that does not
/// say what it has is not refused.
pub fn check_size(
    runs: usize,
    params: usize,
    csv: &std::path::Path,
    keep_results: bool,
) -> Result<()> {
    let gb = |b: u128| b as f64 / 1e9;
    let table = table_bytes(runs, params)
        + if keep_results {
            kept_results_bytes(runs, params)
        } else {
            0
        };
    if let Some(avail) = crate::output::memory_available()
        && table > avail as u128 / 2
    {
        bail!(
            "the sweep has {runs} runs: its result table needs {:.1} GB ({table} bytes) of \
             memory, more than half of the {:.1} GB available (MemAvailable {avail} bytes): use \
             fewer grid values or --samples, or split the sweep",
            gb(table),
            gb(avail as u128)
        );
    }
    let need = runs_csv_bytes(runs, params);
    let dir = csv.parent().unwrap_or(std::path::Path::new("."));
    if let Some(free) = crate::output::free_bytes(dir)
        && need > free as u128
    {
        bail!(
            "the sweep has {runs} runs: {} needs up to {:.1} GB ({need} bytes), and {} has \
             {:.1} GB ({free} bytes) free: use fewer grid values or --samples, or another --out",
            csv.display(),
            gb(need),
            dir.display(),
            gb(free as u128)
        );
    }
    Ok(())
}

/// A failed run's reason as the runs table holds it: one line, `"` replaced by `'` so the CSV
/// cell can be quoted.
pub fn table_reason(e: &RunError) -> String {
    e.reason().replace('"', "'").replace(['\n', '\r'], " ")
}

/// Percentile `p` (0..=100) of sorted values, linear between ranks (numpy's default).
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let pos = p / 100.0 * (n - 1) as f64;
            let i = (pos.floor() as usize).min(n - 2);
            let frac = pos - i as f64;
            sorted[i] + frac * (sorted[i + 1] - sorted[i])
        }
    }
}

/// What failed, for grouping failures: `controller fmi2DoStep`, `setup`.
pub fn failure_cause(e: &RunError) -> String {
    match e.side {
        Some(s) => format!("{s} {}", e.call),
        None => e.call.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_and_random_axes_parse() {
        let p = parse_grid("plant.m=1:50:3").unwrap();
        assert_eq!(
            (0..3).map(|i| p.axis.value(i)).collect::<Vec<_>>(),
            [1.0, 25.5, 50.0]
        );
        assert_eq!(p.column(), "plant.m");
        let p = parse_grid("disturbance=0,1,2,3").unwrap();
        assert_eq!(p.axis, Axis::List(vec![0.0, 1.0, 2.0, 3.0]));
        let p = parse_random("l=0.5..10").unwrap();
        assert_eq!(p.axis, Axis::Uniform { lo: 0.5, hi: 10.0 });
        assert!(parse_grid("m=1:2").is_err());
        assert!(parse_random("m=5..1").is_err());
    }

    #[test]
    fn plan_is_a_product_and_draws_are_reproducible() {
        let params = vec![
            parse_grid("m=1,2").unwrap(),
            parse_grid("l=1,2,3").unwrap(),
            parse_random("pd=1..30").unwrap(),
            parse_random("disturbance=0..3").unwrap(),
        ];
        let integer = [false, false, false, true];
        let a = lazy(&params, &integer, 5, 42);
        assert_eq!(a.len(), 2 * 3 * 5);
        assert_eq!(a, lazy(&params, &integer, 5, 42));
        assert_ne!(a, lazy(&params, &integer, 5, 43));
        assert_eq!((a[0][0], a[0][1]), (1.0, 1.0));
        assert_eq!((a[5][0], a[5][1]), (1.0, 2.0));
        assert_eq!((a[29][0], a[29][1]), (2.0, 3.0));
        assert!(a.iter().all(|v| (1.0..=30.0).contains(&v[2])));
        assert!(a.iter().all(|v| [0.0, 1.0, 2.0, 3.0].contains(&v[3])));
        // Without Monte Carlo axes each grid point runs once.
        assert_eq!(lazy(&params[..2], &integer[..2], 5, 1).len(), 6);
    }

    /// The materialized plan of the sweep before it was enumerated lazily (kept as the reference
    /// of [`Plan`]): the cartesian product of the grid axes, each point repeated `samples`
    /// times with fresh draws of the Monte Carlo axes (once if there are none). Each entry holds
    /// one value per parameter, in `params` order. `integer[i]` says whether parameter i is an
    /// Integer variable (its draws are whole numbers, both bounds included).
    fn materialized_plan(
        params: &[Param],
        integer: &[bool],
        samples: usize,
        seed: u64,
    ) -> Vec<Vec<f64>> {
        let grid: Vec<usize> = (0..params.len())
            .filter(|&i| params[i].axis.is_grid())
            .collect();
        let has_random = grid.len() < params.len();
        let repeats = if has_random { samples.max(1) } else { 1 };
        let points: usize = grid
            .iter()
            .map(|&i| match &params[i].axis {
                Axis::List(v) => v.len(),
                Axis::Linspace { count, .. } => *count as usize,
                Axis::Uniform { .. } => 1,
            })
            .product();
        let mut runs = Vec::with_capacity(points * repeats);
        for p in 0..points {
            // Mixed-radix digits of p, the first grid axis varying slowest.
            let mut values = vec![0.0; params.len()];
            let mut rest = p;
            for &i in grid.iter().rev() {
                let v = list(&params[i].axis);
                values[i] = v[rest % v.len()];
                rest /= v.len();
            }
            for _ in 0..repeats {
                let mut state = seed ^ ((runs.len() as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93));
                let mut v = values.clone();
                for (i, param) in params.iter().enumerate() {
                    if let Axis::Uniform { lo, hi } = param.axis {
                        let u = unit(&mut state);
                        v[i] = if integer[i] {
                            (lo.ceil() + (u * (hi.floor() - lo.ceil() + 1.0)).floor())
                                .min(hi.floor())
                        } else {
                            lo + u * (hi - lo)
                        };
                    }
                }
                runs.push(v);
            }
        }
        runs
    }

    /// A grid axis's values as the old parser listed them.
    fn list(axis: &Axis) -> Vec<f64> {
        match axis {
            Axis::List(v) => v.clone(),
            Axis::Linspace { start, stop, count } => {
                let (a, b, n) = (*start, *stop, *count as usize);
                match n {
                    1 => vec![a],
                    _ => (0..n)
                        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
                        .collect(),
                }
            }
            Axis::Uniform { .. } => unreachable!("a Monte Carlo axis has no list"),
        }
    }

    fn lazy(params: &[Param], integer: &[bool], samples: usize, seed: u64) -> Vec<Vec<f64>> {
        let plan = Plan::new(params, integer, samples, seed).unwrap();
        (0..plan.len()).map(|i| plan.point(i)).collect()
    }

    #[test]
    fn the_lazy_plan_is_the_materialized_one_in_the_same_order() {
        type Case<'a> = (Vec<&'a str>, Vec<&'a str>, Vec<bool>, usize);
        let cases: Vec<Case> = vec![
            (vec!["m=1:50:7"], vec![], vec![false], 3),
            (
                vec!["m=1:50:7", "l=0.5,1,2.5"],
                vec![],
                vec![false, false],
                1,
            ),
            (
                vec!["law=1,2,3", "l=1:10:4", "h=0.001:0.002:1"],
                vec![],
                vec![true, false, false],
                9,
            ),
            (
                vec!["m=10:14:3"],
                vec!["pd=1..30", "disturbance=0..3"],
                vec![false, false, true],
                5,
            ),
            (vec![], vec!["m=1..50"], vec![false], 11),
            (
                vec!["m=-3:3:5", "l=2:1:3"],
                vec!["k1=0.5..2"],
                vec![false, false, false],
                4,
            ),
        ];
        for (grid, random, integer, samples) in cases {
            let mut params: Vec<Param> = grid.iter().map(|g| parse_grid(g).unwrap()).collect();
            params.extend(random.iter().map(|r| parse_random(r).unwrap()));
            for seed in [1, 42] {
                let old = materialized_plan(&params, &integer, samples, seed);
                let new = lazy(&params, &integer, samples, seed);
                assert!(!old.is_empty());
                // bit for bit, order included
                let bits = |p: &[Vec<f64>]| {
                    p.iter()
                        .map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                        .collect::<Vec<_>>()
                };
                assert_eq!(bits(&new), bits(&old), "{grid:?} {random:?} seed {seed}");
            }
        }
    }

    #[test]
    fn a_huge_plan_costs_nothing_until_asked() {
        let params = [
            parse_grid("m=1:50:100000").unwrap(),
            parse_grid("l=1:10:100000").unwrap(),
        ];
        let plan = Plan::new(&params, &[false, false], 100, 1).unwrap();
        assert_eq!(plan.len(), 10_000_000_000);
        assert_eq!(plan.point(0), vec![1.0, 1.0]);
        assert_eq!(plan.point(plan.len() - 1), vec![50.0, 10.0]);
        // run 100001: the second m, the second l
        let i = 100_000 + 1;
        assert_eq!(
            plan.point(i),
            vec![1.0 + 49.0 / 99_999.0, 1.0 + 9.0 / 99_999.0]
        );
        let too_many = [
            parse_grid("m=1:50:4294967296").unwrap(),
            parse_grid("l=1:10:4294967296").unwrap(),
        ];
        let e = Plan::new(&too_many, &[false, false], 1, 1).unwrap_err();
        assert!(e.to_string().contains("more than 2^64 runs"), "{e}");
    }

    #[test]
    fn the_table_estimate_is_what_the_table_reserves() {
        use crate::report::Table;
        use std::mem::size_of;
        let params = [
            parse_grid("m=1,2").unwrap(),
            parse_random("l=1..2").unwrap(),
        ];
        let runs = 1000;
        let t = Table::with_capacity(&params, runs);
        let reserved = t.run.capacity() * size_of::<usize>()
            + t.axes
                .iter()
                .map(|a| a.values.capacity() * size_of::<f64>())
                .sum::<usize>()
            + t.metrics
                .iter()
                .map(|c| c.capacity() * size_of::<Option<f64>>())
                .sum::<usize>()
            + t.failure.capacity() * size_of::<Option<(String, String)>>();
        assert_eq!(table_bytes(runs, params.len()), reserved as u128);
    }

    #[test]
    fn an_oversized_sweep_is_refused_with_the_bytes() {
        let dir = std::env::temp_dir();
        let e = check_size(10_000_000_000, 2, &dir.join("runs.csv"), false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("10000000000 runs"), "{e}");
        assert!(
            e.contains(&format!("({} bytes)", table_bytes(10_000_000_000, 2))),
            "{e}"
        );
        assert!(e.contains("MemAvailable"), "{e}");
        check_size(1000, 2, &dir.join("runs.csv"), false).unwrap();
        let kept = check_size(10_000_000_000, 2, &dir.join("envelope.csv"), true)
            .unwrap_err()
            .to_string();
        let need = table_bytes(10_000_000_000, 2) + kept_results_bytes(10_000_000_000, 2);
        assert!(kept.contains(&format!("({need} bytes)")), "{kept}");
    }

    #[test]
    fn axis_errors_name_the_axis_and_the_form() {
        for (text, want) in [
            (
                "m=",
                "--grid `m=`: a value is missing; expected NAME=START:STOP:COUNT",
            ),
            (
                "m=1,x",
                "--grid `m=1,x`: `x` is not a number; expected NAME=START:STOP:COUNT",
            ),
            ("m=1:y:3", "--grid `m=1:y:3`: `y` is not a number"),
        ] {
            let e = parse_grid(text).unwrap_err().to_string();
            assert!(e.contains(want), "{e}");
        }
        let e = parse_random("m=..2").unwrap_err().to_string();
        assert!(
            e.contains("--random `m=..2`: a value is missing; expected NAME=LO..HI"),
            "{e}"
        );
    }

    #[test]
    fn percentiles_interpolate_like_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 100.0), 4.0);
        assert_eq!(percentile(&v, 50.0), 2.5);
        assert!((percentile(&v, 95.0) - 3.85).abs() < 1e-12);
    }
}
