"""Iterative closest point with a temporal penalty (paper IV-B..IV-E): the matcher's front door.

One observation is matched against C candidates at once (every reference in every admissible
variant). The matcher is split into its stages:

- :mod:`robochat.gestures.config`: :class:`ICPConfig` and the table of per-method defaults;
- :mod:`robochat.gestures.matching.general`: the paper's general ICP loop, batched over candidates
  (``method="paper"``, and whatever the fast path does not cover);
- :mod:`robochat.gestures.matching.fast`: the fast method in batched numpy;
- ``robochat.gestures.matching._kernels``: the fast method compiled (numba, optional; served by
  :mod:`robochat.gestures.matching.jit` once compiled);
- :mod:`robochat.gestures.matching.candidates`: the result (:class:`MatchBatch`) and the pruning rule.

:func:`match_batch` picks the general loop or the fast path; :func:`match_windows` picks the
compiled kernel or the numpy code. The score is the symmetric error (IV-E): the mean of the
forward error (observation to reference) and the inverse error (reference to observation),
both including the penalty.
"""

from __future__ import annotations

import math

import numpy as np

from robochat.gestures.config import (
    ALIGNED_WEIGHT,
    DIRECTION_WEIGHT,
    MAX_STRETCH,
    ORIENTED_ROTATION,
    ORIENTED_VARIANTS,
    ConfigError,
    ICPConfig,
)
from robochat.gestures.matching import jit
from robochat.gestures.matching.candidates import MatchBatch, empty_batch, window_cost
from robochat.gestures.matching.fast import match_windows_numpy
from robochat.gestures.matching.general import match_general

__all__ = [
    "ALIGNED_WEIGHT",
    "DIRECTION_WEIGHT",
    "MAX_STRETCH",
    "ORIENTED_ROTATION",
    "ORIENTED_VARIANTS",
    "USE_COMPILED",
    "ConfigError",
    "ICPConfig",
    "MatchBatch",
    "match_batch",
    "match_windows",
    "symmetric_error",
    "window_cost",
]

# Use the compiled kernel (robochat.gestures.matching._kernels, numba) when it is installed and compiled
# (robochat.gestures.matching.jit: never waited for); the batched numpy code gives the same results to
# rounding (tests compare them, benchmarks switch this off).
USE_COMPILED = True

_NO_GROUPS = np.zeros(0, np.int64)


def match_windows(
    windows: np.ndarray, refs: np.ndarray, cfg: ICPConfig, groups: np.ndarray | None = None
) -> MatchBatch:
    """The fast method: W windows of one observation against R references, C = W * R
    candidates (candidate ``w * R + r``); equal point counts, no padding, no in-loop trimming.

    Shapes: ``windows`` (W, N, 3), ``refs`` (R, N, 3), ``groups`` (R,) the gesture of each
    reference (each group's best candidate survives pruning). Runs the compiled kernel when
    it is available and :data:`USE_COMPILED`, else :func:`robochat.gestures.matching.fast.match_windows_numpy`.
    """
    # Skip resolving an already resolved config: this runs once per recognition.
    if None in (cfg.max_iterations, cfg.windows, cfg.init, cfg.aligned_weight, cfg.direction_weight, cfg.max_stretch):
        cfg = cfg.resolved()
    windows = np.ascontiguousarray(windows, dtype=float)
    refs = np.ascontiguousarray(refs, dtype=float)
    prm = cfg.match_params()
    compiled = jit.kernel() if USE_COMPILED else None
    if compiled is not None and len(refs) and len(windows):
        grp = _NO_GROUPS if groups is None else np.asarray(groups, dtype=np.int64)
        error, forward, inverse, theta, scale, mat, shift, coarse, gap = compiled(windows, refs, grp, prm)
        n = windows.shape[1]
        return MatchBatch(
            error=error,
            forward=forward,
            inverse=inverse,
            theta=theta,
            scale=scale,
            transform=mat,
            shift=shift,
            kept=np.broadcast_to(np.array([0, n - 1]), (len(error), 2)),
            iterations=np.where(coarse, 0, prm.iterations),
            coarse=coarse,
            gap=gap,
        )
    return match_windows_numpy(windows, refs, prm, groups)


def match_batch(
    obs: np.ndarray,
    refs: np.ndarray,
    cfg: ICPConfig,
    ref_mask: np.ndarray | None = None,
    groups: np.ndarray | None = None,
    obs_of: np.ndarray | None = None,
) -> MatchBatch:
    """Match one observation against C candidates (IV-B..IV-E).

    ``obs`` shape (N, 3) x, y, t, or (W, N, 3) for W alternative windows of the observation
    with ``obs_of`` (C,) naming the window each candidate uses; ``refs`` shape (C, M, 3);
    ``ref_mask`` (C, M) True for real points (padding is False), None when all are real;
    ``groups`` (C,) integer label per candidate (the gesture), used to keep every group's
    best candidate through pruning so that the runner-up is measured, not guessed.
    """
    cfg = cfg.resolved()
    obs = np.asarray(obs, dtype=float)
    refs = np.asarray(refs, dtype=float)
    if obs.ndim == 2:
        obs = obs[None]
        obs_of = np.zeros(len(refs), dtype=int)
    elif obs_of is None:
        raise ValueError("obs_of is required with several observation windows")
    n = obs.shape[1]
    c_all, m = len(refs), refs.shape[1] if refs.ndim == 3 else 0
    if c_all == 0 or n == 0 or m == 0:
        return empty_batch()
    grp = None if groups is None else np.asarray(groups)
    if (
        cfg.method == "fast"
        and not cfg.trim
        and ref_mask is None
        and m == n
        and cfg.init == "procrustes"
        and len(obs) == 1
    ):
        return match_windows(obs, refs, cfg, grp)
    return match_general(obs, refs, cfg, ref_mask, grp, obs_of)


def symmetric_error(a: np.ndarray, b: np.ndarray, cfg: ICPConfig | None = None) -> float:
    """Symmetric ICP error between two normalised clouds (P, 3), (M, 3): the mean of the
    forward and inverse errors after matching ``a`` onto ``b`` (IV-E)."""
    got = match_batch(a, np.asarray(b, dtype=float)[None], cfg or ICPConfig())
    return float(got.error[0]) if math.isfinite(float(got.error[0])) else math.inf
