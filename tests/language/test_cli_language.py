"""``robochat check``, ``fmt`` and ``tokens`` through ``main(argv)``."""

from __future__ import annotations

from pathlib import Path

import pytest

from robochat.cli import main
from robochat.language import parse


def test_check_reports_the_unclosed_repeat_and_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "bad.rc"
    f.write_text("4 REPEAT 9 0 ANGLE TURN_LEFT EXECUTE\n")
    assert main(["check", str(f)]) == 1
    out = capsys.readouterr().out
    assert f"{f}:1:3: this REPEAT is never closed: expected END before EXECUTE at 1:30" in out
    assert "\n  ^^^^^^\n" in out
    assert "expected: " in out and "END" in out


def test_check_examples_ok(repo_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    files = sorted(str(p) for p in (repo_root / "examples").glob("*.rc"))
    assert files
    assert main(["check", *files]) == 0
    assert capsys.readouterr().out.count(": ok") == len(files)


def test_check_missing_file_is_a_usage_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(tmp_path / "nope.rc")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["check"]) == 2


def test_check_semantic_error_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "m.rc"
    f.write_text("HOVER\n  3 RUN\n")
    assert main(["check", str(f)]) == 1
    assert f"{f}:2:5: macro 3 is not defined" in capsys.readouterr().out


def test_fmt_prints_a_canonical_form_that_parses_the_same(
    repo_root: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = repo_root / "examples" / "survey.rc"
    for flags in ([], ["--oneline"]):
        assert main(["fmt", str(src), *flags]) == 0
        assert parse(capsys.readouterr().out) == parse(src.read_text())


def test_tokens_lists_the_vocabulary(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tokens"]) == 0
    out = capsys.readouterr().out
    for word in ("ANGLE", "TURN_LEFT", "reads ANGLE, DURATION", "REPEAT", "ESTOP"):
        assert word in out
