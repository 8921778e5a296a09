"""Iterative closest point with a temporal penalty, batched over candidates (paper IV-B..IV-E).

One observation (N points) is matched against C candidates at once (every reference in every
admissible variant), each padded to M points. All work is numpy over arrays shaped
(C, N, M), so one observation against 48 reference variants costs a few distance matrices,
not 48 Python loops.

Per iteration, for every still-active candidate:

1. correspondences: each observation point takes the reference point minimising the squared
   distance plus a fixed penalty where the normalised times differ by more than a threshold
   (IV-B);
2. trimming of terminal outliers: leading (trailing) observation points that all match one
   reference point are dropped but the last (first) of them, and time is re-stretched (IV-C);
3. optimisation (IV-D, IV-E): the paper's method takes a rotation + translation step (closed
   form under the small-angle linearisation, verified: kept only if the error drops), then,
   after new correspondences, a scale + translation step (exact closed form); the fast method
   takes the exact 2-D similarity (rotation, scale, translation) in one closed form step;
4. stop when the improvement falls below a threshold or at the iteration cap.

The score is the symmetric error (IV-E): the mean of the forward error (observation to
reference) and the inverse error (reference to observation), both including the penalty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from robochat.errors import InputError
from robochat.gestures import jit
from robochat.gestures.preprocess import MIN_ASPECT

__all__ = [
    "ALIGNED_WEIGHT",
    "DIRECTION_WEIGHT",
    "MAX_STRETCH",
    "ORIENTED_ROTATION",
    "ORIENTED_VARIANTS",
    "ConfigError",
    "ICPConfig",
    "MatchBatch",
    "match_batch",
    "match_windows",
    "symmetric_error",
    "window_cost",
]

Method = Literal["fast", "paper"]

# Use the compiled refinement (robochat.gestures._kernels, numba) when it is installed and
# compiled (robochat.gestures.jit: never waited for); the batched numpy loop gives the same
# results to rounding (tests compare them).
USE_COMPILED = True

# Weight of the i <-> i residual added to the fast method's symmetric error: on the $1 logs
# (user-dependent protocol, 3 trials, 720 tests per E) 0.15 took E=3 from 99.17 % to 99.44 %
# and E=1 from 98.75 % to 98.89 %; 0.5 did no better.
ALIGNED_WEIGHT = 0.15
# Weight of the i <-> i tangent-direction term (1 - cos, averaged), likewise only without
# trimming windows: it tells corners from curves (brackets from braces). Same protocol, with
# the aligned term: 0.02 gave E=3 99.58 %, 0.05 gave 99.72 % (E=1 98.89 % for both).
DIRECTION_WEIGHT = 0.05


# Bound on the fast method's affine refinement: the ratio of the singular values of the
# map. On simulated divers (habitual stretch and slant up to ~20 %, three unseen sets of 6
# divers) the refinement took the errors of true gestures down by a third to a half (square
# q98 0.0028 -> 0.0017) and accepted-and-correct from 94.2/91.9/90.3 % to 97.2/96.7/96.4 %
# at 1.5; 1.25 gave 96.9/95.0/95.0 %.
MAX_STRETCH = 1.5


# The orientation-sensitive settings (ICPConfig.oriented): on the 3DTCGS mid-air set (pooled,
# 3 trials, all tests) they took the fast method from 61.0 / 71.7 % to 71.9 / 83.8 % at E = 1 / 3
# (lines accepted in both); on the $1 logs they score as the default (98.89 / 99.66 %). The
# diver gestures are drawn in any orientation, so rotation invariance stays the default.
ORIENTED_ROTATION = 30.0
ORIENTED_VARIANTS: tuple[str, ...] = ("identity",)


class ConfigError(InputError, ValueError):
    """An ICP configuration that cannot work (unknown method, pre-processing unlike the database's)."""


@dataclass(frozen=True)
class ICPConfig:
    """Settings of pre-processing and matching. ``method`` picks defaults for the rest.

    ``method="paper"``: the algorithm as written: observed points (no resampling), real
    normalised time, alternated rotation and scale steps, no pruning. ``method="fast"``
    (default): arc-length resampling to ``points`` points with rhythm-invariant time, one
    closed-form similarity step per iteration, pruning of hopeless candidates after a coarse
    pass, candidate trims of terminal outliers at the first and last pause (``windows``), and
    an initial pose from the point-by-point (equal arc length) correspondence (``init``), which
    PCA cannot give for near-isotropic shapes (square, triangle, hourglass). ``max_rotation``
    (degrees) bounds the rotation ICP may add to the PCA frame, so that the 180° variants, not
    ICP, decide orientation; ``max_scale`` bounds the scale likewise. Fields left at None take
    the method's default (see :meth:`resolved`).
    """

    method: Method = "fast"
    points: int | None = None
    time_mode: Literal["time", "arclength"] | None = None
    aspect: Literal["unit", "keep"] | None = None
    rotate: bool = True
    time_threshold: float = 0.15
    penalty: float = 0.5
    max_iterations: int | None = None
    tolerance: float = 1e-3
    trim: bool | None = None
    trim_min_run: int | None = None
    max_trim: float = 0.25
    max_scale: float = 1.6
    max_rotation: float = 100.0
    init: Literal["none", "procrustes"] | None = None
    prune_after: int | None = None
    keep: int = 8
    cap: int = 256
    windows: bool | None = None
    trim_weight: float = 3.0
    aligned_weight: float | None = None
    direction_weight: float | None = None
    max_stretch: float | None = None
    stretch_steps: int = 2
    min_aspect: float | None = None

    @classmethod
    def oriented(cls, **fields: object) -> ICPConfig:
        """Settings for a vocabulary whose gestures differ by direction (a left and a right
        swipe, 3DTCGS): the image frame instead of the principal axis, ICP rotation bounded to
        ORIENTED_ROTATION degrees, no affine stretch (on 3DTCGS it cost 2.6 points at E = 3:
        hand-drawn shapes in the air are not a diver's habitual slant). Train with
        ``variants=ORIENTED_VARIANTS`` (the identity)."""
        base: dict[str, object] = {"rotate": False, "max_rotation": ORIENTED_ROTATION, "max_stretch": 1.0}
        base.update(fields)
        return cls(**base)  # type: ignore[arg-type]

    def resolved(self) -> ICPConfig:
        """A copy with every None field set to the method's default."""
        if self.method not in ("fast", "paper"):
            raise ConfigError(f"unknown ICP method {self.method!r}; expected 'fast' or 'paper'")
        fast = self.method == "fast"
        windows = self.windows if self.windows is not None else fast
        if self.aligned_weight is not None:
            aligned = self.aligned_weight
        else:
            # The i <-> i residual assumes the drawing starts and ends where the reference
            # does: only without trimming windows (pen data; on simulated divers it costs).
            aligned = ALIGNED_WEIGHT if fast and not windows else 0.0
        if self.direction_weight is not None:
            direction = self.direction_weight
        else:
            direction = DIRECTION_WEIGHT if fast and not windows else 0.0
        return replace(
            self,
            points=self.points if self.points is not None else (32 if fast else 0),
            time_mode=self.time_mode or ("arclength" if fast else "time"),
            aspect=self.aspect or ("keep" if fast else "unit"),
            max_iterations=self.max_iterations if self.max_iterations is not None else (4 if fast else 30),
            trim_min_run=self.trim_min_run if self.trim_min_run is not None else (3 if fast else 2),
            prune_after=self.prune_after if self.prune_after is not None else (2 if fast else 0),
            windows=windows,
            trim=self.trim if self.trim is not None else not fast,
            init=self.init or ("procrustes" if fast else "none"),
            aligned_weight=aligned,
            direction_weight=direction,
            max_stretch=self.max_stretch if self.max_stretch is not None else (MAX_STRETCH if fast else 1.0),
            min_aspect=self.min_aspect if self.min_aspect is not None else MIN_ASPECT,
        )

    def prepare_kwargs(self) -> dict[str, object]:
        """Keyword arguments for :func:`robochat.gestures.preprocess.prepare`."""
        r = self.resolved()
        return {
            "points": r.points or None,
            "time_mode": r.time_mode,
            "aspect": r.aspect,
            "rotate": r.rotate,
            "cap": r.cap,
            "min_aspect": r.min_aspect,
        }

    def to_dict(self) -> dict[str, object]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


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
    its kept track ends are from rest): ``error * (1 + trim_weight * cost)``. (An absolute
    term as well, 0.002 x cost, cost 1-3 points of rejection on simulated divers.)"""
    return error * (1.0 + cfg.trim_weight * cost)


def _sqdist(x: np.ndarray, r: np.ndarray) -> np.ndarray:
    """(C, N, 2), (C, M, 2) -> (C, N, M) squared distances."""
    xx = np.einsum("cnk,cnk->cn", x, x)
    rr = np.einsum("cmk,cmk->cm", r, r)
    d = xx[:, :, None] + rr[:, None, :] - 2.0 * np.matmul(x, r.transpose(0, 2, 1))
    return np.maximum(d, 0.0)


def _penalty(tc: np.ndarray, tr: np.ndarray, cfg: ICPConfig) -> np.ndarray:
    """IV-B temporal penalty: (C, N), (C, M) -> (C, N, M) fixed cost where |dt| > threshold."""
    return cfg.penalty * (np.abs(tc[:, :, None] - tr[:, None, :]) > cfg.time_threshold)


def _restretch(t: np.ndarray, first: np.ndarray, last: np.ndarray) -> np.ndarray:
    """IV-C: map the kept time span [t[first], t[last]] back onto [0, 1]. Shapes (C, N), (C,) -> (C, N)."""
    rows = np.arange(len(t))
    t0, t1 = t[rows, first], t[rows, last]
    span = np.where(t1 - t0 > 1e-9, t1 - t0, 1.0)
    return (t - t0[:, None]) / span[:, None]


def _trim(
    j: np.ndarray, first: np.ndarray, last: np.ndarray, cfg: ICPConfig, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """IV-C trimming of terminal outliers. ``j`` (C, N) correspondences -> new (first, last).

    A leading run of observation points that all match the same reference point is an
    approach to the first vertex (a card entering the frame, a hesitation): keep the last
    point of the run. Likewise at the end. Runs shorter than ``trim_min_run`` are left alone;
    at most ``max_trim`` of the points go at each end.
    """
    c = np.arange(len(j))
    idx = np.arange(n)[None, :]
    jf = j[c, first][:, None]
    g = np.where((idx >= first[:, None]) & (j != jf), idx, n).min(axis=1)
    jl = j[c, last][:, None]
    h = np.where((idx <= last[:, None]) & (j != jl), idx, -1).max(axis=1)
    min_run = int(cfg.trim_min_run or 2)
    cap = max(1, int(cfg.max_trim * n))
    new_first = np.where(g - first >= min_run, g - 1, first)
    new_last = np.where(last - h >= min_run, h + 1, last)
    new_first = np.minimum(new_first, cap)
    new_last = np.maximum(new_last, n - 1 - cap)
    ok = new_last - new_first >= 4
    return np.where(ok, new_first, first), np.where(ok, new_last, last)


def _weighted_moments(
    x: np.ndarray, q: np.ndarray, w: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Centroids (C, 2) of x and q, and a = sum w P.Q, b = sum w P x Q, n = sum w |P|^2 (C,)."""
    ws = w.sum(axis=1, keepdims=True)
    xb = (x * w[:, :, None]).sum(axis=1) / ws
    qb = (q * w[:, :, None]).sum(axis=1) / ws
    p = x - xb[:, None, :]
    r = q - qb[:, None, :]
    a = (w * (p * r).sum(axis=2)).sum(axis=1)
    b = (w * (p[:, :, 0] * r[:, :, 1] - p[:, :, 1] * r[:, :, 0])).sum(axis=1)
    nn = (w * (p * p).sum(axis=2)).sum(axis=1)
    return xb, qb, a, b, np.maximum(nn, 1e-12)


def _rot(theta: np.ndarray) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def _fixed_error(x: np.ndarray, q: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Weighted mean squared distance of fixed pairs: (C, N, 2) x2, (C, N) -> (C,)."""
    return (w * ((x - q) ** 2).sum(axis=2)).sum(axis=1) / w.sum(axis=1)


def _survivors(err: np.ndarray, keep: int, groups: np.ndarray | None) -> np.ndarray:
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


def _stretch(
    z0: np.ndarray, rp: np.ndarray, r2: np.ndarray, flat_r: np.ndarray, offs: np.ndarray,
    avg: np.ndarray, max_stretch: float, steps: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bounded affine refinement of the fast method (past the paper), from the similarity
    pose ``z0`` (C, N) complex: ``steps`` least-squares affine fits of the whole map from
    ``z0`` to fresh nearest-point matches (so the bound holds for the result, not per step).

    A diver's habitual stretch and slant (a square drawn 15 % wider than high) is not a
    different gesture; a similarity cannot absorb it, a bounded affine map can without
    turning one gesture of the vocabulary into another. In complex form the map is
    z -> alpha z + beta conj(z) + t: alpha a similarity, beta the anisotropic part; its
    singular values are |alpha| +- |beta|, so shrinking beta to |beta| <= |alpha| (k - 1) /
    (k + 1) bounds their ratio by k = ``max_stretch`` and keeps the determinant positive
    (mirrors are variants, not poses). The fit solves the 2x2 normal equations
    alpha S + beta conj(T) = sum conj(p) q, alpha T + beta S = sum p q (S = sum |p|^2,
    T = sum p^2, p the centred points) in closed form per candidate.

    Nearest points slide along straight strokes and so see little stretch along them (a two
    drawn wide along its bars). Starting from the i <-> i (equal arc length) pairs as well
    and keeping the better fit recovers that, but on simulated divers it cost 1-4 points
    (lead-in remnants make the pairs wrong and the looser fit raised the calibrated
    thresholds), so it is not done. Returns the points (C, N) complex, the maps (C, 2, 2) and
    shifts (C, 2) taking ``z0`` to them (x' = A x + b)."""
    c_n, n = z0.shape
    zb = z0 @ avg
    p = z0 - zb[:, None]
    pv = p.view(np.float64)
    s_ = np.einsum("cn,cn->c", pv, pv)
    t_ = np.einsum("cn,cn->c", p, p)
    det = s_ * s_ - (t_.real**2 + t_.imag**2)
    ok = det > 1e-9 * np.maximum(s_ * s_, 1e-300)
    det = np.where(ok, det, 1.0)
    alpha, beta, shift = np.ones(c_n, complex), np.zeros(c_n, complex), zb
    z = z0
    bound = (max_stretch - 1.0) / (max_stretch + 1.0)
    for _ in range(steps):
        j = (rp - z.view(np.float64).reshape(c_n, n, 2) @ r2).argmin(axis=2) + offs
        q = flat_r[j]
        a1 = np.einsum("cn,cn->c", p.conj(), q)
        b1 = np.einsum("cn,cn->c", p, q)
        alpha = np.where(ok, (a1 * s_ - b1 * t_.conj()) / det, 1.0)
        beta = np.where(ok, (b1 * s_ - a1 * t_) / det, 0.0)
        beta = beta * np.minimum(1.0, bound * np.abs(alpha) / np.maximum(np.abs(beta), 1e-300))
        shift = np.where(ok, q @ avg, zb)
        z = alpha[:, None] * p + beta[:, None] * p.conj() + shift[:, None]
    # As a real map of z0: A = [[Re a + Re b, Im b - Im a], [Im a + Im b, Re a - Re b]].
    mat = np.empty((c_n, 2, 2))
    mat[:, 0, 0], mat[:, 0, 1] = alpha.real + beta.real, beta.imag - alpha.imag
    mat[:, 1, 0], mat[:, 1, 1] = alpha.imag + beta.imag, alpha.real - beta.real
    t = shift - alpha * zb - beta * zb.conj()
    return z, mat, np.column_stack([t.real, t.imag])


def _refine_numpy(
    ox: np.ndarray, oy: np.ndarray, rx: np.ndarray, ry: np.ndarray, rp: np.ndarray, r2: np.ndarray,
    cs: np.ndarray, sn: np.ndarray, tx: np.ndarray, ty: np.ndarray, iterations: int, max_rot: float,
    lo_s: float, hi_s: float, stretch: float, steps: int, avg: np.ndarray,
) -> tuple[np.ndarray, ...]:
    """The fast method's refinement, batched numpy over the C surviving candidates (the
    same as robochat.gestures._kernels when numba is installed): ``iterations`` similarity
    steps (IV-B correspondences with the temporal penalty; Procrustes with scale, clamped),
    then the bounded affine steps. Returns the final points (C, N) complex, the similarity
    (c, s, tx, ty), and the affine map (C, 2, 2), (C, 2) applied on top of it."""
    # Points as complex numbers x + iy: a similarity is one complex product, and the
    # (C, N, 2) float view of a complex array is free, so the distance matrix stays one
    # batched real product.
    n_live, n = ox.shape
    flat_r = (rx + 1j * ry).ravel()
    offs = (np.arange(n_live) * n)[:, None]
    obs_c = ox + 1j * oy
    pose = cs + 1j * sn
    move = tx + 1j * ty
    for _ in range(iterations):
        z = pose[:, None] * obs_c + move[:, None]
        j = (rp - z.view(np.float64).reshape(n_live, n, 2) @ r2).argmin(axis=2) + offs
        q = flat_r[j]
        zb, qb = z @ avg, q @ avg
        p = z - zb[:, None]
        pv = p.view(np.float64)
        # Procrustes with scale in one complex sum: sum conj(p) q = (a + i b) of IV-D/E.
        num = np.einsum("cn,cn->c", p.conj(), q)
        inn = np.einsum("cn,cn->c", pv, pv) + 1e-12
        cur_th, cur_s = np.angle(pose), np.abs(pose)
        dth = np.clip(cur_th + np.angle(num), -max_rot, max_rot) - cur_th
        dsc = np.clip(np.abs(num) / inn, lo_s / cur_s, hi_s / cur_s)
        step = dsc * np.exp(1j * dth)
        # Compose z -> step (z - zb) + qb on top of the current pose.
        pose, move = step * pose, step * (move - zb) + qb
    z_sim = pose[:, None] * obs_c + move[:, None]
    z = z_sim
    aff = np.broadcast_to(np.eye(2), (n_live, 2, 2)).copy()
    aff_t = np.zeros((n_live, 2))
    if steps and n_live:
        z, aff, aff_t = _stretch(z_sim, rp, r2, flat_r, offs, avg, stretch, steps)
    return z, z_sim, pose.real, pose.imag, move.real, move.imag, aff, aff_t


def match_windows(
    windows: np.ndarray, refs: np.ndarray, cfg: ICPConfig, groups: np.ndarray | None = None
) -> MatchBatch:
    """The fast method: W windows of one observation against R references, C = W * R
    candidates (candidate ``w * R + r``); equal point counts, no padding, no in-loop trimming.

    Same steps as the general loop (IV-B correspondences with the temporal penalty, closed
    form pose, IV-E symmetric error), written for speed: at 32 points per cloud numpy's
    per-call overhead and strided reductions, not arithmetic, are the cost. The initial pose of
    every candidate (the i <-> i correspondence of equal arc length, as Protractor) and its
    residual come from (W, N) x (N, R) products, so all W * R candidates are ranked without
    building per-candidate arrays; only the survivors of the pruning iterate, with x and y in
    separate arrays and the pose as a similarity (c, s, tx, ty). Shapes: ``windows``
    (W, N, 3), ``refs`` (R, N, 3), ``groups`` (R,) the gesture of each reference.
    """
    if None in (cfg.max_iterations, cfg.windows, cfg.init, cfg.aligned_weight, cfg.direction_weight, cfg.max_stretch):
        cfg = cfg.resolved()
    windows = np.ascontiguousarray(windows, dtype=float)
    refs = np.ascontiguousarray(refs, dtype=float)
    w_n, n = windows.shape[0], windows.shape[1]
    iterations = int(cfg.max_iterations or 1)
    stretch = float(cfg.max_stretch or 1.0)
    steps = int(cfg.stretch_steps) if stretch > 1.0 else 0
    compiled = jit.kernel() if USE_COMPILED else None
    if compiled is not None and len(refs) and w_n:
        grp = np.zeros(len(refs), np.int64) if groups is None else np.asarray(groups, dtype=np.int64)
        error, forward, inverse, theta, scale, mat, shift, coarse, gap = compiled(
            windows, refs, grp, groups is not None, int(cfg.keep), bool(cfg.prune_after),
            float(cfg.penalty), float(cfg.time_threshold), iterations, math.radians(cfg.max_rotation),
            1.0 / cfg.max_scale, float(cfg.max_scale), stretch, steps,
            float(cfg.aligned_weight or 0.0), float(cfg.direction_weight or 0.0),
        )
        return MatchBatch(
            error=error, forward=forward, inverse=inverse, theta=theta, scale=scale, transform=mat,
            shift=shift, kept=np.broadcast_to(np.array([0, n - 1]), (len(error), 2)),
            iterations=np.where(coarse, 0, iterations), coarse=coarse, gap=gap,
        )
    avg = np.full(n, 1.0 / n)  # row means as matrix-vector products: faster than .mean here
    r_n = len(refs)
    c_all = w_n * r_n
    lo_s, hi_s = 1.0 / cfg.max_scale, cfg.max_scale
    max_rot = math.radians(cfg.max_rotation)
    ox, oy, ot = windows[:, :, 0], windows[:, :, 1], windows[:, :, 2]
    rx, ry, rt = refs[:, :, 0], refs[:, :, 1], refs[:, :, 2]
    oxb, oyb = ox @ avg, oy @ avg
    rxb, ryb = rx @ avg, ry @ avg
    pox, poy = ox - oxb[:, None], oy - oyb[:, None]
    qrx, qry = rx - rxb[:, None], ry - ryb[:, None]
    a = pox @ qrx.T + poy @ qry.T  # (W, R)
    b = pox @ qry.T - poy @ qrx.T
    nn = ((pox * pox).sum(axis=1) + (poy * poy).sum(axis=1))[:, None] + 1e-12
    qq = ((qrx * qrx).sum(axis=1) + (qry * qry).sum(axis=1))[None, :]
    th = np.clip(np.arctan2(b, a), -max_rot, max_rot)
    sc = np.clip(np.hypot(a, b) / nn, lo_s, hi_s)
    cs, sn = (sc * np.cos(th)).ravel(), (sc * np.sin(th)).ravel()
    init_err = (np.maximum(nn * sc * sc - 2.0 * (sc * np.cos(th) * a + sc * np.sin(th) * b) + qq, 0.0) / n).ravel()
    w_of = np.repeat(np.arange(w_n), r_n)
    r_of = np.tile(np.arange(r_n), w_n)
    tx = rxb[r_of] - (cs * oxb[w_of] - sn * oyb[w_of])
    ty = ryb[r_of] - (sn * oxb[w_of] + cs * oyb[w_of])
    coarse = np.zeros(c_all, dtype=bool)
    if cfg.prune_after and c_all > cfg.keep:
        coarse = ~_survivors(init_err, cfg.keep, None if groups is None else np.asarray(groups)[r_of])
    live = np.flatnonzero(~coarse)
    lw, lr = w_of[live], r_of[live]
    Ox, Oy, Rx, Ry = ox[lw], oy[lw], rx[lr], ry[lr]
    C, S, TX, TY = cs[live], sn[live], tx[live], ty[live]
    n_live = len(live)
    pen = cfg.penalty * (np.abs(ot[lw][:, :, None] - rt[lr][:, None, :]) > cfg.time_threshold)
    # argmin_j |x - r_j|^2 + pen_ij = argmin_j (|r_j|^2 + pen_ij - 2 x . r_j): |x|^2 is constant.
    rp = (Rx * Rx + Ry * Ry)[:, None, :] + pen
    # (C, 2, M) with the factor 2 folded in: the cross term is one batched product.
    r2 = 2.0 * np.stack([Rx, Ry], axis=1)
    z, z_sim, C, S, TX, TY, aff, aff_t = _refine_numpy(
        Ox, Oy, Rx, Ry, rp, r2, C, S, TX, TY, iterations, max_rot, lo_s, hi_s, stretch, steps, avg
    )

    def iv_e(zz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """IV-E: forward, inverse error and gap of the points zz (C, N) complex."""
        xy = zz.view(np.float64).reshape(n_live, n, 2)
        cost = (xy * xy).sum(axis=2)[:, :, None] + rp - xy @ r2
        np.maximum(cost, 0.0, out=cost)
        # argmin then gather: a min along a short last axis is several times slower in numpy.
        fwd = np.take_along_axis(cost, cost.argmin(axis=2)[:, :, None], 2)[:, :, 0].mean(axis=1)
        inv_min = cost.min(axis=1)
        return fwd, inv_min.mean(axis=1), inv_min.max(axis=1)

    fwd_l, inv_l, gap_l = iv_e(z)
    if steps and n_live:
        # Verified, as the paper's rotation step: the affine pose only where it lowers the
        # symmetric error.
        f_s, i_s, g_s = iv_e(z_sim)
        sim = ~(fwd_l + inv_l < f_s + i_s)
        fwd_l, inv_l, gap_l = np.where(sim, f_s, fwd_l), np.where(sim, i_s, inv_l), np.where(sim, g_s, gap_l)
        z = np.where(sim[:, None], z_sim, z)
        aff[sim] = np.eye(2)
        aff_t[sim] = 0.0
    x, y = z.real, z.imag
    iters = np.where(coarse, 0, iterations)
    if cfg.aligned_weight:
        # Past IV-E: the i <-> i (equal arc length) residual at the final pose, as $1's path
        # distance; nearest-point ICP lets a square bracket's corners sit on a curly brace.
        fwd_l = fwd_l + 2.0 * cfg.aligned_weight * (((x - Rx) ** 2 + (y - Ry) ** 2) @ avg)
    if cfg.direction_weight:
        # i <-> i tangent directions after the pose's rotation: 1 - cos of the angle between
        # them, averaged; corners against curves (a square bracket against a curly brace).
        # The rotation is per candidate, so the sums over i are (W, N-1) x (N-1, R) products.
        dox, doy = np.diff(ox, axis=1), np.diff(oy, axis=1)
        no = np.hypot(dox, doy) + 1e-12
        dox, doy = dox / no, doy / no
        drx, dry = np.diff(rx, axis=1), np.diff(ry, axis=1)
        nr = np.hypot(drx, dry) + 1e-12
        drx, dry = drx / nr, dry / nr
        da = (dox @ drx.T + doy @ dry.T)[lw, lr]
        db = (dox @ dry.T - doy @ drx.T)[lw, lr]
        dot = (C * da + S * db) / ((n - 1) * np.hypot(C, S))
        fwd_l = fwd_l + 2.0 * cfg.direction_weight * (1.0 - dot)
    gap = np.full(c_all, np.inf)
    gap[live] = gap_l
    forward = init_err.copy()
    inverse = np.full(c_all, np.inf)
    forward[live] = fwd_l
    inverse[live] = inv_l
    error = init_err.copy()
    error[live] = 0.5 * (fwd_l + inv_l)
    cs[live], sn[live], tx[live], ty[live] = C, S, TX, TY
    a_mat = np.empty((c_all, 2, 2))
    a_mat[:, 0, 0], a_mat[:, 0, 1], a_mat[:, 1, 0], a_mat[:, 1, 1] = cs, -sn, sn, cs
    shift = np.column_stack([tx, ty])
    if stretch > 1.0 and len(live):
        shift[live] = np.einsum("cij,cj->ci", aff, shift[live]) + aff_t
        a_mat[live] = aff @ a_mat[live]
    return MatchBatch(
        error=error,
        forward=forward,
        inverse=inverse,
        theta=np.arctan2(sn, cs),
        scale=np.hypot(cs, sn),
        transform=a_mat,
        shift=shift,
        kept=np.broadcast_to(np.array([0, n - 1]), (c_all, 2)),
        iterations=iters,
        coarse=coarse,
        gap=gap,
    )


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
        z = np.zeros(0)
        return MatchBatch(z, z, z, z, z, np.zeros((0, 2, 2)), np.zeros((0, 2)), np.zeros((0, 2), int), z, z)
    grp = None if groups is None else np.asarray(groups)
    rxy = refs[:, :, :2]
    rt = refs[:, :, 2]
    oxy = obs[:, :, :2][obs_of]
    ot = obs[:, :, 2][obs_of]
    if (
        cfg.method == "fast" and not cfg.trim and ref_mask is None and m == n
        and cfg.init == "procrustes" and len(obs) == 1
    ):
        return match_windows(obs, refs, cfg, grp)
    inf_mask = None if ref_mask is None else np.where(ref_mask, 0.0, np.inf)[:, None, :]

    a_mat = np.broadcast_to(np.eye(2), (c_all, 2, 2)).copy()
    shift = np.zeros((c_all, 2))
    first = np.zeros(c_all, dtype=int)
    last = np.full(c_all, n - 1, dtype=int)
    prev = np.full(c_all, np.inf)
    iters = np.zeros(c_all, dtype=int)
    coarse = np.zeros(c_all, dtype=bool)
    coarse_err = np.full(c_all, np.inf)
    max_it = int(cfg.max_iterations or 1)
    lo_s, hi_s = 1.0 / cfg.max_scale, cfg.max_scale
    max_rot = math.radians(cfg.max_rotation)
    idx = np.arange(n)

    def penalty(sel: np.ndarray) -> np.ndarray:
        pen = _penalty(_restretch(ot[sel], first[sel], last[sel]), rt[sel], cfg)
        return pen if inf_mask is None else pen + inf_mask[sel]

    def costs(sel: np.ndarray, pen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = oxy[sel] @ a_mat[sel].transpose(0, 2, 1) + shift[sel][:, None, :]
        return x, _sqdist(x, rxy[sel]) + pen

    def weights(sel: np.ndarray) -> np.ndarray:
        return ((idx[None, :] >= first[sel][:, None]) & (idx[None, :] <= last[sel][:, None])).astype(float)

    def compose(sel: np.ndarray, ok: np.ndarray, mats: np.ndarray, xb: np.ndarray, qb: np.ndarray) -> None:
        """Apply x -> M (x - xb) + qb on top of the current pose where ``ok``."""
        k = sel[ok]
        a_mat[k] = mats[ok] @ a_mat[k]
        shift[k] = np.einsum("cij,cj->ci", mats[ok], shift[k] - xb[ok]) + qb[ok]

    active = np.arange(c_all)
    if cfg.init == "procrustes" and m == n:
        # Past the paper: equal arc-length resampling gives a correspondence i <-> i, whose
        # closed-form similarity is a global initial pose (as Protractor does), clamped to the
        # rotation and scale bounds. Its residual ranks the candidates for early pruning.
        w0 = np.ones((c_all, n)) if ref_mask is None else ref_mask.astype(float)
        xb, qb, a0, b0, nn0 = _weighted_moments(oxy, rxy, w0)
        th0 = np.clip(np.arctan2(b0, a0), -max_rot, max_rot)
        s0 = np.clip(np.hypot(a0, b0) / nn0, lo_s, hi_s)
        compose(active, np.ones(c_all, dtype=bool), s0[:, None, None] * _rot(th0), xb, qb)
        if cfg.prune_after and c_all > cfg.keep:
            x0 = oxy @ a_mat.transpose(0, 2, 1) + shift[:, None, :]
            init_err = _fixed_error(x0, rxy, w0)
            alive = _survivors(init_err, cfg.keep, grp)
            coarse[~alive] = True
            coarse_err[~alive] = init_err[~alive]
            active = np.flatnonzero(alive)

    pen_all = np.zeros((c_all, n, m))
    pen_all[active] = penalty(active)
    for it in range(max_it):
        if len(active) == 0:
            break
        sel = active
        pen = pen_all[sel]
        x, cost = costs(sel, pen)
        j = cost.argmin(axis=2)
        if cfg.trim:
            f2, l2 = _trim(j, first[sel], last[sel], cfg, n)
            changed = (f2 != first[sel]) | (l2 != last[sel])
            if changed.any():
                # IV-C: re-stretch the kept time span, then new correspondences.
                first[sel], last[sel] = f2, l2
                ch = sel[changed]
                pen_all[ch] = penalty(ch)
                pen = pen_all[sel]
                x, cost = costs(sel, pen)
                j = cost.argmin(axis=2)
        w = weights(sel)
        rows = np.arange(len(sel))[:, None]
        fwd = (w * cost[rows, idx[None, :], j]).sum(axis=1) / w.sum(axis=1)
        q = rxy[sel][rows, j]
        if cfg.method == "paper":
            # IV-D rotation + translation: linearised small-angle closed form, then verified.
            xb, qb, a, b, nn = _weighted_moments(x, q, w)
            cur_th = np.arctan2(a_mat[sel][:, 1, 0], a_mat[sel][:, 0, 0])
            delta = np.clip(cur_th + b / nn, -max_rot, max_rot) - cur_th
            rd = _rot(delta)
            x_new = (x - xb[:, None, :]) @ rd.transpose(0, 2, 1) + qb[:, None, :]
            compose(sel, _fixed_error(x_new, q, w) < _fixed_error(x, q, w), rd, xb, qb)
            # IV-E: fresh correspondences, then scale + translation (exact closed form).
            x, cost = costs(sel, pen)
            j = cost.argmin(axis=2)
            q = rxy[sel][rows, j]
            xb, qb, a, b, nn = _weighted_moments(x, q, w)
            cur = np.sqrt(np.abs(np.linalg.det(a_mat[sel])))
            sc = np.clip(a / nn, lo_s / cur, hi_s / cur)
            mats = sc[:, None, None] * np.eye(2)[None]
        else:
            # Past the paper: the exact 2-D similarity (Procrustes with scale) in one closed
            # form step, within the rotation and scale bounds, verified like the paper's.
            xb, qb, a, b, nn = _weighted_moments(x, q, w)
            cur_th = np.arctan2(a_mat[sel][:, 1, 0], a_mat[sel][:, 0, 0])
            th = np.clip(cur_th + np.arctan2(b, a), -max_rot, max_rot) - cur_th
            cur = np.sqrt(np.abs(np.linalg.det(a_mat[sel])))
            sc = np.clip(np.hypot(a, b) / nn, lo_s / cur, hi_s / cur)
            mats = sc[:, None, None] * _rot(th)
        x_new = (x - xb[:, None, :]) @ mats.transpose(0, 2, 1) + qb[:, None, :]
        compose(sel, _fixed_error(x_new, q, w) < _fixed_error(x, q, w), mats, xb, qb)
        iters[sel] += 1
        go_on = (prev[sel] - fwd) >= cfg.tolerance * np.minimum(prev[sel], 1.0)
        prev[sel] = np.minimum(prev[sel], fwd)
        if cfg.prune_after and it + 1 == cfg.prune_after and len(sel) > cfg.keep:
            # Prune hopeless candidates after the coarse pass, keeping each group's best.
            alive = _survivors(prev[sel], cfg.keep, None if grp is None else grp[sel])
            coarse[sel[~alive]] = True
            coarse_err[sel[~alive]] = prev[sel][~alive]
            go_on &= alive
        active = sel[go_on]

    # Final scores (IV-E): forward and inverse error at the final pose, both with the penalty.
    live = np.flatnonzero(~coarse)
    fwd_all = coarse_err.copy()
    inv_all = np.full(c_all, np.inf)
    gap_all = np.full(c_all, np.inf)
    if len(live):
        _x, cost = costs(live, pen_all[live])
        w = weights(live)
        fwd_all[live] = (w * cost.min(axis=2)).sum(axis=1) / w.sum(axis=1)
        imin = np.where(w[:, :, None] > 0, cost, np.inf).min(axis=1)
        gap_all[live] = (imin if ref_mask is None else np.where(ref_mask[live], imin, 0.0)).max(axis=1)
        if ref_mask is None:
            inv_all[live] = imin.mean(axis=1)
        else:
            rm = ref_mask[live]
            inv_all[live] = np.where(rm, imin, 0.0).sum(axis=1) / np.maximum(rm.sum(axis=1), 1)
    err = np.where(coarse, coarse_err, 0.5 * (fwd_all + inv_all))
    return MatchBatch(
        error=err,
        forward=fwd_all,
        inverse=inv_all,
        theta=np.arctan2(a_mat[:, 1, 0], a_mat[:, 0, 0]),
        scale=np.sqrt(np.abs(np.linalg.det(a_mat))),
        transform=a_mat,
        shift=shift,
        kept=np.column_stack([first, last]),
        iterations=iters,
        coarse=coarse,
        gap=gap_all,
    )


def symmetric_error(a: np.ndarray, b: np.ndarray, cfg: ICPConfig | None = None) -> float:
    """Symmetric ICP error between two normalised clouds (P, 3), (M, 3): the mean of the
    forward and inverse errors after matching ``a`` onto ``b`` (IV-E)."""
    got = match_batch(a, np.asarray(b, dtype=float)[None], cfg or ICPConfig())
    return float(got.error[0]) if math.isfinite(float(got.error[0])) else math.inf
