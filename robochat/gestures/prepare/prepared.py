"""What pre-processing takes and gives: :class:`PrepareOptions`, :class:`Prepared`, :class:`Rejected`.

Kept apart from the pre-processing steps so that the configuration
(:mod:`robochat.gestures.config`) and every step (:mod:`robochat.gestures.prepare.normalise`,
:mod:`robochat.gestures.prepare.cuts`) can share them without importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from robochat.errors import InputError

__all__ = [
    "MIN_ASPECT",
    "MIN_POINTS",
    "AspectMode",
    "GestureInputError",
    "PrepareOptions",
    "Prepared",
    "Rejected",
    "TimeMode",
]

MIN_POINTS = 5
# The minor axis must carry at least this share of the major axis' spread; below, it is a line.
MIN_ASPECT = 0.07

TimeMode = Literal["time", "arclength"]
AspectMode = Literal["unit", "keep"]


class GestureInputError(InputError):
    """An observation that cannot be a gesture (too few points, a line, one marker ...)."""


@dataclass(frozen=True)
class PrepareOptions:
    """How :func:`robochat.gestures.prepare.preprocess.prepare` normalises an observation (IV-A).

    ``points``: resample to this many points (None keeps the observed points, the paper's way).
    ``time_mode``: "time" keeps real time, "arclength" uses the arc-length fraction
    (rhythm-invariant; needs resampling). ``aspect``: "unit" normalises both axes to unit
    length (the paper), "keep" scales both by the principal spread (keeps the shape's aspect).
    ``rotate``: align the principal axis (the paper); False keeps the image frame.
    ``cap``: without resampling, observed points are decimated uniformly to at most this many.
    ``min_aspect``: below this minor/major spread the drawing is a line and rejected (0 accepts
    lines, for vocabularies with straight swipes; needs ``aspect="keep"``).
    """

    points: int | None = 32
    time_mode: TimeMode = "arclength"
    aspect: AspectMode = "unit"
    rotate: bool = True
    cap: int = 256
    min_aspect: float = MIN_ASPECT


@dataclass(frozen=True)
class Rejected:
    """A falsy pre-processing result: why the observation is not usable."""

    reason: str

    def __bool__(self) -> bool:
        return False


@dataclass(frozen=True, eq=False)
class Prepared:
    """A normalised cloud and what pre-processing learnt about it.

    ``points`` has shape (P, 3): x, y along the principal and minor axes (unit-normalised),
    t in [0, 1]. ``seconds`` has shape (P,): the real time of each point, for features.
    ``angle`` is the image angle (degrees, counter-clockwise, y up) of the principal axis;
    ``extent`` the cloud's spread along (principal, minor) axis in pixels; ``side`` the origin
    card's apparent side length in pixels when the observation knows it.
    """

    points: np.ndarray
    seconds: np.ndarray
    angle: float
    extent: tuple[float, float]
    duration: float
    origin: int
    cloud_marker: int
    side: float | None = None
    isotropy: float = 0.0
    raw_count: int = 0
    window: tuple[int, int] = (0, 0)
    trim_cost: float = 0.0

    def __bool__(self) -> bool:
        return True
