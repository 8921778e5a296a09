"""Robot profiles: the vocabulary is data."""

from __future__ import annotations

from pathlib import Path

import pytest

from robochat.errors import DataFileError, RoboChatSyntaxError
from robochat.language import Action, Composer, default_profile, load_profile, parse_program
from robochat.language.profile import ACTION_MOTIONS

LIGHTS = """
[profile]
name = "lights"
[parameters.DURATION]
unit = "s"
default = 1
min = 0
max = 10
[actions.HOVER]
reads = ["DURATION"]
motion = "hover"
[actions.LIGHTS_ON]
reads = []
"""


def test_default_profile_has_the_v1_vocabulary() -> None:
    p = default_profile()
    assert set(p.parameters) == {"ANGLE", "DURATION", "SPEED", "DEPTH"}
    assert set(p.actions) == {
        "MOVE_FORWARD", "MOVE_BACKWARD", "TURN_LEFT", "TURN_RIGHT", "ASCEND", "DESCEND",
        "GOTO_DEPTH", "HOVER", "TAKE_PICTURE", "SURFACE", "STOP",
    }  # fmt: skip
    assert p.actions["TURN_LEFT"].reads == ("ANGLE", "DURATION")
    assert p.actions["GOTO_DEPTH"].reads == ("DEPTH",)
    assert all(a.motion in ACTION_MOTIONS for a in p.actions.values())


def test_a_user_profile_adds_an_action_without_touching_the_grammar(tmp_path: Path) -> None:
    path = tmp_path / "lights.toml"
    path.write_text(LIGHTS)
    prof = load_profile(path)
    assert parse_program("LIGHTS_ON 3 DURATION HOVER", profile=prof).body[0] == Action("LIGHTS_ON")
    assert Composer(prof).feed("LIGHTS_ON").accepted
    with pytest.raises(RoboChatSyntaxError, match="unknown token 'LIGHTS_ON'"):
        parse_program("LIGHTS_ON")  # not in the default profile
    with pytest.raises(RoboChatSyntaxError, match="unknown token 'ANGLE'"):
        parse_program("9 0 ANGLE", profile=prof)


@pytest.mark.parametrize(
    ("patch", "needle"),
    [
        (LIGHTS.replace('reads = []', 'reads = ["SPEED"]'), "unknown parameter 'SPEED'"),
        (LIGHTS.replace("default = 1", "default = 99"), "default 99 is outside [0, 10]"),
        (LIGHTS.replace("[actions.LIGHTS_ON]", "[actions.REPEAT]"), "already a word of the language"),
        (LIGHTS.replace('motion = "hover"', 'motion = "fly"'), "unknown motion 'fly'"),
        (LIGHTS + "\n[envelope]\nmax_altitude = 3\n", "unknown keys max_altitude"),
        ("[profile\n", "invalid TOML"),
    ],
)
def test_bad_profiles_name_the_file_and_reason(tmp_path: Path, patch: str, needle: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(patch)
    with pytest.raises(DataFileError) as info:
        load_profile(path)
    assert needle in str(info.value) and str(path) in str(info.value)


def test_the_defaults_are_a_value_of_the_profile_worked_out_once() -> None:
    """The planner reads ``default_values`` for every program; ``defaults()`` is a copy of it,
    and a profile made from another (``replace``) works out its own."""
    from dataclasses import replace

    p = default_profile()
    assert p.default_values == {name: spec.default for name, spec in p.parameters.items()}
    copy = p.defaults()
    copy["SPEED"] = -1.0
    assert p.default_values["SPEED"] != -1.0 and p.defaults() == dict(p.default_values)
    speed = replace(p.parameters["SPEED"], default=0.25)
    q = replace(p, parameters={**p.parameters, "SPEED": speed})
    assert q.default_values["SPEED"] == 0.25 and p.default_values["SPEED"] != 0.25
    assert q.defaults() == dict(q.default_values)
