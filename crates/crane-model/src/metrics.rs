//! The performance measures of Section 4.1 (§7), accumulated one sample at a time so any
//! master (native loop or FMU co-simulation) can compute them without storing a trajectory.

use crate::plant::PlantState;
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

/// The Table 1 measures of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// tr: first t with x ≥ pd − band (s); `None` if never reached.
    pub rise_time: Option<f64>,
    /// First t with x ≥ pd (s); `None` if never reached.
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
}

impl Metrics {
    /// The cells of a Table 1 row in the tables' column order: tr, tr (x ≥ pd), θmax, θres,
    /// emax, Fmax and φ̃max, the last `None` for a law without an observer (EDC, PSCDC: φ̂d is
    /// 0 and the "error" would just be |φd|).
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
            },
        }
    }

    /// The target position pd the errors refer to.
    pub const fn target(&self) -> f64 {
        self.target
    }

    /// Adds one sample. Rise times assume motion towards +x, as in all of the paper's runs.
    /// The residual window includes t within 1e-9·max(1,|t|) below its start, so that
    /// t_k = k·h rounding does not drop the sample at exactly 10 s.
    pub fn record(&mut self, s: &Sample) {
        let m = &mut self.metrics;
        let x = s.state.x;
        if m.rise_time.is_none() && x >= self.target - self.band {
            m.rise_time = Some(s.t);
        }
        if m.rise_time_strict.is_none() && x >= self.target {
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
