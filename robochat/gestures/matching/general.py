"""The general ICP loop (paper IV-B..IV-E), batched over candidates: ``method="paper"`` and
every case the fast path does not cover (in-loop trimming, padded references, windows of
unequal length).

One observation (N points) is matched against C candidates at once (every reference in every
admissible variant), each padded to M points, as numpy over arrays shaped (C, N, M): one
observation against 48 reference variants costs a few distance matrices, not 48 Python loops.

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

import numpy as np

from robochat.gestures.config import ICPConfig
from robochat.gestures.matching.candidates import MatchBatch, survivors

__all__ = ["match_general"]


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


def _trim(j: np.ndarray, first: np.ndarray, last: np.ndarray, cfg: ICPConfig, n: int) -> tuple[np.ndarray, np.ndarray]:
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


class _Loop:
    """The state of the general loop over C candidates (poses, kept spans, errors) and its
    stages: correspond (IV-B/C), rotate and scale (IV-D/E or the similarity), converge, score."""

    def __init__(
        self, obs: np.ndarray, refs: np.ndarray, cfg: ICPConfig, ref_mask: np.ndarray | None, obs_of: np.ndarray
    ) -> None:
        self.cfg, self.ref_mask = cfg, ref_mask
        self.n = n = obs.shape[1]
        self.c_all = c_all = len(refs)
        self.m = refs.shape[1]
        self.rxy, self.rt = refs[:, :, :2], refs[:, :, 2]
        self.oxy, self.ot = obs[:, :, :2][obs_of], obs[:, :, 2][obs_of]
        self.inf_mask = None if ref_mask is None else np.where(ref_mask, 0.0, np.inf)[:, None, :]
        self.a_mat = np.broadcast_to(np.eye(2), (c_all, 2, 2)).copy()
        self.shift = np.zeros((c_all, 2))
        self.first = np.zeros(c_all, dtype=int)
        self.last = np.full(c_all, n - 1, dtype=int)
        self.prev = np.full(c_all, np.inf)
        self.iters = np.zeros(c_all, dtype=int)
        self.coarse = np.zeros(c_all, dtype=bool)
        self.coarse_err = np.full(c_all, np.inf)
        self.lo_s, self.hi_s = 1.0 / cfg.max_scale, cfg.max_scale
        self.max_rot = math.radians(cfg.max_rotation)
        self.idx = np.arange(n)

    def penalty(self, sel: np.ndarray) -> np.ndarray:
        pen = _penalty(_restretch(self.ot[sel], self.first[sel], self.last[sel]), self.rt[sel], self.cfg)
        return pen if self.inf_mask is None else pen + self.inf_mask[sel]

    def costs(self, sel: np.ndarray, pen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = self.oxy[sel] @ self.a_mat[sel].transpose(0, 2, 1) + self.shift[sel][:, None, :]
        return x, _sqdist(x, self.rxy[sel]) + pen

    def weights(self, sel: np.ndarray) -> np.ndarray:
        idx, first, last = self.idx, self.first, self.last
        return ((idx[None, :] >= first[sel][:, None]) & (idx[None, :] <= last[sel][:, None])).astype(float)

    def compose(self, sel: np.ndarray, ok: np.ndarray, mats: np.ndarray, xb: np.ndarray, qb: np.ndarray) -> None:
        """Apply x -> M (x - xb) + qb on top of the current pose where ``ok``."""
        k = sel[ok]
        self.a_mat[k] = mats[ok] @ self.a_mat[k]
        self.shift[k] = np.einsum("cij,cj->ci", mats[ok], self.shift[k] - xb[ok]) + qb[ok]

    def initial_pose(self, grp: np.ndarray | None) -> np.ndarray:
        """Past the paper: equal arc-length resampling gives a correspondence i <-> i, whose
        closed-form similarity is a global initial pose (as Protractor does), clamped to the
        rotation and scale bounds. Its residual ranks the candidates for early pruning.
        Returns the candidates still active."""
        cfg, c_all, n, oxy, rxy = self.cfg, self.c_all, self.n, self.oxy, self.rxy
        active = np.arange(c_all)
        if not (cfg.init == "procrustes" and self.m == n):
            return active
        w0 = np.ones((c_all, n)) if self.ref_mask is None else self.ref_mask.astype(float)
        xb, qb, a0, b0, nn0 = _weighted_moments(oxy, rxy, w0)
        th0 = np.clip(np.arctan2(b0, a0), -self.max_rot, self.max_rot)
        s0 = np.clip(np.hypot(a0, b0) / nn0, self.lo_s, self.hi_s)
        self.compose(active, np.ones(c_all, dtype=bool), s0[:, None, None] * _rot(th0), xb, qb)
        if cfg.prune_after and c_all > cfg.keep:
            x0 = oxy @ self.a_mat.transpose(0, 2, 1) + self.shift[:, None, :]
            init_err = _fixed_error(x0, rxy, w0)
            alive = survivors(init_err, cfg.keep, grp)
            self.coarse[~alive] = True
            self.coarse_err[~alive] = init_err[~alive]
            active = np.flatnonzero(alive)
        return active

    def correspond(self, sel: np.ndarray, pen_all: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """IV-B correspondences of the active candidates, trimmed (IV-C) when the config
        trims: the posed points, the costs and each point's reference point (C, N)."""
        x, cost = self.costs(sel, pen_all[sel])
        j = cost.argmin(axis=2)
        if self.cfg.trim:
            f2, l2 = _trim(j, self.first[sel], self.last[sel], self.cfg, self.n)
            changed = (f2 != self.first[sel]) | (l2 != self.last[sel])
            if changed.any():
                # IV-C: re-stretch the kept time span, then new correspondences.
                self.first[sel], self.last[sel] = f2, l2
                ch = sel[changed]
                pen_all[ch] = self.penalty(ch)
                x, cost = self.costs(sel, pen_all[sel])
                j = cost.argmin(axis=2)
        return x, cost, j

    def paper_step(self, sel: np.ndarray, x: np.ndarray, q: np.ndarray, w: np.ndarray, pen: np.ndarray) -> tuple:  # type: ignore[type-arg]
        """IV-D rotation + translation (linearised small-angle closed form, verified), then
        fresh correspondences and the IV-E scale step's matrices, centroids and pairs."""
        xb, qb, a, b, nn = _weighted_moments(x, q, w)
        cur_th = np.arctan2(self.a_mat[sel][:, 1, 0], self.a_mat[sel][:, 0, 0])
        delta = np.clip(cur_th + b / nn, -self.max_rot, self.max_rot) - cur_th
        rd = _rot(delta)
        x_new = (x - xb[:, None, :]) @ rd.transpose(0, 2, 1) + qb[:, None, :]
        self.compose(sel, _fixed_error(x_new, q, w) < _fixed_error(x, q, w), rd, xb, qb)
        # IV-E: fresh correspondences, then scale + translation (exact closed form).
        x, cost = self.costs(sel, pen)
        q = self.rxy[sel][np.arange(len(sel))[:, None], cost.argmin(axis=2)]
        xb, qb, a, b, nn = _weighted_moments(x, q, w)
        cur = np.sqrt(np.abs(np.linalg.det(self.a_mat[sel])))
        sc = np.clip(a / nn, self.lo_s / cur, self.hi_s / cur)
        return sc[:, None, None] * np.eye(2)[None], xb, qb, x, q

    def similarity_step(self, sel: np.ndarray, x: np.ndarray, q: np.ndarray, w: np.ndarray) -> tuple:  # type: ignore[type-arg]
        """Past the paper: the exact 2-D similarity (Procrustes with scale) in one closed form
        step, within the rotation and scale bounds; its matrices and centroids."""
        xb, qb, a, b, nn = _weighted_moments(x, q, w)
        cur_th = np.arctan2(self.a_mat[sel][:, 1, 0], self.a_mat[sel][:, 0, 0])
        th = np.clip(cur_th + np.arctan2(b, a), -self.max_rot, self.max_rot) - cur_th
        cur = np.sqrt(np.abs(np.linalg.det(self.a_mat[sel])))
        sc = np.clip(np.hypot(a, b) / nn, self.lo_s / cur, self.hi_s / cur)
        return sc[:, None, None] * _rot(th), xb, qb

    def iterate(self, sel: np.ndarray, pen_all: np.ndarray, it: int, grp: np.ndarray | None) -> np.ndarray:
        """One iteration over the active candidates ``sel``: correspond, rotate and scale
        (verified: a step is kept only where it lowers the error), converge. Returns the
        candidates that go on."""
        cfg = self.cfg
        x, cost, j = self.correspond(sel, pen_all)
        w = self.weights(sel)
        rows = np.arange(len(sel))[:, None]
        fwd = (w * cost[rows, self.idx[None, :], j]).sum(axis=1) / w.sum(axis=1)
        q = self.rxy[sel][rows, j]
        if cfg.method == "paper":
            mats, xb, qb, x, q = self.paper_step(sel, x, q, w, pen_all[sel])
        else:
            mats, xb, qb = self.similarity_step(sel, x, q, w)
        x_new = (x - xb[:, None, :]) @ mats.transpose(0, 2, 1) + qb[:, None, :]
        self.compose(sel, _fixed_error(x_new, q, w) < _fixed_error(x, q, w), mats, xb, qb)
        self.iters[sel] += 1
        # Converge: stop when the improvement falls below the tolerance.
        go_on = (self.prev[sel] - fwd) >= cfg.tolerance * np.minimum(self.prev[sel], 1.0)
        self.prev[sel] = np.minimum(self.prev[sel], fwd)
        if cfg.prune_after and it + 1 == cfg.prune_after and len(sel) > cfg.keep:
            # Prune hopeless candidates after the coarse pass, keeping each group's best.
            alive = survivors(self.prev[sel], cfg.keep, None if grp is None else grp[sel])
            self.coarse[sel[~alive]] = True
            self.coarse_err[sel[~alive]] = self.prev[sel][~alive]
            go_on &= alive
        return sel[go_on]

    def scores(self, pen_all: np.ndarray) -> MatchBatch:
        """IV-E: forward and inverse error at the final pose, both with the penalty."""
        c_all, coarse, ref_mask, a_mat = self.c_all, self.coarse, self.ref_mask, self.a_mat
        live = np.flatnonzero(~coarse)
        fwd_all = self.coarse_err.copy()
        inv_all = np.full(c_all, np.inf)
        gap_all = np.full(c_all, np.inf)
        if len(live):
            _x, cost = self.costs(live, pen_all[live])
            w = self.weights(live)
            fwd_all[live] = (w * cost.min(axis=2)).sum(axis=1) / w.sum(axis=1)
            imin = np.where(w[:, :, None] > 0, cost, np.inf).min(axis=1)
            gap_all[live] = (imin if ref_mask is None else np.where(ref_mask[live], imin, 0.0)).max(axis=1)
            if ref_mask is None:
                inv_all[live] = imin.mean(axis=1)
            else:
                rm = ref_mask[live]
                inv_all[live] = np.where(rm, imin, 0.0).sum(axis=1) / np.maximum(rm.sum(axis=1), 1)
        err = np.where(coarse, self.coarse_err, 0.5 * (fwd_all + inv_all))
        return MatchBatch(
            error=err,
            forward=fwd_all,
            inverse=inv_all,
            theta=np.arctan2(a_mat[:, 1, 0], a_mat[:, 0, 0]),
            scale=np.sqrt(np.abs(np.linalg.det(a_mat))),
            transform=a_mat,
            shift=self.shift,
            kept=np.column_stack([self.first, self.last]),
            iterations=self.iters,
            coarse=coarse,
            gap=gap_all,
        )


def match_general(
    obs: np.ndarray,
    refs: np.ndarray,
    cfg: ICPConfig,
    ref_mask: np.ndarray | None,
    grp: np.ndarray | None,
    obs_of: np.ndarray,
) -> MatchBatch:
    """The general loop on W windows ``obs`` (W, N, 3) against C candidates ``refs`` (C, M, 3),
    ``obs_of`` (C,) the window of each candidate; ``cfg`` resolved, shapes checked and
    non-empty (see :func:`robochat.gestures.matching.icp.match_batch`). Stages: the initial
    pose and pruning, then per iteration correspond, rotate and scale, converge; then score."""
    loop = _Loop(obs, refs, cfg, ref_mask, obs_of)
    active = loop.initial_pose(grp)
    pen_all = np.zeros((loop.c_all, loop.n, loop.m))
    pen_all[active] = loop.penalty(active)
    for it in range(int(cfg.max_iterations or 1)):
        if len(active) == 0:
            break
        active = loop.iterate(active, pen_all, it, grp)
    return loop.scores(pen_all)
