"""The fast method compiled (optional: needs numba, ``pip install robochat[fast]``).

At 32 points per cloud and about a dozen surviving candidates, the batched numpy code of
:func:`robochat.gestures.matching.fast.match_windows_numpy` spends its time in numpy's per-call overhead, not
in arithmetic. :func:`match` runs the same steps in one compiled call: the initial pose of
every window x reference (the i <-> i similarity), pruning, and per surviving candidate the
similarity iterations (IV-B correspondences with the temporal penalty, Procrustes with scale,
clamped), the bounded affine steps and the IV-E errors with the shape terms. Same results as
the numpy code to rounding (tested); without numba, or when it cannot compile here,
:func:`match` returns None and the numpy code runs.

The first use compiles (10-20 s on the development machine) and caches the machine code beside
this module (or in numba's user cache); later processes load it in a fraction of a second.
"""

from __future__ import annotations

import math
import threading
import warnings
from collections.abc import Callable

import numpy as np

from robochat.gestures.config import MatchParams

__all__ = ["match"]

_compiled: Callable[..., tuple[np.ndarray, ...]] | None = None
_checked = False
# Held while the first call compiles: a second caller meanwhile waits for the result instead
# of taking the not-yet-set ``_compiled`` (None) for "numba cannot compile here".
_lock = threading.Lock()


def match() -> Callable[..., tuple[np.ndarray, ...]] | None:
    """The compiled fast match (:func:`robochat.gestures.matching.icp.match_windows` in one call), or
    None without numba, or when it fails to compile here: the numpy code is the fallback, so
    a broken JIT never breaks recognition. The first call compiles (or loads the cache)."""
    global _compiled, _checked
    if _checked:
        return _compiled
    with _lock:
        if _checked:
            return _compiled
        fn: Callable[..., tuple[np.ndarray, ...]] | None = _match if njit is not None else None
        if fn is not None:
            try:
                w = np.zeros((1, 5, 3))
                w[0, :, 0] = np.arange(5.0)
                # The same argument types as every later call, so that this compiles (or
                # loads) the one specialisation recognition uses.
                params = MatchParams(
                    keep=8,
                    prune=True,
                    penalty=0.5,
                    threshold=0.15,
                    iterations=1,
                    max_rot=1.0,
                    lo_s=0.5,
                    hi_s=2.0,
                    stretch=1.5,
                    steps=1,
                    aligned_w=0.1,
                    direction_w=0.1,
                )
                fn(w, w.copy(), np.zeros(1, np.int64), params)
            except Exception as exc:  # noqa: BLE001 - any JIT failure falls back to numpy
                warnings.warn(f"compiled gesture matching unavailable ({exc}); using numpy", stacklevel=2)
                fn = None
        _compiled = fn
        _checked = True
    return _compiled


try:
    from numba import njit
except ImportError:  # pragma: no cover
    njit = None  # type: ignore[assignment]

if njit is not None:

    @njit(cache=True, nogil=True)
    def _nearest(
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

    @njit(cache=True, nogil=True)
    def _refine(
        ox: np.ndarray,
        oy: np.ndarray,
        ot: np.ndarray,
        rx: np.ndarray,
        ry: np.ndarray,
        rt: np.ndarray,
        cs: np.ndarray,
        sn: np.ndarray,
        tx: np.ndarray,
        ty: np.ndarray,
        params: MatchParams,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The similarity iterations, the bounded affine steps and the IV-E errors of each
        candidate c (rows of the arrays): as robochat.gestures.matching.fast._refine_numpy and iv_e."""
        penalty, threshold, iterations = params.penalty, params.threshold, params.iterations
        max_rot, lo_s, hi_s = params.max_rot, params.lo_s, params.hi_s
        stretch, steps = params.stretch, params.steps
        n_c, n = ox.shape
        m = rx.shape[1]
        rr = np.empty(m)
        pose = np.empty((n_c, 4))
        aff = np.empty((n_c, 6))
        out_x = np.empty((n_c, n))
        out_y = np.empty((n_c, n))
        errs = np.empty((n_c, 3))
        x = np.empty(n)
        y = np.empty(n)
        qx = np.empty(n)
        qy = np.empty(n)
        idx = np.empty(n, dtype=np.int64)
        bound = (stretch - 1.0) / (stretch + 1.0)
        for c in range(n_c):
            for k in range(m):
                rr[k] = rx[c, k] * rx[c, k] + ry[c, k] * ry[c, k]
            cc, ss, ttx, tty = cs[c], sn[c], tx[c], ty[c]
            idx[:] = -1
            for _ in range(iterations):
                for i in range(n):
                    x[i] = cc * ox[c, i] - ss * oy[c, i] + ttx
                    y[i] = ss * ox[c, i] + cc * oy[c, i] + tty
                if not _nearest(x, y, rx[c], ry[c], rr, ot[c], rt[c], penalty, threshold, qx, qy, idx):
                    break  # same matches: the Procrustes step would return this pose again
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
            pose[c, 0], pose[c, 1], pose[c, 2], pose[c, 3] = cc, ss, ttx, tty
            for i in range(n):
                x[i] = cc * ox[c, i] - ss * oy[c, i] + ttx
                y[i] = ss * ox[c, i] + cc * oy[c, i] + tty
            a_re, a_im, b_re, b_im = 1.0, 0.0, 0.0, 0.0
            sh_x, sh_y = 0.0, 0.0
            zx = x.copy()
            zy = y.copy()
            if stretch > 1.0 and steps > 0:
                # The bounded affine fit of fast._stretch, in real arithmetic.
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
                sh_x, sh_y = xb0, yb0
                idx[:] = -1
                for _ in range(steps):
                    if not _nearest(zx, zy, rx[c], ry[c], rr, ot[c], rt[c], penalty, threshold, qx, qy, idx):
                        break  # same matches: the same affine fit again
                    if not ok:
                        continue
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
                    sh_x, sh_y = qx.mean(), qy.mean()
                    for i in range(n):
                        px, py = x[i] - xb0, y[i] - yb0
                        zx[i] = a_re * px - a_im * py + b_re * px + b_im * py + sh_x
                        zy[i] = a_im * px + a_re * py + b_im * px - b_re * py + sh_y
                # As a map of the similarity's points: shift = sh - alpha zb0 - beta conj(zb0).
                sh_x = sh_x - (a_re * xb0 - a_im * yb0) - (b_re * xb0 + b_im * yb0)
                sh_y = sh_y - (a_im * xb0 + a_re * yb0) - (b_im * xb0 - b_re * yb0)
            fwd, inv, gap = _errors(x, y, rx[c], ry[c], rr, ot[c], rt[c], penalty, threshold)
            if stretch > 1.0 and steps > 0:
                # Verified, as the paper's rotation step: the affine pose is kept only where it
                # lowers the symmetric error.
                f2, i2, g2 = _errors(zx, zy, rx[c], ry[c], rr, ot[c], rt[c], penalty, threshold)
                if f2 + i2 < fwd + inv:
                    fwd, inv, gap = f2, i2, g2
                    x[:] = zx
                    y[:] = zy
                else:
                    a_re, a_im, b_re, b_im, sh_x, sh_y = 1.0, 0.0, 0.0, 0.0, 0.0, 0.0
            aff[c, 0], aff[c, 1] = a_re + b_re, b_im - a_im
            aff[c, 2], aff[c, 3] = a_im + b_im, a_re - b_re
            aff[c, 4], aff[c, 5] = sh_x, sh_y
            out_x[c] = x
            out_y[c] = y
            errs[c, 0], errs[c, 1], errs[c, 2] = fwd, inv, gap
        return pose, aff, out_x, out_y, errs


if njit is not None:

    @njit(cache=True, nogil=True)
    def _centred(clouds: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Clouds (K, N, >=2) centred: x and y rows (K, N), the centroids (K,) and the sums
        of squared distances to them (K,)."""
        k_n, n = clouds.shape[0], clouds.shape[1]
        px = np.empty((k_n, n))
        py = np.empty((k_n, n))
        xb = np.empty(k_n)
        yb = np.empty(k_n)
        ss = np.empty(k_n)
        for k in range(k_n):
            xb[k] = clouds[k, :, 0].mean()
            yb[k] = clouds[k, :, 1].mean()
            s = 0.0
            for i in range(n):
                px[k, i] = clouds[k, i, 0] - xb[k]
                py[k, i] = clouds[k, i, 1] - yb[k]
                s += px[k, i] * px[k, i] + py[k, i] * py[k, i]
            ss[k] = s
        return px, py, xb, yb, ss

    @njit(cache=True, nogil=True)
    def _match(
        windows: np.ndarray, refs: np.ndarray, groups: np.ndarray, params: MatchParams
    ) -> tuple[np.ndarray, ...]:
        """All of fast.match_windows_numpy: the initial pose of every window x reference (the
        i <-> i similarity, as Protractor), pruning to the ``keep`` best plus each group's best
        (``groups`` (R,), or empty for none), the refinement of the survivors and the IV-E
        errors with the shape terms."""
        keep, prune, max_rot = params.keep, params.prune, params.max_rot
        lo_s, hi_s = params.lo_s, params.hi_s
        aligned_w, direction_w = params.aligned_w, params.direction_w
        use_groups = len(groups) > 0
        n_w, n, _ = windows.shape
        n_r = refs.shape[0]
        n_c = n_w * n_r
        cs = np.empty(n_c)
        sn = np.empty(n_c)
        tx = np.empty(n_c)
        ty = np.empty(n_c)
        init_err = np.empty(n_c)
        # Centred coordinates once, in contiguous rows (the (W, R) products are most of the
        # work before pruning).
        pwx, pwy, oxb, oyb, nn = _centred(windows)
        nn += 1e-12
        qrx, qry, rxb, ryb, qq = _centred(refs)
        for w in range(n_w):
            for r in range(n_r):
                a = 0.0
                b = 0.0
                for i in range(n):
                    a += pwx[w, i] * qrx[r, i] + pwy[w, i] * qry[r, i]
                    b += pwx[w, i] * qry[r, i] - pwy[w, i] * qrx[r, i]
                h = math.sqrt(a * a + b * b)
                sc = min(max(h / nn[w], lo_s), hi_s)
                c = w * n_r + r
                th = math.atan2(b, a)
                if abs(th) > max_rot or h <= 0.0:
                    th = min(max(th, -max_rot), max_rot)
                    cs[c], sn[c] = sc * math.cos(th), sc * math.sin(th)
                else:  # cos and sin of atan2(b, a) without the trigonometry
                    cs[c], sn[c] = sc * a / h, sc * b / h
                e = nn[w] * sc * sc - 2.0 * (cs[c] * a + sn[c] * b) + qq[r]
                init_err[c] = max(e, 0.0) / n
                tx[c] = rxb[r] - (cs[c] * oxb[w] - sn[c] * oyb[w])
                ty[c] = ryb[r] - (sn[c] * oxb[w] + cs[c] * oyb[w])
        coarse = np.zeros(n_c, dtype=np.bool_)
        if prune and n_c > keep:
            # As candidates.survivors: single precision, then index (ties of symmetric variants).
            order = np.argsort(init_err.astype(np.float32), kind="mergesort")
            alive = np.zeros(n_c, dtype=np.bool_)
            for k in range(keep):
                alive[order[k]] = True
            if use_groups:
                seen = np.zeros(groups.max() + 1, dtype=np.bool_)
                for k in range(n_c):
                    g = groups[order[k] % n_r]
                    if not seen[g]:
                        seen[g] = True
                        alive[order[k]] = True
            coarse = ~alive
        live = np.nonzero(~coarse)[0]
        n_l = len(live)
        lox = np.empty((n_l, n))
        loy = np.empty((n_l, n))
        lot = np.empty((n_l, n))
        lrx = np.empty((n_l, n))
        lry = np.empty((n_l, n))
        lrt = np.empty((n_l, n))
        for j in range(n_l):
            w, r = live[j] // n_r, live[j] % n_r
            lox[j], loy[j], lot[j] = windows[w, :, 0], windows[w, :, 1], windows[w, :, 2]
            lrx[j], lry[j], lrt[j] = refs[r, :, 0], refs[r, :, 1], refs[r, :, 2]
        pose, aff, xs, ys, errs = _refine(lox, loy, lot, lrx, lry, lrt, cs[live], sn[live], tx[live], ty[live], params)
        error = init_err.copy()
        forward = init_err.copy()
        inverse = np.full(n_c, math.inf)
        gap = np.full(n_c, math.inf)
        mat = np.empty((n_c, 2, 2))
        shift = np.empty((n_c, 2))
        for c in range(n_c):
            mat[c, 0, 0], mat[c, 0, 1], mat[c, 1, 0], mat[c, 1, 1] = cs[c], -sn[c], sn[c], cs[c]
            shift[c, 0], shift[c, 1] = tx[c], ty[c]
        for j in range(n_l):
            c = live[j]
            cc, ss = pose[j, 0], pose[j, 1]
            cs[c], sn[c] = cc, ss
            fwd = errs[j, 0]
            if aligned_w != 0.0:
                # Past IV-E: the i <-> i residual at the final pose ($1's path distance).
                s = 0.0
                for i in range(n):
                    dx, dy = xs[j, i] - lrx[j, i], ys[j, i] - lry[j, i]
                    s += dx * dx + dy * dy
                fwd += 2.0 * aligned_w * s / n
            if direction_w != 0.0:
                # i <-> i tangent directions after the similarity's rotation: 1 - mean cos.
                da = 0.0
                db = 0.0
                for i in range(n - 1):
                    ux, uy = lox[j, i + 1] - lox[j, i], loy[j, i + 1] - loy[j, i]
                    nu = math.hypot(ux, uy) + 1e-12
                    vx, vy = lrx[j, i + 1] - lrx[j, i], lry[j, i + 1] - lry[j, i]
                    nv = math.hypot(vx, vy) + 1e-12
                    ux, uy, vx, vy = ux / nu, uy / nu, vx / nv, vy / nv
                    da += ux * vx + uy * vy
                    db += ux * vy - uy * vx
                dot = (cc * da + ss * db) / ((n - 1) * math.hypot(cc, ss))
                fwd += 2.0 * direction_w * (1.0 - dot)
            forward[c] = fwd
            inverse[c] = errs[j, 1]
            gap[c] = errs[j, 2]
            error[c] = 0.5 * (fwd + errs[j, 1])
            a00, a01, a10, a11 = aff[j, 0], aff[j, 1], aff[j, 2], aff[j, 3]
            mat[c, 0, 0], mat[c, 0, 1] = a00 * cc + a01 * ss, -a00 * ss + a01 * cc
            mat[c, 1, 0], mat[c, 1, 1] = a10 * cc + a11 * ss, -a10 * ss + a11 * cc
            ptx, pty = pose[j, 2], pose[j, 3]
            shift[c, 0] = a00 * ptx + a01 * pty + aff[j, 4]
            shift[c, 1] = a10 * ptx + a11 * pty + aff[j, 5]
        theta = np.arctan2(sn, cs)
        scale = np.hypot(cs, sn)
        return error, forward, inverse, theta, scale, mat, shift, coarse, gap
