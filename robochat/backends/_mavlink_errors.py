"""The MAVLink backend's errors, in a module of their own so that its actions
(:mod:`._mavlink_actions`) and its parts (:mod:`._mavlink_connect`, :mod:`._mavlink_arming`) raise
them without importing the backend that imports them. :mod:`robochat.backends.mavlink` re-exports
the public ones."""

from __future__ import annotations

from robochat.errors import ExecutionError, SourceError

__all__ = ["LinkError", "PilotTakeover", "VehicleError"]


class LinkError(SourceError):
    """The vehicle cannot be reached or is not the vehicle we drive (a usage/IO error: exit 2)."""

    __module__ = "robochat.backends.mavlink"  # where users import it from


class VehicleError(ExecutionError):
    """The vehicle refused, NACKed, failed to converge or was lost (exit 1)."""

    __module__ = "robochat.backends.mavlink"  # where users import it from


class PilotTakeover(VehicleError):
    """Another pilot moved the sticks: RoboChat's program ends and the vehicle is theirs (exit 1)."""

    __module__ = "robochat.backends.mavlink"


class _Halted(Exception):
    """stop() was called: the running action returns at once."""
