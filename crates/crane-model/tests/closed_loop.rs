//! The native sampled-data loop of §5 against the §7 reference numbers.
//!
//! `cargo test -p crane-model --test closed_loop -- --nocapture` prints the metrics tables.
//!
//! Disturbance hold: the spec's G2.2 "equations" row (θres 0.218°, φ̃max 0.2234) and the paper's
//! G2.2 θres (0.21 ± 0.01) are reproduced only when d is sampled at the start of each 1 ms step
//! and held over it (`disturbance_hold`, like a Simulink discrete source, and like the plant
//! FMU's parameter of that name). With d(t) continuous G2.2 gives θres 0.2222° and φ̃max 0.22548.
//! So the spec-row assertions for the published rule run with the hold, and a continuous-d test
//! checks what changes without it.

use crane_model::closed_loop::{ClosedLoopConfig, measurement, simulate};
use crane_model::controller::{Controller, ControllerState, Discretization, ExponentRule, Law};
use crane_model::disturbance::Profile;
use crane_model::integrator::{Dopri5, advance_plant};
use crane_model::metrics::Metrics;
use crane_model::scenario::{ReferenceRow, Scenario, equations_table, paper_table1};
use std::sync::OnceLock;

const H: f64 = 1e-3;
const T_END: f64 = 20.0;

#[derive(Clone, Copy)]
struct Run {
    scenario: Scenario,
    law: Law,
    rule: ExponentRule,
    hold: bool,
    metrics: Metrics,
}

/// The §5 reference algorithm (explicit Euler): what the spec's "equations" rows were made with.
fn config(scenario: Scenario, law: Law, rule: ExponentRule, hold: bool) -> ClosedLoopConfig {
    let mut config = ClosedLoopConfig {
        disturbance_hold: hold,
        ..ClosedLoopConfig::for_scenario(scenario, law, rule)
    };
    config.controller.discretization = Discretization::Explicit;
    config
}

fn run(scenario: Scenario, law: Law, rule: ExponentRule, hold: bool) -> Run {
    run_config(config(scenario, law, rule, hold), scenario, law, rule, hold)
}

fn run_config(
    config: ClosedLoopConfig,
    scenario: Scenario,
    law: Law,
    rule: ExponentRule,
    hold: bool,
) -> Run {
    let outcome = simulate(&config, H, T_END, |_| {}).expect("closed loop");
    assert_eq!(outcome.steps, 20_000);
    assert_eq!(outcome.t, T_END);
    let metrics = outcome.metrics;
    assert_eq!(metrics.samples, 20_001, "t_k = k·h for k = 0..=20000");
    Run {
        scenario,
        law,
        rule,
        hold,
        metrics,
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

fn print_table(title: &str, runs: &[Run]) {
    println!("\n{title}");
    println!(
        "{:<6} {:<6} {:<10} {:<5} {:>7} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "case",
        "law",
        "exponents",
        "d",
        "tr",
        "tr_strict",
        "θmax°",
        "θres°",
        "emax",
        "Fmax",
        "φ̃max"
    );
    for r in runs {
        let mut line = format!(
            "{:<6} {:<6} {:<10} {:<5}",
            r.scenario.name(),
            format!("{:?}", r.law),
            format!("{:?}", r.rule),
            if r.hold { "held" } else { "cont" },
        );
        let columns = [(7, 3), (9, 3), (8, 3), (8, 4), (8, 4), (8, 3), (8, 5)];
        for (v, (width, digits)) in r.metrics.cells(true).into_iter().zip(columns) {
            line.push_str(&format!(" {:>width$}", opt(v, digits)));
        }
        println!("{line}");
    }
}

/// All runs once per test binary; the held-d table (and the other laws) is printed here, the
/// continuous-d table by `continuous_disturbance_changes_only_two_g22_cells`.
fn runs() -> &'static [Run; 10] {
    static RUNS: OnceLock<[Run; 10]> = OnceLock::new();
    RUNS.get_or_init(|| {
        use ExponentRule::{Published, Theory};
        let runs = [
            run(Scenario::G1, Law::Dobc, Published, true),
            run(Scenario::G2_1, Law::Dobc, Published, true),
            run(Scenario::G2_2, Law::Dobc, Published, true),
            run(Scenario::G1, Law::Dobc, Published, false),
            run(Scenario::G2_1, Law::Dobc, Published, false),
            run(Scenario::G2_2, Law::Dobc, Published, false),
            run(Scenario::G1, Law::Dobc, Theory, false),
            run(Scenario::G1, Law::Edc, Theory, false),
            run(Scenario::G1, Law::Pscdc, Theory, false),
            run(Scenario::G2_2, Law::Dobc, Theory, false),
        ];
        let held_and_others: Vec<Run> = runs
            .iter()
            .copied()
            .filter(|r| r.hold || r.rule == Theory || r.law != Law::Dobc)
            .collect();
        print_table(
            &format!(
                "closed loop, h = {H} s, {T_END} s, plant rtol 1e-10; d held over each step \
                 (disturbance_hold) for the published rows, continuous for the others"
            ),
            &held_and_others,
        );
        println!("reference rows (controller.md §7):");
        for row in paper_table1().iter().chain(equations_table().iter()) {
            println!(
                "{:<6} {:<6} {:<10} {:<5} {:>7} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8}",
                row.scenario.name(),
                format!("{:?}", row.law),
                format!("{:?}", row.source),
                "",
                opt(row.rise_time, 2),
                "",
                opt(row.theta_max_deg, 2),
                opt(row.theta_residual_deg, 3),
                opt(row.position_error_max, 3),
                opt(row.force_max, 2),
                opt(row.phi_d_error_max, 4)
            );
        }
        runs
    })
}

fn find(scenario: Scenario, law: Law, rule: ExponentRule, hold: bool) -> Metrics {
    runs()
        .iter()
        .find(|r| r.scenario == scenario && r.law == law && r.rule == rule && r.hold == hold)
        .expect("run computed")
        .metrics
}

fn within(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got}, expected {want} ± {tol}"
    );
}

/// The spec's tolerance for G2.2 φ̃max (its 0.2234 is a single chattering extreme).
const PHI_TOL_G22: f64 = 0.002;

/// Checks every cell of an "equations" row, except φ̃max when `check_phi` is false.
fn check_equations_row(row: &ReferenceRow, m: &Metrics, label: &str, check_phi: bool) {
    let name = format!("{} ({label})", row.scenario.name());
    let phi_tol = if row.scenario == Scenario::G2_2 {
        PHI_TOL_G22
    } else {
        0.0005
    };
    // In the order of `Metrics::cells`; the rows give no tr (x ≥ pd).
    let cells = ["tr", "tr x≥pd", "θmax", "θres", "emax", "Fmax", "φ̃max"];
    let tolerances = [0.03, f64::NAN, 0.03, 0.01, 0.003, 0.2, phi_tol];
    for (i, (got, want)) in m.cells(true).into_iter().zip(row.cells()).enumerate() {
        if i == 1 || (i == 6 && !check_phi) {
            continue;
        }
        let what = format!("{name} {}", cells[i]);
        within(&what, got.unwrap(), want.unwrap(), tolerances[i]);
    }
}

/// With d held over each step (what reproduces the spec and the paper), every cell of the
/// three DOBC "equations" rows, G2.2's φ̃max included.
#[test]
fn published_exponents_reproduce_the_equation_rows() {
    for row in equations_table().iter().filter(|r| r.law == Law::Dobc) {
        let m = find(row.scenario, Law::Dobc, ExponentRule::Published, true);
        check_equations_row(row, &m, "d held", true);
    }
}

/// The spec's bound for G2.2 φ̃max (0.2234 ± 0.002), with d held: 0.22444.
#[test]
fn g22_phi_error_matches_the_spec_cell() {
    let m = find(Scenario::G2_2, Law::Dobc, ExponentRule::Published, true);
    within("G2.2 φ̃max", m.phi_d_error_max, 0.2234, PHI_TOL_G22);
}

/// The paper's G2.2 θres (0.21 ± 0.01) needs the hold too: held 0.2179°, continuous 0.2222°.
#[test]
fn g22_residual_swing_matches_the_paper_cell() {
    let m = find(Scenario::G2_2, Law::Dobc, ExponentRule::Published, true);
    within("G2.2 θres", m.theta_residual_deg, 0.21, 0.01);
}

/// The implicit consistent observer (the FMU's default) reproduces every cell of the three DOBC
/// "equations" rows but φ̃max, which it lowers: it does not chatter (G1 0.0013 and G2.1 0.0010,
/// against the explicit 0.0030 and 0.0028), except in G2.2, where φ̃max is the lag behind the
/// disturbance's jumps and stays at the spec's 0.2234 ± 0.002.
#[test]
fn implicit_observer_reproduces_the_equation_rows_with_less_phi_error() {
    for row in equations_table().iter().filter(|r| r.law == Law::Dobc) {
        let mut config = config(row.scenario, Law::Dobc, ExponentRule::Published, true);
        config.controller.discretization = Discretization::Implicit;
        let implicit = run_config(
            config,
            row.scenario,
            Law::Dobc,
            ExponentRule::Published,
            true,
        )
        .metrics;
        let explicit = find(row.scenario, Law::Dobc, ExponentRule::Published, true);
        let g22 = row.scenario == Scenario::G2_2;
        check_equations_row(row, &implicit, "implicit, d held", g22);
        if !g22 {
            assert!(
                implicit.phi_d_error_max < 0.5 * explicit.phi_d_error_max,
                "{}: implicit φ̃max {} vs explicit {}",
                row.scenario.name(),
                implicit.phi_d_error_max,
                explicit.phi_d_error_max
            );
        }
    }
}

/// With d(t) continuous (the plant FMU's default) every cell of the "equations" rows still
/// holds except G2.2 φ̃max, and only G2.2's θres and φ̃max move by more than a quarter of the
/// spec's tolerance: θres 0.2222° (held 0.2179°, so it leaves the paper's 0.21 ± 0.01) and
/// φ̃max 0.22548 (held 0.22444, so it leaves the spec's 0.2234 ± 0.002).
#[test]
fn continuous_disturbance_changes_only_two_g22_cells() {
    let continuous: Vec<Run> = runs()
        .iter()
        .copied()
        .filter(|r| !r.hold && r.law == Law::Dobc && r.rule == ExponentRule::Published)
        .collect();
    print_table(
        &format!("closed loop, h = {H} s, {T_END} s, d(t) continuous (disturbance_hold = false)"),
        &continuous,
    );
    for row in equations_table().iter().filter(|r| r.law == Law::Dobc) {
        let cont = find(row.scenario, Law::Dobc, ExponentRule::Published, false);
        let held = find(row.scenario, Law::Dobc, ExponentRule::Published, true);
        println!(
            "{:<6} continuous − held: θres {:+.5}°  φ̃max {:+.6}  tr {:+.3}  Fmax {:+.4}",
            row.scenario.name(),
            cont.theta_residual_deg - held.theta_residual_deg,
            cont.phi_d_error_max - held.phi_d_error_max,
            cont.rise_time.unwrap() - held.rise_time.unwrap(),
            cont.force_max - held.force_max
        );
        let g22 = row.scenario == Scenario::G2_2;
        check_equations_row(row, &cont, "d continuous", !g22);
        let name = row.scenario.name();
        let same =
            |what: &str, a: f64, b: f64, tol: f64| within(&format!("{name} {what}"), a, b, tol);
        same(
            "tr",
            cont.rise_time.unwrap(),
            held.rise_time.unwrap(),
            0.03 / 4.0,
        );
        same("θmax", cont.theta_max_deg, held.theta_max_deg, 0.03 / 4.0);
        same(
            "emax",
            cont.position_error_max,
            held.position_error_max,
            0.003 / 4.0,
        );
        same("Fmax", cont.force_max, held.force_max, 0.2 / 4.0);
        if !g22 {
            same(
                "θres",
                cont.theta_residual_deg,
                held.theta_residual_deg,
                0.01 / 4.0,
            );
            same(
                "φ̃max",
                cont.phi_d_error_max,
                held.phi_d_error_max,
                0.0005 / 4.0,
            );
        }
    }
    let cont = find(Scenario::G2_2, Law::Dobc, ExponentRule::Published, false);
    let held = find(Scenario::G2_2, Law::Dobc, ExponentRule::Published, true);
    let d_res = cont.theta_residual_deg - held.theta_residual_deg;
    assert!(
        cont.theta_residual_deg > held.theta_residual_deg && (0.003..=0.006).contains(&d_res),
        "G2.2 θres continuous {} vs held {}",
        cont.theta_residual_deg,
        held.theta_residual_deg
    );
    within(
        "G2.2 θres (continuous)",
        cont.theta_residual_deg,
        0.2222,
        0.001,
    );
    assert!((cont.theta_residual_deg - 0.21).abs() > 0.01);
    let d_phi = cont.phi_d_error_max - held.phi_d_error_max;
    assert!(
        (0.0006..=0.0015).contains(&d_phi),
        "G2.2 φ̃max continuous {} vs held {}",
        cont.phi_d_error_max,
        held.phi_d_error_max
    );
    within(
        "G2.2 φ̃max (continuous)",
        cont.phi_d_error_max,
        0.22548,
        0.0002,
    );
    assert!((cont.phi_d_error_max - 0.2234).abs() > PHI_TOL_G22);
}

/// `disturbance_hold` is exactly the plant FMU's: each step advances the undisturbed profile
/// (`Profile::None`) with the constant extra force `d_ext + profile(t_k)`. A hand-written loop
/// doing that must give the same trajectory bit for bit.
#[test]
fn held_loop_is_the_undisturbed_plant_with_d_of_t_k_as_extra_force() {
    let mut config = config(Scenario::G2_2, Law::Dobc, ExponentRule::Published, true);
    config.d_ext = 0.75;
    let t_end = 14.0;
    let mut samples = Vec::new();
    simulate(&config, H, t_end, |s| samples.push(*s)).unwrap();
    let controller = Controller::new(config.controller).unwrap();
    let mut state = ControllerState::default();
    let mut integrator = Dopri5::new(config.rtol, config.atol);
    let mut y = config.initial_state.to_array();
    let n = samples.len() - 1;
    for (k, s) in samples.iter().take(n).enumerate() {
        let t = k as f64 * H;
        // the same grid as `simulate`: t_{k+1} = (k+1)·h, the last one t_end
        let t_next = if k + 1 == n {
            t_end
        } else {
            (k + 1) as f64 * H
        };
        assert_eq!(s.t, t);
        assert_eq!(s.state.to_array(), y, "state at t = {t}");
        assert_eq!(s.d, config.profile.value(t) + config.d_ext);
        let out = controller
            .step(&mut state, &measurement(&y, config.target), t_next - t)
            .unwrap();
        assert_eq!(s.force, out.force);
        y = advance_plant(
            &config.plant,
            Profile::None,
            config.d_ext + config.profile.value(t),
            out.force,
            &mut integrator,
            t,
            y,
            t_next,
        )
        .unwrap();
    }
    assert_eq!(samples.last().unwrap().state.to_array(), y);
    // and holding is not a no-op
    config.disturbance_hold = false;
    let mut last = None;
    simulate(&config, H, t_end, |s| last = Some(s.state)).unwrap();
    assert_ne!(last.unwrap().to_array(), y);
}

/// What G2.2's φ̃max must be on physical grounds: the estimate cannot follow the 12 s jump of φd
/// (Δ ≈ 0.224) faster than (ρd+kd) per second, so φ̃max ≥ Δ − (chatter half-width 2q); and
/// since the sign information of the jump reaches φ̂d one sample late (backward difference e'),
/// φ̂d takes at most one more step the wrong way: φ̃max ≤ Δ + 2q + q, with q = (ρd+kd)h.
/// Holds with d continuous and with d held.
#[test]
fn g22_phi_error_is_the_jump_at_12_s_plus_at_most_three_quanta() {
    for hold in [false, true] {
        let config = config(Scenario::G2_2, Law::Dobc, ExponentRule::Published, hold);
        let q = (config.controller.rho_d + config.controller.k_d) * H;
        let (mut before, mut after) = (f64::NAN, f64::NAN);
        let outcome = simulate(&config, H, T_END, |s| {
            if (s.t - (12.0 - H)).abs() < 1e-9 {
                before = s.phi_d;
            }
            if (s.t - 12.0).abs() < 1e-9 {
                after = s.phi_d;
            }
        })
        .unwrap();
        let jump = (after - before).abs();
        assert!(jump > 0.22 && jump < 0.23, "hold {hold}: jump {jump}");
        let got = outcome.metrics.phi_d_error_max;
        assert!(
            got >= jump - 2.0 * q && got <= jump + 3.0 * q,
            "hold {hold}: φ̃max {got}, jump {jump}, q {q}"
        );
    }
}

#[test]
fn theory_exponents_rise_slowly() {
    let m = find(Scenario::G1, Law::Dobc, ExponentRule::Theory, false);
    within("tr_strict", m.rise_time_strict.unwrap(), 17.31, 0.05);
    within("θmax", m.theta_max_deg, 10.11, 0.05);
    within("Fmax", m.force_max, 44.7, 0.3);
}

#[test]
fn comparison_laws_match_the_reconstruction() {
    let edc = find(Scenario::G1, Law::Edc, ExponentRule::Theory, false);
    within("EDC tr", edc.rise_time.unwrap(), 8.2, 0.2);
    within("EDC Fmax", edc.force_max, 108.0, 1.0);
    let pscdc = find(Scenario::G1, Law::Pscdc, ExponentRule::Theory, false);
    within("PSCDC tr", pscdc.rise_time.unwrap(), 16.0, 0.2);
    within("PSCDC Fmax", pscdc.force_max, 43.2, 1.0);
}

#[test]
fn dobc_has_the_smallest_residual_swing_and_position_error() {
    let dobc = find(Scenario::G1, Law::Dobc, ExponentRule::Published, true);
    // With eq. (42) the transfer is slower (x is still ~0.8 m short at 10 s, so its emax is
    // larger than EDC's), but the residual swing is still the smallest.
    let theory = find(Scenario::G1, Law::Dobc, ExponentRule::Theory, false);
    for law in [Law::Edc, Law::Pscdc] {
        let other = find(Scenario::G1, law, ExponentRule::Theory, false);
        for (what, ours, theirs) in [
            ("θres", dobc.theta_residual_deg, other.theta_residual_deg),
            ("emax", dobc.position_error_max, other.position_error_max),
            (
                "θres (theory)",
                theory.theta_residual_deg,
                other.theta_residual_deg,
            ),
        ] {
            assert!(ours < theirs, "{law:?} {what}: DOBC {ours} vs {theirs}");
        }
    }
}
