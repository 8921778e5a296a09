"""The fast method in batched numpy: W windows of one observation against R references.

Equal point counts, no padding, no in-loop trimming (:func:`robochat.gestures.matching.icp.match_windows`
sends those cases here, or to the compiled ``_kernels`` when numba is installed; both give
the same results to rounding). Same steps as the general loop (IV-B correspondences with the
temporal penalty, closed form pose, IV-E symmetric error), written for speed: at 32 points per
cloud numpy's per-call overhead and strided reductions, not arithmetic, are the cost. The
initial pose of every candidate (the i <-> i correspondence of equal arc length, as
Protractor) and its residual come from (W, N) x (N, R) products, so all W * R candidates are
ranked without building per-candidate arrays; only the survivors of the pruning iterate, with
x and y in separate arrays and the pose as a similarity (c, s, tx, ty).
"""

from __future__ import annotations

import numpy as np

from robochat.gestures.config import MatchParams
from robochat.gestures.matching.candidates import MatchBatch, survivors

__all__ = ["match_windows_numpy"]


def _correspond(z: np.ndarray, rp: np.ndarray, r2: np.ndarray, flat_r: np.ndarray, offs: np.ndarray) -> np.ndarray:
    """Stage *correspond* (IV-B): each point of ``z`` (C, N) complex takes its reference point
    minimising |r|^2 + penalty - 2 z . r (|z|^2 dropped: the same for every r), from ``rp``
    (C, N, M: |r|^2 + penalty) and ``r2`` (C, 2, M: 2 r); returns the matches (C, N) complex,
    read from the references ``flat_r`` (C * M,) at the row offsets ``offs`` (C, 1)."""
    c_n, n = z.shape
    j = (rp - z.view(np.float64).reshape(c_n, n, 2) @ r2).argmin(axis=2) + offs
    return flat_r[j]


def _rotate_scale(
    z: np.ndarray, q: np.ndarray, pose: np.ndarray, move: np.ndarray, prm: MatchParams, avg: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Stage *rotate and scale* (IV-D/E in one closed form): the similarity taking the posed
    points ``z`` (C, N) complex nearest their matches ``q``, clamped so that the whole pose
    stays within the rotation and scale bounds, composed on top of the pose z -> pose * z + move
    (C,) complex; returns the new (pose, move)."""
    zb, qb = z @ avg, q @ avg
    p = z - zb[:, None]
    pv = p.view(np.float64)
    # Procrustes with scale in one complex sum: sum conj(p) q = (a + i b) of IV-D/E.
    num = np.einsum("cn,cn->c", p.conj(), q)
    inn = np.einsum("cn,cn->c", pv, pv) + 1e-12
    cur_th, cur_s = np.angle(pose), np.abs(pose)
    dth = np.clip(cur_th + np.angle(num), -prm.max_rot, prm.max_rot) - cur_th
    dsc = np.clip(np.abs(num) / inn, prm.lo_s / cur_s, prm.hi_s / cur_s)
    step = dsc * np.exp(1j * dth)
    # Compose z -> step (z - zb) + qb on top of the current pose.
    return step * pose, step * (move - zb) + qb


def _stretch(
    z0: np.ndarray,
    rp: np.ndarray,
    r2: np.ndarray,
    flat_r: np.ndarray,
    offs: np.ndarray,
    avg: np.ndarray,
    max_stretch: float,
    steps: int,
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
    T = sum p^2, p the centred points) in closed form per candidate. The matches are nearest
    points only (fits from the i <-> i pairs as well cost accuracy: docs/dev/decisions.md).

    Returns the points (C, N) complex, the maps (C, 2, 2) and
    shifts (C, 2) taking ``z0`` to them (x' = A x + b)."""
    c_n = len(z0)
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
        q = _correspond(z, rp, r2, flat_r, offs)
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
    ox: np.ndarray,
    oy: np.ndarray,
    rx: np.ndarray,
    ry: np.ndarray,
    rp: np.ndarray,
    r2: np.ndarray,
    cs: np.ndarray,
    sn: np.ndarray,
    tx: np.ndarray,
    ty: np.ndarray,
    prm: MatchParams,
    avg: np.ndarray,
) -> tuple[np.ndarray, ...]:
    """The fast method's refinement, batched numpy over the C surviving candidates (the
    same as robochat.gestures.matching._kernels when numba is installed): ``iterations`` similarity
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
    for _ in range(prm.iterations):
        z = pose[:, None] * obs_c + move[:, None]
        pose, move = _rotate_scale(z, _correspond(z, rp, r2, flat_r, offs), pose, move, prm, avg)
    z_sim = pose[:, None] * obs_c + move[:, None]
    z = z_sim
    aff = np.broadcast_to(np.eye(2), (n_live, 2, 2)).copy()
    aff_t = np.zeros((n_live, 2))
    if prm.steps and n_live:
        z, aff, aff_t = _stretch(z_sim, rp, r2, flat_r, offs, avg, prm.stretch, prm.steps)
    return z, z_sim, pose.real, pose.imag, move.real, move.imag, aff, aff_t


def _initial_poses(windows: np.ndarray, refs: np.ndarray, prm: MatchParams, avg: np.ndarray) -> tuple[np.ndarray, ...]:
    """Stage *correspond i <-> i, rotate and scale in closed form*: the initial similarity of
    every candidate (``w * R + r``) from the equal-arc-length correspondence, clamped to the
    bounds, and its residual, from (W, N) x (N, R) products. Returns cs, sn, tx, ty,
    init_err (C,) and w_of, r_of (C,), the window and reference of each candidate."""
    w_n, n, r_n = windows.shape[0], windows.shape[1], len(refs)
    ox, oy = windows[:, :, 0], windows[:, :, 1]
    rx, ry = refs[:, :, 0], refs[:, :, 1]
    oxb, oyb = ox @ avg, oy @ avg
    rxb, ryb = rx @ avg, ry @ avg
    pox, poy = ox - oxb[:, None], oy - oyb[:, None]
    qrx, qry = rx - rxb[:, None], ry - ryb[:, None]
    a = pox @ qrx.T + poy @ qry.T  # (W, R)
    b = pox @ qry.T - poy @ qrx.T
    nn = ((pox * pox).sum(axis=1) + (poy * poy).sum(axis=1))[:, None] + 1e-12
    qq = ((qrx * qrx).sum(axis=1) + (qry * qry).sum(axis=1))[None, :]
    th = np.clip(np.arctan2(b, a), -prm.max_rot, prm.max_rot)
    sc = np.clip(np.hypot(a, b) / nn, prm.lo_s, prm.hi_s)
    cs, sn = (sc * np.cos(th)).ravel(), (sc * np.sin(th)).ravel()
    init_err = (np.maximum(nn * sc * sc - 2.0 * (sc * np.cos(th) * a + sc * np.sin(th) * b) + qq, 0.0) / n).ravel()
    w_of = np.repeat(np.arange(w_n), r_n)
    r_of = np.tile(np.arange(r_n), w_n)
    tx = rxb[r_of] - (cs * oxb[w_of] - sn * oyb[w_of])
    ty = ryb[r_of] - (sn * oxb[w_of] + cs * oyb[w_of])
    return cs, sn, tx, ty, init_err, w_of, r_of


def _iv_e(zz: np.ndarray, rp: np.ndarray, r2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stage *score* (IV-E): forward, inverse error and gap (C,) of the points ``zz`` (C, N)
    complex against the references folded into ``rp`` (C, N, M: |r|^2 + penalty) and ``r2``
    (C, 2, M: 2 r)."""
    n_live, n = zz.shape
    xy = zz.view(np.float64).reshape(n_live, n, 2)
    cost = (xy * xy).sum(axis=2)[:, :, None] + rp - xy @ r2
    np.maximum(cost, 0.0, out=cost)
    # argmin then gather: a min along a short last axis is several times slower in numpy.
    fwd = np.take_along_axis(cost, cost.argmin(axis=2)[:, :, None], 2)[:, :, 0].mean(axis=1)
    inv_min = cost.min(axis=1)
    return fwd, inv_min.mean(axis=1), inv_min.max(axis=1)


def _shape_terms(
    fwd: np.ndarray, z: np.ndarray, ox: np.ndarray, oy: np.ndarray, rx: np.ndarray, ry: np.ndarray,
    lw: np.ndarray, lr: np.ndarray, c: np.ndarray, s: np.ndarray, prm: MatchParams, avg: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """Past IV-E: the forward errors ``fwd`` (C,) with the shape terms of databases without
    windows added (``aligned_w``, ``direction_w``); ``ox`` ... (W or R, N) all windows and
    references, ``lw``, ``lr`` the live candidates' window and reference."""
    n = ox.shape[1]
    if prm.aligned_w:
        # The i <-> i (equal arc length) residual at the final pose, as $1's path distance;
        # nearest-point ICP lets a square bracket's corners sit on a curly brace.
        x, y = z.real, z.imag
        fwd = fwd + 2.0 * prm.aligned_w * (((x - rx[lr]) ** 2 + (y - ry[lr]) ** 2) @ avg)
    if prm.direction_w:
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
        dot = (c * da + s * db) / ((n - 1) * np.hypot(c, s))
        fwd = fwd + 2.0 * prm.direction_w * (1.0 - dot)
    return fwd


def match_windows_numpy(
    windows: np.ndarray, refs: np.ndarray, prm: MatchParams, groups: np.ndarray | None = None
) -> MatchBatch:
    """The fast method on ``windows`` (W, N, 3) against ``refs`` (R, N, 3), C = W * R
    candidates (candidate ``w * R + r``); ``groups`` (R,) the gesture of each reference. Stages:
    initial poses, prune, refine (correspond, rotate and scale, stretch), score (IV-E)."""
    n = windows.shape[1]
    avg = np.full(n, 1.0 / n)  # row means as matrix-vector products: faster than .mean here
    c_all = windows.shape[0] * len(refs)
    ox, oy, ot = windows[:, :, 0], windows[:, :, 1], windows[:, :, 2]
    rx, ry, rt = refs[:, :, 0], refs[:, :, 1], refs[:, :, 2]
    cs, sn, tx, ty, init_err, w_of, r_of = _initial_poses(windows, refs, prm, avg)
    coarse = np.zeros(c_all, dtype=bool)
    if prm.prune and c_all > prm.keep:
        coarse = ~survivors(init_err, prm.keep, None if groups is None else np.asarray(groups)[r_of])
    live = np.flatnonzero(~coarse)
    lw, lr = w_of[live], r_of[live]
    Rx, Ry = rx[lr], ry[lr]
    pen = prm.penalty * (np.abs(ot[lw][:, :, None] - rt[lr][:, None, :]) > prm.threshold)
    # argmin_j |x - r_j|^2 + pen_ij = argmin_j (|r_j|^2 + pen_ij - 2 x . r_j): |x|^2 is constant.
    rp = (Rx * Rx + Ry * Ry)[:, None, :] + pen
    # (C, 2, M) with the factor 2 folded in: the cross term is one batched product.
    r2 = 2.0 * np.stack([Rx, Ry], axis=1)
    z, z_sim, C, S, TX, TY, aff, aff_t = _refine_numpy(
        ox[lw], oy[lw], Rx, Ry, rp, r2, cs[live], sn[live], tx[live], ty[live], prm, avg
    )
    fwd_l, inv_l, gap_l = _iv_e(z, rp, r2)
    if prm.steps and len(live):
        # Verified, as the paper's rotation step: the affine pose only where it lowers the
        # symmetric error.
        f_s, i_s, g_s = _iv_e(z_sim, rp, r2)
        sim = ~(fwd_l + inv_l < f_s + i_s)
        fwd_l, inv_l, gap_l = np.where(sim, f_s, fwd_l), np.where(sim, i_s, inv_l), np.where(sim, g_s, gap_l)
        z = np.where(sim[:, None], z_sim, z)
        aff[sim] = np.eye(2)
        aff_t[sim] = 0.0
    fwd_l = _shape_terms(fwd_l, z, ox, oy, rx, ry, lw, lr, C, S, prm, avg)
    gap, forward, inverse, error = np.full(c_all, np.inf), init_err.copy(), np.full(c_all, np.inf), init_err.copy()
    gap[live], forward[live], inverse[live], error[live] = gap_l, fwd_l, inv_l, 0.5 * (fwd_l + inv_l)
    cs[live], sn[live], tx[live], ty[live] = C, S, TX, TY
    a_mat = np.empty((c_all, 2, 2))
    a_mat[:, 0, 0], a_mat[:, 0, 1], a_mat[:, 1, 0], a_mat[:, 1, 1] = cs, -sn, sn, cs
    shift = np.column_stack([tx, ty])
    if prm.stretch > 1.0 and len(live):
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
        iterations=np.where(coarse, 0, prm.iterations),
        coarse=coarse,
        gap=gap,
    )
