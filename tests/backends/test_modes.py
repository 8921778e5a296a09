"""The flight mode as a profile setting ([backend.mavlink] mode, heading_hold) against the
project's vehicle simulator."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import pytest

from robochat.cli import main

pytest.importorskip("pymavlink")

from robochat.backends import _mavlink_actions as actions  # noqa: E402
from robochat.interpreter.model import Pose  # noqa: E402


def _profile(tmp_path: Path, table: str) -> Path:
    from robochat._resources import data_file

    text = data_file("bluerov2.toml").read_text()
    head, _, _ = text.partition("[backend.mavlink]")
    path = tmp_path / "mine.toml"
    path.write_text(head + "[backend.mavlink]\n" + table)
    return path


def _run(tmp_path: Path, sim, program: str, table: str) -> int:  # type: ignore[no-untyped-def]
    prog = tmp_path / "p.rc"
    prog.write_text(program)
    return main(["run", str(prog), "--profile", str(_profile(tmp_path, table)), "--backend", "mavlink",
                 "--connect", sim.tcp_url, "-q"])  # fmt: skip


@pytest.mark.slow
def test_poshold_without_a_position_estimate_is_refused_before_arming(vehicle, tmp_path: Path, capsys) -> None:
    sim = vehicle(position_after=math.inf)  # a BlueROV2 with neither DVL nor GPS
    assert _run(tmp_path, sim, "1 DURATION HOVER EXECUTE\n", 'mode = "POSHOLD"\n') == 1
    err = capsys.readouterr().err
    assert "POSHOLD needs a position estimate" in err and "mode=ALT_HOLD" in err
    assert not sim.snapshot().armed and sim.snapshot().mode != 16


def test_poshold_with_a_position_estimate(vehicle, tmp_path: Path) -> None:
    sim = vehicle(position_after=0.0)
    assert _run(tmp_path, sim, "1 DURATION HOVER EXECUTE\n", 'mode = "POSHOLD"\n') == 0
    assert sim.snapshot().mode == 16


def test_stabilize_moves_but_refuses_depth_actions_plainly(vehicle, tmp_path: Path, capsys) -> None:
    sim = vehicle()
    assert _run(tmp_path, sim, "1 DURATION HOVER 3 DEPTH GOTO_DEPTH EXECUTE\n", 'mode = "STABILIZE"\n') == 1
    err = capsys.readouterr().err
    assert "GOTO_DEPTH needs a depth-holding mode" in err
    snap = sim.snapshot()
    assert snap.mode == 0 and not snap.armed and snap.d < 0.5


def test_an_unknown_mode_names_the_choices(vehicle, tmp_path: Path, capsys) -> None:
    sim = vehicle()
    assert _run(tmp_path, sim, "1 DURATION HOVER EXECUTE\n", 'mode = "ACRO"\n') in (1, 2)
    assert "ALT_HOLD, STABILIZE, POSHOLD" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("aim", "heading", "hold", "r"),
    [
        (90.0, 90.5, True, 0.0),  # within 1 deg: the vehicle's own hold
        (90.0, 86.0, True, -210.0),  # 4 deg right of the aim: r < 0 yaws left (counter-clockwise)
        (90.0, 94.0, True, 210.0),
        (0.0, 350.0, True, -300.0),  # across north, capped
        (90.0, 86.0, False, 0.0),  # heading_hold = false
    ],
)
def test_heading_hold_corrects_past_the_yaw_dead_band(aim: float, heading: float, hold: bool, r: float) -> None:
    b = SimpleNamespace(settings=SimpleNamespace(heading_hold=hold), nominal=aim, pose=Pose(0, 0, 0, heading))
    assert actions._yaw_hold(b) == pytest.approx(r)  # type: ignore[arg-type]
