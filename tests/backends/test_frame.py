"""The vehicle frame -> RoboChat frame conversion (one place), and the MAVLink numbers we rely on."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from robochat.backends.frame import Frame, depth_from_relative_alt, wrap180, wrap360
from robochat.interpreter.model import Command, Pose, advance

coord = st.floats(-1e4, 1e4, allow_nan=False)
angle = st.floats(-720, 720, allow_nan=False)


@given(coord, coord, angle, coord, coord, st.floats(0, 100), angle)
def test_pose_and_vehicle_are_inverses(n0: float, e0: float, yaw0: float, n: float, e: float, d: float, yaw: float):
    f = Frame(n0, e0, yaw0)
    p = f.pose(n, e, d, yaw)
    assert 0 <= p.heading < 360
    n2, e2, d2, yaw2 = f.vehicle(p)
    assert n2 == pytest.approx(n, abs=1e-6) and e2 == pytest.approx(e, abs=1e-6) and d2 == d
    assert abs(wrap180(yaw2 - yaw)) < 1e-6


@given(coord, coord, angle, st.floats(-360, 360), st.floats(0.01, 50))
def test_moving_along_a_robochat_heading_is_the_planned_move(n0, e0, yaw0, heading, dist) -> None:
    """A vehicle at the origin, heading ``heading`` in RoboChat's frame, moves ``dist`` along its
    compass yaw: the pose is where the planner's ``advance`` puts a MOVE_FORWARD."""
    f = Frame(n0, e0, yaw0)
    yaw = f.yaw_of(heading)
    r = math.radians(yaw)
    got = f.pose(n0 + dist * math.cos(r), e0 + dist * math.sin(r), 0.0, yaw)
    want = advance(Pose(0.0, 0.0, 0.0, wrap360(heading)), Command("MOVE_FORWARD", "forward", {}, 1.0, distance=dist))
    assert got.x == pytest.approx(want.x, abs=1e-6) and got.y == pytest.approx(want.y, abs=1e-6)
    assert abs(wrap180(got.heading - want.heading)) < 1e-6


@given(angle, st.floats(0.1, 179))
def test_turning_left_is_counter_clockwise_so_the_compass_heading_falls(yaw0: float, turn: float) -> None:
    f = Frame(0.0, 0.0, yaw0)
    assert f.heading(yaw0) == 0.0
    assert f.heading(yaw0 - turn) == pytest.approx(turn)  # compass decreases: a left turn
    assert f.heading(yaw0 + turn) == pytest.approx(360 - turn)


def test_north_start_axes_and_depth_sign() -> None:
    f = Frame(0.0, 0.0, 0.0)  # started facing north: x is north, y (left) is west
    assert f.pose(1.0, 0.0, 0.0, 0.0)[:2] == pytest.approx((1.0, 0.0))
    assert f.pose(0.0, -1.0, 0.0, 0.0)[:2] == pytest.approx((0.0, 1.0))
    assert f.pose(0.0, 0.0, 0.0, 270.0).heading == pytest.approx(90.0)  # facing west: turned left 90
    assert depth_from_relative_alt(-2055) == pytest.approx(2.055)  # ref "Depth": 2.06 m deep
    assert wrap180(-180.0) == 180.0 and wrap180(190.0) == pytest.approx(-170.0) and wrap360(-1e-17) == 0.0


def test_the_numbers_agree_with_pymavlinks_definitions() -> None:
    pytest.importorskip("pymavlink")
    from pymavlink.dialects.v20 import ardupilotmega as m

    from robochat.backends import _mavlink_ids as b  # the one place the backend's ids come from
    from robochat.backends import mavlink as backend
    from robochat.backends import mavlink_sim as sim

    assert (backend.SUBMARINE, backend.ALT_HOLD, backend.FORCE_DISARM) == (b.SUBMARINE, b.ALT_HOLD, b.FORCE_DISARM)

    assert b.SUBMARINE == m.MAV_TYPE_SUBMARINE == 12
    assert b.ALT_HOLD == sim.ALT_HOLD == m.SUB_MODE_ALT_HOLD == 2
    assert b.SURFACE == sim.SURFACE == m.SUB_MODE_SURFACE == 9
    assert sim.MANUAL == m.SUB_MODE_MANUAL == 19
    assert (b.CMD_SET_MODE, b.CMD_ARM, b.CMD_INTERVAL, b.CMD_DIGICAM, b.CMD_CAPTURE) == (
        m.MAV_CMD_DO_SET_MODE, m.MAV_CMD_COMPONENT_ARM_DISARM, m.MAV_CMD_SET_MESSAGE_INTERVAL,
        m.MAV_CMD_DO_DIGICAM_CONTROL, m.MAV_CMD_IMAGE_START_CAPTURE,
    )  # fmt: skip
    assert m.MAV_RESULT_ACCEPTED == 0 and m.MAV_RESULT_FAILED == 4
    assert sim.ARMED_FLAG == 128 and 81 | sim.ARMED_FLAG == 209  # base_mode disarmed / armed (ref)
    assert b.FORCE_DISARM == sim.FORCE_DISARM == 21196


def test_speed_to_x_reads_the_reference_table_backwards() -> None:
    from robochat.backends._mavlink_settings import THRUST_TABLE, speed_to_x

    for x, v in THRUST_TABLE:
        assert speed_to_x(THRUST_TABLE, v) == pytest.approx(x)
        assert speed_to_x(THRUST_TABLE, -v) == pytest.approx(-x)
    assert speed_to_x(THRUST_TABLE, 0.0) == 0.0
    assert speed_to_x(THRUST_TABLE, 5.0) == 1000.0


@given(st.lists(st.floats(0.001, 3.0), min_size=2, max_size=20))
def test_speed_to_x_is_monotonic(speeds: list[float]) -> None:
    from robochat.backends._mavlink_settings import THRUST_TABLE, speed_to_x

    xs = [speed_to_x(THRUST_TABLE, v) for v in sorted(speeds)]
    assert xs == sorted(xs) and all(0 < x <= 1000 for x in xs)
