//! crane-dobc-fmu: the disturbance-observer-based anti-sway controller of Wu, Xu & He (2020)
//! and an overhead-crane plant as FMI 2.0 FMUs for Co-Simulation and Model Exchange (and the
//! same model as FMI 3.0 FMUs), built and packed by `build.rs`, and a native co-simulation
//! master that runs them, in either version, through a real FMI importer (the `fmi` crate). The equations are specified in `docs/controller.md`, the layout
//! is explained in `ARCHITECTURE.md`.
//!
//! # Commands
//!
//! The binary `crane-dobc-fmu` has these commands, each on the modules named (the logic of
//! every command is here, in the library; the binary's `src/cli/` parses its arguments and
//! prints, and the Python package `crane_dobc` calls the same functions):
//!
//! - `paper` ([`paper`]): the simulation part of the paper's Table 1 and its figures;
//! - `simulate` ([`simulate`], [`spec`], [`cosim`], [`plot`]): one closed-loop run, its CSV,
//!   figures and metrics;
//! - `sweep` ([`sweep`], [`batch`], [`report`]): many runs over a grid or Monte Carlo samples,
//!   in parallel;
//! - `envelope` ([`envelope`], [`batch`]): a two-parameter grid, heatmaps and the pass region;
//! - `tune` ([`tune`], [`tune::study`]): gain optimization against the worst-case settling
//!   time;
//! - `softstart` ([`softstart`]): Remark 4's soft cart start against the transfer distance;
//! - `verify` ([`verify`]): an FMU's reference experiments (FMI-LS-REF, or a user's file),
//!   each signal judged by its stated tolerance and the Cross-Check ε-band;
//! - `cross-check` ([`crosscheck`]): the FMI Cross-Check tree of the two FMUs.

// The master drives the FMUs through the safe `fmi` importer; `unsafe` stays at the FFI edge.
#![forbid(unsafe_code)]

use std::path::PathBuf;

pub mod batch;
pub mod capture;
pub mod cosim;
pub mod crosscheck;
pub mod elf;
pub mod envelope;
pub mod fmu;
pub mod import3;
pub mod instance;
pub mod locate;
pub mod options;
pub mod output;
pub mod paper;
pub mod plot;
pub mod report;
pub mod saved;
pub mod scratch;
pub mod simulate;
pub mod softstart;
pub mod spec;
pub mod sweep;
pub mod tune;
pub mod verify;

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

/// The controller FMU of `version` to load by default ([`locate::default_fmu_as`]).
pub fn controller_fmu_as(version: fmu::FmiVersion) -> Result<PathBuf, FmuNotFound> {
    locate::default_fmu_as("CraneController", version)
}

/// The plant FMU of `version` to load by default ([`locate::default_fmu_as`]).
pub fn plant_fmu_as(version: fmu::FmiVersion) -> Result<PathBuf, FmuNotFound> {
    locate::default_fmu_as("CranePlant", version)
}
