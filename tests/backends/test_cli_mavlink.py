"""`robochat run/demo --backend mavlink` end to end: a subprocess against a simulator started here."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("pymavlink")

from robochat.backends.frame import Frame, wrap180  # noqa: E402
from robochat.cli import main  # noqa: E402
from robochat.interpreter import read_trace  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def _robochat(*args: str, **kw) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "robochat", *args], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)  # fmt: skip


@pytest.mark.slow
def test_run_the_square_on_the_simulated_vehicle(vehicle, tmp_path: Path, capsys) -> None:
    """The maintainers' check, in-process: the measured square closes within 0.5 m and 10 deg."""
    sim = vehicle()
    trace = tmp_path / "t.jsonl"
    argv = ["run", str(ROOT / "examples" / "square.rc"), "--backend", "mavlink", "--connect", sim.tcp_url,
            "--trace", str(trace)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    records = read_trace(trace)
    assert [rec["action"] for rec in records] == ["TURN_LEFT", "MOVE_FORWARD"] * 4
    assert {rec["pose_source"] for rec in records} == {"measured"}  # LOCAL_POSITION_NED
    for rec, (x, y, h) in zip(records[1::2], [(0, 1, 90), (-1, 1, 180), (-1, 0, 270), (0, 0, 0)], strict=True):
        p = rec["pose"]  # each side 1 m along the planned heading, each turn to within the tolerance
        assert math.hypot(p["x"] - x, p["y"] - y) < 0.3
        assert abs(wrap180(p["heading"] - h)) < 5
    end = records[-1]["pose"]
    assert math.hypot(end["x"], end["y"]) < 0.5 and abs(wrap180(end["heading"])) < 10
    s = sim.snapshot()  # measured, not planned: the vehicle is where the trace says
    truth = Frame(0.0, 0.0, sim.config.yaw).pose(s.n, s.e, s.d, s.yaw)
    assert math.hypot(truth.x - end["x"], truth.y - end["y"]) < 0.1
    assert not s.armed  # the command disarmed what it armed before exiting


@pytest.mark.slow
def test_sigint_mid_action_disarms_within_a_second_and_exits_1(vehicle, tmp_path: Path) -> None:
    sim = vehicle()
    prog = tmp_path / "long.rc"
    prog.write_text("6 0 0 DURATION MOVE_FORWARD EXECUTE\n")
    trace = tmp_path / "t.jsonl"
    proc = _robochat("run", str(prog), "--backend", "mavlink", "--connect", sim.tcp_url, "--trace", str(trace))
    try:
        assert sim.wait_for(lambda v: v.s.armed and v.s.sticks[0] > 100, 30.0), proc.stderr
        time.sleep(0.2)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        assert sim.wait_for(lambda v: not v.s.armed, 1.0)
        disarmed = time.monotonic() - t0
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert disarmed < 1.0
    assert proc.returncode == 1, err
    assert "EMERGENCY STOP" in out
    assert [r["action"] for r in read_trace(trace)] == ["MOVE_FORWARD"]  # the cut action, kept


def test_refused_arming_exits_1_and_says_why(vehicle, tmp_path: Path, capsys) -> None:
    sim = vehicle(arm_refusal="Arm: Leak detected")
    trace = tmp_path / "t.jsonl"
    argv = ["run", str(ROOT / "examples" / "square.rc"), "--backend", "mavlink", "--connect", sim.tcp_url,
            "--trace", str(trace)]  # fmt: skip
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "arming refused: MAV_CMD_COMPONENT_ARM_DISARM ACKed MAV_RESULT_FAILED (4)" in err
    assert "Arm: Leak detected" in err


@pytest.mark.parametrize("command", [["run", str(ROOT / "examples" / "square.rc")], ["demo", "--out", "{tmp}"]])
def test_an_unreachable_vehicle_is_a_usage_error_before_anything_runs(command: list[str], tmp_path: Path,
                                                                      capsys) -> None:  # fmt: skip
    args = [a.replace("{tmp}", str(tmp_path / "demo")) for a in command]
    url = "tcp:127.0.0.1:1"
    assert main([*args, "--backend", "mavlink", "--connect", url, "--backend-option", "heartbeat_timeout=0.5"]) == 2
    assert url in capsys.readouterr().err
    assert not (tmp_path / "demo" / "scene.avi").exists()  # the demo stopped before rendering


@pytest.mark.parametrize(("url", "says"), [
    ("udpin:0.0.0.0:99999", "1..65535"), ("tcp:127.0.0.1:0", "1..65535"), ("nope", "not a MAVLink endpoint"),
    ("tcp:5760", "tcp needs HOST:PORT"), ("/dev/ttyACM0,fast", "baud rate"), ("/dev/ttyNOPE0,115200", "cannot open"),
])  # fmt: skip
def test_every_connect_string_is_a_clear_usage_error(url: str, says: str, capsys) -> None:
    assert main(["run", str(ROOT / "examples" / "square.rc"), "--backend", "mavlink", "--connect", url]) == 2
    err = capsys.readouterr().err
    assert says in err and url in err and "Traceback" not in err  # before: OverflowError, ModuleNotFoundError


def test_a_serial_port_without_pyserial_says_how_to_get_it(monkeypatch, capsys) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "serial" else real(name, *a))
    assert main(["run", str(ROOT / "examples" / "square.rc"), "--backend", "mavlink", "--connect",
                 "/dev/ttyACM0,115200"]) == 2  # fmt: skip
    assert "pip install 'robochat[mavlink]'" in capsys.readouterr().err
