"""How long a motion really takes, and how far it really goes, on a vehicle with a profile's
``[dynamics]`` (:class:`~robochat.language.profile.Dynamics`).

Without dynamics the planner gives a move SPEED x DURATION metres in DURATION seconds, as if
the robot were at full speed at once and stopped dead. A real thruster vehicle is not: it
speeds up against drag, coasts when the thrust stops, and must be brought to rest on its end
point. The model here is the one the BlueROV2 profile's numbers were fitted to (docs/language.md,
"Vehicle dynamics"):

* **Surge** follows ``dv/dt = F - c v - v|v| / L`` (linear drag ``c``, quadratic-drag length
  ``L`` = mass / drag coefficient), the thrust ``F`` set for a steady speed ``V``. Quadratic
  drag makes the time to 90 % of the speed inversely proportional to the speed, as measured.
  Speeding up to ``V`` loses, for good, the distance ``L ln((2V + cL) / (V + cL))``
  (:func:`spin_up_loss`); coasting from ``V`` covers ``L ln(1 + V / (cL))`` (:func:`coast_distance`).
* **A move** of ``d`` metres at speed ``v`` (at most the top speed) takes
  ``|d| / v + spin_up_loss(v) / v + move_settle`` seconds (:func:`move_time`): the distance at
  speed, the time lost speeding up, and the time to bring the vehicle to rest on its end point
  (braking, coasting, the last correction). It stops ``move_shortfall`` short of the commanded
  end point (at most half the move; :func:`move_covered`).
* **A turn** of ``a`` degrees takes ``|a| / turn_rate + turn_lag + turn_settle`` (:func:`turn_time`):
  the vehicle turns at its own rate, so a turn's DURATION is not used.
* **A depth change** of ``dz`` at ``w`` m/s takes ``|dz| / w + depth_settle`` (:func:`depth_time`).

Every function is pure, total on finite input, monotone non-decreasing in the distance or angle,
and never faster than the limits: a move's mean speed stays below ``v``, a turn's mean rate below
``turn_rate``.
"""

from __future__ import annotations

import math

from robochat.language.profile import Dynamics

__all__ = ["coast_distance", "depth_time", "move_covered", "move_speed", "move_time", "spin_up_loss", "turn_time"]


def spin_up_loss(speed: float, dyn: Dynamics) -> float:
    """Metres lost, for good, speeding up from rest to ``speed`` (m/s, >= 0) against linear and
    quadratic drag: ``L ln((2v + cL) / (v + cL))`` (0 at 0 m/s; ``L ln 2`` without linear drag)."""
    v = abs(speed)
    cl = dyn.linear_drag * dyn.drag_length
    return dyn.drag_length * math.log((2.0 * v + cl) / (v + cl))


def coast_distance(speed: float, dyn: Dynamics) -> float:
    """Metres coasted from ``speed`` to rest with no thrust: ``L ln(1 + v / (cL))``."""
    return dyn.drag_length * math.log1p(abs(speed) / (dyn.linear_drag * dyn.drag_length))


def move_speed(speed: float, dyn: Dynamics) -> float:
    """The speed the vehicle moves at for a SPEED: at most the top speed (m/s, >= 0)."""
    return min(abs(speed), dyn.top_speed)


def move_time(distance: float, speed: float, dyn: Dynamics) -> float:
    """Seconds for a move of ``distance`` metres at ``speed`` m/s (capped at the top speed),
    from rest to rest; 0 for no distance or no speed (the vehicle does not move)."""
    v = move_speed(speed, dyn)
    if distance == 0.0 or v == 0.0:
        return 0.0
    return (abs(distance) + spin_up_loss(v, dyn)) / v + dyn.move_settle


def move_covered(distance: float, dyn: Dynamics) -> float:
    """Signed metres a move commanded over ``distance`` really covers: ``move_shortfall`` less,
    but never less than half of it."""
    short = min(dyn.move_shortfall, abs(distance) / 2.0)
    return math.copysign(abs(distance) - short, distance) if distance else 0.0


def turn_time(angle: float, dyn: Dynamics) -> float:
    """Seconds for a turn of ``angle`` degrees at the vehicle's turn rate, settled; 0 for none."""
    if angle == 0.0:
        return 0.0
    return abs(angle) / dyn.turn_rate + dyn.turn_lag + dyn.turn_settle


def depth_time(change: float, speed: float, dyn: Dynamics) -> float:
    """Seconds for a depth change of ``change`` metres at ``speed`` m/s, settled; 0 for none."""
    if change == 0.0 or speed <= 0.0:
        return 0.0
    return abs(change) / speed + dyn.depth_settle
