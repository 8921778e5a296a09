"""The session's DiveState: what persists across programs, kept as far as each program got."""

from __future__ import annotations

import pytest

from robochat.errors import EnvelopeError
from robochat.interpreter import DiveState, FailingBackend, Session
from robochat.language.nodes import Action, MacroDef

# The last action, then statements that run only once it is done.
TAIL = "HOVER 1 MACRO HOVER END 9 DURATION"


def test_a_finished_program_keeps_everything() -> None:
    s = Session()
    assert s.run(TAIL).ok
    assert dict(s.macros) == {1: MacroDef(1, (Action("HOVER"),))} and s.params["DURATION"] == 9.0


def test_the_statements_after_a_cut_last_action_never_ran() -> None:
    s = Session()
    ex = s.start(TAIL, t0=0.0)
    ex.advance(0.5)
    ex.emergency_stop(0.5, "test")
    assert s.last_result is not None and s.last_result.status == "estopped"
    assert dict(s.macros) == {} and s.params["DURATION"] == s.profile.defaults()["DURATION"]


def test_the_statements_after_a_failed_last_action_never_ran() -> None:
    s = Session(FailingBackend(fail_at=1))
    assert s.run(TAIL).status == "failed"
    assert dict(s.macros) == {} and s.params["DURATION"] == s.profile.defaults()["DURATION"]


def test_a_refused_program_leaves_nothing() -> None:
    s = Session()
    before = s.dive
    with pytest.raises(EnvelopeError):
        s.run("1 MACRO HOVER END 5 DURATION 9 9 DEPTH GOTO_DEPTH")
    assert s.dive is before and s.programs == 0


def test_the_state_is_read_only_and_a_callers_dict_cannot_change_it() -> None:
    params = {"DURATION": 2.0}
    state = DiveState(params, {})
    params["DURATION"] = 7.0
    assert state.params["DURATION"] == 2.0
    with pytest.raises(TypeError):
        state.params["DURATION"] = 3.0  # type: ignore[index]
    s = Session()
    with pytest.raises(TypeError):
        s.macros[1] = MacroDef(1, ())  # type: ignore[index]
