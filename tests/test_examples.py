"""The examples the README points at keep working."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from robochat.cli import main


@pytest.mark.slow
def test_the_readme_custom_backend_runs_a_program(
    repo_root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    prog = tmp_path / "quick.rc"
    prog.write_text("0 DURATION 1 SPEED MOVE_FORWARD 45 ANGLE TURN_LEFT\n")
    monkeypatch.syspath_prepend(str(repo_root / "examples"))
    monkeypatch.delitem(sys.modules, "printing_backend", raising=False)
    assert main(["run", str(prog), "--backend", "printing_backend:PrintingRobot", "--trace", str(tmp_path / "t")]) == 0
    out = capsys.readouterr().out
    assert "-> MOVE_FORWARD {'speed': 1.0, 'duration': 0.0} for 0 s" in out
    assert "-> TURN_LEFT" in out
