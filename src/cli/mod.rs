//! The binary's commands, one module each: its clap arguments and what it prints. The work is
//! the library's (`crane_dobc_fmu::{paper, simulate, batch, sweep, envelope, tune,
//! softstart}`), which the Python package calls too; a module here only turns arguments into
//! the library's requests, prints the texts the library returns and says which files it wrote.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use crane_dobc_fmu::cosim::{Config, FmiVersions, Master};
use crane_dobc_fmu::options::{ChoosesFmi, OptionArgs};
use crane_dobc_fmu::report::{self, Limits};
use crane_dobc_fmu::spec::RunSpec;
use crane_dobc_fmu::{controller_fmu_as, plant_fmu_as, saved};

use crate::RunArgs;

/// `println!` that ignores a closed stdout (e.g. `| head`) instead of panicking: the run's
/// files are still written and the exit status stays that of the run.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

pub mod crosscheck;
pub mod envelope;
pub mod paper;
pub mod simulate;
pub mod softstart;
pub mod sweep;
pub mod tune;
pub mod verify;

/// The residual limits a run (`sweep`) or a cell (`envelope`) is judged by; the defaults are
/// [`Limits::default`]'s.
#[derive(Args, Debug, Clone, Copy)]
pub struct ResidualLimits {
    /// Limit on θres (deg), drawn on the figures and counted in the summary (the paper's G1
    /// run with the published rule has 0.38°)
    #[arg(
        long,
        default_value_t = Limits::default().theta_res_max,
        value_name = "DEG",
        allow_hyphen_values = true,
        value_parser = report::parse_limit
    )]
    pub theta_res_max: f64,
    /// Limit on emax (m), drawn on the figures and counted in the summary (G1: 0.036 m)
    #[arg(
        long,
        default_value_t = Limits::default().e_max,
        value_name = "M",
        allow_hyphen_values = true,
        value_parser = report::parse_limit
    )]
    pub e_max: f64,
}

impl ResidualLimits {
    /// These limits, with no limit on θmax and Fmax.
    pub fn limits(&self) -> Limits {
        Limits {
            theta_res_max: self.theta_res_max,
            e_max: self.e_max,
            ..Limits::default()
        }
    }
}

/// Which FMU files to load; every command that runs them has these options.
#[derive(Args, Debug, Clone)]
pub struct FmuArgs {
    /// CraneController.fmu to load [default: next to this binary, else in target/fmu beside
    /// its folder or below the current directory, else where its build packed it; with
    /// --fmi 3, fmi3/CraneController.fmu in these folders]
    #[arg(long, value_name = "FMU")]
    pub controller_fmu: Option<PathBuf>,
    /// CranePlant.fmu to load [default: looked for as --controller-fmu's]
    #[arg(long, value_name = "FMU")]
    pub plant_fmu: Option<PathBuf>,
}

impl FmuArgs {
    /// Loads the two FMUs (the given files, else the default ones of their versions), each
    /// as the version of `versions`.
    pub fn load(&self, versions: FmiVersions) -> Result<Master> {
        let c = match &self.controller_fmu {
            Some(c) => c.clone(),
            None => controller_fmu_as(versions.controller)?,
        };
        let p = match &self.plant_fmu {
            Some(p) => p.clone(),
            None => plant_fmu_as(versions.plant)?,
        };
        Master::load_as(&c, &p, versions)
    }
}

/// The run options that choose the FMI versions (`--fmi`, `--controller-fmi`,
/// `--plant-fmi`), taken from the option table, for `paper` and `softstart`, which take no
/// other run option (`tune` has them among its own: [`crane_dobc_fmu::options::ForTune`]).
pub type FmiArgs = OptionArgs<ChoosesFmi>;

/// The FMUs of `run` and its spec. The FMUs are loaded (and named) before a mistake of the run
/// is reported, as ever; the versions the run asks for choose them (2 if the run cannot be
/// read, whose error the spec then carries).
pub fn load_run(run: &RunArgs) -> Result<(Master, Result<RunSpec>)> {
    let spec = run.spec();
    let versions = spec
        .as_ref()
        .ok()
        .and_then(|s| s.versions().ok())
        .unwrap_or_default();
    Ok((run.fmus.load(versions)?, spec))
}

/// Says on stderr what a `--config` file of a saved run means for this run
/// ([`saved::config_warnings`]): another FMU GUID, or an older file's start values.
pub fn warn_config(run: &RunArgs, cfg: &Config, master: &Master) -> Result<()> {
    for w in saved::config_warnings(&run.request(), cfg, master, saved::Hint::Cli)? {
        eprintln!("warning: {w}");
    }
    Ok(())
}
