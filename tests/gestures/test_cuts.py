"""Terminal cuts (past IV-C): the fast paths of robochat.gestures.prepare.cuts against plain references.

The references below compute each quantity the direct way (a pass over the points, one
interpolation per coordinate and instant); the module must give the same results to the bit,
whatever the track: random walks with pauses, all points equal, a few points, repeated
timestamps, dropped points on the edge of the kept box or at the 15 % limit.
"""

from __future__ import annotations

import itertools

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
    REST_RATIO,
    REST_SPAN,
    SLOWDOWN_ARC,
    STROKE_HIGH,
    STROKE_LOW,
    STROKE_SPAN,
    UNREST_COST,
    count_strokes,
)
from robochat.gestures.prepare.prepared import MIN_POINTS

# The reference of reaches_outside is the module's own pass over the points.
ref_reaches_outside = cuts._reaches_outside_points


def ref_moving_speed(speed: np.ndarray) -> float:
    q = int(0.75 * (len(speed) - 1))
    return float(np.partition(speed, q)[q])


def ref_card_speed(rel: np.ndarray, span: float) -> np.ndarray:
    t = rel[:, 0]
    t0 = np.maximum(t - span, t[0])
    t1 = np.minimum(t + span, t[-1])
    dx = np.interp(t1, t, rel[:, 1]) - np.interp(t0, t, rel[:, 1])
    dy = np.interp(t1, t, rel[:, 2]) - np.interp(t0, t, rel[:, 2])
    return np.hypot(dx, dy) / np.maximum(t1 - t0, 1e-9)


def ref_pause_runs(rel: np.ndarray) -> list[tuple[int, int]]:
    speed = ref_card_speed(rel, PAUSE_SPAN)[1:]
    moving = ref_moving_speed(speed)
    if moving <= 0:
        return []
    slow = [True] + [bool(v < 0.15 * moving) for v in speed]
    runs, start = [], None
    for i, s in enumerate([*slow, False]):
        if s and start is None:
            start = i
        elif not s and start is not None:
            runs.append((start, i - 1))
            start = None
    return runs


def ref_unrest(rel: np.ndarray, seg: np.ndarray) -> tuple[float, float]:
    t, xy = rel[:, 0], rel[:, 1:3]
    moving = ref_moving_speed(seg / np.maximum(np.diff(t), 1e-9))
    if moving <= 0:
        return 0.0, 0.0
    k0 = min(int(np.searchsorted(t, t[0] + REST_SPAN)), len(t) - 1)
    k1 = max(int(np.searchsorted(t, t[-1] - REST_SPAN)), 0)
    v0 = float(np.hypot(*(xy[k0] - xy[0]))) / max(float(t[k0] - t[0]), 1e-9)
    v1 = float(np.hypot(*(xy[-1] - xy[k1]))) / max(float(t[-1] - t[k1]), 1e-9)
    c0 = UNREST_COST * min(max(v0 / moving - REST_RATIO, 0.0), 1.0)
    c1 = UNREST_COST * min(max(v1 / moving - REST_RATIO, 0.0), 1.0)
    return c0, c1


def ref_stroke_dips(speed: np.ndarray, moving: float) -> list[int]:
    """Sample by sample: after a movement (above STROKE_HIGH x moving), the slowest sample of
    the fall below STROKE_LOW x moving, once the next movement begins."""
    out: list[int] = []
    state, low = 0, -1
    for i, v in enumerate(speed.tolist()):
        if moving <= 0:
            break
        if v > STROKE_HIGH * moving:
            if state == -1:
                out.append(low)
            state = 1
        elif v < STROKE_LOW * moving and state != 0:
            if state == 1:
                state, low = -1, i
            elif v < speed[low]:
                low = i
    return out


def ref_terminal_cuts(
    rel: np.ndarray, per_end: int | None = None
) -> tuple[list[tuple[int, float, float]], list[tuple[int, float, float]]]:
    per_end = CUTS_PER_END if per_end is None else per_end
    m = len(rel)
    if m < 3 * MIN_POINTS:
        return [(0, 0.0, 0.0)], [(m - 1, 0.0, 0.0)]
    xy = rel[:, 1:3]
    seg = np.hypot(*np.diff(xy, axis=0).T)
    first, last = ref_unrest(rel, seg)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    total = arc[-1] if arc[-1] > 0 else 1.0
    runs = ref_pause_runs(rel)
    speed = ref_card_speed(rel, STROKE_SPAN)
    moving = ref_moving_speed(speed)
    marks = [(a, b, True) for a, b in runs if a > 0 and b < m - 1]
    for d in ref_stroke_dips(speed, moving):
        if 0 < d < m - 1 and not any(a <= d <= b for a, b in runs):
            marks.append((d, d, False))
    marks.sort()
    groups: list[tuple[int, int, bool]] = []  # marks with no movement between them, merged
    for a, b, pause in marks:
        still = not any(v > STROKE_HIGH * moving for v in speed[groups[-1][1] + 1 : a]) if groups else False
        if still and arc[a] - arc[groups[-1][1]] < SLOWDOWN_ARC * total:
            groups[-1] = (groups[-1][0], b, groups[-1][2] or pause)
        else:
            groups.append((a, b, pause))

    def one_movement(part: slice) -> bool:
        return count_strokes(speed[part], moving) <= 1

    out = []
    for end, cuts_at in (("start", groups), ("end", groups[::-1])):
        got = [(0, 0.0, first)] if end == "start" else [(m - 1, 0.0, last)]
        for a, b, pause in cuts_at:
            i = b if end == "start" else a
            f = float(arc[b] / total) if end == "start" else float((total - arc[a]) / total)
            if f >= MAX_APPROACH or len(got) > per_end:
                break
            head, tail = (xy[:b], xy[b:]) if end == "start" else (xy[a + 1 :], xy[: a + 1])
            outside = ref_reaches_outside(head, tail)
            if not (pause or outside):
                continue
            part = slice(0, b + 1) if end == "start" else slice(a, None)
            if f >= MAX_CUT and not (len(got) == 1 and outside and one_movement(part)):
                break
            got.append((i, 0.0 if outside else f, 0.0 if outside else f))
        out.append(got)
    return out[0], out[1]


def _same(a: object, b: object) -> None:
    """Equal to the bit (NaN equal to NaN, -0.0 not equal to 0.0)."""
    assert repr(a) == repr(b)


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


tracks = st.builds(
    _track,
    seed=st.integers(0, 2**32 - 1),
    moves=st.integers(1, 9),
    hold=st.integers(0, 12),
    dt0=st.sampled_from([0.01, 1 / 30, 0.05]),
    repeat=st.sampled_from([0.0, 0.0, 0.2]),
    scale=st.sampled_from([1e-3, 1.0, 40.0, 1e6]),
)


@given(tracks, st.sampled_from([None, 0, 1, 2, 5]))
def test_terminal_cuts_equal_the_reference(rel: np.ndarray, per_end: int | None) -> None:
    _same(cuts.terminal_cuts(rel, per_end), ref_terminal_cuts(rel, per_end))


@given(tracks, st.floats(0.01, 3.0))
def test_stroke_dips_equal_the_reference(rel: np.ndarray, moving: float) -> None:
    v = ref_card_speed(rel, STROKE_SPAN)
    scale = ref_moving_speed(v)
    _same(cuts.stroke_dips(v, moving * scale), ref_stroke_dips(v, moving * scale))


@given(tracks)
def test_a_movement_or_some_way_separates_every_two_candidate_cuts(rel: np.ndarray) -> None:
    # Two candidate starts (or ends) with neither a movement nor SLOWDOWN_ARC of the way
    # between them would be one slow-down cut twice, and would use up the candidates before
    # the vertex the gesture starts from.
    starts, ends = cuts.terminal_cuts(rel, 5)
    speed = ref_card_speed(rel, STROKE_SPAN)
    fast = speed > STROKE_HIGH * ref_moving_speed(speed)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(rel[:, 1:3], axis=0).T))])
    total = arc[-1] if arc[-1] > 0 else 1.0
    for got in (sorted(i for i, _s, _c in starts[1:]), sorted(i for i, _s, _c in ends[1:])):
        for i, j in itertools.pairwise(got):
            assert fast[i:j].any() or arc[j] - arc[i] >= SLOWDOWN_ARC * total * (1 - 1e-12)


@pytest.mark.slow
@given(tracks, st.sampled_from([PAUSE_SPAN, STROKE_SPAN, 0.0, 1.0]))
def test_speeds_pauses_and_rest_equal_the_reference(rel: np.ndarray, span: float) -> None:
    _same(cuts.card_speed(rel, span).tolist(), ref_card_speed(rel, span).tolist())
    _same(cuts.pause_runs(rel), ref_pause_runs(rel))
    seg = np.hypot(*np.diff(rel[:, 1:3], axis=0).T)
    _same(cuts.unrest(rel, seg), ref_unrest(rel, seg))
    v = cuts.card_speed(rel, span)
    _same(cuts.moving_speed(v), ref_moving_speed(v))


def test_degenerate_tracks_equal_the_reference() -> None:
    still = np.column_stack([np.arange(40) / 30.0, np.full(40, 3.0), np.full(40, -2.0)])
    frozen = still.copy()
    frozen[:, 0] = 1.0  # every timestamp the same
    line = still.copy()
    line[:, 1] = np.arange(40.0)
    for rel in (still, frozen, line, still[:2], still[:1], line[: 3 * MIN_POINTS]):
        _same(cuts.terminal_cuts(rel), ref_terminal_cuts(rel))
        _same(cuts.card_speed(rel, PAUSE_SPAN).tolist(), ref_card_speed(rel, PAUSE_SPAN).tolist())
        if len(rel) > 1:
            _same(cuts.pause_runs(rel), ref_pause_runs(rel))
            seg = np.hypot(*np.diff(rel[:, 1:3], axis=0).T)
            _same(cuts.unrest(rel, seg), ref_unrest(rel, seg))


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
def test_reaches_outside_equals_the_reference(dropped: np.ndarray, kept: np.ndarray, shift: float) -> None:
    assert cuts.reaches_outside(dropped, kept) == ref_reaches_outside(dropped, kept)
    moved = dropped + shift * np.ptp(kept, axis=0)
    assert cuts.reaches_outside(moved, kept) == ref_reaches_outside(moved, kept)


@given(
    clouds,
    st.floats(0.0, 0.5 * np.pi),
    st.sampled_from([0.15, np.nextafter(0.15, 0.0), np.nextafter(0.15, 1.0), 0.15 * (1 + 1e-12), 0.15 * (1 - 1e-12)]),
)
def test_reaches_outside_at_the_limit_equals_the_reference(kept: np.ndarray, angle: float, reach: float) -> None:
    # A dropped point about 15 % of the kept box's diagonal out from a side or from a corner.
    lo, hi = kept.min(axis=0), kept.max(axis=0)
    diag = float(np.hypot(*(hi - lo)))
    side = np.array([hi[0] + reach * diag, (lo[1] + hi[1]) / 2])
    corner = hi + reach * diag * np.array([np.cos(angle), np.sin(angle)])
    for point in (side, corner):
        dropped = np.vstack([(lo + hi) / 2, point])
        assert cuts.reaches_outside(dropped, kept) == ref_reaches_outside(dropped, kept)


@given(clouds, clouds)
def test_every_cut_of_a_track_reaches_outside_as_the_reference(a: np.ndarray, b: np.ndarray) -> None:
    xy = np.vstack([a, b])
    boxes = cuts._Boxes(xy)
    for i in range(1, len(xy)):
        assert boxes.head_outside(i) == ref_reaches_outside(xy[:i], xy[i:])
        assert boxes.tail_outside(i - 1) == ref_reaches_outside(xy[i:], xy[:i])


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("where", ["dropped", "kept"])
def test_reaches_outside_of_non_finite_points_equals_the_reference(bad: float, where: str) -> None:
    dropped = np.array([[3.0, 0.5], [0.5, 0.5]])
    kept = np.array([[0.0, 0.0], [1.0, 1.0], [0.5, 0.2]])
    (dropped if where == "dropped" else kept)[0, 1] = bad
    assert cuts.reaches_outside(dropped, kept) == ref_reaches_outside(dropped, kept)
    xy = np.vstack([dropped, kept])
    boxes = cuts._Boxes(xy)
    for i in range(1, len(xy)):
        assert boxes.head_outside(i) == ref_reaches_outside(xy[:i], xy[i:])
        assert boxes.tail_outside(i - 1) == ref_reaches_outside(xy[i:], xy[:i])


def test_cuts_of_another_dtype_reach_outside_as_the_reference() -> None:
    xy = np.array([[9, 9], [0, 0], [4, 3], [1, 2], [2, 1], [5, 5]])
    for arr in (xy, xy.astype(np.float32)):
        boxes = cuts._Boxes(arr)
        for i in range(1, len(arr)):
            assert boxes.head_outside(i) == ref_reaches_outside(arr[:i], arr[i:])
            assert boxes.tail_outside(i - 1) == ref_reaches_outside(arr[i:], arr[:i])


def test_reaches_outside_of_nothing_dropped_and_of_integers() -> None:
    kept = np.array([[0, 0], [4, 3]])
    assert not cuts.reaches_outside(np.empty((0, 2)), kept.astype(float))
    assert cuts.reaches_outside(np.array([[9, 9]]), kept) == ref_reaches_outside(np.array([[9, 9]]), kept)
    with pytest.raises(ValueError):
        cuts.reaches_outside(np.ones((1, 2)), np.empty((0, 2)))


def test_a_pause_is_the_card_under_pause_ratio_of_its_moving_speed() -> None:
    # At 30 fps, speed 1 but for a stretch at 0.9 x PAUSE_RATIO and one at 1.1 x PAUSE_RATIO:
    # the first is a pause, the second is not.
    v = np.ones(90)
    v[20:35] = PAUSE_RATIO * 0.9
    v[55:70] = PAUSE_RATIO * 1.1
    rel = np.column_stack([np.arange(91) / 30.0, np.concatenate([[0.0], np.cumsum(v / 30.0)]), np.zeros(91)])
    inner = [r for r in cuts.pause_runs(rel) if r[0] > 0]
    assert len(inner) == 1 and 20 <= inner[0][0] <= inner[0][1] <= 35
