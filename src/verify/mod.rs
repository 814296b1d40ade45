//! `verify`: runs an FMU's reference experiments (its FMI-LS-REF material, or a user's
//! experiments file) and judges each reference signal by its stated absolute tolerance and by
//! the FMI Cross-Check ε-band as FMPy computes it; a signal passes when it meets both (a signal
//! without a stated tolerance is judged by the band alone). Writes `<case>_out.csv` per
//! experiment, `summary.md` and, if asked, JUnit XML with one testcase per case and signal.
//!
//! Any FMI 2.0 or 3.0 FMU whose experiments are transient simulations with CSV stimuli of Real
//! inputs can be verified, in Co-Simulation or (without state events) in Model Exchange.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};

pub mod judge;
pub mod material;
pub mod run;
pub mod table;

use crate::fmu::{Fmu, Interface};
use judge::{BandCheck, ErrorCheck};
use material::{Experiment, Source};

/// What to verify and where to write.
#[derive(Clone, Debug, Default)]
pub struct Request {
    /// The FMU archive.
    pub fmu: PathBuf,
    /// The interface to run it through.
    pub interface: Interface,
    /// An experiments file on disk instead of the FMU's own material.
    pub experiments: Option<PathBuf>,
    /// NAME=VALUE settings applied after each experiment's parameter set.
    pub set: Vec<(String, String)>,
    /// Where to write JUnit XML.
    pub junit: Option<PathBuf>,
    /// The folder of `<case>_out.csv` and `summary.md`.
    pub out: PathBuf,
}

/// The verdict on one reference signal of one experiment.
#[derive(Clone, Debug)]
pub struct SignalVerdict {
    /// The signal's name.
    pub signal: String,
    /// Its unit, from the model description.
    pub unit: String,
    /// The stated absolute tolerance, if any.
    pub tolerance: Option<f64>,
    /// The tolerance check.
    pub error: ErrorCheck,
    /// The ε-band check.
    pub band: BandCheck,
}

impl SignalVerdict {
    /// Within the stated tolerance (or none stated), over the whole reference.
    pub fn meets_tolerance(&self) -> bool {
        self.error.missing_from.is_none()
            && self.tolerance.is_none_or(|tol| self.error.max_error <= tol)
    }

    /// Passes both checks.
    pub fn passed(&self) -> bool {
        self.meets_tolerance() && self.band.passed()
    }

    /// Why it failed (None when it passed): the worst time and value are always named.
    pub fn failure(&self) -> Option<String> {
        if self.passed() {
            return None;
        }
        let worst = format!(
            "max |error| {:.3e} {u} at t = {} s (result {}, reference {})",
            self.error.max_error,
            time_text(self.error.worst_time),
            self.error.worst_result,
            self.error.worst_reference,
            u = self.unit
        );
        let mut why = Vec::new();
        if let Some(t) = self.error.missing_from {
            why.push(format!(
                "the run did not reach the reference row at t = {} s",
                time_text(t)
            ));
        }
        let over = self.tolerance.filter(|tol| self.error.max_error > *tol);
        match over {
            Some(tol) => why.push(format!(
                "{worst} exceeds the stated tolerance {tol:e} {}",
                self.unit
            )),
            None => why.push(worst),
        }
        if !self.band.passed() {
            why.push(format!(
                "{:.1} % of the {} samples are outside the ε-band (first at t = {} s; FMPy passes < 10 %)",
                100.0 * self.band.fraction(),
                self.band.samples,
                self.band.first_outside.map_or("-".into(), time_text)
            ));
        }
        Some(why.join("; "))
    }
}

/// A communication time as a reader wants it: the float noise of k·h (4.2700000000000005)
/// rounded away at 1e-9 s.
pub fn time_text(t: f64) -> String {
    let s = format!("{t:.9}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-" {
        "0".into()
    } else {
        s.to_owned()
    }
}

/// The outcome of one experiment.
#[derive(Clone, Debug)]
pub struct CaseOutcome {
    /// The experiment's name.
    pub name: String,
    /// Its description.
    pub description: String,
    /// Why the run stopped early, if it did.
    pub run_failure: Option<String>,
    /// One verdict per reference signal.
    pub signals: Vec<SignalVerdict>,
    /// The recorded result.
    pub out_csv: PathBuf,
    /// Wall time of the run and checks.
    pub seconds: f64,
}

/// Everything `verify` found.
#[derive(Clone, Debug)]
pub struct Report {
    /// The FMU verified.
    pub fmu: PathBuf,
    /// Its model identifier.
    pub model: String,
    /// FMI 2.0 or 3.0.
    pub version: crate::fmu::FmiVersion,
    /// The interface it ran through.
    pub interface: Interface,
    /// Where the experiments came from.
    pub experiments: String,
    /// The experiments, in file order.
    pub cases: Vec<CaseOutcome>,
}

impl Report {
    /// Every signal of every case passed.
    pub fn passed(&self) -> bool {
        self.cases
            .iter()
            .all(|c| c.signals.iter().all(SignalVerdict::passed))
    }

    /// Number of testcases (cases × signals) and of failed ones.
    pub fn counts(&self) -> (usize, usize) {
        let all = self.cases.iter().map(|c| c.signals.len()).sum();
        let failed = self
            .cases
            .iter()
            .flat_map(|c| &c.signals)
            .filter(|s| !s.passed())
            .count();
        (all, failed)
    }

    fn title(&self) -> String {
        format!(
            "{} ({}, {}) against {}",
            self.model,
            self.version,
            self.interface.element(),
            self.experiments
        )
    }

    /// The table the command prints.
    pub fn table(&self) -> String {
        let mut s = format!("verify {}\n\n", self.title());
        let _ = writeln!(
            s,
            "{:<10} {:<12} {:>10} {:>11} {:>10} {:>8}  result",
            "case", "signal", "tolerance", "max |error|", "at t (s)", "outside"
        );
        for c in &self.cases {
            for v in &c.signals {
                let _ = writeln!(
                    s,
                    "{:<10} {:<12} {:>10} {:>11.3e} {:>10} {:>7.1}%  {}",
                    c.name,
                    v.signal,
                    v.tolerance.map_or("-".into(), |t| format!("{t:.0e}")),
                    v.error.max_error,
                    time_text(v.error.worst_time),
                    100.0 * v.band.fraction(),
                    if v.passed() { "passed" } else { "FAILED" }
                );
            }
            if let Some(f) = &c.run_failure {
                let _ = writeln!(s, "{:<10} run stopped: {f}", c.name);
            }
        }
        let (all, failed) = self.counts();
        let _ = write!(
            s,
            "\n{} of {all} signal checks passed ({} cases); {}",
            all - failed,
            self.cases.len(),
            if failed == 0 { "all passed" } else { "FAILED" }
        );
        s
    }

    /// A Markdown summary.
    pub fn markdown(&self) -> String {
        let mut s = format!("# verify: {}\n\n", self.title());
        let _ = writeln!(s, "FMU: `{}`\n", self.fmu.display());
        let _ = writeln!(
            s,
            "A signal passes when its max |error| over the reference rows is within the stated tolerance and fewer than 10 % of its samples leave the Cross-Check ε-band.\n"
        );
        let _ = writeln!(
            s,
            "| case | signal | tolerance | max \\|error\\| | at t (s) | outside the band | result |\n|---|---|---:|---:|---:|---:|---|"
        );
        for c in &self.cases {
            for v in &c.signals {
                let _ = writeln!(
                    s,
                    "| {} | `{}` | {} | {:.3e} {} | {} | {:.1} % | {} |",
                    c.name,
                    v.signal,
                    v.tolerance
                        .map_or("-".into(), |t| format!("{t:.0e} {}", v.unit)),
                    v.error.max_error,
                    v.unit,
                    time_text(v.error.worst_time),
                    100.0 * v.band.fraction(),
                    if v.passed() { "passed" } else { "**failed**" }
                );
            }
        }
        for c in &self.cases {
            if let Some(f) = &c.run_failure {
                let _ = writeln!(s, "\n{}: the run stopped early: {f}", c.name);
            }
            for v in &c.signals {
                if let Some(f) = v.failure() {
                    let _ = writeln!(s, "\n{} `{}`: {f}", c.name, v.signal);
                }
            }
        }
        let (all, failed) = self.counts();
        let _ = writeln!(s, "\n{} of {all} signal checks passed.", all - failed);
        s
    }

    /// JUnit XML: one testsuite per case, one testcase per reference signal.
    pub fn junit(&self) -> String {
        let (all, failed) = self.counts();
        let total: f64 = self.cases.iter().map(|c| c.seconds).sum();
        let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        let _ = writeln!(
            s,
            "<testsuites name=\"{}\" tests=\"{all}\" failures=\"{failed}\" errors=\"0\" time=\"{total:.3}\">",
            xml_escape(&format!("verify {}", self.title()))
        );
        for c in &self.cases {
            let f = c.signals.iter().filter(|v| !v.passed()).count();
            let _ = writeln!(
                s,
                "  <testsuite name=\"{}.{}\" tests=\"{}\" failures=\"{f}\" errors=\"0\" time=\"{:.3}\">",
                xml_escape(&self.model),
                xml_escape(&c.name),
                c.signals.len(),
                c.seconds
            );
            for v in &c.signals {
                let _ = write!(
                    s,
                    "    <testcase classname=\"{}.{}\" name=\"{}\" time=\"{:.3}\"",
                    xml_escape(&self.model),
                    xml_escape(&c.name),
                    xml_escape(&v.signal),
                    c.seconds / c.signals.len().max(1) as f64
                );
                match v.failure() {
                    None => s.push_str("/>\n"),
                    Some(why) => {
                        let why = match &c.run_failure {
                            Some(r) => format!("{why}; the run stopped early: {r}"),
                            None => why,
                        };
                        let _ = writeln!(
                            s,
                            ">\n      <failure message=\"{m}\" type=\"{}\">{m}</failure>\n    </testcase>",
                            if v.meets_tolerance() {
                                "band"
                            } else {
                                "tolerance"
                            },
                            m = xml_escape(&why)
                        );
                    }
                }
            }
            s.push_str("  </testsuite>\n");
        }
        s.push_str("</testsuites>\n");
        s
    }
}

fn xml_escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Parses `NAME=VALUE`.
pub fn parse_setting(text: &str) -> Result<(String, String)> {
    let (name, value) = text
        .split_once('=')
        .ok_or_else(|| anyhow!("`{text}` is not NAME=VALUE"))?;
    if name.trim().is_empty() {
        bail!("`{text}` names no variable");
    }
    Ok((name.trim().to_owned(), value.trim().to_owned()))
}

/// The experiments a request runs, and where they came from.
fn experiments_of(req: &Request) -> Result<(Vec<Experiment>, String)> {
    match &req.experiments {
        Some(file) => {
            let path = file.to_string_lossy();
            Ok((
                material::experiments(&Source::Disk, &path)?,
                file.display().to_string(),
            ))
        }
        None => {
            let source = Source::Archive(req.fmu.clone());
            let mut all = Vec::new();
            let files = material::experiments_files(&source)?;
            for f in &files {
                all.extend(material::experiments(&source, f)?);
            }
            Ok((
                all,
                format!("its reference material ({})", files.join(", ")),
            ))
        }
    }
}

/// Runs every experiment of the request and judges it; errors are what verify itself cannot
/// do (a missing file, a malformed experiment, an FMU that cannot be loaded), not failed
/// checks.
pub fn verify(req: &Request) -> Result<Report> {
    if !req.fmu.is_file() {
        bail!("FMU not found: {}", req.fmu.display());
    }
    let (experiments, from) = experiments_of(req)?;
    let fmu = Fmu::load_declared(&req.fmu, req.interface)?;
    let units = units(&req.fmu);
    crate::output::create_dir(&req.out)?;
    let mut cases = Vec::new();
    for exp in &experiments {
        let started = Instant::now();
        let rec = run::run(&fmu, exp, &req.set)?;
        let out_csv = req.out.join(format!("{}_out.csv", file_stem(&exp.name)));
        std::fs::write(
            &out_csv,
            table::to_csv(&exp.references.names, &rec.time, &rec.columns),
        )
        .with_context(|| format!("cannot write {}", out_csv.display()))?;
        let signals = exp
            .references
            .names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let reference = &exp.references.columns[i];
                let result = &rec.columns[i];
                let band = if rec.time.len() >= 2 {
                    judge::band(&rec.time, result, &exp.references.time, reference)
                } else {
                    BandCheck {
                        outside: 0,
                        samples: rec.time.len(),
                        first_outside: None,
                    }
                };
                SignalVerdict {
                    signal: name.clone(),
                    unit: units.get(name).cloned().unwrap_or_default(),
                    tolerance: exp.tolerances.get(name).copied(),
                    error: judge::max_error(&rec.time, result, &exp.references.time, reference),
                    band,
                }
            })
            .collect();
        cases.push(CaseOutcome {
            name: exp.name.clone(),
            description: exp.description.clone(),
            run_failure: rec.failure,
            signals,
            out_csv,
            seconds: started.elapsed().as_secs_f64(),
        });
    }
    let report = Report {
        fmu: req.fmu.clone(),
        model: fmu.model_identifier().to_owned(),
        version: fmu.version(),
        interface: req.interface,
        experiments: from,
        cases,
    };
    let md = req.out.join("summary.md");
    std::fs::write(&md, report.markdown())
        .with_context(|| format!("cannot write {}", md.display()))?;
    if let Some(j) = &req.junit {
        if let Some(dir) = j.parent().filter(|d| !d.as_os_str().is_empty()) {
            crate::output::create_dir(dir)?;
        }
        std::fs::write(j, report.junit())
            .with_context(|| format!("cannot write {}", j.display()))?;
    }
    Ok(report)
}

/// The unit of each variable of the archive's model description (its own `unit`, else its
/// declared type's), for the reports; empty when the description cannot be read.
fn units(fmu: &Path) -> std::collections::BTreeMap<String, String> {
    let mut out = std::collections::BTreeMap::new();
    let Ok(text) = Source::Archive(fmu.to_owned())
        .read("modelDescription.xml")
        .map(|b| String::from_utf8_lossy(&b).into_owned())
    else {
        return out;
    };
    let Ok(root) = material::parse_xml(&text, "modelDescription.xml") else {
        return out;
    };
    let mut types = std::collections::BTreeMap::new();
    for t in root.all("TypeDefinitions").flat_map(|d| d.children.iter()) {
        // 2.0: <SimpleType name><Real unit/></SimpleType>; 3.0: <Float64Type name unit/>
        let unit = t
            .attr("unit")
            .or_else(|| t.children.iter().find_map(|c| c.attr("unit")));
        if let (Some(name), Some(unit)) = (t.attr("name"), unit) {
            types.insert(name.to_owned(), unit.to_owned());
        }
    }
    for v in root.all("ModelVariables").flat_map(|m| m.children.iter()) {
        let typed = if v.name == "ScalarVariable" {
            v.children.first()
        } else {
            Some(v)
        };
        let Some(typed) = typed else { continue };
        let unit = typed.attr("unit").map(str::to_owned).or_else(|| {
            typed
                .attr("declaredType")
                .and_then(|d| types.get(d).cloned())
        });
        if let (Some(name), Some(unit)) = (v.attr("name"), unit) {
            out.insert(name.to_owned(), unit);
        }
    }
    out
}

/// A case name as a file name (anything but letters, digits, `-`, `_` and `.` becomes `_`).
fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The folder `verify` writes to by default: `verify-<FMU file stem>` in the current folder.
pub fn default_out(fmu: &Path) -> PathBuf {
    let stem = fmu
        .file_stem()
        .map_or("fmu".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from(format!("verify-{stem}"))
}
