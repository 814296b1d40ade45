//! `crane-dobc-fmu verify`: an FMU's reference experiments, judged signal by signal
//! ([`crane_dobc_fmu::verify`]). Exit status 0 when every check passed, 1 when one failed, 2
//! when verify could not run (see `main`).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use crane_dobc_fmu::fmu::Interface;
use crane_dobc_fmu::verify::{self, Request};

/// The options of `verify`.
#[derive(Args, Debug)]
pub struct VerifyArgs {
    /// The FMU to verify (FMI 2.0 or 3.0; the version is read from its model description)
    pub fmu: PathBuf,
    /// The interface to run it through: cs (Co-Simulation) or me (Model Exchange, with
    /// verify's Dormand-Prince solver at each experiment's tolerance)
    #[arg(long, default_value = "cs", value_parser = Interface::parse)]
    pub interface: Interface,
    /// An experiments file (MA-HS-Experiments XML) to run instead of the FMU's own material
    /// (extra/org.fmi-standard.fmi-ls-ref); its sources are relative to the file
    #[arg(long, value_name = "FILE")]
    pub experiments: Option<PathBuf>,
    /// Set a parameter or input start value by name after each experiment's parameter set
    /// (repeatable)
    #[arg(long = "set", short = 's', value_name = "NAME=VALUE", value_parser = verify::parse_setting)]
    pub set: Vec<(String, String)>,
    /// Write JUnit XML here (one testcase per experiment and reference signal)
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,
    /// Folder for <case>_out.csv and summary.md [default: verify-<FMU name>]
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// Runs `verify`; `Ok(false)` when a check failed.
pub fn run(a: &VerifyArgs) -> Result<bool> {
    let out = a.out.clone().unwrap_or_else(|| verify::default_out(&a.fmu));
    let report = verify::verify(&Request {
        fmu: a.fmu.clone(),
        interface: a.interface,
        experiments: a.experiments.clone(),
        set: a.set.clone(),
        junit: a.junit.clone(),
        out: out.clone(),
    })?;
    say!("{}", report.table());
    for c in &report.cases {
        for v in &c.signals {
            if let Some(why) = v.failure() {
                say!("{} {}: {why}", c.name, v.signal);
            }
        }
    }
    say!(
        "wrote {} (one <case>_out.csv per experiment, summary.md){}",
        out.display(),
        a.junit
            .as_ref()
            .map_or(String::new(), |j| format!(" and {}", j.display()))
    );
    Ok(report.passed())
}
