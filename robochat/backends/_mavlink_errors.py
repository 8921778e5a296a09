"""The MAVLink backend's errors, in a module of their own so that its actions
(:mod:`._mavlink_actions`) raise them without importing the backend that imports them.
:mod:`robochat.backends.mavlink` re-exports both."""

from __future__ import annotations

from robochat.errors import ExecutionError

__all__ = ["PilotTakeover", "VehicleError"]


class VehicleError(ExecutionError):
    """The vehicle refused, NACKed, failed to converge or was lost (exit 1)."""

    __module__ = "robochat.backends.mavlink"  # where users import it from


class PilotTakeover(VehicleError):
    """Another pilot moved the sticks: RoboChat's program ends and the vehicle is theirs (exit 1)."""

    __module__ = "robochat.backends.mavlink"
