"""The canonical gesture shapes of issue 4: vertex paths in the unit box (x right, y up).

Training matches references onto these paths to fix each gesture's orientation (which way a
half arrow points, which hand drew it); the simulator draws them. Neither owns them, so they
live here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robochat.gestures.observation import Observation

__all__ = ["GESTURE_PATHS", "NO_MIRROR", "canonical_observation"]

# Vertex paths of issue 4 (x right, y up, unit box), in drawing order.
GESTURE_PATHS: dict[str, tuple[tuple[float, float], ...]] = {
    "triangle": ((0, 0), (1, 0), (0.5, 0.87), (0, 0)),
    "square": ((0, 1), (1, 1), (1, 0), (0, 0), (0, 1)),
    "hourglass": ((0, 1), (1, 1), (0, 0), (1, 0), (0, 1)),
    "half_arrow": ((0, 0), (1, 0), (0.72, 0.28)),
    "two": ((0, 1), (0.7, 1), (0.7, 0.5), (0, 0.5), (0, 0), (0.7, 0)),
    "five": ((0.7, 1), (0, 1), (0, 0.5), (0.7, 0.5), (0.7, 0), (0, 0)),
}
# Mirroring would turn these into another gesture (two <-> five).
NO_MIRROR = frozenset({"two", "five"})


def canonical_observation(vertices: Sequence[tuple[float, float]], *, size: float = 200.0) -> Observation:
    """A clean observation of a vertex path (x right, y up, unit box): constant speed, 2 s."""
    v = np.asarray(vertices, dtype=float) * size
    seg = np.hypot(*np.diff(v, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    u = np.linspace(0.0, s[-1], 90)
    x, y = np.interp(u, s, v[:, 0]), np.interp(u, s, v[:, 1])
    t = np.linspace(0.0, 2.0, len(u))
    free = np.column_stack([t, 320 + x, 240 - y])  # image y points down
    origin = np.column_stack([t, np.full_like(t, 320.0), np.full_like(t, 240.0)])
    return Observation.from_tracks({0: origin, 1: free})
