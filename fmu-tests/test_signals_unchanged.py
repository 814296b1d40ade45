"""Every signal of each FMU run alone by FMPy with its defaults, in Co-Simulation and in Model
Exchange, for FMI 2.0 and 3.0, equals the one captured in fixtures/signals-baseline.json, bit
for bit.

A change that should leave the models' behaviour alone (new options that are off by default, a
refactoring of the FMI layer) must keep these hashes; the paper's CSVs and the other commands'
outputs are guarded the same way by test_readme_examples.py (fixtures/outputs-baseline.json).
An intended change of behaviour is recorded with UPDATE_SIGNALS_BASELINE=1, and its commit says
why.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from support import REPO_ROOT, built_fmu

BASELINE = REPO_ROOT / "fmu-tests" / "fixtures" / "signals-baseline.json"
RUNS = [(version, model, fmi_type) for version in ("2.0", "3.0")
        for model in ("CraneController", "CranePlant")
        for fmi_type in ("CoSimulation", "ModelExchange")]


# Each run is made in a process of its own: FMPy's logger proxy keeps the Python logger of an
# earlier simulate_fmu(logger=...) in the same process (test_sample_period.py passes one), and
# the first message a later FMU logs then calls that freed callback and crashes the process.
HASH_RUN = """
import hashlib, sys
import numpy as np
from fmpy import simulate_fmu
result = simulate_fmu(sys.argv[1], fmi_type=sys.argv[2], output=None, record_events=True)
h = hashlib.sha256()
for name in result.dtype.names:
    h.update(name.encode() + b"\\0")
    h.update(np.ascontiguousarray(result[name], dtype="<f8").tobytes())
print(h.hexdigest(), len(result))
"""


def signals_hash(version: str, model: str, fmi_type: str) -> tuple[str, int]:
    """sha256 over the names and the float64 bytes of every recorded variable (outputs and
    locals FMPy records by default), and the number of rows."""
    done = subprocess.run([sys.executable, "-c", HASH_RUN, str(built_fmu(version, model)),
                           fmi_type], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    digest, rows = done.stdout.split()[-2:]
    return digest, int(rows)


@pytest.fixture(scope="module")
def baseline():
    if os.environ.get("UPDATE_SIGNALS_BASELINE") == "1":
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, cwd=REPO_ROOT).stdout.strip()
        runs = {}
        for run in RUNS:
            digest, rows = signals_hash(*run)
            runs[" ".join(run)] = {"sha256": digest, "rows": rows}
        BASELINE.write_text(json.dumps({"commit": commit, "runs": runs}, indent=1,
                                       sort_keys=True) + "\n")
        pytest.skip(f"wrote {BASELINE.name} from {commit}")
    return json.loads(BASELINE.read_text())


@pytest.mark.parametrize("version,model,fmi_type", RUNS)
def test_the_fmu_alone_gives_the_captured_signals(baseline, version, model, fmi_type):
    want = baseline["runs"][f"{version} {model} {fmi_type}"]
    digest, rows = signals_hash(version, model, fmi_type)
    assert rows == want["rows"]
    assert digest == want["sha256"], (
        f"{model} {version} {fmi_type} under FMPy's defaults differs from the signals captured "
        f"at {baseline['commit']}")


def test_the_baseline_covers_every_run_and_the_versions_agree(baseline):
    assert sorted(baseline["runs"]) == sorted(" ".join(r) for r in RUNS)
    # the 3.0 archives are the same model: FMPy's FMU3 runs record the 2.0 runs' signals
    for model in ("CraneController", "CranePlant"):
        for fmi_type in ("CoSimulation", "ModelExchange"):
            runs = baseline["runs"]
            assert runs[f"2.0 {model} {fmi_type}"] == runs[f"3.0 {model} {fmi_type}"]
