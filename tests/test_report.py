"""benchmarks/_report.py and benchmarks/report.py: sections of docs/performance.md written by the benchmarks."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCH))

import _report  # noqa: E402
import report  # noqa: E402


def test_a_section_is_appended_then_replaced_and_the_others_are_left_alone(tmp_path: Path) -> None:
    page = tmp_path / "performance.md"
    _report.write_section(
        "alpha", "Alpha", command="python a.py --write", machine="m1", body="| a |\n|---|\n| 1 |", path=page
    )
    _report.write_section("beta", "Beta", command="python b.py --write", machine="m2", body="beta body", path=page)
    first = page.read_text()
    assert first.startswith("# Performance and accuracy")
    assert first.index("BEGIN alpha") < first.index("BEGIN beta")
    _report.write_section("alpha", "Alpha", command="python a.py --write", machine="m3", body="new alpha", path=page)
    text = page.read_text()
    assert "new alpha" in text and "| 1 |" not in text and "m1" not in text
    assert text.count("BEGIN alpha") == 1 and text.count("END alpha") == 1
    assert text.index("BEGIN alpha") < text.index("BEGIN beta")  # replaced in place, not moved
    assert text[text.index("<!-- BEGIN beta") :] == first[first.index("<!-- BEGIN beta") :]
    assert "Reproduce: `python a.py --write`" in text and "m3" in text


def test_a_body_with_backslashes_and_group_references_is_written_verbatim(tmp_path: Path) -> None:
    page = tmp_path / "p.md"
    _report.write_section("x", "X", command="c", machine="m", body="old", path=page)
    _report.write_section("x", "X", command="c", machine="m", body=r"points \ refs \1 \g<0>", path=page)
    assert r"points \ refs \1 \g<0>" in page.read_text()


@pytest.mark.parametrize("name", ["", "Upper", "with space", "a.b"])
def test_bad_section_names_are_refused(tmp_path: Path, name: str) -> None:
    with pytest.raises(ValueError, match="section name"):
        _report.write_section(name, "T", command="c", machine="m", body="b", path=tmp_path / "p.md")


def test_markdown_table_and_significant_figures() -> None:
    assert _report.markdown_table(["a", "b"], [[1, "x"]]) == "| a | b |\n|---|---|\n| 1 | x |"
    assert [_report.sig(x) for x in (1223.689, 0.996, 0.0123456, 1.0, 12.345, 595857)] == [
        "1,220", "0.996", "0.0123", "1.00", "12.3", "596,000",
    ]  # fmt: skip
    assert _report.sig(0.0) == "0" and _report.sig(float("inf")) == "inf"


def test_invocation_names_the_script_from_the_checkout(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "argv", [str(BENCH / "gesture_speed.py"), "--repeats", "3", "--write"])
    assert _report.invocation() == "python benchmarks/gesture_speed.py --repeats 3 --write"
    assert _report.invocation(["--datasets", "a b"]) == "python benchmarks/gesture_speed.py --datasets 'a b'"


def test_every_run_of_the_report_is_a_benchmark_that_writes_its_section() -> None:
    names = [r.name for r in report.RUNS]
    assert len(names) == len(set(names))
    for r in report.RUNS:
        source = (BENCH / r.script).read_text()
        assert "add_write_option(" in source and "write_section(" in source, r.script
    scripts = {r.script for r in report.RUNS}
    benchmarks = {p.name for p in BENCH.glob("*.py") if not p.name.startswith("_")}
    # dollar1.py is the peer implementation and report.py the runner, not benchmarks themselves.
    missing = benchmarks - scripts - {"dollar1.py", "report.py"}
    assert not missing, (
        f"{sorted(missing)} not run by benchmarks/report.py: give each a --write that calls "
        "_report.write_section and add a Run for it to report.RUNS"
    )


@pytest.mark.slow
def test_report_lists_its_runs_and_refuses_unknown_names() -> None:
    out = subprocess.run([sys.executable, str(BENCH / "report.py"), "--quick", "--list"], capture_output=True,
                         text=True, check=True).stdout  # fmt: skip
    assert "benchmarks/interpreter_bench.py --write" in out and "gesture_accuracy" not in out
    bad = subprocess.run([sys.executable, str(BENCH / "report.py"), "--only", "nope"], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown run" in bad.stderr


def test_stale_headline_figures_are_named() -> None:
    readme = (
        "# R\n\n## Headline figures\n\n| measure | value |\n|---|---|\n| speed | 0.89 ms, 1,160 fps |\n\n"
        "## Next\n| x | 7 |\n"
    )
    assert report.stale_headlines(readme, "| a | 0.89 | 1,160 |") == []
    assert report.stale_headlines(readme, "| a | 0.92 | 1,160 |") == ["0.89 (speed)"]
    assert report.stale_headlines("# no table", "") == []
