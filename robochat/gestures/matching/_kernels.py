"""The fast method compiled (optional: needs numba, ``pip install robochat[fast]``).

At 32 points per cloud and about a dozen surviving candidates, the batched numpy code of
:func:`robochat.gestures.matching.fast.match_windows_numpy` spends its time in numpy's per-call overhead, not
in arithmetic. :func:`match` runs the same steps in one compiled call: the initial pose of
every window x reference (the i <-> i similarity), pruning, and per surviving candidate the
similarity iterations (IV-B correspondences with the temporal penalty, Procrustes with scale,
clamped), the bounded affine steps and the IV-E errors with the shape terms. Same results as
the numpy code to rounding (tested); without numba, or when it cannot compile here,
:func:`match` returns None and the numpy code runs. The stages over every candidate are here
(initial poses, pruning, the shape terms, the results); the refinement of each survivor
(correspond, rotate and scale, stretch, errors) is in :mod:`._refine_kernels`.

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
    from robochat.gestures.matching._refine_kernels import _refine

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

    @njit(cache=True, nogil=True, inline="always")
    def _initial_poses(
        windows: np.ndarray, refs: np.ndarray, params: MatchParams
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Stage *correspond i <-> i, rotate and scale in closed form* (as fast._initial_poses):
        the initial similarity cs, sn, tx, ty (C,) of every candidate ``w * R + r`` from the
        equal-arc-length correspondence (as Protractor), clamped to the bounds, and its
        residual (C,)."""
        max_rot, lo_s, hi_s = params.max_rot, params.lo_s, params.hi_s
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
        return cs, sn, tx, ty, init_err

    @njit(cache=True, nogil=True, inline="always")
    def _prune(init_err: np.ndarray, groups: np.ndarray, n_r: int, params: MatchParams) -> np.ndarray:
        """The candidates (C,) pruning leaves out (coarse): all but the ``keep`` best initial
        residuals and each group's best (``groups`` (R,), or empty for none)."""
        n_c = len(init_err)
        coarse = np.zeros(n_c, dtype=np.bool_)
        if params.prune and n_c > params.keep:
            # As candidates.survivors: single precision, then index (ties of symmetric variants).
            order = np.argsort(init_err.astype(np.float32), kind="mergesort")
            alive = np.zeros(n_c, dtype=np.bool_)
            for k in range(params.keep):
                alive[order[k]] = True
            if len(groups) > 0:
                seen = np.zeros(groups.max() + 1, dtype=np.bool_)
                for k in range(n_c):
                    g = groups[order[k] % n_r]
                    if not seen[g]:
                        seen[g] = True
                        alive[order[k]] = True
            coarse = ~alive
        return coarse

    @njit(cache=True, nogil=True, inline="always")
    def _gather(
        windows: np.ndarray, refs: np.ndarray, live: np.ndarray
    ) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The live candidates' window and reference coordinates in contiguous rows (L, N):
        (x, y, t) of each."""
        n_r, n = refs.shape[0], windows.shape[1]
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
        return (lox, loy, lot), (lrx, lry, lrt)

    @njit(cache=True, nogil=True, inline="always")
    def _shape_terms(
        fwd: float,
        final: tuple[np.ndarray, np.ndarray],
        obs: tuple[np.ndarray, np.ndarray],
        ref: tuple[np.ndarray, np.ndarray],
        cc: float,
        ss: float,
        params: MatchParams,
    ) -> float:
        """Past IV-E (as fast._shape_terms): the forward error ``fwd`` of one candidate with
        the shape terms added; ``final`` its points at the final pose, ``obs`` and ``ref`` the
        window's and the reference's x, y (N,), (cc, ss) the similarity."""
        xs, ys = final
        ox, oy = obs
        rx, ry = ref
        n = len(xs)
        if params.aligned_w != 0.0:
            # The i <-> i residual at the final pose ($1's path distance).
            s = 0.0
            for i in range(n):
                dx, dy = xs[i] - rx[i], ys[i] - ry[i]
                s += dx * dx + dy * dy
            fwd += 2.0 * params.aligned_w * s / n
        if params.direction_w != 0.0:
            # i <-> i tangent directions after the similarity's rotation: 1 - mean cos.
            da = 0.0
            db = 0.0
            for i in range(n - 1):
                ux, uy = ox[i + 1] - ox[i], oy[i + 1] - oy[i]
                nu = math.hypot(ux, uy) + 1e-12
                vx, vy = rx[i + 1] - rx[i], ry[i + 1] - ry[i]
                nv = math.hypot(vx, vy) + 1e-12
                ux, uy, vx, vy = ux / nu, uy / nu, vx / nv, vy / nv
                da += ux * vx + uy * vy
                db += ux * vy - uy * vx
            dot = (cc * da + ss * db) / ((n - 1) * math.hypot(cc, ss))
            fwd += 2.0 * params.direction_w * (1.0 - dot)
        return fwd

    @njit(cache=True, nogil=True)
    def _match(
        windows: np.ndarray, refs: np.ndarray, groups: np.ndarray, params: MatchParams
    ) -> tuple[np.ndarray, ...]:
        """All of fast.match_windows_numpy, in its stages: the initial pose of every window x
        reference, pruning to the ``keep`` best plus each group's best (``groups`` (R,), or
        empty for none), the refinement of the survivors (correspond, rotate and scale,
        stretch, IV-E errors) and the shape terms; then every candidate's results."""
        n_r = refs.shape[0]
        cs, sn, tx, ty, init_err = _initial_poses(windows, refs, params)
        n_c = len(init_err)
        coarse = _prune(init_err, groups, n_r, params)
        live = np.nonzero(~coarse)[0]
        (lox, loy, lot), (lrx, lry, lrt) = _gather(windows, refs, live)
        pose, aff, xs, ys, errs = _refine(
            (lox, loy, lot), (lrx, lry, lrt), cs[live], sn[live], tx[live], ty[live], params
        )
        error = init_err.copy()
        forward = init_err.copy()
        inverse = np.full(n_c, math.inf)
        gap = np.full(n_c, math.inf)
        mat = np.empty((n_c, 2, 2))
        shift = np.empty((n_c, 2))
        for c in range(n_c):
            mat[c, 0, 0], mat[c, 0, 1], mat[c, 1, 0], mat[c, 1, 1] = cs[c], -sn[c], sn[c], cs[c]
            shift[c, 0], shift[c, 1] = tx[c], ty[c]
        for j in range(len(live)):
            c = live[j]
            cc, ss = pose[j, 0], pose[j, 1]
            cs[c], sn[c] = cc, ss
            fwd = _shape_terms(errs[j, 0], (xs[j], ys[j]), (lox[j], loy[j]), (lrx[j], lry[j]), cc, ss, params)
            forward[c] = fwd
            inverse[c] = errs[j, 1]
            gap[c] = errs[j, 2]
            error[c] = 0.5 * (fwd + errs[j, 1])
            # The affine map on top of the similarity, as one map of the window.
            a00, a01, a10, a11 = aff[j, 0], aff[j, 1], aff[j, 2], aff[j, 3]
            mat[c, 0, 0], mat[c, 0, 1] = a00 * cc + a01 * ss, -a00 * ss + a01 * cc
            mat[c, 1, 0], mat[c, 1, 1] = a10 * cc + a11 * ss, -a10 * ss + a11 * cc
            ptx, pty = pose[j, 2], pose[j, 3]
            shift[c, 0] = a00 * ptx + a01 * pty + aff[j, 4]
            shift[c, 1] = a10 * ptx + a11 * pty + aff[j, 5]
        theta = np.arctan2(sn, cs)
        scale = np.hypot(cs, sn)
        return error, forward, inverse, theta, scale, mat, shift, coarse, gap
