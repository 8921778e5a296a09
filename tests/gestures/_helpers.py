"""Small builders shared by the recognizer-core tests."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from robochat.gestures import Observation
from robochat.gestures.acceptance import BASE_FEATURES, GestureModel
from robochat.gestures.evaluation.scoring import Guess, Record
from robochat.gestures.shapes import GESTURE_PATHS


def polyline_observation(
    vertices: np.ndarray | list[tuple[float, float]],
    *,
    size: float = 200.0,
    duration: float = 2.0,
    points: int = 80,
    origin: tuple[float, float] = (100.0, 100.0),
) -> Observation:
    """A clean two-marker observation of a vertex path (x right, y up) at constant speed."""
    v = np.asarray(vertices, dtype=float) * size
    seg = np.hypot(*np.diff(v, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    u = np.linspace(0.0, s[-1], points)
    x, y = np.interp(u, s, v[:, 0]), np.interp(u, s, v[:, 1])
    t = np.linspace(0.0, duration, points)
    free = np.column_stack([t, 320.0 + x, 240.0 - y])
    org = np.column_stack([t, np.full(points, origin[0]), np.full(points, origin[1])])
    return Observation.from_tracks({0: org, 1: free}, side={0: 50.0, 1: 50.0})


def gesture_observation(name: str, **kw: float) -> Observation:
    return polyline_observation(GESTURE_PATHS[name], **kw)  # type: ignore[arg-type]


def move(
    obs: Observation, *, angle_deg: float = 0.0, scale: float = 1.0, dx: float = 0.0, dy: float = 0.0, dt: float = 0.0
) -> Observation:
    """The same observation seen by a camera that moved: rotation, scale, shift, time shift."""
    p = obs.points.copy()
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    x, y = p[:, 2].copy(), p[:, 3].copy()
    p[:, 2] = scale * (c * x - s * y) + dx
    p[:, 3] = scale * (s * x + c * y) + dy
    p[:, 0] = p[:, 0] + dt
    return Observation(points=p, side={k: v * scale for k, v in obs.side.items()})


def gesture_model(features: tuple[str, ...] = BASE_FEATURES, cut: float = 0.0, bias: float = 0.0) -> GestureModel:
    """A model that weighs only the error (weight -1), standardised as it comes, with this cut."""
    k = len(features)
    return GestureModel(features, (0.0,) * k, (1.0,) * k, (-1.0,) + (0.0,) * (k - 1), bias, cut)


def record(truth: str, guess: str | None, ranking: Sequence[tuple[str, float]], user: str = "u") -> Record:
    """A tested sample: its truth, the guess (None: rejected) and the ranking of errors."""
    return Record(user, truth, f"{user}/{truth}/x.csv", Guess(guess, tuple(ranking)), 1.0)
