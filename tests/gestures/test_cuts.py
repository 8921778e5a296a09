"""Terminal cuts (past IV-C): what robochat.gestures.prepare.cuts promises, on known tracks and as
properties over random ones (random walks with pauses, all points equal, a few points,
repeated timestamps, dropped points on the edge of the kept box or at the 15 % limit).

No copy of the module's code: each quantity is checked against its definition written
another way (a scalar interpolation, a quantile, sets of indices, the distance to a box by
clipping), or by what the cuts must satisfy.
"""

from __future__ import annotations

import bisect
import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from robochat.gestures.prepare import cuts
from robochat.gestures.prepare.cuts import (
    CUTS_PER_END,
    MAX_APPROACH,
    MAX_CUT,
    PAUSE_RATIO,
    PAUSE_SPAN,
    REST_SPAN,
    SLOWDOWN_ARC,
    STROKE_HIGH,
    STROKE_LOW,
    STROKE_SPAN,
    UNREST_COST,
    count_strokes,
)
from robochat.gestures.prepare.prepared import MIN_POINTS

FPS = 30.0


def outside_by_definition(dropped: np.ndarray, kept: np.ndarray) -> bool:
    """Does any dropped point lie farther from the kept points' bounding box than 15 % of its
    diagonal? The distance to the box, by clipping each point into it."""
    lo, hi = kept.min(axis=0), kept.max(axis=0)
    diag = float(np.hypot(*(hi - lo)))
    if diag <= 0 or len(dropped) == 0:
        return False
    d = dropped - np.clip(dropped, lo, hi)
    return float(np.hypot(d[:, 0], d[:, 1]).max()) > 0.15 * diag


def _position(t: list[float], v: list[float], tau: float) -> float:
    """v at the instant tau, linear between the two samples around it, clamped to the track."""
    if tau <= t[0]:
        return v[0]
    if tau >= t[-1]:
        return v[-1]
    k = bisect.bisect_right(t, tau) - 1
    return v[k] + (tau - t[k]) / (t[k + 1] - t[k]) * (v[k + 1] - v[k])


def _track(seed: int, moves: int, hold: int, dt0: float, repeat: float, scale: float) -> np.ndarray:
    """A random walk (M, 3) t, x, y: moves of a few samples each with holds (pauses) between,
    irregular time steps, some of them zero when ``repeat`` > 0."""
    rng = np.random.default_rng(seed)
    xy = [np.zeros(2)]
    for _ in range(moves):
        step = rng.normal(size=2) * scale
        for _ in range(int(rng.integers(1, 8))):
            xy.append(xy[-1] + step * rng.uniform(0.5, 1.5))
        for _ in range(int(rng.integers(0, hold + 1))):
            xy.append(xy[-1] + rng.normal(size=2) * scale * 0.01)
    p = np.array(xy)
    dt = dt0 * rng.uniform(0.5, 1.5, len(p))
    dt[rng.random(len(p)) < repeat] = 0.0
    t = np.cumsum(dt)
    return np.column_stack([t, p])


def _tracks(repeat: list[float]) -> st.SearchStrategy[np.ndarray]:
    return st.builds(
        _track,
        seed=st.integers(0, 2**32 - 1),
        moves=st.integers(1, 9),
        hold=st.integers(0, 12),
        dt0=st.sampled_from([0.01, 1 / 30, 0.05]),
        repeat=st.sampled_from(repeat),
        scale=st.sampled_from([1e-3, 1.0, 40.0, 1e6]),
    )


tracks = _tracks([0.0, 0.0, 0.2])
strict_tracks = _tracks([0.0])  # time strictly increasing


def _drawn(path: list[tuple[float, float]], speed: float, pause: float, approach: bool) -> np.ndarray:
    """A track (M, 3) at FPS along ``path`` at constant ``speed`` (units/s), still for
    ``pause`` seconds at every vertex (its ends included)."""
    rows: list[tuple[float, float, float]] = []
    t = 0.0
    for k, (a, b) in enumerate(itertools.pairwise(np.asarray(path, float))):
        hold = pause if (k > 0 or not approach) else 0.0
        for _ in range(int(round(hold * FPS))):
            rows.append((t, *a))
            t += 1 / FPS
        steps = max(1, int(round(np.hypot(*(b - a)) / speed * FPS)))
        for i in range(steps):
            rows.append((t, *(a + (b - a) * i / steps)))
            t += 1 / FPS
    for _ in range(int(round(pause * FPS)) + 1):
        rows.append((t, *path[-1]))
        t += 1 / FPS
    return np.array(rows)


SQUARE = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0)]


# --- card_speed, moving_speed


@given(strict_tracks, st.sampled_from([PAUSE_SPAN, STROKE_SPAN, 0.0, 1.0]))
def test_card_speed_is_the_displacement_over_the_span_either_side(rel: np.ndarray, span: float) -> None:
    t, x, y = (rel[:, k].tolist() for k in range(3))
    got = cuts.card_speed(rel, span)
    size = float(np.abs(rel[:, 1:]).max()) + 1e-300
    for i, ti in enumerate(t):
        t0, t1 = max(ti - span, t[0]), min(ti + span, t[-1])
        dx = _position(t, x, t1) - _position(t, x, t0)
        dy = _position(t, y, t1) - _position(t, y, t0)
        want = math.hypot(dx, dy) / max(t1 - t0, 1e-9)
        assert got[i] == pytest.approx(want, rel=1e-7, abs=1e-9 * size / max(t1 - t0, 1e-9))


@given(tracks, st.sampled_from([PAUSE_SPAN, STROKE_SPAN, 1.0]))
def test_card_speed_is_finite_and_scales_with_the_drawing(rel: np.ndarray, span: float) -> None:
    v = cuts.card_speed(rel, span)
    assert v.shape == (len(rel),) and np.isfinite(v).all() and (v >= 0).all()
    bigger = rel.copy()
    bigger[:, 1:] *= 4.0  # a power of two: every step exact
    np.testing.assert_array_equal(cuts.card_speed(bigger, span), 4.0 * v)


def test_card_speed_of_a_steady_card_is_its_speed_at_any_frame_rate() -> None:
    for fps in (15.0, 30.0, 60.0):
        t = np.arange(60) / fps
        rel = np.column_stack([t, 3.0 * t, -4.0 * t])  # 5 units/s
        np.testing.assert_allclose(cuts.card_speed(rel, PAUSE_SPAN), 5.0, rtol=1e-9)
        still = np.column_stack([t, np.full(60, 2.0), np.full(60, 7.0)])
        assert (cuts.card_speed(still, PAUSE_SPAN) == 0.0).all()


@given(st.lists(st.floats(0.0, 1e6), min_size=1, max_size=60))
def test_moving_speed_is_the_lower_75th_percentile(speeds: list[float]) -> None:
    v = np.array(speeds)
    assert cuts.moving_speed(v) == float(np.quantile(v, 0.75, method="lower"))
    assert cuts.moving_speed(np.arange(100.0)) == 74.0


# --- pauses and strokes


@given(tracks)
def test_pause_runs_are_the_maximal_runs_of_slow_samples(rel: np.ndarray) -> None:
    # Index 0 counts as slow (a track starts at rest, as the paper asks); any other index i
    # is slow when the speed there is under PAUSE_RATIO x the moving speed of samples 1...
    speed = cuts.card_speed(rel, PAUSE_SPAN)
    moving = cuts.moving_speed(speed[1:])
    runs = cuts.pause_runs(rel)
    if moving <= 0:
        assert runs == []
        return
    slow = {0} | {i for i in range(1, len(rel)) if speed[i] < PAUSE_RATIO * moving}
    covered = [i for a, b in runs for i in range(a, b + 1)]
    assert sorted(covered) == covered and set(covered) == slow and len(covered) == len(slow)
    for a, b in runs:  # maximal: the samples either side are not slow
        assert a - 1 not in slow and b + 1 not in slow


def _dips_by_gaps(speed: np.ndarray, moving: float) -> list[int]:
    """Between each two movements (maximal runs of samples above STROKE_HIGH x moving) whose
    gap falls below STROKE_LOW x moving: the slowest sample of the gap (the first of equals)."""
    if moving <= 0:
        return []
    high = [i for i, v in enumerate(speed.tolist()) if v > STROKE_HIGH * moving]
    out = []
    for i, j in itertools.pairwise(high):
        if j > i + 1 and speed[i + 1 : j].min() < STROKE_LOW * moving:
            out.append(i + 1 + int(np.argmin(speed[i + 1 : j])))
    return out


@given(tracks, st.floats(0.01, 3.0))
def test_stroke_dips_are_the_slowest_samples_between_movements(rel: np.ndarray, moving: float) -> None:
    v = cuts.card_speed(rel, STROKE_SPAN)
    level = moving * cuts.moving_speed(v)
    dips = cuts.stroke_dips(v, level)
    assert dips == _dips_by_gaps(v, level)
    assert len(dips) == max(count_strokes(v, level) - 1, 0)


def test_stroke_dips_of_known_speeds() -> None:
    # Movements (speed 1) with a stop between, a slow-down into the band (no dip), a dip to
    # 0.2 and a last slow run that no movement follows.
    v = np.array([1, 1, 0.3, 0.1, 0.3, 1, 1, 0.6, 1, 0.4, 0.2, 0.4, 1, 0.1, 0.0])
    assert cuts.stroke_dips(v, 1.0) == [3, 10]
    assert count_strokes(v, 1.0) == 3
    assert cuts.stroke_dips(v, 0.0) == [] and cuts.stroke_dips(np.empty(0), 1.0) == []


@given(tracks)
def test_a_movement_or_some_way_separates_every_two_candidate_cuts(rel: np.ndarray) -> None:
    # Two candidate starts (or ends) with neither a movement nor SLOWDOWN_ARC of the way
    # between them would be one slow-down cut twice, and would use up the candidates before
    # the vertex the gesture starts from.
    starts, ends = cuts.terminal_cuts(rel, 5)
    speed = cuts.card_speed(rel, STROKE_SPAN)
    fast = speed > STROKE_HIGH * cuts.moving_speed(speed)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(rel[:, 1:3], axis=0).T))])
    total = arc[-1] if arc[-1] > 0 else 1.0
    for got in (sorted(i for i, _s, _c in starts[1:]), sorted(i for i, _s, _c in ends[1:])):
        for i, j in itertools.pairwise(got):
            assert fast[i:j].any() or arc[j] - arc[i] >= SLOWDOWN_ARC * total * (1 - 1e-12)


def test_a_pause_is_the_card_under_pause_ratio_of_its_moving_speed() -> None:
    # At 30 fps, speed 1 but for a stretch at 0.9 x PAUSE_RATIO and one at 1.1 x PAUSE_RATIO:
    # the first is a pause, the second is not.
    v = np.ones(90)
    v[20:35] = PAUSE_RATIO * 0.9
    v[55:70] = PAUSE_RATIO * 1.1
    rel = np.column_stack([np.arange(91) / 30.0, np.concatenate([[0.0], np.cumsum(v / 30.0)]), np.zeros(91)])
    inner = [r for r in cuts.pause_runs(rel) if r[0] > 0]
    assert len(inner) == 1 and 20 <= inner[0][0] <= inner[0][1] <= 35


# --- unrest


def test_unrest_of_a_track_at_rest_moving_throughout_or_rushing_in() -> None:
    rest = _drawn(SQUARE, speed=2.0, pause=0.3, approach=False)
    assert cuts.unrest(rest, np.hypot(*np.diff(rest[:, 1:3], axis=0).T)) == (0.0, 0.0)
    t = np.arange(60) / FPS
    line = np.column_stack([t, 2.0 * t, np.zeros(60)])
    seg = np.hypot(*np.diff(line[:, 1:3], axis=0).T)
    # At its moving speed at both ends: REST_RATIO + 0.5 of the way to the full cost.
    assert cuts.unrest(line, seg) == pytest.approx((0.5 * UNREST_COST, 0.5 * UNREST_COST))
    rush = line.copy()  # the first REST_SPAN three times as fast: the full cost there
    k = int(REST_SPAN * FPS) + 1
    rush[:k, 1] = rush[k, 1] - 3.0 * 2.0 * (t[k] - t[:k])
    seg = np.hypot(*np.diff(rush[:, 1:3], axis=0).T)
    assert cuts.unrest(rush, seg) == pytest.approx((UNREST_COST, 0.5 * UNREST_COST))
    still = np.column_stack([t, np.ones(60), np.ones(60)])
    assert cuts.unrest(still, np.zeros(59)) == (0.0, 0.0)


@given(strict_tracks)
def test_unrest_is_nothing_where_the_card_rests_and_at_most_the_full_cost(rel: np.ndarray) -> None:
    seg = np.hypot(*np.diff(rel[:, 1:3], axis=0).T)
    first, last = cuts.unrest(rel, seg)
    assert 0.0 <= first <= UNREST_COST and 0.0 <= last <= UNREST_COST
    # Still for longer than REST_SPAN before and after: at rest at both ends.
    t0, t1 = rel[0, 0], rel[-1, 0]
    before = np.column_stack([t0 - np.arange(5, 0, -1) / FPS, np.tile(rel[0, 1:], (5, 1))])
    after = np.column_stack([t1 + np.arange(1, 6) / FPS, np.tile(rel[-1, 1:], (5, 1))])
    rested = np.vstack([before, rel, after])
    assert cuts.unrest(rested, np.hypot(*np.diff(rested[:, 1:3], axis=0).T)) == (0.0, 0.0)


# --- terminal_cuts


def _check_cuts(rel: np.ndarray, per_end: int) -> None:
    """What every candidate cut of ``rel`` must satisfy."""
    starts, ends = cuts.terminal_cuts(rel, per_end)
    m = len(rel)
    xy = rel[:, 1:3]
    seg = np.hypot(*np.diff(xy, axis=0).T)
    if m < 3 * MIN_POINTS:
        assert starts == [(0, 0.0, 0.0)] and ends == [(m - 1, 0.0, 0.0)]
        return
    first, last = cuts.unrest(rel, seg)
    assert starts[0] == (0, 0.0, first) and ends[0] == (m - 1, 0.0, last)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    total = arc[-1] if arc[-1] > 0 else 1.0
    runs = cuts.pause_runs(rel)
    speed = cuts.card_speed(rel, STROKE_SPAN)
    dips = set(cuts.stroke_dips(speed, cuts.moving_speed(speed)))
    for cut, end in ((starts, "start"), (ends, "end")):
        assert len(cut) <= per_end + 1
        idx = [i for i, _s, _c in cut[1:]]
        assert idx == (sorted(set(idx)) if end == "start" else sorted(set(idx), reverse=True))
        for i, share, cost in cut[1:]:
            assert 0 < i < m - 1 and share == cost
            dropped, kept = (xy[:i], xy[i:]) if end == "start" else (xy[i + 1 :], xy[: i + 1])
            f = arc[i] / total if end == "start" else (total - arc[i]) / total
            assert f < MAX_APPROACH * (1 + 1e-12)
            # A cut is at a pause's edge or a low point (of a slow-down with a pause, when it
            # drops part of the drawing).
            assert i in ({b for _a, b in runs} if end == "start" else {a for a, _b in runs}) | dips
            if outside_by_definition(dropped, kept):
                assert share == 0.0
            else:
                assert share == pytest.approx(f) and share < MAX_CUT


@given(tracks, st.sampled_from([None, 0, 1, 2, 5]))
def test_every_candidate_cut_drops_what_it_says(rel: np.ndarray, per_end: int | None) -> None:
    _check_cuts(rel, CUTS_PER_END if per_end is None else per_end)
    if per_end is not None:  # more candidates per end only add to the list
        few, more = cuts.terminal_cuts(rel, per_end), cuts.terminal_cuts(rel, per_end + 1)
        assert more[0][: len(few[0])] == few[0] and more[1][: len(few[1])] == few[1]


def test_degenerate_tracks() -> None:
    still = np.column_stack([np.arange(40) / 30.0, np.full(40, 3.0), np.full(40, -2.0)])
    frozen = still.copy()
    frozen[:, 0] = 1.0  # every timestamp the same
    line = still.copy()
    line[:, 1] = np.arange(40.0)
    for rel in (still, frozen, line, still[:2], still[:1], line[: 3 * MIN_POINTS]):
        _check_cuts(rel, CUTS_PER_END)
        assert np.isfinite(cuts.card_speed(rel, PAUSE_SPAN)).all()
    for rel in (still, frozen):  # nothing moves: no pause, no cut, no cost
        assert cuts.pause_runs(rel) == [] and cuts.terminal_cuts(rel) == ([(0, 0.0, 0.0)], [(39, 0.0, 0.0)])
    starts, ends = cuts.terminal_cuts(line)  # moving all the way: no cut, and both ends pay
    assert starts == [(0, 0.0, pytest.approx(0.5 * UNREST_COST))] and ends == [
        (39, 0.0, pytest.approx(0.5 * UNREST_COST))
    ]


def test_a_square_approached_from_outside_is_cut_at_its_first_vertex() -> None:
    # The card comes in from far to the left in one movement, then draws a square with a pause
    # at each vertex, and stays at the last one.
    path = [(-4.0, 0.5), *SQUARE]
    rel = _drawn(path, speed=2.0, pause=0.3, approach=True)
    arrive = int(round(np.hypot(4.0, 0.5) / 2.0 * FPS))  # the index at the first vertex
    starts, ends = cuts.terminal_cuts(rel)
    first = starts[1]
    assert arrive <= first[0] <= arrive + int(0.3 * FPS) and first[1:] == (0.0, 0.0)
    assert np.allclose(rel[first[0], 1:], SQUARE[0])
    assert starts[0][2] > 0.0  # the track starts moving: its own start pays
    assert ends[0] == (len(rel) - 1, 0.0, 0.0)  # ends at rest
    drawn = _drawn(SQUARE, speed=2.0, pause=0.3, approach=False)
    assert cuts.terminal_cuts(drawn)[0][0] == (0, 0.0, 0.0)


# --- reaches_outside


def _cloud(seed: int, n: int, kind: str) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if kind == "equal":
        return np.full((n, 2), rng.normal())
    if kind == "grid":  # few distinct values: points on the box's edges
        return rng.integers(-2, 3, size=(n, 2)).astype(float)
    if kind == "tiny":  # near the subnormal range
        return rng.normal(size=(n, 2)) * 1e-303
    return rng.normal(size=(n, 2)) * 10.0 ** rng.integers(-6, 7)


clouds = st.builds(
    _cloud,
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 12),
    kind=st.sampled_from(["equal", "grid", "tiny", "normal"]),
)


@given(clouds, clouds, st.floats(-1.0, 1.0))
def test_reaches_outside_is_the_distance_to_the_kept_box(dropped: np.ndarray, kept: np.ndarray, shift: float) -> None:
    assert cuts.reaches_outside(dropped, kept) == outside_by_definition(dropped, kept)
    moved = dropped + shift * np.ptp(kept, axis=0)
    assert cuts.reaches_outside(moved, kept) == outside_by_definition(moved, kept)


@given(
    clouds,
    st.floats(0.0, 0.5 * np.pi),
    st.sampled_from([0.15, np.nextafter(0.15, 0.0), np.nextafter(0.15, 1.0), 0.15 * (1 + 1e-12), 0.15 * (1 - 1e-12)]),
)
def test_reaches_outside_at_the_limit(kept: np.ndarray, angle: float, reach: float) -> None:
    # A dropped point about 15 % of the kept box's diagonal out from a side or from a corner.
    lo, hi = kept.min(axis=0), kept.max(axis=0)
    diag = float(np.hypot(*(hi - lo)))
    side = np.array([hi[0] + reach * diag, (lo[1] + hi[1]) / 2])
    corner = hi + reach * diag * np.array([np.cos(angle), np.sin(angle)])
    for point in (side, corner):
        dropped = np.vstack([(lo + hi) / 2, point])
        assert cuts.reaches_outside(dropped, kept) == outside_by_definition(dropped, kept)


def _every_cut_agrees(xy: np.ndarray) -> None:
    boxes = cuts._Boxes(xy)
    for i in range(1, len(xy)):
        assert boxes.head_outside(i) == outside_by_definition(xy[:i], xy[i:]) == cuts.reaches_outside(xy[:i], xy[i:])
        assert boxes.tail_outside(i - 1) == outside_by_definition(xy[i:], xy[:i])


@given(clouds, clouds)
def test_every_cut_of_a_track_reaches_outside_by_the_definition(a: np.ndarray, b: np.ndarray) -> None:
    _every_cut_agrees(np.vstack([a, b]))


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("where", ["dropped", "kept"])
def test_reaches_outside_of_non_finite_points_by_the_definition(bad: float, where: str) -> None:
    dropped = np.array([[3.0, 0.5], [0.5, 0.5]])
    kept = np.array([[0.0, 0.0], [1.0, 1.0], [0.5, 0.2]])
    (dropped if where == "dropped" else kept)[0, 1] = bad
    assert cuts.reaches_outside(dropped, kept) == outside_by_definition(dropped, kept)
    _every_cut_agrees(np.vstack([dropped, kept]))


def test_cuts_of_another_dtype_reach_outside_by_the_definition() -> None:
    xy = np.array([[9, 9], [0, 0], [4, 3], [1, 2], [2, 1], [5, 5]])
    for arr in (xy, xy.astype(np.float32)):
        _every_cut_agrees(arr)


def test_reaches_outside_of_known_points() -> None:
    kept = np.array([[0, 0], [4, 3]])  # diagonal 5: the limit is 0.75 outside the box
    assert not cuts.reaches_outside(np.empty((0, 2)), kept.astype(float))
    assert cuts.reaches_outside(np.array([[9, 9]]), kept)
    assert cuts.reaches_outside(np.array([[2.0, 3.8]]), kept.astype(float))
    assert not cuts.reaches_outside(np.array([[2.0, 3.7], [-0.7, 1.0], [4.5, -0.5]]), kept.astype(float))
    with pytest.raises(ValueError):
        cuts.reaches_outside(np.ones((1, 2)), np.empty((0, 2)))
