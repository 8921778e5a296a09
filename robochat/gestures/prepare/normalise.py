"""Normalisation of a relative cloud (paper IV-A): resample, rotate onto the principal axis,
scale to unit length, normalise time.

:func:`normalise` handles one cloud in any setting; :func:`normalise_windows` is the same
computation batched over several windows of one cloud (resampled, rotated), the recognizer's
hot path.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from robochat.gestures.prepare.prepared import MIN_POINTS, Prepared, PrepareOptions, Rejected

__all__ = ["normalise", "normalise_windows", "principal_axis", "resample"]


def resample(track: np.ndarray, n: int) -> np.ndarray:
    """Resample a polyline (M, 3) t, x, y to ``n`` points equally spaced in arc length.

    Returns shape (n, 4): t (interpolated seconds), x, y, s (arc length fraction in [0, 1]).
    Used by the fast method: the paper's future work proposes resampling for speed and rhythm
    invariance.
    """
    xy = track[:, 1:3]
    seg = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    if total <= 0:
        u = np.linspace(0.0, 1.0, len(track))
        total = 1.0
        s = u
    target = np.linspace(0.0, total, n)
    # np.interp needs increasing abscissae; repeated positions give flat steps, which is fine.
    t = np.interp(target, s, track[:, 0])
    x = np.interp(target, s, xy[:, 0])
    y = np.interp(target, s, xy[:, 1])
    return np.column_stack([t, x, y, target / total])


def principal_axis(xy: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """Unit principal eigenvector (2,), isotropy (minor/major eigenvalue), eigenvalues (2,).

    The eigenvector's sign is arbitrary in PCA; we fix it so that the drawing moves along
    +axis over time (position-time covariance), else by the third moment, so that the same
    gesture drawn the same way always lands the same way round (IV-A).
    """
    c = xy - xy.mean(axis=0)
    cov = c.T @ c / len(c)
    vals, vecs = np.linalg.eigh(cov)
    e = vecs[:, 1]
    drift = float(((t - t.mean())[:, None] * c).sum(axis=0) @ e)
    proj = c @ e
    scale = math.sqrt(max(vals[1], 1e-300))
    if abs(drift) > 1e-3 * scale * len(c) * max(float(np.std(t)), 1e-12):
        sign = 1.0 if drift > 0 else -1.0
    else:
        sign = 1.0 if float(np.mean(proj**3)) >= 0 else -1.0
    iso = float(vals[0] / vals[1]) if vals[1] > 0 else 1.0
    return e * sign, iso, vals


def normalise_windows(
    rel: np.ndarray,
    spans: list[tuple[int, int, float]],
    origin: int,
    cm: int,
    side: float | None,
    opts: PrepareOptions,
) -> tuple[Prepared, ...] | Rejected:
    """IV-A for several windows of one cloud at once (resampling, PCA, normalisation).

    The same computation as :func:`normalise` for each window ``rel[a:b+1]`` (equal to it
    to rounding), batched: one interpolation for all windows, the 2x2 eigenproblem in closed
    form. The first span must be the whole cloud; when it is degenerate the observation is
    rejected, other degenerate windows are dropped.
    """
    n = max(int(opts.points or MIN_POINTS), MIN_POINTS)
    time_mode, aspect, min_aspect = opts.time_mode, opts.aspect, opts.min_aspect
    refused = _refused(rel)
    if refused is not None:
        return refused
    rest = [spans[0]] + [(a, b, c) for a, b, c in spans[1:] if b - a + 1 >= MIN_POINTS]
    a_idx = np.array([a for a, _, _ in rest])
    b_idx = np.array([b for _, b, _ in rest])
    t, x, y, tn = _resampled(rel, a_idx, b_idx, n, time_mode)
    cx, cy, ex, ey, lam1, lam2 = _principal_frames(x, y, tn, n, time_mode)
    u = cx * ex[:, None] + cy * ey[:, None]
    v = -cx * ey[:, None] + cy * ex[:, None]
    # The spreads along the axes are the covariance's eigenvalues (u, v are centred).
    su, sv = np.sqrt(np.maximum(lam1, 0.0)), np.sqrt(np.maximum(lam2, 0.0))
    k = math.sqrt(12.0)
    lam1_safe = np.where(lam1 > 0, lam1, 1.0)
    good = lam1 > 0 if aspect == "keep" else (lam1 > 0) & (sv > 0)
    good &= np.sqrt(np.maximum(lam2, 0.0) / lam1_safe) >= min_aspect
    if not good[0]:
        return Rejected("the drawing is a line (no spread across its principal axis)")
    dur = rel[b_idx, 0] - rel[a_idx, 0]
    good &= dur > 0
    su_safe = np.where(good, su, 1.0)
    pts = np.empty((len(rest), n, 3))
    pts[:, :, 0] = u / (k * su_safe[:, None])
    pts[:, :, 1] = v / (k * (np.where(good, sv, 1.0) if aspect == "unit" else su_safe)[:, None])
    pts[:, :, 2] = tn
    secs = t - t[:, :1]
    angles = np.degrees(np.arctan2(ey, ex)).tolist()
    extents = list(zip((k * su).tolist(), (k * sv).tolist(), strict=True))
    found = _Found(pts, secs, angles, extents, (lam2 / lam1_safe).tolist(), dur.tolist())
    return _as_prepared(rest, good, found, origin, cm, float(side) if side else None)


def _refused(rel: np.ndarray) -> Rejected | None:
    """Why the cloud (M, 3) t, x, y cannot be normalised at all, or None."""
    if len(rel) < MIN_POINTS:
        return Rejected(f"too few points ({len(rel)}); need at least {MIN_POINTS}")
    if rel[-1, 0] - rel[0, 0] <= 0:
        return Rejected("the drawing has no duration")
    xs, ys = rel[:, 1], rel[:, 2]
    if float(xs.max() - xs.min()) == 0 and float(ys.max() - ys.min()) == 0:
        return Rejected("the drawing marker does not move relative to the origin")
    return None


class _Found(NamedTuple):
    """What normalisation found for each of W windows: the points (W, n, 3), the seconds
    (W, n), and per window the principal axis' angle, the extents, isotropy and duration."""

    points: np.ndarray
    seconds: np.ndarray
    angles: list[float]
    extents: list[tuple[float, float]]
    isotropy: list[float]
    durations: list[float]


def _as_prepared(
    spans: list[tuple[int, int, float]], good: np.ndarray, found: _Found, origin: int, cm: int, side: float | None
) -> tuple[Prepared, ...]:
    """One :class:`Prepared` per window (a, b, trim cost) that normalisation kept (``good``)."""
    return tuple(
        Prepared(
            points=found.points[w],
            seconds=found.seconds[w],
            angle=found.angles[w],
            extent=found.extents[w],
            duration=found.durations[w],
            origin=origin,
            cloud_marker=cm,
            side=side,
            isotropy=found.isotropy[w],
            raw_count=b - a + 1,
            window=(a, b),
            trim_cost=cost,
        )
        for w, (a, b, cost) in enumerate(spans)
        if good[w]
    )


def _resampled(
    rel: np.ndarray, a_idx: np.ndarray, b_idx: np.ndarray, n: int, time_mode: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each window ``rel[a:b+1]`` resampled to ``n`` points equally spaced in arc length, in
    one interpolation: times, x, y (W, n) and the normalised times (W, n), or (n,) when time is
    the arc fraction (the same for every window)."""
    xy = rel[:, 1:3]
    step = xy[1:] - xy[:-1]
    s = np.zeros(len(xy))
    np.cumsum(np.hypot(step[:, 0], step[:, 1]), out=s[1:])
    frac = _fractions(n)
    target = s[a_idx][:, None] + (s[b_idx] - s[a_idx])[:, None] * frac[None, :]  # (W, n)
    t = np.interp(target, s, rel[:, 0])
    x = np.interp(target, s, xy[:, 0])
    y = np.interp(target, s, xy[:, 1])
    if time_mode == "arclength":
        return t, x, y, frac
    t0, t1 = t[:, :1], t[:, -1:]
    return t, x, y, (t - t0) / np.where(t1 - t0 > 0, t1 - t0, 1.0)


def _principal_frames(x: np.ndarray, y: np.ndarray, tn: np.ndarray, n: int, time_mode: str) -> tuple[np.ndarray, ...]:
    """The windows centred, their principal axes (ex, ey) (W,) with the sign rule of
    :func:`principal_axis` (direction of drawing, else the third moment), and the covariance's
    eigenvalues lam1 >= lam2 (W,), in closed form."""
    # Means as sums over n: what np.mean computes, without its checks.
    cx = x - x.sum(axis=1, keepdims=True) / n
    cy = y - y.sum(axis=1, keepdims=True) / n
    sxx, syy, sxy = (cx * cx).sum(axis=1) / n, (cy * cy).sum(axis=1) / n, (cx * cy).sum(axis=1) / n
    half = 0.5 * (sxx - syy)
    root = np.sqrt(half * half + sxy * sxy)
    lam1, lam2 = 0.5 * (sxx + syy) + root, 0.5 * (sxx + syy) - root
    phi = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    ex, ey = np.cos(phi), np.sin(phi)
    proj = cx * ex[:, None] + cy * ey[:, None]
    if time_mode == "arclength":
        tc, t_sd = _fraction_moments(n)
    else:
        tc = tn - tn.mean(axis=1, keepdims=True)
        t_sd = tn.std(axis=1)
    drift = (tc * proj).sum(axis=1)
    strong = np.abs(drift) > 1e-3 * np.sqrt(np.maximum(lam1, 1e-300)) * n * np.maximum(t_sd, 1e-12)
    if strong.all():
        sign = np.sign(drift)
    else:
        sign = np.where(strong, np.sign(drift), np.where((proj**3).mean(axis=1) >= 0, 1.0, -1.0))
    sign = np.where(sign == 0, 1.0, sign)
    return cx, cy, ex * sign, ey * sign, lam1, lam2


@functools.lru_cache(maxsize=8)
def _fractions(n: int) -> np.ndarray:
    """Shape (n,): equal steps over [0, 1] (read-only, shared)."""
    f = np.linspace(0.0, 1.0, n)
    f.setflags(write=False)
    return f


@functools.lru_cache(maxsize=8)
def _fraction_moments(n: int) -> tuple[np.ndarray, float]:
    """The centred equal steps of :func:`_fractions` and their standard deviation."""
    f = _fractions(n)
    tc = f - f.mean()
    tc.setflags(write=False)
    return tc, float(f.std())


def _sampled(rel: np.ndarray, points: int | None, cap: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The cloud's times (P,), positions (P, 2) and arc fractions (P,; None unless resampled):
    resampled to ``points`` equally spaced in arc length, or the raw points decimated to
    ``cap``."""
    if points is not None:
        rs = resample(rel, max(int(points), MIN_POINTS))
        return rs[:, 0], rs[:, 1:3], rs[:, 3]
    if len(rel) > cap:
        idx = np.linspace(0, len(rel) - 1, cap).round().astype(int)
        rel = rel[idx]
    return rel[:, 0], rel[:, 1:3], None


def normalise(
    rel: np.ndarray,
    origin: int,
    cm: int,
    side: float | None,
    opts: PrepareOptions,
) -> Prepared | Rejected:
    """IV-A on a relative cloud (M, 3) t, x, y (y up): resample, align, normalise."""
    points, time_mode, aspect, min_aspect = opts.points, opts.time_mode, opts.aspect, opts.min_aspect
    raw_count = len(rel)
    if raw_count < MIN_POINTS:
        return Rejected(f"too few points ({raw_count}); need at least {MIN_POINTS}")
    duration = float(rel[-1, 0] - rel[0, 0])
    if duration <= 0:
        return Rejected("the drawing has no duration")
    xy = rel[:, 1:3]
    if float(np.ptp(xy[:, 0])) == 0 and float(np.ptp(xy[:, 1])) == 0:
        return Rejected("the drawing marker does not move relative to the origin")
    seconds, xy, frac = _sampled(rel, points, opts.cap)
    tn = (seconds - seconds[0]) / (seconds[-1] - seconds[0])
    if time_mode == "arclength" and frac is not None:
        tn = frac
    axis, iso, vals = principal_axis(xy, tn)
    if vals[1] <= 0 or math.sqrt(max(vals[0], 0.0) / vals[1]) < min_aspect:
        return Rejected("the drawing is a line (no spread across its principal axis)")
    c = xy - xy.mean(axis=0)
    if opts.rotate:
        minor = np.array([-axis[1], axis[0]])  # right-handed frame: PCA never mirrors
        u, v = c @ axis, c @ minor
        angle = math.degrees(math.atan2(axis[1], axis[0]))
    else:
        u, v = c[:, 0], c[:, 1]
        angle = 0.0
    su, sv = float(np.std(u)), float(np.std(v))
    if aspect == "unit" and (su <= 0 or sv <= 0):
        return Rejected("the drawing is a line (no spread across its principal axis)")
    # Unit length: a uniform segment of length 1 has standard deviation 1/sqrt(12).
    k = math.sqrt(12.0)
    if aspect == "unit":
        un, vn = u / (k * su), v / (k * sv)
    else:
        # One scale for both axes: the principal spread (the x spread when not rotated could
        # be nothing: a vertical swipe).
        main = math.sqrt(max(float(vals[1]), 1e-300))
        un, vn = u / (k * main), v / (k * main)
    pts = np.column_stack([un, vn, tn])
    return Prepared(
        points=pts,
        seconds=seconds - seconds[0],
        angle=angle,
        extent=(k * su, k * sv),
        duration=duration,
        origin=origin,
        cloud_marker=cm,
        side=float(side) if side else None,
        isotropy=iso,
        raw_count=raw_count,
        window=(0, raw_count - 1),
    )
