"""Renders the equations of the FMUs' documentation pages into MathML, in place.

modelDescription/documentation/NAME.html is the one file of a page: HTML in which every
equation is MathML (latex2mathml), which browsers render natively and offline, and carries its
LaTeX source as `<annotation encoding="application/x-tex">`. So the LaTeX is the source and the
MathML is derived from it, in the same file:

- to change an equation, edit the LaTeX in its annotation and run this script;
- to add one, write `$$...$$` (displayed) or `$...$` (inline) in the page and run this script.

fmi-md fills in the variable table at build time. `--check` (run by
fmu-tests/test_documentation.py) fails if a page is not this script's output, that is if a
`$...$` is left unrendered or an annotation was edited without the MathML following.

    .venv/bin/python scripts/render-docs.py          # render the pages in place
    .venv/bin/python scripts/render-docs.py --check  # exit 1 if one is out of date
"""
import html
import re
import sys
from pathlib import Path

from latex2mathml.converter import convert

DOCS = Path(__file__).resolve().parent.parent / "modelDescription" / "documentation"
PAGES = ("CraneController.html", "CranePlant.html")

# A rendered equation (its annotation holds the source), or one not yet rendered.
EQUATION = re.compile(
    r'(?P<math><math\b(?P<attrs>[^>]*)>(?:(?!</math>).)*?'
    r'<annotation encoding="application/x-tex">(?P<tex>.*?)</annotation>\s*</semantics></math>)'
    r"|\$\$(?P<block>.+?)\$\$"
    r"|\$(?P<inline>.+?)\$",
    flags=re.S,
)


def mathml(tex: str, display: bool) -> str:
    """The MathML of `tex`, with `tex` kept as its annotation."""
    tex = tex.strip()
    out = convert(tex, display="block" if display else "inline")
    head, sep, rest = out.partition(">")
    body, close = rest.rsplit("</math>", 1)[0], "</math>"
    return (f"{head}{sep}<semantics><mrow>{body}</mrow>"
            f'<annotation encoding="application/x-tex">{html.escape(tex, quote=False)}'
            f"</annotation></semantics>{close}")


def render_equation(m: re.Match) -> str:
    if m.group("math") is not None:
        return mathml(html.unescape(m.group("tex")), 'display="block"' in m.group("attrs"))
    if m.group("block") is not None:
        return mathml(html.unescape(m.group("block")), True)
    return mathml(html.unescape(m.group("inline")), False)


def render(page: str) -> str:
    return EQUATION.sub(render_equation, page)


def main(check: bool) -> int:
    stale = []
    for name in PAGES:
        path = DOCS / name
        page = path.read_text()
        out = render(page)
        if check:
            if out != page:
                stale.append(name)
        elif out != page:
            path.write_text(out)
    if stale:
        print("out of date (run scripts/render-docs.py):", ", ".join(stale))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main("--check" in sys.argv[1:]))
