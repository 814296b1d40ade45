//! What the plant's test binaries share: its outputs and the communication step.

#![allow(dead_code)] // each test binary uses a part

use crane_plant_fmu::md::vr;

/// The trolley and rope states and the two disturbances.
pub const OUTPUTS: [u32; 6] = [
    vr::x.0,
    vr::x_dot.0,
    vr::theta.0,
    vr::theta_dot.0,
    vr::d.0,
    vr::phi_d.0,
];

/// Communication step (s).
pub const H: f64 = 1e-3;

/// A driver of the plant FMU.
pub type Plant = fmi_export_testkit::Driver<crane_plant_fmu::CranePlant>;
