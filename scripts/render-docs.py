"""Renders the FMUs' documentation templates from their sources.

modelDescription/documentation/src/NAME.src.html is the page as it is written: HTML with the
equations in LaTeX, $$...$$ for a displayed equation and $...$ inline. This writes
modelDescription/documentation/NAME.html with every equation turned into MathML (latex2mathml),
which browsers render natively and offline; fmi-md then fills in the variable table at build
time. fmu-tests/test_docs.py checks that the committed templates are this script's output.

    .venv/bin/python scripts/render-docs.py          # rewrite the templates
    .venv/bin/python scripts/render-docs.py --check  # exit 1 if one is out of date
"""
import re
import sys
from pathlib import Path

from latex2mathml.converter import convert

DOCS = Path(__file__).resolve().parent.parent / "modelDescription" / "documentation"


def tex(m):
    return m.group(1).strip().replace("&gt;", ">").replace("&lt;", "<")


def render(src: str) -> str:
    src = re.sub(r"\$\$(.+?)\$\$", lambda m: convert(tex(m), display="block"), src, flags=re.S)
    return re.sub(r"\$(.+?)\$", lambda m: convert(tex(m)), src, flags=re.S)


def main(check: bool) -> int:
    stale = []
    for source in sorted((DOCS / "src").glob("*.src.html")):
        target = DOCS / source.name.replace(".src.html", ".html")
        page = render(source.read_text())
        if check:
            if not target.exists() or target.read_text() != page:
                stale.append(target.name)
        else:
            target.write_text(page)
    if stale:
        print("out of date (run scripts/render-docs.py):", ", ".join(stale))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main("--check" in sys.argv[1:]))
