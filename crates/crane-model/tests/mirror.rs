//! The mirror test on the native loop: a run and its mirror image in x (−x0, −p_d and
//! −disturbance_gain) are the same motion reflected, so every metric, defined relative to the
//! move from x0 to p_d in either direction, must be the same: tr, tr strict and ts as the
//! same sample times, θmax, θres, emax, Fmax and φ̃max to 1e-9 relative. For G1, G2.1 and
//! G2.2 and 20 seeded random (x0, p_d) pairs, among them 20 → 5, −5 → 5, x0 = p_d and moves
//! shorter than the 2 cm band, with the disturbance held or continuous. Seeded, with
//! `exponent_rule` set explicitly (published).

use crane_model::closed_loop::{ClosedLoopConfig, SimulationOutcome, simulate};
use crane_model::controller::{ExponentRule, Law};
use crane_model::scenario::Scenario;

const H: f64 = 1e-3;
const T_END: f64 = 20.0;

/// splitmix64: a seeded stream of uniform numbers in [0, 1), no dependency needed.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        lo + (hi - lo) * (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn config(scenario: Scenario, hold: bool, x0: f64, p_d: f64, gain: f64) -> ClosedLoopConfig {
    let mut c = ClosedLoopConfig::for_scenario(scenario, Law::Dobc, ExponentRule::Published);
    c.disturbance_hold = hold;
    c.initial_state.x = x0;
    c.target = p_d;
    c.disturbance_gain = gain;
    c
}

fn run(c: &ClosedLoopConfig) -> SimulationOutcome {
    simulate(c, H, T_END, |_| {}).expect("the run completes")
}

/// Runs (x0 → p_d, gain 1) and its mirror, d held or continuous; asserts the same metrics;
/// returns the first.
fn check_mirror(scenario: Scenario, hold: bool, x0: f64, p_d: f64) -> SimulationOutcome {
    let a = run(&config(scenario, hold, x0, p_d, 1.0));
    let b = run(&config(scenario, hold, -x0, -p_d, -1.0));
    let what = format!("{scenario:?} hold {hold} {x0} → {p_d}");
    let (ma, mb) = (a.metrics, b.metrics);
    assert_eq!(ma.rise_time, mb.rise_time, "{what}: tr");
    assert_eq!(
        ma.rise_time_strict, mb.rise_time_strict,
        "{what}: tr strict"
    );
    assert_eq!(a.settling_time, b.settling_time, "{what}: ts");
    assert_eq!(ma.short_move, mb.short_move, "{what}: short move");
    assert_eq!(ma.start_position, -mb.start_position, "{what}: x0");
    for (name, u, v) in [
        ("θmax", ma.theta_max_deg, mb.theta_max_deg),
        ("θres", ma.theta_residual_deg, mb.theta_residual_deg),
        ("emax", ma.position_error_max, mb.position_error_max),
        ("Fmax", ma.force_max, mb.force_max),
        ("φ̃max", ma.phi_d_error_max, mb.phi_d_error_max),
    ] {
        assert!(
            (u - v).abs() <= 1e-9 * u.abs().max(v.abs()),
            "{what}: {name} {u} vs mirror {v}"
        );
    }
    a
}

#[test]
fn the_paper_scenarios_and_their_mirrors_have_the_same_metrics() {
    for scenario in [Scenario::G1, Scenario::G2_1, Scenario::G2_2] {
        let a = check_mirror(scenario, true, 0.0, scenario.target());
        // The +x move from 0 is the paper's: it rises (8.67 s for G1, Table 1), and its mirror
        // towards −x, which the old x ≥ p_d − 2 cm rule gave tr = 0, rises with it.
        let tr = a.metrics.rise_time.expect("a rise");
        assert!(tr > 8.0, "{scenario:?}: tr {tr}");
        assert!(a.settling_time.expect("settles") >= tr);
    }
}

#[test]
fn seeded_random_moves_and_their_mirrors_have_the_same_metrics() {
    let mut rng = Rng(0x0017_1726);
    let mut pairs = vec![(20.0, 5.0), (-5.0, 5.0), (3.0, 3.0), (-7.0, -7.013)];
    while pairs.len() < 20 {
        pairs.push((rng.uniform(-20.0, 20.0), rng.uniform(-20.0, 20.0)));
    }
    let (mut short, mut arrived) = (0, 0);
    for (i, &(x0, p_d)) in pairs.iter().enumerate() {
        let scenario = [Scenario::G1, Scenario::G2_1, Scenario::G2_2][i % 3];
        let a = check_mirror(scenario, i % 2 == 1, x0, p_d);
        let m = a.metrics;
        assert_eq!(m.short_move, (p_d - x0).abs() < 0.02, "{x0} → {p_d}");
        if m.short_move {
            short += 1;
            assert_eq!(m.rise_time, Some(0.0), "{x0} → {p_d}: tr of a short move");
        } else if m.rise_time.is_some_and(|t| t > 0.0) {
            arrived += 1;
        }
        if x0 == p_d {
            assert_eq!(m.rise_time_strict, Some(0.0));
        }
    }
    assert_eq!(short, 2, "x0 = p_d and the 1.3 cm move");
    // Every long move arrives within 20 s, towards +x or −x.
    assert_eq!(arrived, pairs.len() - short);
}
