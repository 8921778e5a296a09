"""The README's promises: its set-up commands are the ones CI runs, its backend is the example's,
its commands exist. (Whether its headline figures are still those of docs/performance.md is
checked by ``python benchmarks/report.py``, which rewrites the page: a rerun must not fail the
tests.)"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, re.S)


def test_the_set_up_commands_are_the_ones_ci_runs() -> None:
    shell = "\n".join(_blocks("sh"))
    assert "python3 -m venv .venv && . .venv/bin/activate\npip install . && robochat demo" in shell
    assert "pip install '.[test]' && pytest" in shell
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "\npip install '.[test]' && pytest\n" in ci
    assert "robochat demo" in ci


def test_the_readme_is_short_and_carries_no_tuning_history() -> None:
    assert len(README.splitlines()) <= 150
    for phrase in ("previous database", "previous pre-processing", "(before", "this round", "not adopted", "dropped"):
        assert phrase not in README, phrase


def _classes(source: str) -> dict[str, str]:
    tree = ast.parse(source)
    return {n.name: ast.dump(n) for n in tree.body if isinstance(n, ast.ClassDef)}


def test_the_backend_in_the_readme_is_the_example_file() -> None:
    (block,) = [b for b in _blocks("python") if "class PrintingRobot" in b]
    assert len(block.strip().splitlines()) <= 20
    example = (ROOT / "examples" / "printing_backend.py").read_text(encoding="utf-8")
    assert _classes(block) == _classes(example)


def test_every_command_in_the_table_exists() -> None:
    from robochat.cli import _build_parser

    parser = _build_parser()
    top = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    rows = re.findall(r"^\| `robochat ([a-z-]+)(?: ([a-z-]+))?", README, re.M)
    assert len(rows) >= 10
    for cmd, sub in rows:
        assert cmd in top.choices, cmd  # type: ignore[operator]
        if cmd == "gestures" and sub:
            sub_parser = top.choices[cmd]  # type: ignore[index]
            subs = next(a for a in sub_parser._actions if a.__class__.__name__ == "_SubParsersAction")
            assert sub in subs.choices, sub


def test_the_headline_figures_link_to_the_generated_page() -> None:
    section = README.split("## Headline figures", 1)[1].split("\n## ", 1)[0]
    assert "docs/performance.md" in section and "benchmarks/report.py" in section
    assert [r for r in section.splitlines() if r.startswith("|---")], "no headline table"
