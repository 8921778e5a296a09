"""replay (as watch) on the MAVLink backend against the project's vehicle simulator: actions
told as they end, the journal paced on the vehicle's clock, exit 1 after the ESTOP card."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from robochat.cli import main
from robochat.interpreter.trace import read_trace

DELAY = 2.5  # vehicle seconds from EXECUTE to the ESTOP card


@pytest.mark.slow
def test_an_estop_card_cuts_the_vehicles_program_when_the_diver_showed_it(
    vehicle, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sim = vehicle(speedup=2.0)  # slow enough that wall-clock jitter is small on the vehicle's clock
    recs: list[dict[str, object]] = [{"type": "session", "version": 1}]
    t = 0.5
    for tok in ["0", "POINT", "2", "SPEED", "1", "DURATION", "MOVE_FORWARD", "TURN_LEFT", "6", "DURATION",
                "MOVE_FORWARD", "EXECUTE"]:  # fmt: skip
        recs.append({"type": "card", "t": t, "token": tok, "marker": 1, "since": t})
        t += 0.05
    t_exec = t - 0.05
    recs.append({"type": "card", "t": t_exec + DELAY, "token": "ESTOP", "marker": 2, "since": t_exec + DELAY})
    recs.append({"type": "end", "t": t_exec + DELAY + 0.5, "frames": 1})
    (tmp_path / "j.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    argv = ["replay", str(tmp_path / "j.jsonl"), "--backend", "mavlink", "--connect", sim.tcp_url,
            "--trace", str(tmp_path / "t.jsonl"), "--telemetry", str(tmp_path / "tel.jsonl")]  # fmt: skip
    code = main(argv)
    out = capsys.readouterr()
    assert code == 1, out.err  # as run after an e-stop
    assert "EMERGENCY STOP (ESTOP card)" in out.out, out.out
    trace = read_trace(tmp_path / "t.jsonl")
    assert trace[-1].get("aborted") is True
    # The cut, in vehicle seconds after the program began: never before the card, and not the
    # instant cut of an unpaced journal (about 0.1 s); generous above for a loaded machine.
    ran = trace[-1]["t_end"] - trace[0]["t_start"]
    assert DELAY - 0.3 <= ran <= DELAY + 4.0, trace
    if len(trace) > 1:  # an action that ended before the card was told with both clocks
        assert "(source " in out.out
    assert not sim.snapshot().armed
    from robochat.interpreter.telemetry import read_telemetry

    samples, planned, _ = read_telemetry(tmp_path / "tel.jsonl")
    ts = [x["t"] for x in samples]
    assert len(planned) == 1 and (len(ts) - 1) / (ts[-1] - ts[0]) >= 5.0  # vehicle seconds
    assert {x["mode"] for x in samples} == {"ALT_HOLD"} and any(x["armed"] for x in samples)


@pytest.mark.slow
def test_watch_a_video_on_the_vehicle_prints_actions_and_cuts_on_time(vehicle, backend, scenes, database,
                                                                      tmp_path: Path) -> None:  # fmt: skip
    from robochat.live.camera import watch
    from robochat.live.feedback import RobotActionEvent
    from robochat.vision.render import Script

    sim = vehicle(speedup=2.0)
    script = Script().cards("1 DURATION MOVE_FORWARD 9 DURATION MOVE_FORWARD EXECUTE").pause(3.0).cards("ESTOP")
    scene = scenes.get("vehicle-estop", script)
    res = watch(scene.path, database=database, backend=backend(sim.tcp_url), trace=tmp_path / "t.jsonl")
    execute = next(e for e in res.of("token") if e.token == "EXECUTE")
    stop = res.of("estop")[0]
    trace = read_trace(tmp_path / "t.jsonl")
    ran = trace[-1]["t_end"] - trace[0]["t_start"]  # vehicle seconds from the program's start to the cut
    card = stop.t - execute.t
    assert card - 0.3 <= ran <= card + 4.0, (card, trace)
    told = [e for e in res.events if isinstance(e, RobotActionEvent)]
    assert [e.action.name for e in told if e.action] == ["MOVE_FORWARD"] * (len(trace) - 1)  # the first, as it ended
    assert [p.status for p in res.of("program")] == ["running", "estopped"]
    assert not sim.snapshot().armed
