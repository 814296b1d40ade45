//! The two checks of a result signal against its reference: the stated absolute tolerance
//! (max error over the reference's rows, with the worst time) and the FMI Cross-Check ε-band
//! as FMPy computes it (`fmpy.util.validate_signal` and `validate_result`).

use super::table::{Side, read, same_instant};

/// The outcome of the tolerance check of one signal.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorCheck {
    /// Largest |result - reference| over the reference rows.
    pub max_error: f64,
    /// Where it is largest.
    pub worst_time: f64,
    /// The result there.
    pub worst_result: f64,
    /// The reference there (of two rows at one instant, the nearer).
    pub worst_reference: f64,
    /// The reference row the result does not reach (a run that stopped early).
    pub missing_from: Option<f64>,
}

/// Compares `result` (at `result_time`, non-decreasing) with the reference rows. At a
/// reference time the result is taken at the same instant, else interpolated between its
/// neighbours; an instant the reference lists twice (a jump: left and right value) is met by
/// the nearer of the two, because at a jump an importer may report either side.
pub fn max_error(
    result_time: &[f64],
    result: &[f64],
    reference_time: &[f64],
    reference: &[f64],
) -> ErrorCheck {
    let mut check = ErrorCheck {
        max_error: 0.0,
        worst_time: reference_time.first().copied().unwrap_or(0.0),
        worst_result: f64::NAN,
        worst_reference: f64::NAN,
        missing_from: None,
    };
    let last = result_time.last().copied();
    let mut first = true;
    let mut i = 0;
    while i < reference_time.len() {
        let t = reference_time[i];
        let mut j = i + 1;
        while j < reference_time.len() && same_instant(reference_time[j], t) {
            j += 1;
        }
        // at an instant the result lists twice (an event), the value after it
        let Some(y) = read(result_time, result, t, Side::Right) else {
            if last.is_none_or(|l| t > l) {
                check.missing_from = Some(t);
                break;
            }
            i = j;
            continue;
        };
        let (err, r) = reference[i..j].iter().map(|&r| ((y - r).abs(), r)).fold(
            (f64::INFINITY, f64::NAN),
            |a, b| if b.0 < a.0 { b } else { a },
        );
        // A NaN result (no number to compare) is always the worst.
        if first || err.is_nan() || err > check.max_error {
            first = false;
            check.max_error = if err.is_nan() { f64::INFINITY } else { err };
            check.worst_time = t;
            check.worst_result = y;
            check.worst_reference = r;
        }
        i = j;
    }
    check
}

/// FMPy's band: the number of samples the reference is resampled to.
pub const BAND_SAMPLES: usize = 1000;
/// FMPy's band: the width of the min/max window in samples (`size=20` of scipy's
/// `minimum_filter1d`, i.e. samples i - 10 to i + 9).
pub const BAND_WINDOW: usize = 20;
/// FMPy's band: its vertical margin as a fraction of the resampled reference's range.
pub const BAND_MARGIN: f64 = 0.1;
/// FMPy's pass mark: a result passes with fewer than this fraction of its samples outside.
pub const BAND_PASS_FRACTION: f64 = 0.1;

/// The outcome of the ε-band check of one signal.
#[derive(Clone, Debug, PartialEq)]
pub struct BandCheck {
    /// Samples of the result outside the band.
    pub outside: usize,
    /// Samples of the result.
    pub samples: usize,
    /// The first result time outside the band.
    pub first_outside: Option<f64>,
}

impl BandCheck {
    /// The fraction of samples outside, as FMPy's `validate_result` counts it.
    pub fn fraction(&self) -> f64 {
        if self.samples == 0 {
            1.0
        } else {
            self.outside as f64 / self.samples as f64
        }
    }

    /// FMPy's verdict: passed when fewer than 10 % of the samples fall outside.
    pub fn passed(&self) -> bool {
        self.samples >= 2 && self.fraction() < BAND_PASS_FRACTION
    }
}

/// The Cross-Check ε-band test of FMPy 0.3 (`validate_signal`): the reference is resampled
/// linearly to 1000 points over its time span (repeated times nudged apart by 1e-13 s), a band
/// is the min/max over a 20-sample window widened by 10 % of the resampled reference's range
/// (10 % of |value| for a constant, 0.5 for zero), and every result sample strictly inside the
/// span is checked against the band interpolated at its time.
pub fn band(
    result_time: &[f64],
    result: &[f64],
    reference_time: &[f64],
    reference: &[f64],
) -> BandCheck {
    let mut t_ref = reference_time.to_vec();
    for i in 1..t_ref.len() {
        while t_ref[i - 1] >= t_ref[i] {
            t_ref[i] += 1e-13;
        }
    }
    let (t0, t1) = (t_ref[0], t_ref[t_ref.len() - 1]);
    let step = (t1 - t0) / (BAND_SAMPLES - 1) as f64;
    let t_band: Vec<f64> = (0..BAND_SAMPLES)
        .map(|i| {
            if i == BAND_SAMPLES - 1 {
                t1
            } else {
                t0 + i as f64 * step
            }
        })
        .collect();
    let y_band: Vec<f64> = t_band
        .iter()
        .map(|&t| interp(t, &t_ref, reference))
        .collect();
    let (lo, hi) = y_band
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| {
            (a.min(y), b.max(y))
        });
    let w = if lo == hi {
        if lo == 0.0 {
            0.5
        } else {
            lo.abs() * BAND_MARGIN
        }
    } else {
        (hi - lo) * BAND_MARGIN
    };
    let half = BAND_WINDOW / 2;
    let n = y_band.len();
    let window = |i: usize| &y_band[i.saturating_sub(half)..(i + BAND_WINDOW - half).min(n)];
    let y_min: Vec<f64> = (0..n)
        .map(|i| window(i).iter().copied().fold(f64::INFINITY, f64::min) - w)
        .collect();
    let y_max: Vec<f64> = (0..n)
        .map(|i| window(i).iter().copied().fold(f64::NEG_INFINITY, f64::max) + w)
        .collect();
    let mut check = BandCheck {
        outside: 0,
        samples: result_time.len(),
        first_outside: None,
    };
    for (&t, &y) in result_time.iter().zip(result) {
        if !(t > t_band[0] && t < t_band[n - 1]) {
            continue;
        }
        let (a, b) = (interp(t, &t_band, &y_min), interp(t, &t_band, &y_max));
        // numpy's comparisons: a NaN result is never below nor above, so it is not counted
        if y < a || y > b {
            check.outside += 1;
            check.first_outside.get_or_insert(t);
        }
    }
    check
}

/// numpy's `interp`: linear, constant beyond the ends (`xs` strictly increasing).
fn interp(x: f64, xs: &[f64], ys: &[f64]) -> f64 {
    let n = xs.len();
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[n - 1] {
        return ys[n - 1];
    }
    let i = xs.partition_point(|&v| v <= x);
    let (x0, x1) = (xs[i - 1], xs[i]);
    let slope = (ys[i] - ys[i - 1]) / (x1 - x0);
    slope * (x - x0) + ys[i - 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, t1: f64) -> Vec<f64> {
        (0..n).map(|i| t1 * i as f64 / (n - 1) as f64).collect()
    }

    #[test]
    fn the_error_is_taken_at_reference_times_and_a_jump_is_met_by_either_side() {
        let rt = [0.0, 1.0, 2.0, 3.0];
        let ry = [0.0, 1.0, 5.0, 5.0];
        // reference: a jump at 2 from 1 to 5 (two rows), then 5
        let (ft, fy) = ([0.0, 1.0, 2.0, 2.0, 3.0], [0.0, 1.0, 1.0, 5.0, 5.0]);
        let left = max_error(&rt, &[0.0, 1.0, 1.0, 5.0], &ft, &fy);
        assert_eq!(left.max_error, 0.0, "the left value at the jump");
        let right = max_error(&rt, &ry, &ft, &fy);
        assert_eq!(right.max_error, 0.0, "the right value at the jump");
        let off = max_error(&rt, &[0.0, 1.5, 5.0, 5.0], &ft, &fy);
        assert_eq!(
            (off.max_error, off.worst_time, off.worst_result),
            (0.5, 1.0, 1.5)
        );
        // the result is interpolated at a reference time between its rows
        let coarse = max_error(&[0.0, 2.0], &[0.0, 2.0], &[1.0], &[1.25]);
        assert_eq!(coarse.max_error, 0.25);
        // a run that stopped at 1 s misses the rows from 2 s on
        let short = max_error(&[0.0, 1.0], &[0.0, 1.0], &ft, &fy);
        assert_eq!(short.missing_from, Some(2.0));
        // a NaN result is the worst error there is
        let nan = max_error(&rt, &[0.0, f64::NAN, 5.0, 5.0], &ft, &fy);
        assert_eq!((nan.max_error, nan.worst_time), (f64::INFINITY, 1.0));
    }

    #[test]
    fn the_band_is_ten_percent_of_the_range_around_the_windowed_reference() {
        let t = grid(2001, 20.0);
        let y: Vec<f64> = t.iter().map(|t| (0.5 * t).sin()).collect();
        assert_eq!(band(&t, &y, &t, &y).outside, 0);
        // range 2: a shift by 0.19 stays inside the band even where the window adds nothing,
        // a shift by 0.3 leaves it wherever the signal is flat (near its extremes)
        let shifted = |d: f64| y.iter().map(|v| v + d).collect::<Vec<_>>();
        assert_eq!(band(&t, &shifted(0.19), &t, &y).outside, 0);
        let out = band(&t, &shifted(0.3), &t, &y);
        assert!(out.outside > 0 && out.first_outside.is_some(), "{out:?}");
        // a constant reference: 10 % of |value|; zero: 0.5
        let c = vec![2.0; t.len()];
        assert!(
            band(
                &t,
                &shifted(0.0).iter().map(|_| 2.19).collect::<Vec<_>>(),
                &t,
                &c
            )
            .passed()
        );
        assert!(!band(&t, &vec![2.21; t.len()], &t, &c).passed());
        let z = vec![0.0; t.len()];
        assert!(band(&t, &vec![0.49; t.len()], &t, &z).passed());
        assert!(!band(&t, &vec![0.51; t.len()], &t, &z).passed());
    }

    #[test]
    fn the_pass_mark_is_fewer_than_ten_percent_outside() {
        let b = |outside| BandCheck {
            outside,
            samples: 100,
            first_outside: None,
        };
        assert!(b(9).passed());
        assert!(!b(10).passed(), "FMPy: rel_out < 0.1 passes, 0.1 does not");
    }
}
