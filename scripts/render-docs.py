"""Renders the equations of the FMUs' documentation pages into MathML, in place.

modelDescription/documentation/NAME.html is HTML in which every equation is MathML
(latex2mathml), which browsers render natively and offline, and carries its LaTeX source as
`<annotation encoding="application/x-tex">`.

Displayed equations have one home, docs/*.md (see docs/README.md): each is a ```math block there
after a line `<!-- eq: NAME -->`, and a page's displayed equation is `<math ... data-eq="NAME">`,
whose LaTeX this script copies from docs/. Inline math (symbols in the prose) belongs to the page.

- to change a displayed equation, edit it in docs/ and run this script;
- to show one in a page, write `$$eq:NAME$$` there and run this script;
- to change inline math, edit the LaTeX in its annotation (or write `$...$`) and run this script.

fmi-md fills in the variable table at build time. `--check` (run by
fmu-tests/test_documentation.py) fails if a page is not this script's output: a `$...$` left
unrendered, an annotation edited without the MathML following, a displayed equation that differs
from docs/ or has no `data-eq` (a second, hand-kept copy), or a name docs/ does not define.

    .venv/bin/python scripts/render-docs.py          # render the pages in place
    .venv/bin/python scripts/render-docs.py --check  # exit 1 if one is out of date
"""
import html
import re
import sys
from pathlib import Path

from latex2mathml.converter import convert

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "modelDescription" / "documentation"
PAGES = ("CraneController.html", "CranePlant.html")
EQUATION_SOURCES = ROOT / "docs"

# A named displayed equation in docs/*.md.
NAMED = re.compile(r"^<!-- eq: (?P<name>[\w-]+) -->\n```math\n(?P<tex>.*?)\n```$", flags=re.S | re.M)


def docs_equations() -> dict[str, str]:
    """{name: LaTeX} of every named equation in docs/*.md; a name defined twice is an error."""
    found: dict[str, str] = {}
    for md in sorted(EQUATION_SOURCES.glob("*.md")):
        for m in NAMED.finditer(md.read_text()):
            name = m.group("name")
            if name in found:
                raise SystemExit(f"equation {name!r} is defined twice in docs/ (again in {md.name})")
            found[name] = m.group("tex").strip()
    return found

# A rendered equation (its annotation holds the source), or one not yet rendered.
EQUATION = re.compile(
    r'(?P<math><math\b(?P<attrs>[^>]*)>(?:(?!</math>).)*?'
    r'<annotation encoding="application/x-tex">(?P<tex>.*?)</annotation>\s*</semantics></math>)'
    r"|\$\$eq:(?P<named>[\w-]+)\$\$"
    r"|\$\$(?P<block>.+?)\$\$"
    r"|\$(?P<inline>.+?)\$",
    flags=re.S,
)


def mathml(tex: str, display: bool, name: str | None = None) -> str:
    """The MathML of `tex`, with `tex` kept as its annotation (and `name` as data-eq)."""
    tex = tex.strip()
    out = convert(tex, display="block" if display else "inline")
    head, sep, rest = out.partition(">")
    if name is not None:
        head += f' data-eq="{name}"'
    body, close = rest.rsplit("</math>", 1)[0], "</math>"
    return (f"{head}{sep}<semantics><mrow>{body}</mrow>"
            f'<annotation encoding="application/x-tex">{html.escape(tex, quote=False)}'
            f"</annotation></semantics>{close}")


NAME_ATTR = re.compile(r'\sdata-eq="(?P<name>[\w-]+)"')


def render(page: str, equations: dict[str, str], problems: list[str]) -> str:
    """The page with every equation rendered; a displayed equation without a name in docs/ is
    appended to `problems`."""

    def named(name: str) -> str:
        if name not in equations:
            problems.append(f"no equation {name!r} in docs/")
            return f"$$eq:{name}$$"
        return mathml(equations[name], True, name)

    def render_equation(m: re.Match) -> str:
        if m.group("math") is not None:
            attrs = m.group("attrs")
            tex = html.unescape(m.group("tex"))
            display = 'display="block"' in attrs
            name = NAME_ATTR.search(attrs)
            if name is not None:
                return named(name.group("name"))
            if display:
                problems.append(f"a displayed equation without data-eq (its home is docs/): {tex}")
            return mathml(tex, display)
        if m.group("named") is not None:
            return named(m.group("named"))
        if m.group("block") is not None:
            tex = html.unescape(m.group("block"))
            problems.append(f"a displayed equation written in the page (write it in docs/): {tex}")
            return mathml(tex, True)
        return mathml(html.unescape(m.group("inline")), False)

    return EQUATION.sub(render_equation, page)


def main(check: bool) -> int:
    stale = []
    equations = docs_equations()
    problems: list[str] = []
    for name in PAGES:
        path = DOCS / name
        page = path.read_text()
        out = render(page, equations, problems)
        if check:
            if out != page:
                stale.append(name)
        elif out != page:
            path.write_text(out)
    for p in problems:
        print(p)
    if stale:
        print("out of date (run scripts/render-docs.py):", ", ".join(stale))
    return 1 if stale or problems else 0


if __name__ == "__main__":
    sys.exit(main("--check" in sys.argv[1:]))
