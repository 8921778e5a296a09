"""The planner with a profile's [dynamics] (the shipped bluerov2 profile): properties of the
model, the issue-25 targets measured on ArduSub, refusal and clamping beyond the top speed,
and profiles without dynamics planning exactly as before."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from robochat._resources import data_file
from robochat.cli import main
from robochat.errors import DataFileError, EnvelopeError
from robochat.interpreter import dynamics as dyn
from robochat.interpreter.plan import plan_program
from robochat.interpreter.session import Session
from robochat.interpreter.sim import SimRobot
from robochat.language import default_profile, parse_program
from robochat.language.profile import Dynamics, Profile, load_profile, resolve_profile, shipped_profile
from robochat.testing import programs

BLUEROV2 = shipped_profile("bluerov2")
D = BLUEROV2.dynamics
assert D is not None

distances = st.floats(0.0, 500.0, allow_nan=False)
speeds = st.floats(0.0, 2.0, allow_nan=False)


def _plan(text: str, profile: Profile = BLUEROV2):  # type: ignore[no-untyped-def]
    return plan_program(parse_program(text, profile=profile), profile=profile)


# -- the model ---------------------------------------------------------------------------------
@given(distances, distances, st.floats(1e-3, 2.0))
def test_move_time_is_monotone_in_distance(a: float, b: float, v: float) -> None:
    lo, hi = sorted((a, b))
    assert dyn.move_time(lo, v, D) <= dyn.move_time(hi, v, D)
    assert abs(dyn.move_covered(lo, D)) <= abs(dyn.move_covered(hi, D))


@given(distances.filter(lambda d: d > 0), st.floats(1e-3, 2.0))
def test_a_move_is_never_faster_than_its_speed_or_the_top_speed(d: float, v: float) -> None:
    t = dyn.move_time(d, v, D)
    assert t > 0
    assert d / t <= min(v, D.top_speed)
    assert 0 < dyn.move_covered(d, D) <= d


@given(st.floats(0.0, 3600.0, allow_nan=False), st.floats(0.0, 3600.0, allow_nan=False))
def test_turns_are_monotone_and_never_faster_than_the_turn_rate(a: float, b: float) -> None:
    lo, hi = sorted((a, b))
    assert dyn.turn_time(lo, D) <= dyn.turn_time(hi, D)
    if hi > 0:
        assert hi / dyn.turn_time(hi, D) < D.turn_rate


@given(st.floats(-1000.0, 1000.0, allow_nan=False), st.floats(0.01, 2.0))
def test_depth_changes_are_never_faster_than_their_speed(change: float, w: float) -> None:
    t = dyn.depth_time(change, w, D)
    assert (t == 0) == (change == 0)
    if change:
        assert abs(change) / t < w


def test_the_drag_terms_match_the_closed_forms() -> None:
    # Speeding up loses L ln 2 without linear drag; coasting from 0 covers nothing.
    no_linear = dataclasses.replace(D, linear_drag=1e-12)
    assert dyn.spin_up_loss(1.0, no_linear) == pytest.approx(D.drag_length * math.log(2), rel=1e-6)
    assert dyn.coast_distance(0.0, D) == 0.0
    # Coasting from 1.033 m/s (measured 0.67-0.70 m) and 0.258 m/s (0.36 m): within 10 %.
    assert dyn.coast_distance(1.033, D) == pytest.approx(0.685, rel=0.1)
    assert dyn.coast_distance(0.258, D) == pytest.approx(0.36, rel=0.1)


# -- the targets (issue 25, measured on ArduSub SITL) ------------------------------------------
def test_the_square_takes_what_the_firmware_took() -> None:
    square = Path(__file__).parents[2] / "examples" / "square.rc"
    plan = _plan(square.read_text())
    assert 55.0 <= plan.duration <= 75.0  # 55-75 s on the firmware
    turns = [a.t_end - a.t_start for a in plan if a.name == "TURN_LEFT"]
    legs = [a for a in plan if a.name == "MOVE_FORWARD"]
    assert all(6.9 * 0.75 <= t <= 7.7 * 1.25 for t in turns)
    assert all(7.0 * 0.75 <= a.t_end - a.t_start <= 12.0 * 1.25 for a in legs)
    assert all(a.command.distance == pytest.approx(0.90) for a in legs)  # each leg covered 0.90 m
    assert math.hypot(plan.end_pose.x, plan.end_pose.y) < 0.5


def test_a_4_m_move_at_speed_1_takes_what_the_firmware_took() -> None:
    plan = _plan("1 SPEED 4 DURATION MOVE_FORWARD")
    assert plan.duration == pytest.approx(7.9, rel=0.25)
    assert abs(plan.end_pose.x - 4.0) < 0.5


@pytest.mark.parametrize(
    ("speed", "duration", "v"), [("0 POINT 2 5", "1 6", 0.25), ("0 POINT 5", "8", 0.5), ("1", "4", 1.0)]
)
def test_4_m_moves_at_each_speed_take_longer_than_speed_times_duration(speed: str, duration: str, v: float) -> None:
    plan = _plan(f"{speed} SPEED {duration} DURATION MOVE_FORWARD")
    assert plan.commands[0].drive_distance == pytest.approx(4.0)
    assert 4.0 / v < plan.duration < 4.0 / v + 8.0
    assert abs(plan.end_pose.x - 4.0) < 0.5


def test_beyond_the_top_speed_is_refused_at_the_action(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    with pytest.raises(EnvelopeError, match="top speed") as err:
        _plan("1 POINT 5 SPEED 3 DURATION MOVE_FORWARD")
    assert err.value.token == "MOVE_FORWARD"
    prog = tmp_path / "fast.rc"
    prog.write_text("1 POINT 5 SPEED 3 DURATION MOVE_FORWARD EXECUTE\n")
    assert main(["check", "--profile", "bluerov2", str(prog)]) == 1
    assert "dynamics.top_speed = 1 m/s" in capsys.readouterr().out
    with pytest.raises(EnvelopeError, match="vertical_top_speed"):
        _plan("0 POINT 9 SPEED 2 DURATION DESCEND")


def test_clamping_keeps_the_distance_takes_longer_and_warns(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    clamp = dataclasses.replace(BLUEROV2, dynamics=dataclasses.replace(D, over_limit="clamp"),
                                envelope=dataclasses.replace(BLUEROV2.envelope, max_speed=2.0))  # fmt: skip
    plan = _plan("1 POINT 5 SPEED 3 DURATION MOVE_FORWARD", clamp)
    cmd = plan.commands[0]
    assert cmd.drive_distance == pytest.approx(4.5) and cmd.drive_time == pytest.approx(4.5)  # at 1 m/s
    assert plan.duration == pytest.approx(dyn.move_time(4.5, 1.0, D))
    assert len(plan.warnings) == 1 and "clamped to 1 m/s" in plan.warnings[0]


def test_a_backend_is_given_the_divers_distance_and_time() -> None:
    cmd = _plan("0 POINT 5 SPEED 2 DURATION MOVE_FORWARD 1 DURATION DESCEND").commands
    assert (cmd[0].drive_distance, cmd[0].drive_time) == (1.0, 2.0)
    assert cmd[0].distance == pytest.approx(0.9) and cmd[0].duration > 2.0
    assert (cmd[1].drive_distance, cmd[1].drive_time) == (0.5, 1.0)


def test_ascending_past_the_surface_takes_the_time_of_the_depth_it_has() -> None:
    plan = _plan("1 DURATION DESCEND 0 POINT 5 SPEED 4 DURATION ASCEND")
    assert plan.end_pose.depth == 0.0
    assert plan[1].t_end - plan[1].t_start == pytest.approx(dyn.depth_time(0.5, 0.5, D))


def test_the_simulator_ends_where_the_plan_says() -> None:
    prog = parse_program("4 REPEAT 9 0 ANGLE TURN_LEFT MOVE_FORWARD END 5 DEPTH GOTO_DEPTH SURFACE",
                         profile=BLUEROV2)  # fmt: skip
    plan = plan_program(prog, profile=BLUEROV2)
    s = Session(SimRobot(), profile=BLUEROV2)
    result = s.run(prog)
    assert result.ok
    assert tuple(s.pose) == pytest.approx(tuple(plan.end_pose))
    assert s.time == pytest.approx(plan.duration)


# -- without dynamics: exactly as before --------------------------------------------------------
@pytest.mark.slow
@given(programs())
def test_profiles_without_dynamics_plan_speed_times_duration(program) -> None:  # type: ignore[no-untyped-def]
    prof = default_profile()
    assert prof.dynamics is None
    try:
        plan = plan_program(program, profile=prof)
    except EnvelopeError:
        return
    for cmd in plan.commands:
        assert cmd.command_time is None and cmd.command_distance is None
        assert cmd.drive_time == cmd.duration
        if cmd.motion in ("forward", "backward"):
            assert abs(cmd.distance) == cmd.params["speed"] * cmd.params["duration"]
            assert cmd.duration == cmd.params["duration"]
    assert plan.warnings == ()


def test_the_default_square_is_still_16_seconds() -> None:
    plan = _plan("4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END", default_profile())
    assert plan.duration == 16.0 and plan.distance == 4.0


# -- the profile ---------------------------------------------------------------------------------
def test_profiles_by_name() -> None:
    assert resolve_profile("bluerov2") is BLUEROV2
    assert resolve_profile("aqua-sim") is default_profile()
    assert resolve_profile(str(data_file("bluerov2.toml"))).dynamics == D
    with pytest.raises(DataFileError, match="shipped: aqua-sim, bluerov2"):
        shipped_profile("nautilus")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("move_settle = 4.5", "move_settle = -1"), "dynamics.move_settle must be at least 0"),
        (("top_speed = 1.0", "top_speed = nan"), "dynamics.top_speed must be a finite number"),
        (("over_limit = \"refuse\"", "over_limit = \"ignore\""), "over_limit must be one of refuse, clamp"),
        (("turn_settle = 1.3", "turn_settle = 1.3\nwarp = 9"), "unknown keys warp"),
        (("surface_speed = 1.0", ""), "missing surface_speed"),
    ],
)
def test_bad_dynamics_name_their_key_and_file(tmp_path: Path, change: tuple[str, str], message: str) -> None:
    text = data_file("bluerov2.toml").read_text()
    old, new = change
    assert old in text
    path = tmp_path / "mine.toml"
    path.write_text(text.replace(old, new))
    with pytest.raises(DataFileError, match=message) as err:
        load_profile(path)
    assert str(path) in str(err.value)


def test_dynamics_is_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        D.top_speed = 9.0  # type: ignore[misc]
    assert isinstance(D, Dynamics)
