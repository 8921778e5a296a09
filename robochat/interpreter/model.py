"""The kinematic model shared by the planner and the simulated robot: poses and commands.

Frame: ``x`` and ``y`` in metres on the horizontal plane, ``depth`` in metres, positive
downwards (0 is the surface), ``heading`` in degrees in [0, 360), 0 along +x,
counter-clockwise positive, so TURN_LEFT increases it.

The planner predicts poses with :func:`advance` and the simulator integrates with the same
function, so a dry run on the simulator reproduces the plan exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

__all__ = ["Command", "Pose", "advance", "cos_sin", "ORIGIN"]


class Pose(NamedTuple):
    """Where the robot is. A NamedTuple (immutable) rather than a dataclass: plans hold one per
    action and 100,000-action dry runs must stay fast."""

    x: float
    y: float
    depth: float
    heading: float

    def as_dict(self) -> dict[str, float]:
        return {"x": self.x, "y": self.y, "depth": self.depth, "heading": self.heading}


ORIGIN = Pose(0.0, 0.0, 0.0, 0.0)
_new_pose = tuple.__new__  # skips NamedTuple's keyword-handling __new__ on the hot path


@dataclass(frozen=True, eq=True)
class Command:
    """One action as a backend performs it, with every parameter already resolved.

    ``params`` holds exactly the parameters the action reads (lower-case names, floats);
    treat it as read-only. ``duration`` is the planned time in seconds. The motion fields say
    what the simulator does over that time: ``distance`` (m, along the heading, negative
    backwards), ``turn`` (deg, counter-clockwise positive), ``vertical`` (m, positive
    downwards; the surface stops it), ``target_depth`` (m, for goto_depth and surface; the
    depth is interpolated from where the action starts). A real backend may ignore them and use
    ``name`` and ``params`` instead.

    With a profile's ``[dynamics]``, ``duration`` and the motion fields are what the vehicle is
    predicted to do (speeding up, settling, stopping short) and ``command_time`` /
    ``command_distance`` what a real backend commands: the diver's SPEED x DURATION metres (or
    vertical metres) over DURATION seconds, the time longer if the speed was clamped. None: the
    same as ``duration`` / the motion field. Backends read them through :attr:`drive_time` and
    :attr:`drive_distance`.

    Identical commands are shared between the actions of a plan (a REPEAT body yields the same
    objects each iteration), so compare them by value, not identity.
    """

    name: str
    motion: str
    params: dict[str, float]
    duration: float
    distance: float = 0.0
    turn: float = 0.0
    vertical: float = 0.0
    target_depth: float | None = None
    command_time: float | None = None
    command_distance: float | None = None

    __hash__ = None  # type: ignore[assignment]  # params is a dict

    @property
    def drive_time(self) -> float:
        """Seconds a real backend commands the motion over (the diver's DURATION)."""
        return self.duration if self.command_time is None else self.command_time

    @property
    def drive_distance(self) -> float:
        """Metres a real backend commands (along the heading for moves, down for vertical motions)."""
        if self.command_distance is not None:
            return self.command_distance
        return self.distance or self.vertical

    @property
    def moves(self) -> bool:
        return bool(self.distance or self.turn or self.vertical or self.target_depth is not None)


_TRIG: dict[float, tuple[float, float]] = {}


def cos_sin(heading: float) -> tuple[float, float]:
    """cos/sin of a heading in degrees; exact at multiples of 90 so squares close exactly."""
    cs = _TRIG.get(heading)
    if cs is None:
        if heading % 90.0 == 0.0:
            q = int(heading // 90.0) % 4
            cs = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[q]
        else:
            r = math.radians(heading)
            cs = (math.cos(r), math.sin(r))
        if len(_TRIG) < 4096:  # bounded: realtime cuts produce arbitrary headings
            _TRIG[heading] = cs
    return cs


def advance(pose: Pose, cmd: Command, fraction: float = 1.0) -> Pose:
    """The pose after the first ``fraction`` (0..1) of ``cmd``, starting at ``pose``.

    Motions are uniform over the command's duration: a cut at half time leaves the robot half
    way. Ascending stops at the surface (depth never goes below 0).
    """
    x, y, depth, heading = pose
    if cmd.distance:
        c, s = cos_sin(heading)
        d = cmd.distance * fraction
        x += d * c
        y += d * s
    if cmd.turn:
        heading = (heading + cmd.turn * fraction) % 360.0
        if heading == 360.0:  # -1e-17 % 360 rounds to 360
            heading = 0.0
    if cmd.target_depth is not None:
        depth = depth + (cmd.target_depth - depth) * fraction if fraction < 1.0 else cmd.target_depth
    elif cmd.vertical:
        depth = max(0.0, depth + cmd.vertical * fraction)
    return _new_pose(Pose, (x, y, depth, heading))  # type: ignore[no-any-return]
