"""`verify` on an FMU that is not ours: a pythonfmu Co-Simulation FMU built here (an integrator
y' = u with z = k u, k a parameter), given FMI-LS-REF material in the test (manifest,
experiments file, parameter set, a zero-order-hold stimulus and a reference computed here
exactly: the FMU adds u h per step, and so does the reference, in the same float operations).

The CLI loads the FMU's binary, which embeds Python through the Python C API but does not link
libpython: inside the CLI (a process without Python) fmi2Instantiate fails with an undefined
symbol (`_Py_NoneStruct`). With the interpreter's libpython preloaded (LD_PRELOAD) the CLI runs
it; in-process, `crane_dobc.verify` runs it inside pytest's own Python. Both are tested.
pythonfmu exports no Model Exchange, and `--interface me` is refused with exit 2.
"""

from __future__ import annotations

import math
import os
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from junitparser import JUnitXml

import lsref
from interop import pyplant
from support import assert_refused

SCRIPT = '''\
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class Integrator(Fmi2Slave):
    author = "crane-dobc-fmu verify tests"
    description = "y' = u (u held over each step), z = k u"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.k = 2.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input,
                                    variability=Fmi2Variability.continuous))
        self.register_variable(Real("k", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact))
        # initial exact: pythonfmu writes no InitialUnknowns for a calculated output
        self.register_variable(Real("z", causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact,
                                    getter=lambda: self.k * self.u))

    def do_step(self, current_time, step_size):
        self.y += self.u * step_size
        return True
'''
MODEL = "Integrator"
CASE = "zoh"
H, N = 0.01, 100  # 1 s in steps of 10 ms
K = 3.0  # the parameter set's k (the default is 2)
TOL = 1e-12
CHANGE_AT, CHANGE = 50, 1e-9  # the failing variant: z of the row at 0.5 s moved by 1e-9


def stimulus() -> list[float]:
    """u_j, held over [t_j, t_(j+1))."""
    return [0.5 + math.sin(0.37 * j) for j in range(N)]


def exact_reference(u) -> np.ndarray:
    """Rows (t, y, z) as a Co-Simulation importer reads them: at t_0 after initialization
    (u_0 set), at t_(j+1) after the step from t_j with u_j (z = k u_j), the step sizes being
    t_(j+1) - t_j of the grid t_j = j h."""
    t = [j * H for j in range(N + 1)]
    y = 0.0
    rows = [(t[0], y, K * u[0])]
    for j in range(N):
        y += u[j] * (t[j + 1] - t[j])
        rows.append((t[j + 1], y, K * u[j]))
    return np.array(rows)


def material(reference: np.ndarray) -> dict:
    """{archive path: text} of the FMI-LS-REF material."""
    u = stimulus()
    exp = lsref.Experiment(CASE, stop=N * H, step=H, parameters=f"{CASE}.ssv",
                           stimuli=f"{CASE}_in.csv", references=f"{CASE}_ref.csv",
                           tolerances={"y": TOL, "z": TOL})
    files = {
        "fmi-ls-manifest.xml": lsref.manifest_text([
            (lsref.EXPERIMENTS_TYPE, "validation.exp", "experiment/validation"),
            ("application/x-ssp-parameter-set", f"{CASE}.ssv", "parameter"),
            ("text/csv", f"{CASE}_in.csv", "other"),
            ("text/csv", f"{CASE}_ref.csv", "result")]),
        "validation.exp": lsref.experiments_text([exp], name=f"{MODEL} validation"),
        f"{CASE}.ssv": lsref.ssv_text(CASE, {"k": K}),
        f"{CASE}_in.csv": lsref.csv_text(("time", "u"), lsref.zoh_rows(
            [j * H for j in range(N + 1)], [[v] for v in u])),
        f"{CASE}_ref.csv": lsref.csv_text(("time", "y", "z"), reference.tolist()),
    }
    return {f"{lsref.EXTRA}/{name}": text for name, text in files.items()}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """{"good": the FMU with its exact reference, "changed": the same with z moved at one
    row}."""
    folder = tmp_path_factory.mktemp("foreign")
    script = folder / "src" / f"{MODEL}.py"
    script.parent.mkdir()
    script.write_text(SCRIPT)
    built = pyplant.build_script(script, MODEL, folder / "built")
    ref = exact_reference(stimulus())
    changed = ref.copy()
    changed[CHANGE_AT, 2] += CHANGE
    (folder / "good").mkdir()
    (folder / "changed").mkdir()
    return {"good": lsref.copy_archive(built, folder / "good" / f"{MODEL}.fmu", material(ref)),
            "changed": lsref.copy_archive(built, folder / "changed" / f"{MODEL}.fmu",
                                          material(changed)),
            "reference": ref}


def libpython() -> Path | None:
    """The shared libpython of this interpreter, if it has one."""
    libdir, name = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    path = Path(libdir or "") / (name or "")
    return path if name and path.is_file() else None


def env_without_python() -> dict:
    env = dict(os.environ)
    env.pop("LD_PRELOAD", None)
    return env


def env_with_libpython() -> dict:
    lib = libpython()
    if lib is None:
        pytest.skip("this Python has no shared libpython to preload into the CLI")
    return {**env_without_python(), "LD_PRELOAD": str(lib)}


def cases(junit: Path) -> dict:
    return {(c.classname, c.name): c for s in JUnitXml.fromfile(str(junit)) for c in s}


def test_the_foreign_fmu_with_its_material_is_valid(fmus):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmus["good"])) == []
    md = read_model_description(str(fmus["good"]))
    assert md.generationTool.startswith("PythonFMU")
    assert md.coSimulation is not None and md.modelExchange is None
    # the material as written, read back independently of verify
    (case,) = lsref.archive_cases(fmus["good"])
    assert (case.name, case.signals, case.tolerances) == (CASE, ["y", "z"], {"y": TOL, "z": TOL})
    np.testing.assert_array_equal(case.reference, fmus["reference"])


def test_the_cli_alone_cannot_load_it_and_says_why(fmus, tmp_path):
    done = lsref.verify_cli(fmus["good"], tmp_path / "out", junit=tmp_path / "j.xml",
                            env=env_without_python())
    if done.returncode == 0:  # a CLI that finds libpython by itself: then it must pass
        assert all(c.is_passed for c in cases(tmp_path / "j.xml").values())
        return
    assert_refused(done, f"fmi2Instantiate of {MODEL}", "undefined symbol", code=2)


def test_the_cli_verifies_it_with_libpython_preloaded(fmus, tmp_path):
    out, junit = tmp_path / "out", tmp_path / "j.xml"
    done = lsref.verify_cli(fmus["good"], out, junit=junit, env=env_with_libpython())
    assert done.returncode == 0, done.stdout + done.stderr
    found = cases(junit)
    assert sorted(found) == [(f"{MODEL}.{CASE}", "y"), (f"{MODEL}.{CASE}", "z")]
    assert all(c.is_passed for c in found.values())
    header, res = lsref.read_csv(out / f"{CASE}_out.csv")
    assert header == ["time", "y", "z"]
    np.testing.assert_array_equal(res, fmus["reference"])


def test_python_verifies_it_in_process(fmus):
    import crane_dobc

    v = crane_dobc.verify(fmus["good"])
    assert v.passed is True
    assert list(v.signals["signal"]) == ["y", "z"]
    assert list(v.signals["max_error"]) == [0.0, 0.0]
    np.testing.assert_array_equal(v.results[CASE][["time", "y", "z"]].to_numpy(),
                                  fmus["reference"])


def test_model_exchange_is_refused(fmus, tmp_path):
    import crane_dobc

    done = lsref.verify_cli(fmus["good"], tmp_path / "out", "--interface", "me",
                            env=env_without_python())
    assert_refused(done, "no Model Exchange interface", code=2)
    with pytest.raises(crane_dobc.FmuError, match="no Model Exchange interface"):
        crane_dobc.verify(fmus["good"], interface="me")


def _check_changed(failure_text: str, reference: np.ndarray) -> None:
    m = lsref.FAILURE.search(failure_text)
    assert m, failure_text
    assert float(m["t"]) == CHANGE_AT * H
    assert float(m["result"]) == reference[CHANGE_AT, 2]
    assert float(m["reference"]) == reference[CHANGE_AT, 2] + CHANGE
    assert "exceeds the stated tolerance" in failure_text


def test_a_changed_reference_fails_in_the_cli(fmus, tmp_path):
    junit = tmp_path / "j.xml"
    done = lsref.verify_cli(fmus["changed"], tmp_path / "out", junit=junit,
                            env=env_with_libpython())
    assert done.returncode == 1, done.stdout + done.stderr
    found = cases(junit)
    assert found[(f"{MODEL}.{CASE}", "y")].is_passed
    z = found[(f"{MODEL}.{CASE}", "z")]
    assert not z.is_passed
    (failure,) = z.result
    assert failure.type == "tolerance"
    _check_changed(failure.message, fmus["reference"])


def test_a_changed_reference_fails_in_process(fmus):
    import crane_dobc

    v = crane_dobc.verify(fmus["changed"])
    assert v.passed is False
    rows = {r.signal: r for r in v.signals.itertuples()}
    assert rows["y"].passed and not rows["z"].passed
    assert rows["z"].max_error == pytest.approx(CHANGE, rel=1e-6)
    _check_changed(rows["z"].failure, fmus["reference"])
