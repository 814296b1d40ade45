"""FMPy co-simulation of CraneController + CranePlant (Gauss-Seidel, section 5)
against controller.md section 7, the paper's Table 1 and the pure-Python loop."""

from __future__ import annotations

import math

import pytest

import reference as R
from cosim import reference_scenario, run_scenario
from metrics import (PAPER_TABLE1, REPORT, SPEC_EDC_G1, SPEC_EQUATIONS, SPEC_PSCDC_G1,
                     SPEC_THEORY_G1, SPEC_TOL, SPEC_TOL_PHI_G22, diff_row, metrics,
                     table_header, table_row)

RUNS = {
    # key: (scenario, law, rule, h)
    "G1": ("G1", 1, 2, 1e-3),
    "G2.1": ("G2.1", 1, 2, 1e-3),
    "G2.2": ("G2.2", 1, 2, 1e-3),
    "G1 theory": ("G1", 1, 1, 1e-3),
    "EDC G1": ("G1", 2, 2, 1e-3),
    "PSCDC G1": ("G1", 3, 2, 1e-3),
    "G1 h=2ms": ("G1", 1, 2, 2e-3),
    "G2.1 h=2ms": ("G2.1", 1, 2, 2e-3),
}


class Runs:
    def __init__(self, controller_fmu, plant_fmu):
        self.c, self.p = controller_fmu, plant_fmu
        self.fmu: dict = {}
        self.ref: dict = {}

    def __call__(self, key, coupling="gauss-seidel"):
        k = (key, coupling)
        if k not in self.fmu:
            sc, law, rule, h = RUNS[key]
            rec, p_d = run_scenario(sc, law, rule, h=h, coupling=coupling,
                                    controller_fmu=self.c, plant_fmu=self.p)
            self.fmu[k] = (rec, p_d, metrics(rec, p_d), metrics(rec, p_d, t_from_phi=1.0))
        return self.fmu[k]

    def reference(self, key, coupling="gauss-seidel"):
        k = (key, coupling)
        if k not in self.ref:
            sc, law, rule, h = RUNS[key]
            rec, p_d = reference_scenario(sc, law, rule, h=h, coupling=coupling)
            self.ref[k] = (rec, p_d, metrics(rec, p_d))
        return self.ref[k]


@pytest.fixture(scope="module")
def runs(controller_fmu, plant_fmu):
    r = Runs(controller_fmu, plant_fmu)
    yield r
    lines = [table_header(label_width=30)]
    for key in RUNS:
        if (key, "gauss-seidel") not in r.fmu:
            continue
        m = r.fmu[(key, "gauss-seidel")][2]
        lines.append(table_row(f"{key} FMU", m, label_width=30))
        if key in SPEC_EQUATIONS:
            lines.append(table_row(f"{key} spec equations", SPEC_EQUATIONS[key], label_width=30))
        if key in PAPER_TABLE1:
            lines.append(table_row(f"{key} paper", PAPER_TABLE1[key], label_width=30))
            lines.append(diff_row("  FMU - paper", m, PAPER_TABLE1[key], label_width=30))
    REPORT["FMU closed loop (FMPy, Gauss-Seidel)"] = lines


# ---------------------------------------------------------------------------
# the spec's "equations" rows and other numbers (same bounds as test_reference)
# ---------------------------------------------------------------------------

G22_PHI_REASON = (
    "spec disagreement (see test_reference.py): exact plant + estimate used for F_k give "
    "0.2255, outside 0.2234 +- 0.002")

_cases = []
for _sc in ("G1", "G2.1", "G2.2"):
    for _m in ("tr", "theta_max", "theta_res", "e_max", "F_max", "phi_err_max"):
        marks = ()
        if _sc == "G2.2" and _m == "phi_err_max":
            marks = (pytest.mark.xfail(strict=True, reason=G22_PHI_REASON),)
        _cases.append(pytest.param(_sc, _m, id=f"{_sc}-{_m}", marks=marks))


@pytest.mark.parametrize("scenario,metric", _cases)
def test_equations_rows(runs, scenario, metric):
    m = runs(scenario)[2]
    tol = SPEC_TOL_PHI_G22 if (scenario, metric) == ("G2.2", "phi_err_max") else SPEC_TOL[metric]
    want = SPEC_EQUATIONS[scenario][metric]
    assert abs(m[metric] - want) <= tol, f"{scenario} {metric}: got {m[metric]:.5f}, spec {want}"


@pytest.mark.parametrize("key,spec", [("G1 theory", SPEC_THEORY_G1), ("EDC G1", SPEC_EDC_G1),
                                      ("PSCDC G1", SPEC_PSCDC_G1)],
                         ids=["theory", "EDC", "PSCDC"])
def test_other_laws(runs, key, spec):
    m = runs(key)[2]
    for name, (want, tol) in spec.items():
        assert abs(m[name] - want) <= tol, f"{key} {name}: got {m[name]:.4f}, spec {want} +- {tol}"


# ---------------------------------------------------------------------------
# the paper's own cells
# ---------------------------------------------------------------------------

G22_THRES_REASON = (
    "spec/paper disagreement (reported): the exactly integrated plant gives G2.2 theta_res "
    "0.2222 deg, paper 0.21 (+-0.01 -> <= 0.22); the spec's own 'equations' value is 0.218")

_paper = []
for _sc in ("G1", "G2.1", "G2.2"):
    for _m, _tol in (("tr", 0.06), ("theta_max", 0.06), ("F_max", 0.06), ("theta_res", 0.01)):
        marks = ()
        if (_sc, _m) == ("G2.2", "theta_res"):
            marks = (pytest.mark.xfail(strict=True, reason=G22_THRES_REASON),)
        _paper.append(pytest.param(_sc, _m, _tol, id=f"{_sc}-{_m}", marks=marks))
_paper.append(pytest.param("G1", "e_max", 0.005, id="G1-e_max"))


@pytest.mark.parametrize("scenario,metric,tol", _paper)
def test_paper_table1_cells(runs, scenario, metric, tol):
    m = runs(scenario)[2]
    want = PAPER_TABLE1[scenario][metric]
    assert abs(m[metric] - want) <= tol, f"{scenario} {metric}: got {m[metric]:.4f}, paper {want}"


# ---------------------------------------------------------------------------
# observer, comparison laws, step size
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("key,bound", [("G1", 0.004), ("G2.1", 0.004), ("G1 h=2ms", 0.008),
                                       ("G2.1 h=2ms", 0.008)])
def test_observer_error_after_1s(runs, key, bound):
    m1 = runs(key)[3]
    assert m1["phi_err_max"] < bound, m1["phi_err_max"]


def test_dobc_beats_comparison_laws(runs):
    d = runs("G1")[2]
    for key in ("EDC G1", "PSCDC G1"):
        o = runs(key)[2]
        assert d["theta_res"] < o["theta_res"], key
        assert d["e_max"] < o["e_max"], key


def test_h_2ms_close_to_1ms(runs):
    a, b = runs("G1")[2], runs("G1 h=2ms")[2]
    assert abs(a["tr"] - b["tr"]) <= 0.05
    assert abs(a["theta_max"] - b["theta_max"]) <= 0.05
    assert abs(a["F_max"] - b["F_max"]) <= 0.3


# ---------------------------------------------------------------------------
# FMU loop == pure-Python loop
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("key", list(RUNS))
def test_fmu_loop_equals_reference_loop(runs, key):
    m = runs(key)[2]
    r = runs.reference(key)[2]
    lines = REPORT.setdefault("FMU loop vs pure-Python loop: max relative metric difference", [])
    worst = 0.0
    for name, v in r.items():
        if math.isnan(v):
            assert math.isnan(m[name]), name
            continue
        rel = abs(m[name] - v) / max(abs(v), 1e-300)
        worst = max(worst, rel)
    lines.append(f"{key:<12} {worst:.2e}")
    for name, v in r.items():
        if not math.isnan(v):
            assert abs(m[name] - v) <= 1e-6 * abs(v), f"{name}: FMU {m[name]!r} reference {v!r}"


def test_jacobi_fmu_loop_equals_reference(runs):
    m = runs("G1", "jacobi")[2]
    r = runs.reference("G1", "jacobi")[2]
    for name, v in r.items():
        assert abs(m[name] - v) <= 1e-6 * abs(v), f"{name}: FMU {m[name]!r} reference {v!r}"


def test_fmu_loop_speed(controller_fmu, plant_fmu):
    import time
    t0 = time.perf_counter()
    run_scenario("G1", 1, 2, h=1e-3, controller_fmu=controller_fmu, plant_fmu=plant_fmu)
    dt = time.perf_counter() - t0
    REPORT.setdefault("timing", []).append(f"one 20 s / 1 ms FMU closed loop: {dt:.2f} s")
    assert dt < 10.0
