//! The observer's two discretizations and the force limit (issue 9), on the pure-Rust law and
//! the native closed loop.
//!
//! `cargo test -p crane-model --release --test discretization -- --nocapture` prints the
//! step-size table.

use crane_model::closed_loop::{ClosedLoopConfig, Coupling, SimulationError, simulate};
use crane_model::controller::{
    Controller, ControllerParams, ControllerState, Discretization, ExponentRule, InputError, Law,
    Measurement, implicit_observer_error, sig,
};
use crane_model::metrics::{Metrics, MetricsRecorder};
use crane_model::scenario::Scenario;

/// xorshift64*, enough for reproducible test inputs.
struct Rng(u64);
impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.unit()).exp()
    }
}

/// Bisection on |e*| ∈ [0, |r|] to the last bit: slow, but obviously right.
fn bisection_root(r: f64, h: f64, c1: f64, a1: f64, c2: f64, a2: f64) -> f64 {
    let s = r.abs();
    let f = |y: f64| y + h * (c1 * y.powf(a1) + c2 * y.powf(a2)) - s;
    let (mut lo, mut hi) = (0.0f64, s);
    for _ in 0..2000 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    r.signum() * 0.5 * (lo + hi)
}

#[test]
fn implicit_root_agrees_with_bisection_over_wide_ranges() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut worst = 0.0f64;
    for _ in 0..20_000 {
        let r = rng.log_uniform(1e-200, 1e200) * if rng.unit() < 0.5 { -1.0 } else { 1.0 };
        let h = rng.log_uniform(1e-6, 10.0);
        let c1 = rng.log_uniform(1e-3, 1e3);
        let c2 = rng.log_uniform(1e-3, 1e3);
        let a1 = rng.uniform(1.0, 40.0);
        let a2 = rng.uniform(0.05, 0.95);
        let got = implicit_observer_error(r, h, c1, a1, c2, a2);
        let want = bisection_root(r, h, c1, a1, c2, a2);
        assert!(
            got.is_finite() && got.signum() == r.signum(),
            "r {r}: {got}"
        );
        assert!(got.abs() <= r.abs());
        let diff = (got - want).abs();
        if want != 0.0 {
            worst = worst.max(diff / want.abs());
        }
        assert!(
            diff <= 1e-12 * want.abs() + f64::MIN_POSITIVE, // subnormal roots: absolute
            "r {r} h {h} c1 {c1} a1 {a1} c2 {c2} a2 {a2}: {got} vs {want}"
        );
    }
    println!("worst relative difference to bisection: {worst:e}");
    assert_eq!(implicit_observer_error(0.0, 1e-3, 2.0, 30.0, 2.0, 0.5), 0.0);
    assert!(implicit_observer_error(f64::NAN, 1e-3, 2.0, 30.0, 2.0, 0.5).is_nan());
}

/// The observer alone at constant θ and constant φd: ξ4 moves exactly as the observer's model
/// says, with the u the controller applied (recovered from its F). The implicit, consistent
/// estimate lands on φd; the explicit one chatters at about (ρd + kd)·h.
#[test]
fn constant_phi_d_implicit_settles_explicit_chatters() {
    let h = 1e-3;
    let phi_d = 0.3;
    let run = |discretization| {
        let p = ControllerParams {
            discretization,
            ..ControllerParams::default()
        };
        let c = Controller::new(p).unwrap();
        let theta: f64 = 0.05;
        let (sin, cos) = theta.sin_cos();
        let big_g = p.gravity / (cos * cos);
        let inertia = p.trolley_mass + p.payload_mass * sin * sin;
        let phi_u = -inertia * p.cable_length / cos;
        let mut state = ControllerState::default();
        let mut theta_dot = 0.0f64;
        let mut tail = 0.0f64;
        for k in 0..5000 {
            let m = Measurement {
                x: 14.0,
                x_dot: 0.0,
                theta,
                theta_dot,
                p_d: 15.0,
            };
            let out = c.step(&mut state, &m, h).unwrap();
            if k >= 3000 {
                tail = tail.max((out.phi_d_hat - phi_d).abs());
            }
            let swing = p.payload_mass * p.cable_length * theta_dot * theta_dot * sin;
            let gravity = (p.trolley_mass + p.payload_mass) * p.gravity * sin / cos;
            let u = (out.force + swing + gravity) / phi_u;
            let curvature = 2.0 * theta_dot * theta_dot * sin / cos;
            let xi4 = -big_g * theta_dot;
            let xi4_next = xi4 - h * big_g * (u + phi_d + curvature);
            theta_dot = -xi4_next / big_g;
        }
        tail
    };
    let implicit = run(Discretization::Implicit);
    let explicit = run(Discretization::Explicit);
    let q = (0.01 + 1.0) * h;
    println!("constant φd: |φ̃| over 3..5 s: implicit {implicit:e}, explicit {explicit:e}");
    assert!(implicit < 1e-9, "implicit {implicit}");
    assert!(explicit > 0.5 * q, "explicit {explicit}");
}

/// The FMU alone, as every tool's default run drives it: constant inputs for 1000 s at 1 ms.
/// Implicit: always finite (F grows as ∫μ winds up, ~1.4e5 N, unless a limit is set, which F
/// then never exceeds). Explicit: its Euler update of ζ diverges after about 10 s.
#[test]
fn open_loop_stays_finite_for_1000_s_only_with_the_implicit_scheme() {
    let h = 1e-3;
    let m = Measurement {
        p_d: 15.0,
        ..Measurement::default()
    };
    let run = |discretization, force_limit| {
        let c = Controller::new(ControllerParams {
            discretization,
            force_limit,
            ..ControllerParams::default()
        })
        .unwrap();
        let mut state = ControllerState::default();
        let mut f_max = 0.0f64;
        let mut last = 0.0;
        for k in 0..1_000_000u64 {
            match c.step(&mut state, &m, h) {
                Ok(out) => {
                    f_max = f_max.max(out.force.abs());
                    last = out.force;
                    assert!(out.phi_d_hat.is_finite() && out.e.is_finite() && out.w.is_finite());
                }
                Err(e) => return Err((k as f64 * h, e)),
            }
        }
        Ok((f_max, last))
    };
    let (f_max, last) = run(Discretization::Implicit, 0.0).unwrap();
    println!("implicit, no limit: F(1000 s) = {last:.4e} N, max |F| = {f_max:.4e} N");
    assert!(
        (5e4..5e5).contains(&last.abs()),
        "F grows linearly with ∫μ: {last}"
    );
    let (f_max, _) = run(Discretization::Implicit, 40.0).unwrap();
    assert!(f_max <= 40.0);
    let (t, e) = run(Discretization::Explicit, 0.0).unwrap_err();
    println!("explicit: refused at t = {t} s: {e}");
    assert!((5.0..20.0).contains(&t), "t = {t}");
}

fn g1(discretization: Discretization, coupling: Coupling, force_limit: f64) -> ClosedLoopConfig {
    let mut config =
        ClosedLoopConfig::for_scenario(Scenario::G1, Law::Dobc, ExponentRule::Published);
    config.disturbance_hold = true;
    config.coupling = coupling;
    config.controller.discretization = discretization;
    config.controller.force_limit = force_limit;
    config
}

struct Outcome {
    metrics: Metrics,
    x_end: f64,
    overshoot: f64,
    f_abs_max: f64,
}

fn run(config: &ClosedLoopConfig, h: f64) -> Result<Outcome, SimulationError> {
    let mut recorder = MetricsRecorder::new(config.target);
    let mut overshoot = 0.0f64;
    let mut f_abs_max = 0.0f64;
    let outcome = simulate(config, h, 20.0, |s| {
        recorder.record(s);
        overshoot = overshoot.max(s.state.x - config.target);
        f_abs_max = f_abs_max.max(s.force.abs());
    })?;
    Ok(Outcome {
        metrics: recorder.metrics(),
        x_end: outcome.state.x,
        overshoot,
        f_abs_max,
    })
}

const STEPS: [f64; 5] = [1e-3, 1e-2, 5e-2, 1e-1, 2e-1];

/// G1 (published rule, d held) for h from 1 ms to 200 ms, both couplings. Up to 50 ms the
/// implicit scheme ends within 5 cm of p_d with θres < 1.5° in both couplings. 100 and 200 ms
/// are printed, not judged: there the loop's quality is a property of the gains and the delay.
/// The implicit law itself never fails: the one run that stops (200 ms, Jacobi) is a closed
/// loop that the one-step delay destabilises (also with the observer switched off), and the
/// controller refuses the swing past `theta_limit` as the illegal input it is. The explicit
/// scheme's own ζ update diverges at 100 ms with Jacobi.
#[test]
fn implicit_scheme_completes_g1_at_every_step_size_and_coupling() {
    println!("G1, published rule, d held: h, coupling, discretization -> metrics");
    for coupling in [Coupling::GaussSeidel, Coupling::Jacobi] {
        for h in STEPS {
            for d in [Discretization::Implicit, Discretization::Explicit] {
                match run(&g1(d, coupling, 0.0), h) {
                    Ok(o) => {
                        let m = o.metrics;
                        println!(
                            "{h:>6} {coupling:?} {d:?}: tr {:?} θmax {:.3} θres {:.3} emax {:.4} Fmax {:.2} φ̃max {:.4} |x(20)-pd| {:.4}",
                            m.rise_time,
                            m.theta_max_deg,
                            m.theta_residual_deg,
                            m.position_error_max,
                            m.force_max,
                            m.phi_d_error_max,
                            (o.x_end - 15.0).abs()
                        );
                        if d == Discretization::Implicit && h <= 0.05 {
                            assert!((o.x_end - 15.0).abs() < 0.05, "{h} {coupling:?}");
                            assert!(m.theta_residual_deg < 1.5, "{h} {coupling:?}");
                        }
                    }
                    Err(e) => {
                        println!("{h:>6} {coupling:?} {d:?}: failed: {e}");
                        let law_failed = matches!(
                            e,
                            SimulationError::Input {
                                error: InputError::NonFiniteResult { .. },
                                ..
                            }
                        );
                        if d == Discretization::Implicit {
                            assert!(h > 0.1 && !law_failed, "{h} {coupling:?}: {e}");
                        }
                    }
                }
            }
        }
    }
}

/// A 40 N limit on G1 (published rule; unlimited peak 70 N): |F| ≤ 40 N throughout, and with
/// both anti-windups the run still lands (overshoot 2.6 cm, φ̃max 0.0011). That plain clamping
/// and ∫μ-only anti-windup do worse is shown against the Python reference's variants.
#[test]
fn force_limit_bounds_f_and_the_run_still_lands() {
    let limited = run(
        &g1(Discretization::Implicit, Coupling::GaussSeidel, 40.0),
        1e-3,
    )
    .unwrap();
    let m = limited.metrics;
    println!(
        "40 N limit: max |F| {:.3}, overshoot {:.4} m, |x(20)-pd| {:.4} m, φ̃max {:.5}",
        limited.f_abs_max,
        limited.overshoot,
        (limited.x_end - 15.0).abs(),
        m.phi_d_error_max
    );
    assert!(limited.f_abs_max <= 40.0);
    assert!(limited.overshoot < 0.05);
    assert!((limited.x_end - 15.0).abs() < 0.02);
    assert!(m.phi_d_error_max < 0.01);
    for d in [Discretization::Implicit, Discretization::Explicit] {
        let explicit = run(&g1(d, Coupling::GaussSeidel, 40.0), 1e-3).unwrap();
        assert!(explicit.f_abs_max <= 40.0, "{d:?}");
    }
}

/// The law's terms each matter with gains other than the defaults: a sanity check that
/// `sig` is odd and the exponents enter (so the randomized replays can see them).
#[test]
fn sig_is_odd_and_uses_its_exponent() {
    for (y, a) in [(0.3, 30.0), (-0.3, 0.5), (2.0, 0.5)] {
        assert_eq!(sig(-y, a), -sig(y, a));
        assert!((sig(y, a).abs() - y.abs().powf(a)).abs() < 1e-15);
    }
}
