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
from functools import cached_property

import numpy as np

from robochat.gestures.matching import _vertex_kernel

__all__ = [
    "MAX_LEAD",
    "MAX_MERGE",
    "MIN_TURN",
    "MIN_TURN_PAUSED",
    "VertexChain",
    "align",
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

    @cached_property
    def plain(self) -> _Plain:
        """The chain as plain float lists, for the alignment's loops (computed once)."""
        return _Plain.of(self)

    def flipped(self, *, mirror: bool, reverse: bool) -> VertexChain:
        """The chain drawn mirrored (turns change sign) and/or backwards (order reversed, and
        turns change sign)."""
        pts, lengths, turns = self.points, self.lengths, self.turns
        if reverse:
            pts, lengths, turns = pts[::-1], lengths[::-1], -turns[::-1]
        if mirror:
            pts, turns = pts * np.array([1.0, -1.0]), -turns
        return VertexChain(pts, lengths, turns, self.closure)


@dataclass(frozen=True, eq=False)
class _Plain:
    """A chain per vertex, as lists: ``cum`` the length share before it, ``turn`` its signed
    turn (0 at the ends), ``skip`` the running sum of |turn|, ``run`` the length before it (in
    the chain's units) and ``x``, ``y`` its position."""

    cum: list[float]
    turn: list[float]
    skip: list[float]
    run: list[float]
    x: list[float]
    y: list[float]

    @classmethod
    def of(cls, c: VertexChain) -> _Plain:
        turn = np.concatenate([[0.0], c.turns, [0.0]])
        seg = np.hypot(*np.diff(c.points, axis=0).T)
        return cls(
            np.concatenate([[0.0], np.cumsum(c.lengths)]).tolist(),
            turn.tolist(),
            np.cumsum(np.abs(turn)).tolist(),
            np.concatenate([[0.0], np.cumsum(seg)]).tolist(),
            c.points[:, 0].tolist(),
            c.points[:, 1].tolist(),
        )

    @cached_property
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``cum``, ``turn`` and ``skip`` as arrays (the compiled alignment's arguments)."""
        return np.array(self.cum), np.array(self.turn), np.array(self.skip)

    def closure(self, i0: int, i1: int) -> float:
        """The closure of vertices ``i0``..``i1``: end-to-start distance over their length."""
        length = self.run[i1] - self.run[i0]
        return math.hypot(self.x[i1] - self.x[i0], self.y[i1] - self.y[i0]) / length if length > 0 else 0.0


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


def chain_distance(a: VertexChain, b: VertexChain) -> float:
    """How unlike two vertex chains are (0: the same polygon up to similarity; capped at
    :data:`CAP`): the cheapest alignment of their vertices (module docstring, stage 6). The
    alignment's loops run compiled once :mod:`robochat.gestures.matching.jit` has built them."""
    pa, pb = a.plain, b.plain
    na, nb = len(pa.cum), len(pb.cum)
    kernel = _vertex_kernel.ready()
    if kernel is not None:
        cost, start = np.full(na * nb, math.inf), np.zeros(na * nb, dtype=np.int64)
        kernel(pa.arrays[0], pa.arrays[1], pa.arrays[2], pb.arrays[0], pb.arrays[1], pb.arrays[2], cost, start)
        cost_l, start_l = cost.tolist(), start.tolist()
    else:
        cost_l, start_l = [math.inf] * (na * nb), [0] * (na * nb)
        align(pa.cum, pa.turn, pa.skip, pb.cum, pb.turn, pb.skip, cost_l, start_l)
    best = CAP
    for i in range(na):
        if 1.0 - pa.cum[i] > MAX_LEAD:
            continue
        for j in range(nb):
            c = cost_l[i * nb + j]
            if c >= best or 1.0 - pb.cum[j] > MAX_LEAD:
                continue
            i0, j0 = divmod(start_l[i * nb + j], nb)
            close = abs(pa.closure(i0, i) - pb.closure(j0, j))
            best = min(best, c + W_LEAD * (2.0 - pa.cum[i] - pb.cum[j]) + W_CLOSURE * close)
    return float(best)


def align(cum_a, turn_a, skip_a, cum_b, turn_b, skip_b, cost, start):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN201
    """Fill the alignment's tables (flat, row i of chain a, column j of chain b): ``cost`` the
    cheapest path ending with vertices (i, j) matched, ``start`` where it began (i0 * nb + j0,
    after a dropped lead-in). Per vertex: ``cum_*`` the length share before it, ``turn_*`` its
    signed turn (0 at the ends), ``skip_*`` the running sum of |turn|. Lists in Python, arrays
    when compiled (:mod:`robochat.gestures.matching._vertex_kernel`): one body for both."""
    na, nb = len(cum_a), len(cum_b)
    for i in range(na):
        if cum_a[i] <= MAX_LEAD:
            cost[i * nb], start[i * nb] = W_LEAD * cum_a[i], i * nb
    for j in range(1, nb):
        if cum_b[j] <= MAX_LEAD:
            cost[j], start[j] = W_LEAD * cum_b[j], j
    for i in range(1, na):
        for j in range(1, nb):
            best, came = math.inf, 0
            for di in range(1, min(MAX_MERGE, i) + 1):
                la = cum_a[i] - cum_a[i - di]
                sa = skip_a[i - 1] - skip_a[i - di]  # the turns of the vertices merged away
                for dj in range(1, min(MAX_MERGE, j) + 1):
                    prev = cost[(i - di) * nb + j - dj]
                    if prev == math.inf:
                        continue
                    v = prev + W_LENGTH * abs(la - (cum_b[j] - cum_b[j - dj]))
                    v += W_SKIP * (sa + skip_b[j - 1] - skip_b[j - dj])
                    if v < best:
                        best, came = v, (i - di) * nb + j - dj
            if best < math.inf:
                if 0 < i < na - 1 and 0 < j < nb - 1:
                    d = abs(turn_a[i] - turn_b[j]) % (2 * math.pi)
                    best += W_TURN * min(d, 2 * math.pi - d)
                cost[i * nb + j], start[i * nb + j] = best, start[came]
