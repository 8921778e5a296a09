"""run --telemetry on the MAVLink backend against the project's vehicle simulator: >= 5 Hz on
the vehicle's clock, with attitude, mode, armed, battery, vehicle time and the pose's source."""

from __future__ import annotations

from pathlib import Path

import pytest

from robochat.cli import main
from robochat.interpreter.telemetry import read_telemetry


@pytest.mark.slow
def test_samples_while_the_vehicle_runs(vehicle, tmp_path: Path) -> None:
    sim = vehicle(speedup=4.0)
    prog = tmp_path / "p.rc"
    prog.write_text("0 POINT 5 SPEED 2 DURATION MOVE_FORWARD 1 DEPTH GOTO_DEPTH EXECUTE\n")
    tel = tmp_path / "t.jsonl"
    argv = ["run", str(prog), "--backend", "mavlink", "--connect", sim.tcp_url, "--telemetry", str(tel), "-q"]
    assert main(argv) == 0
    samples, planned, _ = read_telemetry(tel)
    assert len(planned) == 1 and len(samples) > 20
    ts = [s["t"] for s in samples]
    assert ts == sorted(ts)
    assert (len(ts) - 1) / (ts[-1] - ts[0]) >= 5.0  # on the vehicle's clock (4x speed-up)
    vts = [s["vehicle_t"] for s in samples]
    assert vts == sorted(vts) and vts[-1] > vts[0]
    for s in samples:
        assert s["mode"] == "ALT_HOLD" and s["pose_source"] in ("measured", "dead-reckoned")
        assert s["battery_v"] == 16.0  # what the simulator reports in SYS_STATUS
        assert {"roll", "pitch", "yaw", "armed", "wall"} <= set(s)
    assert any(s["armed"] for s in samples)
    assert samples[-1]["pose"]["depth"] > 0.7  # sampled during the descent, and at its end
    assert any(0.1 < s["pose"]["depth"] < 0.9 for s in samples)
