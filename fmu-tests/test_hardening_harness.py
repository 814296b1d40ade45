"""Both FMUs from a plain C host (fmu-tests/harness/harness.c, compiled here with gcc): many
instantiate/free cycles, load -> free -> unload -> load again in one process, valgrind memcheck,
closed-loop initialization edge cases, and very small and very large communication steps.

The harness dlopens the .so files unzipped from the .fmu archives, checks that all 44 FMI
functions are exported, resolves those it calls and logs through a real variadic C callback that
applies the FMU's printf format.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

from metrics import REPORT

sys.path.insert(0, str(Path(__file__).resolve().parent / "harness"))
import host  # noqa: E402  (fmu-tests/harness/host.py)

THETA_15 = math.radians(15.0)
TABLE_KEYS = ("tr", "theta_max", "theta_res", "e_max", "F_max", "phi_err_max")


@pytest.fixture(scope="module")
def harness(tmp_path_factory, controller_fmu, plant_fmu):
    """run(mode, *key=value, valgrind=False) on the unzipped FMUs."""
    tmp = tmp_path_factory.mktemp("harness")
    try:
        exe = host.build(tmp)
    except host.HarnessError as e:
        pytest.fail(str(e), pytrace=False)
    ctrl = host.unzip(controller_fmu, tmp)
    plant = host.unzip(plant_fmu, tmp)

    def run(mode, *args, valgrind=False):
        try:
            return host.run(exe, mode, ctrl, plant, *args, valgrind=valgrind)
        except host.HarnessError as e:
            pytest.fail(str(e), pytrace=False)

    return run


def loop(harness, *args):
    r = harness("loop", *args)
    assert r.returncode == 0, f"the harness failed ({r.returncode}): {r.stderr}"
    assert r.values["failures"] == "0", r.stderr
    return r


def row(label, r, keys=TABLE_KEYS):
    return f"{label:<34}" + " ".join(f"{k} {r.real(k):.5g}" for k in keys)


# ---------------------------------------------------------------------------
# life cycle and memory
# ---------------------------------------------------------------------------

def test_instantiate_free_cycles(harness):
    r = harness("cycles", "2000")
    assert r.returncode == 0, r.stderr
    assert r.values == {"cycles": "2000", "failures": "0"}


def test_load_free_unload_load_gives_the_same_bits(harness):
    r = harness("reload", "t_end=5")
    assert r.returncode == 0, r.stderr
    assert r.values["status"] == "ok" and r.values["rounds"] == "3"
    # dlclose really unloads both libraries, so every round loads them afresh.
    assert r.values["unloaded"] == "1"


VALGRIND_RUNS = {
    "10000 instantiate/free cycles": ("cycles", "10000"),
    "20000-step closed loop": ("loop", "h=0.001", "t_end=20"),
    "dlopen/dlclose/dlopen, 3 rounds": ("reload", "h=0.001", "t_end=2"),
}


@pytest.mark.parametrize("name", list(VALGRIND_RUNS))
def test_valgrind_memcheck_is_clean(harness, name):
    mode, *args = VALGRIND_RUNS[name]
    r = harness(mode, *args, valgrind=True)
    vg = r.valgrind
    REPORT.setdefault("valgrind memcheck (C harness)", []).append(
        f"{name}: " + "; ".join(vg.summary))
    assert r.returncode != host.VALGRIND_ERROR_EXIT, "\n".join(vg.summary)
    assert r.returncode == 0, r.stderr
    assert vg.errors == 0, vg.summary
    assert vg.definitely_lost == 0 and vg.indirectly_lost == 0, vg.summary
    assert vg.invalid_reads == 0 and vg.invalid_writes == 0, vg.summary
    assert r.values.get("failures") == "0"


REENTRY_CASES = ("same_instance", "other_instance", "free_inside_callback", "model_exchange")


def test_valgrind_misuse_is_refused_without_invalid_reads(harness):
    """Importer mistakes under memcheck with 512-byte red zones: plant components and FMU states
    passed to the controller (and back), an instance passed as a state, and logger callbacks
    that call back into the same instance, free it, or call another instance. Every foreign
    call is refused with fmi2Error, nothing is read outside its block, and the message handed
    to a callback is still intact after the callback called back (the harness compares it)."""
    r = harness("misuse", valgrind=True)
    vg = r.valgrind
    REPORT.setdefault("valgrind memcheck (C harness)", []).append(
        f"misuse ({r.values.get('foreign_refused')}/{r.values.get('foreign_calls')} foreign "
        "calls refused, re-entrant loggers): " + "; ".join(vg.summary))
    assert r.returncode == 0, r.stderr
    assert vg.errors == 0 and vg.invalid_reads == 0 and vg.invalid_writes == 0, vg.summary
    assert vg.definitely_lost == 0 and vg.indirectly_lost == 0, vg.summary
    assert r.values["failures"] == "0"
    assert int(r.values["foreign_calls"]) > 0
    assert r.values["foreign_refused"] == r.values["foreign_calls"]
    for case in REENTRY_CASES:
        assert r.values[f"reentry_{case}"] == "intact", case


def test_valgrind_reports_a_leaked_fmu_state(harness):
    """Negative control: the check above can fail."""
    r = harness("leak", valgrind=True)
    assert r.values.get("leaked") == "1", r.stderr
    assert r.returncode == host.VALGRIND_ERROR_EXIT
    assert r.valgrind.definitely_lost > 0 and not r.valgrind.clean


# ---------------------------------------------------------------------------
# initialization edge cases (closed loop, G1 disturbance for 0 <= t <= 20 s)
# ---------------------------------------------------------------------------

EDGE_CASES = {
    # name: (harness arguments, final target)
    "from rest": (("t_end=40",), 15.0),
    "theta0 = 15 deg": ((f"theta0={THETA_15!r}", "t_end=40"), 15.0),
    "x0 = -5 m": (("x0=-5", "t_end=40"), 15.0),
    "x0 = 2, moving, swinging, p_d = -6": (
        ("x0=2", "x_dot0=0.5", f"theta0={-THETA_15!r}", "theta_dot0=0.1", "p_d=-6",
         "t_end=40"), -6.0),
    "p_d = x0 (already there)": (("x0=3", "p_d=3", "t_end=40"), 3.0),
    "second move 15 -> 5 m at 25 s": (("pd2=5", "t2=25", "t_end=50"), 5.0),
}


@pytest.mark.parametrize("rule", [1, 2], ids=["theory", "published"])
@pytest.mark.parametrize("case", list(EDGE_CASES))
def test_initialization_edge_cases_converge(harness, case, rule):
    args, target = EDGE_CASES[case]
    r = loop(harness, *args, f"rule={rule}")
    assert r.values["status"] == "ok", r.values.get("failure")
    assert r.values["finite"] == "1"
    # converged: the last 5 s within 5 mm of the target and 0.05 deg of vertical
    assert r.real("tail_e_max") < 5e-3, r.values
    assert r.real("tail_theta_max") < 0.05, r.values
    assert abs(r.real("x_end") - target) < 5e-3
    if case == "p_d = x0 (already there)":
        # it stays there: never more than 1 mm away, no visible swing
        assert r.real("dev_max") < 1e-3 and r.real("theta_max") < 0.01, r.values
    REPORT.setdefault("closed-loop edge cases (C harness, G1, h = 1 ms)", []).append(
        f"{case:<36} rule {rule}: tr {r.real('tr'):.3f}  theta_max {r.real('theta_max'):.3f}  "
        f"last 5 s: |x - p_d| <= {r.real('tail_e_max'):.2e} m, |theta| <= "
        f"{r.real('tail_theta_max'):.2e} deg")


# ---------------------------------------------------------------------------
# communication step size
# ---------------------------------------------------------------------------

def test_tiny_steps_give_the_1ms_metrics(harness):
    """h = 1e-5 s (2 million steps) against h = 1e-3 s, G1, published rule: within 0.2 %
    (measured: e_max 0.13 %, theta_res 0.07 %, theta_max 0.05 %, F_max 0.04 %, tr 0.01 %; the
    README quotes 0.13 %). phi_err_max is not compared: the observer's sign-driven estimate chatters by h (rho_d + k_d)
    per step, so its error scales with h (recorded)."""
    fine = loop(harness, "h=1e-5")
    ref = loop(harness, "h=1e-3")
    lines = REPORT.setdefault("G1 at h = 1e-5 s vs 1e-3 s (C harness)", [])
    lines += [row("h = 1e-3 s", ref), row("h = 1e-5 s (2 000 000 steps)", fine)]
    for r in (fine, ref):
        assert r.values["status"] == "ok" and r.values["finite"] == "1"
    assert fine.values["steps"] == "2000000"
    rel = {key: abs(fine.real(key) - ref.real(key)) / abs(ref.real(key))
           for key in ("tr", "theta_max", "theta_res", "e_max", "F_max")}
    lines.append("relative difference: " + "  ".join(f"{k} {v:.3%}" for k, v in rel.items()))
    for key, v in rel.items():
        assert v <= 0.002, f"{key}: h=1e-5 {fine.real(key)}, h=1e-3 {ref.real(key)}"
    assert fine.real("phi_err_max") < ref.real("phi_err_max")


@pytest.mark.parametrize("h", [0.05, 0.1, 0.2, 0.5])
def test_large_steps_stay_finite(harness, h):
    """Whatever happens at large steps is finite and clean: the run completes, or a step is
    refused with fmi2Error and a logged reason; no NaN is ever read, nothing crashes."""
    r = loop(harness, f"h={h}")
    assert r.values["finite"] == "1", r.values
    status = r.values["status"]
    assert status in ("ok", "error")
    if status == "error":
        assert "fmi2DoStep" in r.values["failure"] and "nothing was changed" in r.values["failure"]
        outcome = f"refused at t = {r.real('t_fail'):g} s: {r.values['failure']}"
    else:
        outcome = row("completed:", r) + f"  tail |x - p_d| {r.real('tail_e_max'):.3g}"
    REPORT.setdefault("G1 at large steps (C harness)", []).append(f"h = {h} s: {outcome}")
    if h == 0.05:
        # the sampled-data loop still works at 20 Hz
        assert status == "ok" and abs(r.real("x_end") - 15.0) < 0.05
