"""The CLI's ``paper``, ``envelope``, ``tune``, ``softstart`` and ``verify`` commands from Python.

Each runs the same library code as the command (``crane_dobc_fmu::paper``, ``batch``,
``tune::study``, ``softstart``), so what it returns is the command's output bit for bit: the
texts equal the CLI's files (less the line that reports wall time), the DataFrames equal
``pd.read_csv`` of the CLI's CSVs. Given ``out``, each also writes the command's files there.
"""

from __future__ import annotations

import io
import os
import tempfile
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as _pd

from . import (
    FMI_OPTIONS,
    METRICS,
    RUN_OPTIONS,
    PathArg,
    _axis_text,
    _native,
    _native_call,
    _number,
    _options,
    _signals_frame,
    _with_fmus,
)

__all__ = ["Paper", "Envelope", "Tuned", "Softstart", "paper", "envelope", "tune", "softstart",
           "TUNE_OPTIONS", "Verification", "verify"]

#: The run options :func:`tune` takes besides its own, by name and alias: those of
#: :data:`RUN_OPTIONS` marked for tune (the CLI's ``tune`` has the same; its scenario set fixes
#: the law, the disturbance and p_d), ``set`` and the two FMU paths.
TUNE_OPTIONS: tuple[str, ...] = tuple(
    spelling for o in RUN_OPTIONS if o["tune"] for spelling in (o["name"], *o["aliases"])
) + ("set", "controller_fmu", "plant_fmu")


def _out(out: PathArg | None) -> str | None:
    if out is None:
        return None
    if not isinstance(out, (str, os.PathLike)):
        raise TypeError(f"out must be a path (str or os.PathLike), not {type(out).__name__}")
    return os.fspath(out)


def _fmus_only(controller_fmu, plant_fmu, versions: dict) -> dict:
    """The FMU files and the FMI version options (:data:`FMI_OPTIONS`) of a command that
    takes no other run option."""
    bad = sorted(set(versions) - set(FMI_OPTIONS))
    if bad:
        raise TypeError(f"unexpected keyword argument(s) {', '.join(bad)}; besides its own, "
                        f"this command takes {', '.join(FMI_OPTIONS)}")
    return _with_fmus(_options(dict(controller_fmu=controller_fmu, plant_fmu=plant_fmu,
                                    **versions)))


def _count(name: str, v: Any, least: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < least:
        raise ValueError(f"{name} must be a whole number of at least {least}, not {v!r}")
    return int(v)


def _jobs(jobs: Any) -> int | None:
    return None if jobs is None else _count("jobs", jobs, 1)


def _csv_frame(text: str, **kw) -> _pd.DataFrame:
    """A CSV text of the CLI as ``pd.read_csv`` reads the CLI's file (empty cells NaN)."""
    return _pd.read_csv(io.StringIO(text), **kw)


@dataclass
class Paper:
    """The paper's runs, as ``crane-dobc-fmu paper``.

    ``table``: the text of ``table1.txt``. ``rows``: ``table1.csv`` as a DataFrame (ours and
    the paper's value of every measure per run). ``runs``: per run (the CSV's file stem, e.g.
    ``"G1_dobc_published"``) its signals DataFrame, the ``<stem>.csv`` of the CLI. ``files``:
    what was written into ``out``.
    """

    table: str
    rows: _pd.DataFrame
    runs: dict[str, _pd.DataFrame] = field(repr=False)
    labels: dict[str, str] = field(repr=False, default_factory=dict)
    files: list[Path] = field(repr=False, default_factory=list)


def paper(h: float = 1e-3, out: PathArg | None = None, *, controller_fmu: PathArg | None = None,
          plant_fmu: PathArg | None = None, **versions: int) -> Paper:
    """The simulation part of the paper's Table 1 and its runs, as ``crane-dobc-fmu paper``
    (DOBC published and theory rules, EDC, PSCDC; disturbance_hold = 1), at step ``h``.

    With ``out``, writes the CLI's files there (a CSV per run, the figures, table1.txt/.csv).
    Returns :class:`Paper`: ``table`` equals table1.txt, ``rows`` equals
    ``pd.read_csv("table1.csv")``, ``runs[stem]`` equals ``pd.read_csv(stem + ".csv")``.
    ``versions``: the FMI version options of :data:`FMI_OPTIONS` (``fmi=3``).
    """
    opts = _fmus_only(controller_fmu, plant_fmu, versions)
    opts["h"] = float(h)
    opts["out"] = _out(out)
    r = _native_call(_native.paper, opts)
    runs = {stem: _signals_frame(raw, r["columns"], r["units"]) for stem, _, raw in r["runs"]}
    labels = {stem: label for stem, label, _ in r["runs"]}
    return Paper(table=r["table"], rows=_csv_frame(r["table_csv"]), runs=runs, labels=labels,
                 files=[Path(f) for f in r["files"]])


@dataclass
class Envelope:
    """The operating envelope, as ``crane-dobc-fmu envelope``.

    ``cells``: ``envelope.csv`` as a DataFrame (one row per cell: the two axis values,
    ``status``, the metrics of :data:`METRICS`, ``pass`` 1/0, ``reason``). ``summary``: the
    text of ``envelope.txt`` without its wall-time line. ``csv``: the text of
    ``envelope.csv``. ``files``: what was written into ``out``.
    """

    cells: _pd.DataFrame
    summary: str
    csv: str = field(repr=False)
    files: list[Path] = field(repr=False, default_factory=list)


def _axis(name: str, axis: Any) -> str:
    """An envelope axis: the CLI's ``NAME=RANGE`` string, or ``(NAME, values)``."""
    if isinstance(axis, str):
        return axis
    if isinstance(axis, Sequence) and len(axis) == 2 and isinstance(axis[0], str):
        return _axis_text(axis[0], axis[1], "grid")
    raise ValueError(f"{name} must be the CLI's 'NAME=START:STOP:COUNT' or 'NAME=V1,V2,...' "
                     f"or a pair (NAME, [V1, V2, ...]), e.g. {name}=('plant.m', [4, 30]); "
                     f"not {axis!r}")


def envelope(x: Any, y: Any, *, theta_res_max: float = 0.5, e_max: float = 0.05,
             theta_max: float | None = None, max_force: float | None = None,
             jobs: int | None = None, out: PathArg | None = None, figures: bool = True,
             **options) -> Envelope:
    """The operating envelope of a gain set over two parameters, as ``crane-dobc-fmu
    envelope``: a grid of ``x`` against ``y`` (``"plant.m=4:30:5"``, ``("l", [1, 3.5, 7])``),
    every cell run in parallel on ``jobs`` threads, each judged against the limits (θres ≤
    ``theta_res_max`` deg, emax ≤ ``e_max`` m, and θmax, Fmax if given, and the run
    completes). ``options``: the run options of :func:`simulate`.

    With ``out``, writes envelope.csv, envelope.txt and (``figures``) the heatmaps there.
    Returns :class:`Envelope` (``cells`` equals ``pd.read_csv("envelope.csv")``).

    Raises:
        ValueError: a bad option or axis, before anything runs.
    """
    opts = _options(options)
    opts.update(x=_axis("x", x), y=_axis("y", y), theta_res_max=float(theta_res_max),
                e_max=float(e_max), jobs=_jobs(jobs), out=_out(out), figures=bool(figures))
    opts["theta_max"] = None if theta_max is None else float(theta_max)
    opts["max_force"] = None if max_force is None else float(max_force)
    r = _native_call(_native.envelope, _with_fmus(opts))
    cells = _csv_frame(r["csv"], keep_default_na=False, na_values={c: [""] for c in METRICS},
                       dtype={"status": str, "reason": str})
    return Envelope(cells=cells, summary=r["summary"], csv=r["csv"],
                    files=[Path(f) for f in r["files"]])


@dataclass
class Tuned:
    """Tuned gains, as ``crane-dobc-fmu tune``.

    ``gains``: the tuned decision variables ``{name: value}`` in ``free`` order (the values of
    the CLI's ``tuned:`` line). ``gains_toml``: the text of ``gains.toml`` (a scenario file:
    ``simulate(config=...)``). ``table``: the before/after table and ``verdict`` its verdict
    lines (both in ``tune.txt``). ``met``: whether the tuned gains meet every constraint (the
    CLI fails otherwise). ``cases``: a DataFrame of every case's metrics with the default and
    the tuned gains. ``history``: the best cost after each population.
    """

    gains: dict[str, float]
    met: bool
    table: str = field(repr=False)
    verdict: str = field(repr=False)
    gains_toml: str = field(repr=False)
    tuned_line: str = field(repr=False)
    constraints: dict[str, float] = field(repr=False)
    cases: _pd.DataFrame = field(repr=False)
    history: _pd.DataFrame = field(repr=False)
    evaluations: int = 0

    def text(self) -> str:
        """``tune.txt`` without its first line (evaluations and wall time)."""
        return f"tuned: {self.tuned_line}\n{self.verdict}\n{self.table}"


def _free(free: Any) -> list[str]:
    """Decision variables: None (the defaults), CLI strings, or ``{NAME: (LO, HI) or None}``."""
    if free is None:
        return []
    if isinstance(free, str):
        return [free]
    if isinstance(free, Mapping):
        out = []
        for name, b in free.items():
            if b is None:
                out.append(str(name))
            elif isinstance(b, Sequence) and len(b) == 2:
                out.append(f"{name}={_number(b[0])}:{_number(b[1])}")
            else:
                raise ValueError(f"free[{name!r}] must be None or (LO, HI), not {b!r}")
        return out
    if isinstance(free, Sequence):
        return [str(f) for f in free]
    raise ValueError("free must be a dict {NAME: (LO, HI) or None} or a list of 'NAME' / "
                     f"'NAME=LO:HI' strings, not {type(free).__name__}")


def tune(scenarios: Sequence[str] | str | None = None, *, payload_range: Any = None,
         payload_points: int = 3, free: Any = None, budget: int = 300, particles: int = 20,
         seed: int = 1, theta_max: float | None = None, max_force: float | None = None,
         margin: float = 0.2, jobs: int | None = None, out: PathArg | None = None,
         **options) -> Tuned:
    """Gains optimized for a scenario set, as ``crane-dobc-fmu tune``: the worst-case
    settling time minimized by a seeded particle swarm (``budget`` evaluations of
    ``particles`` particles) subject to θmax ≤ ``theta_max``, Fmax ≤ ``max_force`` (default:
    the default gains' worst case on the set), Hurwitz margin ≥ ``margin`` and every run
    completing.

    Args:
        scenarios: scenario presets of the set, default G1, G2.1, G2.2.
        payload_range: cross the set with payload masses ``(LO, HI)`` kg (or ``"LO..HI"``),
            ``payload_points`` values, ends included.
        free: decision variables, ``{"kappa": (1, 6), "k1": None}`` or ``["kappa=1:6",
            "k1"]``; default kappa, k1..k4, alpha, rho_d, k_d.
        options: ``exponent_rule``, ``hold``, ``h``, ``t_end``, ``set`` (every run),
            ``controller_fmu``, ``plant_fmu``, ``fmi`` and the other :data:`FMI_OPTIONS`
            (:data:`TUNE_OPTIONS`).
        out: also write the CLI's gains.toml, tune.txt and convergence.png there.

    Returns :class:`Tuned`; warns when no gain set met every constraint (``met`` False).
    """
    bad = sorted(set(options) - set(TUNE_OPTIONS))
    if bad:
        raise ValueError(f"unknown option(s) {', '.join(bad)} of tune; valid: "
                         f"{', '.join(TUNE_OPTIONS)} and its own")
    opts = _options(options)
    if not isinstance(budget, bool) and isinstance(budget, (int, np.integer)) \
            and isinstance(particles, (int, np.integer)) and budget < particles:
        raise ValueError(f"budget {budget} is smaller than one population of {particles} "
                         "particles")
    if isinstance(scenarios, str):
        scenarios = [scenarios]
    opts["scenarios"] = [str(s) for s in scenarios] if scenarios is not None else None
    if payload_range is not None and not isinstance(payload_range, str):
        if not (isinstance(payload_range, Sequence) and len(payload_range) == 2):
            raise ValueError(f"payload_range must be (LO, HI) or 'LO..HI', not {payload_range!r}")
        payload_range = f"{_number(payload_range[0])}..{_number(payload_range[1])}"
    opts.update(payload_range=payload_range, payload_points=_count("payload_points",
                payload_points, 0), free=_free(free), budget=_count("budget", budget, 0),
                particles=_count("particles", particles, 2), seed=_count("seed", seed, 0),
                margin=float(margin), jobs=_jobs(jobs), out=_out(out))
    opts["theta_max"] = None if theta_max is None else float(theta_max)
    opts["max_force"] = None if max_force is None else float(max_force)
    r = _native_call(_native.tune, _with_fmus(opts))
    rows = []
    for label, before, after in r["cases"]:
        for gains, m in (("default", before), ("tuned", after)):
            rows.append({"case": label, "gains": gains,
                         **{k: (np.nan if m is None or m[k] is None else m[k])
                            for k in METRICS}})
    result = Tuned(gains=dict(r["gains"]), met=bool(r["met"]), table=r["table"],
                   verdict=r["verdict"], gains_toml=r["gains_toml"], tuned_line=r["tuned_line"],
                   constraints=dict(r["constraints"]), cases=_pd.DataFrame(rows),
                   history=_pd.DataFrame(r["history"], columns=["evaluations", "best_cost"]),
                   evaluations=int(r["evaluations"]))
    if not result.met:
        warnings.warn("no evaluated gain set met every constraint: relax the limits or widen "
                      "free's bounds (Tuned.verdict says which missed)", stacklevel=2)
    return result


@dataclass
class Softstart:
    """Remark 4's soft start against the distance, as ``crane-dobc-fmu softstart``.

    ``table``: one row per distance: ``p_d``, ``distance``, ``ts_rule`` (the soft start time
    Ts), then every metric of :data:`METRICS` without (``step_<metric>``) and with
    (``soft_<metric>``) soft start. ``markdown``: the text of ``softstart.md``.
    """

    table: _pd.DataFrame
    markdown: str = field(repr=False)
    files: list[Path] = field(repr=False, default_factory=list)


def softstart(pd: Sequence[float] = (5, 10, 15, 20, 30), *, h: float = 1e-3,
              t_end: float = 30.0, jobs: int | None = None, out: PathArg | None = None,
              controller_fmu: PathArg | None = None,
              plant_fmu: PathArg | None = None, **versions: int) -> Softstart:
    """θmax and settling time against the transfer distance ``pd`` (m) with the paper's step
    target and with the soft cart start of the documented rule (G1, published rule), as
    ``crane-dobc-fmu softstart``. With ``out``, writes softstart.md and softstart.png there.
    ``versions``: the FMI version options of :data:`FMI_OPTIONS` (``fmi=3``).
    """
    opts = _fmus_only(controller_fmu, plant_fmu, versions)
    if isinstance(pd, (int, float)):
        pd = [pd]
    opts.update(pd=[float(v) for v in pd], h=float(h), t_end=float(t_end), jobs=_jobs(jobs),
                out=_out(out))
    r = _native_call(_native.softstart, opts)
    rows = []
    for p_d, distance, ts, plain, soft in r["points"]:
        row: dict[str, Any] = {"p_d": p_d, "distance": distance, "ts_rule": ts}
        for prefix, m in (("step", plain), ("soft", soft)):
            row.update({f"{prefix}_{k}": (np.nan if m[k] is None else m[k]) for k in METRICS})
        rows.append(row)
    files = [Path(out) / "softstart.md", Path(out) / "softstart.png"] if out is not None else []
    return Softstart(table=_pd.DataFrame(rows), markdown=r["markdown"], files=files)


@dataclass
class Verification:
    """What ``crane-dobc-fmu verify`` found.

    ``passed``: every signal of every experiment met its stated tolerance and the ε-band.
    ``signals``: one row per experiment and reference signal (``case``, ``signal``, ``unit``,
    ``tolerance``, ``max_error``, ``worst_time``, ``worst_result``, ``worst_reference``,
    ``band_outside`` (fraction of samples outside the band), ``passed``, ``failure``).
    ``results``: per experiment its recorded signals (the ``<case>_out.csv``). ``table``,
    ``markdown``, ``junit``: the printed table, ``summary.md`` and the JUnit XML.
    ``run_failures``: per experiment that stopped early, why.
    """

    passed: bool
    signals: _pd.DataFrame
    results: dict[str, _pd.DataFrame] = field(repr=False)
    table: str = field(repr=False)
    markdown: str = field(repr=False)
    junit: str = field(repr=False)
    run_failures: dict[str, str] = field(default_factory=dict)


def verify(fmu: PathArg, *, interface: str = "cs", experiments: PathArg | None = None,
           set: Mapping[str, Any] | None = None, junit: PathArg | None = None,
           out: PathArg | None = None) -> Verification:
    """Runs the reference experiments of ``fmu`` (its FMI-LS-REF material, or the experiments
    file ``experiments``) through ``interface`` (``"cs"`` or ``"me"``) and judges every reference
    signal by its stated tolerance and the Cross-Check ε-band, as ``crane-dobc-fmu verify``.
    ``set`` overrides parameters after each experiment's parameter set. With ``out``, writes
    ``<case>_out.csv`` and ``summary.md`` there; with ``junit``, the JUnit XML. A failed check
    is ``passed == False``, not an exception; what verify cannot run raises :class:`FmuError`
    (an unreadable file, an FMU that does not load) or ``ValueError`` (bad arguments).
    """
    if interface not in ("cs", "me"):
        raise ValueError(f"interface must be 'cs' or 'me', not {interface!r}")
    opts: dict[str, Any] = {
        "fmu": _out(fmu),
        "interface": interface,
        "experiments": _out(experiments),
        "set": [f"{k}={_number(v)}" for k, v in (set or {}).items()],
        "junit": _out(junit),
    }
    with tempfile.TemporaryDirectory(prefix="crane-dobc-verify-") as scratch:
        opts["out"] = _out(out) if out is not None else scratch
        r = _native_call(_native.verify, opts)
        results = {name: _pd.read_csv(path) for name, path, _ in r["cases"]}
    return Verification(passed=bool(r["passed"]), signals=_pd.DataFrame(r["signals"]),
                        results=results, table=r["table"], markdown=r["markdown"],
                        junit=r["junit"],
                        run_failures={n: f for n, _, f in r["cases"] if f is not None})
