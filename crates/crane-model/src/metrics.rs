//! The performance measures of Section 4.1 (§7), accumulated one sample at a time so any
//! master (native loop or FMU co-simulation) can compute them without storing a trajectory.

use crate::plant::PlantState;
use core::cmp::Ordering;
use serde::{Deserialize, Serialize};

/// One communication point of a closed-loop run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Sample time t_k (s).
    pub t: f64,
    /// Plant state at t_k.
    pub state: PlantState,
    /// Force F_k (N) computed from that state and held over [t_k, t_k + h].
    pub force: f64,
    /// Observer estimate φ̂d used for F_k (0 for EDC/PSCDC).
    pub phi_d_hat: f64,
    /// The plant's true φd at t_k.
    pub phi_d: f64,
    /// Total disturbance d (N) acting at t_k.
    pub d: f64,
}

/// The Table 1 measures of one run, each relative to the move from x0 (the first sample's
/// x) to pd, in either direction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// tr: first t with |x − pd| < band (s), the same strict band as [`SettlingTime`]; `None`
    /// if never reached. A move shorter than the band ([`Metrics::short_move`]) starts inside
    /// it: tr is the first sample's time, 0.
    pub rise_time: Option<f64>,
    /// First t at which the trolley reaches or passes pd in the direction of the move
    /// (x ≥ pd moving towards +x, x ≤ pd towards −x; at the first sample if x0 = pd) (s);
    /// `None` if never reached.
    pub rise_time_strict: Option<f64>,
    /// θmax: max |θ| (deg).
    pub theta_max_deg: f64,
    /// θres: max |θ| for t ≥ the residual window start (deg).
    pub theta_residual_deg: f64,
    /// emax: max |x − pd| for t ≥ the residual window start (m).
    pub position_error_max: f64,
    /// Fmax: max |F| (N).
    pub force_max: f64,
    /// φ̃max: max |φ̂d − φd| over the run.
    pub phi_d_error_max: f64,
    /// Number of samples recorded.
    pub samples: u64,
    /// x0: the trolley position at the first sample, where the move starts (m).
    pub start_position: f64,
    /// Whether the move is shorter than the band, |pd − x0| < band: the trolley starts within
    /// the band, so tr is 0 and says nothing about the controller.
    pub short_move: bool,
}

impl Metrics {
    /// The cells of a Table 1 row in the tables' column order: tr, tr strict (reaches pd),
    /// θmax, θres, emax, Fmax and φ̃max, the last `None` for a law without an observer (EDC,
    /// PSCDC: φ̂d is 0 and the "error" would just be |φd|).
    pub fn cells(&self, observer: bool) -> [Option<f64>; 7] {
        [
            self.rise_time,
            self.rise_time_strict,
            Some(self.theta_max_deg),
            Some(self.theta_residual_deg),
            Some(self.position_error_max),
            Some(self.force_max),
            observer.then_some(self.phi_d_error_max),
        ]
    }
}

/// Accumulates [`Metrics`] from a stream of samples; fixed size, no allocation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricsRecorder {
    target: f64,
    band: f64,
    residual_from: f64,
    metrics: Metrics,
}

impl MetricsRecorder {
    /// The tables' rise-time band (m).
    pub const DEFAULT_BAND: f64 = 0.02;
    /// Start of the residual window of the simulation tables (s).
    pub const DEFAULT_RESIDUAL_FROM: f64 = 10.0;

    /// Recorder with the simulation tables' definitions (2 cm band, residuals for t ≥ 10 s).
    pub const fn new(target: f64) -> Self {
        Self::with_settings(target, Self::DEFAULT_BAND, Self::DEFAULT_RESIDUAL_FROM)
    }

    /// Recorder with another band or residual window (the experiments use 6 s or 12 s).
    pub const fn with_settings(target: f64, band: f64, residual_from: f64) -> Self {
        Self {
            target,
            band,
            residual_from,
            metrics: Metrics {
                rise_time: None,
                rise_time_strict: None,
                theta_max_deg: 0.0,
                theta_residual_deg: 0.0,
                position_error_max: 0.0,
                force_max: 0.0,
                phi_d_error_max: 0.0,
                samples: 0,
                start_position: 0.0,
                short_move: false,
            },
        }
    }

    /// The target position pd the errors refer to.
    pub const fn target(&self) -> f64 {
        self.target
    }

    /// Adds one sample; the first one fixes x0, the start of the move. The residual window
    /// includes t within 1e-9·max(1,|t|) below its start, so that t_k = k·h rounding does not
    /// drop the sample at exactly 10 s.
    pub fn record(&mut self, s: &Sample) {
        let m = &mut self.metrics;
        let x = s.state.x;
        if m.samples == 0 {
            m.start_position = x;
            m.short_move = (self.target - x).abs() < self.band;
        }
        if m.rise_time.is_none() && (x - self.target).abs() < self.band {
            m.rise_time = Some(s.t);
        }
        // Reached or passed pd in the direction of the move; a move from pd to pd has arrived.
        let reached = match self.target.partial_cmp(&m.start_position) {
            Some(Ordering::Greater) => x >= self.target,
            Some(Ordering::Less) => x <= self.target,
            Some(Ordering::Equal) => true,
            None => false,
        };
        if m.rise_time_strict.is_none() && reached {
            m.rise_time_strict = Some(s.t);
        }
        let theta_deg = s.state.theta.abs().to_degrees();
        m.theta_max_deg = m.theta_max_deg.max(theta_deg);
        if s.t >= self.residual_from - 1e-9 * s.t.abs().max(1.0) {
            m.theta_residual_deg = m.theta_residual_deg.max(theta_deg);
            m.position_error_max = m.position_error_max.max((x - self.target).abs());
        }
        m.force_max = m.force_max.max(s.force.abs());
        m.phi_d_error_max = m.phi_d_error_max.max((s.phi_d_hat - s.phi_d).abs());
        m.samples += 1;
    }

    /// The measures so far.
    pub const fn metrics(&self) -> Metrics {
        self.metrics
    }
}

/// Settling time: the first sample time from which |x − pd| < band and |θ| < the angle band hold
/// at every later sample to the end of the run (`None` if the last sample is outside). Online,
/// fixed size: it keeps the start of the current run of samples inside both bands.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettlingTime {
    target: f64,
    band: f64,
    theta_band: f64,
    since: Option<f64>,
}

impl SettlingTime {
    /// The position band (m) of `tune`'s settling time.
    pub const DEFAULT_BAND: f64 = 0.02;
    /// The swing band (rad) of `tune`'s settling time: 0.5°.
    pub const DEFAULT_THETA_BAND: f64 = 0.5 * std::f64::consts::PI / 180.0;

    /// Settling into |x − target| < 2 cm and |θ| < 0.5°.
    pub const fn new(target: f64) -> Self {
        Self::with_bands(target, Self::DEFAULT_BAND, Self::DEFAULT_THETA_BAND)
    }

    /// Settling into |x − target| < `band` (m) and |θ| < `theta_band` (rad).
    pub const fn with_bands(target: f64, band: f64, theta_band: f64) -> Self {
        Self {
            target,
            band,
            theta_band,
            since: None,
        }
    }

    /// Adds one sample.
    pub fn record(&mut self, s: &Sample) {
        let inside =
            (s.state.x - self.target).abs() < self.band && s.state.theta.abs() < self.theta_band;
        if !inside {
            self.since = None;
        } else if self.since.is_none() {
            self.since = Some(s.t);
        }
    }

    /// The settling time so far (s).
    pub const fn time(&self) -> Option<f64> {
        self.since
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, x: f64, theta_deg: f64, force: f64, phi_d_hat: f64, phi_d: f64) -> Sample {
        Sample {
            t,
            state: PlantState {
                x,
                theta: theta_deg.to_radians(),
                ..PlantState::default()
            },
            force,
            phi_d_hat,
            phi_d,
            d: 0.0,
        }
    }

    #[test]
    fn measures_follow_the_table_definitions() {
        let mut r = MetricsRecorder::new(15.0);
        assert_eq!(r.metrics().rise_time, None);
        r.record(&sample(0.0, 0.0, 0.0, 70.0, 0.0, 0.001));
        r.record(&sample(5.0, 14.97, -12.0, -80.0, 0.01, 0.0));
        r.record(&sample(6.0, 14.985, 3.0, 10.0, 0.0, 0.0));
        r.record(&sample(7.0, 15.01, 1.0, 5.0, 0.0, 0.0));
        r.record(&sample(9.999, 14.0, 2.0, 0.0, 0.0, 0.0));
        // k·h rounding just below 10 s still counts as t ≥ 10.
        r.record(&sample(10.0 - 1e-12, 15.03, -0.5, 0.0, 0.0, 0.0));
        r.record(&sample(15.0, 14.99, 0.2, 0.0, 0.0, -0.02));
        let m = r.metrics();
        assert_eq!(m.rise_time, Some(6.0));
        assert_eq!(m.rise_time_strict, Some(7.0));
        assert!((m.theta_max_deg - 12.0).abs() < 1e-12);
        assert!((m.theta_residual_deg - 0.5).abs() < 1e-12);
        assert!((m.position_error_max - 0.03).abs() < 1e-9);
        assert_eq!(m.force_max, 80.0);
        assert!((m.phi_d_error_max - 0.02).abs() < 1e-15);
        assert_eq!(m.samples, 7);
    }

    #[test]
    fn custom_window_and_band() {
        let mut r = MetricsRecorder::with_settings(0.4, 0.005, 6.0);
        r.record(&sample(1.0, 0.39, 1.0, 1.0, 0.0, 0.0));
        r.record(&sample(2.0, 0.396, 1.0, 1.0, 0.0, 0.0));
        r.record(&sample(6.5, 0.41, 0.1, 1.0, 0.0, 0.0));
        let m = r.metrics();
        assert_eq!(m.rise_time, Some(2.0));
        assert_eq!(m.rise_time_strict, Some(6.5));
        assert!((m.position_error_max - 0.01).abs() < 1e-12);
        assert_eq!(r.target(), 0.4);
    }
    /// tr, tr strict and the short-move flag of a recorder fed positions `xs` at t = 0, 1, 2, …
    fn rise(target: f64, band: f64, xs: &[f64]) -> (Option<f64>, Option<f64>, bool) {
        let mut r = MetricsRecorder::with_settings(target, band, 10.0);
        for (k, &x) in xs.iter().enumerate() {
            r.record(&sample(k as f64, x, 0.0, 0.0, 0.0, 0.0));
        }
        let m = r.metrics();
        assert_eq!(m.start_position, xs[0]);
        (m.rise_time, m.rise_time_strict, m.short_move)
    }

    #[test]
    fn moves_towards_minus_x_rise_when_they_arrive() {
        // 0 → −15: outside the band at 2 s (3 cm short), inside at 3 s, at or past p_d at 4 s.
        let xs = [0.0, -10.0, -14.97, -14.985, -15.01, -14.99];
        assert_eq!(rise(-15.0, 0.02, &xs), (Some(3.0), Some(4.0), false));
        // 20 → 5, all positions positive: the same.
        let xs = [20.0, 10.0, 5.03, 5.019, 4.999, 5.0];
        assert_eq!(rise(5.0, 0.02, &xs), (Some(3.0), Some(4.0), false));
        // −5 → 5 crosses 0 on the way: a +x move.
        let xs = [-5.0, 0.0, 4.97, 4.985, 5.0, 5.01];
        assert_eq!(rise(5.0, 0.02, &xs), (Some(3.0), Some(4.0), false));
        // The mirror of any run (−x, −p_d) has the same rise times.
        let up = [0.3, 2.0, 7.9, 8.01, 7.995, 8.002, 7.99];
        let down: Vec<f64> = up.iter().map(|x| -x).collect();
        assert_eq!(rise(8.0, 0.02, &up), rise(-8.0, 0.02, &down));
        assert_eq!(rise(8.0, 0.02, &up), (Some(3.0), Some(3.0), false));
    }

    #[test]
    fn a_move_from_p_d_or_within_the_band_has_tr_0_and_says_so() {
        // x0 = p_d: both rise times at the first sample.
        assert_eq!(
            rise(5.0, 0.02, &[5.0, 5.03, 5.0]),
            (Some(0.0), Some(0.0), true)
        );
        assert_eq!(
            rise(-3.0, 0.02, &[-3.0, -2.0]),
            (Some(0.0), Some(0.0), true)
        );
        // 1 cm below p_d: tr = 0, p_d first reached at 2 s; 1 cm above: reached going down.
        assert_eq!(
            rise(5.0, 0.02, &[4.99, 4.995, 5.001]),
            (Some(0.0), Some(2.0), true)
        );
        assert_eq!(
            rise(5.0, 0.02, &[5.01, 5.02, 4.9999]),
            (Some(0.0), Some(2.0), true)
        );
        // Exactly a band away (the numbers are exact in binary) is outside, as in ts: no short
        // move, and a sample exactly on the band's edge is not inside it.
        assert_eq!(
            rise(1.0, 0.5, &[0.5, 0.5, 0.75, 1.0]),
            (Some(2.0), Some(3.0), false)
        );
        assert_eq!(
            rise(-1.0, 0.5, &[-0.5, -1.5, -1.25]),
            (Some(2.0), Some(1.0), false)
        );
        let mut s = SettlingTime::with_bands(-1.0, 0.5, 0.1);
        s.record(&sample(0.0, -0.5, 0.0, 0.0, 0.0, 0.0));
        assert_eq!(s.time(), None, "the same band as tr");
    }

    #[test]
    fn a_pass_beyond_p_d_in_one_step() {
        // Into the band beyond p_d in one step: tr and tr strict at that sample.
        assert_eq!(
            rise(15.0, 0.02, &[0.0, 14.9, 15.01]),
            (Some(2.0), Some(2.0), false)
        );
        assert_eq!(
            rise(-15.0, 0.02, &[0.0, -14.9, -15.015]),
            (Some(2.0), Some(2.0), false)
        );
        // Clean over the band: p_d is passed at 2 s, but tr waits for a sample within 2 cm.
        let xs = [0.0, 14.9, 15.05, 15.03, 15.01];
        assert_eq!(rise(15.0, 0.02, &xs), (Some(4.0), Some(2.0), false));
        let xs = [20.0, 5.1, 4.9, 4.99];
        assert_eq!(rise(5.0, 0.02, &xs), (Some(3.0), Some(2.0), false));
        // Never within the band, never at p_d.
        assert_eq!(rise(-15.0, 0.02, &[0.0, -14.0, -14.5]), (None, None, false));
    }

    #[test]
    fn settling_time_is_the_start_of_the_last_stretch_inside_both_bands() {
        let mut s = SettlingTime::new(15.0);
        assert_eq!(s.time(), None);
        // Inside at 1 s, out at 2 s (swing), inside from 3 s on except a position excursion at 5 s.
        let samples = [
            (0.0, 0.0, 0.0),
            (1.0, 14.99, 0.1),
            (2.0, 14.99, 0.6),
            (3.0, 15.01, -0.4),
            (4.0, 14.985, 0.0),
            (5.0, 14.975, 0.0),
            (6.0, 15.0, 0.49),
            (7.0, 15.019, -0.2),
        ];
        let mut expect = [
            None,
            Some(1.0),
            None,
            Some(3.0),
            Some(3.0),
            None,
            Some(6.0),
            Some(6.0),
        ];
        for ((t, x, th), want) in samples.into_iter().zip(expect.iter_mut()) {
            s.record(&sample(t, x, th, 0.0, 0.0, 0.0));
            assert_eq!(s.time(), *want, "after t = {t}");
        }
        // The bands are strict: exactly 2 cm off is outside.
        let mut s = SettlingTime::with_bands(1.0, 0.5, 0.1);
        s.record(&sample(0.0, 1.5, 0.0, 0.0, 0.0, 0.0));
        assert_eq!(s.time(), None);
    }
}
