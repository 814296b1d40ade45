"""The standalone SSV parameter sets next to CraneSystem.ssp (target/fmu/CraneSystem_<set>_
<component>.ssv, written by build.rs) and the FMPy call that uses them.

FMPy's simulate_ssp ignores the SSD's parameter bindings: run without ``parameter_set`` the
system silently simulates the FMUs' defaults (no disturbance, continuous profile). The README's
call passes the .ssv values as ``parameter_set``; these tests check the values against the
master's own scenario presets and that they reach the FMUs.
"""

from __future__ import annotations

import os
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

import crane_dobc
from interop import loops

HERE = Path(__file__).resolve().parent
FMU_DIR = Path(os.environ.get("CRANE_FMU_DIR", HERE.parent / "target" / "fmu"))
SSP = FMU_DIR / "CraneSystem.ssp"
SETS = {"G1": "G1", "G2_1": "G2.1", "G2_2": "G2.2"}
T_END, H = 3.0, 1e-3


def parameter_set(name: str, fmu_dir: Path = FMU_DIR):
    """The README's recipe: one set from the two .ssv files, names qualified with the
    component, as simulate_ssp's ``parameter_set``."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssv

    pset = ParameterSet(name=name)
    for comp in ("controller", "plant"):
        for p in read_ssv(str(fmu_dir / f"CraneSystem_{name}_{comp}.ssv")).parameters:
            pset.parameters.append(Parameter(name=f"{comp}.{p.name}", type=p.type,
                                             value=p.value))
    return pset


def _typed(p):
    return int(p.value) if p.type == "Integer" else float(p.value)


@pytest.mark.parametrize("name", sorted(SETS))
def test_ssv_sets_hold_the_masters_scenario_presets(name):
    pset = parameter_set(name)  # read_ssv validates each file against the SSP 1.0 schema
    values = {p.name: _typed(p) for p in pset.parameters}
    # the CLI's preset of the same scenario with the published rule and held disturbance
    run = crane_dobc.simulate(scenario=SETS[name], exponent_rule=2, hold=1, t_end=10.0,
                              signals=False)
    # run.params holds every parameter; the set holds those the preset changes from the start
    # values (exponent_rule, the default now, is in the set explicitly), sample_period = h
    # is the master's own
    starts = {k: v for k, v in crane_dobc.simulate(scenario="none", t_end=10.0,
                                                   signals=False).params.items() if "." in k}
    want = {k: v for k, v in run.params.items()
            if "." in k and (v != starts[k] or k in values) and k != "controller.sample_period"}
    assert values == want


def _ssp_columns(**kw):
    from fmpy.ssp.simulation import simulate_ssp

    result = simulate_ssp(str(SSP), stop_time=T_END, step_size=H, **kw)
    return loops.fmpy_columns(result)


def test_simulate_ssp_without_parameter_set_runs_the_defaults_and_with_it_g2_2():
    bare = _ssp_columns()
    assert bare["time"][-1] > T_END - 2 * H
    # the pitfall the README warns about: the SSD's G1 binding is not applied, d stays 0
    assert np.all(bare["plant.d"] == 0.0)

    cols = _ssp_columns(parameter_set=parameter_set("G2_2"))
    t, d = cols["time"], cols["plant.d"]
    # G2.2: d = 0 before 2 s, 5 N on [2, 8) s
    assert np.all(d[t < 1.99] == 0.0)
    assert np.all(d[(t > 2.01) & (t < T_END - 0.01)] == 5.0)
    # every value of the set reached the FMUs: the same calls on FMU2Slave with the master's
    # G2.2 preset give the same result
    run = crane_dobc.simulate(scenario="G2.2", exponent_rule=2, hold=1, t_end=10.0,
                              signals=False)
    cp = {k.split(".", 1)[1]: v for k, v in run.params.items() if k.startswith("controller.")}
    pp = {k.split(".", 1)[1]: v for k, v in run.params.items() if k.startswith("plant.")}
    mine = loops.fmpy_ssp_loop(cp, pp, H, T_END)
    assert len(mine["time"]) == len(t)
    for name in loops.FMPY_SSP_COLUMNS:  # bit for bit (README)
        assert np.array_equal(cols[name], mine[name]), name
    assert np.max(np.abs(cols["plant.x"])) > 0.1  # the crane moved


def test_readme_ssp_call_runs_as_written():
    text = (HERE.parent / "README.md").read_text()
    blocks = [b for b in re.findall(r"```python\n(.*?)```", text, flags=re.S)
              if "simulate_ssp(" in b]
    assert len(blocks) == 1
    code = textwrap.dedent(blocks[0]).replace("target/fmu", str(FMU_DIR))
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    cols = loops.fmpy_columns(scope["result"])
    t, d = cols["time"], cols["plant.d"]
    assert np.all(d[(t > 2.01) & (t < 7.99)] == 5.0)  # G2.2, not the defaults
    assert abs(cols["plant.x"][-1] - 10.0) < 0.1      # p_d = 10 m reached
