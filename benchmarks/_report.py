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

import re
from datetime import date
from pathlib import Path

__all__ = ["PERFORMANCE_MD", "markdown_table", "write_section"]

PERFORMANCE_MD = Path(__file__).resolve().parents[1] / "docs" / "performance.md"

_HEADER = """# Performance and accuracy

Every table on this page is written by the benchmark that measures it (the command above each
table regenerates it, with `--write`). The machine is named in each section: figures on a shared
2-core machine vary by tens of percent between runs, so speed is given as ratios against a peer
measured in the same run.
"""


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
