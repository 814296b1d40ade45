"""Build the independent pythonfmu plant (interop/PyCranePlant.py), or any pythonfmu script,
into a folder."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCRIPT = HERE / "PyCranePlant.py"
# copied into the FMU's resources: the plant reads its defaults with model_defaults.py from
# CranePlant.xml
PROJECT_FILES = (HERE.parent / "model_defaults.py",
                 HERE.parent.parent / "modelDescription" / "CranePlant.xml")
MODEL_IDENTIFIER = "PyCranePlant"


def build(dest) -> Path:
    """``pythonfmu build -f PyCranePlant.py PROJECT_FILES -d dest --no-external-tool``;
    returns the .fmu.

    (needsExecutionTool=false: the FMU runs inside the host's Python, e.g. FMPy.)"""
    # the builder imports the script from here first, so model_defaults must be importable
    return build_script(SCRIPT, MODEL_IDENTIFIER, dest, PROJECT_FILES, pythonpath=[HERE.parent])


def build_script(script, model_identifier: str, dest, project_files=(),
                 pythonpath=()) -> Path:
    """``pythonfmu build -f SCRIPT PROJECT_FILES -d dest --no-external-tool`` of any pythonfmu
    script whose slave class is `model_identifier`; `pythonpath`: folders the builder needs to
    import the script. Returns the .fmu."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "pythonfmu", "build", "-f", str(script),
           *map(str, project_files), "-d", str(dest), "--no-external-tool"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [*map(str, pythonpath)]
        + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    fmu = dest / f"{model_identifier}.fmu"
    if p.returncode != 0 or not fmu.is_file():
        raise RuntimeError(f"pythonfmu build failed (rc {p.returncode}):\n{p.stdout}\n{p.stderr}")
    return fmu
