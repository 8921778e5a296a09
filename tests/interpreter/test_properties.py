"""Properties over generated valid programs (robochat.testing strategies)."""

from __future__ import annotations

import pytest
from hypothesis import given

from robochat.errors import EnvelopeError
from robochat.interpreter import RecordingBackend, Session, SimRobot
from robochat.interpreter.plan import plan_program
from robochat.language.nodes import Script
from robochat.testing import scripts


@pytest.mark.slow
@given(scripts())
def test_plan_equals_what_the_recording_backend_performs(script: Script) -> None:
    import io
    import json

    from robochat.interpreter import trace_record

    rec = RecordingBackend()
    buf = io.StringIO()
    s = Session(rec, trace=buf)
    for program in script.programs:
        calls_before = len(rec.calls)
        lines_before = len(buf.getvalue().splitlines())
        seq0, t0 = s.actions, s.time
        try:
            plan = s.plan(program)
        except EnvelopeError:
            assert len(rec.calls) == calls_before  # refused: nothing moved
            return
        result = s.run(plan)
        assert result.ok
        performed = [c.command for c in rec.calls[calls_before:] if c.method == "perform"]
        assert performed == list(plan.commands)
        traced = [json.loads(x) for x in buf.getvalue().splitlines()[lines_before:]]
        predicted = [trace_record(seq0 + a.seq, a.command, t0 + a.t_start, t0 + a.t_end, a.pose) for a in plan]
        assert traced == predicted
        assert s.params == dict(plan.params_after)


@pytest.mark.slow
@given(scripts())
def test_simulator_ends_where_the_plan_predicts(script: Script) -> None:
    sim = SimRobot()
    s = Session(sim)
    for program in script.programs:
        try:
            plan = s.plan(program)
        except EnvelopeError:
            return
        assert s.run(plan).ok
        assert sim.pose == plan.end_pose and s.pose == plan.end_pose
        assert sim.time == pytest.approx(s.time, abs=1e-9)


@pytest.mark.slow
@given(scripts())
def test_trace_matches_plan_and_stepped_run(script: Script) -> None:
    import io
    import json

    buf_a, buf_b = io.StringIO(), io.StringIO()
    inline, stepped = Session(SimRobot(), trace=buf_a), Session(SimRobot(), trace=buf_b)
    for program in script.programs:
        try:
            plan = inline.plan(program)
        except EnvelopeError:
            return
        inline.run(plan)
        ex = stepped.start(program, t0=stepped.time)
        ex.advance(stepped.time + plan.duration)
        assert ex.outcome is not None and ex.outcome.ok
    a = [json.loads(x) for x in buf_a.getvalue().splitlines()]
    b = [json.loads(x) for x in buf_b.getvalue().splitlines()]
    assert a == b


def test_hand_written_plan_is_pure() -> None:
    from robochat.language import parse_program

    prog = parse_program("2 REPEAT 1 DEPTH GOTO_DEPTH SURFACE END")
    assert plan_program(prog).commands == plan_program(prog).commands
