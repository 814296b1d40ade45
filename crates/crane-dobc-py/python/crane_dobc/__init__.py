"""crane_dobc: the crane anti-sway FMUs (CraneController, CranePlant) in closed loop, run by
the native co-simulation master of ``crane-dobc-fmu`` (the same Rust code as the CLI, loading
the packed FMUs through the rust-fmi importer), from Python.

- :func:`simulate` runs one closed loop and returns a :class:`Run` (metrics, signals as a
  pandas DataFrame, resolved parameters).
- :func:`sweep` runs a grid and/or Monte Carlo sweep on local threads or, given a
  ``dask.distributed.Client``, as Dask tasks on its workers, and returns the CLI's runs table
  as a DataFrame.

Options mean what the CLI's options mean (``crane-dobc-fmu simulate --help``). Bad options
raise :class:`ValueError` with the valid names; an FMU that refuses a call raises
:class:`FmuError` with what it logged. The wheel carries the two packed FMUs; pass
``controller_fmu=``/``plant_fmu=`` to run other files.
"""

from __future__ import annotations

import atexit
import math
import os
import warnings
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as _pd

from . import _native

# The loaded FMUs are cached for the process; unloading them at exit deletes their extracted
# archives (one temporary folder per FMU), which a process would otherwise leave behind.
atexit.register(_native.release_fmus)
from ._native import FmuError

__all__ = ["FmuError", "Run", "simulate", "sweep", "report", "default_fmus", "UNITS",
           "METRICS", "SIMULATE_OPTIONS"]

#: Units of the signal columns (also in ``Run.signals.attrs["units"]``).
UNITS: dict[str, str] = {
    "t": "s", "x": "m", "x_dot": "m/s", "theta": "rad", "theta_dot": "rad/s", "F": "N",
    "phi_d_hat": "1/s2", "phi_d": "1/s2", "d": "N", "d_hat": "N",
}

#: Metric names, as in the CLI's runs.csv: tr and tr_strict (s; None if never reached),
#: theta_max_deg and theta_res_deg (deg), e_max (m), F_max (N), phi_err_max (1/s2; None for
#: EDC and PSCDC, which have no observer).
METRICS: tuple[str, ...] = tuple(_native.metric_columns())

#: The run options of :func:`simulate` and :func:`sweep` (the CLI's ``simulate`` options).
SIMULATE_OPTIONS: tuple[str, ...] = (
    "scenario", "law", "exponent_rule", "disturbance", "hold", "pd", "h", "t_end",
    "settle_from", "set", "config", "controller_fmu", "plant_fmu",
)


def default_fmus() -> tuple[Path, Path]:
    """The CraneController.fmu and CranePlant.fmu carried by this package."""
    base = resources.files(__package__) / "fmus"
    c, p = Path(str(base / "CraneController.fmu")), Path(str(base / "CranePlant.fmu"))
    for f in (c, p):
        if not f.is_file():
            raise FmuError(f"{f} is missing from the installed package; reinstall the wheel "
                           "built by scripts/build-python.sh, or pass controller_fmu=/plant_fmu=")
    return c, p


def _number(v: Any) -> str:
    """A value as the CLI's text: round-trip decimal for floats, true/false for booleans."""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return v
    raise ValueError(f"{v!r} is not a number")


def _options(opts: Mapping[str, Any]) -> dict:
    """Checks option names and builds the dict the native layer reads."""
    bad = sorted(set(opts) - set(SIMULATE_OPTIONS))
    if bad:
        raise ValueError(f"unknown option(s) {', '.join(bad)}; valid options: "
                         f"{', '.join(SIMULATE_OPTIONS)}")
    out = {k: v for k, v in opts.items() if v is not None}
    settings = out.pop("set", None) or {}
    if not isinstance(settings, Mapping):
        raise ValueError("set must be a dict {NAME: VALUE}, e.g. {'controller.k1': 1.2, 'm': 20}")
    out["set"] = [f"{k}={_number(v)}" for k, v in settings.items()]
    if "config" in out:
        out["config"] = str(out["config"])
    for key in ("controller_fmu", "plant_fmu"):
        if out.get(key) is not None:
            out[key] = str(Path(out[key]).resolve())
    return out


def _with_fmus(opts: dict) -> dict:
    """Fills in the FMUs of the package where none were given; called in the process that
    runs (a Dask worker uses its own installed copy, not the client's path)."""
    if opts.get("controller_fmu") and opts.get("plant_fmu"):
        return opts
    c, p = default_fmus()
    return {**opts, "controller_fmu": opts.get("controller_fmu") or str(c),
            "plant_fmu": opts.get("plant_fmu") or str(p)}


@dataclass
class Run:
    """One closed-loop run.

    ``metrics``: dict with the CLI's runs.csv names (see :data:`METRICS`).
    ``signals``: DataFrame with columns t, x, x_dot, theta, theta_dot, F, phi_d_hat, phi_d, d,
    d_hat (units in :data:`UNITS` and ``signals.attrs["units"]``), one row per communication
    point; None with ``signals=False``.
    ``params``: every parameter of both FMUs as the run had them (``controller.NAME``,
    ``plant.NAME``: set or at the start value; ``controller.sample_period`` is h), and h,
    t_end, settle_from. ``guids``: the GUIDs of the controller and plant FMUs that ran it.
    ``params_toml``: the same as the CLI's ``NAME.params.toml``, with the GUIDs.
    """

    metrics: dict[str, float | None]
    signals: _pd.DataFrame | None
    params: dict[str, Any]
    steps: int
    target: float
    params_toml: str = field(repr=False, default="")
    guids: tuple[str, str] = field(repr=False, default=("", ""))
    #: time of the native co-simulation loop alone (s), without the Python layer
    loop_seconds: float = field(repr=False, default=0.0)

    def plot(self, path, title: str | None = None) -> list[Path]:
        """Writes the CLI's figures of this run: ``path`` (trolley position, swing angle and
        force against time) and, for DOBC, ``<stem>_observer.png`` (φd, its estimate and the
        error). Returns the files written."""
        if self.signals is None:
            raise ValueError("this run was made with signals=False: nothing to plot")
        path = Path(path)
        law = int(self.params.get("controller.law", 1))
        label = {2: "EDC", 3: "PSCDC"}.get(law, "DOBC")
        observer = path.with_name(path.stem + "_observer.png") if law == 1 else None
        title = title or f"{path.stem}: trolley position, payload swing and control input"
        data = np.ascontiguousarray(self.signals[list(UNITS)].to_numpy(dtype="<f8"))
        _native.plot_run(str(path), title, label, data.tobytes(), self.target,
                         None if observer is None else str(observer),
                         f"{path.stem}: disturbance, estimate and estimation error")
        return [path] + ([observer] if observer else [])

    def write_params(self, path) -> Path:
        """Writes every parameter of both FMUs and their GUIDs as a scenario file that reruns
        this run (``config=`` here, ``--config`` of the CLI, both with ``scenario="none"``)."""
        path = Path(path)
        path.write_text(self.params_toml)
        return path


def simulate(scenario: str | None = "G1", law: int | None = None,
             exponent_rule: int | None = None, hold: int | None = None,
             pd: float | None = None, h: float | None = None, t_end: float | None = None,
             set: Mapping[str, Any] | None = None, controller_fmu=None, plant_fmu=None, *,
             disturbance: int | None = None, settle_from: float | None = None,
             config=None, signals: bool = True) -> Run:
    """One closed-loop run of the FMUs, as ``crane-dobc-fmu simulate`` with the same options.

    ``h`` and ``t_end`` default to the scenario file's, else 1e-3 s and 20 s (None keeps the
    CLI's layering: preset, file, options, ``set``). ``set`` is ``{"controller.k1": 1.2,
    "m": 20}``. Raises ValueError for bad options and FmuError when an FMU refuses a call.
    """
    opts = _options(dict(scenario=scenario, law=law, exponent_rule=exponent_rule, hold=hold,
                         pd=pd, h=h, t_end=t_end, set=set, controller_fmu=controller_fmu,
                         plant_fmu=plant_fmu, disturbance=disturbance,
                         settle_from=settle_from, config=config))
    opts["signals"] = bool(signals)
    r = _native.simulate(_with_fmus(opts))
    for w in r["warnings"]:
        warnings.warn(w, stacklevel=2)
    frame = None
    if signals:
        cols = list(r["columns"])
        data = np.frombuffer(r["signals"], dtype="<f8").reshape(-1, len(cols))
        # no copy: one float64 block over the bytes the native layer filled
        frame = _pd.DataFrame(data, columns=cols, copy=False)
        frame.attrs["units"] = dict(zip(cols, r["units"]))
    return Run(metrics=dict(r["metrics"]), signals=frame, params=dict(r["params"]),
               steps=int(r["steps"]), target=float(r["target"]), params_toml=r["params_toml"],
               guids=tuple(r["guids"]), loop_seconds=float(r["loop_seconds"]))


def _axis_text(name: str, values: Any, kind: str) -> str:
    if isinstance(values, str):
        return f"{name}={values}"
    if kind == "random":
        lo, hi = values
        return f"{name}={_number(lo)}..{_number(hi)}"
    return f"{name}=" + ",".join(_number(v) for v in values)


def _axes(spec: Any, kind: str) -> list[str]:
    """Grid/random axes: a dict {NAME: values}, or CLI strings ("m=1:50:50", "l=0.5..10")."""
    if spec is None:
        return []
    if isinstance(spec, str):
        return [spec]
    if isinstance(spec, Mapping):
        return [_axis_text(k, v, kind) for k, v in spec.items()]
    if isinstance(spec, Sequence):
        return [str(s) for s in spec]
    raise ValueError(f"{kind} must be a dict {{NAME: values}} or a list of CLI axis strings")


def _chunks(n: int, workers: int, chunk: int | None) -> list[list[int]]:
    if chunk is None:
        # Eight chunks per worker thread: the last ones balance the workers, and each chunk is
        # long against the scheduling overhead of one task.
        chunk = max(1, math.ceil(n / (8 * max(1, workers))))
    if int(chunk) < 1:
        raise ValueError(f"chunk must be at least 1, not {chunk}")
    chunk = int(chunk)
    return [list(range(i, min(n, i + chunk))) for i in range(0, n, chunk)]


def _run_chunk(opts: dict, indices: list[int]) -> list[tuple]:
    """A Dask task: runs some runs of a sweep in this process (FMUs loaded once per process)."""
    return _native.run_chunk(_with_fmus(opts), indices)


def _failed_rows(indices: list[int], reason: str, cause: str) -> list[tuple]:
    return [(i, "failed", [None] * len(METRICS), reason, cause) for i in indices]


def sweep(grid=None, random=None, samples: int = 100, seed: int = 1, client=None,
          chunk: int | None = None, *, jobs: int | None = None, progress: bool = False,
          **options) -> _pd.DataFrame:
    """Many runs, as ``crane-dobc-fmu sweep``: the product of the ``grid`` axes, each point
    repeated ``samples`` times with draws of the ``random`` axes from ``seed`` and the run
    index. Returns the CLI's runs.csv as a DataFrame, row for row: ``run``, one column per
    swept name, ``status`` ("ok"/"failed"), the metrics of :data:`METRICS` (NaN where the CLI
    leaves the cell empty) and ``reason`` ("" for ok runs).

    ``grid``: ``{"plant.m": [10, 12, 14], "h": [1e-3, 2e-3]}`` or CLI strings
    (``["m=1:50:50"]``). ``random``: ``{"m": (1, 50)}`` or ``["m=1..50"]``. ``options``: the
    run options of :func:`simulate`.

    ``client=None`` runs the chunks on ``jobs`` local threads (default: one per core); a
    ``dask.distributed.Client`` runs them as Dask tasks on its workers. ``chunk`` runs per
    task (default: eight chunks per worker thread). ``progress=True`` shows Dask's progress
    bar. A run that fails, or a chunk whose worker died more often than the scheduler allows
    (``distributed.scheduler.allowed-failures``), becomes failed rows with the reason; the
    sweep itself does not fail.
    """
    opts = _options(options)
    opts.update(grid=_axes(grid, "grid"), random=_axes(random, "random"),
                samples=int(samples), seed=int(seed))
    if isinstance(samples, bool) or int(samples) < 1:
        raise ValueError(f"samples must be at least 1, not {samples}")
    if opts.get("config") is not None:
        for w in _native.config_warnings(_with_fmus(opts)):
            warnings.warn(w, stacklevel=2)
    columns, plan = _native.plan(_with_fmus(opts))
    grid_columns = columns[:len(opts["grid"])]
    n = len(plan)
    if client is None:
        workers = (os.cpu_count() or 1) if jobs is None else int(jobs)
        if workers < 1:
            raise ValueError(f"jobs must be at least 1, not {jobs}")
        chunks = _chunks(n, workers, chunk)
        rows = _run_local(opts, chunks, workers, progress)
    else:
        workers = sum(client.nthreads().values()) or 1
        chunks = _chunks(n, workers, chunk)
        rows = _run_dask(client, opts, chunks, progress)
    return _frame(columns, plan, rows, grid_columns)


def _run_local(opts, chunks, workers, progress) -> list[tuple]:
    import dask
    tasks = [dask.delayed(_run_chunk, pure=False)(opts, c) for c in chunks]
    if progress:
        from dask.diagnostics import ProgressBar
        with ProgressBar():
            parts = dask.compute(*tasks, scheduler="threads", num_workers=workers)
    else:
        parts = dask.compute(*tasks, scheduler="threads", num_workers=workers)
    return [row for part in parts for row in part]


def _run_dask(client, opts, chunks, progress) -> list[tuple]:
    from distributed import progress as dask_progress
    from distributed import wait
    futures = client.map(_run_chunk, [opts] * len(chunks), chunks, pure=False)
    if progress:
        dask_progress(futures)
    wait(futures)
    rows: list[tuple] = []
    for f, c in zip(futures, chunks):
        if f.status == "finished":
            rows.extend(f.result())
        else:
            exc = f.exception()
            rows.extend(_failed_rows(c, f"{type(exc).__name__}: {exc}", "Dask task"))
    for f in futures:
        f.release()
    return rows


def _frame(columns: list[str], plan: list[list[float]], rows: list[tuple],
           grid_columns: list[str]) -> _pd.DataFrame:
    by_run = {}
    for run, status, metrics, reason, cause in rows:
        if run in by_run:
            raise RuntimeError(f"run {run} came back twice")
        by_run[run] = (status, metrics, reason, cause)
    missing = [i for i in range(len(plan)) if i not in by_run]
    if missing:
        raise RuntimeError(f"runs {missing[:10]} did not come back")
    data: dict[str, Any] = {"run": np.arange(len(plan), dtype=np.int64)}
    values = np.asarray(plan, dtype=np.float64).reshape(len(plan), len(columns))
    for j, c in enumerate(columns):
        data[c] = values[:, j]
    data["status"] = [by_run[i][0] for i in range(len(plan))]
    m = np.array([[np.nan if v is None else v for v in by_run[i][1]] for i in range(len(plan))],
                 dtype=np.float64).reshape(len(plan), len(METRICS))
    for j, c in enumerate(METRICS):
        data[c] = m[:, j]
    data["reason"] = [by_run[i][2] or "" for i in range(len(plan))]
    frame = _pd.DataFrame(data)
    # what report() needs beyond the CLI's columns
    frame.attrs["grid"] = list(grid_columns)
    frame.attrs["random"] = [c for c in columns if c not in grid_columns]
    frame.attrs["cause"] = {i: by_run[i][3] for i in range(len(plan)) if by_run[i][3]}
    return frame


def report(runs: _pd.DataFrame, out=None, *, theta_res_max: float = 0.5, e_max: float = 0.05,
           figures: bool = True) -> str:
    """The CLI's sweep report for a :func:`sweep` result: returns the summary text (percentiles
    of every metric, how many runs meet the limits, the worst run per metric with the options
    that rerun it, failures by cause) and, with ``out``, writes ``summary.txt`` and the figures
    there: ``heatmap_<metric>.png`` for a 2-D grid (limits drawn as a contour), else
    ``hist_<metric>.png`` (histogram and scatter against every axis). Same code as the CLI.
    """
    grid = list(runs.attrs.get("grid", []))
    random = list(runs.attrs.get("random", []))
    cause = runs.attrs.get("cause", {})
    if not grid and not random:
        raise ValueError("report() needs the DataFrame returned by crane_dobc.sweep (its attrs "
                         "name the swept columns)")
    axes = [(c, c in grid, [float(v) for v in runs[c]]) for c in grid + random]
    metrics = [[None if (v is None or v != v) else float(v) for v in runs[m]] for m in METRICS]
    failure = [None if st == "ok" else (cause.get(int(r), "run"), str(reason))
               for r, st, reason in zip(runs["run"], runs["status"], runs["reason"])]
    text, _files = _native.report(None if out is None else str(out),
                                  [int(r) for r in runs["run"]], axes, metrics, failure,
                                  float(theta_res_max), float(e_max), bool(figures))
    return text
