"""The one place where a vehicle's navigation frame becomes RoboChat's frame, and back.

ArduSub (see ``../shared/reference/ardusub-mavlink.md``, "Heading and turning" and "Depth")
reports:

* heading as a compass heading, clockwise from north (ATTITUDE.yaw in rad, VFR_HUD.heading in
  deg, GLOBAL_POSITION_INT.hdg in cdeg);
* position as north/east metres from the EKF origin (LOCAL_POSITION_NED.x, .y);
* depth as positive-down z (LOCAL_POSITION_NED.z) or negative altitude
  (GLOBAL_POSITION_INT.relative_alt in mm, VFR_HUD.alt in m).

RoboChat (:mod:`robochat.interpreter.model`): ``x`` along the heading the first program started
with, ``y`` 90 degrees to its left, ``heading`` in [0, 360) counter-clockwise positive from that
start heading, ``depth`` in metres positive down from the surface (absolute, as the envelope's
``max_depth`` means it). The origin is the pose where the session's first program started.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from robochat.interpreter.model import Pose

__all__ = ["DEPTH_ONLY", "Frame", "depth_from_relative_alt", "wrap180", "wrap360"]

#: SET_POSITION_TARGET_GLOBAL_INT.type_mask that uses only z (alt = -depth): ALT_HOLD takes it as
#: its depth target (ref "Depth"); the link sends it and the simulator honours only it.
DEPTH_ONLY = 0x0DFB


def wrap360(deg: float) -> float:
    """An angle in [0, 360)."""
    out = deg % 360.0
    return 0.0 if out >= 360.0 else out  # -1e-17 % 360 rounds to 360


def wrap180(deg: float) -> float:
    """An angle difference in (-180, 180]."""
    out = -((-deg + 180.0) % 360.0 - 180.0)
    return 180.0 if out == -180.0 else out


def depth_from_relative_alt(relative_alt_mm: float) -> float:
    """GLOBAL_POSITION_INT.relative_alt (mm, negative below home at the surface) as depth (m)."""
    return -relative_alt_mm / 1000.0


@dataclass(frozen=True)
class Frame:
    """RoboChat's frame anchored at a vehicle pose: ``north``/``east`` (m) and compass ``yaw``
    (deg, clockwise from north) where the first program started."""

    north: float
    east: float
    yaw: float

    def pose(self, north: float, east: float, depth: float, yaw: float) -> Pose:
        """The RoboChat pose of a vehicle at ``north``/``east`` (m), ``depth`` (m, down) and
        compass ``yaw`` (deg)."""
        dn, de = north - self.north, east - self.east
        r = math.radians(self.yaw)
        c, s = math.cos(r), math.sin(r)
        # x along the start heading (c, s) in (north, east); y to its left, (s, -c).
        return Pose(dn * c + de * s, dn * s - de * c, depth, self.heading(yaw))

    def heading(self, yaw: float) -> float:
        """RoboChat heading (counter-clockwise from the start) of a compass ``yaw``."""
        return wrap360(self.yaw - yaw)

    def yaw_of(self, heading: float) -> float:
        """Compass yaw (deg, [0, 360)) of a RoboChat ``heading``."""
        return wrap360(self.yaw - heading)

    def vehicle(self, pose: Pose) -> tuple[float, float, float, float]:
        """The inverse of :meth:`pose`: (north, east, depth, compass yaw)."""
        r = math.radians(self.yaw)
        c, s = math.cos(r), math.sin(r)
        return (self.north + pose.x * c + pose.y * s, self.east + pose.x * s - pose.y * c, pose.depth,
                self.yaw_of(pose.heading))  # fmt: skip
