"""Shared helpers of the tests: where things are, and how to run the CLI.

Test modules import helpers from here (and from the other helper modules), never from
another ``test_*`` module; test_module_boundaries.py checks that.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from metrics import REPORT

HERE = Path(__file__).resolve().parent
REPO_ROOT = HERE.parent
README = REPO_ROOT / "README.md"
# target/fmu of this checkout (CRANE_FMU_DIR overrides, e.g. for an installed build)
FMU_DIR = Path(os.environ.get("CRANE_FMU_DIR", REPO_ROOT / "target" / "fmu"))
CONTROLLER_FMU = FMU_DIR / "CraneController.fmu"
PLANT_FMU = FMU_DIR / "CranePlant.fmu"
# the FMI 3.0 archives and model descriptions the build generates from the 2.0 ones
FMI3_DIR = FMU_DIR / "fmi3"
# the CLI, target/release/crane-dobc-fmu (CRANE_NATIVE_MASTER overrides the path)
BINARY = Path(os.environ.get("CRANE_NATIVE_MASTER",
                             REPO_ROOT / "target" / "release" / "crane-dobc-fmu"))


def binary() -> Path:
    """The CLI's path; the calling test FAILS (not skips) when it has not been built."""
    if not BINARY.is_file():
        pytest.fail(f"{BINARY} is missing: build it with `cargo build --release` at {REPO_ROOT}",
                    pytrace=False)
    return BINARY


def fmi3_description(name: str) -> Path:
    """target/fmu/fmi3/<name>.modelDescription.xml; the calling test FAILS (not skips) when the
    build has not written it."""
    path = FMI3_DIR / f"{name}.modelDescription.xml"
    if not path.is_file():
        pytest.fail(f"{path} is missing: build with `cargo build --release` at {REPO_ROOT}",
                    pytrace=False)
    return path


def fmi3_fmu(name: str) -> Path:
    """target/fmu/fmi3/<name>.fmu, the FMI 3.0 archive; the calling test FAILS (not skips) when
    the build has not packed it."""
    path = FMI3_DIR / f"{name}.fmu"
    if not path.is_file():
        pytest.fail(f"{path} is missing: build with `cargo build --release` at {REPO_ROOT}",
                    pytrace=False)
    return path


def built_fmu(version: str, model: str) -> Path:
    """The packed archive of `model` for FMI `version` ("2.0" or "3.0"); the calling test FAILS
    (not skips) when the build has not packed it."""
    if version == "3.0":
        return fmi3_fmu(model)
    path = FMU_DIR / f"{model}.fmu"
    if not path.is_file():
        pytest.fail(f"{path} is missing: build with `cargo build --release` at {REPO_ROOT}",
                    pytrace=False)
    return path


def run_cli(*args: str, cwd=None, env=None, timeout: float = 300) -> subprocess.CompletedProcess:
    """The CLI with `args`, text output captured, whatever its exit code."""
    return subprocess.run([str(binary()), *args], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd, env=env)


def run_binary(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """The CLI with `args`, output captured; it must exit 0."""
    done = run_cli(*args, timeout=timeout)
    assert done.returncode == 0, done.stdout + done.stderr
    return done


def assert_refused(done: subprocess.CompletedProcess, *fragments: str, code: int = 1) -> None:
    """The CLI refused cleanly: exit code `code` (1; `verify` exits 2 when it cannot run), no
    panic, no backtrace, no allocation failure, and each of `fragments` in its stderr."""
    text = done.stdout + done.stderr
    assert done.returncode == code, (done.returncode, text)
    assert "panicked" not in text and "backtrace" not in text.lower(), text
    assert "memory allocation" not in text, text
    for f in fragments:
        assert f in done.stderr, (f, done.stderr)


def assert_replay_match(got, want, label, rtol=1e-12, floor=1e-12):
    """|got - want| <= rtol |want| + floor max|want| (elementwise): a controller FMU replay
    against the reference's. The largest relative error goes into the run's report."""
    got = np.asarray(got)
    want = np.asarray(want)
    scale = max(np.max(np.abs(want)), 1e-300)
    err = np.abs(got - want)
    bound = rtol * np.abs(want) + floor * scale
    bad = np.flatnonzero(err > bound)
    rel = np.max(err / np.maximum(np.abs(want), floor * scale))
    REPORT.setdefault("controller FMU vs reference replays (max relative error)", []).append(
        f"{label:<34} {rel:.2e}")
    assert bad.size == 0, (f"{label}: {bad.size} mismatches, first at k={bad[0]}: "
                           f"FMU {got[bad[0]]!r} reference {want[bad[0]]!r}")
