//! crane-dobc-fmu: the disturbance-observer-based anti-sway controller of Wu, Xu & He (2020)
//! and an overhead-crane plant as FMI 2.0 Co-Simulation FMUs, built and packed by `build.rs`,
//! and a native co-simulation master that runs them through a real FMI importer (the `fmi`
//! crate): the `paper`, `simulate` and `sweep` commands of the binary.

use std::path::PathBuf;

pub mod capture;
pub mod cosim;
pub mod envelope;
pub mod fmu;
pub mod locate;
pub mod output;
pub mod paper;
pub mod plot;
pub mod report;
pub mod saved;
pub mod softstart;
pub mod spec;
pub mod sweep;
pub mod tune;

/// The build script's rule for the nested FMU build's environment, compiled here for its tests.
#[cfg(test)]
#[path = "../build/nested.rs"]
mod build_nested;

pub use locate::FmuNotFound;

/// The controller FMU to load by default ([`locate::default_fmu`]).
pub fn controller_fmu() -> Result<PathBuf, FmuNotFound> {
    locate::default_fmu("CraneController")
}

/// The plant FMU to load by default ([`locate::default_fmu`]).
pub fn plant_fmu() -> Result<PathBuf, FmuNotFound> {
    locate::default_fmu("CranePlant")
}
