"""``robochat plan`` and ``robochat run``: output, files written, exit codes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from robochat.cli import main

FIG1 = "4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE\n"


@pytest.fixture
def square(tmp_path: Path) -> Path:
    p = tmp_path / "square.rc"
    p.write_text(FIG1)
    return p


def test_plan_prints_actions_and_totals(square: Path, capsys) -> None:
    assert main(["plan", str(square)]) == 0
    out = capsys.readouterr().out
    assert out.count("TURN_LEFT") == 4 and out.count("MOVE_FORWARD") == 4
    assert "total: 1 program, 8 actions, 16.00 s, max depth 0.00 m, distance 4.00 m" in out


def test_plan_refuses_an_envelope_violation_with_the_token(tmp_path: Path, capsys) -> None:
    p = tmp_path / "deep.rc"
    p.write_text("STOP EXECUTE\n4 5 DEPTH GOTO_DEPTH\n")
    assert main(["plan", str(p)]) == 1
    err = capsys.readouterr().err
    assert "max_depth" in err and f"{p}:2:11" in err and "^^^^^^^^^^" in err


@pytest.mark.slow
def test_run_writes_trace_and_plot(square: Path, tmp_path: Path, capsys) -> None:
    trace, plot = tmp_path / "t.jsonl", tmp_path / "p.png"
    assert main(["run", str(square), "--trace", str(trace), "--plot", str(plot)]) == 0
    out = capsys.readouterr().out
    assert "program 1 started" in out and "program 1 finished" in out and out.count("MOVE_FORWARD") == 4
    records = [json.loads(line) for line in trace.read_text().splitlines()]
    assert len(records) == 8 and records[-1]["pose"] == {"x": 0.0, "y": 0.0, "depth": 0.0, "heading": 0.0}
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_exit_codes(tmp_path: Path, square: Path, capsys) -> None:
    assert main(["run", str(tmp_path / "missing.rc")]) == 2
    assert main(["plan", str(tmp_path / "missing.rc")]) == 2
    assert main(["run", str(square), "--backend", "nonexistent_mod_xyz:Robot"]) == 2
    assert main(["run", str(square), "--backend", "no-colon"]) == 2
    bad = tmp_path / "bad.rc"
    bad.write_text("4 REPEAT 9 0 ANGLE TURN_LEFT EXECUTE\n")
    assert main(["run", str(bad)]) == 1
    capsys.readouterr()


def test_user_backend_from_module_and_failure_exit_code(tmp_path: Path, square: Path, capsys, monkeypatch) -> None:
    (tmp_path / "mybot.py").write_text(textwrap.dedent("""
        class Robot:
            log = []
            def perform(self, command):
                Robot.log.append(command.name)
                if len(Robot.log) == 3:
                    raise IOError("serial link lost")
            def stop(self):
                Robot.log.append("stop")
    """))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [str(tmp_path), *sys.path])
    try:
        assert main(["run", str(square), "--backend", "mybot:Robot"]) == 1
        import mybot  # type: ignore[import-not-found]

        assert mybot.Robot.log == ["TURN_LEFT", "MOVE_FORWARD", "TURN_LEFT", "stop"]
    finally:
        sys.modules.pop("mybot", None)  # no cached mybot for the tests after this one
    assert "serial link lost" in capsys.readouterr().err


@pytest.mark.slow
def test_sigint_triggers_the_estop_during_a_realtime_run(tmp_path: Path) -> None:
    p = tmp_path / "long.rc"
    p.write_text("1 0 0 REPEAT 0 POINT 5 DURATION HOVER END\n")  # 50 s unless stopped
    trace = tmp_path / "t.jsonl"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    proc = subprocess.Popen(
        [sys.executable, "-m", "robochat", "run", str(p), "--realtime", "--trace", str(trace)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and (not trace.exists() or not trace.read_text()):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=20)
    assert proc.returncode == 1
    assert "EMERGENCY STOP (SIGINT (Ctrl-C))" in out
    assert len(trace.read_text().splitlines()) < 100
