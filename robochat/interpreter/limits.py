"""Limits are compared with a stated tolerance, :data:`TOLERANCE` (one part in 10^9 of the
limit): the planned values are sums of floats, and ``0.1`` added 400 times is a little over
40. A value is over its limit when it exceeds it by more than that; no depth a robot can
reach, nor any time, differs by so little.
"""

from __future__ import annotations

__all__ = ["TOLERANCE", "allowed", "exceeds"]

TOLERANCE = 1e-9


def allowed(limit: float) -> float:
    """The largest value within ``limit`` (the tolerance added)."""
    return limit + TOLERANCE * max(1.0, abs(limit))


def exceeds(value: float, limit: float) -> bool:
    """Whether a planned ``value`` breaks ``limit`` (beyond the tolerance)."""
    return value > allowed(limit)
