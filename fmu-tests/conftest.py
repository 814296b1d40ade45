"""Shared fixtures of fmu-tests.

The FMU fixtures locate target/fmu/*.fmu relative to the repository root and
FAIL (not skip) when an FMU is missing: build them with `cargo build --release`.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

REPO_ROOT = HERE.parent
# target/fmu of this checkout (CRANE_FMU_DIR overrides, e.g. for an installed build)
FMU_DIR = Path(os.environ.get("CRANE_FMU_DIR", REPO_ROOT / "target" / "fmu"))

from metrics import REPORT  # noqa: E402  (tables printed at the end of the run)


def _fmu(name: str) -> Path:
    path = FMU_DIR / f"{name}.fmu"
    if not path.is_file():
        pytest.fail(f"{path} is missing: build the FMUs first with "
                    f"`cargo build --release` at {REPO_ROOT}", pytrace=False)
    return path


@pytest.fixture(scope="session")
def controller_fmu() -> Path:
    return _fmu("CraneController")


@pytest.fixture(scope="session")
def plant_fmu() -> Path:
    return _fmu("CranePlant")


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    for title, lines in REPORT.items():
        terminalreporter.write_sep("-", title)
        for line in lines:
            terminalreporter.write_line(line)
