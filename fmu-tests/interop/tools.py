"""Running the crane FMUs and CraneSystem.ssp in FMPy's SSP master, in
libcosim (libcosimpy) and through ``fmutool -check``.

Quirks handled here (each checked against the tool's source in .venv):

* FMPy ``simulate_ssp`` parses the SSD's ParameterBindings (``read_ssd``
  reads the referenced .ssv) but never applies them: it applies only its
  ``parameter_set`` argument, whose names must be ``<component>.<variable>``.
  :func:`fmpy_parameter_set` builds that argument from the parsed bindings.
* libcosim reads only component-level ParameterBindings (names = the FMU's
  variable names; ``prefix`` is ignored); a name it cannot resolve only logs a
  warning, so the tests read the applied values back.
* libcosimpy's ``time_series_real_samples`` trims its result by the number of
  zero step numbers, and step 0 is a real sample: asked from step 0 it drops
  the last sample. :func:`_series` reads from step 1 and step 0 separately.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from interop.loops import CTRL_OUT, PLANT_OUT, record_from_samples

VENV_BIN = Path(sys.executable).parent


# ---------------------------------------------------------------------------
# FMPy SSP
# ---------------------------------------------------------------------------

def fmpy_parameter_set(ssp_path):
    """The SSD's component parameter bindings as the ``parameter_set`` that
    ``simulate_ssp`` applies (names qualified with the component name)."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

    ssd = read_ssd(str(ssp_path))        # validates the SSD (and each .ssv) against the XSDs
    names = set()
    merged = ParameterSet(name=None)
    for element in ssd.system.elements:
        for binding in element.parameterBindings:
            for pset in binding.parameterValues:
                names.add(pset.name)
                for p in pset.parameters:
                    merged.parameters.append(Parameter(name=f"{element.name}.{p.name}",
                                                       type=p.type, value=p.value,
                                                       unit=p.unit))
    merged.name = "+".join(sorted(n for n in names if n))
    return merged


def ssp_parameters(ssp_path) -> dict[str, dict[str, object]]:
    """{component: {variable: value}} of the SSD's parameter bindings, typed
    (Integer -> int, Real -> float, Boolean -> bool), as FMPy parses them."""
    from fmpy.ssp.ssd import read_ssd

    conv = {"Integer": int, "Real": float, "Boolean": lambda v: v in ("true", "1")}
    out: dict[str, dict[str, object]] = {}
    for element in read_ssd(str(ssp_path)).system.elements:
        vals = out.setdefault(element.name, {})
        for binding in element.parameterBindings:
            for pset in binding.parameterValues:
                for p in pset.parameters:
                    vals[p.name] = conv[p.type](p.value)
    return out


def run_fmpy_ssp(ssp_path, stop_time: float, step_size: float):
    """simulate_ssp with the SSD's own parameter values; returns the result."""
    from fmpy.ssp.simulation import simulate_ssp

    return simulate_ssp(str(ssp_path), start_time=0.0, stop_time=stop_time,
                        step_size=step_size, parameter_set=fmpy_parameter_set(ssp_path))


# ---------------------------------------------------------------------------
# libcosim
# ---------------------------------------------------------------------------

def _libcosim():
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)


def _last_error() -> str:
    try:
        from libcosimpy._internal import get_last_error_message
        return str(get_last_error_message())
    except Exception as exc:  # pragma: no cover
        return f"(no message: {exc})"


def slave_variables(ex, index: int) -> dict[str, tuple[int, object, object]]:
    """{name: (value reference, CosimVariableType, CosimVariableCausality)} as
    libcosim (FMIL) sees them."""
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType

    out = {}
    for v in ex.slave_variables(index):
        out[v.name.decode()] = (int(v.reference), CosimVariableType(v.type),
                                CosimVariableCausality(v.causality))
    return out


def _series(obs, slave: int, vr: int, n_steps: int):
    """(time points ns, values) of steps 0 .. n_steps (works around the trimming quirk)."""
    tp, sn, vals = obs.time_series_real_samples(slave, vr, from_step=1, sample_count=n_steps)
    if list(sn) != list(range(1, n_steps + 1)):
        raise RuntimeError(f"libcosim returned steps {list(sn[:3])}..{list(sn[-3:])} "
                           f"({len(sn)} samples), expected 1..{n_steps}")
    tp0, sn0, v0 = obs.time_series_real_samples(slave, vr, from_step=0, sample_count=2)
    if not sn0 or sn0[0] != 0:
        raise RuntimeError(f"libcosim has no sample of step 0 ({sn0})")
    return np.array([tp0[0], *tp], dtype=np.int64), np.array([v0[0], *vals], dtype=float)


def _observe_and_run(ex, ctrl: int, plant: int, n_steps: int, step_ns: int,
                     read_back: dict[str, list[str]] | None = None):
    """Run ``n_steps`` and return (record, values read back after the run)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver

    cvars, pvars = slave_variables(ex, ctrl), slave_variables(ex, plant)
    series = CosimObserver.create_time_series(buffer_size=n_steps + 10)
    last = CosimObserver.create_last_value()
    ex.add_observer(series)
    ex.add_observer(last)
    for name in PLANT_OUT:
        assert series.start_time_series(plant, pvars[name][0], CosimVariableType.REAL)
    for name in CTRL_OUT:
        assert series.start_time_series(ctrl, cvars[name][0], CosimVariableType.REAL)
    if not ex.simulate_until(target_time=n_steps * step_ns):
        raise RuntimeError(f"libcosim simulate_until failed: {_last_error()}")
    status = ex.status()
    if int(status.current_time) != n_steps * step_ns:
        raise RuntimeError(f"libcosim stopped at {status.current_time} ns, "
                           f"expected {n_steps * step_ns}")
    t_ns = None
    pv, cv = {}, {}
    for name in PLANT_OUT:
        t_ns, pv[name] = _series(series, plant, pvars[name][0], n_steps)
    if not np.array_equal(t_ns, np.arange(n_steps + 1, dtype=np.int64) * step_ns):
        raise RuntimeError(f"libcosim sampled at {t_ns[:3]}... ns, not every {step_ns} ns")
    for name in CTRL_OUT:
        t_c, cv[name] = _series(series, ctrl, cvars[name][0], n_steps)
        if not np.array_equal(t_c, t_ns):
            raise RuntimeError("controller and plant samples are not on the same steps")
    seen = {}
    for who, idx, vars_ in (("controller", ctrl, cvars), ("plant", plant, pvars)):
        for name in (read_back or {}).get(who, []):
            vr, typ, _ = vars_[name]
            if typ == CosimVariableType.INTEGER:
                seen[f"{who}.{name}"] = last.last_integer_values(idx, [vr])[0]
            else:
                seen[f"{who}.{name}"] = last.last_real_values(idx, [vr])[0]
    return record_from_samples(t_ns, pv, cv), seen


def run_libcosim_ssp(ssp_path, n_steps: int, step_ns: int, use_ssd_step: bool = False,
                     read_back: dict[str, list[str]] | None = None):
    """CosimExecution.from_ssp_file for ``n_steps`` of ``step_ns``.

    use_ssd_step: create the execution without a step size, so that libcosim
    takes it from the SSD's osp:FixedStepAlgorithm annotation (step_ns is then
    what the SSD is expected to say; every sample's time point is checked
    against it). Returns (record, values read back)."""
    _libcosim()
    from libcosimpy.CosimExecution import CosimExecution

    if use_ssd_step:
        ex = CosimExecution.from_ssp_file(ssp_path=str(ssp_path))
    else:
        ex = CosimExecution.from_ssp_file(ssp_path=str(ssp_path), step_size=step_ns)
    idx = {i.name.decode(): i.index for i in ex.slave_infos()}
    if set(idx) != {"controller", "plant"}:
        raise RuntimeError(f"unexpected slaves {idx}")
    rec, seen = _observe_and_run(ex, idx["controller"], idx["plant"], n_steps, step_ns,
                                 read_back)
    return rec, seen


def run_libcosim_connected(controller_fmu, plant_fmu, controller_params: dict,
                           plant_params: dict, n_steps: int, step_ns: int,
                           read_back: dict[str, list[str]] | None = None):
    """The closed loop built in libcosim by hand: add_local_slave x2,
    connect_real_variables (x, x_dot, theta, theta_dot -> controller; F ->
    plant) by value reference, parameters as *_initial_value. Returns
    (record, values read back)."""
    _libcosim()
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave

    ex = CosimExecution.from_step_size(step_size=step_ns)
    ctrl = ex.add_local_slave(CosimLocalSlave(fmu_path=str(controller_fmu),
                                              instance_name="controller"))
    plant = ex.add_local_slave(CosimLocalSlave(fmu_path=str(plant_fmu), instance_name="plant"))
    if ctrl < 0 or plant < 0:
        raise RuntimeError(f"libcosim could not load the FMUs: {_last_error()}")
    cvars, pvars = slave_variables(ex, ctrl), slave_variables(ex, plant)
    for name in ("x", "x_dot", "theta", "theta_dot"):
        if ex.connect_real_variables(plant, pvars[name][0], ctrl, cvars[name][0]) != 0:
            raise RuntimeError(f"connect plant.{name} -> controller.{name}: {_last_error()}")
    if ex.connect_real_variables(ctrl, cvars["F"][0], plant, pvars["F"][0]) != 0:
        raise RuntimeError(f"connect controller.F -> plant.F: {_last_error()}")
    for idx, vars_, params in ((ctrl, cvars, controller_params), (plant, pvars, plant_params)):
        for name, value in params.items():
            vr, typ, _ = vars_[name]
            if typ == CosimVariableType.INTEGER:
                ok = ex.integer_initial_value(idx, vr, int(value))
            elif typ == CosimVariableType.REAL:
                ok = ex.real_initial_value(idx, vr, float(value))
            else:
                raise TypeError(f"{name}: {typ}")
            if not ok:
                raise RuntimeError(f"initial value {name} = {value}: {_last_error()}")
    return _observe_and_run(ex, ctrl, plant, n_steps, step_ns, read_back)


# ---------------------------------------------------------------------------
# fmutool (fmu-manipulation-toolbox)
# ---------------------------------------------------------------------------

def fmutool_check(fmu_path) -> tuple[int, str]:
    """``fmutool -input X.fmu -check``: (exit code, stdout + stderr).
    Exit code 0 = no error, 7 = the checks logged errors (CHECK_FAILED)."""
    exe = VENV_BIN / "fmutool"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "fmu_manipulation_toolbox"]
    p = subprocess.run(cmd + ["-input", str(fmu_path), "-check"], capture_output=True,
                       text=True, timeout=120, env={**os.environ, "NO_COLOR": "1"})
    return p.returncode, p.stdout + p.stderr
