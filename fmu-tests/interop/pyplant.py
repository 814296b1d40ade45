"""Build the independent pythonfmu plant (interop/PyCranePlant.py) into a folder."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent / "PyCranePlant.py"
MODEL_IDENTIFIER = "PyCranePlant"


def build(dest) -> Path:
    """``pythonfmu build -f PyCranePlant.py -d dest --no-external-tool``; returns the .fmu.

    (needsExecutionTool=false: the FMU runs inside the host's Python, e.g. FMPy.)"""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    exe = Path(sys.executable).parent / "pythonfmu"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pythonfmu"]
    p = subprocess.run(cmd + ["build", "-f", str(SCRIPT), "-d", str(dest), "--no-external-tool"],
                       capture_output=True, text=True, timeout=300)
    fmu = dest / f"{MODEL_IDENTIFIER}.fmu"
    if p.returncode != 0 or not fmu.is_file():
        raise RuntimeError(f"pythonfmu build failed (rc {p.returncode}):\n{p.stdout}\n{p.stderr}")
    return fmu
