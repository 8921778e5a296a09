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

from dataclasses import replace
from typing import TypedDict, Unpack

import numpy as np

from robochat.gestures.observation import Observation
from robochat.gestures.prepare.cuts import MAX_CUT, count_strokes, terminal_cuts
from robochat.gestures.prepare.normalise import normalise, normalise_windows, resample
from robochat.gestures.prepare.prepared import (
    MIN_ASPECT,
    MIN_POINTS,
    AspectMode,
    GestureInputError,
    Prepared,
    PrepareOptions,
    Rejected,
    TimeMode,
)

__all__ = [
    "MIN_ASPECT",
    "MIN_POINTS",
    "GestureInputError",
    "PrepareOptions",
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

_DEFAULT = PrepareOptions()


class OptionFields(TypedDict, total=False):
    """The fields of :class:`PrepareOptions`, as keywords of :func:`prepare`."""

    points: int | None
    time_mode: TimeMode
    aspect: AspectMode
    rotate: bool
    cap: int
    min_aspect: float


def _options(options: PrepareOptions | None, overrides: OptionFields) -> PrepareOptions:
    """``options`` (default :class:`PrepareOptions`) with keyword ``overrides`` applied."""
    base = _DEFAULT if options is None else options
    return replace(base, **overrides) if overrides else base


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
    t = rows[:, 0]
    dt = t[1:] - t[:-1]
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
    if not np.isfinite(pts).all():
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
    # IV-A: the origin is the marker whose positions have the smallest covariance (the first
    # of the least, as np.argmin would pick: spreads of finite points are never NaN).
    spread: list[float] = []
    for _, tr in tracks:
        xy = tr[:, 1:]
        spread.append(float(((xy - xy.sum(axis=0) / len(xy)) ** 2).sum()) / max(len(xy) - 1, 1))
    o = 1 if spread[1] < spread[0] else 0
    (origin, otr), (cm, ctr) = tracks[o], tracks[1 - o]
    if len(ctr) < MIN_POINTS:
        return f"too few points ({len(ctr)}) for the drawing marker {cm}; need at least {MIN_POINTS}"
    if len(otr) == 1:
        ox = np.full(len(ctr), otr[0, 1])
        oy = np.full(len(ctr), otr[0, 2])
    else:
        ox = np.interp(ctr[:, 0], otr[:, 0], otr[:, 1])
        oy = np.interp(ctr[:, 0], otr[:, 0], otr[:, 2])
    rel = ctr.copy()
    rel[:, 1] -= ox
    rel[:, 2] -= oy
    np.negative(rel[:, 2], out=rel[:, 2])
    return rel, origin, cm


def prepare(
    obs: Observation, options: PrepareOptions | None = None, **overrides: Unpack[OptionFields]
) -> Prepared | Rejected:
    """Normalise an observation (IV-A). Returns a falsy :class:`Rejected` when degenerate.

    ``options``: how (:class:`PrepareOptions`; its fields may also be given as keywords,
    which override it: ``prepare(obs, points=64)``).
    """
    opts = _options(options, overrides)
    got = _cloud(obs)
    if isinstance(got, str):
        return Rejected(got)
    rel, origin, cm = got
    side = obs.side.get(origin) if obs.side else None
    if opts.points is not None and opts.rotate:
        one = normalise_windows(rel, [(0, len(rel) - 1, 0.0)], origin, cm, side, opts)
        return one if isinstance(one, Rejected) else one[0]
    return normalise(rel, origin, cm, side, opts)


def prepare_windows(
    obs: Observation, options: PrepareOptions | None = None, **overrides: Unpack[OptionFields]
) -> tuple[Prepared, ...] | Rejected:
    """The whole observation and its candidate trims of terminal outliers (past IV-C).

    A diver brings the card into view (often from the frame edge) before the first vertex and
    takes it away after the last; the paper asks divers to pause at vertices. The first and
    last pauses are therefore candidate start and end points: besides the whole drawing, the
    windows that drop the movement before the first pause and/or after the last one
    (:func:`robochat.gestures.prepare.cuts.terminal_cuts`). Which window is the gesture is decided by
    matching (the smallest symmetric error). The first window is always the whole
    observation, as :func:`prepare` makes it. ``options`` and keywords as for :func:`prepare`.
    """
    opts = _options(options, overrides)
    got = _cloud(obs)
    if isinstance(got, str):
        return Rejected(got)
    rel, origin, cm = got
    side = obs.side.get(origin) if obs.side else None
    starts, ends = terminal_cuts(rel)
    # The whole track first; then every pair of cuts whose drops inside the drawing stay
    # under MAX_CUT together.
    spans = [(0, len(rel) - 1, starts[0][2] + ends[0][2])] + [
        (a, b, ca + cb)
        for a, sa, ca in starts
        for b, sb, cb in ends
        if (a, b) != (0, len(rel) - 1) and sa + sb < MAX_CUT
    ]
    if opts.points is not None and opts.rotate:
        return normalise_windows(rel, spans, origin, cm, side, opts)
    whole = normalise(rel, origin, cm, side, opts)
    if isinstance(whole, Rejected):
        return whole
    out = [whole]
    for a, b, cost in spans[1:]:
        w = normalise(rel[a : b + 1], origin, cm, side, opts)
        if w:
            assert isinstance(w, Prepared)
            out.append(replace(w, window=(a, b), trim_cost=cost))
    return tuple(out)


def prepare_or_raise(
    obs: Observation, options: PrepareOptions | None = None, **overrides: Unpack[OptionFields]
) -> Prepared:
    """:func:`prepare`, raising :class:`GestureInputError` with the reason instead."""
    got = prepare(obs, options, **overrides)
    if isinstance(got, Rejected):
        raise GestureInputError(got.reason)
    return got
