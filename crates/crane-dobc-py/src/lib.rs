//! `crane_dobc._native`: the Python face of the native master of `crane-dobc-fmu`. Every run
//! goes through the same library code as the CLI (`spec::RunRequest` → `RunSpec::resolve` →
//! `Master::run`, `sweep::Sweep` for the sweep plan), so the Python results are the CLI's bit
//! for bit. The FMUs are loaded once per process and pair of paths (a Dask worker loads them
//! once), and every run releases the GIL.

// Safe Rust on PyO3 and the root library: `unsafe` stays at the FFI edge.
#![forbid(unsafe_code)]

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use crane_dobc_fmu::cosim::{Config, FmiVersions, Master, Row, RunError};
use crane_dobc_fmu::fmu::{FmiVersion, Value};
use crane_dobc_fmu::options::{ChoosesFmi, Every, Kind, OptionSet, OptionValue, RUN_OPTIONS};
use crane_dobc_fmu::report::{Limits, Table, TableAxis};
use crane_dobc_fmu::spec::{Options, RunRequest, RunSpec, Setting, Which};
use crane_dobc_fmu::sweep::{self, METRIC_COLUMNS, Sweep};
use crane_dobc_fmu::{capture, output, saved};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

mod commands;

create_exception!(
    crane_dobc,
    FmuError,
    PyRuntimeError,
    "An FMU refused a call (or could not be loaded); the message carries the call, the time \
     and what the FMU logged. The error of a failed run has .call, .side, .time (the \
     communication point of the refused step; None before the loop), .stage, .messages (the \
     FMUs' log lines) and .signals (the rows up to the last accepted communication point)."
);

type Key = (PathBuf, PathBuf, FmiVersions);

/// Loaded FMU pairs of this process.
static MASTERS: Mutex<Option<HashMap<Key, Arc<Master>>>> = Mutex::new(None);

/// The master for these two FMU files as these versions, loaded on first use and kept for
/// the process.
fn master(
    py: Python<'_>,
    controller: &str,
    plant: &str,
    versions: FmiVersions,
) -> PyResult<Arc<Master>> {
    let key = (PathBuf::from(controller), PathBuf::from(plant), versions);
    py.detach(|| {
        let mut guard = MASTERS.lock().unwrap_or_else(|e| e.into_inner());
        let map = guard.get_or_insert_with(HashMap::new);
        if let Some(m) = map.get(&key) {
            return Ok(m.clone());
        }
        let m = Arc::new(Master::load_as(&key.0, &key.1, versions)?);
        map.insert(key, m.clone());
        Ok(m)
    })
    .map_err(|e: anyhow::Error| FmuError::new_err(format!("{e:#}")))
}

/// Unloads every cached FMU pair and removes this process's extraction folder (with the
/// archives extracted into it; `crane_dobc_fmu::scratch`); the package calls it at interpreter
/// exit, since a static is never dropped. A later run loads the FMUs again.
#[pyfunction]
fn release_fmus(py: Python<'_>) {
    let cached = MASTERS.lock().unwrap_or_else(|e| e.into_inner()).take();
    py.detach(move || {
        drop(cached);
        crane_dobc_fmu::scratch::remove();
    });
}

/// Number of FMU pairs this process has loaded (the tests check the cache with it).
#[pyfunction]
fn loaded_count() -> usize {
    MASTERS
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .as_ref()
        .map_or(0, HashMap::len)
}

fn value_error(e: anyhow::Error) -> PyErr {
    PyValueError::new_err(format!("{e:#}"))
}

fn get<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<T>> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => Ok(Some(v.extract::<T>().map_err(|e| {
            let e: PyErr = e.into();
            PyValueError::new_err(format!("option `{key}`: {e}"))
        })?)),
        _ => Ok(None),
    }
}

/// The run request from the options dict the Python layer builds (the run options of
/// `options::RUN_OPTIONS` by canonical name or alias, as the caller spelled them; `set` is a
/// list of `NAME=VALUE` strings). A message names the keyword the caller used.
fn request(d: &Bound<'_, PyDict>) -> PyResult<RunRequest> {
    let set: Vec<String> = get(d, "set")?.unwrap_or_default();
    let set = set
        .iter()
        .map(|s| s.parse::<Setting>())
        .collect::<anyhow::Result<Vec<_>>>()
        .map_err(value_error)?;
    Ok(RunRequest {
        config: get::<String>(d, "config")?.map(PathBuf::from),
        scenario: get(d, "scenario")?,
        options: options_in::<Every>(d)?,
        set,
    })
}

/// The run options of set `S` that `d` gives, by name or alias (one spelling each). A command
/// whose own keywords reuse an option's spelling (softstart's list `pd`) reads only the set it
/// takes.
fn options_in<S: OptionSet>(d: &Bound<'_, PyDict>) -> PyResult<Options> {
    let mut options = Options::default();
    for o in RUN_OPTIONS.iter().filter(|o| S::takes(o)) {
        let mut given = None;
        for key in o.spellings() {
            if d.get_item(key)?.is_some_and(|v| !v.is_none())
                && let Some(first) = given.replace(key)
            {
                return Err(PyValueError::new_err(format!(
                    "{first}= and {key}= are the same option ({}): give one",
                    o.name
                )));
            }
        }
        let Some(key) = given else { continue };
        let value = match o.kind {
            Kind::Integer => OptionValue::Integer(get(d, key)?.unwrap_or_default()),
            Kind::Real => OptionValue::Real(get(d, key)?.unwrap_or_default()),
            Kind::Coupling => {
                let text: String = get(d, key)?.unwrap_or_default();
                OptionValue::parse(o.kind, &text)
                    .map_err(|e| PyValueError::new_err(format!("option `{key}`: {e}")))?
            }
        };
        options.put(o.name, value).map_err(PyValueError::new_err)?;
    }
    Ok(options)
}

/// The run options of `crane_dobc_fmu::options::RUN_OPTIONS`, one dict each (name, aliases,
/// kind, unit, default, help, example, flags): the Python package derives its keyword
/// arguments, their documentation and its translation of CLI flags in messages from it.
#[pyfunction]
fn run_options<'py>(py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    RUN_OPTIONS
        .iter()
        .map(|o| {
            let d = PyDict::new(py);
            d.set_item("name", o.name)?;
            d.set_item("aliases", o.aliases.to_vec())?;
            d.set_item(
                "kind",
                match o.kind {
                    Kind::Integer => "int",
                    Kind::Real => "float",
                    Kind::Coupling => "str",
                },
            )?;
            d.set_item("unit", o.unit)?;
            d.set_item("default", o.default)?;
            d.set_item("help", o.help)?;
            d.set_item("example", o.example)?;
            d.set_item("tune", o.tune)?;
            d.set_item("selects_fmi", ChoosesFmi::takes(o))?;
            d.set_item(
                "flags",
                o.flags()
                    .iter()
                    .map(|f| format!("--{f}"))
                    .collect::<Vec<_>>(),
            )?;
            Ok(d)
        })
        .collect()
}

/// The FMU files of `d` for `versions`: `controller_fmu` and `plant_fmu` where given, else
/// the package's FMUs of the version (`packaged`, `{"2": [controller, plant], "3": [...]}`,
/// which the Python layer fills in).
fn fmus(d: &Bound<'_, PyDict>, versions: FmiVersions) -> PyResult<(String, String)> {
    let packaged: Option<HashMap<String, (String, String)>> = get(d, "packaged")?;
    let pick = |key: &str, version: FmiVersion, side: fn(&(String, String)) -> &String| {
        if let Some(given) = get::<String>(d, key)? {
            return Ok(given);
        }
        let file = packaged
            .as_ref()
            .and_then(|p| p.get(&version.number().to_string()))
            .map(|pair| side(pair).clone())
            .ok_or_else(|| {
                PyValueError::new_err(
                    "controller_fmu and plant_fmu must be given (crane_dobc fills in the \
                     packaged ones)",
                )
            })?;
        if !std::path::Path::new(&file).is_file() {
            return Err(FmuError::new_err(format!(
                "{file} is missing from the installed package; reinstall the wheel built by \
                 scripts/build-python.sh, or pass controller_fmu=/plant_fmu="
            )));
        }
        Ok(file)
    };
    Ok((
        pick("controller_fmu", versions.controller, |p| &p.0)?,
        pick("plant_fmu", versions.plant, |p| &p.1)?,
    ))
}

/// The run `d` asks for (its request and spec, each built once, so a scenario file is read
/// once) and the master of the FMUs of the versions the run asks for (`fmi`,
/// `controller_fmi`, `plant_fmi`, in the options or the scenario file).
fn loaded_spec(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
) -> PyResult<(RunRequest, RunSpec, Arc<Master>)> {
    let req = request(d)?;
    let spec = req.spec().map_err(value_error)?;
    let v = spec.versions().map_err(value_error)?;
    let (c, p) = fmus(d, v)?;
    Ok((req, spec, master(py, &c, &p, v)?))
}

/// The FMI versions of a command that takes no scenario file (paper, softstart, tune): from
/// its version options alone, whatever else `d` holds.
fn versions_of_command(d: &Bound<'_, PyDict>) -> PyResult<FmiVersions> {
    RunSpec::versions_of(&options_in::<ChoosesFmi>(d)?).map_err(value_error)
}

/// Bytes available for a trajectory in memory: half of MemAvailable (None if unknown).
fn memory_budget() -> Option<u64> {
    output::memory_available().map(|b| b / 2)
}

/// One closed-loop run: returns a dict with `metrics` (runs.csv names), `signals` (raw
/// little-endian doubles, `columns` × rows, row-major), `columns`, `units`, `params`
/// (resolved values), `steps`, `target` and `loop_seconds` (the time of the co-simulation
/// loop itself, for the benchmark).
/// The run `options` describe, resolved against the loaded FMUs (the request is kept for the
/// saved-run checks, which need to know what the caller set).
fn resolved_run(
    py: Python<'_>,
    options: &Bound<'_, PyDict>,
) -> PyResult<(RunRequest, Config, Arc<Master>)> {
    let (req, spec, m) = loaded_spec(py, options)?;
    let cfg = spec.resolve(&m).map_err(value_error)?;
    Ok((req, cfg, m))
}

#[pyfunction]
fn simulate<'py>(py: Python<'py>, options: &Bound<'py, PyDict>) -> PyResult<Bound<'py, PyDict>> {
    let keep: bool = get(options, "signals")?.unwrap_or(true);
    let (req, cfg, m) = resolved_run(py, options)?;
    let warnings =
        saved::config_warnings(&req, &cfg, &m, saved::Hint::Python).map_err(value_error)?;
    let n = cfg.steps().map_err(PyValueError::new_err)?;
    let need = (n + 1).saturating_mul(8 * Row::COLUMNS.len() as u64);
    if keep
        && let Some(budget) = memory_budget()
        && need > budget
    {
        return Err(PyValueError::new_err(format!(
            "the signals of {} rows (t_end / h = {} / {}) need {:.1} GB, more than half the \
             available memory ({:.1} GB): use a larger h, a shorter t_end, or signals=False",
            n + 1,
            cfg.t_end,
            cfg.h,
            need as f64 / 1e9,
            budget as f64 / 5e8
        )));
    }
    let (outcome, data, loop_s) = py.detach(|| {
        let start = std::time::Instant::now();
        let mut data: Vec<f64> = Vec::with_capacity(if keep {
            (n as usize + 1) * Row::COLUMNS.len()
        } else {
            0
        });
        let r = m.run(&cfg, "", |row| {
            if keep {
                data.extend_from_slice(&row.values());
            }
        });
        (r, data, start.elapsed().as_secs_f64())
    });
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) => return Err(run_error(py, &e, keep.then_some(&data[..]))),
    };
    let out = PyDict::new(py);
    let metrics = PyDict::new(py);
    for (name, v) in METRIC_COLUMNS.iter().zip(sweep::metric_values(&outcome)) {
        metrics.set_item(*name, v)?;
    }
    out.set_item("metrics", metrics)?;
    out.set_item("signals", signal_bytes(py, &data)?)?;
    out.set_item("columns", Row::COLUMNS.to_vec())?;
    out.set_item("units", Row::UNITS.to_vec())?;
    let params = PyDict::new(py);
    params.set_item("h", cfg.h)?;
    params.set_item("t_end", cfg.t_end)?;
    params.set_item("settle_from", cfg.settle_from)?;
    // Every parameter of both FMUs, set or at its start value, as the params file records them.
    for (side, which, fmu, set) in [
        (
            "controller",
            Which::Controller,
            m.controller(),
            &cfg.controller,
        ),
        ("plant", Which::Plant, m.plant(), &cfg.plant),
    ] {
        for (name, v) in &saved::every_value(fmu, which, set) {
            let key = format!("{side}.{name}");
            match v {
                Value::Real(x) => params.set_item(key, *x)?,
                Value::Integer(i) => params.set_item(key, *i)?,
                Value::Boolean(b) => params.set_item(key, *b)?,
            }
        }
    }
    out.set_item("params", params)?;
    out.set_item("guids", (m.controller().guid(), m.plant().guid()))?;
    out.set_item("params_toml", output::params_toml(&cfg, &m))?;
    out.set_item("warnings", warnings)?;
    out.set_item("steps", outcome.steps)?;
    out.set_item("target", outcome.target)?;
    out.set_item("loop_seconds", loop_s)?;
    Ok(out)
}

/// The rows' doubles as native-endian bytes (little-endian on every platform the wheel is
/// built for), written once straight into the bytes object numpy reads without a further copy.
fn signal_bytes<'py>(py: Python<'py>, data: &[f64]) -> PyResult<Bound<'py, PyBytes>> {
    #[cfg(not(target_endian = "little"))]
    compile_error!("the signals buffer is read as little-endian doubles");
    const WIDTH: usize = size_of::<f64>();
    PyBytes::new_with(py, data.len() * WIDTH, |buf| {
        for (to, v) in buf.chunks_exact_mut(WIDTH).zip(data) {
            to.copy_from_slice(&v.to_ne_bytes());
        }
        Ok(())
    })
}

/// The FmuError of a failed run, with what the Python layer turns into attributes: `call`,
/// `side` ("controller", "plant" or None), `time` (the communication point of the refused
/// step, None before the loop), `stage` ("setup", "initialization" or "step"), `messages`
/// (what the FMUs logged) and, if the rows were kept, `_signals` (the raw rows up to the last
/// accepted communication point, as `simulate` returns them) and `_last_time`.
fn run_error(py: Python<'_>, e: &RunError, rows: Option<&[f64]>) -> PyErr {
    let last = rows.and_then(|d| d.chunks_exact(Row::COLUMNS.len()).last().map(|r| r[0]));
    let partial = match (rows, last) {
        (None, _) => String::new(),
        // refused before the loop: no signals to speak of
        _ if e.t.is_none() => String::new(),
        (Some(_), Some(t)) => format!(
            "\nthe signals are partial: they end at t = {t} s, the last accepted communication \
             point"
        ),
        (Some(_), None) => "\nthe run failed before its first communication point".into(),
    };
    let err = FmuError::new_err(format!("the run failed: {e}{partial}"));
    // "setup" and "initialization" are a refused parameter (the Python layer's
    // ParameterError); the rest is an FMU that could not run.
    let stage = match (e.side, e.t, e.call.as_str()) {
        (_, Some(_), _) => "step",
        (None, None, _) => "setup",
        (Some(_), None, "fmi2Instantiate") => "instantiate",
        (Some(_), None, "fmi2Terminate") => "terminate",
        (Some(_), None, _) => "initialization",
    };
    let value = err.value(py);
    let set = || -> PyResult<()> {
        value.setattr("call", &e.call)?;
        value.setattr("side", e.side.map(|s| s.to_string()))?;
        value.setattr("time", e.t)?;
        value.setattr("stage", stage)?;
        value.setattr("status", &e.status)?;
        value.setattr("messages", e.messages.clone())?;
        value.setattr("_last_time", last)?;
        value.setattr("_signals", rows.map(|d| signal_bytes(py, d)).transpose()?)?;
        value.setattr("_columns", Row::COLUMNS.to_vec())?;
        value.setattr("_units", Row::UNITS.to_vec())?;
        Ok(())
    };
    match set() {
        Ok(()) => err,
        Err(e) => e,
    }
}

fn prepare(py: Python<'_>, options: &Bound<'_, PyDict>) -> PyResult<(Arc<Master>, Sweep)> {
    let grid: Vec<String> = get(options, "grid")?.unwrap_or_default();
    let random: Vec<String> = get(options, "random")?.unwrap_or_default();
    let samples: usize = get(options, "samples")?.unwrap_or(100);
    let seed: u64 = get(options, "seed")?.unwrap_or(1);
    let (_, base, m) = loaded_spec(py, options)?;
    base.resolve(&m).map_err(value_error)?;
    let sweep = py
        .detach(|| Sweep::prepare(&m, base, &grid, &random, samples, seed))
        .map_err(value_error)?;
    Ok((m, sweep))
}

/// What the `config` file of a sweep's options means for its runs (`saved::config_warnings`
/// on the base run): the Python layer passes each to `warnings.warn` before the sweep runs.
#[pyfunction]
fn config_warnings(py: Python<'_>, options: &Bound<'_, PyDict>) -> PyResult<Vec<String>> {
    let (req, cfg, m) = resolved_run(py, options)?;
    saved::config_warnings(&req, &cfg, &m, saved::Hint::Python).map_err(value_error)
}

/// Plans a sweep (same planner as the CLI, enumerated lazily): returns (swept columns, number
/// of grid columns, whether each column is an Integer variable, run count). Raises ValueError
/// for a bad option or axis before anything runs.
#[pyfunction]
fn plan(
    py: Python<'_>,
    options: &Bound<'_, PyDict>,
) -> PyResult<(Vec<String>, usize, Vec<bool>, usize)> {
    let (_, sweep) = prepare(py, options)?;
    let grid = sweep.params.iter().filter(|p| p.axis.is_grid()).count();
    let integer = (0..sweep.params.len())
        .map(|i| sweep.plan.is_integer(i))
        .collect();
    Ok((sweep.columns(), grid, integer, sweep.plan.len()))
}

fn check_range(sweep: &Sweep, start: usize, stop: usize) -> PyResult<()> {
    if start > stop || stop > sweep.plan.len() {
        return Err(PyValueError::new_err(format!(
            "runs {start}..{stop} are not in the sweep ({} runs)",
            sweep.plan.len()
        )));
    }
    Ok(())
}

/// The swept values of runs `start..stop`: little-endian doubles, one row of the columns of
/// `plan` per run.
#[pyfunction]
fn points<'py>(
    py: Python<'py>,
    options: &Bound<'py, PyDict>,
    start: usize,
    stop: usize,
) -> PyResult<Bound<'py, PyBytes>> {
    let (_, sweep) = prepare(py, options)?;
    check_range(&sweep, start, stop)?;
    let width = sweep.params.len();
    let mut data = vec![0.0; (stop - start) * width];
    if width > 0 {
        for (i, row) in (start..stop).zip(data.chunks_exact_mut(width)) {
            sweep.plan.point_into(i, row);
        }
    }
    signal_bytes(py, &data)
}

/// What [`run_chunk`] returns: status bytes, metric doubles, failures (run, reason, cause).
type ChunkResult<'py> = (
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
    Vec<(usize, String, String)>,
);

/// Runs the sweep's runs `start..stop` one after the other on this thread with the GIL
/// released; returns (ok: one byte per run, 1 if it completed; metrics: little-endian doubles,
/// the metrics of `METRIC_COLUMNS` per run, NaN where the CLI leaves the cell empty;
/// failures: (run, reason, cause) per failed run). A failed run is a row with its reason, never an exception.
#[pyfunction]
fn run_chunk<'py>(
    py: Python<'py>,
    options: &Bound<'py, PyDict>,
    start: usize,
    stop: usize,
) -> PyResult<ChunkResult<'py>> {
    let (m, sweep) = prepare(py, options)?;
    check_range(&sweep, start, stop)?;
    let (ok, metrics, failures) = py.detach(|| {
        let mut ok = Vec::with_capacity(stop - start);
        let mut metrics = Vec::with_capacity((stop - start) * METRIC_COLUMNS.len());
        let mut failures = Vec::new();
        for i in start..stop {
            let r = sweep.run_one(&m, i);
            match &r.result {
                Ok(o) => {
                    ok.push(1u8);
                    metrics.extend(sweep::metric_values(o).map(|v| v.unwrap_or(f64::NAN)));
                }
                Err(e) => {
                    ok.push(0u8);
                    metrics.extend([f64::NAN; METRIC_COLUMNS.len()]);
                    failures.push((i, sweep::table_reason(e), sweep::failure_cause(e)));
                }
            }
        }
        (ok, metrics, failures)
    });
    Ok((PyBytes::new(py, &ok), signal_bytes(py, &metrics)?, failures))
}

/// Bytes of memory available (MemAvailable; None where the system does not say).
#[pyfunction]
fn memory_available() -> Option<u64> {
    output::memory_available()
}

/// Draws a run's figures with the CLI's code: `path` (position, swing, force) and, for a law
/// with observer, `observer_path` (φd, its estimate and the error). `signals` are the raw
/// doubles of `simulate`.
#[pyfunction]
#[pyo3(signature = (path, title, label, signals, target, observer_path=None, observer_title=None))]
#[allow(clippy::too_many_arguments)]
fn plot_run(
    py: Python<'_>,
    path: String,
    title: String,
    label: String,
    signals: &[u8],
    target: f64,
    observer_path: Option<String>,
    observer_title: Option<String>,
) -> PyResult<()> {
    let width = Row::COLUMNS.len() * 8;
    if signals.is_empty() || !signals.len().is_multiple_of(width) {
        return Err(PyValueError::new_err(
            "signals must be the raw rows of crane_dobc.simulate",
        ));
    }
    let rows: Vec<Row> = signals
        .chunks_exact(width)
        .map(|c| {
            let v: Vec<f64> = c
                .chunks_exact(8)
                .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
                .collect();
            Row {
                t: v[0],
                x: v[1],
                x_dot: v[2],
                theta: v[3],
                theta_dot: v[4],
                force: v[5],
                phi_d_hat: v[6],
                phi_d: v[7],
                d: v[8],
                d_hat: v[9],
            }
        })
        .collect();
    py.detach(|| {
        crane_dobc_fmu::plot::response(
            std::path::Path::new(&path),
            &title,
            &[crane_dobc_fmu::plot::Series { label, rows: &rows }],
            target,
        )?;
        if let Some(obs) = observer_path {
            crane_dobc_fmu::plot::observer(
                std::path::Path::new(&obs),
                &observer_title.unwrap_or_else(|| {
                    format!("{title}: disturbance, estimate and estimation error")
                }),
                &rows,
            )?;
        }
        Ok(())
    })
    .map_err(|e: anyhow::Error| PyRuntimeError::new_err(format!("{e:#}")))
}

/// One swept axis for `report`: (name, is a grid axis, value per run).
type AxisIn = (String, bool, Vec<f64>);

/// The summary text and figures of a sweep table (the CLI's `summary.txt` and PNGs, same
/// code): returns (summary, files written).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (out, run, axes, metrics, failure, theta_res_max, e_max, figures))]
fn report(
    py: Python<'_>,
    out: Option<String>,
    run: Vec<usize>,
    axes: Vec<AxisIn>,
    metrics: Vec<Vec<Option<f64>>>,
    failure: Vec<Option<(String, String)>>,
    theta_res_max: f64,
    e_max: f64,
    figures: bool,
) -> PyResult<(String, Vec<String>)> {
    let n = run.len();
    if metrics.len() != METRIC_COLUMNS.len()
        || metrics.iter().any(|c| c.len() != n)
        || failure.len() != n
        || axes.iter().any(|a| a.2.len() != n)
    {
        return Err(PyValueError::new_err(
            "report: every column must have one value per run",
        ));
    }
    let table = Table {
        run,
        axes: axes
            .into_iter()
            .map(|(name, grid, values)| TableAxis { name, grid, values })
            .collect(),
        metrics,
        failure,
    };
    let limits = Limits {
        theta_res_max,
        e_max,
        ..Limits::default()
    };
    limits.check().map_err(PyValueError::new_err)?;
    py.detach(|| {
        let text = crane_dobc_fmu::report::summary(&table, &limits, None);
        let mut files = Vec::new();
        if let Some(dir) = out {
            let dir = PathBuf::from(dir);
            output::create_dir(&dir)?;
            std::fs::write(dir.join("summary.txt"), &text)?;
            files.push(dir.join("summary.txt"));
            if figures {
                files.extend(crane_dobc_fmu::report::figures(&dir, &table, &limits)?);
            }
        }
        Ok((
            text,
            files.iter().map(|f| f.display().to_string()).collect(),
        ))
    })
    .map_err(|e: anyhow::Error| PyRuntimeError::new_err(format!("{e:#}")))
}

/// The metric column names of the runs table.
#[pyfunction]
fn metric_columns() -> Vec<&'static str> {
    METRIC_COLUMNS.to_vec()
}

#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    capture::install();
    m.add("FmuError", m.py().get_type::<FmuError>())?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(config_warnings, m)?)?;
    m.add_function(wrap_pyfunction!(run_chunk, m)?)?;
    m.add_function(wrap_pyfunction!(points, m)?)?;
    m.add_function(wrap_pyfunction!(memory_available, m)?)?;
    m.add_function(wrap_pyfunction!(metric_columns, m)?)?;
    m.add_function(wrap_pyfunction!(run_options, m)?)?;
    m.add_function(wrap_pyfunction!(report, m)?)?;
    m.add_function(wrap_pyfunction!(plot_run, m)?)?;
    m.add_function(wrap_pyfunction!(loaded_count, m)?)?;
    m.add_function(wrap_pyfunction!(release_fmus, m)?)?;
    m.add_function(wrap_pyfunction!(commands::paper_command, m)?)?;
    m.add_function(wrap_pyfunction!(commands::envelope_command, m)?)?;
    m.add_function(wrap_pyfunction!(commands::tune_command, m)?)?;
    m.add_function(wrap_pyfunction!(commands::softstart_command, m)?)?;
    m.add_function(wrap_pyfunction!(commands::verify_command, m)?)?;
    Ok(())
}
