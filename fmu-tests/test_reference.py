"""Checks of the pure-Python reference (no FMUs needed).

* the closed loop of reference.py at h = 1 ms reproduces the "equations"
  rows of controller.md section 7 (exponent_rule = published), the theory-rule
  G1 numbers and the reconstructed EDC / PSCDC numbers;
* the fast RK4 plant used by the loop agrees with solve_ivp DOP853
  (rtol = atol = 1e-12) to < 1e-11 m / 1e-12 rad over 20 s;
* the plant ODE conserves momentum and energy without force, matches (1)-(2);
* unit checks of the controller algorithm of section 5.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import reference as R
from metrics import (REPORT, SPEC_EDC_G1, SPEC_EQUATIONS, SPEC_PSCDC_G1, SPEC_THEORY_G1,
                     SPEC_TOL, SPEC_TOL_PHI_G22, diff_row, metrics, table_header, table_row)

H = 1e-3

# ---------------------------------------------------------------------------
# the runs, shared by the tests of this module
# ---------------------------------------------------------------------------

RUNS = {
    "G1": ("G1", R.LAW_DOBC, R.RULE_PUBLISHED),
    "G2.1": ("G2.1", R.LAW_DOBC, R.RULE_PUBLISHED),
    "G2.2": ("G2.2", R.LAW_DOBC, R.RULE_PUBLISHED),
    "G1 theory": ("G1", R.LAW_DOBC, R.RULE_THEORY),
    "EDC G1": ("G1", R.LAW_EDC, R.RULE_PUBLISHED),
    "PSCDC G1": ("G1", R.LAW_PSCDC, R.RULE_PUBLISHED),
}

_cache: dict = {}


def run(key: str):
    if key not in _cache:
        sc, law, rule = RUNS[key]
        cp, pp, p_d = R.scenario_params(sc, law, rule)
        rec = R.closed_loop(cp, pp, H, 20.0, p_d)
        _cache[key] = (rec, p_d, metrics(rec, p_d))
    return _cache[key]


@pytest.fixture(scope="module", autouse=True)
def _report():
    yield
    if not _cache:
        return
    lines = [table_header()]
    for key in RUNS:
        if key not in _cache:
            continue
        m = _cache[key][2]
        lines.append(table_row(f"{key} reference", m))
        if key in SPEC_EQUATIONS:
            lines.append(table_row(f"{key} spec equations", SPEC_EQUATIONS[key]))
            lines.append(diff_row("  difference", m, SPEC_EQUATIONS[key]))
    extra = []
    for key in ("G1", "G1 theory", "EDC G1", "PSCDC G1"):
        if key in _cache:
            m = _cache[key][2]
            extra.append(f"{key:<10} tr_strict {m['tr_strict']:.3f}")
    REPORT["reference closed loop, h = 1 ms (controller.md section 7)"] = lines + extra


# ---------------------------------------------------------------------------
# section-7 numbers
# ---------------------------------------------------------------------------

G22_PHI_REASON = (
    "spec disagreement (reported): with phi_d_hat = the estimate used for F_k and "
    "phi_d(t_k) from the exactly integrated plant, G2.2 gives phi_err_max = 0.22548 "
    "(max at t = 12.001 s, right after the d jump at 12 s; phi_d_hat(12) = 21 x 0.00101), "
    "outside 0.2234 +- 0.002. The spec value is reproduced (0.22343, theta_res 0.2179) when the "
    "plant holds d(t_k) over each step and phi_d_hat is the post-update estimate.")

_cases = []
for _sc in ("G1", "G2.1", "G2.2"):
    for _m in ("tr", "theta_max", "theta_res", "e_max", "F_max", "phi_err_max"):
        marks = ()
        if _sc == "G2.2" and _m == "phi_err_max":
            marks = (pytest.mark.xfail(strict=True, reason=G22_PHI_REASON),)
        _cases.append(pytest.param(_sc, _m, id=f"{_sc}-{_m}", marks=marks))


@pytest.mark.parametrize("scenario,metric", _cases)
def test_equations_rows(scenario, metric):
    _, _, m = run(scenario)
    tol = SPEC_TOL[metric]
    if scenario == "G2.2" and metric == "phi_err_max":
        tol = SPEC_TOL_PHI_G22
    want = SPEC_EQUATIONS[scenario][metric]
    assert abs(m[metric] - want) <= tol, f"{scenario} {metric}: got {m[metric]:.5f}, spec {want}"


@pytest.mark.parametrize("key,spec", [("G1 theory", SPEC_THEORY_G1), ("EDC G1", SPEC_EDC_G1),
                                      ("PSCDC G1", SPEC_PSCDC_G1)],
                         ids=["theory", "EDC", "PSCDC"])
def test_other_laws(key, spec):
    _, _, m = run(key)
    for name, (want, tol) in spec.items():
        assert abs(m[name] - want) <= tol, f"{key} {name}: got {m[name]:.4f}, spec {want} +- {tol}"


def test_dobc_beats_comparison_laws():
    d = run("G1")[2]
    for key in ("EDC G1", "PSCDC G1"):
        o = run(key)[2]
        assert d["theta_res"] < o["theta_res"]
        assert d["e_max"] < o["e_max"]


def test_recording_alignment():
    rec, p_d, _ = run("G1")
    n = len(rec["t"])
    assert n == 20001
    assert rec["t"][0] == 0.0 and rec["t"][-1] == 20.0
    # first row: observer starts at zero, e = 0 (zeta := xi4)
    assert rec["phi_d_hat"][0] == 0.0 and rec["e"][0] == 0.0
    # d_hat = phi_d_hat * phi_u, phi_u = -(M + m sin^2) l sec
    th = rec["theta"]
    phi_u = -(24.0 + 12.0 * np.sin(th) ** 2) * 2.0 / np.cos(th)
    np.testing.assert_allclose(rec["d_hat"], rec["phi_d_hat"] * phi_u, rtol=1e-14, atol=1e-15)
    # phi_d is the true disturbance of (6) at t_k
    d = np.array([R.disturbance(R.DIST_G1, t) for t in rec["t"]])
    np.testing.assert_allclose(rec["d"], d, rtol=0, atol=0)
    np.testing.assert_allclose(rec["phi_d"], -d * np.cos(th) / ((24 + 12 * np.sin(th) ** 2) * 2),
                               rtol=1e-14, atol=1e-17)
    # the observer moves by exactly h (rho_d + k_d) or 0 per step
    steps = np.diff(rec["phi_d_hat"]) / (H * 1.01)
    assert np.all(np.isclose(np.abs(steps), 1.0) | np.isclose(steps, 0.0))


def test_jacobi_loop_close_to_gauss_seidel():
    cp, pp, p_d = R.scenario_params("G1")
    rj = R.closed_loop(cp, pp, H, 20.0, p_d, coupling="jacobi")
    mj = metrics(rj, p_d)
    mg = run("G1")[2]
    assert abs(mj["tr"] - mg["tr"]) < 0.01
    assert abs(mj["theta_max"] - mg["theta_max"]) < 0.05
    assert abs(mj["F_max"] - mg["F_max"]) < 0.5


# ---------------------------------------------------------------------------
# plant integrator
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("scenario", ["G1", "G2.2"])
def test_fast_plant_matches_dop853(scenario):
    """The loop's RK4 (2 substeps / 1 ms) vs solve_ivp DOP853 rtol = atol = 1e-12,
    restarted at each communication point and disturbance breakpoint, driven by
    the closed loop's own force sequence for 20 s."""
    rec, _, _ = run(scenario)
    pp = R.scenario_params(scenario)[1]
    F = rec["F"][:-1]
    Y = R.ivp_simulate(F, H, pp)
    err_x = np.max(np.abs(Y[:, 0] - rec["x"]))
    err_th = np.max(np.abs(Y[:, 2] - rec["theta"]))
    err_xd = np.max(np.abs(Y[:, 1] - rec["x_dot"]))
    err_thd = np.max(np.abs(Y[:, 3] - rec["theta_dot"]))
    REPORT.setdefault("fast RK4 plant vs DOP853 (rtol=atol=1e-12), 20 s, h = 1 ms", []).append(
        f"{scenario:5} max|dx| {err_x:.2e} m  max|dx'| {err_xd:.2e} m/s  "
        f"max|dtheta| {err_th:.2e} rad  max|dtheta'| {err_thd:.2e} rad/s")
    assert err_x < 1e-11 and err_xd < 1e-11
    assert err_th < 1e-12 and err_thd < 1e-11


def test_closed_loop_metrics_independent_of_plant_integrator():
    cp, pp, p_d = R.scenario_params("G2.2")
    rec = R.closed_loop(cp, pp, H, 20.0, p_d, integrator="ivp")
    m_ivp = metrics(rec, p_d)
    m = run("G2.2")[2]
    for k, v in m.items():
        if math.isnan(v):
            assert math.isnan(m_ivp[k])
        else:
            assert abs(m_ivp[k] - v) <= 1e-9 * max(1.0, abs(v)), k


def _energy_momentum(y, p):
    x, xd, th, thd = y
    M, m, l, g = p.M, p.m, p.l, p.g
    E = (0.5 * (M + m) * xd ** 2 + m * l * xd * thd * math.cos(th)
         + 0.5 * m * l * l * thd ** 2 - m * g * l * math.cos(th))
    P = (M + m) * xd + m * l * thd * math.cos(th)
    return E, P


@pytest.mark.parametrize("integrator", ["rk4", "ivp"])
def test_plant_conserves_energy_and_momentum(integrator):
    p = R.PlantParams(theta0=0.6, x_dot0=0.3, theta_dot0=-0.2)
    pl = R.FastPlant(p) if integrator == "rk4" else R.IvpPlant(p)
    E0, P0 = _energy_momentum(pl.y, p)
    h = 1e-2 if integrator == "ivp" else 1e-3
    for k in range(int(round(5.0 / h))):
        pl.step(0.0, k * h, (k + 1) * h)
    E1, P1 = _energy_momentum(pl.y, p)
    assert abs(E1 - E0) < 1e-9 * abs(E0)
    assert abs(P1 - P0) < 1e-9


def test_plant_rhs_satisfies_equations_1_2():
    p = R.PlantParams(m=16.0, b_x=0.0)
    rng = np.random.default_rng(1)
    for _ in range(50):
        x, xd, th, thd = rng.uniform(-1, 1, 4)
        F, d = rng.uniform(-50, 50, 2)
        _, xdd, _, thdd = R.plant_rhs((x, xd, th, thd), F, d, p)
        M, m, l, g = p.M, p.m, p.l, p.g
        r1 = (M + m) * xdd + m * l * thdd * math.cos(th) - m * l * thd ** 2 * math.sin(th) - F - d
        r2 = m * l * l * thdd + m * l * xdd * math.cos(th) + m * g * l * math.sin(th)
        assert abs(r1) < 1e-11 and abs(r2) < 1e-11


def test_friction_terms():
    p = R.PlantParams(b_x=2.0, F_c=3.0)
    y = (0.0, 0.5, 0.0, 0.0)
    _, xdd, _, _ = R.plant_rhs(y, 0.0, 0.0, p)
    assert xdd == pytest.approx(-(2.0 * 0.5 + 3.0 * math.tanh(0.5 / 0.01)) / 24.0, rel=1e-14)


def test_disturbance_profiles():
    D = R.disturbance
    assert D(R.DIST_NONE, 3.0) == 0.0
    assert D(R.DIST_G1, 1.25) == pytest.approx(5 * math.sin(0.4 * math.pi * 1.25))
    assert D(R.DIST_G21, 1.5) == pytest.approx(10 * math.sin(1.5) / (1 + 0.5 * 1.5 ** 2))
    assert D(R.DIST_G22, 1.999) == 0.0
    assert D(R.DIST_G22, 2.0) == 5.0
    assert D(R.DIST_G22, 7.999) == 5.0
    assert D(R.DIST_G22, 8.0) == pytest.approx(1.0)
    assert D(R.DIST_G22, 11.5) == pytest.approx(-0.75)
    assert D(R.DIST_G22, 12.0) == pytest.approx(5 * math.sin(0.2 * math.pi * 12) + 5)
    assert D(R.DIST_G22, 20.0) == pytest.approx(5.0)
    for prof in (1, 2, 3):
        assert D(prof, 20.0 + 1e-9) == 0.0
        assert D(prof, 25.0) == 0.0
    assert R.breakpoints(R.DIST_G22) == (2.0, 8.0, 12.0, 20.0)


def test_phi_d_formula():
    assert R.phi_d_true(5.0, 0.0, 24, 12, 2) == pytest.approx(-5.0 / 48.0)
    th = 0.3
    assert R.phi_d_true(5.0, th, 24, 12, 2) == pytest.approx(
        -5.0 * math.cos(th) / ((24 + 12 * math.sin(th) ** 2) * 2))


# ---------------------------------------------------------------------------
# controller algorithm (section 5)
# ---------------------------------------------------------------------------


def test_exponents():
    th = R.ControllerParams(exponent_rule=R.RULE_THEORY).exponents()
    np.testing.assert_allclose(th, (0.9 / 1.3, 0.75, 0.9 / 1.1, 0.9), rtol=1e-15)
    pub = R.ControllerParams(exponent_rule=R.RULE_PUBLISHED).exponents()
    np.testing.assert_allclose(pub, (0.9 / 1.1, 0.75, 0.9 / 1.1, 0.9), rtol=1e-15)


def test_first_step_by_hand():
    """Step 1-4 written out once more, for one arbitrary input."""
    p = R.ControllerParams(exponent_rule=R.RULE_PUBLISHED)
    x, xd, th, thd, pd = 1.0, 0.4, 0.1, -0.05, 15.0
    c = R.Controller(p)
    o = c.step(x, xd, th, thd, pd, 1e-3)
    a1, a2, a3, a4 = p.exponents()
    sec, tan = 1 / math.cos(th), math.tan(th)
    xi1 = x + 2 * math.log(sec + tan) - pd
    xi2 = xd + 2 * thd * sec
    xi3 = -9.8 * tan
    xi4 = -9.8 * sec ** 2 * thd

    def sig(y, a):
        return math.copysign(abs(y) ** a, y)

    mu = -1.7 * sig(xi4, a4) - 3.4 * sig(xi3, a3) - 3 * sig(xi2, a2) - 1 * sig(xi1, a1)
    cos2 = math.cos(th) ** 2
    u = -0.0 - 2 * thd ** 2 * tan + 3 * (cos2 / 9.8) * xi4 - (cos2 / 9.8) * mu
    phi_u = -(24 + 12 * math.sin(th) ** 2) * 2 * sec
    F = phi_u * u - 12 * 2 * thd ** 2 * math.sin(th) - 36 * 9.8 * tan
    assert o.F == pytest.approx(F, rel=1e-13)
    assert o.phi_d_hat == 0.0 and o.d_hat == 0.0 and o.e == 0.0
    assert o.w == pytest.approx(xi4, rel=1e-15)
    # state after step 5
    st = c.state
    assert st.I == pytest.approx(1e-3 * mu, rel=1e-13)
    assert st.phi_d_hat == 0.0  # sgn(ed) = sgn(0) = 0 on the first step
    zeta_dot = -9.8 * sec ** 2 * (u + 0.0 + 2 * thd ** 2 * tan)
    assert st.zeta == pytest.approx(xi4 + 1e-3 * zeta_dot, rel=1e-13)


def test_initialization_output_equals_first_step_output():
    for law in (1, 2, 3):
        p = R.ControllerParams(law=law)
        c1, c2 = R.Controller(p), R.Controller(p)
        a = c1.output(0.3, 0.1, 0.05, 0.02, 15.0)
        b = c2.step(0.3, 0.1, 0.05, 0.02, 15.0, 1e-3)
        assert (a.F, a.phi_d_hat, a.d_hat, a.w, a.e) == (b.F, b.phi_d_hat, b.d_hat, b.w, b.e)
        # output() does not change the state
        assert c1.state == R.ControllerState()


def test_rejected_steps_leave_state_unchanged():
    c = R.Controller(R.ControllerParams())
    c.step(0.1, 0.1, 0.1, 0.1, 15.0, 1e-3)
    c.step(0.2, 0.1, 0.1, 0.1, 15.0, 1e-3)
    before = R.ControllerState(**vars(c.state))
    for bad in [(0.0, 0.0, 1.3963, 0.0), (0.0, 0.0, -1.5, 0.0), (math.nan, 0, 0, 0),
                (0, math.inf, 0, 0), (0, 0, 0, math.nan)]:
        with pytest.raises(R.ControllerError):
            c.step(*bad, 15.0, 1e-3)
        assert c.state == before
    with pytest.raises(R.ControllerError):
        c.step(0, 0, 0, 0, math.nan, 1e-3)
    assert c.state == before


def test_observer_estimates_constant_disturbance():
    """Open-ended check of the observer sign: constant d = 8 N, G1 masses."""
    cp = R.ControllerParams(exponent_rule=R.RULE_PUBLISHED)
    pp = R.PlantParams()

    class ConstD(R.FastPlant):
        def step(self, F, t0, t1):
            return super().step(F + 8.0, t0, t1)

    c = R.Controller(cp)
    pl = ConstD(pp)
    for k in range(8000):
        y = pl.y
        o = c.step(*y, 15.0, H)
        pl.step(o.F, k * H, (k + 1) * H)
    # after 8 s the estimate is within the chattering band of the truth
    truth = R.phi_d_true(8.0, pl.y[2], 24, 12, 2)
    assert abs(o.phi_d_hat - truth) < 0.005
    assert o.d_hat == pytest.approx(8.0, abs=0.3)


def test_validate_controller_params():
    assert R.validate_controller_params(R.ControllerParams()) == []
    assert R.validate_controller_params(R.ControllerParams(k2=-1)) == ["k2"]
    assert R.validate_controller_params(R.ControllerParams(alpha=1.5)) == ["alpha"]
    assert R.validate_controller_params(R.ControllerParams(a2d=1.0)) == ["a2d"]
