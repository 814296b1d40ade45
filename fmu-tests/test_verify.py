"""`crane-dobc-fmu verify` (and `crane_dobc.verify`) on the project's FMUs.

Every verdict is checked against something verify did not compute: the cases and signals come
from the archive's own validation.exp (read with xml.etree, lsref.archive_cases); the max |error|
and its time are recomputed from verify's <case>_out.csv and the reference CSV
(lsref.max_error); the ε-band count is FMPy's own fmpy.util.validate_signal on the same files;
a user's plant experiment has its reference computed here by reference.py's ivp_step (DOP853).

The archives' reference material itself (manifest, roles, identical in 2.0 and 3.0) is checked
in test_reference_material.py.
"""

from __future__ import annotations

import io
import re
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from junitparser import JUnitXml

import lsref
import reference as R
from metrics import REPORT
from support import assert_refused, built_fmu

MODELS = ("CraneController", "CranePlant")
VERSIONS = ("2.0", "3.0")
INTERFACES = ("cs", "me")
ARCHIVES = [(v, m) for v in VERSIONS for m in MODELS]




def junit_cases(junit: Path) -> list:
    return [c for suite in JUnitXml.fromfile(str(junit)) for c in suite]


class Run:
    """One CLI run of verify on an archive's own material, with what it wrote."""

    def __init__(self, fmu: Path, folder: Path, *args: str):
        self.fmu = fmu
        self.junit = folder / "verify.xml"
        self.out = folder / "out"
        self.cases = lsref.archive_cases(fmu)
        self.done = lsref.verify_cli(fmu, self.out, *args, junit=self.junit)

    def result(self, case) -> tuple[list, np.ndarray]:
        return lsref.read_csv(self.out / f"{case.name}_out.csv")

    def checks(self):
        """(case, signal, stated tolerance, max |error| and its time, samples outside FMPy's
        band, samples) of every reference signal, recomputed from the files."""
        for case in self.cases:
            header, res = self.result(case)
            for s in case.signals:
                i, k = header.index(s), case.header.index(s)
                err, when = lsref.max_error(res[:, 0], res[:, i], case.reference[:, 0],
                                            case.reference[:, k])
                outside = lsref.fmpy_outside(res[:, 0], res[:, i], case.reference[:, 0],
                                             case.reference[:, k])
                yield case, s, case.tolerances.get(s), err, when, outside, len(res)


@pytest.fixture(scope="module")
def own_runs(tmp_path_factory):
    """verify --interface I --junit J --out D of each archive (cached: the CLI and the Python
    tests read the same run)."""
    cache = {}

    def get(version, model, interface):
        key = (version, model, interface)
        if key not in cache:
            folder = tmp_path_factory.mktemp(f"verify-{model}-{version}-{interface}")
            cache[key] = Run(built_fmu(version, model), folder, "--interface", interface)
        return cache[key]

    return get


# --- the FMUs' own material passes -----------------------------------------------------------

@pytest.mark.parametrize("interface", INTERFACES)
@pytest.mark.parametrize("version,model", ARCHIVES)
def test_the_own_material_passes(own_runs, version, model, interface):
    run = own_runs(version, model, interface)
    assert run.done.returncode == 0, run.done.stdout + run.done.stderr
    assert run.cases, "the archive lists no experiment"
    want = [(f"{model}.{c.name}", s) for c in run.cases for s in c.signals]
    cases = junit_cases(run.junit)
    assert [(c.classname, c.name) for c in cases] == want
    assert [c for c in cases if c.result] == [], "a testcase failed or errored"
    for case in run.cases:
        header, res = run.result(case)
        assert header == case.header, case.name
        n = round((case.stop - case.start) / case.step) + 1
        assert len(res) == n and res[0, 0] == case.start, case.name
        assert abs(res[-1, 0] - case.stop) <= 1e-9, case.name
    summary = (run.out / "summary.md").read_text()
    assert f"{len(want)} of {len(want)} signal checks passed" in summary
    rows = lsref.table_rows(run.done.stdout, {c.name for c in run.cases})
    assert [(f"{model}.{r[0]}", r[1]) for r in rows] == want, run.done.stdout
    # the verdicts, recomputed: each signal within its stated tolerance and FMPy's band
    for (case, s, tol, err, _, outside, n), row in zip(run.checks(), rows):
        assert tol is not None and err <= tol, (case.name, s, err, tol)
        assert outside < 0.1 * n, (case.name, s, outside, n)
        assert row[6] == "passed" and float(row[2]) == tol
        assert abs(row[3] - err) <= 5e-4 * err * 1.001 + 1e-300, (row, err)
        assert row[5] == float(f"{100 * outside / n:.1f}"), (row, outside)


# --- a parameter off the reference fails -----------------------------------------------------

@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("model,setting", [("CraneController", "k1=1.1"),
                                           ("CranePlant", "m=12.5")])
def test_a_parameter_off_the_reference_fails_the_tolerance(tmp_path, version, model, setting):
    """The references are for the defaults and the .ssv (k1 = 1; m = 12 and 16): another value
    fails, exit 1, and each failed testcase names its worst time and values, which are the ones
    recomputed from <case>_out.csv; a signal the setting does not change (the plant's d) still
    passes."""
    run = Run(built_fmu(version, model), tmp_path, "--set", setting)
    assert run.done.returncode == 1, run.done.stdout + run.done.stderr
    cases = {(c.classname, c.name): c for c in junit_cases(run.junit)}
    failed = 0
    for case, s, tol, err, when, outside, n in run.checks():
        tc = cases[(f"{model}.{case.name}", s)]
        expect_pass = err <= tol and outside < 0.1 * n
        assert tc.is_passed == expect_pass, (case.name, s, err, tol, outside, n)
        if expect_pass:
            continue
        failed += 1
        (failure,) = tc.result
        msg = failure.message
        for fragment in ("at t = ", "result", "reference"):
            assert fragment in msg, (fragment, msg)
        assert ("exceeds the stated tolerance" in msg) == (err > tol), msg
        assert ("outside the ε-band" in msg) == (outside >= 0.1 * n), msg
        assert failure.type == ("tolerance" if err > tol else "band"), msg
        m = lsref.FAILURE.search(msg)
        assert m, msg
        # the time as verify prints it: to 1e-9 s (without the float noise of k h)
        assert abs(float(m["t"]) - when) <= 1e-9, (msg, when)
        header, res = run.result(case)
        row = np.flatnonzero(np.isclose(res[:, 0], when, rtol=0, atol=1e-9))[-1]
        assert float(m["result"]) == res[row, header.index(s)], msg
        refs = case.reference[np.isclose(case.reference[:, 0], when, rtol=0, atol=1e-9),
                              case.header.index(s)]
        assert float(m["reference"]) in refs, msg
        assert abs(float(m["err"]) - err) <= 5e-4 * err * 1.001, (msg, err)
    assert failed > 0, f"--set {setting} changed nothing"
    rows = lsref.table_rows(run.done.stdout, {c.name for c in run.cases})
    assert sum(r[6] == "FAILED" for r in rows) == failed
    total = len(rows)
    assert f"{total - failed} of {total} signal checks passed" in run.done.stdout


# --- what verify cannot run: exit 2 ----------------------------------------------------------

F_PLANT = 2.0  # N, the constant force of the user's plant experiments
T_PLANT, H_PLANT, DT_REF = 2.0, 1e-3, 0.01
PLANT_SIGNALS = ("x", "x_dot", "theta", "theta_dot")


def plant_experiment(folder: Path, *, reference_rows=None, stimuli="time,F\n0,2\n2,2\n",
                     tolerances=None, **kw) -> Path:
    """A user's experiments file for CranePlant in `folder`: F = 2 N constant, 2 s at 1 ms,
    solver tolerance 1e-10, the reference `reference_rows` (default: zeros) of PLANT_SIGNALS."""
    if reference_rows is None:
        reference_rows = [[0.0, 0, 0, 0, 0], [T_PLANT, 0, 0, 0, 0]]
    files = {"in.csv": stimuli,
             "ref.csv": lsref.csv_text(("time", *PLANT_SIGNALS), reference_rows)}
    exp = lsref.Experiment("const_F", stop=T_PLANT, step=H_PLANT, stimuli="in.csv",
                           references="ref.csv", tolerance=1e-10, tolerances=tolerances or {},
                           **kw)
    files["plant.exp"] = lsref.experiments_text([exp])
    lsref.write_files(folder, files)
    return folder / "plant.exp"


@pytest.mark.parametrize("interface", INTERFACES)
def test_a_run_that_fails_half_way_fails_its_checks_and_keeps_what_it_computed(interface,
                                                                             tmp_path):
    """theta_limit = 0.02 rad: the controller refuses the sample at which the recorded swing
    first reaches it. verify exits 1 (a failed check, not an error), every signal fails with
    the row the run did not reach, the run's failure carries what the FMU logged, and the rows
    up to the failure are kept in <case>_out.csv."""
    fmu = built_fmu("2.0", "CraneController")
    junit = tmp_path / "j.xml"
    done = lsref.verify_cli(fmu, tmp_path / "out", "--interface", interface,
                            "--set", "theta_limit=0.02", "--junit", str(junit))
    assert done.returncode == 1, done.stdout + done.stderr
    assert "run stopped:" in done.stdout and "is not below theta_limit" in done.stdout
    assert "illegal call" not in done.stdout + done.stderr
    stimuli = np.genfromtxt(io.BytesIO(zipfile.ZipFile(fmu).read(
        "extra/org.fmi-standard.fmi-ls-ref/G1_in.csv")), delimiter=",", names=True)
    first = stimuli["time"][np.argmax(np.abs(stimuli["theta"]) >= 0.02)]
    out = np.genfromtxt(tmp_path / "out" / "G1_out.csv", delimiter=",", names=True)
    # CS: the step from the first sample at the limit is refused, so the last row is that
    # sample's time; ME: the sample event there is refused, after the row recorded at it
    assert out["time"][-1] == pytest.approx(first, abs=1e-12)
    cases = junit_cases(junit)
    assert cases and all(c.result for c in cases)
    assert all("the run stopped early" in c.result[0].message for c in cases)


def test_a_file_that_is_not_an_fmu_is_named_as_such(tmp_path):
    not_fmu = tmp_path / "notes.fmu"
    not_fmu.write_text("not a zip file\n")
    done = lsref.verify_cli(not_fmu, tmp_path / "out")
    assert_refused(done, "notes.fmu is not an FMU archive", code=2)
    assert "reference material" not in done.stderr, done.stderr


def test_a_missing_fmu_is_named(tmp_path):
    missing = tmp_path / "nope.fmu"
    done = lsref.verify_cli(missing, tmp_path / "out")
    assert_refused(done, "nope.fmu", code=2)
    assert "reference material" not in done.stderr, (
        "a missing file is reported as an FMU without reference material: " + done.stderr)
    done = lsref.verify_cli(missing, tmp_path / "out", "--experiments",
                            str(plant_experiment(tmp_path)))
    assert_refused(done, "nope.fmu", code=2)


def test_a_missing_experiments_file_is_named(tmp_path):
    done = lsref.verify_cli(built_fmu("2.0", "CranePlant"), tmp_path / "out", "--experiments",
                            str(tmp_path / "none.exp"))
    assert_refused(done, "none.exp", code=2)


def test_a_stimulus_that_is_not_an_input_is_refused(tmp_path):
    exp = plant_experiment(tmp_path, stimuli="time,x\n0,0\n2,0\n")
    done = lsref.verify_cli(built_fmu("2.0", "CranePlant"), tmp_path / "out",
                            "--experiments", str(exp))
    assert_refused(done, "stimulus `x` has causality output", "only inputs can be driven", code=2)


def test_a_steady_state_experiment_is_refused(tmp_path):
    # verify runs TransientSimulation experiments only
    exp = plant_experiment(tmp_path, analysis="SteadyState")
    done = lsref.verify_cli(built_fmu("2.0", "CranePlant"), tmp_path / "out",
                            "--experiments", str(exp))
    assert_refused(done, "the analysis type is SteadyState", "only TransientSimulation", code=2)


@pytest.mark.parametrize("text,message", [
    ("time,x,x_dot,theta,theta_dot\n0,0,0,0,0\n1,0,abc,0,0\n",
     "ref.csv line 3: `abc` is not a number"),
    ("time,x,x_dot,theta,theta_dot\n1,0,0,0,0\n0.5,0,0,0,0\n", "before the previous row"),
    ("time,x,x_dot,theta,theta_dot\n0,0,0,0,0\n1,0,0\n", "fewer cells"),
], ids=["not a number", "time backwards", "short row"])
def test_a_malformed_csv_is_refused_with_its_line(tmp_path, text, message):
    exp = plant_experiment(tmp_path)
    (tmp_path / "ref.csv").write_text(text)
    done = lsref.verify_cli(built_fmu("2.0", "CranePlant"), tmp_path / "out",
                            "--experiments", str(exp))
    assert_refused(done, message, code=2)


def test_model_exchange_with_event_indicators_is_refused(tmp_path):
    """CranePlant with its description edited to declare 2 event indicators (the binary is
    unchanged): verify does not locate state events, so Model Exchange is refused and
    Co-Simulation still runs."""
    def edit(name, text):
        if name != "modelDescription.xml":
            return text
        assert 'numberOfEventIndicators="0"' in text
        return text.replace('numberOfEventIndicators="0"', 'numberOfEventIndicators="2"')

    fmu = lsref.copy_archive(built_fmu("2.0", "CranePlant"), tmp_path / "CranePlant.fmu",
                             edit=edit)
    done = lsref.verify_cli(fmu, tmp_path / "me", "--interface", "me")
    assert_refused(done, "2 event indicators", "--interface cs", code=2)
    done = lsref.verify_cli(fmu, tmp_path / "cs", "--interface", "cs")
    assert done.returncode == 0, done.stdout + done.stderr


def test_a_reference_that_is_not_real_is_refused(tmp_path):
    exp = plant_experiment(tmp_path)
    (tmp_path / "ref.csv").write_text("time,disturbance\n0,0\n2,0\n")  # an Integer
    done = lsref.verify_cli(built_fmu("2.0", "CranePlant"), tmp_path / "out",
                            "--experiments", str(exp))
    assert_refused(done, "`disturbance` is not a Real variable", code=2)


def test_a_stimulus_of_another_mime_type_is_refused(tmp_path):
    exp = plant_experiment(tmp_path)
    text = exp.read_text()
    assert '<Stimuli source="in.csv"/>' in text
    exp.write_text(text.replace('<Stimuli source="in.csv"/>',
                                '<Stimuli type="text/plain" source="in.csv"/>'))
    done = lsref.verify_cli(built_fmu("2.0", "CranePlant"), tmp_path / "out",
                            "--experiments", str(exp))
    assert_refused(done, "text/plain cannot be read", code=2)


def test_an_unknown_setting_is_refused(tmp_path):
    done = lsref.verify_cli(built_fmu("2.0", "CranePlant"), tmp_path / "out", "--set", "nosuch=1")
    assert_refused(done, "no variable `nosuch`", code=2)


# --- a user's experiment: the plant under F = 2 N against DOP853 -----------------------------

@pytest.fixture(scope="module")
def plant_dop853():
    """x, x_dot, theta, theta_dot of the default plant under F = 2 N every 10 ms over 2 s, by
    reference.ivp_step (DOP853, rtol = atol = 1e-12) from rest."""
    p = R.PlantParams()
    assert p.disturbance == 0, "the reference assumes no disturbance profile"
    y = [p.x0, p.x_dot0, p.theta0, p.theta_dot0]
    n = round(T_PLANT / DT_REF)
    times = [k * DT_REF for k in range(n + 1)]
    rows = [[times[0], *y]]
    for a, b in zip(times[:-1], times[1:]):
        y = R.ivp_step(y, F_PLANT, a, b, p)
        rows.append([b, *y])
    return np.array(rows)


TOL_PLANT = 1e-8


@pytest.mark.parametrize("interface", INTERFACES)
def test_a_user_experiment_passes_against_dop853(tmp_path, plant_dop853, interface):
    exp = plant_experiment(tmp_path, reference_rows=plant_dop853.tolist(),
                           tolerances={s: TOL_PLANT for s in PLANT_SIGNALS})
    run_out = tmp_path / "out"
    done = lsref.verify_cli(built_fmu("2.0", "CranePlant"), run_out, "--interface", interface,
                            "--experiments", str(exp), junit=tmp_path / "j.xml")
    assert done.returncode == 0, done.stdout + done.stderr
    assert [c.name for c in junit_cases(tmp_path / "j.xml")] == list(PLANT_SIGNALS)
    header, res = lsref.read_csv(run_out / "const_F_out.csv")
    for i, s in enumerate(PLANT_SIGNALS, start=1):
        err, _ = lsref.max_error(res[:, 0], res[:, header.index(s)], plant_dop853[:, 0],
                                 plant_dop853[:, i])
        assert err <= TOL_PLANT, (s, err)
    # the run is not trivially at rest: the trolley moves about F t^2 / (2 (M + m))
    p = R.PlantParams()
    assert res[-1, header.index("x")] == pytest.approx(F_PLANT * T_PLANT ** 2 / 2 / (p.M + p.m),
                                                       rel=0.05)


@pytest.mark.parametrize("interface", INTERFACES)
def test_a_reference_off_by_1e_6_fails_the_tolerance_inside_the_band(tmp_path, plant_dop853,
                                                                     interface):
    """x shifted by 1e-6 m: far inside the ε-band (10 % of x's range, about 1 cm), 100 times
    the stated tolerance: the verdict fails on the tolerance alone."""
    shifted = plant_dop853.copy()
    shifted[:, 1] += 1e-6
    exp = plant_experiment(tmp_path, reference_rows=shifted.tolist(),
                           tolerances={s: TOL_PLANT for s in PLANT_SIGNALS})
    done = lsref.verify_cli(built_fmu("2.0", "CranePlant"), tmp_path / "out", "--interface",
                            interface, "--experiments", str(exp), junit=tmp_path / "j.xml")
    assert done.returncode == 1, done.stdout + done.stderr
    cases = {c.name: c for c in junit_cases(tmp_path / "j.xml")}
    assert [n for n, c in cases.items() if not c.is_passed] == ["x"]
    (failure,) = cases["x"].result
    assert failure.type == "tolerance", failure.message
    assert "ε-band" not in failure.message, failure.message
    m = lsref.FAILURE.search(failure.message)
    assert m and abs(float(m["err"]) - 1e-6) < 1e-8, failure.message
    rows = lsref.table_rows(done.stdout, {"const_F"})
    assert [(r[1], r[5], r[6]) for r in rows] == [
        ("x", 0.0, "FAILED"), ("x_dot", 0.0, "passed"), ("theta", 0.0, "passed"),
        ("theta_dot", 0.0, "passed")]


# --- the ε-band is FMPy's ---------------------------------------------------------------------

def _perturbed_references(t, y, rng):
    """{case: (reference times, values)} from the result (t, y): an offset of 5 % and of 12 %
    of the range, seeded noise (alone, and on an offset of 16 %), a bump, a jump on a grid off
    the result's, and a reference spanning only part of the run."""
    span = float(np.ptp(y))
    grid3 = np.linspace(t[0], t[-1], 667)  # about 3 ms, off the 1 ms result grid
    yi = np.interp(grid3, t, y)
    bump = yi + 0.3 * span * np.exp(-((grid3 - 0.6) / 0.05) ** 2)
    k = len(grid3) // 2
    jump_t = np.concatenate([grid3[:k + 1], grid3[k:]])
    jump_y = np.concatenate([yi[:k + 1], yi[k:] + 0.2 * span])
    part = (t >= 0.1) & (t <= 1.9)
    return {
        "offset5": (t, y + 0.05 * span),
        "offset12": (t, y + 0.12 * span),
        "noise": (grid3, yi + rng.normal(0.0, 0.06 * span, grid3.size)),
        # noise widens the band around itself: offset so that the band's edge frays
        "noise_offset": (grid3, yi + 0.16 * span + rng.normal(0.0, 0.03 * span, grid3.size)),
        "bump": (grid3, bump),
        "jump": (jump_t, jump_y),
        "part": (t[part], y[part] - 0.11 * span),
    }


def test_the_band_counts_fmpys_outliers(tmp_path):
    """References made from the plant's own result plus perturbations chosen here: verify's
    fraction of samples outside the band (crane_dobc.verify's band_outside, and the CLI's
    table) equals FMPy's validate_signal on verify's <case>_out.csv and the reference CSV,
    sample for sample."""
    import crane_dobc

    fmu = built_fmu("2.0", "CranePlant")
    base = plant_experiment(tmp_path / "base")
    first = crane_dobc.verify(fmu, experiments=base)
    result = first.results["const_F"]
    t = result["time"].to_numpy()
    rng = np.random.default_rng(20240)
    folder = tmp_path / "band"
    files, experiments = {"in.csv": "time,F\n0,2\n2,2\n"}, []
    for signal in ("x", "theta"):
        for case, (tr, yr) in _perturbed_references(t, result[signal].to_numpy(), rng).items():
            name = f"{signal}_{case}"
            files[f"{name}.csv"] = lsref.csv_text(("time", signal), zip(tr, yr))
            experiments.append(lsref.Experiment(name, stop=T_PLANT, step=H_PLANT,
                                                stimuli="in.csv", references=f"{name}.csv",
                                                tolerance=1e-10))
    files["band.exp"] = lsref.experiments_text(experiments)
    lsref.write_files(folder, files)
    out = tmp_path / "out"
    v = crane_dobc.verify(fmu, experiments=folder / "band.exp", out=out)
    done = lsref.verify_cli(fmu, tmp_path / "cli", "--experiments", str(folder / "band.exp"))
    assert done.returncode == (0 if v.passed else 1), done.stdout + done.stderr
    table = {(r[0], r[1]): r for r in lsref.table_rows(done.stdout, {e.name for e in experiments})}
    counts = []
    for row in v.signals.itertuples():
        header, res = lsref.read_csv(out / f"{row.case}_out.csv")
        ref_header, ref = lsref.read_csv(folder / f"{row.case}.csv")
        assert ref_header == ["time", row.signal]
        n = len(res)
        fmpy_count = lsref.fmpy_outside(res[:, 0], res[:, header.index(row.signal)],
                                        ref[:, 0], ref[:, 1])
        assert abs(row.band_outside - fmpy_count / n) <= 1e-12, (row.case, row.band_outside,
                                                                  fmpy_count, n)
        assert round(row.band_outside * n) == fmpy_count
        assert row.passed == (fmpy_count < 0.1 * n), row
        assert table[(row.case, row.signal)][5] == float(f"{100 * fmpy_count / n:.1f}")
        counts.append(fmpy_count / n)
        REPORT.setdefault("verify: samples outside the ε-band, verify = FMPy validate_signal",
                          []).append(f"{row.case:<18} {fmpy_count:>5} of {n}")
    assert len(counts) == len(experiments)
    # the perturbations span the verdicts: all inside, some outside, and a failure
    assert min(counts) == 0.0 and any(0 < c < 0.1 for c in counts) and max(counts) >= 0.1, counts


# --- Python: crane_dobc.verify is the CLI -----------------------------------------------------

SIGNAL_COLUMNS = ("case", "signal", "unit", "tolerance", "max_error", "worst_time",
                  "worst_result", "worst_reference", "band_outside", "passed", "failure")
TIME_ATTR = re.compile(r' time="[0-9.]+"')


@pytest.mark.parametrize("interface", INTERFACES)
@pytest.mark.parametrize("version,model", ARCHIVES)
def test_python_verify_is_the_cli(own_runs, tmp_path, version, model, interface):
    import crane_dobc

    run = own_runs(version, model, interface)
    assert run.done.returncode == 0, run.done.stdout + run.done.stderr
    junit, out = tmp_path / "py.xml", tmp_path / "out"
    v = crane_dobc.verify(run.fmu, interface=interface, junit=junit, out=out)
    assert v.passed is True and v.run_failures == {}
    assert set(SIGNAL_COLUMNS) <= set(v.signals.columns), list(v.signals.columns)
    rows = lsref.table_rows(run.done.stdout, {c.name for c in run.cases})
    assert list(zip(v.signals["case"], v.signals["signal"])) == [(r[0], r[1]) for r in rows]
    for row, (case, s, tol, err, when, outside, n), printed in zip(
            v.signals.itertuples(), run.checks(), rows):
        assert (row.case, row.signal) == (case.name, s)
        assert row.max_error == err and row.worst_time == when, (row, err, when)
        assert row.tolerance == tol and row.passed and row.failure is None
        assert round(row.band_outside * n) == outside
        assert printed[3] == float(f"{row.max_error:.3e}")
    # the recorded signals are the CLI's <case>_out.csv, and the files written are the CLI's
    assert set(v.results) == {c.name for c in run.cases}
    for case in run.cases:
        cli = run.out / f"{case.name}_out.csv"
        pd.testing.assert_frame_equal(v.results[case.name], pd.read_csv(cli), check_exact=True)
        assert (out / f"{case.name}_out.csv").read_bytes() == cli.read_bytes()
    assert (out / "summary.md").read_text() == (run.out / "summary.md").read_text() == v.markdown
    assert TIME_ATTR.sub("", junit.read_text()) == TIME_ATTR.sub("", run.junit.read_text())
    assert junit.read_text() == v.junit
    assert run.done.stdout.startswith(v.table + "\n"), (v.table, run.done.stdout)
