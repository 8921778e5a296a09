"""A gesture's vertices and the distance between two vertex chains (the paper's future work).

The paper (section VI) proposes to "cluster the data clouds and extract vertices", so that
gestures performed at very different rhythms still pair up. ICP compares clouds: a half arrow
with a long barb and a two drawn small can be close as clouds while their vertex structures
(one sharp turn against four right angles) are not. This module gives that structure:

1. :func:`resample`: the path at equal arc-length steps (rhythm and frame rate drop out);
2. :func:`turning`: the signed turn at each point, over chords of a fixed share of the length;
3. :func:`dwell`: how long the hand stayed near each point (a pause marks a vertex);
4. :func:`pick_vertices`: the corners, peaks of the turn above :data:`MIN_TURN`, or above
   :data:`MIN_TURN_PAUSED` where the hand paused; the two ends are always vertices;
5. :func:`vertex_chain`: the polygon through them, as shares of length, signed turns and closure;
6. :func:`chain_distance`: a dynamic-programming alignment of two chains that may merge up to
   :data:`MAX_MERGE` segments of either (a skipped pause, a rounded corner that was not seen,
   a wobble taken for a corner), drop a short lead-in or lead-out (up to :data:`MAX_LEAD` of the
   length), and compares turning angles, relative lengths and closure.

Everything is numpy on small arrays or plain loops over a handful of vertices; nothing raises
on a degenerate path (too few points, zero length): it becomes a two-vertex chain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "MAX_LEAD",
    "MAX_MERGE",
    "MIN_TURN",
    "MIN_TURN_PAUSED",
    "VertexChain",
    "chain_distance",
    "dwell",
    "extract",
    "pick_vertices",
    "resample",
    "turning",
    "vertex_chain",
]

#: Points of the arc-length resampling, and the chord of the turn measure in points.
SAMPLES = 48
CHORD = 3
#: A corner turns at least this much (radians), or this much where the hand paused.
MIN_TURN = math.radians(40.0)
MIN_TURN_PAUSED = math.radians(22.0)
#: A pause: the hand stays at least this many times the median time per step.
PAUSE_RATIO = 2.5
#: Vertices kept at most (the strongest corners, the ends always).
MAX_VERTICES = 10
#: Segments one aligned step may merge, and the largest share of the length a lead-in or
#: lead-out may drop.
MAX_MERGE = 3
MAX_LEAD = 0.4
#: Weights of the distance: per radian of turn mismatch, per radian of a skipped corner, per
#: share of length mismatch, per share of length dropped as lead, per unit of closure mismatch.
W_TURN = 1.0
W_SKIP = 0.6
W_LENGTH = 2.0
W_LEAD = 1.5
W_CLOSURE = 1.0
#: The distance is capped here (a chain that cannot align at all).
CAP = 4.0


@dataclass(frozen=True, eq=False)
class VertexChain:
    """A gesture as a polygon through its vertices.

    ``points`` (K, 2), K >= 2: the vertices in drawing order; ``lengths`` (K-1,): each segment's
    share of the chain's length (sum 1; all 0 for a zero-length path); ``turns`` (K-2,): the
    signed turn at each interior vertex, radians in (-pi, pi], counter-clockwise positive;
    ``closure``: the distance from the last vertex to the first over the chain's length.
    """

    points: np.ndarray
    lengths: np.ndarray
    turns: np.ndarray
    closure: float

    def flipped(self, *, mirror: bool, reverse: bool) -> VertexChain:
        """The chain drawn mirrored (turns change sign) and/or backwards (order reversed, and
        turns change sign)."""
        pts, lengths, turns = self.points, self.lengths, self.turns
        if reverse:
            pts, lengths, turns = pts[::-1], lengths[::-1], -turns[::-1]
        if mirror:
            pts, turns = pts * np.array([1.0, -1.0]), -turns
        return VertexChain(pts, lengths, turns, self.closure)


def resample(xy: np.ndarray, seconds: np.ndarray | None = None, n: int = SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """Shape (P, 2) (and times (P,)) -> (n, 2), (n,): points at equal arc-length steps, with
    the time at each interpolated along the path (zeros without ``seconds``). A path of zero
    length gives ``n`` copies of its first point."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    t = np.zeros(len(xy)) if seconds is None else np.asarray(seconds, dtype=float).reshape(-1)
    if len(xy) == 0:
        return np.zeros((n, 2)), np.zeros(n)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    if not math.isfinite(s[-1]) or s[-1] <= 0:
        return np.repeat(xy[:1], n, axis=0), np.full(n, t[0] if len(t) else 0.0)
    u = np.linspace(0.0, s[-1], n)
    out = np.column_stack([np.interp(u, s, xy[:, 0]), np.interp(u, s, xy[:, 1])])
    return out, np.interp(u, s, t) if len(t) == len(xy) else np.zeros(n)


def turning(xy: np.ndarray, chord: int = CHORD) -> np.ndarray:
    """Shape (n, 2) -> (n,): the signed angle from the chord arriving at each point (from
    ``chord`` points back) to the chord leaving it (``chord`` points on); 0 within ``chord`` of
    the ends and where a chord has no length."""
    n = len(xy)
    out = np.zeros(n)
    if n < 2 * chord + 1:
        return out
    a = xy[chord:-chord] - xy[: -2 * chord]
    b = xy[2 * chord :] - xy[chord:-chord]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = (a * b).sum(axis=1)
    ok = (np.hypot(*a.T) > 0) & (np.hypot(*b.T) > 0)
    out[chord:-chord] = np.where(ok, np.arctan2(cross, dot), 0.0)
    return out


def dwell(seconds: np.ndarray) -> np.ndarray:
    """Shape (n,) -> (n,): time spent around each resampled point over the median time per
    step (1: the hand moved steadily; large: it paused there); ones without usable times."""
    t = np.asarray(seconds, dtype=float)
    n = len(t)
    if n < 3:
        return np.ones(n)
    step = np.diff(t)
    med = float(np.median(step))
    if not math.isfinite(med) or med <= 0:
        return np.ones(n)
    around = np.concatenate([[step[0]], 0.5 * (step[:-1] + step[1:]), [step[-1]]])
    return around / med


def pick_vertices(turn: np.ndarray, pause: np.ndarray, chord: int = CHORD) -> np.ndarray:
    """Shapes (n,), (n,) -> (K,): indices of the vertices, in order: both ends, and every point
    whose turn is the largest within ``chord`` points and at least :data:`MIN_TURN` (or
    :data:`MIN_TURN_PAUSED` where ``pause`` is at least :data:`PAUSE_RATIO`); at most
    :data:`MAX_VERTICES` (the strongest corners)."""
    n = len(turn)
    if n < 2:
        return np.zeros(min(n, 1), dtype=int)
    mag = np.abs(turn)
    window = np.lib.stride_tricks.sliding_window_view
    # A pause shows as a jump of time between neighbouring resampled points: it counts for
    # the points next to it too.
    paused = window(np.concatenate([[0.0], pause, [0.0]]), 3).max(axis=1) >= PAUSE_RATIO
    limit = np.where(paused, MIN_TURN_PAUSED, MIN_TURN)
    around = window(np.concatenate([np.zeros(chord), mag, np.zeros(chord)]), 2 * chord + 1).max(axis=1)
    inner = np.flatnonzero((mag >= limit) & (mag >= around))
    peaks: list[int] = []
    for i in inner[(inner > 0) & (inner < n - 1)].tolist():
        if not (peaks and i - peaks[-1] <= chord):  # a plateau: its first point
            peaks.append(i)
    if len(peaks) > MAX_VERTICES - 2:
        peaks = sorted(sorted(peaks, key=lambda i: -mag[i])[: MAX_VERTICES - 2])
    return np.array([0, *peaks, n - 1], dtype=int)


def vertex_chain(points: np.ndarray) -> VertexChain:
    """Shape (K, 2), K >= 1 -> the chain through those vertices (one vertex is doubled)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        pts = np.repeat(pts[:1] if len(pts) else np.zeros((1, 2)), 2, axis=0)
    seg = np.diff(pts, axis=0)
    lengths = np.hypot(*seg.T)
    total = float(lengths.sum())
    share = lengths / total if total > 0 else np.zeros_like(lengths)
    a, b = seg[:-1], seg[1:]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    turns = np.arctan2(cross, (a * b).sum(axis=1)) if len(a) else np.zeros(0)
    closure = float(np.hypot(*(pts[-1] - pts[0]))) / total if total > 0 else 0.0
    return VertexChain(pts, share, turns, closure)


def extract(xy: np.ndarray, seconds: np.ndarray | None = None) -> VertexChain:
    """Shape (P, 2) (and times (P,) for pauses) -> the gesture's :class:`VertexChain`
    (stages 1-5 of the module docstring)."""
    path, t = resample(xy, seconds)
    pause = dwell(t) if seconds is not None else np.ones(len(path))
    idx = pick_vertices(turning(path), pause)
    return vertex_chain(path[idx])


def _angle(a: float, b: float) -> float:
    """The absolute difference of two angles (radians), in [0, pi]."""
    d = abs(a - b) % (2 * math.pi)
    return min(d, 2 * math.pi - d)


def chain_distance(a: VertexChain, b: VertexChain) -> float:
    """How unlike two vertex chains are (0: the same polygon up to similarity; capped at
    :data:`CAP`): the cheapest alignment of their vertices (module docstring, stage 6)."""
    ca, cb = np.concatenate([[0.0], np.cumsum(a.lengths)]), np.concatenate([[0.0], np.cumsum(b.lengths)])
    na, nb = len(ca), len(cb)
    ta, tb = np.abs(np.concatenate([[0.0], a.turns, [0.0]])), np.abs(np.concatenate([[0.0], b.turns, [0.0]]))
    cost = _align(ca.tolist(), cb.tolist(), a.turns.tolist(), b.turns.tolist(), ta.tolist(), tb.tolist())
    best = CAP
    for i in range(na):
        for j in range(nb):
            c, (i0, j0) = cost.get((i, j), (math.inf, (0, 0)))
            tail = (1.0 - ca[i]) + (1.0 - cb[j])
            if c >= best or 1.0 - ca[i] > MAX_LEAD or 1.0 - cb[j] > MAX_LEAD:
                continue
            close = abs(_span_closure(a, i0, i) - _span_closure(b, j0, j))
            best = min(best, c + W_LEAD * tail + W_CLOSURE * close)
    return float(best)


def _span_closure(c: VertexChain, i0: int, i1: int) -> float:
    """The closure of the chain's vertices ``i0``..``i1``."""
    length = float(np.hypot(*np.diff(c.points[i0 : i1 + 1], axis=0).T).sum())
    return float(np.hypot(*(c.points[i1] - c.points[i0]))) / length if length > 0 else 0.0


def _align(ca: list[float], cb: list[float], turn_a: list[float], turn_b: list[float], ta: list[float],
           tb: list[float]) -> dict[tuple[int, int], tuple[float, tuple[int, int]]]:  # fmt: skip
    """The alignment's table: for each pair of matched vertices (i, j), the cheapest cost of
    a path ending there and where that path started. ``ca``, ``cb``: cumulative length shares
    at the vertices; ``turn_*``: signed interior turns; ``t*``: |turn| per vertex (0 at ends)."""
    na, nb = len(ca), len(cb)
    table: dict[tuple[int, int], tuple[float, tuple[int, int]]] = {}
    for i in range(na):
        if ca[i] <= MAX_LEAD:
            table[(i, 0)] = (W_LEAD * ca[i], (i, 0))
    for j in range(1, nb):
        if cb[j] <= MAX_LEAD:
            table[(0, j)] = (W_LEAD * cb[j], (0, j))
    for i in range(1, na):
        for j in range(1, nb):
            best, start = math.inf, (0, 0)
            for di in range(1, min(MAX_MERGE, i) + 1):
                skip_a = sum(ta[i - di + 1 : i])
                for dj in range(1, min(MAX_MERGE, j) + 1):
                    prev = table.get((i - di, j - dj))
                    if prev is None:
                        continue
                    step = W_LENGTH * abs((ca[i] - ca[i - di]) - (cb[j] - cb[j - dj]))
                    step += W_SKIP * (skip_a + sum(tb[j - dj + 1 : j]))
                    if 0 < i < na - 1 and 0 < j < nb - 1:
                        step += W_TURN * _angle(turn_a[i - 1], turn_b[j - 1])
                    if prev[0] + step < best:
                        best, start = prev[0] + step, prev[1]
            if best < math.inf:
                table[(i, j)] = (best, start)
    return table
