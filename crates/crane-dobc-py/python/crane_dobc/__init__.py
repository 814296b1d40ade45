"""crane_dobc: the crane anti-sway FMUs (CraneController, CranePlant) in closed loop, run by
the native co-simulation master of ``crane-dobc-fmu`` (the same Rust code as the CLI, loading
the packed FMUs through the rust-fmi importer), from Python.

- :func:`simulate` runs one closed loop and returns a :class:`Run` (metrics, signals as a
  pandas DataFrame, resolved parameters).
- :func:`sweep` runs a grid and/or Monte Carlo sweep on local threads or, given a
  ``dask.distributed.Client``, as Dask tasks on its workers, and returns the CLI's runs table
  as a DataFrame.
- :func:`verify` runs an FMU's reference experiments and judges each signal, as
  ``crane-dobc-fmu verify``.
- :func:`paper`, :func:`envelope`, :func:`tune` and :func:`softstart` are the CLI's commands
  of those names (the same library code): they return the command's tables as DataFrames and
  texts, the tuned gains as a dict, equal to the CLI's files, and write those files given
  ``out``.

Options mean what the CLI's options mean (``crane-dobc-fmu simulate --help``). Bad options
raise :class:`ValueError` with the valid names; a parameter value the FMU refuses when the
run is set up raises :class:`ParameterError` (a ``ValueError`` and an ``FmuError``); a run
that an FMU stops half-way raises :class:`FmuError` with the call, the time, what the FMU
logged and the signals up to the last accepted communication point. The wheel carries the two
packed FMUs; pass ``controller_fmu=``/``plant_fmu=`` to run other files.
"""

from __future__ import annotations

import atexit
import difflib
import inspect
import json
import math
import os
import re
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata, resources
from pathlib import Path
from typing import Any, Union

import numpy as np
import pandas as _pd

from . import _native
from ._native import FmuError

# The loaded FMUs are cached for the process; unloading them at exit deletes their extracted
# archives (one temporary folder per FMU), which a process would otherwise leave behind.
atexit.register(_native.release_fmus)

try:
    #: The package version (the crate's, which maturin gives the wheel).
    __version__: str = metadata.version("crane_dobc")
except metadata.PackageNotFoundError:  # imported from a source tree, not installed
    __version__ = "0+unknown"

__all__ = ["FmuError", "ParameterError", "SweepStopped", "Run", "simulate", "sweep", "report",
           "SweepTask", "sweep_tasks",
           "read_runs", "default_fmus", "FMI_OPTIONS", "UNITS", "METRICS", "SIMULATE_OPTIONS", "RUN_OPTIONS",
           "__version__",
           "paper", "envelope", "tune", "softstart", "Paper", "Envelope", "Tuned", "Softstart",
           "TUNE_OPTIONS", "verify", "Verification"]

#: A path argument: a string or any ``os.PathLike`` (``pathlib.Path``).
PathArg = Union[str, "os.PathLike[str]"]


class ParameterError(FmuError, ValueError):
    """An FMU refused a parameter value while the run was set up (setting it, or at
    fmi2ExitInitializationMode where the FMU checks its parameters), e.g. ``law=7``,
    ``set={"k1": -1}`` or a NaN: a bad option, so a :class:`ValueError`, and an
    :class:`FmuError` with ``call``, ``side``, ``time`` (None), ``messages`` (what the FMU
    logged, naming the parameter and its valid range)."""


class SweepStopped(RuntimeError):
    """A :func:`sweep` whose ``progress`` callback returned False: ``done`` of ``total`` runs
    had finished (the runs in flight finish before it is raised)."""

    def __init__(self, done: int, total: int):
        super().__init__(f"the sweep was stopped by its progress callback after {done} of "
                         f"{total} runs")
        self.done, self.total = done, total


#: The run options, declared once in the Rust library (``crane_dobc_fmu::options``): one dict
#: each with ``name`` (the keyword argument), ``aliases`` (historical spellings such as
#: ``hold``, ``pd``, accepted as well), ``kind`` (int, float, str), ``unit``, ``default``,
#: ``help``, ``example`` and the CLI's ``flags``. :func:`simulate` and :func:`sweep` take each
#: as a keyword argument, as the CLI takes its flags and a scenario file its keys.
RUN_OPTIONS: tuple[dict, ...] = tuple(_native.run_options())
_OPTION_OF = {spelling: o["name"] for o in RUN_OPTIONS for spelling in (o["name"], *o["aliases"])}

# The CLI's flags in the native layer's messages, and the keyword arguments they are here:
# every run option's flags (from RUN_OPTIONS) and the other arguments of the commands.
_FLAGS = {
    "--controller-fmu": "controller_fmu=", "--plant-fmu": "plant_fmu=", "--grid": "grid",
    "--random": "random", "--samples": "samples", "--set": "set", "--scenario": "scenario",
    "--config": "config", "--seed": "seed",
    **{flag: o["name"] for o in RUN_OPTIONS for flag in o["flags"]},
}
_FLAG_RE = re.compile(r"(?<![\w-])(" + "|".join(sorted(map(re.escape, _FLAGS), key=len,
                                                      reverse=True)) + r")(?![\w-])")


def _pythonic(message: str) -> str:
    """A native message with the CLI's flags named as this package's keyword arguments."""
    return _FLAG_RE.sub(lambda m: _FLAGS[m.group(1)], message)


def _native_call(fn, *args):
    """Calls the native layer; its ValueError and FmuError messages name keyword arguments,
    not the CLI's flags."""
    try:
        return fn(*args)
    except FmuError as e:
        e.args = tuple(_pythonic(a) if isinstance(a, str) else a for a in e.args)
        raise
    except ValueError as e:
        raise ValueError(_pythonic(str(e))) from None

#: Units of the signal columns (also in ``Run.signals.attrs["units"]``).
UNITS: dict[str, str] = {
    "t": "s", "x": "m", "x_dot": "m/s", "theta": "rad", "theta_dot": "rad/s", "F": "N",
    "phi_d_hat": "1/s2", "phi_d": "1/s2", "d": "N", "d_hat": "N",
}

#: Metric names, as in the CLI's runs.csv, each relative to the move from x0 to p_d in either
#: direction: tr (s; first time with |x - p_d| < 2 cm, 0 for a move shorter than that band) and
#: tr_strict (s; first time x reaches or passes p_d in the direction of the move), both None if
#: never reached; theta_max_deg and theta_res_deg (deg), e_max (m), F_max (N), phi_err_max
#: (1/s2; None for EDC and PSCDC, which have no observer); ts (s; the settling time `tune`
#: minimizes: from when on |x - p_d| < 2 cm and |theta| < 0.5 deg hold to the end; None if
#: not settled at the end).
METRICS: tuple[str, ...] = tuple(_native.metric_columns())

#: The keyword arguments of :func:`simulate` and :func:`sweep` that describe the run (the CLI's
#: ``simulate`` options): the preset, every run option of :data:`RUN_OPTIONS` by its canonical
#: name (its aliases are accepted too), the assignments, the scenario file and the FMU files.
SIMULATE_OPTIONS: tuple[str, ...] = (
    "scenario", *(o["name"] for o in RUN_OPTIONS), "set", "config", "controller_fmu",
    "plant_fmu",
)


#: The run options that choose the FMI version of the FMUs (``fmi``, and ``controller_fmi`` /
#: ``plant_fmi`` for a mixed loop), from :data:`RUN_OPTIONS`; :func:`paper`, :func:`softstart`
#: and :func:`tune` take these of the run options too.
FMI_OPTIONS: tuple[str, ...] = tuple(o["name"] for o in RUN_OPTIONS if o["selects_fmi"])


def _packaged(fmi: int) -> tuple[Path, Path]:
    """Where this package keeps its FMUs of FMI version ``fmi`` (the 3.0 ones in fmus/fmi3)."""
    base = resources.files(__package__) / "fmus"
    if fmi == 3:
        base = base / "fmi3"
    return Path(str(base / "CraneController.fmu")), Path(str(base / "CranePlant.fmu"))


def default_fmus(fmi: int = 2) -> tuple[Path, Path]:
    """The CraneController.fmu and CranePlant.fmu carried by this package: the FMI 2.0 ones,
    or with ``fmi=3`` the FMI 3.0 ones (the same model)."""
    if fmi not in (2, 3):
        raise ValueError(f"fmi must be 2 or 3, not {fmi!r}")
    c, p = _packaged(fmi)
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
    bad = sorted(set(opts) - set(SIMULATE_OPTIONS) - set(_OPTION_OF))
    if bad:
        near = [m for b in bad for m in difflib.get_close_matches(b, [*SIMULATE_OPTIONS,
                                                                      *_OPTION_OF], n=1)]
        hint = f" (did you mean {', '.join(near)}?)" if near else ""
        old = ", ".join(f"{a} for {o['name']}" for o in RUN_OPTIONS for a in o["aliases"])
        raise ValueError(f"unknown option(s) {', '.join(bad)}{hint}; valid options: "
                         f"{', '.join(SIMULATE_OPTIONS)} (old spellings: {old})")
    out = {k: v for k, v in opts.items() if v is not None}
    settings = out.pop("set", None) or {}
    if not isinstance(settings, Mapping):
        raise ValueError("set must be a dict {NAME: VALUE}, e.g. {'controller.k1': 1.2, 'm': 20}")
    out["set"] = [f"{k}={_number(v)}" for k, v in settings.items()]
    for key in ("config", "controller_fmu", "plant_fmu"):
        if out.get(key) is not None:
            if not isinstance(out[key], (str, os.PathLike)):
                raise TypeError(f"{key} must be a path (str or os.PathLike), not "
                                f"{type(out[key]).__name__}")
            out[key] = os.fspath(out[key])
    for key in ("controller_fmu", "plant_fmu"):
        if out.get(key) is not None:
            out[key] = str(Path(out[key]).resolve())
    return out


def _with_fmus(opts: dict) -> dict:
    """Adds where the package's FMUs of each version are, for the FMUs not given (the native
    layer picks those of the version the run asks for, which a scenario file may give);
    called in the process that runs (a Dask worker uses its own installed copy, not the
    client's path)."""
    return {**opts, "packaged": {str(v): tuple(str(f) for f in _packaged(v)) for v in (2, 3)}}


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


def _signals_frame(raw: bytes, columns: Sequence[str], units: Sequence[str]) -> _pd.DataFrame:
    cols = list(columns)
    data = np.frombuffer(raw, dtype="<f8").reshape(-1, len(cols))
    # no copy: one float64 block over the bytes the native layer filled
    frame = _pd.DataFrame(data, columns=cols, copy=False)
    frame.attrs["units"] = dict(zip(cols, units))
    return frame


def _run_failed(e: FmuError) -> FmuError:
    """The native FmuError of a failed run with its attributes completed: ``signals`` (the
    partial DataFrame, or None) and, for a parameter refused at set-up, a ParameterError."""
    raw = getattr(e, "_signals", None)
    signals = None if raw is None else _signals_frame(raw, e._columns, e._units)
    message = _pythonic(str(e))
    refused = getattr(e, "stage", None) in ("setup", "initialization")
    err = ParameterError(message) if refused else FmuError(message)
    for name in ("call", "side", "time", "stage", "status", "messages"):
        setattr(err, name, getattr(e, name, None))
    err.signals = signals
    return err


def simulate(scenario: str | None = "G1", *, set: Mapping[str, Any] | None = None,
             config: PathArg | None = None, controller_fmu: PathArg | None = None,
             plant_fmu: PathArg | None = None, signals: bool = True, **options: Any) -> Run:
    """One closed-loop run of the FMUs, as ``crane-dobc-fmu simulate`` with the same options
    (the same Rust master: the same doubles as the CLI's CSV).

    Later sources win: the ``scenario`` preset, then the ``config`` file, then the options,
    then ``set``. None keeps the value of the earlier source (in the end the FMU's start value).

    Args:
        scenario: paper scenario preset ``"G1"``, ``"G2.1"``, ``"G2.2"`` (payload mass on
            both FMUs, target, disturbance profile) or ``"none"``; None takes the config
            file's, else G1.
{run_options}
        set: any parameter or input by name, ``{"controller.k1": 1.2, "plant.m": 20,
            "l": 3}`` (no prefix: every FMU that has it).
        config: scenario file (TOML or JSON, by extension), as the CLI's ``--config``.
        controller_fmu: CraneController.fmu to load (str or os.PathLike); default the one
            this package carries.
        plant_fmu: CranePlant.fmu to load; default the one this package carries.
        signals: keep the trajectory as ``Run.signals`` (False: metrics only, no memory for
            the rows).

    Returns:
        :class:`Run`: ``metrics`` (the names of :data:`METRICS`), ``signals`` (DataFrame, one
        row per communication point, columns of :data:`UNITS`), ``params`` (resolved values),
        ``steps``, ``target``.

    Raises:
        ValueError: a bad option (unknown name, scenario, variable, a grid that does not fit,
            signals that would not fit in memory), with the valid names.
        ParameterError: a ``ValueError`` (and ``FmuError``): the FMU refused a parameter
            value when the run was set up (``law=7``, ``set={"k1": -1}``, NaN).
        FmuError: an FMU stopped the run half-way (or could not be loaded); ``e.call``,
            ``e.side``, ``e.time`` (communication point of the refused step), ``e.messages``
            (what the FMUs logged) and ``e.signals`` (the rows up to the last accepted
            communication point, as the CLI's partial CSV; None with ``signals=False``).

    Example:
        >>> run = crane_dobc.simulate(scenario="G1", exponent_rule=2, hold=1)
        >>> round(run.metrics["theta_res_deg"], 2), round(run.metrics["e_max"], 3)
        (0.38, 0.036)
        >>> run.signals[["t", "x", "theta"]].iloc[-1]["t"]
        20.0
    """
    opts = _options(dict(scenario=scenario, set=set, config=config,
                         controller_fmu=controller_fmu, plant_fmu=plant_fmu, **options))
    opts["signals"] = bool(signals)
    try:
        r = _native_call(_native.simulate, _with_fmus(opts))
    except FmuError as e:
        if getattr(e, "stage", None) is None:  # loading the FMUs, not a run
            raise
        raise _run_failed(e) from None
    for w in r["warnings"]:
        warnings.warn(w, stacklevel=2)
    frame = _signals_frame(r["signals"], r["columns"], r["units"]) if signals else None
    return Run(metrics=dict(r["metrics"]), signals=frame, params=dict(r["params"]),
               steps=int(r["steps"]), target=float(r["target"]), params_toml=r["params_toml"],
               guids=tuple(r["guids"]), loop_seconds=float(r["loop_seconds"]))


_KINDS = {"int": int, "float": float, "str": str}


def _option_doc(o: dict) -> str:
    """One run option's line of the Args section, from :data:`RUN_OPTIONS`."""
    old = "".join(f"; also ``{a}=``" for a in o["aliases"])
    return f"        {o['name']}: {o['help']} [default: {o['default']}]{old}."


def _declare_options(fn: Callable) -> None:
    """Gives ``fn`` (``**options``) the run options of :data:`RUN_OPTIONS` as keyword-only
    parameters in its signature, type hints and docstring (``help()``, IDEs)."""
    sig = inspect.signature(fn)
    params = [p for p in sig.parameters.values() if p.kind is not p.VAR_KEYWORD]
    at = next(i for i, p in enumerate(params) if p.kind is p.KEYWORD_ONLY)
    declared = [inspect.Parameter(o["name"], inspect.Parameter.KEYWORD_ONLY, default=None,
                                  annotation=f"{_KINDS[o['kind']].__name__} | None")
                for o in RUN_OPTIONS]
    fn.__signature__ = sig.replace(parameters=params[:at] + declared + params[at:])
    fn.__annotations__ = {**{o["name"]: _KINDS[o["kind"]] | None for o in RUN_OPTIONS},
                          **fn.__annotations__}
    fn.__annotations__.pop("options", None)
    fn.__doc__ = fn.__doc__.replace("{run_options}", "\n".join(map(_option_doc, RUN_OPTIONS)))


_declare_options(simulate)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def _axis_text(name: str, values: Any, kind: str) -> str:
    if isinstance(values, str):
        return f"{name}={values}"
    if kind == "random":
        form = (f"random={{{name!r}: (LO, HI)}}, two numbers with LO <= HI (e.g. "
                f"random={{{name!r}: (10, 14)}}), or the CLI string '{name}=LO..HI'")
        if not isinstance(values, Sequence) or len(values) != 2:
            raise ValueError(f"random axis `{name}`: expected {form}, not {values!r}")
        lo, hi = values
        if not (_is_number(lo) and _is_number(hi)):
            raise ValueError(f"random axis `{name}`: expected {form}, not {values!r}")
        return f"{name}={_number(lo)}..{_number(hi)}"
    form = (f"grid={{{name!r}: [V1, V2, ...]}}, a non-empty list of numbers (e.g. "
            f"grid={{{name!r}: [10, 12, 14]}}), or a string 'START:STOP:COUNT' "
            f"(e.g. grid={{{name!r}: '1:50:50'}})")
    if isinstance(values, (Mapping, set)) or not isinstance(values, (Sequence, np.ndarray)):
        raise ValueError(f"grid axis `{name}`: expected {form}, not {values!r}")
    if len(values) == 0:
        raise ValueError(f"grid axis `{name}` has no values: expected {form}")
    bad = [v for v in values if not _is_number(v)]
    if bad:
        raise ValueError(f"grid axis `{name}`: {bad[0]!r} is not a number; expected {form}")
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
    example = "{'m': [10, 12, 14]}" if kind == "grid" else "{'m': (10, 14)}"
    raise ValueError(f"{kind} must be a dict {{NAME: values}} (e.g. {kind}={example}) or a "
                     f"list of CLI axis strings, not {type(spec).__name__}")


#: Largest default chunk (runs per task): the first progress comes after at most this many
#: runs per worker, and a stopped sweep waits for at most this many.
MAX_CHUNK = 256


def _chunks(n: int, workers: int, chunk: int | None) -> list[range]:
    if chunk is None:
        # Eight chunks per worker thread: the last ones balance the workers, and each chunk is
        # long against the scheduling overhead of one task; at most MAX_CHUNK runs.
        chunk = min(MAX_CHUNK, max(1, math.ceil(n / (8 * max(1, workers)))))
    if isinstance(chunk, bool) or int(chunk) < 1:
        raise ValueError(f"chunk must be at least 1, not {chunk}")
    chunk = int(chunk)
    return [range(i, min(n, i + chunk)) for i in range(0, n, chunk)]


def _run_chunk(opts: dict, runs: range) -> tuple:
    """A Dask task: runs some runs of a sweep in this process (FMUs loaded once per process);
    returns (ok bytes, metrics bytes, failures) of ``_native.run_chunk``."""
    return _native.run_chunk(_with_fmus(opts), runs.start, runs.stop)


class SweepTask:
    """One task of a sweep, as :func:`sweep` schedules it: the runs ``runs`` (a range of run
    indices) of the sweep that :func:`sweep_tasks` planned. Calling it runs them in the
    calling process (the FMUs are loaded once per process) and returns how many of them
    succeeded; the rows themselves are not collected (:func:`sweep` assembles them into its
    DataFrame). A task pickles, so it can be sent to a Dask worker or another executor: for
    timing a sweep's tasks, e.g. the scheduling overhead per task against their run time."""

    def __init__(self, opts: dict, runs: range):
        self._opts = opts
        #: The run indices of this task (rows ``runs.start`` to ``runs.stop - 1``).
        self.runs = runs

    def __call__(self) -> int:
        ok, _, _ = _run_chunk(self._opts, self.runs)
        return int(np.count_nonzero(np.frombuffer(ok, dtype=np.uint8)))

    def __repr__(self) -> str:
        return f"SweepTask(runs={self.runs.start}..{self.runs.stop - 1})"


def _sweep_options(grid, random, samples, seed, options) -> dict:
    """The options of a sweep for the native layer: the checked run options with the axes,
    samples and seed."""
    opts = _options(options)
    opts.update(grid=_axes(grid, "grid"), random=_axes(random, "random"))
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)):
        raise ValueError(f"samples must be a whole number (Monte Carlo draws per grid point), "
                         f"not {samples!r}")
    if samples < 1:
        raise ValueError(f"samples must be at least 1, not {samples}")
    opts.update(samples=int(samples), seed=int(seed))
    return opts


def sweep_tasks(grid=None, random=None, samples: int = 100, seed: int = 1, *,
                workers: int = 1, chunk: int | None = None, **options) -> list[SweepTask]:
    """The tasks :func:`sweep` would run for the same arguments on ``workers`` worker threads
    (``chunk`` runs per task; by default eight tasks per worker, at most :data:`MAX_CHUNK`
    runs each), in run order, as :class:`SweepTask` objects. Nothing runs until a task is
    called. ``grid``, ``random``, ``samples``, ``seed`` and ``options`` as in :func:`sweep`."""
    if isinstance(workers, bool) or int(workers) < 1:
        raise ValueError(f"workers must be at least 1, not {workers}")
    opts = _sweep_options(grid, random, samples, seed, options)
    n = _native_call(_native.plan, _with_fmus(opts))[3]
    return [SweepTask(opts, c) for c in _chunks(n, int(workers), chunk)]


class _Table:
    """The runs table filled chunk by chunk into preallocated arrays (no per-run objects)."""

    def __init__(self, opts: dict, columns: list[str], integer: list[bool], n: int):
        self.opts, self.columns, self.integer, self.n = opts, columns, integer, n
        self.values = np.empty((n, len(columns)), dtype=np.float64)
        self.metrics = np.full((n, len(METRICS)), np.nan, dtype=np.float64)
        self.ok = np.zeros(n, dtype=bool)
        self.done = np.zeros(n, dtype=bool)
        self.reasons: dict[int, str] = {}
        self.causes: dict[int, str] = {}

    def add(self, runs: range, result: tuple) -> None:
        ok, metrics, failures = result
        if self.done[runs.start:runs.stop].any():
            raise RuntimeError(f"runs {runs.start}..{runs.stop} came back twice")
        raw = _native.points(_with_fmus(self.opts), runs.start, runs.stop)
        self.values[runs.start:runs.stop] = np.frombuffer(raw, dtype="<f8").reshape(
            len(runs), len(self.columns))
        self.ok[runs.start:runs.stop] = np.frombuffer(ok, dtype=np.uint8).astype(bool)
        self.metrics[runs.start:runs.stop] = np.frombuffer(metrics, dtype="<f8").reshape(
            len(runs), len(METRICS))
        for i, reason, cause in failures:
            self.reasons[i], self.causes[i] = reason, cause
        self.done[runs.start:runs.stop] = True

    def fail(self, runs: range, reason: str, cause: str) -> None:
        """A chunk that never came back: its runs are failed rows with `reason`."""
        empty = bytes(len(runs)), np.full(len(runs) * len(METRICS), np.nan).tobytes()
        self.add(runs, (*empty, [(i, reason, cause) for i in runs]))

    def frame(self, grid_columns: list[str]) -> _pd.DataFrame:
        missing = np.flatnonzero(~self.done)
        if len(missing):
            raise RuntimeError(f"runs {list(missing[:10])} did not come back")
        data: dict[str, Any] = {"run": np.arange(self.n, dtype=np.int64)}
        for j, c in enumerate(self.columns):
            # Integer variables' axes as int64, as the CLI writes them
            data[c] = self.values[:, j].astype(np.int64) if self.integer[j] else self.values[:, j]
        status = np.array(["failed", "ok"], dtype=object)
        data["status"] = status[self.ok.astype(np.intp)]
        for j, c in enumerate(METRICS):
            data[c] = self.metrics[:, j]
        reason = np.full(self.n, "", dtype=object)
        for i, r in self.reasons.items():
            reason[i] = r
        data["reason"] = reason
        frame = _pd.DataFrame(data)
        # what report() needs beyond the CLI's columns
        frame.attrs["grid"] = list(grid_columns)
        frame.attrs["random"] = [c for c in self.columns if c not in grid_columns]
        frame.attrs["cause"] = dict(self.causes)
        return frame


def _frame_bytes(n: int, columns: int) -> int:
    """Bytes of memory the sweep's DataFrame takes while it is built: the arrays it is filled
    into (values, metrics, flags and the object columns' pointers) and the DataFrame's own
    copy of them, without the text of failed runs' reasons."""
    per_run = 8 * columns + 8 * len(METRICS) + 2 + 8 * 3  # values, metrics, flags, run/status/reason
    return 2 * n * per_run


def _check_size(n: int, columns: int) -> None:
    need = _frame_bytes(n, columns)
    avail = _native.memory_available()
    if avail is not None and need > avail // 2:
        raise ValueError(
            f"the sweep has {n} runs: its DataFrame needs {need / 1e9:.1f} GB ({need} bytes) of "
            f"memory, more than half of the {avail / 1e9:.1f} GB available (MemAvailable "
            f"{avail} bytes): use fewer grid values or samples=, or split the sweep")


def sweep(grid=None, random=None, samples: int = 100, seed: int = 1, client=None,
          chunk: int | None = None, *, jobs: int | None = None,
          progress: bool | Callable[[int, int], Any] = False, **options) -> _pd.DataFrame:
    """Many runs, as ``crane-dobc-fmu sweep``: the product of the ``grid`` axes, each point
    repeated ``samples`` times with draws of the ``random`` axes from ``seed`` and the run
    index. Returns the CLI's runs.csv as a DataFrame, row for row: ``run``, one column per
    swept name (int64 for Integer variables), ``status`` ("ok"/"failed"), the metrics of
    :data:`METRICS` (NaN where the CLI leaves the cell empty) and ``reason`` ("" for ok runs).

    ``grid``: ``{"plant.m": [10, 12, 14], "h": [1e-3, 2e-3]}``, ``{"m": "1:50:50"}`` or CLI
    strings (``["m=1:50:50"]``). ``random``: ``{"m": (1, 50)}`` or ``["m=1..50"]``.
    ``options``: the run options of :func:`simulate` (:data:`SIMULATE_OPTIONS`, the aliases of
    :data:`RUN_OPTIONS` too).

    The runs are enumerated lazily (run index -> values), never listed; before anything runs,
    a sweep whose DataFrame would take more than half of the available memory raises
    ValueError naming the run count and the bytes needed and available.

    ``client=None`` runs the chunks on ``jobs`` local threads (default: one per core); a
    ``dask.distributed.Client`` runs them as Dask tasks on its workers. ``chunk`` runs per
    task (default: eight chunks per worker thread, at most :data:`MAX_CHUNK` runs).
    ``progress=True`` shows Dask's progress bar; a callable ``progress(done, total)`` is called
    in the calling thread after each chunk with the runs finished so far, and returning False
    stops the sweep: the chunks in flight finish, the others are cancelled, and
    :class:`SweepStopped` is raised. A run that fails, or a chunk whose worker died more
    often than the scheduler allows (``distributed.scheduler.allowed-failures``), becomes
    failed rows with the reason; the sweep itself does not fail.
    """
    opts = _sweep_options(grid, random, samples, seed, options)
    if opts.get("config") is not None:
        for w in _native_call(_native.config_warnings, _with_fmus(opts)):
            warnings.warn(w, stacklevel=2)
    columns, n_grid, integer, n = _native_call(_native.plan, _with_fmus(opts))
    _check_size(n, len(columns))
    grid_columns = columns[:n_grid]
    table = _Table(opts, list(columns), list(integer), n)
    if client is None:
        workers = (os.cpu_count() or 1) if jobs is None else int(jobs)
        if workers < 1:
            raise ValueError(f"jobs must be at least 1, not {jobs}")
        chunks = _chunks(n, workers, chunk)
        if progress is True:
            _run_dask_threads(opts, chunks, workers, table)
        else:
            _run_local(opts, chunks, workers, progress or None, table)
    else:
        workers = sum(client.nthreads().values()) or 1
        chunks = _chunks(n, workers, chunk)
        _run_dask(client, opts, chunks, progress, table)
    return table.frame(grid_columns)


def _run_dask_threads(opts, chunks, workers, table: _Table) -> None:
    """Local threads under Dask's scheduler, with ``dask.diagnostics.ProgressBar``."""
    import dask
    from dask.diagnostics import ProgressBar
    tasks = [dask.delayed(_run_chunk, pure=False)(opts, c) for c in chunks]
    with ProgressBar():
        parts = dask.compute(*tasks, scheduler="threads", num_workers=workers)
    for c, part in zip(chunks, parts):
        table.add(c, part)


def _run_local(opts, chunks, workers, progress, table: _Table) -> None:
    """Local threads (the native runs release the GIL), two chunks in flight per thread, so a
    stopped sweep waits for little and the chunks' results are taken as they come."""
    from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
    total, done = table.n, 0
    queue = iter(chunks)
    pending: dict = {}
    with ThreadPoolExecutor(max_workers=workers) as pool:
        def submit() -> None:
            c = next(queue, None)
            if c is not None:
                pending[pool.submit(_run_chunk, opts, c)] = c
        for _ in range(2 * workers):
            submit()
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                c = pending.pop(f)
                table.add(c, f.result())
                done += len(c)
                submit()
            if progress is not None and progress(done, total) is False:
                for f in pending:
                    f.cancel()
                raise SweepStopped(done, total)


def _run_dask(client, opts, chunks, progress, table: _Table) -> None:
    from distributed import as_completed
    from distributed import progress as dask_progress
    futures = client.map(_run_chunk, [opts] * len(chunks), chunks, pure=False)
    by_key = {f.key: c for f, c in zip(futures, chunks)}
    if progress is True:
        dask_progress(futures)
    total, done = table.n, 0
    try:
        for f in as_completed(futures):
            c = by_key[f.key]
            if f.status == "finished":
                table.add(c, f.result())
            else:
                exc = f.exception()
                table.fail(c, f"{type(exc).__name__}: {exc}", "Dask task")
            done += len(c)
            f.release()
            if callable(progress) and progress(done, total) is False:
                client.cancel([g for g in futures if not g.done()])
                raise SweepStopped(done, total)
    finally:
        for f in futures:
            f.release()


def _axes_of(runs: _pd.DataFrame, axes: Any) -> tuple[list[str], list[str], dict]:
    """(grid columns, random columns, failure cause by run) of a runs table: from ``axes``
    (a dict, a list of grid columns, or the path of a sweep's folder or its
    ``runs.axes.json``), else from the attrs :func:`sweep` and :func:`read_runs` set."""
    if axes is None:
        grid = list(runs.attrs.get("grid", []))
        random = list(runs.attrs.get("random", []))
        if not grid and not random:
            raise ValueError(
                "report() needs to know the swept columns: pass the DataFrame returned by "
                "crane_dobc.sweep or crane_dobc.read_runs, or axes= (the CLI sweep's output "
                "folder or its runs.axes.json, or {'grid': [...], 'random': [...]})")
        return grid, random, dict(runs.attrs.get("cause", {}))
    if isinstance(axes, (str, os.PathLike)):
        side = _read_axes(axes)
        grid = [a["name"] for a in side["axes"] if a["kind"] == "grid"]
        random = [a["name"] for a in side["axes"] if a["kind"] == "random"]
        cause = {int(r): c for c, ids in side.get("failure_causes", {}).items() for r in ids}
        return grid, random, cause
    if isinstance(axes, Mapping):
        unknown = set(axes) - {"grid", "random"}
        if unknown:
            raise ValueError(f"axes: unknown key(s) {sorted(unknown)}; expected "
                             "{'grid': [...], 'random': [...]}")
        return list(axes.get("grid", [])), list(axes.get("random", [])), {}
    if isinstance(axes, Sequence):
        return [str(a) for a in axes], [], {}
    raise TypeError("axes must be a path (a CLI sweep's folder or its runs.axes.json), a dict "
                    f"{{'grid': [...], 'random': [...]}} or a list of grid columns, not "
                    f"{type(axes).__name__}")


_AXES_FILE = "runs.axes.json"


def _read_axes(path: PathArg) -> dict:
    path = Path(path)
    if path.is_dir():
        path = path / _AXES_FILE
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"{path} does not exist: axes= takes the output folder of "
                         f"crane-dobc-fmu sweep (which writes {_AXES_FILE} beside runs.csv) "
                         "or that file") from None


def read_runs(path: PathArg) -> _pd.DataFrame:
    """The runs table a CLI ``sweep`` wrote, as :func:`sweep` returns it: ``path`` is the
    sweep's output folder (or its runs.csv); the axes sidecar ``runs.axes.json`` beside it
    gives the swept columns (int64 for Integer variables) and the failure causes, so
    :func:`report` takes the result as it is."""
    path = Path(path)
    folder = path if path.is_dir() else path.parent
    csv = folder / "runs.csv" if path.is_dir() else path
    side = _read_axes(folder)
    frame = _pd.read_csv(csv, keep_default_na=False,
                         na_values={c: [""] for c in METRICS},
                         dtype={"status": str, "reason": str})
    for a in side["axes"]:
        frame[a["name"]] = frame[a["name"]].astype(
            np.int64 if a["type"] == "Integer" else np.float64)
    frame.attrs["grid"] = [a["name"] for a in side["axes"] if a["kind"] == "grid"]
    frame.attrs["random"] = [a["name"] for a in side["axes"] if a["kind"] == "random"]
    frame.attrs["cause"] = {int(r): c for c, ids in side.get("failure_causes", {}).items()
                            for r in ids}
    return frame


def report(runs: _pd.DataFrame, out: PathArg | None = None, *, axes: Any = None,
           theta_res_max: float = 0.5, e_max: float = 0.05, figures: bool = True) -> str:
    """The CLI's sweep report for a runs table: returns the summary text (percentiles of every
    metric, how many runs meet the limits, the worst run per metric with the options that
    rerun it, failures by cause) and, with ``out``, writes ``summary.txt`` and the figures
    there: ``heatmap_<metric>.png`` for a 2-D grid (limits drawn as a contour), else
    ``hist_<metric>.png`` (histogram and scatter against every axis). Same code as the CLI.

    ``runs``: the DataFrame of :func:`sweep` or :func:`read_runs`, or any DataFrame with the
    runs.csv columns (``pd.read_csv("out/sweep/runs.csv")``) together with ``axes``: the CLI
    sweep's output folder or its ``runs.axes.json``, ``{"grid": [...], "random": [...]}``, or
    a list of grid columns. Raises TypeError for anything but a DataFrame, ValueError when the
    swept columns are unknown or missing.
    """
    if not isinstance(runs, _pd.DataFrame):
        raise TypeError(
            "report() takes a pandas DataFrame of runs (what crane_dobc.sweep or "
            "crane_dobc.read_runs returns, or pd.read_csv of a CLI runs.csv with axes=), not "
            f"{type(runs).__name__}")
    grid, random, cause = _axes_of(runs, axes)
    needed = ["run", "status", "reason", *METRICS, *grid, *random]
    missing = [c for c in needed if c not in runs.columns]
    if missing:
        raise ValueError(f"report(): the runs table has no column(s) {', '.join(missing)} "
                         f"(it has {', '.join(map(str, runs.columns))})")
    axes_in = [(c, c in grid, [float(v) for v in runs[c]]) for c in grid + random]
    metrics = [[None if (v is None or v != v) else float(v) for v in runs[m]] for m in METRICS]
    failure = [None if st == "ok" else (cause.get(int(r), "run"), str(reason))
               for r, st, reason in zip(runs["run"], runs["status"], runs["reason"])]
    text, _files = _native.report(None if out is None else os.fspath(out),
                                  [int(r) for r in runs["run"]], axes_in, metrics, failure,
                                  float(theta_res_max), float(e_max), bool(figures))
    return text


# The other commands; imported last, as they are built on the helpers above.
from ._commands import (  # noqa: E402
    TUNE_OPTIONS,
    Envelope,
    Paper,
    Softstart,
    Tuned,
    Verification,
    envelope,
    paper,
    softstart,
    tune,
    verify,
)
