"""A clean-room $1 unistroke recognizer, the peer RoboChat's gesture recogniser is measured against.

Written from the pseudo-code in the appendix of J. O. Wobbrock, A. D. Wilson, Y. Li, "Gestures
without libraries, toolkits or training: a $1 recognizer for user interface prototypes",
UIST 2007: resample to N = 64 points, rotate so the indicative angle (centroid to first point)
is zero, scale non-uniformly to a reference square of 250 units, translate the centroid to the
origin; match by the average point-to-point path distance at the best angle, found by
golden-section search over +-45 degrees down to 2 degrees; score = 1 - d / (0.5 sqrt(2 size^2)).

Two liberties, neither changes a result: RESAMPLE places the points at exact multiples of the
interval along the arc length (``np.interp``), which is what the paper's insert-and-continue
loop computes; and the golden-section search runs for all templates at once (every template
starts from the same bracket, so each takes the same number of steps as the paper's loop).

Run ``python benchmarks/dollar1.py`` for a timing of one recognition against 16 x 3 templates.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from robochat.gestures.evaluation.evaluate import Classifier, Guess  # noqa: E402
from robochat.gestures.observation import Observation, Sample  # noqa: E402

__all__ = ["DollarOne", "dollar1_trainer", "normalise", "stroke_of"]

N_POINTS = 64
SQUARE = 250.0
ANGLE_RANGE = math.radians(45.0)
ANGLE_PRECISION = math.radians(2.0)
PHI = 0.5 * (-1.0 + math.sqrt(5.0))
HALF_DIAGONAL = 0.5 * math.sqrt(SQUARE**2 + SQUARE**2)


def resample(points: np.ndarray, n: int = N_POINTS) -> np.ndarray:
    """Step 1: ``n`` points equally spaced along the path; (m, 2) -> (n, 2)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p) == 0:
        return np.zeros((n, 2))
    seg = np.hypot(*np.diff(p, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if cum[-1] <= 0:
        return np.repeat(p[:1], n, axis=0)
    at = np.linspace(0.0, cum[-1], n)
    return np.column_stack([np.interp(at, cum, p[:, 0]), np.interp(at, cum, p[:, 1])])


def _rotate(points: np.ndarray, theta: float | np.ndarray) -> np.ndarray:
    """Rotate (..., n, 2) points about their centroid by theta (scalar or shape (...,))."""
    th = np.asarray(theta, dtype=float)[..., None]
    c = points.mean(axis=-2, keepdims=True)
    q = points - c
    cs, sn = np.cos(th), np.sin(th)
    return np.stack([q[..., 0] * cs - q[..., 1] * sn, q[..., 0] * sn + q[..., 1] * cs], axis=-1) + c


def rotate_to_zero(points: np.ndarray) -> np.ndarray:
    """Step 2: rotate so the indicative angle (centroid -> first point) is 0."""
    c = points.mean(axis=0)
    theta = math.atan2(c[1] - points[0, 1], c[0] - points[0, 0])
    return _rotate(points, -theta)


def scale_to_square(points: np.ndarray, size: float = SQUARE) -> np.ndarray:
    """Step 3a: non-uniform scaling of the bounding box to size x size."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    extent = np.maximum(hi - lo, 1e-9)  # a straight line has zero height: the paper's known limit
    return points * (size / extent)


def translate_to_origin(points: np.ndarray) -> np.ndarray:
    """Step 3b: centroid to (0, 0)."""
    return points - points.mean(axis=0)


def normalise(points: np.ndarray, n: int = N_POINTS) -> np.ndarray:
    """Steps 1-3 of $1: (m, 2) raw stroke -> (n, 2) candidate or template."""
    return translate_to_origin(scale_to_square(rotate_to_zero(resample(points, n))))


def _distance_at_angle(points: np.ndarray, templates: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Mean point-to-point distance (PATH-DISTANCE) of the rotated candidate; shape (K,).

    The candidate is centred (step 3b), so rotating about its centroid is rotating about 0.
    """
    cs, sn = np.cos(theta)[:, None], np.sin(theta)[:, None]
    x, y = points[:, 0][None, :], points[:, 1][None, :]
    dx = x * cs - y * sn - templates[:, :, 0]
    dy = x * sn + y * cs - templates[:, :, 1]
    return np.sqrt(dx * dx + dy * dy).mean(axis=1)


def distance_at_best_angle(
    points: np.ndarray,
    templates: np.ndarray,
    a: float = -ANGLE_RANGE,
    b: float = ANGLE_RANGE,
    precision: float = ANGLE_PRECISION,
) -> np.ndarray:
    """Step 4: golden-section search of the best angle, per template; (n,2), (K,n,2) -> (K,)."""
    k = len(templates)
    ta, tb = np.full(k, a), np.full(k, b)
    x1 = PHI * ta + (1 - PHI) * tb
    f1 = _distance_at_angle(points, templates, x1)
    x2 = (1 - PHI) * ta + PHI * tb
    f2 = _distance_at_angle(points, templates, x2)
    for _ in range(100):  # the bracket shrinks by PHI per step: 8 steps for 90 -> 2 degrees
        if not np.any(np.abs(tb - ta) > precision):
            break
        left = f1 < f2
        # f1 < f2: the minimum is in [ta, x2]; else in [x1, tb].
        tb = np.where(left, x2, tb)
        ta = np.where(left, ta, x1)
        nx1 = np.where(left, PHI * ta + (1 - PHI) * tb, x2)
        nx2 = np.where(left, x1, (1 - PHI) * ta + PHI * tb)
        fnew = _distance_at_angle(points, templates, np.where(left, nx1, nx2))
        nf1 = np.where(left, fnew, f2)
        nf2 = np.where(left, f1, fnew)
        x1, x2, f1, f2 = nx1, nx2, nf1, nf2
    return np.minimum(f1, f2)


class DollarOne:
    """The $1 recognizer: templates by name, nearest template by score."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self._templates: list[np.ndarray] = []
        self._stack = np.zeros((0, N_POINTS, 2))

    def add_template(self, name: str, points: np.ndarray) -> None:
        self.names.append(name)
        self._templates.append(normalise(points))
        self._stack = np.stack(self._templates)

    def scores(self, points: np.ndarray) -> np.ndarray:
        """Score (1 best) of the candidate against every template; shape (K,)."""
        cand = normalise(points)
        return 1.0 - distance_at_best_angle(cand, self._stack) / HALF_DIAGONAL

    def recognize(self, points: np.ndarray) -> tuple[str, float, list[tuple[str, float]]]:
        """Best template name, its score, and (gesture, best score) pairs best first."""
        s = self.scores(points)
        best: dict[str, float] = {}
        for name, v in zip(self.names, s, strict=True):
            best[name] = max(float(v), best.get(name, -math.inf))
        ranking = sorted(best.items(), key=lambda kv: -kv[1])
        return ranking[0][0], ranking[0][1], ranking


def stroke_of(obs: Observation) -> np.ndarray:
    """The drawn stroke, shape (n, 2): the moving marker relative to the steadiest one.

    For imported pen/hand data the origin marker is static, so this is the pen path; for
    simulated divers it removes the drift both cards share, as RoboChat's pre-processing does.
    """
    markers = obs.markers
    if not markers:
        return np.zeros((0, 2))
    tracks = {m: obs.track(m) for m in markers}
    if len(markers) == 1:
        return tracks[markers[0]][:, 1:]
    spread = {m: float(np.trace(np.cov(t[:, 1:].T))) if len(t) > 1 else 0.0 for m, t in tracks.items()}
    origin = min(spread, key=lambda m: spread[m])
    free = max(spread, key=lambda m: spread[m])
    o, f = tracks[origin], tracks[free]
    ox = np.interp(f[:, 0], o[:, 0], o[:, 1])
    oy = np.interp(f[:, 0], o[:, 0], o[:, 2])
    return f[:, 1:] - np.column_stack([ox, oy])


def dollar1_trainer() -> object:
    """A trainer for :func:`robochat.gestures.evaluation.evaluate.run_protocol`: $1 on the given samples."""

    def train(samples: Sequence[Sample], per_gesture: int) -> Classifier:
        rec = DollarOne()
        for s in samples:
            if s.is_gesture:
                rec.add_template(s.gesture, stroke_of(s.observation))

        def classify(obs: Observation) -> Guess:
            stroke = stroke_of(obs)
            if len(stroke) < 2:
                return Guess(None, (), reason="fewer than 2 points")
            name, _, ranking = rec.recognize(stroke)
            return Guess(name, tuple((g, 1.0 - v) for g, v in ranking))

        return classify

    return train


def _main() -> None:
    from robochat.gestures.sim.simulate import simulate, SimulatedDiver  # noqa: I001

    rng = np.random.default_rng(0)
    names = [f"g{i}" for i in range(16)]
    rec = DollarOne()
    shapes = ["triangle", "square", "hourglass", "half_arrow", "two", "five"]
    for i, n in enumerate(names):
        for _ in range(3):
            rec.add_template(n, stroke_of(simulate(shapes[i % 6], rng, SimulatedDiver()).observation))
    probe = stroke_of(simulate("square", rng).observation)
    times = []
    for _ in range(200):
        t0 = time.perf_counter()
        rec.recognize(probe)
        times.append((time.perf_counter() - t0) * 1000)
    print(f"$1 against 16 x 3 templates: median {np.median(times):.3f} ms per recognition")


if __name__ == "__main__":
    _main()
