"""Deliberately wrong controllers must fail ``crane-dobc-fmu verify`` on the FMU's own
reference material, with failure texts that name the worst time and value; and the two
gain mutants show why the material states tolerances: the Cross-Check ε-band alone lets them
through.

Each mutant is the controller library built with one test-only cargo feature of
crates/controller-fmu (``mutant-*``: k1 + 10 %, κ + 10 %, the theory exponent rule, F one
sample late, the observer's φ̂d moved the wrong way), repacked into a copy of the packed 2.0
archive with the material unchanged and a GUID of its own (the library is built to answer to
it, ``CRANE_DOBC_MUTANT_GUID``), so no importer that caches by GUID can take it for the real
FMU.
"""

from __future__ import annotations

import os
import re
import subprocess
import uuid
import zipfile

import junitparser
import numpy as np
import pytest
from fmpy.util import validate_signal

from reference import reference_scenario
from support import CONTROLLER_FMU, REPO_ROOT, binary, run_binary, run_cli

MUTANTS = ("k1", "kappa", "theory-rule", "late-force", "observer-sign")
TARGET = REPO_ROOT / "target" / "mutants"


def mutant_guid(name: str) -> str:
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"crane-dobc-fmu/mutant/{name}")) + "}"


def build_mutant(name: str, out_dir) -> os.PathLike:
    """The mutant's library, built natively into target/mutants and repacked as an FMU."""
    env = dict(os.environ, CRANE_DOBC_MUTANT_GUID=mutant_guid(name))
    done = subprocess.run(
        ["cargo", "build", "--release", "--quiet", "-p", "crane-controller-fmu",
         "--features", f"mutant-{name}", "--target-dir", str(TARGET)],
        cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    so = (TARGET / "release" / "libcrane_controller_fmu.so").read_bytes()
    fmu = out_dir / f"CraneController_{name}.fmu"
    with zipfile.ZipFile(CONTROLLER_FMU) as z, zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as w:
        for info in z.infolist():
            data = z.read(info.filename)
            if info.filename == "modelDescription.xml":
                data, n = re.subn(rb'guid="\{[^}]*\}"', f'guid="{mutant_guid(name)}"'.encode(),
                                  data, count=1)
                assert n == 1
            elif info.filename.endswith(".so"):
                data = so
            w.writestr(info, data)
    return fmu


@pytest.fixture(scope="module")
def mutants(tmp_path_factory):
    binary()
    out = tmp_path_factory.mktemp("mutants")
    return {name: build_mutant(name, out) for name in MUTANTS}


def material_of(fmu) -> dict:
    """The archive's reference material, path -> bytes (to show it is unchanged)."""
    with zipfile.ZipFile(fmu) as z:
        return {n: z.read(n) for n in z.namelist()
                if n.startswith("extra/") or n == "documentation/fmi-ls-ref.html"}


def verify(fmu, interface: str, tmp_path):
    junit = tmp_path / f"{interface}.xml"
    done = run_cli("verify", str(fmu), "--interface", interface, "--junit", str(junit),
                   "--out", str(tmp_path / interface))
    return done, junitparser.JUnitXml.fromfile(str(junit))


def failures(xml) -> dict:
    """(suite, testcase) -> failure message of every failed testcase."""
    out = {}
    for suite in xml:
        for case in suite:
            for r in case.result:
                if isinstance(r, junitparser.Failure):
                    out[(suite.name, case.name)] = r.message
    return out


def test_the_mutants_are_repacked_with_the_material_unchanged_and_their_own_guid(mutants):
    real = material_of(CONTROLLER_FMU)
    assert real, "the packed FMU carries reference material"
    guids = set()
    for name, fmu in mutants.items():
        assert material_of(fmu) == real, name
        with zipfile.ZipFile(fmu) as z:
            guids.add(re.search(rb'guid="(\{[^}]*\})"', z.read("modelDescription.xml")).group(1))
    with zipfile.ZipFile(CONTROLLER_FMU) as z:
        guids.add(re.search(rb'guid="(\{[^}]*\})"', z.read("modelDescription.xml")).group(1))
    assert len(guids) == len(MUTANTS) + 1


@pytest.mark.parametrize("interface", ["cs", "me"])
@pytest.mark.parametrize("name", MUTANTS)
def test_every_mutant_fails_verify_with_the_worst_time_and_value(mutants, name, interface,
                                                                 tmp_path):
    done, xml = verify(mutants[name], interface, tmp_path)
    assert done.returncode == 1, done.stdout + done.stderr
    failed = failures(xml)
    # F is wrong in every mutant, in both experiments
    for case in ("G1", "G2_2"):
        message = failed.get((f"CraneController.{case}", "F"))
        assert message is not None, (name, case, sorted(failed))
        m = re.search(r"max \|error\| (\S+) N at t = (\S+) s \(result (\S+), reference (\S+)\)",
                      message)
        assert m, message
        err, t, result, ref = (float(g) for g in m.groups())
        assert err > 1e-3 and 0.0 <= t <= 20.0 and abs(abs(result - ref) - err) <= 1e-3 * err  # err printed to 4 digits
    assert "FAILED" in done.stdout


def test_the_real_fmu_passes_the_same_checks(tmp_path):
    binary()
    for interface in ("cs", "me"):
        done, xml = verify(CONTROLLER_FMU, interface, tmp_path)
        assert done.returncode == 0, done.stdout + done.stderr
        assert failures(xml) == {}


def band_fraction(t, y, t_ref, y_ref) -> float:
    """FMPy's own ε-band verdict (fmpy.util.validate_signal): the fraction of samples outside."""
    _, _, _, outside = validate_signal(t=np.asarray(t), y=np.asarray(y), t_ref=np.array(t_ref),
                                       y_ref=np.asarray(y_ref))
    return float(np.sum(outside)) / len(outside)


def test_a_late_force_passes_the_band_alone_so_the_stated_tolerance_is_what_catches_it(
        mutants, tmp_path):
    done, xml = verify(mutants["late-force"], "cs", tmp_path)
    assert done.returncode == 1
    for line in done.stdout.splitlines():
        if line.startswith(("G1 ", "G2_2 ")) and " F " in f" {line} ":
            cells = line.split()
            if cells[1] == "F":
                assert cells[5] == "0.0%", line  # inside the band
    message = failures(xml)[("CraneController.G1", "F")]
    assert "exceeds the stated tolerance" in message and "ε-band" not in message


@pytest.mark.parametrize("gain,value", [("kappa", 3.3), ("k1", 1.1)])
def test_ten_percent_on_a_gain_passes_the_band_in_closed_loop(gain, value, tmp_path):
    """κ + 10 % and k1 + 10 % in the G1 closed loop: F stays inside FMPy's ε-band around the
    reference closed loop's F (so a Cross-Check comparison would pass them), while it leaves
    the stated tolerance of F by orders of magnitude."""
    binary()
    ref, _ = reference_scenario("G1")
    done = run_binary("simulate", "--scenario", "G1", "--set", f"controller.{gain}={value}",
                      "--out", str(tmp_path), "--name", "mutant", "--no-figures")
    assert done.returncode == 0, done.stderr
    data = np.genfromtxt(tmp_path / "mutant.csv", delimiter=",", names=True)
    t, F = data[data.dtype.names[0]], data[[n for n in data.dtype.names if n.startswith("F")][0]]
    fraction = band_fraction(t, F, ref["t"], ref["F"])
    assert fraction < 0.1, fraction
    assert np.max(np.abs(F - ref["F"])) > 1e-3
    # the figures README.md states ("0.0 % and 3.6 % of F fall outside FMPy's band")
    assert f"{100 * fraction:.1f}" == {"kappa": "0.0", "k1": "3.6"}[gain], fraction
