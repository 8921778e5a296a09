"""What the MAVLink backend does for each action, and how it decides the action is done.

Each action runs on the vehicle's clock, checks for stop(), a lost link or a disarm on every
tick, and times out after ``timeout_factor`` x its expected time + ``timeout_margin`` with a
:class:`~robochat.backends.mavlink.VehicleError` (the interpreter then stops the vehicle:
neutral, disarmed). docs/mavlink.md describes the same in words; ref = the ArduSub reference.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from typing import Any, Protocol

from robochat.backends._mavlink_errors import VehicleError
from robochat.backends._mavlink_settings import MavlinkSettings
from robochat.backends.frame import Frame, wrap180, wrap360
from robochat.interpreter.model import Command, Pose

__all__ = ["ActionHost", "perform"]


class ActionHost(Protocol):
    """What the actions need from the backend (:class:`~robochat.backends.mavlink.MavlinkBackend`
    is one): its settings, its link, the frame and the pose, the heading turns aim at, and a
    few of its commands. Nothing else of the backend is touched here."""

    settings: MavlinkSettings
    nominal: float  # the absolute heading turns aim at (RoboChat's frame, deg)

    @property
    def link(self) -> Any: ...  # robochat.backends._mavlink_link.Link

    @property
    def frame(self) -> Frame | None: ...

    @property
    def pose(self) -> Pose: ...

    def wait_vehicle(self, done: Callable[[], bool], seconds: float, action: str = "") -> bool: ...

    def speed_x(self, speed: float) -> float: ...

    def set_thrust(self, speed: float) -> None: ...

    def set_mode(self, mode: int, name: str) -> None: ...

    def enter_mode(self) -> None: ...

    def refused(self, cmd: int, what: str, result: int | None, sent: float) -> Exception: ...


_log = logging.getLogger("robochat.backends.mavlink")
DEAD_BAND = 140.0  # just above the ESC dead band, |x| < 125 (ref "Moving")


def _error(msg: str) -> Exception:
    return VehicleError(msg)


def _timeout(b: ActionHost, expected: float) -> float:
    return b.settings.timeout_factor * max(0.0, expected) + b.settings.timeout_margin


def perform(b: ActionHost, cmd: Command) -> None:
    motion = cmd.motion
    if motion in ("forward", "backward"):
        _move(b, cmd)
    elif motion in ("turn_left", "turn_right"):
        _turn(b, cmd)
    elif motion in ("ascend", "descend", "goto_depth"):
        _depth(b, cmd)
    elif motion == "surface":
        _surface(b, cmd)
    elif motion == "hover":
        _hover(b, cmd, cmd.duration)
    elif cmd.name == "TAKE_PICTURE":
        _picture(b, cmd)
    else:  # stop, and a user's action with no MAVLink meaning (say LIGHTS_ON): neutral, held
        if motion != "stop":
            _log.info("%s has no MAVLink action: the vehicle holds still for %g s", cmd.name, cmd.duration)
        _hover(b, cmd, cmd.duration)


# -- turns ----------------------------------------------------------------------------------
def _turn(b: ActionHost, cmd: Command) -> None:
    """Turn to an absolute target heading (the previous target + the angle, so errors do not add
    up over a REPEAT), closed on ATTITUDE.yaw: r = +-turn_r until the angle left is at most
    turn_lead x the yaw rate, r = 0 until the rate dies out (settle_time at most), then
    corrections at correction_r until within turn_tolerance (ref "Heading and turning")."""
    st, link = b.settings, b.link
    b.nominal = wrap360(b.nominal + cmd.turn)
    target = b.nominal
    tol = st.turn_tolerance

    def heading() -> float:
        return b.pose.heading

    def rate() -> float:  # RoboChat's heading rate: counter-clockwise, so minus the compass rate
        return -link.tel.yaw_rate

    expected = abs(cmd.turn) / 16.0 + 2 * st.settle_time  # r = 300 turns at about 16 deg/s (ref)
    end = link.clock.now() + _timeout(b, expected)
    r_mag = st.turn_r
    while True:
        err = wrap180(target - heading())
        if abs(err) <= tol and abs(rate()) < 1.0:
            return
        if link.clock.now() > end:
            raise _error(f"{cmd.name} did not converge: heading error {err:+.1f} deg after "
                         f"{_timeout(b, expected):.0f} s (tolerance {tol:g} deg)")  # fmt: skip
        if abs(err) > tol:
            sign = 1.0 if err > 0 else -1.0
            # MANUAL_CONTROL r > 0 yaws clockwise (compass); a left (counter-clockwise) turn is r < 0.
            link.set_sticks(r=-sign * r_mag)

            def near(sign: float = sign) -> bool:
                left = sign * wrap180(target - heading())
                return left <= st.turn_lead * max(0.0, sign * rate())

            b.wait_vehicle(near, end - link.clock.now(), cmd.name)
            link.set_sticks(r=0)
        b.wait_vehicle(lambda: abs(rate()) < 1.0, st.settle_time, cmd.name)
        r_mag = st.correction_r


# -- moves ----------------------------------------------------------------------------------
def _move(b: ActionHost, cmd: Command) -> None:
    # drive_*: the diver's distance and time (a profile's [dynamics] plans the vehicle's own).
    distance, duration = cmd.drive_distance, cmd.drive_time
    speed = cmd.params.get("speed", abs(distance) / duration if duration else 0.0)
    speed = math.copysign(min(abs(speed), b.settings.max_speed()), distance or 1.0)
    if duration <= 0 or speed == 0:
        return
    if b.settings.use_position and b.link.local() is not None:
        _servo(b, cmd, distance, speed, duration)
    else:
        _timed(b, cmd, speed, duration)


def _yaw_hold(b: ActionHost) -> float:
    """The MANUAL_CONTROL r that holds the aimed heading during a move (``heading_hold``): 0
    within 1 deg, else just past the yaw dead band (r = 100 turns nothing, 200 turns 8 deg/s; ref
    "Heading and turning") and more for a larger error, at most r = 300."""
    if not b.settings.heading_hold:
        return 0.0
    err = wrap180(b.nominal - b.pose.heading)  # counter-clockwise positive
    if abs(err) <= 1.0:
        return 0.0
    return -math.copysign(min(300.0, 130.0 + 20.0 * abs(err)), err)  # r > 0 yaws clockwise


def _timed(b: ActionHost, cmd: Command, speed: float, duration: float) -> None:
    """No position estimate: x from the thrust table for the speed, held for the duration less
    what coasting adds (coast_time) plus what speeding up loses (spin_up), then coasting for
    coast_wait (ref "Moving": this flew the 1 m square to 0.29 m)."""
    st, link = b.settings, b.link
    hold = max(0.5 * duration, duration + st.spin_up - st.coast_time)
    x = b.speed_x(speed)
    link.set_sticks(x=x, r=_yaw_hold(b))
    b.set_thrust(speed)

    def steer() -> bool:
        link.set_sticks(x=x, r=_yaw_hold(b))
        return False

    b.wait_vehicle(steer, hold, cmd.name)
    link.set_sticks()
    b.set_thrust(0.0)
    b.wait_vehicle(lambda: False, st.coast_wait, cmd.name)


def _servo(b: ActionHost, cmd: Command, distance: float, speed: float, duration: float) -> None:
    """With LOCAL_POSITION_NED: follow a point moving at the speed along the target heading for
    the duration, then stop on the end point; done within position_tolerance and nearly still
    (ref "Moving": a velocity servo closed the 1 m square to 3 cm)."""
    st, link = b.settings, b.link
    start = link.local()
    assert start is not None
    yaw = math.radians(b.frame.yaw_of(b.nominal) if b.frame is not None else link.tel.yaw)
    ux, uy = math.cos(yaw), math.sin(yaw)  # the track, in (north, east)
    t0 = link.clock.now()
    end = t0 + _timeout(b, duration + 3.0)

    def step() -> bool:
        now = link.local()
        if now is None:
            if time.monotonic() - link.tel.heartbeat_at > 0.3:
                return False  # the whole link is quiet: the link watch decides
            raise _error(f"{cmd.name}: the position estimate (LOCAL_POSITION_NED) stopped")
        dn, de = now[0] - start[0], now[1] - start[1]
        along, cross = dn * ux + de * uy, -dn * uy + de * ux  # cross > 0: right of the track
        v_along = now[3] * ux + now[4] * uy
        t = link.clock.now() - t0
        ramp = t < duration
        ref = distance * min(1.0, t / duration)
        v_ref = speed if ramp else 0.0
        x = b.speed_x(v_ref) + 400.0 * (ref - along) + 1200.0 * (v_ref - v_along)
        left = distance - along
        if not ramp and abs(left) > st.position_tolerance / 2 and 0 < abs(x) < DEAD_BAND:
            x = math.copysign(DEAD_BAND, x)  # below |x| = 125 nothing moves (ref "Moving")
        link.set_sticks(x=x, y=-500.0 * cross, r=_yaw_hold(b))
        return not ramp and abs(left) <= st.position_tolerance and abs(v_along) < 0.05

    if not b.wait_vehicle(step, end - link.clock.now(), cmd.name):
        raise _error(f"{cmd.name} did not reach its end point within {_timeout(b, duration + 3.0):.0f} s")
    link.set_sticks()


# -- depth ----------------------------------------------------------------------------------
def _depth(b: ActionHost, cmd: Command) -> None:
    """Depth changes in ALT_HOLD: a depth target moving at the action's vertical speed (SPEED, or
    the envelope's vertical speed for GOTO_DEPTH), re-sent at 5 Hz (one message moves at most
    1.1 m, ref "Depth"); done when the measured depth is within depth_tolerance for 0.5 s."""
    link, st = b.link, b.settings
    if st.mode == "STABILIZE":  # it holds no depth: a depth target would be ignored until the timeout
        raise _error(f"{cmd.name} needs a depth-holding mode (ALT_HOLD or POSHOLD); this vehicle is driven in "
                     "STABILIZE (the profile's [backend.mavlink] mode)")  # fmt: skip
    start = b.pose.depth
    duration = cmd.drive_time  # the diver's (a profile's [dynamics] plans the settling too)
    if cmd.target_depth is not None:
        final = cmd.target_depth
        speed = abs(final - start) / duration if duration > 0 else 0.3
    else:
        final = max(0.0, start + cmd.drive_distance)
        speed = abs(cmd.drive_distance) / duration if duration > 0 else 0.3
    speed = max(0.05, min(speed, 1.0))
    travel = abs(final - start) / speed
    t0 = link.clock.now()
    end = t0 + _timeout(b, travel + 2.0)
    inside_since: float | None = None
    while True:
        now = link.clock.now()
        frac = min(1.0, (now - t0) / travel) if travel > 0 else 1.0
        link.hold_depth(start + (final - start) * frac)
        err = b.pose.depth - final
        if frac >= 1.0 and abs(err) <= st.depth_tolerance:
            inside_since = now if inside_since is None else inside_since
            if now - inside_since >= 0.5:
                break
        else:
            inside_since = None
        if now > end:
            link.hold_depth(None)
            raise _error(f"{cmd.name} did not converge: depth {b.pose.depth:.2f} m for a target of {final:.2f} m "
                         f"after {_timeout(b, travel + 2.0):.0f} s (tolerance {st.depth_tolerance:g} m)")  # fmt: skip
        b.wait_vehicle(lambda: False, 0.1, cmd.name)
    link.hold_depth(None)


def _surface(b: ActionHost, cmd: Command) -> None:
    """SURFACE mode (it rises and switches itself to ALT_HOLD at the top, ref "Depth"); done at
    depth_tolerance from 0 m, then ALT_HOLD again (set here if the vehicle did not)."""
    from robochat.backends._mavlink_ids import ALT_HOLD, SURFACE

    link, st = b.link, b.settings
    start = b.pose.depth
    b.set_mode(SURFACE, "SURFACE")
    limit = _timeout(b, start + 2.0)  # about 1 m/s (ref "Depth")
    if not b.wait_vehicle(lambda: b.pose.depth <= st.depth_tolerance, limit, cmd.name):
        raise _error(f"SURFACE did not converge: still {b.pose.depth:.2f} m deep after {limit:.0f} s")
    if not b.wait_vehicle(lambda: link.tel.mode == ALT_HOLD, 2.0, cmd.name):
        b.set_mode(ALT_HOLD, "ALT_HOLD")
    if st.mode != "ALT_HOLD":  # back to the profile's mode
        b.enter_mode()


# -- still ----------------------------------------------------------------------------------
def _hover(b: ActionHost, cmd: Command, duration: float) -> None:
    """Neutral sticks in ALT_HOLD (depth and heading held by the vehicle) for the duration; with a
    position estimate, also a position hold on the start point."""
    link = b.link
    link.set_sticks()
    start = link.local() if b.settings.use_position else None
    if duration <= 0:
        return
    if start is None:
        b.wait_vehicle(lambda: False, duration, cmd.name)
        return

    def hold() -> bool:
        now = link.local()
        if now is not None:
            yaw = math.radians(link.tel.yaw)
            dn, de = start[0] - now[0], start[1] - now[1]
            fwd, right = dn * math.cos(yaw) + de * math.sin(yaw), -dn * math.sin(yaw) + de * math.cos(yaw)
            link.set_sticks(x=400.0 * fwd - 1200.0 * (now[3] * math.cos(yaw) + now[4] * math.sin(yaw)),
                            y=500.0 * right)  # fmt: skip
        return False

    b.wait_vehicle(hold, duration, cmd.name)


def _picture(b: ActionHost, cmd: Command) -> None:
    """MAV_CMD_DO_DIGICAM_CONTROL (shoot) or MAV_CMD_IMAGE_START_CAPTURE (one image); the ACK is
    logged and a NACK fails the action; a CAMERA_FEEDBACK is waited for up to 1 s (ref "Camera":
    without a camera configured DIGICAM is ACKed 0 but does nothing)."""
    from robochat.backends import _mavlink_link as ml
    from robochat.backends._mavlink_ids import CMD_CAPTURE, CMD_DIGICAM

    link = b.link
    before = link.tel.photos
    if b.settings.camera == "digicam":
        code, params = CMD_DIGICAM, (0, 0, 0, 0, 1, 0, 0)
    else:
        code, params = CMD_CAPTURE, (0, 0, 1, 0, 0, 0, 0)
    result, sent = link.command(code, *params)
    _log.info("TAKE_PICTURE: %s %s", ml.command_name(code), "no ACK" if result is None else ml.result_name(result))
    if result != 0:
        raise b.refused(code, "TAKE_PICTURE", result, sent)
    if b.wait_vehicle(lambda: link.tel.photos > before, 1.0, cmd.name):
        _log.info("TAKE_PICTURE: CAMERA_FEEDBACK image %d", link.tel.photos)
    else:
        _log.warning("TAKE_PICTURE: ACKed but no CAMERA_FEEDBACK: is a camera configured (CAM1_TYPE)?")
    if cmd.duration > 0:
        _hover(b, cmd, cmd.duration)
