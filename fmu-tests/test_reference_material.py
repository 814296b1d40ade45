"""The committed reference material (modelDescription/reference/<Model>/, the FMI-LS-REF tree
build.rs packs into each archive, and modelDescription/cross-check/<Model>/{cs,me}/, the FMI
Cross-Check files) is what scripts/reference-material.py generates: the whole material is
regenerated into a temporary folder with its write_material() and compared with the committed
files, byte for byte except the reference results, which are compared as numbers (same rows,
same times, |difference| <= 1e-3 x the signal's tolerance). Plus the structure the readers rely
on: the manifest lists every file, the experiments file is in the MA-HS-Experiments element
order with a tolerance per reference signal, the Cross-Check files pass FMPy's readers and the
rules' limits (the controller's input file drives every input, p_d constant at its default),
and each archive's material stays small. These need no FMU (`--measure` of the script is what
runs the FMUs against the material); the last tests read the built archives (2.0 and 3.0): each
carries exactly the committed material, byte for byte, with a manifest in the layered
standard's namespace whose every source resolves inside the archive, and stays under 2 MB.

Regenerate after a change: .venv/bin/python scripts/reference-material.py
"""

from __future__ import annotations

import importlib.util
import posixpath
import re
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from model_defaults import start_values
from support import REPO_ROOT, built_fmu

SCRIPT = REPO_ROOT / "scripts" / "reference-material.py"
TREES = ("modelDescription/reference", "modelDescription/cross-check")
LS_NS = "{http://fmi-standard.org/fmi-ls-manifest}"
# the role pattern of fmi3LayeredStandardReferenceManifest.xsd (FMI-LS-REF v1.0.0-beta.1)
ROLE = re.compile(r"(document|requirement|specification|model|parameter|system|testcase|"
                  r"experiment(/(smoke-test|validation|uncertainty-analysis))?|result|method|"
                  r"rationale|report|request|delivery|configuration|signature|"
                  r"serialized-state(/.*)?|meta-data|other)")
# what one archive's material may add: the archive (about 300 KB without it) stays < 2 MB
MAX_COMPRESSED = 1_500_000
MAX_ARCHIVE = 2_000_000
LS_DESCRIPTION = "Layered Standard providing information on related files included in an FMU."
MODELS = ("CraneController", "CranePlant")


def _load_script():
    spec = importlib.util.spec_from_file_location("reference_material", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while it executes
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def rm():
    return _load_script()


@pytest.fixture(scope="module")
def generated(rm, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("material")
    rm.write_material(root)
    return root


def _files(root: Path) -> list[str]:
    return sorted(p.relative_to(root).as_posix() for tree in TREES
                  for p in (root / tree).rglob("*") if p.is_file())


def _read_csv(path: Path) -> tuple[list[str], list[list[float]]]:
    lines = path.read_text().splitlines()
    return lines[0].split(","), [[float(v) for v in line.split(",")] for line in lines[1:]]


def _tolerances(rm, rel: str) -> dict:
    """{signal: absolute tolerance} for a reference file: its case's (LS-REF) or G1's (the
    Cross-Check cases replay G1)."""
    parts = rel.split("/")
    model = parts[2]
    case = parts[-1][:-len("_ref.csv")] if parts[1] == "reference" else "G1"
    return {s: tol for s, (tol, _) in rm.TOLERANCES[model][case].items()}


def test_the_committed_material_is_what_the_script_generates(rm, generated):
    committed, fresh = _files(REPO_ROOT), _files(generated)
    assert committed == fresh, ("the committed material and the script's differ in files; "
                                "rerun scripts/reference-material.py: "
                                f"{sorted(set(committed) ^ set(fresh))}")
    for rel in committed:
        old, new = REPO_ROOT / rel, generated / rel
        if not rel.endswith("_ref.csv"):
            assert old.read_bytes() == new.read_bytes(), (
                f"{rel} is not the script's output: rerun scripts/reference-material.py")
            continue
        (h_old, rows_old), (h_new, rows_new) = _read_csv(old), _read_csv(new)
        assert h_old == h_new, rel
        assert len(rows_old) == len(rows_new), rel
        assert [r[0] for r in rows_old] == [r[0] for r in rows_new], f"{rel}: the times differ"
        tol = _tolerances(rm, rel)
        for i, name in enumerate(h_old[1:], start=1):
            worst = max(abs(a[i] - b[i]) for a, b in zip(rows_old, rows_new))
            assert worst <= 1e-3 * tol[name], (
                f"{rel} {name}: the regenerated reference moved by {worst:.3g}, more than "
                f"1e-3 x its tolerance {tol[name]:g}")


def test_every_file_is_lf_text(generated):
    for rel in _files(generated):
        data = (generated / rel).read_bytes()
        assert b"\r" not in data and data.endswith(b"\n"), rel
        data.decode("utf-8")


@pytest.mark.parametrize("model", ["CraneController", "CranePlant"])
def test_the_manifest_lists_every_related_file(rm, generated, model):
    tree = generated / "modelDescription" / "reference" / model
    extra = tree / "extra" / "org.fmi-standard.fmi-ls-ref"
    root = ET.parse(extra / "fmi-ls-manifest.xml").getroot()
    assert root.tag == "fmiReferences"
    assert root.get(f"{LS_NS}fmi-ls-name") == "org.fmi-standard.fmi-ls-ref"
    assert root.get(f"{LS_NS}fmi-ls-version") == "1.0.0-beta.1"
    assert root.get(f"{LS_NS}fmi-ls-description") == LS_DESCRIPTION
    listed = set()
    for rel in root.findall("Related"):
        assert ROLE.fullmatch(rel.get("role")), rel.attrib
        assert rel.get("type") and rel.get("description"), rel.attrib
        target = (extra / rel.get("source")).resolve()
        assert target.is_file(), rel.attrib
        assert tree.resolve() in target.parents, f"{rel.get('source')} leaves the archive tree"
        listed.add(target)
    present = {p.resolve() for p in tree.rglob("*") if p.is_file()}
    assert present - listed == {(extra / "fmi-ls-manifest.xml").resolve()}
    roles = {Path(r.get("source")).name: (r.get("type"), r.get("role"))
             for r in root.findall("Related")}
    assert roles["validation.exp"] == ("application/x-ma-hs-experiments", "experiment/validation")
    assert roles["fmi-ls-ref.html"] == ("text/html", "document")
    for case in rm.CASES:
        assert roles[f"{case}.ssv"] == ("application/x-ssp-parameter-set", "parameter")
        assert roles[f"{case}_in.csv"] == ("text/csv", "other")
        assert roles[f"{case}_ref.csv"] == ("text/csv", "result")


@pytest.mark.parametrize("model", ["CraneController", "CranePlant"])
def test_the_experiments_file_has_a_tolerance_per_reference_signal(rm, generated, model):
    extra = generated / "modelDescription" / "reference" / model / "extra" / \
        "org.fmi-standard.fmi-ls-ref"
    root = ET.parse(extra / "validation.exp").getroot()
    assert root.tag == "Experiments" and root.get("name") and root.get("description")
    experiments = root.findall("Experiment")
    assert [e.get("name") for e in experiments] == list(rm.CASES)
    for exp in experiments:
        case = exp.get("name")
        assert [c.tag for c in exp] == ["TransientSimulation", "Parameters", "Stimuli",
                                        "References"]
        sim = exp.find("TransientSimulation").attrib
        assert (float(sim["startTime"]), float(sim["stopTime"]), float(sim["stepSize"])) == (
            0.0, 20.0, 0.001)
        for el, name in (("Parameters", f"{case}.ssv"), ("Stimuli", f"{case}_in.csv"),
                         ("References", f"{case}_ref.csv")):
            assert exp.find(el).get("source") == name and (extra / name).is_file()
        header, rows = _read_csv(extra / f"{case}_ref.csv")
        ann = exp.findall("References/Annotations/Annotation")
        assert [a.get("type") for a in ann] == ["org.crane-dobc-fmu.tolerances"]
        tols = {t.get("variable"): float(t.get("absolute")) for t in ann[0]}
        assert list(tols) == header[1:]
        want = {s: tol for s, (tol, _) in rm.TOLERANCES[model][case].items()}
        assert tols == want
        # each tolerance is above what was measured (and rounded up from 100 x it)
        for sig, (tol, measured) in rm.TOLERANCES[model][case].items():
            assert tol >= 10 * measured and tol > 0, (case, sig)
        # references every 10 ms from 0 to 20 s (a repeated time only at an event)
        times = sorted({r[0] for r in rows})
        assert times == [k * 0.001 for k in range(0, 20001, 10)]


def test_the_plant_reference_has_double_rows_at_the_g2_2_jumps(generated):
    extra = generated / "modelDescription/reference/CranePlant/extra/org.fmi-standard.fmi-ls-ref"
    header, rows = _read_csv(extra / "G2_2_ref.csv")
    times = [r[0] for r in rows]
    doubled = sorted({t for t in times if times.count(t) > 1})
    assert doubled == [2.0, 8.0, 12.0]
    d = header.index("d")
    for t in doubled:
        left, right = (r for r in rows if r[0] == t)
        assert left[1:5] == right[1:5] and left[d] != right[d], t
    _, g1 = _read_csv(extra / "G1_ref.csv")
    assert len(g1) == 2001


def test_the_controller_reference_is_in_the_importers_convention():
    """The row at t holds the F computed from the inputs at the previous communication point
    (the output after the step that ends at t), not run.csv's pairing of F_k with the state at
    t_k: the committed G1 reference follows the closed loop's F one sample behind, and the two
    pairings are 0.1226 N apart at worst (the first step), six orders of magnitude beyond F's
    stated tolerance, so a slip of convention cannot pass verify."""
    import numpy as np

    from reference import reference_scenario

    rec, _ = reference_scenario("G1")
    F = rec["F"]
    material = REPO_ROOT / "modelDescription" / "reference" / "CraneController" / "extra" / \
        "org.fmi-standard.fmi-ls-ref"
    ref = np.genfromtxt(material / "G1_ref.csv", delimiter=",", names=True)
    k = np.rint(ref["time"] / 1e-3).astype(int)
    # the replay runs on stimuli rounded to 10 digits, through which the observer drifts from
    # the loop by about 1.6e-4 N; pairing with F_k instead is off by 0.094 N at these rows
    aligned = float(np.max(np.abs(ref["F"] - F[np.maximum(k - 1, 0)])))
    at_rows = float(np.max(np.abs(ref["F"] - F[k])))
    assert aligned < 1e-3 and at_rows > 100 * aligned, (aligned, at_rows)
    unaligned = float(np.max(np.abs(np.diff(F))))
    print(f"run.csv's pairing vs the importer's: {unaligned:.4f} N apart at worst "
          f"({at_rows:.3f} N at the reference rows; the aligned pairing {aligned:.1e} N)")
    assert f"{unaligned:.4f}" == "0.1226"
    tolerance = float(ET.parse(material / "validation.exp").find(
        ".//Experiment[@name='G1']//Tolerance[@variable='F']").get("absolute"))
    assert unaligned > 1e6 * tolerance


def test_the_stimuli_encode_the_steps(generated):
    """Controller stimuli: one row per 1 ms point; plant stimuli: a zero-order hold with a
    repeated time at every step."""
    base = generated / "modelDescription/reference"
    header, rows = _read_csv(base / "CraneController/extra/org.fmi-standard.fmi-ls-ref/G1_in.csv")
    assert header == ["time", "x", "x_dot", "theta", "theta_dot"]
    assert [r[0] for r in rows] == [k * 0.001 for k in range(20001)]
    header, rows = _read_csv(base / "CranePlant/extra/org.fmi-standard.fmi-ls-ref/G1_in.csv")
    assert header == ["time", "F"] and len(rows) == 40000
    for k in range(20000):
        a, b = rows[2 * k], rows[2 * k + 1]
        assert (a[0], b[0]) == (k * 0.001, (k + 1) * 0.001) and a[1] == b[1]


@pytest.mark.parametrize("model", ["CraneController", "CranePlant"])
@pytest.mark.parametrize("kind", ["cs", "me"])
def test_the_cross_check_files_follow_the_rules(generated, model, kind):
    from fmpy.util import read_csv, read_ref_opt_file

    folder = generated / "modelDescription" / "cross-check" / model / kind
    assert sorted(p.name for p in folder.iterdir()) == [
        f"{model}_in.csv", f"{model}_ref.csv", f"{model}_ref.opt"]
    opts = read_ref_opt_file(str(folder / f"{model}_ref.opt"))
    assert (opts["StartTime"], opts["StopTime"], opts["StepSize"], opts["RelTol"]) == (
        0.0, 20.0, 0.032, 1e-6)
    for name in (f"{model}_in.csv", f"{model}_ref.csv"):
        path = folder / name
        assert path.stat().st_size < 1 << 20, name
        traj = read_csv(str(path))
        assert traj.dtype.names[0] == "time" and len(traj.dtype.names) - 1 <= 10, name
    ref = read_csv(str(folder / f"{model}_ref.csv"))
    assert list(ref["time"]) == [n * 0.032 for n in range(626)]


def test_each_archives_material_stays_small(rm, generated):
    for model in ("CraneController", "CranePlant"):
        size = rm.compressed_size(generated / "modelDescription" / "reference" / model)
        assert size < MAX_COMPRESSED, (model, size)


@pytest.mark.parametrize("model", ["CraneController", "CranePlant"])
def test_the_cross_check_input_file_drives_every_input(generated, model):
    """FMPy's runner sets only what the input file has (it warns "missing input for variable"
    otherwise): every input of the model description is a column, in the description's order,
    and an input the recorded G1 loop does not drive (the controller's p_d) is its default."""
    md = ET.parse(REPO_ROOT / "modelDescription" / f"{model}.xml").getroot()
    inputs = [v.get("name") for v in md.iter("ScalarVariable") if v.get("causality") == "input"]
    defaults = start_values(model)
    for kind in ("cs", "me"):
        header, rows = _read_csv(generated / "modelDescription" / "cross-check" / model / kind
                                 / f"{model}_in.csv")
        assert header == ["time", *inputs], (kind, header)
        if model == "CraneController":
            p_d = header.index("p_d")
            assert {r[p_d] for r in rows} == {defaults["p_d"]}, kind


# --- the built archives carry the committed material ------------------------------------------



def _material(fmu: Path) -> dict:
    """{archive path: bytes} of the archive's FMI-LS-REF folder and its documentation page."""
    with zipfile.ZipFile(fmu) as z:
        return {n: z.read(n) for n in z.namelist()
                if n.startswith("extra/org.fmi-standard.fmi-ls-ref/")
                or n == "documentation/fmi-ls-ref.html"}


@pytest.mark.parametrize("version", ["2.0", "3.0"])
@pytest.mark.parametrize("model", MODELS)
def test_each_archives_manifest_resolves_inside_it(version, model):
    fmu = built_fmu(version, model)
    assert fmu.stat().st_size < MAX_ARCHIVE, (fmu, fmu.stat().st_size)
    manifest = "extra/org.fmi-standard.fmi-ls-ref/fmi-ls-manifest.xml"
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
        root = ET.fromstring(z.read(manifest))
    assert root.tag == "fmiReferences"
    assert root.get(f"{LS_NS}fmi-ls-name") == "org.fmi-standard.fmi-ls-ref"
    assert root.get(f"{LS_NS}fmi-ls-version")
    assert root.get(f"{LS_NS}fmi-ls-description") == LS_DESCRIPTION
    related = root.findall("Related")
    assert related
    for rel in related:
        assert ROLE.fullmatch(rel.get("role")), rel.attrib
        target = posixpath.normpath(posixpath.join(posixpath.dirname(manifest),
                                                   rel.get("source")))
        assert not target.startswith("../"), f"{rel.get('source')} leaves the archive"
        assert target in names, (rel.get("source"), target)


@pytest.mark.parametrize("model", MODELS)
def test_the_2_0_and_3_0_archives_carry_the_committed_material(model):
    tree = REPO_ROOT / "modelDescription" / "reference" / model
    committed = {p.relative_to(tree).as_posix(): p.read_bytes()
                 for p in tree.rglob("*") if p.is_file()}
    v2, v3 = _material(built_fmu("2.0", model)), _material(built_fmu("3.0", model))
    assert sorted(v2) == sorted(committed), sorted(set(v2) ^ set(committed))
    for name, data in committed.items():
        assert v2[name] == data, f"{name} in the 2.0 archive is not the committed file"
    assert v3 == v2, sorted(n for n in set(v2) | set(v3) if v2.get(n) != v3.get(n))
