"""The FMUs' documentation pages (documentation/index.html inside each archive) as web pages:
each is rendered in headless Chromium (Debian's `chromium`, installed by
scripts/setup-system.sh) and saved as a full-page screenshot in target/doc-screenshots/. A page
fails on a console error, an in-page link without its target, content wider than the viewport,
or an equation that is not MathML."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import pytest

import support
from metrics import REPORT

ROOT = Path(__file__).resolve().parents[1]
SHOTS = ROOT / "target" / "doc-screenshots"
WIDTH = 1024
_LINES: list[str] = []

# Runs first in <head>: records errors and console.error calls, and after load writes what the
# test needs into the DOM as JSON (read back with --dump-dom).
PROBE = """<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(String(e.message || e.target && e.target.src || e)), true);
const __ce = console.error; console.error = (...a) => { window.__errors.push(a.join(' ')); __ce(...a); };
window.addEventListener('load', () => {
  const links = [...document.querySelectorAll('a[href^="#"]')].map(a => a.getAttribute('href').slice(1));
  const broken = links.filter(id => !document.getElementById(decodeURIComponent(id)));
  const math = [...document.querySelectorAll('math')];
  const mathWidth = math.length ? Math.max(...math.map(m => m.getBoundingClientRect().width)) : 0;
  const out = document.createElement('pre');
  out.id = '__probe';
  out.textContent = JSON.stringify({
    errors: window.__errors, links: links.length, broken,
    scrollWidth: document.documentElement.scrollWidth, innerWidth: window.innerWidth,
    height: document.documentElement.scrollHeight, math: math.length, mathWidth,
    mathRendered: math.length ? math.every(m => m.getBoundingClientRect().height > 0) : true,
    bodyMaxWidth: getComputedStyle(document.body).maxWidth,
    annotationsHidden: [...document.querySelectorAll('annotation')].every(a => a.getBoundingClientRect().height === 0),
  });
  document.body.appendChild(out);
});
</script>"""


def _chromium() -> str:
    exe = shutil.which("chromium")
    if exe is None:
        pytest.fail("chromium is needed (scripts/setup-system.sh installs it)")
    return exe


def _run(args: list[str], profile: str) -> subprocess.CompletedProcess:
    cmd = [_chromium(), "--headless", "--no-sandbox", "--disable-gpu",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--no-first-run", f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0",
           *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def _page(fmu: Path, tmp: Path) -> Path:
    """Extracts the archive's documentation folder (the page and its stylesheet) as a user's
    tool would, and returns the page."""
    with zipfile.ZipFile(fmu) as z:
        docs = [n for n in z.namelist() if n.startswith("documentation/")]
        # the main page, its stylesheet and the page of the reference material it links
        assert sorted(docs) == ["documentation/fmi-ls-ref.html", "documentation/index.html",
                                "documentation/style.css"], docs
        z.extractall(tmp, members=docs)
    return tmp / "documentation" / "index.html"


@pytest.fixture(scope="module", autouse=True)
def _report():
    yield
    if _LINES:
        REPORT["Documentation pages in headless Chromium"] = list(_LINES)


@pytest.mark.parametrize("which", ["controller_fmu", "plant_fmu", "CraneController-3.0",
                                   "CranePlant-3.0"])
def test_documentation_page_renders_cleanly(which, request, tmp_path):
    """Each archive's page, the FMI 2.0 and the FMI 3.0 ones (rendered from one template)."""
    if which.endswith("-3.0"):
        fmu = support.fmi3_fmu(which.removesuffix("-3.0"))
        label = f"fmi3/{fmu.name}"
    else:
        fmu = request.getfixturevalue(which)
        label = fmu.name
    page = _page(fmu, tmp_path)
    html = page.read_text()
    # Equations are MathML; the old Unicode <pre> blocks are gone (only code examples remain).
    assert "<math" in html
    # FMI-LS-REF recommends that the main page link the reference material's page
    assert 'href="fmi-ls-ref.html"' in html
    for pre in re.findall(r"<pre>(.*?)</pre>", html, flags=re.S):
        assert not re.search("[θξφζμ]", pre), f"an equation left in a <pre> block: {pre[:80]}"
    probe_page = page.with_name("probe.html")
    probe_page.write_text(html.replace("<head>", "<head>\n" + PROBE, 1))
    profile = tempfile.mkdtemp(prefix="chromium-profile-")
    try:
        dom = _run([f"--window-size={WIDTH},900", "--dump-dom", probe_page.as_uri()], profile)
        m = re.search(r'<pre id="__probe">(.*?)</pre>', dom.stdout, flags=re.S)
        assert m, f"no probe in the rendered page; stderr: {dom.stderr[-2000:]}"
        probe = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&")
                           .replace("&lt;", "<").replace("&gt;", ">"))
        console = [l for l in dom.stderr.splitlines()
                   if "CONSOLE" in l and ("ERROR" in l or "Uncaught" in l)]
        SHOTS.mkdir(parents=True, exist_ok=True)
        shot = SHOTS / f"{label.replace('/', '_').removesuffix('.fmu')}.png"
        if shot.exists():
            shot.unlink()
        height = int(probe["height"]) + 20
        # The clean page (no probe) as the user sees it, as tall as its content.
        _run([f"--window-size={WIDTH},{height}", "--hide-scrollbars", f"--screenshot={shot}",
              page.as_uri()], profile)
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    _LINES.append(f"{label}: {probe['links']} in-page links, {probe['math']} MathML "
                  f"equations, page {probe['scrollWidth']} x {probe['height']} px at viewport "
                  f"width {probe['innerWidth']}; screenshot {shot.relative_to(ROOT)}")
    assert not probe["errors"], probe["errors"]
    assert not console, console
    assert probe["links"] >= 8, probe
    assert not probe["broken"], f"in-page links without a target: {probe['broken']}"
    assert probe["scrollWidth"] <= probe["innerWidth"], (
        f"content {probe['scrollWidth']} px wide in a {probe['innerWidth']} px viewport")
    assert probe["math"] >= 3 and probe["mathRendered"], probe
    # The packed stylesheet is found and applied (style.css sets max-width: 60em), and the
    # LaTeX source kept in each equation's annotation is not shown.
    assert probe["bodyMaxWidth"] != "none", probe
    assert probe["annotationsHidden"], probe
    assert shot.exists() and shot.stat().st_size > 10_000, "no screenshot"
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("model", ["CraneController", "CranePlant"])
def test_the_reference_material_page_renders_and_states_every_tolerance(model, tmp_path):
    """documentation/fmi-ls-ref.html renders without console errors and its tolerance table has
    a row per experiment and signal of the packed validation.exp, with the tolerance it states."""
    import xml.etree.ElementTree as ET
    fmu = support.FMU_DIR / f"{model}.fmu"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp_path, members=[n for n in z.namelist() if n.startswith("documentation/")])
        exp = ET.fromstring(z.read("extra/org.fmi-standard.fmi-ls-ref/validation.exp"))
    page = tmp_path / "documentation" / "fmi-ls-ref.html"
    profile = tempfile.mkdtemp(prefix="chromium-profile-")
    try:
        dom = _run(["--dump-dom", page.as_uri()], profile)
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    console = [l for l in dom.stderr.splitlines()
               if "CONSOLE" in l and ("ERROR" in l or "Uncaught" in l)]
    assert not console, console
    rows = set(re.findall(r"<tr><td>(\w+)</td><td><code>(\w+)</code></td><td>[^<]*</td>"
                          r"<td>([^<]+)</td>", dom.stdout))
    stated = {(e.get("name"), t.get("variable"), t.get("absolute"))
              for e in exp.iter("Experiment") for t in e.iter("Tolerance")}
    assert stated and {(c, v, float(a)) for c, v, a in stated} == {
        (c, v, float(a)) for c, v, a in rows}, (stated, rows)


def test_the_checks_catch_a_broken_page(plant_fmu, tmp_path):
    """Negative control: a page with a dangling in-page link, a script error and a too-wide
    block fails each check."""
    page = _page(plant_fmu, tmp_path)
    html = page.read_text().replace(
        "</body>", '<a href="#nowhere">x</a><div style="width:3000px">wide</div>'
                   "<script>undefined_function();</script></body>")
    bad = page.with_name("bad.html")
    bad.write_text(html.replace("<head>", "<head>\n" + PROBE, 1))
    profile = tempfile.mkdtemp(prefix="chromium-profile-")
    try:
        dom = _run([f"--window-size={WIDTH},900", "--dump-dom", bad.as_uri()], profile)
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    m = re.search(r'<pre id="__probe">(.*?)</pre>', dom.stdout, flags=re.S)
    probe = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&")
                       .replace("&lt;", "<").replace("&gt;", ">"))
    assert probe["broken"] == ["nowhere"]
    assert probe["scrollWidth"] > probe["innerWidth"]
    assert any("undefined_function" in e for e in probe["errors"]), probe["errors"]


def test_pages_are_rendered_from_their_latex(tmp_path):
    """Each page carries every equation's LaTeX as its MathML annotation, and the committed
    MathML is scripts/render-docs.py's rendering of that LaTeX, the displayed equations' LaTeX
    copied by name from docs/: an edited annotation whose MathML was not rendered again, a `$...$`
    left unrendered, a displayed equation without a name or with a name docs/ lacks, or an
    equation edited in docs/ without rendering the pages again, fails --check."""
    repo = Path(__file__).resolve().parent.parent
    docs = repo / "modelDescription" / "documentation"
    script = repo / "scripts" / "render-docs.py"

    def check(name: str, broken_page: str | None = None,
              broken_docs: tuple[str, str] | None = None) -> subprocess.CompletedProcess:
        """--check of a copy of the script, the pages and docs/, one of them changed."""
        work = tmp_path / "copy"
        shutil.rmtree(work, ignore_errors=True)
        (work / "scripts").mkdir(parents=True)
        shutil.copy(script, work / "scripts" / script.name)
        shutil.copytree(docs, work / "modelDescription" / "documentation")
        shutil.copytree(repo / "docs", work / "docs")
        if broken_page is not None:
            (work / "modelDescription" / "documentation" / name).write_text(broken_page)
        if broken_docs is not None:
            md = work / "docs" / "controller.md"
            text = md.read_text()
            assert broken_docs[0] in text
            md.write_text(text.replace(broken_docs[0], broken_docs[1], 1))
        return subprocess.run([sys.executable, str(work / "scripts" / script.name), "--check"],
                              capture_output=True, text=True)

    r = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert check("CranePlant.html").returncode == 0  # the copy itself is in order
    for name in ("CraneController.html", "CranePlant.html"):
        page = (docs / name).read_text()
        tex = re.findall(r'<annotation encoding="application/x-tex">(.*?)</annotation>', page, re.S)
        assert len(tex) == page.count("<math"), f"{name}: an equation without its LaTeX"
        named = re.findall(r'<math\b[^>]*\sdata-eq="([\w-]+)"', page)
        assert named, f"{name}: no displayed equation comes from docs/"
        first = f' data-eq="{named[0]}"'
        # Negative controls on a copy: an edited annotation, an unrendered equation; on the
        # smaller page also a displayed equation stripped of its name, a name docs/ does not
        # define and a displayed equation written into the page.
        broken_pages = [page.replace(f">{tex[0]}</annotation>", f">{tex[0]} + 1</annotation>", 1),
                        page.replace("</body>", "<p>$x^2$</p></body>", 1)]
        if name == "CranePlant.html":
            broken_pages += [page.replace(first, "", 1),
                             page.replace(first, ' data-eq="no-such-equation"', 1),
                             page.replace("</body>", "<p>$$x^2$$</p></body>", 1)]
        for broken in broken_pages:
            assert broken != page
            r = check(name, broken_page=broken)
            assert r.returncode == 1, r.stdout + r.stderr
    # An equation edited in docs/ but not rendered into the pages.
    r = check("CranePlant.html", broken_docs=("\\ddot{\\theta} = -\\frac{\\ddot{x}\\cos\\theta",
                                               "\\ddot{\\theta} = +\\frac{\\ddot{x}\\cos\\theta"))
    assert r.returncode == 1 and "CranePlant.html" in r.stdout, r.stdout + r.stderr
