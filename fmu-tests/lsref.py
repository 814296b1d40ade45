"""FMI-LS-REF material for the `verify` tests: writing a user's experiments (MA-HS-Experiments
XML, SSP parameter sets, CSV stimuli and references) and an FMU's own material, reading an
archive's material back with xml.etree (independently of verify's reader), running
`crane-dobc-fmu verify`, and the two checks recomputed from verify's files (max |error| at the
reference rows; the Cross-Check ε-band through FMPy's own `validate_signal`).
"""

from __future__ import annotations

import posixpath
import re
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from html import escape
from pathlib import Path

import numpy as np

from support import run_cli

LS_NAME = "org.fmi-standard.fmi-ls-ref"
LS_NS = "http://fmi-standard.org/fmi-ls-manifest"
EXTRA = f"extra/{LS_NAME}"
MANIFEST = f"{EXTRA}/fmi-ls-manifest.xml"
# fixed by the layered standard's XSD (fmi3LayeredStandardReferenceManifest.xsd)
LS_DESCRIPTION = "Layered Standard providing information on related files included in an FMU."
EXPERIMENTS_TYPE = "application/x-ma-hs-experiments"
# the annotation under which verify reads the stated absolute tolerance of a reference signal
TOLERANCES = "org.crane-dobc-fmu.tolerances"
# two times closer than this (relative to max(1, |t|)) are one instant, as verify reads them
SAME_INSTANT = 1e-10


# ---------------------------------------------------------------------------
# writing
# ---------------------------------------------------------------------------

def csv_text(header, rows) -> str:
    """CSV with every number as Python's shortest round-trip text (what verify parses back is
    the double written)."""
    return ",".join(header) + "\n" + "".join(
        ",".join(v if isinstance(v, str) else repr(float(v)) for v in row) + "\n"
        for row in rows)


def zoh_rows(times, values) -> list:
    """A zero-order hold: values[k] (a row) held over [times[k], times[k+1]), written with the
    switching time repeated (the later row applies from that time on)."""
    rows = []
    for k, v in enumerate(values):
        rows.append([times[k], *v])
        rows.append([times[k + 1], *v])
    return rows


def ssv_text(name: str, parameters: dict) -> str:
    """An SSP parameter set: int values as Integer, the rest as Real."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssv:ParameterSet version="1.0" name="{escape(name)}" '
             'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">',
             "  <ssv:Parameters>"]
    for n, v in parameters.items():
        kind, text = ("Integer", str(v)) if isinstance(v, int) else ("Real", repr(float(v)))
        lines.append(f'    <ssv:Parameter name="{escape(n)}"><ssv:{kind} value="{text}"/>'
                     "</ssv:Parameter>")
    lines += ["  </ssv:Parameters>", "</ssv:ParameterSet>"]
    return "\n".join(lines) + "\n"


@dataclass
class Experiment:
    """One <Experiment> of an experiments file; sources are relative to that file."""

    name: str
    stop: float
    step: float
    references: str
    start: float = 0.0
    stimuli: str | None = None
    parameters: str | None = None
    tolerance: float | None = None  # the solver tolerance (attribute of <Experiment>)
    tolerances: dict = field(default_factory=dict)  # stated absolute tolerance per signal
    analysis: str = "TransientSimulation"

    def xml(self) -> str:
        tol = "" if self.tolerance is None else f' tolerance="{self.tolerance!r}"'
        lines = [f'  <Experiment name="{escape(self.name)}"{tol}>',
                 f'    <{self.analysis} startTime="{self.start!r}" stopTime="{self.stop!r}" '
                 f'stepSize="{self.step!r}"/>']
        if self.parameters:
            lines.append(f'    <Parameters source="{escape(self.parameters)}"/>')
        if self.stimuli:
            lines.append(f'    <Stimuli source="{escape(self.stimuli)}"/>')
        if self.tolerances:
            lines += [f'    <References source="{escape(self.references)}">',
                      "      <Annotations>", f'        <Annotation type="{TOLERANCES}">']
            lines += [f'          <Tolerance variable="{escape(v)}" absolute="{t!r}"/>'
                      for v, t in self.tolerances.items()]
            lines += ["        </Annotation>", "      </Annotations>", "    </References>"]
        else:
            lines.append(f'    <References source="{escape(self.references)}"/>')
        lines.append("  </Experiment>")
        return "\n".join(lines)


def experiments_text(experiments, name: str = "tests") -> str:
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<Experiments name="{escape(name)}">\n'
            + "\n".join(e.xml() for e in experiments) + "\n</Experiments>\n")


def manifest_text(related) -> str:
    """The FMI-LS-REF manifest listing `related` = [(type, source, role), ...]."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<fmiReferences xmlns:fmi-ls="{LS_NS}" fmi-ls:fmi-ls-name="{LS_NAME}" '
             f'fmi-ls:fmi-ls-version="1.0.0-beta.1" '
             f'fmi-ls:fmi-ls-description="{escape(LS_DESCRIPTION)}">']
    lines += [f'  <Related type="{t}" source="{escape(s)}" role="{r}"/>' for t, s, r in related]
    lines.append("</fmiReferences>")
    return "\n".join(lines) + "\n"


def write_files(folder: Path, files: dict) -> None:
    """{relative path: text} under `folder`."""
    for rel, text in files.items():
        path = Path(folder) / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8", newline="\n")


def copy_archive(src: Path, dest: Path, add: dict | None = None, edit=None) -> Path:
    """A copy of the archive `src` at `dest` with the entries `add` ({name: text}) added (or
    replaced) and each existing entry's text passed through `edit(name, text)` if given."""
    add = dict(add or {})
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            if info.filename in add:
                continue
            data = zin.read(info.filename)
            if edit is not None and not info.filename.startswith("binaries/"):
                text = edit(info.filename, data.decode("utf-8"))
                data = text.encode("utf-8")
            zout.writestr(info, data)
        for name, text in add.items():
            zout.writestr(name, text)
    return dest


# ---------------------------------------------------------------------------
# reading an archive's material (xml.etree, not verify's reader)
# ---------------------------------------------------------------------------

def read_csv_text(text: str) -> tuple[list[str], np.ndarray]:
    lines = [ln for ln in text.splitlines() if ln.strip()]
    header = [h.strip().strip('"') for h in lines[0].split(",")]
    return header, np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])


def read_csv(path) -> tuple[list[str], np.ndarray]:
    return read_csv_text(Path(path).read_text())


@dataclass
class Case:
    """An experiment of an FMU's own material, as the archive's files say."""

    name: str
    start: float
    stop: float
    step: float
    header: list  # the reference CSV's columns, time first
    reference: np.ndarray
    tolerances: dict

    @property
    def signals(self) -> list:
        return self.header[1:]


def _resolve(base: str, source: str) -> str:
    return posixpath.normpath(posixpath.join(posixpath.dirname(base), source))


def archive_cases(fmu) -> list[Case]:
    """Every experiment of the experiments files the archive's manifest lists."""
    out = []
    with zipfile.ZipFile(fmu) as z:
        manifest = ET.fromstring(z.read(MANIFEST))
        for rel in manifest.iter("Related"):
            role = rel.get("role", "")
            if role != "experiment" and not role.startswith("experiment/"):
                continue
            exp_path = _resolve(MANIFEST, rel.get("source"))
            root = ET.fromstring(z.read(exp_path))
            for e in root.iter("Experiment"):
                sim = e.find("TransientSimulation")
                refs = e.find("References")
                header, table = read_csv_text(
                    z.read(_resolve(exp_path, refs.get("source"))).decode())
                tols = {t.get("variable"): float(t.get("absolute"))
                        for a in refs.iter("Annotation") if a.get("type") == TOLERANCES
                        for t in a.iter("Tolerance")}
                out.append(Case(e.get("name"), float(sim.get("startTime", "0")),
                                float(sim.get("stopTime")), float(sim.get("stepSize")),
                                header, table, tols))
    return out


# ---------------------------------------------------------------------------
# running verify, and its checks recomputed
# ---------------------------------------------------------------------------

def verify_cli(fmu, out: Path, *args: str, junit: Path | None = None,
               env=None) -> subprocess.CompletedProcess:
    """`crane-dobc-fmu verify FMU --out OUT [--junit J] ARGS`, any exit code."""
    extra = ["--junit", str(junit)] if junit is not None else []
    return run_cli("verify", str(fmu), "--out", str(out), *extra, *args, env=env)


def table_rows(stdout: str, cases: dict) -> list[tuple]:
    """The rows of verify's printed table: (case, signal, tolerance, max error, at t, outside
    %, result) for every line that starts with a case name of `cases` and has 7 fields."""
    rows = []
    for line in stdout.splitlines():
        f = line.split()
        if len(f) == 7 and f[0] in cases and f[5].endswith("%"):
            rows.append((f[0], f[1], f[2], float(f[3]), f[4], float(f[5][:-1]), f[6]))
    return rows


def same_instant(a: float, b: float) -> bool:
    return abs(a - b) <= SAME_INSTANT * max(abs(a), abs(b), 1.0)


def max_error(t_res, y_res, t_ref, y_ref) -> tuple[float, float]:
    """(max |result - reference|, the reference time where it is largest) over the reference
    rows: the result at the same instant (its last row there), else interpolated linearly; of
    the reference rows at one instant (a jump), the nearer. The first largest wins."""
    t_res, y_res = np.asarray(t_res, dtype=float), np.asarray(y_res, dtype=float)
    t_ref, y_ref = np.asarray(t_ref, dtype=float), np.asarray(y_ref, dtype=float)
    # the groups of reference rows at one instant, each read at its first row's time
    new = np.ones(len(t_ref), dtype=bool)
    new[1:] = [not same_instant(a, b) for a, b in zip(t_ref[:-1], t_ref[1:])]
    starts = np.flatnonzero(new)
    t = t_ref[starts]
    tol = SAME_INSTANT * np.maximum(np.abs(t), 1.0)
    last = np.searchsorted(t_res, t + tol, side="right") - 1
    found = (last >= 0) & (np.abs(t_res[np.maximum(last, 0)] - t) <= tol)
    y = np.where(found, y_res[np.maximum(last, 0)], np.interp(t, t_res, y_res))
    err = np.minimum.reduceat(np.abs(np.repeat(y, np.diff(np.append(starts, len(t_ref))))
                                     - y_ref), starts)
    k = int(np.argmax(err))
    return float(err[k]), float(t[k])


def fmpy_outside(t_res, y_res, t_ref, y_ref) -> int:
    """The number of result samples outside FMPy's ε-band (fmpy.util.validate_signal)."""
    from fmpy.util import validate_signal

    *_, i_out = validate_signal(t=np.asarray(t_res, dtype=np.float64),
                                y=np.asarray(y_res, dtype=np.float64),
                                t_ref=np.array(t_ref, dtype=np.float64),  # it edits t_ref
                                y_ref=np.asarray(y_ref, dtype=np.float64))
    return int(np.sum(i_out))


# verify's failure message: "max |error| 1.020e3 N at t = 20 s (result ..., reference ...)"
FAILURE = re.compile(r"max \|error\| (?P<err>\S+)\s+(?:(?P<unit>\S+)\s+)?at t = (?P<t>\S+) s "
                     r"\(result (?P<result>[^,]+), reference (?P<reference>[^)]+)\)")
