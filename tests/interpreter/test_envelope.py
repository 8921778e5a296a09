"""A plan that breaks the safety envelope is refused, naming the token and the limit, and
nothing moves."""

from __future__ import annotations

import dataclasses

import pytest

from robochat.errors import EnvelopeError
from robochat.interpreter import RecordingBackend, Session
from robochat.language import default_profile


def profile_with(**envelope: float):
    prof = default_profile()
    return dataclasses.replace(prof, envelope=dataclasses.replace(prof.envelope, **envelope))


CASES = [
    # (program, envelope overrides, limit, offending token, its column)
    ("1 POINT 8 SPEED MOVE_FORWARD", {}, "max_speed", "MOVE_FORWARD", 17),
    ("3 REPEAT 1 SPEED 2 0 DURATION DESCEND END", {}, "max_depth", "DESCEND", 31),
    ("4 5 DEPTH GOTO_DEPTH", {}, "max_depth", "GOTO_DEPTH", 11),
    ("6 0 0 DURATION HOVER HOVER", {"max_mission_time": 1000.0}, "max_mission_time", "HOVER", 22),
    ("5 REPEAT STOP END", {"max_actions": 3}, "max_actions", "STOP", 10),
    ("2 REPEAT 2 REPEAT 2 REPEAT STOP END END END", {"max_nesting": 2}, "max_nesting", "REPEAT", 21),
    ("1 MACRO 2 REPEAT STOP END END 2 REPEAT 1 RUN END", {"max_nesting": 2}, "max_nesting", "REPEAT", 11),
]


@pytest.mark.parametrize(("text", "env", "limit", "token", "column"), CASES)
def test_envelope_refuses_without_a_backend_call(text: str, env: dict, limit: str, token: str, column: int) -> None:
    rec = RecordingBackend()
    s = Session(rec, profile=profile_with(**env))
    before = dict(s.params)
    with pytest.raises(EnvelopeError) as info:
        s.run(text)
    err = info.value
    assert err.limit == limit
    assert err.token == token and err.line == 1 and err.column == column
    assert limit in str(err) and f"{getattr(s.profile.envelope, limit):g}" in str(err)
    assert rec.calls == []  # nothing moved, not even resume()
    assert s.params == before and s.programs == 0
    assert "^" in err.describe()  # the source line with a caret


def test_offending_action_inside_an_earlier_macro_points_at_the_run() -> None:
    s = Session(RecordingBackend())
    s.run("3 MACRO 1 POINT 9 SPEED MOVE_FORWARD END")
    with pytest.raises(EnvelopeError) as info:
        s.run("HOVER 3 RUN")
    assert info.value.token == "3 RUN" and info.value.column == 9
    assert info.value.value == pytest.approx(1.9)


def test_expansion_stops_at_the_action_limit_without_expanding_everything() -> None:
    # 100**4 actions would take hours to expand; the plan must stop at max_actions + 1.
    s = Session(RecordingBackend(), profile=profile_with(max_actions=1000, max_nesting=8))
    with pytest.raises(EnvelopeError) as info:
        s.plan("1 0 0 REPEAT 1 0 0 REPEAT 1 0 0 REPEAT 1 0 0 REPEAT STOP END END END END")
    assert info.value.limit == "max_actions" and info.value.value == 1001
