//! `crane-dobc-fmu cross-check`: the FMI Cross-Check tree of the two FMI 2.0 FMUs
//! ([`crane_dobc_fmu::crosscheck`]).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use crane_dobc_fmu::crosscheck;
use crane_dobc_fmu::fmu::FmiVersion;
use crane_dobc_fmu::{controller_fmu_as, plant_fmu_as};

use super::FmuArgs;

/// The options of `cross-check`.
#[derive(Args, Debug)]
pub struct CrossCheckArgs {
    /// Root of the tree (fmus/2.0/{cs,me}/linux64/crane-dobc-fmu/<version>/<Model>/ below it)
    #[arg(long, default_value = "out/cross-check")]
    pub out: PathBuf,
    #[command(flatten)]
    pub fmus: FmuArgs,
}

/// Runs `cross-check`.
pub fn run(a: &CrossCheckArgs) -> Result<()> {
    let controller = match &a.fmus.controller_fmu {
        Some(c) => c.clone(),
        None => controller_fmu_as(FmiVersion::V2)?,
    };
    let plant = match &a.fmus.plant_fmu {
        Some(p) => p.clone(),
        None => plant_fmu_as(FmiVersion::V2)?,
    };
    let dirs = crosscheck::export(
        &a.out,
        &[("CraneController", &controller), ("CranePlant", &plant)],
    )?;
    for d in &dirs {
        say!("wrote {}", d.display());
    }
    say!(
        "check it with FMPy: python -m fmpy.cross_check --fmus_dir {} --simulate --result_dir <results>",
        a.out.join("fmus").display()
    );
    Ok(())
}
