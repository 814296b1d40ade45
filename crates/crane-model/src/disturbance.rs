//! The paper's disturbance profiles d(t) (§7), split into smooth pieces so an integrator never
//! steps across a jump or a kink.

use crate::error::selector;
use core::f64::consts::PI;
use serde::{Deserialize, Serialize};

selector! {
    /// Which disturbance acts on the trolley; the discriminants are the plant FMU's
    /// `disturbance` selector values.
    pub enum Profile as "disturbance" {
        /// d = 0.
        #[default]
        None = 0,
        /// Group 1, eq. (60): `5 sin(0.4πt)` for 0 ≤ t ≤ 20 s.
        G1 = 1,
        /// Group 2.1, eq. (61): `10 sin(t) / (1 + 0.5 t²)` for 0 ≤ t ≤ 20 s.
        G2_1 = 2,
        /// Group 2.2, eq. (62): steps, ramp and sine pieces, see [`Profile::breakpoints`].
        G2_2 = 3,
    }
}

/// End of the disturbance window: every profile is 0 after it.
const END: f64 = 20.0;

impl Profile {
    /// Times (s) at which d or its formula changes, ascending; an integrator must stop there.
    pub fn breakpoints(&self) -> &'static [f64] {
        match self {
            Self::None => &[],
            Self::G1 | Self::G2_1 => &[END],
            Self::G2_2 => &[2.0, 8.0, 12.0, END],
        }
    }

    /// Index of the piece that holds at `t`: piece k covers `[b_{k-1}, b_k)` with `b_{-1} = −∞`,
    /// so a breakpoint time belongs to the piece that starts there.
    ///
    /// Profiles are defined for t ≥ 0; negative times fall in piece 0.
    pub fn segment(&self, t: f64) -> usize {
        self.breakpoints().iter().take_while(|&&b| t >= b).count()
    }

    /// Piece `seg`'s formula at any `t`, including outside the piece, so an integrator working
    /// on `[b_{k-1}, b_k]` sees one smooth function up to and including the right end.
    /// Pieces past the last breakpoint (and unknown indices) are 0.
    pub fn value_on_segment(&self, t: f64, seg: usize) -> f64 {
        match (self, seg) {
            (Self::G1, 0) => 5.0 * (0.4 * PI * t).sin(),
            (Self::G2_1, 0) => 10.0 * t.sin() / (1.0 + 0.5 * t * t),
            (Self::G2_2, 1) => 5.0,
            (Self::G2_2, 2) => -0.5 * t + 5.0,
            (Self::G2_2, 3) => 5.0 * (0.2 * PI * t).sin() + 5.0,
            _ => 0.0,
        }
    }

    /// d(t) (N) as the §7 table defines it.
    ///
    /// At a breakpoint the new piece holds, except at exactly t = 20 s: the table's
    /// "0 ≤ t ≤ 20" closes the last disturbance piece there, so d(20) is that piece's value and
    /// d = 0 only for t > 20.
    pub fn value(&self, t: f64) -> f64 {
        let seg = self.segment(t);
        let seg = if t == END && seg > 0 { seg - 1 } else { seg };
        self.value_on_segment(t, seg)
    }
}

/// The disturbance a plant applies: a profile times a gain of any sign, d = gain · profile(t)
/// (the plant FMU's `disturbance` and `disturbance_gain`). The gain scales the profile only;
/// the breakpoints stay the profile's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Disturbance {
    /// The profile d(t).
    pub profile: Profile,
    /// Its gain (1: the paper's profile, −1: its mirror image).
    pub gain: f64,
}

impl From<Profile> for Disturbance {
    /// The profile itself, gain 1.
    fn from(profile: Profile) -> Self {
        Self { profile, gain: 1.0 }
    }
}

impl Disturbance {
    /// gain · [`Profile::value`].
    pub fn value(&self, t: f64) -> f64 {
        self.gain * self.profile.value(t)
    }

    /// gain · [`Profile::value_on_segment`].
    pub fn value_on_segment(&self, t: f64, seg: usize) -> f64 {
        self.gain * self.profile.value_on_segment(t, seg)
    }

    /// [`Profile::segment`].
    pub fn segment(&self, t: f64) -> usize {
        self.profile.segment(t)
    }

    /// [`Profile::breakpoints`].
    pub fn breakpoints(&self) -> &'static [f64] {
        self.profile.breakpoints()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn values_at_sample_times() {
        assert!(close(Profile::G1.value(0.625), 5.0 * (0.25 * PI).sin()));
        assert!(close(Profile::G1.value(1.25), 5.0));
        assert!(close(Profile::G2_1.value(1.0), 10.0 * 1f64.sin() / 1.5));
        assert!(close(Profile::G2_1.value(4.0), 10.0 * 4f64.sin() / 9.0));
        assert!(close(Profile::G2_2.value(1.0), 0.0));
        assert!(close(Profile::G2_2.value(5.0), 5.0));
        assert!(close(Profile::G2_2.value(10.0), 0.0));
        assert!(close(
            Profile::G2_2.value(15.0),
            5.0 * (3.0 * PI).sin() + 5.0
        ));
        assert!(close(Profile::G2_2.value(17.5), 0.0));
        for t in [0.0, 3.0, 12.0, 25.0] {
            assert_eq!(Profile::None.value(t), 0.0);
        }
    }

    #[test]
    fn jumps_and_continuity_at_breakpoints() {
        let g22 = Profile::G2_2;
        let eps = 1e-9;
        // (t, left limit, value at t)
        for (t, left, at) in [
            (2.0, 0.0, 5.0),
            (8.0, 5.0, 1.0),
            (12.0, -1.0, 5.0 * (2.4 * PI).sin() + 5.0),
        ] {
            assert!((g22.value(t - eps) - left).abs() < 1e-8, "left of {t}");
            assert!(close(g22.value(t), at), "at {t}");
            assert!((g22.value(t + eps) - at).abs() < 1e-8, "right of {t}");
        }
        // t = 20 still belongs to the last piece; d = 0 just after.
        assert!(close(g22.value(20.0), 5.0));
        assert_eq!(g22.value(20.0 + 1e-12), 0.0);
        assert!(close(Profile::G2_1.value(20.0), 10.0 * 20f64.sin() / 201.0));
        assert_eq!(Profile::G2_1.value(20.000_001), 0.0);
        assert!(Profile::G1.value(20.0).abs() < 1e-12);
        assert_eq!(Profile::G1.value(21.0), 0.0);
    }

    #[test]
    fn segments_and_their_formulas() {
        let g22 = Profile::G2_2;
        assert_eq!(g22.breakpoints(), &[2.0, 8.0, 12.0, 20.0]);
        assert_eq!(Profile::G1.breakpoints(), &[20.0]);
        assert_eq!(Profile::G2_1.breakpoints(), &[20.0]);
        assert!(Profile::None.breakpoints().is_empty());
        let expected = [
            (0.0, 0),
            (1.999, 0),
            (2.0, 1),
            (7.9, 1),
            (8.0, 2),
            (12.0, 3),
            (20.0, 4),
            (30.0, 4),
        ];
        for (t, seg) in expected {
            assert_eq!(g22.segment(t), seg, "t = {t}");
        }
        // A piece's formula holds up to and including its right end.
        assert!(close(g22.value_on_segment(8.0, 1), 5.0));
        assert!(close(g22.value_on_segment(12.0, 2), -1.0));
        assert!(close(g22.value_on_segment(2.0, 0), 0.0));
        assert!(close(
            Profile::G2_1.value_on_segment(20.0, 0),
            Profile::G2_1.value(20.0)
        ));
        assert_eq!(g22.value_on_segment(5.0, 99), 0.0);
    }

    #[test]
    fn the_gain_scales_every_piece_and_keeps_the_breakpoints() {
        for profile in [Profile::G1, Profile::G2_1, Profile::G2_2] {
            let scaled = Disturbance {
                profile,
                gain: -2.5,
            };
            assert_eq!(scaled.breakpoints(), profile.breakpoints());
            for t in [0.3, 2.0, 5.0, 9.0, 12.0, 15.5, 20.0, 21.0] {
                assert_eq!(
                    scaled.value(t),
                    -2.5 * profile.value(t),
                    "{profile:?} t = {t}"
                );
                let seg = profile.segment(t);
                assert_eq!(scaled.segment(t), seg);
                assert_eq!(
                    scaled.value_on_segment(t, seg),
                    -2.5 * profile.value_on_segment(t, seg)
                );
            }
            // Gain 1 is the profile itself, bit for bit; −1 its exact mirror image.
            let unit = Disturbance::from(profile);
            let mirror = Disturbance {
                profile,
                gain: -1.0,
            };
            for t in [0.7, 3.1, 13.3] {
                assert_eq!(unit.value(t).to_bits(), profile.value(t).to_bits());
                assert_eq!(mirror.value(t).to_bits(), (-profile.value(t)).to_bits());
            }
        }
    }

    #[test]
    fn selector_conversion() {
        for (i, p) in [Profile::None, Profile::G1, Profile::G2_1, Profile::G2_2]
            .into_iter()
            .enumerate()
        {
            assert_eq!(Profile::try_from(i as i32), Ok(p));
            assert_eq!(i32::from(p), i as i32);
        }
        let err = Profile::try_from(4).unwrap_err();
        assert_eq!((err.min, err.max), (0, 3));
        assert!(err.to_string().contains("0..=3"), "{err}");
        assert!(Profile::try_from(-1).is_err());
    }
}
