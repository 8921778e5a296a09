"""The meaning of each construct, checked on the recording backend and the simulator."""

from __future__ import annotations

import math

import pytest

from robochat.errors import RoboChatSemanticError
from robochat.interpreter import RecordingBackend, Session, SimRobot, plan_program
from robochat.language import parse_program
from robochat.language.nodes import Action, MacroDef, Program, Repeat, Reset, RunMacro, SetParam

FIG1 = "4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE"


def performed(*programs: str) -> list[tuple[str, dict[str, float]]]:
    rec = RecordingBackend()
    s = Session(rec)
    for text in programs:
        s.run(text).raise_for_status()
    return [(c.name, c.params) for c in rec.performed]


TF, MF = "TURN_LEFT", "MOVE_FORWARD"
SEMANTICS = [
    # (programs, expected actions with the parameters they read)
    (["MOVE_FORWARD"], [(MF, {"speed": 0.5, "duration": 1.0})]),
    (["3 DURATION 1 POINT 2 5 SPEED MOVE_BACKWARD"], [("MOVE_BACKWARD", {"speed": 1.25, "duration": 3.0})]),
    (["4 5 ANGLE TURN_RIGHT TAKE_PICTURE"], [("TURN_RIGHT", {"angle": 45.0, "duration": 1.0}), ("TAKE_PICTURE", {})]),
    (["5 DEPTH GOTO_DEPTH SURFACE"], [("GOTO_DEPTH", {"depth": 5.0}), ("SURFACE", {})]),
    # an action reads the parameters at the moment it runs
    (["HOVER 3 DURATION HOVER"], [("HOVER", {"duration": 1.0}), ("HOVER", {"duration": 3.0})]),
    # REPEAT runs its body n times, in order; parameters persist across iterations
    (["2 REPEAT HOVER 2 DURATION END"], [("HOVER", {"duration": 1.0}), ("HOVER", {"duration": 2.0})]),
    (["0 REPEAT HOVER END STOP"], [("STOP", {})]),
    # nesting
    (["2 REPEAT 2 REPEAT STOP END TAKE_PICTURE END"], [("STOP", {}), ("STOP", {}), ("TAKE_PICTURE", {})] * 2),
    # MACRO stores without running; RUN expands
    (["1 MACRO STOP END"], []),
    (["1 MACRO STOP HOVER END 1 RUN 1 RUN"], [("STOP", {}), ("HOVER", {"duration": 1.0})] * 2),
    # macros calling macros, across programs
    (["1 MACRO STOP END", "2 MACRO 1 RUN TAKE_PICTURE END", "2 REPEAT 2 RUN END"],
     [("STOP", {}), ("TAKE_PICTURE", {})] * 2),
    # parameters persist across programs of a session
    (["7 DURATION", "HOVER"], [("HOVER", {"duration": 7.0})]),
    # RESET restores the profile's defaults
    (["7 DURATION 2 SPEED HOVER RESET HOVER MOVE_FORWARD"],
     [("HOVER", {"duration": 7.0}), ("HOVER", {"duration": 1.0}), (MF, {"speed": 0.5, "duration": 1.0})]),
    (["7 DURATION", "RESET", "HOVER"], [("HOVER", {"duration": 1.0})]),
    # a macro reads the parameters when it runs, not when it was defined
    (["1 MACRO HOVER END 4 DURATION 1 RUN"], [("HOVER", {"duration": 4.0})]),
    (["1 MACRO 6 DURATION END 1 RUN HOVER"], [("HOVER", {"duration": 6.0})]),
]


@pytest.mark.parametrize(("programs", "expected"), SEMANTICS, ids=[" | ".join(p) for p, _ in SEMANTICS])
def test_semantics_table(programs: list[str], expected: list[tuple[str, dict[str, float]]]) -> None:
    assert performed(*programs) == expected


def test_fig1_swims_a_square_and_returns_to_the_start() -> None:
    sim = SimRobot()
    s = Session(sim)
    result = s.run(FIG1)
    assert result.ok and result.n_done == 8
    assert performed(FIG1) == [(TF, {"angle": 90.0, "duration": 2.0}), (MF, {"speed": 0.5, "duration": 2.0})] * 4
    x, y, depth, heading = sim.pose
    assert max(abs(x), abs(y), abs(depth)) < 1e-6
    assert min(heading, 360.0 - heading) < 1e-6
    assert sim.time == pytest.approx(16.0)
    # it did swim: the plan visits all four corners of a 1 m square
    plan = plan_program(parse_program(FIG1))
    corners = {(round(p.x, 6) + 0.0, round(p.y, 6) + 0.0) for p in plan.poses}
    assert corners == {(0.0, 1.0), (-1.0, 1.0), (-1.0, 0.0), (0.0, 0.0)}


def test_hand_built_ast_runs_like_text() -> None:
    ast = Program((Repeat(4, (SetParam("ANGLE", 90.0), SetParam("DURATION", 2.0), Action(TF), Action(MF))),))
    assert ast == parse_program(FIG1)
    rec = RecordingBackend()
    Session(rec).run(ast).raise_for_status()
    assert [c.name for c in rec.performed] == [TF, MF] * 4


def test_kinematics_of_each_motion() -> None:
    plan = plan_program(parse_program(
        "1 SPEED 2 DURATION MOVE_FORWARD 9 0 ANGLE TURN_LEFT MOVE_BACKWARD 4 5 ANGLE TURN_RIGHT "
        "0 POINT 5 SPEED DESCEND ASCEND ASCEND 1 0 DEPTH GOTO_DEPTH SURFACE"
    ))
    p = plan.poses
    assert p[0][:2] == pytest.approx((2.0, 0.0))
    assert p[1].heading == 90.0
    assert p[2][:2] == pytest.approx((2.0, -2.0))  # backwards while facing +y
    assert p[3].heading == 45.0
    assert p[4].depth == pytest.approx(1.0)
    assert p[5].depth == pytest.approx(0.0)
    assert p[6].depth == 0.0  # cannot ascend above the surface
    assert p[7].depth == 10.0 and p[8].depth == 0.0
    # goto_depth and surface take the distance over envelope.vertical_speed
    vs = plan.profile.envelope.vertical_speed
    assert plan[7].t_end - plan[7].t_start == pytest.approx(10.0 / vs)
    assert plan[8].t_end - plan[8].t_start == pytest.approx(10.0 / vs)
    assert plan.max_depth == 10.0
    assert plan.distance == pytest.approx(2 + 2 + 1 + 1 + 10 + 10)


def test_a_turn_with_duration_zero_takes_angle_over_turn_rate() -> None:
    plan = plan_program(parse_program("0 DURATION 6 0 ANGLE TURN_LEFT"))
    assert plan.duration == pytest.approx(60.0 / plan.profile.envelope.turn_rate)
    assert plan.poses[0].heading == 60.0


def test_user_added_action_with_motion_none(tmp_path) -> None:
    from robochat.language import load_profile
    from robochat.language.profile import data_file

    text = data_file("profile.toml").read_text()
    text += '\n[actions.LIGHTS_ON]\nreads = ["DURATION"]\nmotion = "none"\n'
    path = tmp_path / "lights.toml"
    path.write_text(text)
    prof = load_profile(path)
    rec = RecordingBackend()
    s = Session(rec, profile=prof)
    s.run("3 DURATION LIGHTS_ON MOVE_FORWARD").raise_for_status()
    assert [(c.name, c.params, c.duration) for c in rec.performed][0] == ("LIGHTS_ON", {"duration": 3.0}, 3.0)
    assert not rec.performed[0].moves


def test_unknown_macro_in_hand_built_ast_is_a_semantic_error() -> None:
    with pytest.raises(RoboChatSemanticError):
        plan_program(Program((RunMacro(5),)))
    with pytest.raises(RoboChatSemanticError, match="calls itself"):
        plan_program(Program((MacroDef(1, (RunMacro(1),)), RunMacro(1))))


def test_reset_node_restores_defaults_in_plan() -> None:
    plan = plan_program(Program((SetParam("DURATION", 9.0), Reset(), Action("HOVER"))))
    assert plan.duration == 1.0 and plan.params_after["DURATION"] == 1.0
    assert math.isclose(plan[0].t_end, 1.0)


def test_session_accepts_the_composers_output_and_scripts() -> None:
    from robochat.language import Composer

    rec = RecordingBackend()
    s = Session(rec)
    composer = Composer(s.profile)
    for word in "2 DURATION 1 MACRO HOVER END 1 RUN EXECUTE".split():
        feedback = composer.feed(word)
    assert s.run(feedback).ok
    results = s.run_script("1 RUN EXECUTE 3 DURATION EXECUTE 1 RUN HOVER")
    assert [r.status for r in results] == ["finished"] * 3
    assert [c.params["duration"] for c in rec.performed] == [2.0, 2.0, 3.0, 3.0]
    with pytest.raises(TypeError):
        s.run(42)
