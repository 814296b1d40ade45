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
    /// Every listed value (a grid axis).
    List(Vec<f64>),
    /// Uniform samples in [lo, hi] (a Monte Carlo axis; whole numbers for Integer variables).
    Uniform {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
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

fn number(s: &str) -> Result<f64> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| anyhow!("`{}` is not a number", s.trim()))
}

/// Parses a grid axis: `NAME=START:STOP:COUNT` (COUNT values, ends included) or
/// `NAME=V1,V2,...`.
pub fn parse_grid(s: &str) -> Result<Param> {
    let (name, values) = s
        .split_once('=')
        .ok_or_else(|| anyhow!("--grid `{s}`: expected NAME=START:STOP:COUNT or NAME=V1,V2,..."))?;
    let (which, name) = parse_name(name)?;
    let parts: Vec<&str> = values.split(':').collect();
    let list = match parts.as_slice() {
        [a, b, n] => {
            let (a, b) = (number(a)?, number(b)?);
            let n: usize = n
                .trim()
                .parse()
                .map_err(|_| anyhow!("--grid `{s}`: COUNT must be a whole number"))?;
            match n {
                0 => bail!("--grid `{s}`: COUNT must be at least 1"),
                1 => vec![a],
                _ => (0..n)
                    .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
                    .collect(),
            }
        }
        [one] => one.split(',').map(number).collect::<Result<Vec<_>>>()?,
        _ => bail!("--grid `{s}`: expected START:STOP:COUNT or a comma-separated list"),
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
        .ok_or_else(|| anyhow!("--random `{s}`: expected NAME=LO..HI"))?;
    let (which, name) = parse_name(name)?;
    let (lo, hi) = range
        .split_once("..")
        .ok_or_else(|| anyhow!("--random `{s}`: expected NAME=LO..HI"))?;
    let (lo, hi) = (number(lo)?, number(hi)?);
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

/// The list of runs: the cartesian product of the grid axes, each point repeated `samples`
/// times with fresh draws of the Monte Carlo axes (once if there are none). Each entry holds
/// one value per parameter, in `params` order. `integer[i]` says whether parameter i is an
/// Integer variable (its draws are whole numbers, both bounds included).
pub fn plan(params: &[Param], integer: &[bool], samples: usize, seed: u64) -> Vec<Vec<f64>> {
    let grid: Vec<usize> = (0..params.len())
        .filter(|&i| matches!(params[i].axis, Axis::List(_)))
        .collect();
    let has_random = grid.len() < params.len();
    let repeats = if has_random { samples.max(1) } else { 1 };
    let points: usize = grid
        .iter()
        .map(|&i| match &params[i].axis {
            Axis::List(v) => v.len(),
            Axis::Uniform { .. } => 1,
        })
        .product();
    let mut runs = Vec::with_capacity(points * repeats);
    for p in 0..points {
        // Mixed-radix digits of p, the first grid axis varying slowest.
        let mut values = vec![0.0; params.len()];
        let mut rest = p;
        for &i in grid.iter().rev() {
            if let Axis::List(v) = &params[i].axis {
                values[i] = v[rest % v.len()];
                rest /= v.len();
            }
        }
        for _ in 0..repeats {
            let mut state = seed ^ ((runs.len() as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93));
            let mut v = values.clone();
            for (i, param) in params.iter().enumerate() {
                if let Axis::Uniform { lo, hi } = param.axis {
                    let u = unit(&mut state);
                    v[i] = if integer[i] {
                        (lo.ceil() + (u * (hi.floor() - lo.ceil() + 1.0)).floor()).min(hi.floor())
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
    /// One entry per run, one value per parameter in `params` order.
    pub plan: Vec<Vec<f64>>,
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
        let plan = plan(&params, &integer, samples, seed);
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
        with_values(&self.base, &self.params, &self.plan[index])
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
            values: self.plan[index].clone(),
            result,
        }
    }
}

fn is_grid_name(p: &Param) -> bool {
    p.which == Which::Both && GRID_NAMES.contains(&p.name.as_str())
}

fn base_check(master: &Master, sweep: &Sweep) -> Result<()> {
    match sweep.plan.first() {
        Some(_) => sweep.spec(0).resolve(master).map(|_| ()),
        None => sweep.base.resolve(master).map(|_| ()),
    }
}

/// Runs the whole plan on the current rayon pool with a progress bar (hidden if `quiet`).
pub fn run(master: &Master, sweep: &Sweep, quiet: bool) -> (Vec<RunResult>, Duration) {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(sweep.plan.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} runs ({per_sec}, eta {eta}) {msg}",
        )
        .expect("valid progress template"),
    );
    let start = Instant::now();
    let results: Vec<RunResult> = (0..sweep.plan.len())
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
    let wall = start.elapsed();
    bar.finish_and_clear();
    (results, wall)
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

/// The runs table: one row per run with the swept values, status, metrics and reason.
pub fn runs_csv(params: &[Param], results: &[RunResult]) -> String {
    let mut out = String::from("run");
    for p in params {
        let _ = write!(out, ",{}", p.column());
    }
    out.push_str(",status");
    for c in METRIC_COLUMNS {
        let _ = write!(out, ",{c}");
    }
    out.push_str(",reason\n");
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
    out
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
        assert_eq!(p.axis, Axis::List(vec![1.0, 25.5, 50.0]));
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
        let a = plan(&params, &integer, 5, 42);
        assert_eq!(a.len(), 2 * 3 * 5);
        assert_eq!(a, plan(&params, &integer, 5, 42));
        assert_ne!(a, plan(&params, &integer, 5, 43));
        assert_eq!((a[0][0], a[0][1]), (1.0, 1.0));
        assert_eq!((a[5][0], a[5][1]), (1.0, 2.0));
        assert_eq!((a[29][0], a[29][1]), (2.0, 3.0));
        assert!(a.iter().all(|v| (1.0..=30.0).contains(&v[2])));
        assert!(a.iter().all(|v| [0.0, 1.0, 2.0, 3.0].contains(&v[3])));
        // Without Monte Carlo axes each grid point runs once.
        assert_eq!(plan(&params[..2], &integer[..2], 5, 1).len(), 6);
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
