//! The paper's simulation scenarios (§7) and its published reference numbers, as data, so
//! every master checks against the same values.

use crate::controller::Law;
use crate::disturbance::Profile;
use serde::{Deserialize, Serialize};

/// A simulation group of Section 4.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Scenario {
    /// Group 1: m = 12 kg, pd = 15 m, d = 5 sin(0.4πt).
    G1,
    /// Group 2.1: m = 16 kg, pd = 10 m, decaying sine.
    G2_1,
    /// Group 2.2: m = 16 kg, pd = 10 m, step/ramp/sine pieces.
    G2_2,
}

impl Scenario {
    /// All scenarios in table order.
    pub const ALL: [Scenario; 3] = [Scenario::G1, Scenario::G2_1, Scenario::G2_2];

    /// Payload mass m (kg), the same for the plant and the controller's model.
    pub const fn payload_mass(self) -> f64 {
        match self {
            Self::G1 => 12.0,
            Self::G2_1 | Self::G2_2 => 16.0,
        }
    }

    /// Target position pd (m).
    pub const fn target(self) -> f64 {
        match self {
            Self::G1 => 15.0,
            Self::G2_1 | Self::G2_2 => 10.0,
        }
    }

    /// Disturbance profile.
    pub const fn profile(self) -> Profile {
        match self {
            Self::G1 => Profile::G1,
            Self::G2_1 => Profile::G2_1,
            Self::G2_2 => Profile::G2_2,
        }
    }

    /// Name as the tables print it.
    pub const fn name(self) -> &'static str {
        match self {
            Self::G1 => "G1",
            Self::G2_1 => "G2.1",
            Self::G2_2 => "G2.2",
        }
    }
}

/// Where a reference row comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ReferenceSource {
    /// The paper's Table 1 as published.
    Paper,
    /// What the spec's equations give at h = 1 ms (controller.md §7), DOBC with
    /// `exponent_rule = published`, or the approximate values stated for EDC/PSCDC.
    Equations,
}

/// One row of reference numbers; `None` where the source has no value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceRow {
    /// Scenario.
    pub scenario: Scenario,
    /// Control law.
    pub law: Law,
    /// Source of the numbers.
    pub source: ReferenceSource,
    /// tr (s), 2 cm band.
    pub rise_time: Option<f64>,
    /// θmax (deg).
    pub theta_max_deg: Option<f64>,
    /// θres (deg).
    pub theta_residual_deg: Option<f64>,
    /// emax (m).
    pub position_error_max: Option<f64>,
    /// Fmax (N).
    pub force_max: Option<f64>,
    /// φ̃max.
    pub phi_d_error_max: Option<f64>,
}

impl ReferenceRow {
    /// The cells in the order of [`Metrics::cells`](crate::metrics::Metrics::cells); the
    /// sources give no tr strict (reaches p_d).
    pub fn cells(&self) -> [Option<f64>; 7] {
        [
            self.rise_time,
            None,
            self.theta_max_deg,
            self.theta_residual_deg,
            self.position_error_max,
            self.force_max,
            self.phi_d_error_max,
        ]
    }
}

const fn row(
    scenario: Scenario,
    law: Law,
    source: ReferenceSource,
    cells: [Option<f64>; 6],
) -> ReferenceRow {
    ReferenceRow {
        scenario,
        law,
        source,
        rise_time: cells[0],
        theta_max_deg: cells[1],
        theta_residual_deg: cells[2],
        position_error_max: cells[3],
        force_max: cells[4],
        phi_d_error_max: cells[5],
    }
}

/// The paper's Table 1 (simulation part): DOBC G1, G2.1, G2.2, then EDC and PSCDC on G1.
pub const fn paper_table1() -> [ReferenceRow; 5] {
    use ReferenceSource::Paper;
    [
        row(
            Scenario::G1,
            Law::Dobc,
            Paper,
            [
                Some(8.67),
                Some(15.05),
                Some(0.38),
                Some(0.04),
                Some(70.43),
                Some(0.005),
            ],
        ),
        row(
            Scenario::G2_1,
            Law::Dobc,
            Paper,
            [
                Some(10.80),
                Some(10.16),
                Some(0.11),
                Some(0.0),
                Some(51.44),
                Some(0.004),
            ],
        ),
        row(
            Scenario::G2_2,
            Law::Dobc,
            Paper,
            [
                Some(10.90),
                Some(10.16),
                Some(0.21),
                Some(0.0),
                Some(56.05),
                Some(0.222),
            ],
        ),
        row(
            Scenario::G1,
            Law::Edc,
            Paper,
            [
                Some(8.13),
                Some(15.61),
                Some(1.31),
                Some(0.11),
                Some(112.5),
                None,
            ],
        ),
        row(
            Scenario::G1,
            Law::Pscdc,
            Paper,
            [
                Some(15.86),
                Some(7.31),
                Some(2.12),
                Some(0.17),
                Some(43.2),
                None,
            ],
        ),
    ]
}

/// The spec's "equations" rows (DOBC, `exponent_rule = published`, h = 1 ms) and its
/// approximate values for the reconstructed EDC and PSCDC on G1.
pub const fn equations_table() -> [ReferenceRow; 5] {
    use ReferenceSource::Equations;
    [
        row(
            Scenario::G1,
            Law::Dobc,
            Equations,
            [
                Some(8.67),
                Some(15.06),
                Some(0.383),
                Some(0.036),
                Some(70.48),
                Some(0.0028),
            ],
        ),
        row(
            Scenario::G2_1,
            Law::Dobc,
            Equations,
            [
                Some(10.79),
                Some(10.17),
                Some(0.104),
                Some(0.029),
                Some(51.45),
                Some(0.0027),
            ],
        ),
        row(
            Scenario::G2_2,
            Law::Dobc,
            Equations,
            [
                Some(10.87),
                Some(10.17),
                Some(0.218),
                Some(0.030),
                Some(56.01),
                Some(0.2234),
            ],
        ),
        row(
            Scenario::G1,
            Law::Edc,
            Equations,
            [Some(8.2), Some(17.4), None, None, Some(108.0), None],
        ),
        row(
            Scenario::G1,
            Law::Pscdc,
            Equations,
            [Some(16.0), Some(7.9), Some(2.2), None, Some(43.2), None],
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenarios_match_the_section_7_table() {
        let expected = [
            (Scenario::G1, 12.0, 15.0, Profile::G1, "G1"),
            (Scenario::G2_1, 16.0, 10.0, Profile::G2_1, "G2.1"),
            (Scenario::G2_2, 16.0, 10.0, Profile::G2_2, "G2.2"),
        ];
        for (s, m, pd, profile, name) in expected {
            assert_eq!(
                (s.payload_mass(), s.target(), s.profile(), s.name()),
                (m, pd, profile, name)
            );
        }
        assert_eq!(Scenario::ALL.map(|s| s.name()), ["G1", "G2.1", "G2.2"]);
    }

    #[test]
    fn reference_rows_are_in_table_order() {
        let paper = paper_table1();
        assert_eq!(paper[0].force_max, Some(70.43));
        assert_eq!(paper[2].phi_d_error_max, Some(0.222));
        assert_eq!((paper[3].law, paper[3].phi_d_error_max), (Law::Edc, None));
        assert_eq!(
            (paper[4].law, paper[4].rise_time),
            (Law::Pscdc, Some(15.86))
        );
        assert!(paper.iter().all(|r| r.source == ReferenceSource::Paper));
        let eq = equations_table();
        assert_eq!(
            (eq[2].scenario, eq[2].phi_d_error_max),
            (Scenario::G2_2, Some(0.2234))
        );
        assert!(eq.iter().all(|r| r.source == ReferenceSource::Equations));
    }
}
