"""What a match of one observation against C candidates returns, and the pruning rule.

Shared by the three matchers (:mod:`robochat.gestures.matching.general`, :mod:`robochat.gestures.matching.fast`
and the compiled ``_kernels``) and by the recognizer, which reads a :class:`MatchBatch`
whichever matcher made it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robochat.gestures.config import ICPConfig

__all__ = ["MatchBatch", "empty_batch", "first_least", "survivors", "window_cost"]


@dataclass(frozen=True, eq=False)
class MatchBatch:
    """Results for C candidates. Arrays: ``error``, ``forward``, ``inverse``, ``theta`` (rad),
    ``scale`` shape (C,); ``transform`` (C, 2, 2) and ``shift`` (C, 2) map observation points
    onto the reference (x' = A x + b); ``kept`` (C, 2) first and last kept observation index
    after trimming; ``iterations`` (C,); ``coarse`` (C,) True where the candidate was pruned
    after the coarse pass (its error is then the coarse one); ``gap`` (C,) the largest
    inverse cost: how badly the worst-matched reference point is covered by the observation
    (a part of the gesture that was not drawn; inf where not computed)."""

    error: np.ndarray
    forward: np.ndarray
    inverse: np.ndarray
    theta: np.ndarray
    scale: np.ndarray
    transform: np.ndarray
    shift: np.ndarray
    kept: np.ndarray
    iterations: np.ndarray
    coarse: np.ndarray
    gap: np.ndarray | None = None


def window_cost(error: np.ndarray, cost: np.ndarray, cfg: ICPConfig) -> np.ndarray:
    """The error of a candidate in a trimmed window (past IV-C): ``error`` (C,) raised by the
    window's ``cost`` (C,) (the arc share of what it cut inside the drawing, and how far
    its kept track ends are from rest): ``error * (1 + trim_weight * cost)``. Relative to the error: an
    absolute term cost rejections on simulated divers (docs/dev/decisions.md)."""
    return error * (1.0 + cfg.trim_weight * cost)


def survivors(err: np.ndarray, keep: int, groups: np.ndarray | None) -> np.ndarray:
    """Boolean mask of the ``keep`` lowest errors plus each group's best (so that the
    runner-up gesture is measured, not guessed). ``err`` shape (C,)."""
    # Sorted by the error in single precision, then by index: variants of a symmetric shape
    # tie up to the last bits, which differ between the compiled and the numpy code.
    key = err.astype(np.float32)
    order = np.argsort(key, kind="stable")
    alive = np.zeros(len(err), dtype=bool)
    alive[order[:keep]] = True
    if groups is not None:
        # By group, then error, then index (lexsort is stable): each group's first is its best.
        by = np.lexsort((key, groups))
        g = groups[by]
        alive[by[np.flatnonzero(np.diff(g, prepend=g[0] - 1))]] = True
    return alive


def empty_batch() -> MatchBatch:
    """The result for no candidates (or an empty observation or reference)."""
    z = np.zeros(0)
    return MatchBatch(z, z, z, z, z, np.zeros((0, 2, 2)), np.zeros((0, 2)), np.zeros((0, 2), int), z, z)


def first_least(e: np.ndarray) -> int:
    """The index of the first value within rounding of the least of ``e`` (shape (C,)).

    Symmetric gestures (a two, a five) tie in several variants; the first of the tied ones
    wins, so that rounding (a saved database) does not flip the reported variant.
    """
    least = float(e.min())
    if not math.isfinite(least):
        return int(np.argmin(e))
    return int(np.argmax(e <= least + 1e-6 * abs(least) + 1e-9))
