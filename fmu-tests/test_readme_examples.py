"""README.md's shell examples, run as a user would and compared with what the README shows.

Every fenced `sh` block of README.md is run, command by command, in one scratch folder (a later
example may read an earlier one's output), with `target` linked to this checkout's build, so the
commands run exactly as written from the repository root. Files a block reads are written from
the README's own fenced blocks whose first line names them (`# my_run.toml ...`).

What the README shows directly under an `sh` block (only blank lines between) is what its last
command must produce: a plain fenced block is compared with what the command printed, a
Markdown table with what it printed or the text files it wrote; every shown line must appear,
in order, `...` standing for lines left out. Only figures that measure the machine (wall time,
throughput) are masked, by the patterns in `MACHINE_FIGURES`.

A block that is not run is listed in `NOT_RUN` by its section heading, with the reason; the test
fails for a listed block that no longer exists, so the list cannot go stale.

The same runs also guard every output against unintended change: the fingerprint of each printout
and each file they write is compared with fixtures/outputs-baseline.json (see the section "Every
output unchanged" below).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shlex
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from support import REPO_ROOT

README = REPO_ROOT / "README.md"
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", REPO_ROOT / "target"))

# section heading -> why its sh blocks are not run here
NOT_RUN = {
    "Two commands": "the main job and the whole suite: scripts/test.sh is this run itself, "
                    "and the main job's table is the `paper` example compared below",
}

# Figures of the machine, not of the product: masked in shown and printed lines alike.
MACHINE_FIGURES = [
    re.compile(r"(?<=\bin )\d+(?:\.\d+)? m?s\b"),      # "300 evaluations in 29.7 s", "in 140.87 ms"
    re.compile(r"(?<=\bwall time )\d+(?:\.\d+)? s\b"),  # a sweep's summary line
    re.compile(r"\d+(?:\.\d+)? runs/s\b"),              # throughput
    re.compile(r"(?<=\bon )\d+(?= threads?\b)"),         # the machine's core count
    re.compile(r'(?<= time=")\d+(?:\.\d+)?(?=")'),        # JUnit's wall time per test
]


@dataclass
class Block:
    heading: str
    lang: str
    line: int
    lines: list[str]
    shown: list[str] = field(default_factory=list)  # what the README shows under it
    shown_kind: str = ""  # "output" (plain fence) or "table" (Markdown table)


def parse(text: str) -> list[Block]:
    """The fenced blocks, each with the output or table shown right under an `sh` block."""
    blocks: list[Block] = []
    lines = text.splitlines()
    heading = ""
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("#"):
            heading = line.lstrip("#").strip()
        if line.startswith("```"):
            lang, start = line[3:].strip(), i + 1
            i += 1
            while not lines[i].startswith("```"):
                i += 1
            blocks.append(Block(heading, lang, start + 1, lines[start:i]))
        i += 1
    # pair each sh block with what follows it
    for b in blocks:
        if b.lang != "sh":
            continue
        j = b.line - 1 + len(b.lines) + 1  # the line after the closing fence
        while j < len(lines) and not lines[j].strip():
            j += 1
        if j < len(lines) and lines[j].strip() == "```":
            k = j + 1
            while not lines[k].startswith("```"):
                k += 1
            b.shown, b.shown_kind = lines[j + 1:k], "output"
        elif j < len(lines) and lines[j].startswith("|"):
            k = j
            while k < len(lines) and lines[k].startswith("|"):
                k += 1
            # the header and its |---| rule are the table's; its data rows are the output
            b.shown = [r for r in lines[j:k] if not re.fullmatch(r"\|[-:| ]+\|", r)]
            b.shown_kind = "table"
    return blocks


def commands(block: Block) -> list[str]:
    joined = "\n".join(block.lines).replace("\\\n", " ")
    out = []
    for line in joined.splitlines():
        line = re.split(r"\s#\s", line, maxsplit=1)[0].strip()
        if line and not line.startswith("#"):
            out.append(line)
    return out


def mask(line: str) -> str:
    line = line.rstrip()
    for pattern in MACHINE_FIGURES:
        line = pattern.sub("<machine>", line)
    return line


def missing_lines(shown: list[str], got: list[str]) -> list[str]:
    """The shown lines that do not appear in `got` in order (`...` skips any number)."""
    got = [mask(g) for g in got]
    pos, missing = 0, []
    for s in shown:
        if s.strip() in ("...", "…"):
            continue
        want = mask(s)
        try:
            pos = got.index(want, pos) + 1
        except ValueError:
            missing.append(s)
    return missing


BLOCKS = parse(README.read_text())
SH = [b for b in BLOCKS if b.lang == "sh"]


def _written_files(blocks: list[Block], into: Path) -> None:
    for b in blocks:
        m = re.match(r"#\s*(\S+\.(?:toml|json))\b", b.lines[0]) if b.lines else None
        if m:
            (into / m.group(1)).write_text("\n".join(b.lines) + "\n")


def _text_files(folder: Path, since: float) -> list[str]:
    lines: list[str] = []
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.suffix in (".md", ".txt") and p.stat().st_mtime >= since:
            lines += p.read_text().splitlines()
    return lines


def test_the_readme_has_examples_to_run():
    run = [b for b in SH if b.heading not in NOT_RUN]
    assert len(run) >= 5, [b.heading for b in SH]
    assert sum(1 for b in run if b.shown) >= 4, "few examples show what they print"
    for heading in NOT_RUN:
        assert any(b.heading == heading for b in SH), f"NOT_RUN lists {heading!r}: no such block"


def test_the_parser_pairs_outputs_and_masks_only_machine_figures():
    text = ("## A\n```sh\ncmd --a 1 \\\n  --b 2   # note\n```\n\n```\nline 1\n...\nline 3\n```\n"
            "## B\n```sh\nother\n```\n\n| x | y |\n|---|--:|\n| 1 | 2 |\n\nprose\n")
    a, b = [x for x in parse(text) if x.lang == "sh"]
    assert commands(a) == ["cmd --a 1    --b 2"]
    assert a.shown == ["line 1", "...", "line 3"] and a.shown_kind == "output"
    assert b.shown == ["| x | y |", "| 1 | 2 |"] and b.shown_kind == "table"
    assert missing_lines(a.shown, ["line 1", "x", "y", "line 3"]) == []
    assert missing_lines(a.shown, ["line 3", "line 1"]) == ["line 3"]
    assert mask("300 evaluations in 29.7 s on 2 threads") == \
        "300 evaluations in <machine> on <machine> threads"
    assert missing_lines(["tuned 10.839 s"], ["tuned 10.840 s"]) == ["tuned 10.839 s"]


def _block_id(block: Block) -> str:
    same = [b for b in SH if b.heading == block.heading]
    slug = re.sub(r"[^a-z0-9]+", "-", block.heading.lower()).strip("-")
    return slug if len(same) == 1 else f"{slug}-{same.index(block) + 1}"


RUN = [b for b in SH if b.heading not in NOT_RUN]


@dataclass
class Ran:
    """One block's run: what each command printed, and when the block started."""
    printed: list[list[str]]
    start: float


_RAN: dict[int, Ran] = {}


def _folder(tmp_path_factory) -> Path:
    folder = tmp_path_factory.getbasetemp() / "readme-examples"
    if not folder.exists():
        folder.mkdir()
        (folder / "target").symlink_to(TARGET)
        _written_files(BLOCKS, folder)
    return folder


def _run(block: Block, folder: Path) -> Ran:
    """Runs a block once per session: the outputs check below reuses the examples' runs."""
    if block.line in _RAN:
        return _RAN[block.line]
    cmds = commands(block)
    assert cmds, f"README line {block.line}: an empty sh block"
    ran = Ran([], time.time() - 1)
    for cmd in cmds:
        done = subprocess.run(shlex.split(cmd), capture_output=True, text=True, timeout=900,
                              cwd=folder)
        assert done.returncode == 0, f"README line {block.line}: {cmd}\n{done.stdout}\n{done.stderr}"
        ran.printed.append(done.stdout.splitlines())
    _RAN[block.line] = ran
    return ran


@pytest.mark.parametrize("block", RUN, ids=_block_id)
def test_readme_example(block: Block, tmp_path_factory):
    folder = _folder(tmp_path_factory)
    ran = _run(block, folder)
    cmds = commands(block)
    printed = ran.printed[-1]
    if not block.shown:
        return
    got = printed if block.shown_kind == "output" else printed + _text_files(folder, ran.start)
    missing = missing_lines(block.shown, got)
    assert not missing, (f"README line {block.line}: `{cmds[-1]}` does not show these lines "
                         f"(in this order):\n" + "\n".join(missing) +
                         "\n--- it printed:\n" + "\n".join(printed))


# --- Every output unchanged -------------------------------------------------------------------
#
# A refactoring must not change what the product writes. The fingerprints of everything the
# README's examples print and write (the `paper` tables and CSVs, simulate, the sweeps, envelope,
# tune, softstart) are committed in BASELINE, captured from the build named in its "commit".
# Masked before hashing, and only these: the figures of the machine (MACHINE_FIGURES, the same
# masks as above) and GUIDs (`{8-4-4-4-12}`), which change whenever a model description does.
# An intended change of an output is recorded with UPDATE_OUTPUT_BASELINE=1, and its commit says
# why.

BASELINE = Path(__file__).parent / "fixtures" / "outputs-baseline.json"
GUID = re.compile(r"\{[0-9a-fA-F]{8}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{12}\}")
# Files whose bytes are not the product's figures: the FMU copies a run keeps are checked by the
# FMU tests, and their zip timestamps and GUIDs change by design.
NOT_FINGERPRINTED = {".fmu"}


def _normalized(data: bytes) -> bytes:
    try:
        text = data.decode()
    except UnicodeDecodeError:
        return data
    # the CLI names the FMUs it loaded by absolute path: the checkout's place is not an output
    text = text.replace(str(TARGET.resolve()), "<target>").replace(str(REPO_ROOT), "<checkout>")
    return "\n".join(GUID.sub("{GUID}", mask(line)) for line in text.splitlines()).encode()


def _digest(data: bytes) -> str:
    return hashlib.sha256(_normalized(data)).hexdigest()


def fingerprints(folder: Path) -> dict[str, str]:
    """sha256 of every (normalized) output: each command's printout and each file written."""
    out: dict[str, str] = {}
    for b in RUN:
        for cmd, printed in zip(commands(b), _RAN[b.line].printed):
            out[f"stdout: {cmd}"] = _digest("\n".join(printed).encode())
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder)
        if (p.is_file() and not p.is_symlink() and rel.parts[0] != "target"
                and p.suffix not in NOT_FINGERPRINTED):
            out[f"file: {rel}"] = _digest(p.read_bytes())
    return out


def test_every_output_is_unchanged_since_the_baseline(tmp_path_factory):
    folder = _folder(tmp_path_factory)
    for b in RUN:
        _run(b, folder)
    got = fingerprints(folder)
    if os.environ.get("UPDATE_OUTPUT_BASELINE") == "1":
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, cwd=REPO_ROOT).stdout.strip()
        BASELINE.write_text(json.dumps({"commit": commit, "outputs": got}, indent=1,
                                       sort_keys=True) + "\n")
        pytest.skip(f"wrote {BASELINE.name} from {commit}")
    want = json.loads(BASELINE.read_text())
    changed = sorted(k for k in want["outputs"] if k in got and got[k] != want["outputs"][k])
    gone = sorted(set(want["outputs"]) - set(got))
    new = sorted(set(got) - set(want["outputs"]))
    assert not (changed or gone or new), (
        f"outputs differ from those of {want['commit']}:\n changed: {changed}\n"
        f" no longer written: {gone}\n new: {new}")


def test_the_fingerprint_masks_only_machine_figures_and_guids():
    a = b"tuned in 29.7 s, 812 runs/s\nguid {3c52b01e-a602-4310-b4a8-8919be259560}\nF 1.5\n"
    b = b"tuned in 3.1 s, 99 runs/s\nguid {b6e563b0-e063-4d3f-8d67-33b826e05dce}\nF 1.5\n"
    assert _digest(a) == _digest(b)
    assert _digest(a) != _digest(a.replace(b"F 1.5", b"F 1.6"))
    assert _digest(a) != _digest(a.replace(b"guid", b"GUID"))
    here = f"FMUs: {TARGET.resolve()}/fmu/CranePlant.fmu\n20000 steps in 140.87 ms on 2 threads\n"
    there = "FMUs: /elsewhere/target/fmu/CranePlant.fmu\n20000 steps in 99.10 ms on 8 threads\n"
    assert _digest(here.encode()) == _digest(here.replace("140.87", "7.5").replace("2 t", "8 t").encode())
    assert _digest(here.encode()) != _digest(there.encode())  # another path is another output
