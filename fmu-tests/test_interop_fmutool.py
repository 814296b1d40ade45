"""`fmutool -check` (PyPI fmu-manipulation-toolbox) on the crane FMUs.

fmutool's exit code is 0 when the checks log no error and 7 (CHECK_FAILED)
when they do; a negative control makes sure both are seen here.
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import pytest

import metrics
from interop import tools

TITLE = "interop: fmutool -check"
_LINES = metrics.REPORT.setdefault(TITLE, [])


def _errors(output: str) -> list[str]:
    return [l for l in output.splitlines() if re.match(r"\s*(ERROR|CRITICAL|FATAL)\b", l)]


@pytest.mark.parametrize("which", ["controller_fmu", "plant_fmu"])
def test_fmutool_check_reports_no_error(which, request):
    fmu = request.getfixturevalue(which)
    rc, out = tools.fmutool_check(fmu)
    _LINES.append(f"{Path(fmu).name}: exit code {rc}")
    _LINES.extend("    " + l for l in out.strip().splitlines())
    assert rc == 0, out
    assert not _errors(out), out
    assert "seems to be compliant with FMI-2.0" in out, out
    assert "No semantic error against the FMI-2 standard" in out, out


def test_fmutool_check_fails_on_a_broken_copy(plant_fmu, tmp_path):
    """Negative control: drop one output from ModelStructure/Outputs."""
    broken = tmp_path / "CranePlant.fmu"
    with zipfile.ZipFile(plant_fmu) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                new = text.replace('<Unknown index="3" dependencies="3"/>', "", 1)
                assert new != text
                data = new.encode()
            dst.writestr(item, data)
    rc, out = tools.fmutool_check(broken)
    _LINES.append(f"negative control (an output missing from Outputs): exit code {rc}, "
                  f"errors: {' | '.join(l.strip() for l in _errors(out))}")
    assert rc == 7, out
    assert _errors(out), out
