"""Pre-processing of an observation into a normalised point cloud (paper section IV-A).

An observation holds two marker tracks. The *origin* is the marker whose positions vary least
(smallest position covariance); the *cloud* is the other marker expressed relative to the
origin, interpolated at the cloud's own instants, so that camera and diver drift that moves
both cards cancels. The cloud is rotated onto its principal axis, both axes and time are
normalised to unit length, and the result is a point set ``(x, y, t)`` that ICP can match.

Image y grows downwards; we flip it so that angles are counter-clockwise from the image's
right, as the diver sees the drawing, and so that "mirror image" means what it says.

Degenerate input is never a crash: :func:`prepare` returns a falsy :class:`Rejected` carrying
the reason (or :func:`prepare_or_raise` raises :class:`GestureInputError`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from robochat.errors import InputError
from robochat.gestures.observation import Observation

__all__ = [
    "GestureInputError",
    "Prepared",
    "Rejected",
    "count_strokes",
    "prepare",
    "prepare_or_raise",
    "prepare_windows",
    "resample",
]

# Bounds that keep hostile input (a million points) cheap: decimate before any O(N log N) work.
MAX_RAW_POINTS = 4096
MIN_POINTS = 5
# The minor axis must carry at least this share of the major axis' spread; below, it is a line.
MIN_ASPECT = 0.07
# A terminal cut may drop at most this share of the arc length at each end (0.75 for cuts of
# approaches from outside made simulated near-lines into half arrows: 96 -> 82 % hindsight)...
MAX_CUT = 0.4
# ... except the approach itself: one movement from outside the drawing to its first pause (or
# from its last pause out) may be up to MAX_APPROACH of the arc (a half arrow is short beside
# the diver's reach; 0.7 and 0.85 did no better on simulated divers, with the old pauses).
MAX_APPROACH = 0.6
# Candidate cuts per end besides the track's own end: windows = (1 + CUTS_PER_END) ** 2.
CUTS_PER_END = 2
# A window's end is at rest when the card moves at most REST_RATIO x its moving speed over
# REST_SPAN seconds there; a window that keeps a moving track end pays up to UNREST_COST.
REST_SPAN = 0.1
REST_RATIO = 0.5
UNREST_COST = 1.5
# Speeds are displacements over a span of time either side of each sample (interpolated: the
# same at any frame rate and across frames the detector lost): PAUSE_SPAN for pauses (two
# frames at 30 fps), STROKE_SPAN for counting movements.
PAUSE_SPAN = 0.067
STROKE_SPAN = 0.035
# A movement (count_strokes) starts where the speed rises above STROKE_HIGH x the moving speed
# and ends where it falls below STROKE_LOW x it.
STROKE_LOW = 0.45
STROKE_HIGH = 0.7

TimeMode = Literal["time", "arclength"]
AspectMode = Literal["unit", "keep"]


class GestureInputError(InputError):
    """An observation that cannot be a gesture (too few points, a line, one marker ...)."""


@dataclass(frozen=True)
class Rejected:
    """A falsy pre-processing result: why the observation is not usable."""

    reason: str

    def __bool__(self) -> bool:
        return False


@dataclass(frozen=True, eq=False)
class Prepared:
    """A normalised cloud and what pre-processing learnt about it.

    ``points`` has shape (P, 3): x, y along the principal and minor axes (unit-normalised),
    t in [0, 1]. ``seconds`` has shape (P,): the real time of each point, for features.
    ``angle`` is the image angle (degrees, counter-clockwise, y up) of the principal axis;
    ``extent`` the cloud's spread along (principal, minor) axis in pixels; ``side`` the origin
    card's apparent side length in pixels when the observation knows it.
    """

    points: np.ndarray
    seconds: np.ndarray
    angle: float
    extent: tuple[float, float]
    duration: float
    origin: int
    cloud_marker: int
    side: float | None = None
    isotropy: float = 0.0
    raw_count: int = 0
    window: tuple[int, int] = (0, 0)
    trim_cost: float = 0.0

    def __bool__(self) -> bool:
        return True


def _marker_track(points: np.ndarray, marker: float) -> np.ndarray | str:
    """Shape (M, 3) t, x, y of one marker in file order, or the reason it is unusable."""
    rows = points[points[:, 1] == marker][:, [0, 2, 3]]
    if len(rows) > MAX_RAW_POINTS:
        # Uniform decimation keeps the shape and bounds all later work (hostile input).
        idx = np.linspace(0, len(rows) - 1, MAX_RAW_POINTS).round().astype(int)
        dt_full = np.diff(rows[:, 0])
        if np.any(dt_full < 0):
            return f"time goes backwards in the track of marker {int(marker)}"
        if np.count_nonzero(dt_full == 0) > 0:
            return f"repeated timestamps in the track of marker {int(marker)}"
        rows = rows[idx]
    dt = np.diff(rows[:, 0])
    if len(dt) and dt.min() <= 0:
        if np.any(dt < 0):
            return f"time goes backwards in the track of marker {int(marker)}"
        return f"repeated timestamps in the track of marker {int(marker)}"
    return rows


def _cloud(obs: Observation) -> tuple[np.ndarray, int, int] | str:
    """Origin choice and relative cloud (IV-A): shape (M, 3) t, x, y with y up."""
    pts = np.asarray(obs.points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 4:
        return f"observation points have shape {pts.shape}; expected (N, 4) t, marker, x, y"
    if len(pts) == 0:
        return "empty observation"
    if not np.all(np.isfinite(pts)):
        return "observation contains NaN or infinite values"
    ids = pts[:, 1]
    rest = ids[ids != ids[0]]
    if len(rest) and bool((rest == rest[0]).all()):
        # The usual case, two cards: no sort needed.
        markers = np.array([min(ids[0], rest[0]), max(ids[0], rest[0])])
        n_other = len(rest)
        counts = np.array([len(ids) - n_other, n_other] if ids[0] < rest[0] else [n_other, len(ids) - n_other])
    else:
        markers, counts = np.unique(ids, return_counts=True)
    if len(markers) < 2:
        return "only one marker seen; a gesture needs the origin card and the drawing card"
    # Two cards draw a gesture; with more, the two best-tracked ones are taken.
    best = markers[np.argsort(-counts, kind="stable")[:2]]
    tracks = []
    for m in sorted(best):
        tr = _marker_track(pts, m)
        if isinstance(tr, str):
            return tr
        tracks.append((int(m), tr))
    # IV-A: the origin is the marker whose positions have the smallest covariance.
    spread = [float(((tr[:, 1:] - tr[:, 1:].mean(axis=0)) ** 2).sum()) / max(len(tr) - 1, 1) for _, tr in tracks]
    o = int(np.argmin(spread))
    (origin, otr), (cm, ctr) = tracks[o], tracks[1 - o]
    if len(ctr) < MIN_POINTS:
        return f"too few points ({len(ctr)}) for the drawing marker {cm}; need at least {MIN_POINTS}"
    if len(otr) == 1:
        ox = np.full(len(ctr), otr[0, 1])
        oy = np.full(len(ctr), otr[0, 2])
    else:
        ox = np.interp(ctr[:, 0], otr[:, 0], otr[:, 1])
        oy = np.interp(ctr[:, 0], otr[:, 0], otr[:, 2])
    rel = np.column_stack([ctr[:, 0], ctr[:, 1] - ox, -(ctr[:, 2] - oy)])
    return rel, origin, cm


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


def _principal_axis(xy: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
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


def prepare(
    obs: Observation,
    *,
    points: int | None = 32,
    time_mode: TimeMode = "arclength",
    aspect: AspectMode = "unit",
    rotate: bool = True,
    cap: int = 256,
    min_aspect: float = MIN_ASPECT,
) -> Prepared | Rejected:
    """Normalise an observation (IV-A). Returns a falsy :class:`Rejected` when degenerate.

    ``points``: resample to this many points (None keeps the observed points, the paper's way).
    ``time_mode``: "time" keeps real time, "arclength" uses the arc-length fraction
    (rhythm-invariant; needs resampling). ``aspect``: "unit" normalises both axes to unit
    length (the paper), "keep" scales both by the principal spread (keeps the shape's aspect).
    ``rotate``: align the principal axis (the paper); False keeps the image frame.
    ``cap``: without resampling, observed points are decimated uniformly to at most this many.
    ``min_aspect``: below this minor/major spread the drawing is a line and rejected (0 accepts
    lines, for vocabularies with straight swipes; needs ``aspect="keep"``).
    """
    got = _cloud(obs)
    if isinstance(got, str):
        return Rejected(got)
    rel, origin, cm = got
    side = obs.side.get(origin) if obs.side else None
    if points is not None and rotate:
        one = _normalise_windows(
            rel, [(0, len(rel) - 1, 0.0)], origin, cm, side, int(points), time_mode, aspect, min_aspect
        )
        return one if isinstance(one, Rejected) else one[0]
    return _normalise(rel, origin, cm, side, points, time_mode, aspect, rotate, cap, min_aspect)


def prepare_windows(
    obs: Observation,
    *,
    points: int | None = 32,
    time_mode: TimeMode = "arclength",
    aspect: AspectMode = "unit",
    rotate: bool = True,
    cap: int = 256,
    min_aspect: float = MIN_ASPECT,
) -> tuple[Prepared, ...] | Rejected:
    """The whole observation and its candidate trims of terminal outliers (past IV-C).

    A diver brings the card into view (often from the frame edge) before the first vertex and
    takes it away after the last; the paper asks divers to pause at vertices. The first and
    last pauses are therefore candidate start and end points: besides the whole drawing, the
    windows that drop the movement before the first pause and/or after the last one. Which
    window is the gesture is decided by matching (the smallest symmetric error). The first
    window is always the whole observation, as :func:`prepare` makes it.
    """
    got = _cloud(obs)
    if isinstance(got, str):
        return Rejected(got)
    rel, origin, cm = got
    side = obs.side.get(origin) if obs.side else None
    starts, ends = _terminal_cuts(rel)
    # The whole track first; then every pair of cuts whose drops inside the drawing stay
    # under MAX_CUT together.
    spans = [(0, len(rel) - 1, starts[0][2] + ends[0][2])] + [
        (a, b, ca + cb) for a, sa, ca in starts for b, sb, cb in ends
        if (a, b) != (0, len(rel) - 1) and sa + sb < MAX_CUT
    ]
    if points is not None and rotate:
        return _normalise_windows(rel, spans, origin, cm, side, int(points), time_mode, aspect, min_aspect)
    whole = _normalise(rel, origin, cm, side, points, time_mode, aspect, rotate, cap, min_aspect)
    if isinstance(whole, Rejected):
        return whole
    out = [whole]
    for a, b, cost in spans[1:]:
        w = _normalise(rel[a : b + 1], origin, cm, side, points, time_mode, aspect, rotate, cap, min_aspect)
        if w:
            assert isinstance(w, Prepared)
            out.append(replace(w, window=(a, b), trim_cost=cost))
    return tuple(out)


def _normalise_windows(
    rel: np.ndarray,
    spans: list[tuple[int, int, float]],
    origin: int,
    cm: int,
    side: float | None,
    n: int,
    time_mode: TimeMode,
    aspect: AspectMode,
    min_aspect: float = MIN_ASPECT,
) -> tuple[Prepared, ...] | Rejected:
    """IV-A for several windows of one cloud at once (resampling, PCA, normalisation).

    The same computation as :func:`_normalise` for each window ``rel[a:b+1]`` (equal to it
    to rounding), batched: one interpolation for all windows, the 2x2 eigenproblem in closed
    form. The first span must be the whole cloud; when it is degenerate the observation is
    rejected, other degenerate windows are dropped.
    """
    n = max(n, MIN_POINTS)
    if len(rel) < MIN_POINTS:
        return Rejected(f"too few points ({len(rel)}); need at least {MIN_POINTS}")
    if rel[-1, 0] - rel[0, 0] <= 0:
        return Rejected("the drawing has no duration")
    xy = rel[:, 1:3]
    if float(np.ptp(xy[:, 0])) == 0 and float(np.ptp(xy[:, 1])) == 0:
        return Rejected("the drawing marker does not move relative to the origin")
    rest = [spans[0]] + [(a, b, c) for a, b, c in spans[1:] if b - a + 1 >= MIN_POINTS]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    a_idx = np.array([a for a, _, _ in rest])
    b_idx = np.array([b for _, b, _ in rest])
    frac = _fractions(n)
    target = s[a_idx][:, None] + (s[b_idx] - s[a_idx])[:, None] * frac[None, :]  # (W, n)
    t = np.interp(target, s, rel[:, 0])
    x = np.interp(target, s, xy[:, 0])
    y = np.interp(target, s, xy[:, 1])
    t0, t1 = t[:, :1], t[:, -1:]
    span_t = np.where(t1 - t0 > 0, t1 - t0, 1.0)
    tn = np.broadcast_to(frac, t.shape) if time_mode == "arclength" else (t - t0) / span_t
    cx = x - x.mean(axis=1, keepdims=True)
    cy = y - y.mean(axis=1, keepdims=True)
    sxx, syy, sxy = (cx * cx).mean(axis=1), (cy * cy).mean(axis=1), (cx * cy).mean(axis=1)
    half = 0.5 * (sxx - syy)
    root = np.sqrt(half * half + sxy * sxy)
    lam1, lam2 = 0.5 * (sxx + syy) + root, 0.5 * (sxx + syy) - root
    phi = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    ex, ey = np.cos(phi), np.sin(phi)
    # The sign rule of _principal_axis: direction of drawing, else the third moment.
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
    ex, ey = ex * sign, ey * sign
    u = cx * ex[:, None] + cy * ey[:, None]
    v = -cx * ey[:, None] + cy * ex[:, None]
    # The spreads along the axes are the covariance's eigenvalues (u, v are centred).
    su, sv = np.sqrt(np.maximum(lam1, 0.0)), np.sqrt(np.maximum(lam2, 0.0))
    k = math.sqrt(12.0)
    good = (lam1 > 0) & ((sv > 0) | (aspect == "keep"))
    good &= np.sqrt(np.maximum(lam2, 0.0) / np.where(lam1 > 0, lam1, 1.0)) >= min_aspect
    if not good[0]:
        return Rejected("the drawing is a line (no spread across its principal axis)")
    good &= rel[b_idx, 0] - rel[a_idx, 0] > 0
    su_safe = np.where(good, su, 1.0)
    pts = np.empty((len(rest), n, 3))
    pts[:, :, 0] = u / (k * su_safe[:, None])
    pts[:, :, 1] = v / (k * (np.where(good, sv, 1.0) if aspect == "unit" else su_safe)[:, None])
    pts[:, :, 2] = tn
    secs = t - t[:, :1]
    angles = np.degrees(np.arctan2(ey, ex)).tolist()
    ext_u, ext_v = (k * su).tolist(), (k * sv).tolist()
    iso = (lam2 / np.where(lam1 > 0, lam1, 1.0)).tolist()
    dur = (rel[b_idx, 0] - rel[a_idx, 0]).tolist()
    side_f = float(side) if side else None
    return tuple(
        Prepared(
            points=pts[w],
            seconds=secs[w],
            angle=angles[w],
            extent=(ext_u[w], ext_v[w]),
            duration=dur[w],
            origin=origin,
            cloud_marker=cm,
            side=side_f,
            isotropy=iso[w],
            raw_count=b - a + 1,
            window=(a, b),
            trim_cost=cost,
        )
        for w, (a, b, cost) in enumerate(rest)
        if good[w]
    )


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


def _outside(dropped: np.ndarray, kept: np.ndarray) -> bool:
    """True when the dropped points reach clearly outside the kept drawing's bounding box
    (more than 15 % of its diagonal): an approach from elsewhere, not a stroke of the shape."""
    lo, hi = kept.min(axis=0), kept.max(axis=0)
    diag = float(np.hypot(*(hi - lo)))
    if diag <= 0 or len(dropped) == 0:
        return False
    out = np.maximum(lo - dropped, 0.0) + np.maximum(dropped - hi, 0.0)
    return float(np.hypot(out[:, 0], out[:, 1]).max()) > 0.15 * diag


def _speed(rel: np.ndarray, span: float) -> np.ndarray:
    """Shape (M,): the speed of a cloud (M, 3) t, x, y at each sample, from its positions
    ``span`` seconds before and after (linear interpolation, clamped to the track)."""
    t = rel[:, 0]
    t0 = np.maximum(t - span, t[0])
    t1 = np.minimum(t + span, t[-1])
    dx = np.interp(t1, t, rel[:, 1]) - np.interp(t0, t, rel[:, 1])
    dy = np.interp(t1, t, rel[:, 2]) - np.interp(t0, t, rel[:, 2])
    return np.hypot(dx, dy) / np.maximum(t1 - t0, 1e-9)


def _moving_speed(speed: np.ndarray) -> float:
    """The 75th percentile of the speeds: how fast the card goes when it moves."""
    q = int(0.75 * (len(speed) - 1))
    return float(np.partition(speed, q)[q])


def count_strokes(speed: np.ndarray, moving: float) -> int:
    """How many movements ``speed`` (shape (S,), the card's speed at each sample) makes: runs
    above STROKE_HIGH x ``moving`` separated by a fall below STROKE_LOW x it (hysteresis, so
    that jitter about one level is not a new movement). The paper asks divers to pause at the
    vertices, and a hand slows at a corner even when it does not stop."""
    lab = np.where(speed > STROKE_HIGH * moving, 1, np.where(speed < STROKE_LOW * moving, -1, 0))
    lab = lab[lab != 0]
    if len(lab) == 0 or moving <= 0:
        return 0
    return int(np.count_nonzero((lab[1:] == 1) & (lab[:-1] == -1)) + int(lab[0] == 1))


def _pause_runs(rel: np.ndarray) -> list[tuple[int, int]]:
    """Index runs (first, last) where the speed (over PAUSE_SPAN either side) is below 15 %
    of the moving speed. Measured in time, not samples, pauses are found alike at any frame
    rate and across lost frames; with the long approach cuts it took accepted-and-correct on
    simulated divers from 96.9 / 92.9 / 95.0 % to 98.0 / 95.4 / 95.8 % (three groups of three
    unseen sets; a 5-sample moving average before). Spans of 0.05 and 0.1 s did worse, mostly
    through the half arrow's threshold, which one training non-gesture sets."""
    m = len(rel)
    speed = _speed(rel, PAUSE_SPAN)[1:]
    moving = _moving_speed(speed)
    if moving <= 0:
        return []
    slow = np.zeros(m + 2, dtype=np.int8)  # padded with a moving sample at each side
    slow[1] = 1
    slow[2:-1] = speed < 0.15 * moving
    edges = np.flatnonzero(slow[1:] != slow[:-1])
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _unrest(rel: np.ndarray, seg: np.ndarray) -> tuple[float, float]:
    """How far from rest the track is at its first and last instant: the cost of a window
    that starts (ends) there.

    The paper asks divers to pause at the vertices, the first and last included: a track that
    starts or ends while the card moves is entering or leaving the view (a lead-in or
    lead-out), not drawing. Speed over the first (last) REST_SPAN seconds against the moving
    speed (75th percentile of the step speeds); at or below REST_RATIO it is rest (cost 0),
    then the cost grows linearly to UNREST_COST at REST_RATIO + 1. ``seg``: the (M - 1,) step
    lengths of the track.
    """
    t, xy = rel[:, 0], rel[:, 1:3]
    moving = _moving_speed(seg / np.maximum(np.diff(t), 1e-9))
    if moving <= 0:
        return 0.0, 0.0
    k0 = min(int(np.searchsorted(t, t[0] + REST_SPAN)), len(t) - 1)
    k1 = max(int(np.searchsorted(t, t[-1] - REST_SPAN)), 0)
    v0 = float(np.hypot(*(xy[k0] - xy[0]))) / max(float(t[k0] - t[0]), 1e-9)
    v1 = float(np.hypot(*(xy[-1] - xy[k1]))) / max(float(t[-1] - t[k1]), 1e-9)

    def cost(v: float) -> float:
        return UNREST_COST * min(max(v / moving - REST_RATIO, 0.0), 1.0)

    return cost(v0), cost(v1)


def _terminal_cuts(
    rel: np.ndarray, per_end: int | None = None
) -> tuple[list[tuple[int, float, float]], list[tuple[int, float, float]]]:
    """Candidate first and last indices of the gesture proper: (index, share, cost), where
    share is the arc fraction a cut drops inside the drawing and cost what the window pays.

    The track's own ends come first; they drop nothing but cost how far the track is from rest
    there (:func:`_unrest`). Then the end of each of the first ``per_end`` pauses after some
    movement (the start of the last pauses before the final movement) that cut off less than
    MAX_CUT of the arc length. A cut whose dropped part reaches outside the rest of the
    drawing (an approach from elsewhere) drops and costs nothing; one that does not drops and
    costs the arc fraction, since it may be a stroke of the gesture itself. The approach
    proper (the first pause after a single movement from outside, or the last pause before a
    single movement out) may be longer, up to MAX_APPROACH: bringing the card in is one
    movement, a gesture's strokes are several.
    """
    per_end = CUTS_PER_END if per_end is None else per_end
    m = len(rel)
    if m < 3 * MIN_POINTS:
        return [(0, 0.0, 0.0)], [(m - 1, 0.0, 0.0)]
    xy = rel[:, 1:3]
    seg = np.hypot(*np.diff(xy, axis=0).T)
    first_still, last_still = _unrest(rel, seg)
    starts: list[tuple[int, float, float]] = [(0, 0.0, first_still)]
    ends: list[tuple[int, float, float]] = [(m - 1, 0.0, last_still)]
    runs = _pause_runs(rel)
    arc = np.zeros(m)
    np.cumsum(seg, out=arc[1:])
    total = arc[-1] if arc[-1] > 0 else 1.0
    inner = [r for r in runs if r[0] > 0 and r[1] < m - 1]
    speed: list[np.ndarray] = []  # computed only when a cut past MAX_CUT asks (rarely)

    def one_movement(part: slice) -> bool:
        if not speed:
            speed.append(_speed(rel, STROKE_SPAN))
        return count_strokes(speed[0][part], _moving_speed(speed[0])) <= 1

    for k, (_a, b) in enumerate(inner):
        f = float(arc[b] / total)
        if f >= MAX_APPROACH or len(starts) > per_end:
            break
        outside = _outside(xy[:b], xy[b:])
        # Past MAX_CUT only the approach: the first pause, after one movement from outside.
        if f >= MAX_CUT and not (k == 0 and outside and one_movement(slice(0, b + 1))):
            break
        inside = 0.0 if outside else f
        starts.append((b, inside, inside))
    for k, (a, _b) in enumerate(inner[::-1]):
        f = float((total - arc[a]) / total)
        if f >= MAX_APPROACH or len(ends) > per_end:
            break
        outside = _outside(xy[a + 1 :], xy[: a + 1])
        if f >= MAX_CUT and not (k == 0 and outside and one_movement(slice(a, None))):
            break
        inside = 0.0 if outside else f
        ends.append((a, inside, inside))
    return starts, ends


def _normalise(
    rel: np.ndarray,
    origin: int,
    cm: int,
    side: float | None,
    points: int | None,
    time_mode: TimeMode,
    aspect: AspectMode,
    rotate: bool,
    cap: int,
    min_aspect: float = MIN_ASPECT,
) -> Prepared | Rejected:
    """IV-A on a relative cloud (M, 3) t, x, y (y up): resample, align, normalise."""
    raw_count = len(rel)
    if raw_count < MIN_POINTS:
        return Rejected(f"too few points ({raw_count}); need at least {MIN_POINTS}")
    duration = float(rel[-1, 0] - rel[0, 0])
    if duration <= 0:
        return Rejected("the drawing has no duration")
    xy = rel[:, 1:3]
    if float(np.ptp(xy[:, 0])) == 0 and float(np.ptp(xy[:, 1])) == 0:
        return Rejected("the drawing marker does not move relative to the origin")
    if points is not None:
        rs = resample(rel, max(int(points), MIN_POINTS))
        seconds, xy, frac = rs[:, 0], rs[:, 1:3], rs[:, 3]
    else:
        if len(rel) > cap:
            idx = np.linspace(0, len(rel) - 1, cap).round().astype(int)
            rel = rel[idx]
        seconds, xy = rel[:, 0], rel[:, 1:3]
        frac = None
    tn = (seconds - seconds[0]) / (seconds[-1] - seconds[0])
    if time_mode == "arclength" and frac is not None:
        tn = frac
    axis, iso, vals = _principal_axis(xy, tn)
    if vals[1] <= 0 or math.sqrt(max(vals[0], 0.0) / vals[1]) < min_aspect:
        return Rejected("the drawing is a line (no spread across its principal axis)")
    c = xy - xy.mean(axis=0)
    if rotate:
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


def prepare_or_raise(obs: Observation, **kw: object) -> Prepared:
    """:func:`prepare`, raising :class:`GestureInputError` with the reason instead."""
    got = prepare(obs, **kw)  # type: ignore[arg-type]
    if isinstance(got, Rejected):
        raise GestureInputError(got.reason)
    return got
