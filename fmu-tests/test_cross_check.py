"""`crane-dobc-fmu cross-check --out T`: the FMI Cross-Check tree of both FMI 2.0 FMUs,
fmus/2.0/{cs,me}/linux64/crane-dobc-fmu/<version>/<Model>/, as the Cross-Check rules and FMPy's
`fmpy.cross_check` read it: FMPy's validate_test_fmu finds no problem in any model folder, the
me/ archive declares Model Exchange only (FMPy's runner would otherwise simulate
Co-Simulation), the exported CSVs are the committed ones (modelDescription/cross-check/, which
the binary compiles in), and FMPy's cross-check runner (`python -m fmpy.cross_check --simulate`,
about 20 s with its result figures, which need kaleido and a chromium) passes all four models.
"""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import tomllib

from support import REPO_ROOT, run_binary

MODELS = ("CraneController", "CranePlant")
INTERFACES = ("cs", "me")
FILES = ("{m}.fmu", "{m}_in.csv", "{m}_ref.csv", "{m}_ref.opt", "ReadMe.md", "LICENSE.txt")
CARGO = tomllib.loads((REPO_ROOT / "Cargo.toml").read_text())
VERSION = CARGO["workspace"]["package"]["version"]
LICENSE = CARGO["workspace"]["package"]["license"]


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("cross-check")
    done = run_binary("cross-check", "--out", str(root))
    for interface in INTERFACES:
        for model in MODELS:
            assert str(model_dir(root, interface, model)) in done.stdout, done.stdout
    return root


def model_dir(root: Path, interface: str, model: str) -> Path:
    return root / "fmus" / "2.0" / interface / "linux64" / "crane-dobc-fmu" / VERSION / model


@pytest.mark.parametrize("interface", INTERFACES)
@pytest.mark.parametrize("model", MODELS)
def test_each_model_folder_has_the_rules_files(tree, model, interface):
    folder = model_dir(tree, interface, model)
    assert sorted(p.name for p in folder.iterdir()) == sorted(f.format(m=model) for f in FILES)
    for p in folder.iterdir():
        limit = 10_000_000 if p.suffix == ".fmu" else 1_000_000
        assert p.stat().st_size < limit, (p.name, p.stat().st_size)
    header = (folder / f"{model}_ref.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time" and 1 <= len(header) - 1 <= 10, header
    readme = (folder / "ReadMe.md").read_text()
    assert model in readme and VERSION in readme
    assert ("Model Exchange" if interface == "me" else "Co-Simulation") in readme
    assert f"SPDX-License-Identifier: {LICENSE}" in (folder / "LICENSE.txt").read_text()


@pytest.mark.parametrize("interface", INTERFACES)
@pytest.mark.parametrize("model", MODELS)
def test_fmpy_validate_test_fmu_finds_no_problem(tree, model, interface):
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu

    assert validate_test_fmu(str(model_dir(tree, interface, model))) == []


@pytest.mark.parametrize("model", MODELS)
def test_the_me_archive_declares_model_exchange_only(tree, model):
    from fmpy import read_model_description

    cs = model_dir(tree, "cs", model) / f"{model}.fmu"
    me = model_dir(tree, "me", model) / f"{model}.fmu"
    md_cs, md_me = read_model_description(str(cs)), read_model_description(str(me))
    assert md_cs.coSimulation is not None and md_cs.modelExchange is not None
    assert md_me.coSimulation is None and md_me.modelExchange is not None
    assert md_me.guid == md_cs.guid
    # the same FMU otherwise: every entry but the model description byte for byte
    with zipfile.ZipFile(cs) as a, zipfile.ZipFile(me) as b:
        assert sorted(a.namelist()) == sorted(b.namelist())
        for name in a.namelist():
            if name != "modelDescription.xml":
                assert a.read(name) == b.read(name), name


@pytest.mark.parametrize("interface", INTERFACES)
@pytest.mark.parametrize("model", MODELS)
def test_the_exported_files_are_the_committed_ones(tree, model, interface):
    """The binary compiles modelDescription/cross-check/ in: a difference is a stale build."""
    committed = REPO_ROOT / "modelDescription" / "cross-check" / model / interface
    for name in (f"{model}_in.csv", f"{model}_ref.csv", f"{model}_ref.opt"):
        exported = model_dir(tree, interface, model) / name
        assert exported.read_bytes() == (committed / name).read_bytes(), (
            f"{name}: the binary's copy differs from {committed / name}; rebuild with "
            "`cargo build --release`")


@pytest.fixture(scope="module")
def runner(tree, tmp_path_factory):
    """FMPy's cross-check runner over the tree: (its output, the result folder)."""
    work = tmp_path_factory.mktemp("cross-check-run")
    results = work / "results"
    results.mkdir()
    done = subprocess.run(
        [sys.executable, "-m", "fmpy.cross_check", "--fmus_dir", str(tree / "fmus"),
         "--simulate", "--result_dir", str(results), "--report", str(results / "report.html")],
        cwd=work, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout + done.stderr, results


def test_fmpys_runner_passes_every_model(runner):
    _, results = runner
    passed = sorted(p.parent for p in results.rglob("passed"))
    failed = sorted(p.parent for p in results.rglob("failed"))
    assert failed == [], failed
    assert sorted((p.parts[-7], p.name) for p in passed) == sorted(
        (i, m) for i in INTERFACES for m in MODELS), passed
    for folder in passed:
        assert (folder / f"{folder.name}_out.csv").is_file()
    assert (results / "report.html").is_file()


def test_fmpys_runner_has_an_input_for_every_input(runner):
    """FMPy sets only the inputs the _in.csv has and warns of the rest."""
    text, _ = runner
    assert "missing input" not in text, [ln for ln in text.splitlines() if "missing input" in ln]
