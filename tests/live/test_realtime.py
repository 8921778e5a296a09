"""watch and replay on a real-time robot: per-action lines with both clocks, a file or journal
paced in real time (÷ the backend's time_scale), and exit 1 after an e-stop, as ``run``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from robochat.cli import main
from robochat.interpreter.sim import SimRobot
from robochat.live.feedback import RobotActionEvent, describe
from robochat.live.journal import read_journal
from robochat.live.replay import replay

SCALE = 2.0  # robot seconds per wall second: short tests, and the time_scale path exercised


def journal(path: Path, tokens: list[str], *, estop_after: float | None = None, end_after: float = 1.0) -> float:
    """A journal of cards 0.1 s apart from 0.5 s; an ESTOP card ``estop_after`` s after EXECUTE.
    Returns the source time of EXECUTE."""
    recs: list[dict[str, object]] = [{"type": "session", "version": 1}]
    t = 0.5
    for tok in tokens:
        recs.append({"type": "card", "t": round(t, 3), "token": tok, "marker": 1, "since": round(t, 3)})
        t += 0.1
    t_exec = round(t - 0.1, 3)
    if estop_after is not None:
        recs.append({"type": "card", "t": t_exec + estop_after, "token": "ESTOP", "marker": 2,
                     "since": t_exec + estop_after})  # fmt: skip
    recs.append({"type": "end", "t": t_exec + end_after, "frames": 1})
    path.write_text("".join(json.dumps(r) + "\n" for r in recs))
    return t_exec


def test_an_estop_card_cuts_the_program_when_the_diver_showed_it(tmp_path: Path) -> None:
    journal(tmp_path / "j.jsonl", ["1", "SPEED", "8", "DURATION", "MOVE_FORWARD", "EXECUTE"], estop_after=1.6)
    robot = SimRobot(realtime=True, time_scale=SCALE)
    res = replay(tmp_path / "j.jsonl", backend=robot, trace=tmp_path / "t.jsonl")
    [stopped] = res.failures()
    assert stopped.status == "estopped"
    # Robot seconds from the program's start to the cut (1 m/s): never before the card, and
    # within a generous margin after it (unpaced, it was cut at once: about 0 s).
    ran = robot.pose.x
    assert 1.6 - 0.05 <= ran <= 1.6 + 1.5


@pytest.mark.slow
def test_each_action_is_told_as_it_ends_with_both_clocks(tmp_path: Path) -> None:
    journal(tmp_path / "j.jsonl", ["1", "SPEED", "1", "DURATION", "MOVE_FORWARD", "TURN_LEFT", "EXECUTE"])
    out = tmp_path / "out.jsonl"
    res = replay(tmp_path / "j.jsonl", backend=SimRobot(realtime=True, time_scale=SCALE), journal=out)
    told = [e for e in res.events if isinstance(e, RobotActionEvent)]
    assert [(e.action.seq, e.action.name) for e in told if e.action] == [(1, "MOVE_FORWARD"), (2, "TURN_LEFT")]
    assert all("(source " in describe(e) for e in told)
    assert told[0].t < told[1].t  # told as each ended, not all at the end
    [finished] = [e for e in res.of("program") if getattr(e, "status", "") == "finished"]
    actions = [r for r in read_journal(out) if r["type"] == "action"]
    assert [r["seq"] for r in actions] == [1, 2]
    assert all(r["robot_t"] >= r["robot_t_start"] for r in actions)
    assert finished.t >= told[-1].t


@pytest.mark.parametrize(
    ("tokens", "estop_after", "code"),
    [
        (["1", "SPEED", "4", "DURATION", "MOVE_FORWARD", "EXECUTE"], 0.5, 1),  # cut mid-program
        (["1", "DURATION", "HOVER", "EXECUTE"], 0.9, 1),  # shown after the program ended
        (["1", "DURATION", "HOVER", "EXECUTE"], None, 0),
    ],
)
def test_replay_exits_1_after_an_estop_as_run_does(
    tmp_path: Path, tokens: list[str], estop_after: float | None, code: int, capsys: pytest.CaptureFixture[str]
) -> None:
    journal(tmp_path / "j.jsonl", tokens, estop_after=estop_after, end_after=1.2)
    argv = ["replay", str(tmp_path / "j.jsonl"), "--backend", "sim", "--backend-option", "realtime=1",
            "--backend-option", f"time_scale={SCALE:g}"]  # fmt: skip
    assert main(argv) == code
    err = capsys.readouterr().err
    assert ("emergency stop" in err or "e-stopped" in err) == (code == 1)


def test_a_simulated_robot_is_not_paced(tmp_path: Path) -> None:
    """Instant backends run on the source's clock: no waiting, as before."""
    import time

    journal(tmp_path / "j.jsonl", ["6", "0", "DURATION", "HOVER", "EXECUTE"], end_after=30.0)
    t0 = time.monotonic()
    res = replay(tmp_path / "j.jsonl", backend=SimRobot())
    assert time.monotonic() - t0 < 20.0  # far less than the 30 s of source (a bound, not a speed)
    assert not res.failures()


@pytest.mark.slow
def test_watch_paces_a_video_file_for_a_real_time_robot(scenes, database, tmp_path: Path) -> None:
    from robochat.live.camera import watch
    from robochat.vision.render import Script

    script = Script().cards("9 DURATION MOVE_FORWARD EXECUTE").pause(2.0).cards("ESTOP")
    scene = scenes.get("estop", script)  # the scene test_end_to_end cuts on the source's clock
    robot = SimRobot(realtime=True, time_scale=SCALE)
    res = watch(scene.path, database=database, backend=robot, trace=tmp_path / "t.jsonl")
    execute = next(e for e in res.of("token") if e.token == "EXECUTE")
    stop = res.of("estop")[0]
    ran = robot.pose.x / 0.5  # robot seconds at the default 0.5 m/s
    assert stop.t - execute.t - 0.05 <= ran <= stop.t - execute.t + 1.5
    assert [p.status for p in res.of("program")] == ["running", "estopped"]


@pytest.mark.slow
def test_replay_writes_telemetry_for_a_real_time_robot(tmp_path: Path) -> None:
    from robochat.interpreter.telemetry import read_telemetry

    journal(tmp_path / "j.jsonl", ["1", "SPEED", "3", "DURATION", "MOVE_FORWARD", "EXECUTE"], end_after=0.5)
    replay(tmp_path / "j.jsonl", backend=SimRobot(realtime=True, time_scale=SCALE), telemetry=tmp_path / "t.jsonl")
    samples, planned, _ = read_telemetry(tmp_path / "t.jsonl")
    assert len(planned) == 1 and planned[0]["program"] == 1
    ts = [s["t"] for s in samples]
    assert len(ts) > 10 and ts == sorted(ts)
    assert (len(ts) - 1) / (ts[-1] - ts[0]) >= 5.0  # robot seconds
    # The real-time simulator moves its pose at each action's end (the MAVLink backend's is
    # measured all along): the samples span the run and end where it ended.
    # Under load the first sample can come a few sample periods late (seen 2.897 s at load 8).
    assert ts[-1] - ts[0] >= 3.0 - 0.3
    assert samples[-1]["pose"]["x"] == pytest.approx(3.0)


def test_watch_writes_telemetry_for_the_simulator(scenes, database, tmp_path: Path) -> None:
    from robochat.interpreter.telemetry import read_telemetry
    from robochat.live.camera import watch
    from robochat.vision.render import Script

    scene = scenes.get("estop", Script().cards("9 DURATION MOVE_FORWARD EXECUTE").pause(2.0).cards("ESTOP"))
    res = watch(scene.path, database=database, telemetry=tmp_path / "t.jsonl")
    samples, planned, _ = read_telemetry(tmp_path / "t.jsonl")
    stop = res.of("estop")[0]
    assert len(planned) == 1 and samples
    assert {s["pose_source"] for s in samples} == {"simulated"}
    assert samples[-1]["t"] == pytest.approx(stop.t)  # the model up to the cut
