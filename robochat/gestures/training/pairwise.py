"""Measuring tools of training: errors between many clouds at once, k-medoids, mirror distance.

Each batches one observation against every reference (in every variant) into one ICP run
(:func:`robochat.gestures.matching.icp.match_batch`), so that the O(n^2) comparisons of training cost
n runs, not n^2.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robochat.gestures.config import ICPConfig
from robochat.gestures.matching.icp import match_batch
from robochat.gestures.variants import stack_variants

__all__ = ["error_matrix", "error_tensor", "k_medoids", "mirror_distance"]


def error_matrix(
    observations: Sequence[np.ndarray],
    references: Sequence[np.ndarray],
    variants: Sequence[Sequence[str]],
    cfg: ICPConfig,
) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric errors of each observation (P, 3) against each reference, best variant.

    Returns ``errors`` shape (n_obs, n_refs) and ``which`` (n_obs, n_refs): the index into
    ``variants[r]`` of the best variant. One batched ICP run per observation.
    """
    stack, mask, ref_arr, var_arr, _names = stack_variants(references, variants)
    n_obs, n_ref = len(observations), len(references)
    errors = np.full((n_obs, n_ref), np.inf)
    which = np.zeros((n_obs, n_ref), dtype=int)
    if not len(stack):
        return errors, which
    of_ref = [np.flatnonzero(ref_arr == r) for r in range(n_ref)]
    for i, obs in enumerate(observations):
        got = match_batch(obs, stack, cfg, mask, groups=ref_arr)
        err = np.where(got.coarse, np.inf, got.error)
        for r, sel in enumerate(of_ref):
            if len(sel):
                k = sel[int(np.argmin(err[sel]))]
                errors[i, r] = err[k]
                which[i, r] = var_arr[k]
    return errors, which


def error_tensor(
    observations: Sequence[np.ndarray],
    references: Sequence[np.ndarray],
    variants: Sequence[str],
    cfg: ICPConfig,
) -> np.ndarray:
    """Shape (n_obs, n_refs, n_variants): the symmetric error of every observation against
    every reference in every variant; one batched ICP run per observation."""
    n_ref, n_var = len(references), len(variants)
    stack, mask, *_ = stack_variants(references, [variants] * n_ref)  # reference-major, as reshaped below
    out = np.full((len(observations), n_ref, n_var), np.inf)
    for i, obs in enumerate(observations):
        got = match_batch(obs, stack, cfg, mask)
        out[i] = np.where(got.coarse, np.inf, got.error).reshape(n_ref, n_var)
    return out


def mirror_distance(points: np.ndarray, step_deg: float = 5.0) -> float:
    """Time-free symmetric chamfer error (mean squared distance) between a cloud (P, 3) and
    its mirror image at the best rotation (a sweep in ``step_deg`` steps about the centroid)."""
    xy = points[:, :2] - points[:, :2].mean(axis=0)
    mirrored = xy * np.array([1.0, -1.0])
    ang = np.radians(np.arange(0.0, 360.0, step_deg))
    rot = np.stack([np.stack([np.cos(ang), -np.sin(ang)], -1), np.stack([np.sin(ang), np.cos(ang)], -1)], -2)
    cand = mirrored[None] @ rot.transpose(0, 2, 1)  # (A, P, 2)
    d = ((cand[:, :, None, :] - xy[None, None, :, :]) ** 2).sum(axis=3)
    sym = 0.5 * (d.min(axis=2).mean(axis=1) + d.min(axis=1).mean(axis=1))
    return float(sym.min())


def k_medoids(dist: np.ndarray, k: int, *, iterations: int = 20) -> list[int]:
    """Indices of ``k`` medoids of a (n, n) dissimilarity matrix (greedy build, then swaps).

    With k == 1 this is the paper's medoid (IV-F): the sample of smallest mean error.
    """
    n = len(dist)
    if k >= n:
        return list(range(n))
    d = np.where(np.isfinite(dist), dist, np.nanmax(np.where(np.isfinite(dist), dist, 0)) * 10 + 1)
    medoids = [int(np.argmin(d.sum(axis=1)))]
    while len(medoids) < k:
        near = d[:, medoids].min(axis=1)
        gain = np.maximum(near[None, :] - d, 0).sum(axis=1)
        gain[medoids] = -1
        medoids.append(int(np.argmax(gain)))
    cost = d[:, medoids].min(axis=1).sum()
    for _ in range(iterations):  # capped swap phase
        improved = False
        for mi in range(k):
            for cand in range(n):
                if cand in medoids:
                    continue
                trial = medoids.copy()
                trial[mi] = cand
                c = d[:, trial].min(axis=1).sum()
                if c < cost - 1e-12:
                    medoids, cost, improved = trial, c, True
        if not improved:
            break
    return sorted(medoids)
