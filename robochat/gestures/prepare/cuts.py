"""Candidate trims of terminal outliers (past paper IV-C): where the gesture proper may start and end.

A diver brings the card into view (often from the frame edge) before the first vertex and
takes it away after the last; the paper asks divers to pause at vertices. The first and last
pauses are therefore candidate start and end points, found from the card's speed over time
(:func:`terminal_cuts`); :func:`robochat.gestures.prepare.preprocess.prepare_windows` turns them into
windows, and matching decides which window is the gesture. Not every diver pauses: a hand
that sweeps into the first vertex still slows there, so where one movement ends and the next
begins (:func:`stroke_dips`) is a candidate too, for an approach from outside the drawing.

Tracks are float64 arrays (M, 3) t, x, y with increasing t, as pre-processing makes them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from robochat.gestures.prepare.prepared import MIN_POINTS

__all__ = [
    "CUTS_PER_END",
    "MAX_APPROACH",
    "MAX_CUT",
    "PAUSE_RATIO",
    "PAUSE_SPAN",
    "REST_RATIO",
    "REST_SPAN",
    "SLOWDOWN_ARC",
    "STROKE_HIGH",
    "STROKE_LOW",
    "STROKE_SPAN",
    "UNREST_COST",
    "card_speed",
    "count_strokes",
    "moving_speed",
    "reaches_outside",
    "pause_runs",
    "stroke_dips",
    "terminal_cuts",
    "unrest",
]

# A terminal cut may drop at most this share of the arc length at each end: longer cuts make
# near-lines into half arrows ...
MAX_CUT = 0.4
# ... except the approach itself: one movement from outside the drawing to its first pause (or
# from its last pause out) may be up to MAX_APPROACH of the arc: a half arrow is short beside
# the diver's reach.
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
# A pause (pause_runs) is where the card moves at under PAUSE_RATIO x its moving speed: a hand
# that stops at a vertex is far slower than one drawing, yet never quite still.
PAUSE_RATIO = 0.15
# Pauses and low points with no movement between them are one slow-down when the card goes
# less than SLOWDOWN_ARC of the arc length from one to the next.
SLOWDOWN_ARC = 0.05
# A movement (count_strokes) starts where the speed rises above STROKE_HIGH x the moving speed
# and ends where it falls below STROKE_LOW x it.
STROKE_LOW = 0.45
STROKE_HIGH = 0.7


def reaches_outside(dropped: np.ndarray, kept: np.ndarray) -> bool:
    """True when the dropped points reach clearly outside the kept drawing's bounding box
    (more than 15 % of its diagonal): an approach from elsewhere, not a stroke of the shape."""
    lo, hi = kept.min(axis=0), kept.max(axis=0)
    if len(dropped) == 0:
        return False
    if dropped.dtype != np.float64 or kept.dtype != np.float64:
        return _reaches_outside_points(dropped, kept)
    drop = [*dropped.min(axis=0).tolist(), *dropped.max(axis=0).tolist()]
    return _reaches_outside_boxes(drop, [*lo.tolist(), *hi.tolist()], dropped, kept)


def _reaches_outside_points(dropped: np.ndarray, kept: np.ndarray) -> bool:
    """:func:`reaches_outside` point by point."""
    lo, hi = kept.min(axis=0), kept.max(axis=0)
    diag = float(np.hypot(*(hi - lo)))
    if diag <= 0 or len(dropped) == 0:
        return False
    out = np.maximum(lo - dropped, 0.0) + np.maximum(dropped - hi, 0.0)
    return float(np.hypot(out[:, 0], out[:, 1]).max()) > 0.15 * diag


# The bounds of _reaches_outside_boxes hold when np.hypot and math.hypot err by less than
# _SLACK (relative; both are within an ulp or so) on results of at least _NORMAL.
_SLACK = 1e-12
_NORMAL = 1e-300


def _reaches_outside_boxes(drop: list[float], box: list[float], dropped: np.ndarray, kept: np.ndarray) -> bool:
    """:func:`reaches_outside` from the bounding boxes [lo x, lo y, hi x, hi y] of the dropped
    points (``drop``) and of the kept ones (``box``), the points themselves only when the
    boxes cannot tell.

    Along x the dropped points reach at most ``ox`` outside (that of the leftmost or the
    rightmost one, exactly), along y ``oy``: the farthest reach is at least max(ox, oy), and
    at most hypot(ox, oy). Non-finite boxes go point by point.
    """
    dlx, dly, dhx, dhy = drop
    lx, ly, hx, hy = box
    if not math.isfinite(dlx + dly + dhx + dhy + lx + ly + hx + hy):
        return _reaches_outside_points(dropped, kept)
    diag = float(np.hypot(hx - lx, hy - ly))
    if diag <= 0:
        return False
    ox = max(lx - dlx, dhx - hx, 0.0)
    oy = max(ly - dly, dhy - hy, 0.0)
    if ox == 0.0 and oy == 0.0:
        return False
    limit = 0.15 * diag
    if limit >= _NORMAL:
        if max(ox, oy) * (1.0 - _SLACK) > limit:
            return True
        if math.hypot(ox, oy) * (1.0 + _SLACK) <= limit:
            return False
    return _reaches_outside_points(dropped, kept)


class _Boxes:
    """The bounding boxes of every head ``xy[: i + 1]`` and tail ``xy[i:]`` of a track (M, 2):
    :func:`reaches_outside` for a cut at any index without a pass over the points (those of
    a track of another dtype than float64 are looked at point by point)."""

    def __init__(self, xy: np.ndarray) -> None:
        self.xy = xy
        self.box: np.ndarray | None = None
        if xy.dtype == np.float64:
            box = np.empty((len(xy), 8))  # head lo x, lo y, hi x, hi y; tail the same
            np.minimum.accumulate(xy, axis=0, out=box[:, 0:2])
            np.maximum.accumulate(xy, axis=0, out=box[:, 2:4])
            np.minimum.accumulate(xy[::-1], axis=0, out=box[::-1, 4:6])
            np.maximum.accumulate(xy[::-1], axis=0, out=box[::-1, 6:8])
            self.box = box

    def head_outside(self, b: int) -> bool:
        """``reaches_outside(xy[:b], xy[b:])``, for 0 < b < M."""
        if self.box is None:
            return _reaches_outside_points(self.xy[:b], self.xy[b:])
        return _reaches_outside_boxes(
            self.box[b - 1, 0:4].tolist(), self.box[b, 4:8].tolist(), self.xy[:b], self.xy[b:]
        )

    def tail_outside(self, a: int) -> bool:
        """``reaches_outside(xy[a + 1 :], xy[: a + 1])``, for 0 <= a < M - 1."""
        if self.box is None:
            return _reaches_outside_points(self.xy[a + 1 :], self.xy[: a + 1])
        return _reaches_outside_boxes(
            self.box[a + 1, 4:8].tolist(), self.box[a, 0:4].tolist(), self.xy[a + 1 :], self.xy[: a + 1]
        )


def card_speed(rel: np.ndarray, span: float) -> np.ndarray:
    """Shape (M,): the speed of a cloud (M, 3) t, x, y at each sample, from its positions
    ``span`` seconds before and after (linear interpolation, clamped to the track)."""
    t = rel[:, 0]
    m = len(t)
    when = np.empty(2 * m)  # the instants before, then those after
    t0, t1 = when[:m], when[m:]
    np.maximum(np.subtract(t, span, out=t0), t[0], out=t0)
    np.minimum(np.add(t, span, out=t1), t[-1], out=t1)
    x = np.interp(when, t, rel[:, 1])
    y = np.interp(when, t, rel[:, 2])
    return np.hypot(x[m:] - x[:m], y[m:] - y[:m]) / np.maximum(t1 - t0, 1e-9)


def moving_speed(speed: np.ndarray) -> float:
    """The 75th percentile of the speeds: how fast the card goes when it moves."""
    q = int(0.75 * (len(speed) - 1))
    part = np.array(speed)  # np.partition's copy, without its wrapper
    part.partition(q)
    return float(part[q])


def _levels(speed: np.ndarray, moving: float) -> np.ndarray:
    """Shape (S,): 1 where ``speed`` is above STROKE_HIGH x ``moving`` (a movement), -1 where it
    is below STROKE_LOW x it (slow), 0 between (the hysteresis band)."""
    return np.where(speed > STROKE_HIGH * moving, 1, np.where(speed < STROKE_LOW * moving, -1, 0))


def count_strokes(speed: np.ndarray, moving: float) -> int:
    """How many movements ``speed`` (shape (S,), the card's speed at each sample) makes: runs
    above STROKE_HIGH x ``moving`` separated by a fall below STROKE_LOW x it (hysteresis, so
    that jitter about one level is not a new movement). The paper asks divers to pause at the
    vertices, and a hand slows at a corner even when it does not stop."""
    lab = _levels(speed, moving)
    lab = lab[lab != 0]
    if len(lab) == 0 or moving <= 0:
        return 0
    return int(np.count_nonzero((lab[1:] == 1) & (lab[:-1] == -1)) + int(lab[0] == 1))


def stroke_dips(speed: np.ndarray, moving: float) -> list[int]:
    """Where one movement ends and the next begins, with or without a stop: for each fall of
    ``speed`` (shape (S,)) below STROKE_LOW x ``moving`` between two runs above STROKE_HIGH x
    it (the hysteresis of :func:`count_strokes`), the index of its slowest sample."""
    if moving <= 0 or len(speed) == 0:
        return []
    lab = _levels(speed, moving)
    idx = np.flatnonzero(lab)
    signs = lab[idx]
    change = np.flatnonzero(signs[1:] != signs[:-1]) + 1  # positions in idx where the level flips
    out: list[int] = []
    for p, q in zip(change[:-1], change[1:], strict=True):
        if signs[p] == -1:  # a slow run after a movement, and the movement that follows it
            a, b = int(idx[p]), int(idx[q])
            out.append(a + int(np.argmin(speed[a:b])))
    return out


def pause_runs(rel: np.ndarray) -> list[tuple[int, int]]:
    """Index runs (first, last) where the speed (over PAUSE_SPAN either side) is below
    PAUSE_RATIO x the moving speed. Measured in time, not samples, so that pauses are found
    alike at any frame rate and across lost frames."""
    m = len(rel)
    speed = card_speed(rel, PAUSE_SPAN)[1:]
    moving = moving_speed(speed)
    if moving <= 0:
        return []
    slow = np.zeros(m + 2, dtype=bool)  # padded with a moving sample at each side
    slow[1] = True
    np.less(speed, PAUSE_RATIO * moving, out=slow[2:-1])
    edges = np.flatnonzero(slow[1:] != slow[:-1]).tolist()
    return [(a, b - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def unrest(rel: np.ndarray, seg: np.ndarray) -> tuple[float, float]:
    """How far from rest the track is at its first and last instant: the cost of a window
    that starts (ends) there.

    The paper asks divers to pause at the vertices, the first and last included: a track that
    starts or ends while the card moves is entering or leaving the view (a lead-in or
    lead-out), not drawing. Speed over the first (last) REST_SPAN seconds against the moving
    speed (75th percentile of the step speeds); at or below REST_RATIO it is rest (cost 0),
    then the cost grows linearly to UNREST_COST at REST_RATIO + 1. ``seg``: the (M - 1,) step
    lengths of the track.
    """
    t = rel[:, 0]
    moving = moving_speed(seg / np.maximum(t[1:] - t[:-1], 1e-9))
    if moving <= 0:
        return 0.0, 0.0
    m = len(t)
    t_first, t_last = float(t[0]), float(t[-1])
    k0, k1 = np.searchsorted(t, [t_first + REST_SPAN, t_last - REST_SPAN]).tolist()
    ta, xa, ya = rel[0].tolist()
    tb, xb, yb = rel[min(k0, m - 1)].tolist()
    tc, xc, yc = rel[max(k1, 0)].tolist()
    td, xd, yd = rel[m - 1].tolist()
    v0 = float(np.hypot(xb - xa, yb - ya)) / max(tb - ta, 1e-9)
    v1 = float(np.hypot(xd - xc, yd - yc)) / max(td - tc, 1e-9)

    def cost(v: float) -> float:
        return UNREST_COST * min(max(v / moving - REST_RATIO, 0.0), 1.0)

    return cost(v0), cost(v1)


def _marks(runs: list[tuple[int, int]], dips: list[int], m: int) -> list[tuple[int, int, bool]]:
    """(first, last, is a pause), in order: the pauses inside the track, and the dips outside
    any pause."""
    marks = [(a, b, True) for a, b in runs if a > 0 and b < m - 1]
    if dips:
        paused = np.zeros(m, dtype=bool)
        for a, b in runs:
            paused[a : b + 1] = True
        marks += [(d, d, False) for d in dips if 0 < d < m - 1 and not paused[d]]
        marks.sort()
    return marks


def _slowdowns(
    marks: list[tuple[int, int, bool]], speed: np.ndarray, moving: float, arc: np.ndarray, total: float
) -> list[tuple[int, int, bool]]:
    """Marks with no movement between them, and little way, are one slow-down (a pause the
    jitter splits, the long tail of a reach): a start is cut at the group's last mark, an end
    at its first. A short slow stroke between two pauses (a barb) stays two marks."""
    fast = np.concatenate([[0], np.cumsum(speed > STROKE_HIGH * moving)])
    groups: list[tuple[int, int, bool]] = []
    for a, b, pause in marks:
        if groups and fast[a] == fast[groups[-1][1] + 1] and arc[a] - arc[groups[-1][1]] < SLOWDOWN_ARC * total:
            groups[-1] = (groups[-1][0], b, groups[-1][2] or pause)
        else:
            groups.append((a, b, pause))
    return groups


def terminal_cuts(
    rel: np.ndarray, per_end: int | None = None
) -> tuple[list[tuple[int, float, float]], list[tuple[int, float, float]]]:
    """Candidate first and last indices of the gesture proper: (index, share, cost), where
    share is the arc fraction a cut drops inside the drawing and cost what the window pays.

    The track's own ends come first; they drop nothing but cost how far the track is from rest
    there (:func:`unrest`). Then, from each end inwards, the end of each of the first
    ``per_end`` pauses after some movement (the start of the last pauses before the final
    movement) that cut off less than MAX_CUT of the arc length. A cut whose dropped part
    reaches outside the rest of the drawing (an approach from elsewhere) drops and costs
    nothing; one that does not drops and costs the arc fraction, since it may be a stroke of
    the gesture itself. The approach proper (the first cut after a single movement from
    outside, or the last before a single movement out) may be longer, up to MAX_APPROACH:
    bringing the card in is one movement, a gesture's strokes are several. Where the card
    does not stop, the low point between two movements (:func:`stroke_dips`) is a candidate
    as well, but only for a cut that drops an approach from outside: inside the drawing, a
    corner the card sweeps through is the gesture's own. Pauses and low points of one
    slow-down (no movement and less than SLOWDOWN_ARC of the arc between them) are one
    candidate: the end of its last for a start, the start of its first for an end.
    """
    per_end = CUTS_PER_END if per_end is None else per_end
    m = len(rel)
    if m < 3 * MIN_POINTS:
        return [(0, 0.0, 0.0)], [(m - 1, 0.0, 0.0)]
    xy = rel[:, 1:3]
    step = xy[1:] - xy[:-1]
    seg = np.hypot(step[:, 0], step[:, 1])
    first_still, last_still = unrest(rel, seg)
    starts: list[tuple[int, float, float]] = [(0, 0.0, first_still)]
    ends: list[tuple[int, float, float]] = [(m - 1, 0.0, last_still)]
    runs = pause_runs(rel)
    speed = card_speed(rel, STROKE_SPAN)
    moving = moving_speed(speed)
    marks = _marks(runs, stroke_dips(speed, moving), m)
    if not marks:
        return starts, ends
    arc = np.zeros(m)
    np.cumsum(seg, out=arc[1:])
    track = _Track(arc, float(arc[-1]) if arc[-1] > 0 else 1.0, _Boxes(xy), speed, moving)
    groups = _slowdowns(marks, speed, moving, arc, track.total)
    _start_cuts(starts, groups, track, per_end)
    _end_cuts(ends, groups, track, per_end)
    return starts, ends


class _Track(NamedTuple):
    """What the cuts of one track are chosen from: the arc length at each sample (M,), its
    total (1 for a track that does not move), the boxes of its heads and tails, the card's
    speed (M,) over STROKE_SPAN and its moving speed."""

    arc: np.ndarray
    total: float
    boxes: _Boxes
    speed: np.ndarray
    moving: float

    def one_movement(self, part: slice) -> bool:
        return count_strokes(self.speed[part], self.moving) <= 1


def _start_cuts(
    starts: list[tuple[int, float, float]], groups: list[tuple[int, int, bool]], track: _Track, per_end: int
) -> None:
    """Stage of :func:`terminal_cuts`: the candidate starts after the track's own, from the
    first slow-down ``groups`` inwards, appended to ``starts``."""
    for _a, b, pause in groups:
        f = float(track.arc[b]) / track.total
        if f >= MAX_APPROACH or len(starts) > per_end:
            break
        outside = track.boxes.head_outside(b)
        if not (pause or outside):
            continue
        # Past MAX_CUT only the approach: the first cut, after one movement from outside.
        if f >= MAX_CUT and not (len(starts) == 1 and outside and track.one_movement(slice(0, b + 1))):
            break
        inside = 0.0 if outside else f
        starts.append((b, inside, inside))


def _end_cuts(
    ends: list[tuple[int, float, float]], groups: list[tuple[int, int, bool]], track: _Track, per_end: int
) -> None:
    """Stage of :func:`terminal_cuts`: the candidate ends before the track's own, from the
    last slow-down ``groups`` inwards, appended to ``ends``."""
    for a, _b, pause in groups[::-1]:
        f = (track.total - float(track.arc[a])) / track.total
        if f >= MAX_APPROACH or len(ends) > per_end:
            break
        outside = track.boxes.tail_outside(a)
        if not (pause or outside):
            continue
        if f >= MAX_CUT and not (len(ends) == 1 and outside and track.one_movement(slice(a, None))):
            break
        inside = 0.0 if outside else f
        ends.append((a, inside, inside))
