"""The repository's own documentation stays true to the repository: every relative link in
README.md, ARCHITECTURE.md and docs/*.md points to an existing file (and an anchor to an existing
heading or id), docs/interface.md is what scripts/interface-doc.py generates from the XML, the
export counts the texts state are the layer's table, and nothing cites the specification that
lived outside the repository. No FMU is needed."""

from __future__ import annotations

import re
import subprocess
import sys
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def documents() -> list[Path]:
    return [ROOT / "README.md", ROOT / "ARCHITECTURE.md", ROOT / "fmu-tests" / "README.md",
            *sorted((ROOT / "docs").glob("*.md"))]


# ---------------------------------------------------------------------------
# links
# ---------------------------------------------------------------------------

FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", flags=re.S | re.M)
CODE_SPAN = re.compile(r"(`+)(?:(?!\1).)+?\1", flags=re.S)
LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*#*\s*$", flags=re.M)
HTML_ID = re.compile(r"""\bid\s*=\s*["']([^"']+)["']""")


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a Markdown heading: inline markup dropped, lower case, every
    character but letters, digits, spaces, '-' and '_' removed, spaces to '-'."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link keeps its text
    text = text.replace("`", "").lower()
    kept = "".join(c for c in text
                   if c in " -_" or unicodedata.category(c)[0] in "LN")
    return kept.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    text = path.read_text(encoding="utf-8")
    if path.suffix == ".md":
        seen: dict[str, int] = {}
        out = set()
        for heading in HEADING.findall(FENCE.sub("", text)):
            slug = github_slug(heading)
            n = seen.get(slug, 0)
            seen[slug] = n + 1
            out.add(slug if n == 0 else f"{slug}-{n}")
        out.update(HTML_ID.findall(text))  # explicit <a id="..."> anchors
        return out
    return set(HTML_ID.findall(text))


def relative_links(path: Path) -> list[str]:
    """The link targets of a Markdown file that are neither external nor inside code."""
    text = CODE_SPAN.sub("", FENCE.sub("", path.read_text(encoding="utf-8")))
    return [t for t in LINK.findall(text)
            if not re.match(r"^[a-z][a-z0-9+.-]*:", t, flags=re.I)]  # http:, mailto:, ...


def broken_links(path: Path) -> list[str]:
    problems = []
    for target in relative_links(path):
        file_part, _, anchor = target.partition("#")
        dest = path if file_part == "" else (path.parent / file_part).resolve()
        if not dest.exists():
            problems.append(f"{target}: no such file {dest}")
            continue
        if ROOT not in dest.parents and dest != ROOT:
            problems.append(f"{target}: outside the repository")
            continue
        if anchor and dest.is_file() and anchor not in anchors(dest):
            problems.append(f"{target}: no heading or id #{anchor} in {dest.name}")
    return problems


@pytest.mark.parametrize("doc", documents(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(doc):
    assert doc.is_file(), f"{doc} is missing"
    assert broken_links(doc) == []


def test_docs_has_pages_and_links():
    """The checks above have something to check: docs/ exists and its index links every page."""
    pages = sorted(p.name for p in (ROOT / "docs").glob("*.md"))
    assert {"README.md", "controller.md", "fmi.md", "interface.md"} <= set(pages)
    index = {t.partition("#")[0] for t in relative_links(ROOT / "docs" / "README.md")}
    assert set(pages) - {"README.md"} <= index, "docs/README.md does not link every page"


def test_the_link_check_catches_broken_links(tmp_path, monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    (tmp_path / "a.md").write_text("# Top part\n\n## Second `code` part\n")
    doc = tmp_path / "b.md"
    doc.write_text("[ok](a.md) [ok](a.md#top-part) [ok](a.md#second-code-part) [ok](#here)\n"
                   "# Here\n`[not a link](nowhere.md)`\n```\n[not a link](nowhere.md)\n```\n"
                   "[web](https://example.org/x.md)\n")
    assert broken_links(doc) == []
    doc.write_text("[gone](missing.md) [bad anchor](a.md#third) [out](../x.md) [self](#nope)\n")
    (tmp_path.parent / "x.md").write_text("")
    problems = broken_links(doc)
    assert len(problems) == 4, problems


# ---------------------------------------------------------------------------
# generated pages
# ---------------------------------------------------------------------------

def test_interface_table_is_generated_from_the_xml():
    """docs/interface.md is scripts/interface-doc.py's output for the current XML."""
    script = ROOT / "scripts" / "interface-doc.py"
    r = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_interface_table_names_every_variable():
    """An independent reading of the XML: every variable's name, causality and start appear in
    its row (so a generator that dropped rows or columns would fail here too)."""
    import xml.etree.ElementTree as ET

    page = (ROOT / "docs" / "interface.md").read_text()
    for fmu in ("CraneController", "CranePlant"):
        section = page.split(f"## {fmu}", 1)[1].split("\n## ", 1)[0]
        rows = {r.split("|")[2].strip(" `"): r for r in section.splitlines()
                if r.startswith("| ") and "`" in r.split("|")[2]}
        root = ET.parse(ROOT / "modelDescription" / f"{fmu}.xml").getroot()
        names = []
        for sv in root.iter("ScalarVariable"):
            name = sv.get("name")
            names.append(name)
            row = rows[name]
            assert f"| {sv.get('causality', 'local')} |" in row, row
            start = next(iter(sv)).get("start")
            if start is not None:
                assert f"| {start} |" in row, row
        assert sorted(rows) == sorted(names)


def test_interface_check_fails_on_a_stale_page(tmp_path):
    """The --check mode is not a no-op: an edited copy of the page is reported."""
    script = (ROOT / "scripts" / "interface-doc.py").read_text()
    out = tmp_path / "interface.md"
    out.write_text((ROOT / "docs" / "interface.md").read_text().replace("| 15 |", "| 16 |", 1))
    patched = script.replace('OUT = ROOT / "docs" / "interface.md"', f"OUT = Path({str(out)!r})")
    assert patched != script
    (tmp_path / "gen.py").write_text(patched.replace(
        "ROOT = Path(__file__).resolve().parent.parent", f"ROOT = Path({str(ROOT)!r})"))
    r = subprocess.run([sys.executable, str(tmp_path / "gen.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 1, r.stdout + r.stderr


# ---------------------------------------------------------------------------
# counts the texts state
# ---------------------------------------------------------------------------

def layer_exports() -> set[str]:
    """The function names the layer's `export_fmi2!` macro defines (crates/fmi-export/src/ffi.rs)."""
    ffi = (ROOT / "crates" / "fmi-export" / "src" / "ffi.rs").read_text()
    body = ffi.split("macro_rules! export_fmi2", 1)[1].split("pub use fmi2_exports::*;", 1)[0]
    return set(re.findall(r"\b(fmi2[A-Z]\w*)\s*(?:\(|=)", body))


# (file, pattern whose group 1 is a stated number of exported functions)
EXPORT_COUNTS = [
    ("fmu-tests/README.md", r"check the (\d+)\s+exports"),
    ("README.md", r"one guard per C function, (\d+)\s+exports"),
    ("README.md", r"exports the (\d+)\s+FMI 2\.0 functions"),
    ("crates/fmi-export/src/ffi.rs", r"Exports the (\d+) FMI 2\.0 functions"),
    ("crates/fmi-export/src/lib.rs", r"exports the (\d+) common, Co-Simulation and Model Exchange"),
    ("ARCHITECTURE.md", r"`ffi` \(the (\d+) exported functions"),
    ("docs/fmi.md", r"exports all (\d+) FMI 2\.0 functions"),
]


def test_layer_table_has_the_fmi2_functions():
    names = layer_exports()
    # FMI 2.0 defines 25 common, 9 Co-Simulation and 10 Model Exchange functions.
    assert len(names) == 44, sorted(names)
    assert {"fmi2DoStep", "fmi2NewDiscreteStates", "fmi2GetNominalsOfContinuousStates"} <= names


@pytest.mark.parametrize("path,pattern", EXPORT_COUNTS)
def test_stated_export_counts_match_the_layer(path, pattern):
    text = " ".join((ROOT / path).read_text().split())
    found = [int(n) for n in re.findall(pattern, text)]
    assert found, f"{path} no longer states the count ({pattern}): update EXPORT_COUNTS"
    assert set(found) == {len(layer_exports())}, (path, found)


# ---------------------------------------------------------------------------
# no citation of the outside specification
# ---------------------------------------------------------------------------

def test_nothing_cites_the_outside_specification():
    """The specification this project was written from now lives in docs/; no tracked file
    points to the folder it came from."""
    folder = "shared"  # spelled apart so that this file does not match itself
    r = subprocess.run(["git", "grep", "-n", "-I", "-F",
                        "-e", f"{folder}/spec", "-e", f"../{folder}"],
                       cwd=ROOT, capture_output=True, text=True)
    if r.returncode not in (0, 1):
        pytest.skip(f"not a git checkout: {r.stderr.strip()}")
    assert r.stdout == ""
