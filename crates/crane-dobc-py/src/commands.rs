//! The CLI's other commands for Python: `paper`, `envelope`, `tune` and `softstart`, each
//! through the same library functions as the binary's command (`paper::run_all`,
//! `batch::Prepared`, `tune::study::Study`, `softstart::run`), so the texts and numbers they
//! return are the CLI's files bit for bit. Given an `out` folder, each writes the CLI's files
//! there too (with the library's writers).

use std::path::PathBuf;
use std::time::Instant;

use crane_dobc_fmu::batch::{Prepared, Rows, pool};
use crane_dobc_fmu::cosim::{Outcome, Row};
use crane_dobc_fmu::output::create_dir;
use crane_dobc_fmu::paper::{self, TABLE_HOLD};
use crane_dobc_fmu::report::{self, Limits};
use crane_dobc_fmu::sweep::{self, METRIC_COLUMNS, Sweep};
use crane_dobc_fmu::tune::{self, study};
use crane_dobc_fmu::{envelope as env, softstart as soft};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::{FmuError, get, master, request, signal_bytes, value_error};

/// An error of a command that ran (not a bad option): the FmuError of the package.
fn failed(e: anyhow::Error) -> PyErr {
    FmuError::new_err(format!("{e:#}"))
}

/// The FMUs of `options` (the Python layer fills in the packaged ones), of the versions the
/// command's version options ask for (paper, softstart, tune: their other keywords are not
/// run options, softstart's `pd` is a list).
fn loaded(
    py: Python<'_>,
    options: &Bound<'_, PyDict>,
) -> PyResult<std::sync::Arc<crane_dobc_fmu::cosim::Master>> {
    let v = super::versions_of_command(options)?;
    let (c, p) = super::fmus(options, v)?;
    master(py, &c, &p, v)
}

/// The output folder of `options`, created (None: write nothing).
fn out_dir(options: &Bound<'_, PyDict>) -> PyResult<Option<PathBuf>> {
    let out: Option<String> = get(options, "out")?;
    let out = out.map(PathBuf::from);
    if let Some(d) = &out {
        create_dir(d).map_err(value_error)?;
    }
    Ok(out)
}

/// A metrics dict of an outcome, by the runs table's names (None where the CLI leaves the
/// cell empty).
fn metrics<'py>(py: Python<'py>, o: &Outcome) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, v) in METRIC_COLUMNS.iter().zip(sweep::metric_values(o)) {
        d.set_item(*name, v)?;
    }
    Ok(d)
}

/// The paper's runs (`crane-dobc-fmu paper`): returns a dict with `table` (table1.txt),
/// `table_csv` (table1.csv), `runs` (per run: file stem, label, raw signals as `simulate`
/// returns them), `columns`, `units` and `files` (written into `out`, if given).
#[pyfunction]
#[pyo3(name = "paper")]
pub fn paper_command<'py>(
    py: Python<'py>,
    options: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let h: f64 = get(options, "h")?.unwrap_or(1e-3);
    let m = loaded(py, options)?;
    let out: Option<String> = get(options, "out")?;
    let (results, table, files) = py
        .detach(|| -> anyhow::Result<_> {
            let results = paper::run_all(&m, h, TABLE_HOLD)?;
            let table = paper::table(&results, h, TABLE_HOLD);
            let files = match &out {
                Some(dir) => paper::write_outputs(&PathBuf::from(dir), &results, &table)?,
                None => Vec::new(),
            };
            Ok((results, table, files))
        })
        .map_err(failed)?;
    let d = PyDict::new(py);
    d.set_item("table", &table)?;
    d.set_item("table_csv", paper::table_csv(&results))?;
    let mut runs = Vec::new();
    for r in &results {
        let data: Vec<f64> = r.rows.iter().flat_map(Row::values).collect();
        runs.push((r.run.file, r.run.label, signal_bytes(py, &data)?));
    }
    d.set_item("runs", runs)?;
    d.set_item("columns", Row::COLUMNS.to_vec())?;
    d.set_item("units", Row::UNITS.to_vec())?;
    d.set_item("files", files)?;
    Ok(d)
}

/// The operating envelope (`crane-dobc-fmu envelope`) over the axes `x` and `y` of the run
/// the run options describe: returns a dict with `csv` (envelope.csv), `summary`
/// (envelope.txt without its wall-time line: the envelope's summary and the sweep summary of
/// its cells) and `files` (written into `out` with the CLI's names, if given: envelope.csv,
/// envelope.txt with the wall time, and the heatmaps unless `figures` is false).
#[pyfunction]
#[pyo3(name = "envelope")]
pub fn envelope_command<'py>(
    py: Python<'py>,
    options: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let x: String =
        get(options, "x")?.ok_or_else(|| value_error(anyhow::anyhow!("x is missing")))?;
    let y: String =
        get(options, "y")?.ok_or_else(|| value_error(anyhow::anyhow!("y is missing")))?;
    let limits = Limits {
        theta_res_max: get(options, "theta_res_max")?.unwrap_or(Limits::default().theta_res_max),
        e_max: get(options, "e_max")?.unwrap_or(Limits::default().e_max),
        theta_max: get(options, "theta_max")?,
        max_force: get(options, "max_force")?,
    };
    limits.check().map_err(PyValueError::new_err)?;
    let jobs: Option<usize> = get(options, "jobs")?;
    let figures: bool = get(options, "figures")?.unwrap_or(true);
    // every run option and a scenario file: the versions of the whole run, the file's included
    let (_, base, m) = super::loaded_spec(py, options)?;
    let base_cfg = base.resolve(&m).map_err(value_error)?;
    let out = out_dir(options)?;
    let plan = py
        .detach(|| Sweep::prepare(&m, base, &[x, y], &[], 1, 0))
        .map_err(value_error)?;
    let csv_path = out.as_ref().map(|d| d.join("envelope.csv"));
    let rows = match &csv_path {
        Some(p) => Rows::Keep(p),
        None => Rows::KeepInMemory,
    };
    let prepared =
        Prepared::new(&m, base_cfg, plan, rows, jobs, out.as_deref()).map_err(value_error)?;
    let (csv, summary, files) = py
        .detach(|| -> anyhow::Result<_> {
            let b = prepared.run(true)?;
            let csv = env::csv(&b.sweep, &b.results, &b.table, &limits);
            let summary = env::text(&b.table, &limits, None);
            let mut files = Vec::new();
            if let (Some(dir), Some(csv_path)) = (&out, &csv_path) {
                std::fs::write(csv_path, &csv)?;
                let txt = dir.join("envelope.txt");
                let timing = Some((b.wall.as_secs_f64(), b.threads));
                std::fs::write(&txt, env::text(&b.table, &limits, timing))?;
                files.push(csv_path.clone());
                files.push(txt);
                if figures {
                    files.extend(report::envelope_figures(dir, &b.table, &limits)?);
                }
            }
            Ok((csv, summary, files))
        })
        .map_err(failed)?;
    let d = PyDict::new(py);
    d.set_item("csv", csv)?;
    d.set_item("summary", summary)?;
    d.set_item(
        "files",
        files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>(),
    )?;
    Ok(d)
}

/// Tuned gains (`crane-dobc-fmu tune`): returns a dict with `gains` (the decision variables
/// in order, as (name, value) pairs), `gains_toml` (gains.toml), `table`, `verdict`, `met`,
/// `evaluations`, `history` ((evaluations, best cost) pairs), `constraints` and, per case,
/// `cases` (label, default metrics, tuned metrics); with `out`, the CLI's gains.toml, tune.txt
/// (with the wall time) and convergence.png are written there.
#[pyfunction]
#[pyo3(name = "tune")]
pub fn tune_command<'py>(
    py: Python<'py>,
    options: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let run = request(options)?;
    let req = study::Request {
        scenarios: get(options, "scenarios")?.unwrap_or_default(),
        payload_range: get(options, "payload_range")?,
        payload_points: get(options, "payload_points")?.unwrap_or(3),
        free: get(options, "free")?.unwrap_or_default(),
        budget: get(options, "budget")?.unwrap_or(300),
        particles: get(options, "particles")?.unwrap_or(20),
        seed: get(options, "seed")?.unwrap_or(1),
        theta_max: get(options, "theta_max")?,
        max_force: get(options, "max_force")?,
        margin: get(options, "margin")?.unwrap_or(0.2),
        options: run.options,
        set: run.set,
    };
    let jobs: Option<usize> = get(options, "jobs")?;
    let m = loaded(py, options)?;
    let setup = study::Setup::new(&m, req).map_err(value_error)?;
    let out = out_dir(options)?;
    let (pool, threads) = pool(jobs).map_err(value_error)?;
    let (study, done, wall) = py
        .detach(|| -> anyhow::Result<_> {
            let study = pool.install(|| setup.limits())?;
            let start = Instant::now();
            let done = pool.install(|| study.run(true))?;
            Ok((study, done, start.elapsed()))
        })
        .map_err(failed)?;
    if let Some(dir) = &out {
        py.detach(|| -> anyhow::Result<()> {
            std::fs::write(dir.join("gains.toml"), &done.gains_toml)?;
            std::fs::write(dir.join("tune.txt"), done.text(wall, threads))?;
            tune::convergence_plot(&dir.join("convergence.png"), &done.tuned, study.t_end())
        })
        .map_err(failed)?;
    }
    let d = PyDict::new(py);
    d.set_item("gains", done.gains.clone())?;
    d.set_item("gains_toml", &done.gains_toml)?;
    d.set_item("table", &done.table)?;
    d.set_item("verdict", &done.verdict)?;
    d.set_item("tuned_line", done.gains_line())?;
    d.set_item("met", done.met)?;
    d.set_item("evaluations", done.tuned.evaluations)?;
    d.set_item("history", done.tuned.history.clone())?;
    let c = study.constraints;
    let constraints = PyDict::new(py);
    constraints.set_item("theta_max", c.theta_max)?;
    constraints.set_item("max_force", c.max_force)?;
    constraints.set_item("margin", c.margin)?;
    d.set_item("constraints", constraints)?;
    let mut cases = Vec::new();
    for (i, case) in study.cases.iter().enumerate() {
        let cell = |e: &tune::Evaluation| -> PyResult<Option<Bound<'py, PyDict>>> {
            match &e.runs[i] {
                Some(Ok(o)) => metrics(py, o).map(Some),
                _ => Ok(None),
            }
        };
        cases.push((
            case.label.clone(),
            cell(&done.tuned.before)?,
            cell(&done.tuned.after)?,
        ));
    }
    d.set_item("cases", cases)?;
    Ok(d)
}

/// Remark 4's soft start against the distance (`crane-dobc-fmu softstart`): returns a dict
/// with `markdown` (softstart.md) and `points` (per distance: p_d, distance, Ts, metrics
/// without and with soft start); with `out`, softstart.md and softstart.png are written there.
#[pyfunction]
#[pyo3(name = "softstart")]
pub fn softstart_command<'py>(
    py: Python<'py>,
    options: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let pd: Vec<f64> = get(options, "pd")?.unwrap_or_else(|| vec![5.0, 10.0, 15.0, 20.0, 30.0]);
    let h: f64 = get(options, "h")?.unwrap_or(1e-3);
    let t_end: f64 = get(options, "t_end")?.unwrap_or(30.0);
    let jobs: Option<usize> = get(options, "jobs")?;
    let m = loaded(py, options)?;
    let out = out_dir(options)?;
    let (pool, _) = pool(jobs).map_err(value_error)?;
    let (points, table) = py
        .detach(|| -> anyhow::Result<_> {
            let points = pool.install(|| soft::run(&m, &pd, h, t_end))?;
            let table = soft::table(&points);
            if let Some(dir) = &out {
                std::fs::write(dir.join("softstart.md"), &table)?;
                soft::figure(&dir.join("softstart.png"), &points, t_end)?;
            }
            Ok((points, table))
        })
        .map_err(failed)?;
    let d = PyDict::new(py);
    d.set_item("markdown", table)?;
    let mut rows = Vec::new();
    for p in &points {
        rows.push((
            p.pd,
            p.distance,
            p.ts,
            metrics(py, &p.plain)?,
            metrics(py, &p.soft)?,
        ));
    }
    d.set_item("points", rows)?;
    Ok(d)
}

/// `verify`: the FMU's reference experiments (or `experiments`), judged signal by signal, as
/// `crane-dobc-fmu verify` (the same library call); `out` is required here (the Python layer
/// passes a temporary folder when the caller gives none).
#[pyfunction]
#[pyo3(name = "verify")]
pub fn verify_command<'py>(
    py: Python<'py>,
    options: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    use crane_dobc_fmu::fmu::Interface;
    use crane_dobc_fmu::verify;
    let fmu: PathBuf =
        get(options, "fmu")?.ok_or_else(|| PyValueError::new_err("verify needs the FMU's path"))?;
    let interface = match get::<String>(options, "interface")? {
        Some(i) => Interface::parse(&i).map_err(value_error)?,
        None => Interface::Cs,
    };
    let set = get::<Vec<String>>(options, "set")?
        .unwrap_or_default()
        .iter()
        .map(|s| verify::parse_setting(s))
        .collect::<anyhow::Result<Vec<_>>>()
        .map_err(value_error)?;
    let out: PathBuf = get(options, "out")?
        .ok_or_else(|| PyValueError::new_err("verify needs an output folder"))?;
    let req = verify::Request {
        fmu,
        interface,
        experiments: get(options, "experiments")?,
        set,
        junit: get(options, "junit")?,
        out,
    };
    let report = py.detach(|| verify::verify(&req)).map_err(failed)?;
    let d = PyDict::new(py);
    d.set_item("passed", report.passed())?;
    d.set_item("table", report.table())?;
    d.set_item("markdown", report.markdown())?;
    d.set_item("junit", report.junit())?;
    d.set_item("model", &report.model)?;
    d.set_item("fmi_version", report.version.number())?;
    let mut rows = Vec::new();
    for c in &report.cases {
        for v in &c.signals {
            let r = PyDict::new(py);
            r.set_item("case", &c.name)?;
            r.set_item("signal", &v.signal)?;
            r.set_item("unit", &v.unit)?;
            r.set_item("tolerance", v.tolerance)?;
            r.set_item("max_error", v.error.max_error)?;
            r.set_item("worst_time", v.error.worst_time)?;
            r.set_item("worst_result", v.error.worst_result)?;
            r.set_item("worst_reference", v.error.worst_reference)?;
            r.set_item("band_outside", v.band.fraction())?;
            r.set_item("passed", v.passed())?;
            r.set_item("failure", v.failure())?;
            rows.push(r);
        }
    }
    d.set_item("signals", rows)?;
    let cases = report
        .cases
        .iter()
        .map(|c| {
            (
                c.name.clone(),
                c.out_csv.display().to_string(),
                c.run_failure.clone(),
            )
        })
        .collect::<Vec<_>>();
    d.set_item("cases", cases)?;
    Ok(d)
}
