"""Write a benchmark's tables into ``docs/performance.md`` so the page cannot drift from the code.

Each benchmark owns one section of the page, fenced by ``<!-- BEGIN name -->`` and
``<!-- END name -->``; running the benchmark with ``--write`` replaces that section (or appends
it the first time) and leaves every other section alone:

    from _report import write_section
    write_section("gesture_speed", "Gesture recognition speed",
                  command="python benchmarks/gesture_speed.py --write",
                  machine=machine(), body=markdown_table)
"""

from __future__ import annotations

import argparse
import math
import re
import shlex
import sys
from collections.abc import Sequence
from datetime import date
from pathlib import Path

__all__ = ["PERFORMANCE_MD", "add_write_option", "invocation", "markdown_table", "pct", "sig", "write_section"]

PERFORMANCE_MD = Path(__file__).resolve().parents[1] / "docs" / "performance.md"

_HEADER = """# Performance and accuracy

Every table on this page is written by the benchmark that measures it (the command above each
table regenerates it, with `--write`). The machine is named in each section: figures on a shared
2-core machine vary by tens of percent between runs, so speed is given as ratios against a peer
measured in the same run.
"""


def add_write_option(parser: argparse.ArgumentParser) -> None:
    """The ``--write`` flag every benchmark takes (its tables into docs/performance.md)."""
    parser.add_argument("--write", action="store_true", help="also write the tables into docs/performance.md")


def invocation(argv: Sequence[str] | None = None) -> str:
    """The command line that ran this benchmark, as a reader would type it from the checkout."""
    script = Path(sys.argv[0]).resolve()
    try:
        shown = script.relative_to(PERFORMANCE_MD.parents[1]).as_posix()
    except ValueError:
        shown = script.name
    args = list(sys.argv[1:] if argv is None else argv)
    return shlex.join(["python", shown, *args])


def pct(xs: Sequence[float], q: float) -> float:
    """The ``q``-th percentile (0-100) of ``xs``: the nearest sample, no interpolation."""
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(q / 100 * (len(s) - 1))))]


def p50_p99_us(xs: Sequence[float]) -> str:
    """``xs`` (seconds) as "p50 ... µs, p99 ... µs"."""
    return f"p50 {pct(xs, 50) * 1e6:.0f} µs, p99 {pct(xs, 99) * 1e6:.0f} µs"


def sig(x: float, digits: int = 3) -> str:
    """``x`` to ``digits`` significant figures, never in exponent form (12345 -> "12,300", 0.01234 -> "0.0123")."""
    if not math.isfinite(x) or x == 0:
        return f"{x:g}"
    places = digits - 1 - math.floor(math.log10(abs(x)))
    return f"{round(x, places):,.{max(0, places)}f}"


def markdown_table(header: list[str], rows: list[list[object]]) -> str:
    """A GitHub markdown table from a header and rows (cells are turned into text)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def write_section(name: str, title: str, *, command: str, machine: str, body: str, path: Path = PERFORMANCE_MD) -> Path:
    """Replace (or append) the section ``name`` of the performance page; returns the page path."""
    if not re.fullmatch(r"[a-z0-9_-]+", name):
        raise ValueError(f"section name {name!r}: lower-case letters, digits, '_' and '-' only")
    block = (
        f"<!-- BEGIN {name} -->\n## {title}\n\n"
        f"Reproduce: `{command}` ({date.today().isoformat()}; {machine})\n\n"
        f"{body.strip()}\n<!-- END {name} -->"
    )
    text = path.read_text(encoding="utf-8") if path.exists() else _HEADER
    pattern = re.compile(rf"<!-- BEGIN {re.escape(name)} -->.*?<!-- END {re.escape(name)} -->", re.S)
    if pattern.search(text):
        text = pattern.sub(lambda _m: block, text, count=1)
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text if text.endswith("\n") else text + "\n", encoding="utf-8")
    return path
