"""The robot's answers to the diver (issue 21): one signal per decision, to every backend."""

from __future__ import annotations

import io

import numpy as np

from robochat.gestures.observation import Observation
from robochat.gestures.result import Recognition, Refusal, Verdict
from robochat.interpreter import SIGNALS, Session, Signal, SignalEvent, SimRobot, TraceWriter, read_trace
from robochat.live.journal import Journal, read_journal
from robochat.live.stream import TokenStream

OBS = Observation(points=np.zeros((0, 4)))


def signals(stream: TokenStream) -> list[Signal]:
    return [e.signal for e in stream.events if isinstance(e, SignalEvent)]


def cards(stream: TokenStream, text: str, t: float) -> float:
    for w in text.split():
        t += 1.0
        stream.card(t, w)
    return t


def test_every_signal_is_documented() -> None:
    import ast
    import inspect

    body = ast.parse(inspect.getsource(Signal)).body[0].body  # type: ignore[attr-defined]
    documented = {
        a.targets[0].id
        for a, d in zip(body, body[1:], strict=False)
        if isinstance(a, ast.Assign) and isinstance(d, ast.Expr) and isinstance(d.value, ast.Constant)
    }
    assert len(SIGNALS) == 8 and documented == {s.name for s in SIGNALS}


def test_a_program_is_answered_token_by_token_then_ready_running_finished() -> None:
    robot = SimRobot()
    s = TokenStream(Session(robot))
    t = cards(s, "2 DURATION HOVER EXECUTE", 0.0)
    s.finish(t + 10)
    assert signals(s) == [Signal.ACCEPTED] * 3 + [Signal.READY, Signal.RUNNING, Signal.FINISHED]
    assert [e.signal for e in robot.signals] == signals(s)  # the backend got each of them


def test_a_refused_gesture_is_answered_not_understood_and_the_cards_held() -> None:
    s = TokenStream(Session())
    t = cards(s, "4 REPEAT", 0.0)
    rec = Recognition(None, best="two", verdict=Verdict.UNSURE, refusal=Refusal.MODEL)
    s.gesture(t + 1, t + 0.5, OBS, rec, ())
    cards(s, "HOVER END EXECUTE", t + 1)
    # The held EXECUTE: the program without the hole is read back (READY), for the diver's OK.
    assert signals(s) == [Signal.ACCEPTED] * 2 + [Signal.NOT_UNDERSTOOD] + [Signal.HELD] * 3 + [Signal.READY]
    assert s.programs == []
    stray = Recognition(None, best="five", verdict=Verdict.NOT_A_GESTURE)
    s.gesture(t + 9, t + 8, OBS, stray, ())
    last = [e for e in s.events if isinstance(e, SignalEvent)][-1]
    assert last.signal is Signal.NOT_UNDERSTOOD and "ignored" in last.detail


def test_a_rejected_card_and_the_estop_are_answered() -> None:
    s = TokenStream(Session())
    t = cards(s, "END ESTOP", 0.0)
    assert signals(s) == [Signal.NOT_UNDERSTOOD, Signal.ESTOPPED]
    cards(s, "RESUME", t)
    assert signals(s)[-1] is Signal.ACCEPTED


def test_signals_go_into_the_trace_between_the_actions_and_into_the_journal(tmp_path) -> None:
    trace = tmp_path / "t.jsonl"
    s = TokenStream(Session(trace=TraceWriter(trace)))
    out = io.StringIO()
    jr = Journal(out)
    jr.header(source="test")
    s.subscribe(jr.event, first=True)
    t = cards(s, "HOVER EXECUTE", 0.0)
    s.finish(t + 10)
    s.session.close()
    with_signals = read_trace(trace, signals=True)
    assert [r.get("signal", r.get("action")) for r in with_signals] == ["accepted", "ready", "running", "HOVER",
                                                                          "finished"]  # fmt: skip
    assert [r["action"] for r in read_trace(trace)] == ["HOVER"]  # readers of actions see only them
    (tmp_path / "j.jsonl").write_text(out.getvalue())
    recs = read_journal(tmp_path / "j.jsonl")
    assert [r["signal"] for r in recs if r["type"] == "signal"] == ["accepted", "ready", "running", "finished"]


# -- motion answers (off by default) -----------------------------------------------------------
def _answers(s: TokenStream) -> list[tuple[str, str]]:
    return [(e.answer.value, e.signal.value) for e in s.events if e.kind == "answer"]


def test_motion_answers_are_off_by_default() -> None:
    s = TokenStream(Session())
    cards(s, "HOVER OK", 0.0)
    assert _answers(s) == [] and s.session.backend.answers == []


def test_the_idle_robot_bobs_for_yes_and_wiggles_for_no_and_stays_where_it_was() -> None:
    s = TokenStream(Session(), motion=True)
    cards(s, "HOVER OK", 0.0)  # OK with nothing to confirm: NOT UNDERSTOOD
    assert _answers(s) == [("yes", "accepted"), ("no", "not_understood")]
    robot = s.session.backend
    assert [a.answer.value for a in robot.answers] == ["yes", "no"] and robot.pose == (0.0, 0.0, 0.0, 0.0)


def test_no_motion_answer_while_a_program_runs() -> None:
    s = TokenStream(Session(), motion=True)
    for k, w in enumerate("2 0 DURATION HOVER EXECUTE".split(), start=1):
        s.card(float(k), w)  # a 20 s HOVER from 5 s
    n = len(_answers(s))
    s.card(10.0, "MOVE_FORWARD")
    assert len(_answers(s)) == n  # running: answered by the lights alone
    s.card(30.0, "TURN_LEFT")
    assert len(_answers(s)) == n + 1  # idle again: the bob


def test_no_bob_that_would_leave_the_envelope() -> None:
    from robochat.interpreter import Pose

    deepest = Session().profile.envelope.max_depth
    session = Session(SimRobot(pose=Pose(0.0, 0.0, deepest, 0.0)))
    s = TokenStream(session, motion=True)
    cards(s, "HOVER OK", 0.0)
    assert _answers(s) == [("no", "not_understood")]  # no bob below the deepest; the wiggle only turns


def test_answers_go_into_the_journal_and_replay_makes_them_again(tmp_path) -> None:
    from robochat.live.journal import Journal, read_journal
    from robochat.live.replay import replay

    j = tmp_path / "dive.jsonl"
    s = TokenStream(Session(), motion=True)
    with Journal(j) as jr:
        jr.header(source="test", motion_answers=True)
        s.subscribe(jr.event, first=True)
        cards(s, "HOVER OK", 0.0)
        jr.write({"type": "end", "t": 10.0, "frames": 0})
    kinds = [r["type"] for r in read_journal(j)]
    assert kinds.count("answer") == 2
    out = tmp_path / "again.jsonl"
    replay(j, journal=out)
    assert [r["answer"] for r in read_journal(out) if r["type"] == "answer"] == ["yes", "no"]
