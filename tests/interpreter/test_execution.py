"""Running programs: failures, the trace, events, worker threads, the e-stop and its latch,
and the externally clocked mode."""

from __future__ import annotations

import json
import threading
import time

import pytest

from robochat.errors import EmergencyStopped, ExecutionError
from robochat.interpreter import (
    TRACE_KEYS,
    ActionFinished,
    ActionStarted,
    FailingBackend,
    ProgramEmergencyStopped,
    ProgramFailed,
    ProgramFinished,
    ProgramStarted,
    RecordingBackend,
    Session,
    SimRobot,
    read_trace,
)

FIG1 = "4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE"


def test_a_failing_backend_gets_stop_and_the_trace_is_kept(tmp_path) -> None:
    backend = FailingBackend(fail_at=3)
    events = []
    s = Session(backend, trace=tmp_path / "t.jsonl", subscribers=(events.append,))
    result = s.run(FIG1)
    assert result.status == "failed" and result.n_done == 2
    assert isinstance(result.error, ExecutionError) and "thruster fault" in str(result.error)
    assert backend.methods[-2:] == ["perform_failed", "stop"]
    s.trace.close()
    trace = read_trace(tmp_path / "t.jsonl")
    assert [r["action"] for r in trace] == ["TURN_LEFT", "MOVE_FORWARD"]
    assert isinstance(events[-1], ProgramFailed) and events[-1].seq == 3
    with pytest.raises(ExecutionError):
        result.raise_for_status()
    # not latched: the next program runs
    s.trace = None
    assert s.run("STOP").ok


def test_trace_is_json_lines_with_exactly_the_keys(tmp_path) -> None:
    path = tmp_path / "t.jsonl"
    s = Session(trace=path)
    s.run(FIG1)
    s.run("1 DEPTH GOTO_DEPTH TAKE_PICTURE")
    s.close()
    lines = path.read_text().splitlines()
    assert len(lines) == 10
    first = json.loads(lines[0])
    assert first == {
        "seq": 1, "action": "TURN_LEFT", "params": {"angle": 90.0, "duration": 2.0}, "t_start": 0.0,
        "t_end": 2.0, "pose": {"x": 0.0, "y": 0.0, "depth": 0.0, "heading": 90.0},
    }  # fmt: skip
    records = [json.loads(line) for line in lines]
    for r in records:
        assert tuple(r) == TRACE_KEYS
        assert set(r["pose"]) == {"x", "y", "depth", "heading"}
        assert r["t_end"] >= r["t_start"]
    # seq and time run on across programs of a session
    assert [r["seq"] for r in records] == list(range(1, 11))
    assert records[8]["t_start"] == 16.0 and records[8]["params"] == {"depth": 1.0}
    assert records[9]["params"] == {}


def test_trace_is_flushed_per_line(tmp_path) -> None:
    path = tmp_path / "t.jsonl"
    seen: list[int] = []

    def peek(ev) -> None:
        if isinstance(ev, ActionFinished):
            seen.append(len(path.read_text().splitlines()))

    with Session(trace=path, subscribers=(peek,)) as s:
        s.run("3 REPEAT STOP END")
    assert seen == [1, 2, 3]


def test_events_in_order() -> None:
    events = []
    s = Session(subscribers=(events.append,))
    s.run("2 DURATION HOVER STOP")
    kinds = [type(e) for e in events]
    assert kinds == [ProgramStarted, ActionStarted, ActionFinished, ActionStarted, ActionFinished, ProgramFinished]
    assert events[2].t == 2.0 and events[-1].n_actions == 2
    assert all(e.describe() for e in events)


def test_run_async_on_a_worker_thread() -> None:
    s = Session(RecordingBackend())
    ex = s.run_async(FIG1)
    result = ex.wait(10)
    assert result is not None and result.ok and ex.thread is not threading.current_thread()


def test_estop_during_repeat_in_realtime_aborts_it(tmp_path) -> None:
    sim = SimRobot(realtime=True)
    events = []
    s = Session(sim, trace=tmp_path / "t.jsonl", subscribers=(events.append,))
    ex = s.run_async("1 0 0 REPEAT 0 POINT 2 DURATION HOVER END")  # 20 s if not stopped
    deadline = time.monotonic() + 30  # the first HOVER is done (a sleep raced a loaded machine)
    while not any(isinstance(e, ActionFinished) for e in events) and time.monotonic() < deadline:
        time.sleep(0.005)
    s.estop.trigger("test")
    result = ex.wait(30)  # a hang guard: the latency is the benchmark's (never a speed in a test)
    assert result is not None
    assert result.status == "estopped" and 0 < result.n_done < 100 and result.cut
    assert isinstance(result.error, EmergencyStopped)
    assert isinstance(events[-1], ProgramEmergencyStopped) and events[-1].reason == "test"
    s.close()
    trace = read_trace(tmp_path / "t.jsonl")
    assert len(trace) == result.n_done + 1  # the cut action is in the trace
    last = trace[-1]
    assert last["t_end"] - last["t_start"] < 0.2 + 0.05


def test_latch_refuses_new_programs_until_released() -> None:
    rec = RecordingBackend()
    s = Session(rec)
    s.estop.trigger("card")
    assert s.state == "estopped" and rec.methods == ["stop"]
    for _ in range(3):
        with pytest.raises(EmergencyStopped):
            s.run("STOP")
    assert rec.performed == []
    assert s.release() is True
    assert s.state == "idle" and s.run("STOP").ok
    assert [c.name for c in rec.performed] == ["STOP"]


def test_estop_from_a_subscriber_aborts_the_program_and_keeps_parameters_as_far_as_run() -> None:
    rec = RecordingBackend()
    s = Session(rec)

    def stop_after_second(ev) -> None:
        if isinstance(ev, ActionFinished) and ev.seq == 2:
            s.estop.trigger("diver")

    s.subscribe(stop_after_second)
    result = s.run("HOVER 5 DURATION HOVER 7 DURATION HOVER 9 DURATION")
    assert result.status == "estopped" and result.n_done == 2 and len(rec.performed) == 2
    assert s.params["DURATION"] == 5.0  # the setters after the abort never ran
    assert s.estop.latched


def test_externally_clocked_run_is_cut_at_the_estop_time(tmp_path) -> None:
    # A program starts at 10.0 s of a video; ESTOP shows at 12.0 s; frames every 1/30 s.
    sim = SimRobot()
    s = Session(sim, trace=tmp_path / "t.jsonl")
    ex = s.start("1 SPEED 4 DURATION MOVE_FORWARD TURN_LEFT", t0=10.0)
    events = []
    frame = 0
    t = 10.0
    while t < 12.0 - 1e-9:
        events += ex.advance(t)
        frame += 1
        t = 10.0 + frame / 30.0
    events += ex.emergency_stop(12.0, "ESTOP card")
    assert ex.outcome is not None and ex.outcome.status == "estopped"
    assert ex.outcome.t_end == 12.0 and ex.outcome.cut == 1
    assert sim.pose.x == pytest.approx(2.0, abs=1e-12)  # 2 s of 4 at 1 m/s
    assert isinstance(events[-1], ProgramEmergencyStopped) and events[-1].t == 12.0
    assert s.estop.latched and ex.advance(20.0) == []
    s.close()
    trace = read_trace(tmp_path / "t.jsonl")
    assert trace == [{
        "seq": 1, "action": "MOVE_FORWARD", "params": {"speed": 1.0, "duration": 4.0}, "t_start": 10.0,
        "t_end": 12.0, "pose": {"x": 2.0, "y": 0.0, "depth": 0.0, "heading": 0.0},
        "aborted": True, "ran": 2.0,
    }]  # fmt: skip


def test_externally_clocked_trigger_from_elsewhere_with_a_time() -> None:
    # The vision loop may route the ESTOP card to the session's channel directly.
    s = Session(SimRobot())
    ex = s.start("2 DURATION HOVER 0 DURATION 9 0 ANGLE TURN_LEFT 2 DURATION MOVE_FORWARD", t0=0.0)
    ev = ex.advance(1.0)
    assert [type(e) for e in ev] == [ProgramStarted, ActionStarted]
    s.estop.trigger("ESTOP card", at=4.5)  # the turn (3 s at 30 deg/s) ends at 5.0
    ev = ex.advance(4.6)
    assert [type(e) for e in ev] == [ActionFinished, ActionStarted, ProgramEmergencyStopped]
    assert ev[-1].t == 4.5 and ev[-1].pose.heading == pytest.approx(75.0)


def test_externally_clocked_run_finishes_on_the_source_clock() -> None:
    s = Session(SimRobot())
    ex = s.start(FIG1, t0=100.0)
    assert ex.advance(115.9)[-1].name == "MOVE_FORWARD"  # started, not finished
    assert ex.outcome is None
    ev = ex.advance(116.0)
    assert isinstance(ev[-1], ProgramFinished) and ev[-1].t == 116.0
    assert s.time == 116.0 and ex.outcome is not None and ex.outcome.ok


def test_one_program_at_a_time() -> None:
    s = Session(SimRobot())
    ex = s.start("HOVER", t0=0.0)
    with pytest.raises(ExecutionError, match="one program at a time"):
        s.run("STOP")
    ex.advance(1.0)
    assert s.run("STOP").ok


@pytest.mark.slow
def test_plot_draws_any_trace_including_an_empty_one(tmp_path) -> None:
    from robochat.interpreter import TraceWriter
    from robochat.interpreter.plot import plot_trace

    tw = TraceWriter(keep=True)
    s = Session(SimRobot(), trace=tw)
    ex = s.start("2 DEPTH GOTO_DEPTH 2 REPEAT 9 0 ANGLE TURN_LEFT 3 DURATION MOVE_FORWARD END SURFACE", t0=0.0)
    ex.emergency_stop(9.0, "test")
    assert len(tw.records) == 3  # goto, turn, the cut forward
    for name, records in (("cut.png", tw.records), ("empty.png", [])):
        out = plot_trace(records, tmp_path / name, stopped_at=9.0 if records else None)
        assert out.read_bytes()[:4] == b"\x89PNG"


def test_ctrl_c_on_the_program_thread_stops_latches_and_propagates() -> None:
    class Interrupting(RecordingBackend):
        def perform(self, command) -> None:  # type: ignore[no-untyped-def]
            super().perform(command)
            if len(self.performed) == 2:
                raise KeyboardInterrupt

    rec = Interrupting()
    s = Session(rec)
    with pytest.raises(KeyboardInterrupt):
        s.run("4 REPEAT HOVER END")
    assert "stop" in rec.methods and s.estop.latched and s.state == "estopped"
    assert s.last_result is not None and s.last_result.status == "estopped"


def test_clocked_and_self_running_executions_are_not_mixed_up() -> None:
    s = Session(SimRobot())
    ex = s.start("HOVER", t0=0.0)
    with pytest.raises(ExecutionError):
        ex.run()
    ex.advance(1.0)
    ex2 = s.run_async("HOVER")
    ex2.wait(5)
    with pytest.raises(ExecutionError):
        ex2.advance(5.0)
    with pytest.raises(ExecutionError, match="instant backend"):
        Session(SimRobot(realtime=True)).start("HOVER", t0=0.0)


def test_bad_backend_specs_are_usage_errors(tmp_path, monkeypatch) -> None:
    from robochat.backends import load_backend
    from robochat.errors import SourceError

    code = "class Thing:\n    pass\n\nclass Boom:\n    def __init__(self):\n        1 / 0\n"
    (tmp_path / "notabot.py").write_text(code)
    monkeypatch.syspath_prepend(str(tmp_path))
    for spec in ("notabot:Thing", "notabot:Missing", "notabot:Boom", "no_such_module_q:X", "sim:"):
        with pytest.raises(SourceError):
            load_backend(spec)
    assert isinstance(load_backend("sim"), SimRobot)


def test_execution_result_is_future_like() -> None:
    s = Session(SimRobot(realtime=True, time_scale=10.0))
    ex = s.run_async("1 DURATION HOVER")  # 1 s at 10x: about 0.1 s
    with pytest.raises(TimeoutError):
        ex.result(timeout=0.0)
    assert ex.outcome is None
    r = ex.result(timeout=30.0)
    assert r.ok and r is ex.outcome and ex.exception() is None
    failing = Session(FailingBackend(fail_at=1))
    ex = failing.run_async("HOVER")
    r = ex.result(timeout=30.0)  # a failed program is a result, as Session.run returns it
    assert r.status == "failed" and ex.exception() is r.error
    with pytest.raises(ExecutionError):
        r.raise_for_status()
