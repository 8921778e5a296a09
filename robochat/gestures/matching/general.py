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
    non-empty (see :func:`robochat.gestures.matching.icp.match_batch`)."""
    n = obs.shape[1]
    c_all, m = len(refs), refs.shape[1]
    rxy = refs[:, :, :2]
    rt = refs[:, :, 2]
    oxy = obs[:, :, :2][obs_of]
    ot = obs[:, :, 2][obs_of]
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
            alive = survivors(init_err, cfg.keep, grp)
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
            alive = survivors(prev[sel], cfg.keep, None if grp is None else grp[sel])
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
