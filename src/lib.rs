//! crane-dobc-fmu: the disturbance-observer-based anti-sway controller of Wu, Xu & He (2020)
//! and an overhead-crane plant as FMI 2.0 Co-Simulation FMUs, built and packed by `build.rs`.

use std::path::PathBuf;

/// Folder the build script packs the FMUs into (`<target>/fmu`).
pub const FMU_DIR: &str = env!("CRANE_FMU_DIR");

/// Path of the packed controller FMU.
pub fn controller_fmu() -> PathBuf {
    PathBuf::from(FMU_DIR).join("CraneController.fmu")
}

/// Path of the packed plant FMU.
pub fn plant_fmu() -> PathBuf {
    PathBuf::from(FMU_DIR).join("CranePlant.fmu")
}
