"""The compiled refinement of the surviving candidates (numba; see :mod:`._kernels`), in the
stages of the numpy code of :mod:`.fast`, one candidate at a time:

- :func:`_correspond` (IV-B): each point's reference point, with the temporal penalty;
- :func:`_rotate_scale` (IV-D/E): one closed-form similarity step (Procrustes with scale),
  clamped to the rotation and scale bounds; :func:`_similarity` iterates correspond and
  rotate-scale until the matches stop changing (converged) or the iteration cap;
- :func:`_stretch` (past the paper): the bounded affine steps (fit :func:`_affine_fit`, applied
  by :func:`_apply_affine`);
- :func:`_errors` and :func:`_score` (IV-E): forward and inverse error and the gap, the affine
  pose kept only where it lowers the symmetric error;
- :func:`_refine`: the stages over every candidate.

The stages are called from compiled code only: no Python overhead between them. The small
ones are ``inline="always"``, inlined into their caller before numba types it, so that the
first compile takes no longer than that of the one long function they replace (compiled
apart, they took some 30 % more); the results are the same to the bit.
"""

from __future__ import annotations

import math

import numpy as np

from robochat.gestures.config import MatchParams

try:
    from numba import njit
except ImportError:  # pragma: no cover
    njit = None  # type: ignore[assignment]

if njit is not None:

    @njit(cache=True, nogil=True)
    def _correspond(
        x: np.ndarray,
        y: np.ndarray,
        rx: np.ndarray,
        ry: np.ndarray,
        rr: np.ndarray,
        to: np.ndarray,
        tr: np.ndarray,
        penalty: float,
        threshold: float,
        qx: np.ndarray,
        qy: np.ndarray,
        idx: np.ndarray,
    ) -> bool:
        """IV-B: each point's reference point minimising |x - r|^2 plus the temporal penalty
        where |dt| exceeds the threshold (|x|^2 dropped: the same for every r). ``idx`` holds
        the previous matches and gets the new ones; returns whether any changed (when none
        did, the next pose equals this one: the iterations have converged)."""
        n, m = len(x), len(rx)
        changed = False
        for i in range(n):
            best = math.inf
            bj = 0
            xi, yi = 2.0 * x[i], 2.0 * y[i]
            for k in range(m):
                v = rr[k] - (xi * rx[k] + yi * ry[k])
                if abs(to[i] - tr[k]) > threshold:
                    v += penalty
                if v < best:
                    best = v
                    bj = k
            qx[i] = rx[bj]
            qy[i] = ry[bj]
            if idx[i] != bj:
                idx[i] = bj
                changed = True
        return changed

    @njit(cache=True, nogil=True)
    def _errors(
        x: np.ndarray,
        y: np.ndarray,
        rx: np.ndarray,
        ry: np.ndarray,
        rr: np.ndarray,
        to: np.ndarray,
        tr: np.ndarray,
        penalty: float,
        threshold: float,
    ) -> tuple[float, float, float]:
        """IV-E: forward and inverse error of the points (x, y), both with the penalty, and
        the worst-covered reference point (gap)."""
        n, m = len(x), len(rx)
        col = np.full(m, math.inf)
        fwd = 0.0
        for i in range(n):
            row = math.inf
            xx = x[i] * x[i] + y[i] * y[i]
            xi, yi = 2.0 * x[i], 2.0 * y[i]
            for k in range(m):
                v = xx + rr[k] - (xi * rx[k] + yi * ry[k])
                if abs(to[i] - tr[k]) > threshold:
                    v += penalty
                v = max(v, 0.0)
                if v < row:
                    row = v
                if v < col[k]:
                    col[k] = v
            fwd += row
        return fwd / n, col.mean(), col.max()

    @njit(cache=True, nogil=True, inline="always")
    def _pose_points(
        ox: np.ndarray, oy: np.ndarray, cc: float, ss: float, ttx: float, tty: float, x: np.ndarray, y: np.ndarray
    ) -> None:
        """The observation (ox, oy) under the similarity (cc, ss, ttx, tty), into (x, y)."""
        for i in range(len(ox)):
            x[i] = cc * ox[i] - ss * oy[i] + ttx
            y[i] = ss * ox[i] + cc * oy[i] + tty

    @njit(cache=True, nogil=True, inline="always")
    def _rotate_scale(
        x: np.ndarray,
        y: np.ndarray,
        qx: np.ndarray,
        qy: np.ndarray,
        pose: tuple[float, float, float, float],
        max_rot: float,
        lo_s: float,
        hi_s: float,
    ) -> tuple[float, float, float, float]:
        """IV-D/E in one closed form: the similarity (rotation and scale) taking the posed
        points (x, y) nearest their matches (qx, qy), clamped so that the whole pose stays
        within the rotation and scale bounds, composed on top of ``pose`` (c, s, tx, ty)."""
        cc, ss, ttx, tty = pose
        n = len(x)
        xb = x.mean()
        yb = y.mean()
        qxb = qx.mean()
        qyb = qy.mean()
        ia = 0.0
        ib = 0.0
        inn = 1e-12
        for i in range(n):
            px, py = x[i] - xb, y[i] - yb
            ia += px * qx[i] + py * qy[i]
            ib += px * qy[i] - py * qx[i]
            inn += px * px + py * py
        cur_th = math.atan2(ss, cc)
        cur_s = math.hypot(cc, ss)
        dth = min(max(cur_th + math.atan2(ib, ia), -max_rot), max_rot) - cur_th
        dsc = min(max(math.hypot(ia, ib) / inn, lo_s / cur_s), hi_s / cur_s)
        mc, ms = dsc * math.cos(dth), dsc * math.sin(dth)
        cc, ss = mc * cc - ms * ss, ms * cc + mc * ss
        ttx, tty = mc * (ttx - xb) - ms * (tty - yb) + qxb, ms * (ttx - xb) + mc * (tty - yb) + qyb
        return cc, ss, ttx, tty

    @njit(cache=True, nogil=True, inline="always")
    def _similarity(
        ox: np.ndarray,
        oy: np.ndarray,
        ot: np.ndarray,
        rx: np.ndarray,
        ry: np.ndarray,
        rt: np.ndarray,
        rr: np.ndarray,
        pose: tuple[float, float, float, float],
        params: MatchParams,
        work: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    ) -> tuple[float, float, float, float]:
        """The similarity iterations of one candidate from its initial ``pose``: correspond,
        rotate and scale, until the matches stop changing (converged) or ``iterations``.
        ``work``: the arrays (x, y, qx, qy, idx) the stages write, each (N,)."""
        x, y, qx, qy, idx = work
        cc, ss, ttx, tty = pose
        idx[:] = -1
        for _ in range(params.iterations):
            _pose_points(ox, oy, cc, ss, ttx, tty, x, y)
            if not _correspond(x, y, rx, ry, rr, ot, rt, params.penalty, params.threshold, qx, qy, idx):
                break  # same matches: the Procrustes step would return this pose again
            cc, ss, ttx, tty = _rotate_scale(x, y, qx, qy, (cc, ss, ttx, tty), params.max_rot, params.lo_s, params.hi_s)
        return cc, ss, ttx, tty

    @njit(cache=True, nogil=True, inline="always")
    def _affine_fit(
        x: np.ndarray,
        y: np.ndarray,
        xb0: float,
        yb0: float,
        qx: np.ndarray,
        qy: np.ndarray,
        moments: tuple[float, float, float, float],
        bound: float,
    ) -> tuple[float, float, float, float]:
        """The least-squares map z -> alpha (z - zb0) + beta conj(z - zb0) from the points (x, y)
        to their matches (qx, qy), in real arithmetic, with |beta| shrunk to ``bound`` |alpha|
        (see fast._stretch); ``moments``: S, Re T, Im T of the centred points and the
        determinant of the normal equations. Returns Re and Im of alpha and beta."""
        s_, t_re, t_im, det = moments
        n = len(x)
        a1_re = a1_im = b1_re = b1_im = 0.0
        for i in range(n):
            px, py = x[i] - xb0, y[i] - yb0
            a1_re += px * qx[i] + py * qy[i]
            a1_im += px * qy[i] - py * qx[i]
            b1_re += px * qx[i] - py * qy[i]
            b1_im += px * qy[i] + py * qx[i]
        # alpha = (a1 S - b1 conj(T)) / det, beta = (b1 S - a1 T) / det
        a_re = (a1_re * s_ - (b1_re * t_re + b1_im * t_im)) / det
        a_im = (a1_im * s_ - (b1_im * t_re - b1_re * t_im)) / det
        b_re = (b1_re * s_ - (a1_re * t_re - a1_im * t_im)) / det
        b_im = (b1_im * s_ - (a1_re * t_im + a1_im * t_re)) / det
        na, nb = math.hypot(a_re, a_im), math.hypot(b_re, b_im)
        if nb > bound * na:
            f = bound * na / nb
            b_re *= f
            b_im *= f
        return a_re, a_im, b_re, b_im

    @njit(cache=True, nogil=True, inline="always")
    def _apply_affine(
        x: np.ndarray,
        y: np.ndarray,
        xb0: float,
        yb0: float,
        ab: tuple[float, float, float, float],
        sh_x: float,
        sh_y: float,
        zx: np.ndarray,
        zy: np.ndarray,
    ) -> None:
        """The map alpha (z - zb0) + beta conj(z - zb0) + sh of the points (x, y), into (zx, zy)."""
        a_re, a_im, b_re, b_im = ab
        for i in range(len(x)):
            px, py = x[i] - xb0, y[i] - yb0
            zx[i] = a_re * px - a_im * py + b_re * px + b_im * py + sh_x
            zy[i] = a_im * px + a_re * py + b_im * px - b_re * py + sh_y

    @njit(cache=True, nogil=True, inline="always")
    def _stretch(
        x: np.ndarray,
        y: np.ndarray,
        rx: np.ndarray,
        ry: np.ndarray,
        rr: np.ndarray,
        ot: np.ndarray,
        rt: np.ndarray,
        params: MatchParams,
        z: tuple[np.ndarray, np.ndarray],
        work: tuple[np.ndarray, np.ndarray, np.ndarray],
    ) -> tuple[float, float, float, float, float, float]:
        """The bounded affine steps of fast._stretch from the similarity's points (x, y): each
        fits the whole map from (x, y) to fresh matches of the current points ``z`` (zx, zy,
        which get the result). Returns alpha, beta (Re, Im) and the shift, as a map of (x, y).
        ``work``: (qx, qy, idx), each (N,)."""
        zx, zy = z
        qx, qy, idx = work
        n = len(x)
        xb0 = x.mean()
        yb0 = y.mean()
        s_ = 0.0
        t_re = 0.0
        t_im = 0.0
        for i in range(n):
            px, py = x[i] - xb0, y[i] - yb0
            s_ += px * px + py * py
            t_re += px * px - py * py
            t_im += 2.0 * px * py
        det = s_ * s_ - (t_re * t_re + t_im * t_im)
        ok = det > 1e-9 * max(s_ * s_, 1e-300)
        bound = (params.stretch - 1.0) / (params.stretch + 1.0)
        a_re, a_im, b_re, b_im = 1.0, 0.0, 0.0, 0.0
        sh_x, sh_y = xb0, yb0
        idx[:] = -1
        for _ in range(params.steps):
            if not _correspond(zx, zy, rx, ry, rr, ot, rt, params.penalty, params.threshold, qx, qy, idx):
                break  # same matches: the same affine fit again
            if not ok:
                continue
            a_re, a_im, b_re, b_im = _affine_fit(x, y, xb0, yb0, qx, qy, (s_, t_re, t_im, det), bound)
            sh_x, sh_y = qx.mean(), qy.mean()
            _apply_affine(x, y, xb0, yb0, (a_re, a_im, b_re, b_im), sh_x, sh_y, zx, zy)
        # As a map of the similarity's points: shift = sh - alpha zb0 - beta conj(zb0).
        sh_x = sh_x - (a_re * xb0 - a_im * yb0) - (b_re * xb0 + b_im * yb0)
        sh_y = sh_y - (a_im * xb0 + a_re * yb0) - (b_im * xb0 - b_re * yb0)
        return a_re, a_im, b_re, b_im, sh_x, sh_y

    @njit(cache=True, nogil=True, inline="always")
    def _score(
        xy: tuple[np.ndarray, np.ndarray],
        z: tuple[np.ndarray, np.ndarray],
        rx: np.ndarray,
        ry: np.ndarray,
        rr: np.ndarray,
        ot: np.ndarray,
        rt: np.ndarray,
        params: MatchParams,
        affine: bool,
    ) -> tuple[float, float, float, bool]:
        """IV-E errors (forward, inverse, gap) of the similarity's points ``xy``, or, with
        ``affine``, of the affine points ``z`` where they lower the symmetric error (verified,
        as the paper's rotation step; they are then copied into ``xy``). The last value says
        whether the affine pose is kept."""
        x, y = xy
        fwd, inv, gap = _errors(x, y, rx, ry, rr, ot, rt, params.penalty, params.threshold)
        if not affine:
            return fwd, inv, gap, False
        zx, zy = z
        f2, i2, g2 = _errors(zx, zy, rx, ry, rr, ot, rt, params.penalty, params.threshold)
        if f2 + i2 < fwd + inv:
            x[:] = zx
            y[:] = zy
            return f2, i2, g2, True
        return fwd, inv, gap, False

    @njit(cache=True, nogil=True)
    def _refine(
        obs: tuple[np.ndarray, np.ndarray, np.ndarray],
        ref: tuple[np.ndarray, np.ndarray, np.ndarray],
        cs: np.ndarray,
        sn: np.ndarray,
        tx: np.ndarray,
        ty: np.ndarray,
        params: MatchParams,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The similarity iterations, the bounded affine steps and the IV-E errors of each
        candidate c (rows of ``obs`` (ox, oy, ot) and ``ref`` (rx, ry, rt), each (C, N), from
        the initial poses ``cs`` ... (C,)): as fast._refine_numpy and fast._iv_e. Returns the
        similarities (C, 4) c, s, tx, ty, the affine maps on top of them (C, 6) row by row,
        the final points x, y (C, N) and the errors (C, 3) forward, inverse, gap."""
        ox, oy, ot = obs
        rx, ry, rt = ref
        n_c, n = ox.shape
        m = rx.shape[1]
        rr = np.empty(m)
        pose = np.empty((n_c, 4))
        aff = np.empty((n_c, 6))
        out_x = np.empty((n_c, n))
        out_y = np.empty((n_c, n))
        errs = np.empty((n_c, 3))
        x, y, qx, qy = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        idx = np.empty(n, dtype=np.int64)
        affine = params.stretch > 1.0 and params.steps > 0
        for c in range(n_c):
            for k in range(m):
                rr[k] = rx[c, k] * rx[c, k] + ry[c, k] * ry[c, k]
            start = (cs[c], sn[c], tx[c], ty[c])
            cc, ss, ttx, tty = _similarity(
                ox[c], oy[c], ot[c], rx[c], ry[c], rt[c], rr, start, params, (x, y, qx, qy, idx)
            )
            pose[c, 0], pose[c, 1], pose[c, 2], pose[c, 3] = cc, ss, ttx, tty
            _pose_points(ox[c], oy[c], cc, ss, ttx, tty, x, y)
            a_re, a_im, b_re, b_im = 1.0, 0.0, 0.0, 0.0
            sh_x, sh_y = 0.0, 0.0
            zx = x.copy()
            zy = y.copy()
            if affine:
                a_re, a_im, b_re, b_im, sh_x, sh_y = _stretch(
                    x, y, rx[c], ry[c], rr, ot[c], rt[c], params, (zx, zy), (qx, qy, idx)
                )
            fwd, inv, gap, took = _score((x, y), (zx, zy), rx[c], ry[c], rr, ot[c], rt[c], params, affine)
            if affine and not took:
                a_re, a_im, b_re, b_im, sh_x, sh_y = 1.0, 0.0, 0.0, 0.0, 0.0, 0.0
            aff[c, 0], aff[c, 1] = a_re + b_re, b_im - a_im
            aff[c, 2], aff[c, 3] = a_im + b_im, a_re - b_re
            aff[c, 4], aff[c, 5] = sh_x, sh_y
            out_x[c] = x
            out_y[c] = y
            errs[c, 0], errs[c, 1], errs[c, 2] = fwd, inv, gap
        return pose, aff, out_x, out_y, errs
