"""Pre-processing (paper IV-A): origin choice, normalisation, degenerate input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from robochat.gestures import GESTURES, GestureDatabase, ICPConfig, Observation, Recognizer
from robochat.gestures.prepare.preprocess import GestureInputError, prepare, prepare_or_raise, prepare_windows
from robochat.gestures.training import train_database

from ._helpers import gesture_observation, move


@pytest.fixture(scope="module")
def sim_db() -> GestureDatabase:
    """Trained here on clean simulated drawings, not the shipped database (a retrain of that
    must not flip these tests)."""
    from robochat.gestures.sim.simulate import simulate

    rng = np.random.default_rng(700)
    data = {g: [simulate(g, rng, clean=True).observation for _ in range(3)] for g in GESTURES}
    return train_database(data, per_gesture=2)


def test_origin_is_the_still_marker_whatever_its_id() -> None:
    obs = gesture_observation("square")
    swapped = obs.points.copy()
    swapped[:, 1] = 1 - swapped[:, 1]  # the drawing card becomes marker 0
    a = prepare(obs)
    b = prepare(Observation(points=swapped))
    assert a and b
    assert a.origin == 0 and b.origin == 1
    np.testing.assert_allclose(a.points, b.points, atol=1e-9)


def test_normalised_cloud_is_centred_unit_and_in_unit_time() -> None:
    p = prepare(gesture_observation("triangle", size=37.0, duration=9.0), points=32)
    assert p
    assert p.points.shape == (32, 3)
    np.testing.assert_allclose(p.points[:, :2].mean(axis=0), 0.0, atol=1e-9)
    assert p.points[0, 2] == 0.0 and p.points[-1, 2] == pytest.approx(1.0)
    assert np.all(np.diff(p.points[:, 2]) >= 0)
    assert p.duration == pytest.approx(9.0)


def test_drift_of_both_cards_cancels() -> None:
    obs = gesture_observation("two")
    p = obs.points.copy()
    drift = np.column_stack([p[:, 0] * 30.0, p[:, 0] * -12.0])  # the camera drifts
    p[:, 2:] += drift
    a, b = prepare(obs), prepare(Observation(points=p))
    assert a and b
    np.testing.assert_allclose(a.points, b.points, atol=1e-6)


def _one_marker() -> Observation:
    t = np.linspace(0, 1, 20)
    return Observation(points=np.column_stack([t, np.zeros(20), np.cos(t * 6), np.sin(t * 6)]))


def _with(points: np.ndarray) -> Observation:
    return Observation(points=points)


def _line() -> Observation:
    return gesture_observation("square", size=100.0).__class__.from_tracks(
        {
            0: np.column_stack([np.linspace(0, 1, 30), np.zeros(30), np.zeros(30)]),
            1: np.column_stack([np.linspace(0, 1, 30), np.linspace(0, 300, 30), np.linspace(0, 300, 30)]),
        }
    )


def _nan() -> Observation:
    p = gesture_observation("square").points.copy()
    p[5, 2] = np.nan
    return Observation(points=p)


def _repeated_time() -> Observation:
    p = gesture_observation("square").points.copy()
    p[:, 0] = np.round(p[:, 0], 1)  # many samples share a timestamp
    return Observation(points=p)


def _still() -> Observation:
    t = np.linspace(0, 1, 30)
    z = np.zeros(30)
    return Observation.from_tracks({0: np.column_stack([t, z, z]), 1: np.column_stack([t, z + 5, z + 5])})


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda: Observation(points=np.zeros((0, 4))), "empty"),
        (_one_marker, "one marker"),
        (_nan, "nan"),
        (_repeated_time, "repeated timestamps"),
        (_line, "line"),
        (_still, "does not move"),
        (lambda: gesture_observation("square", points=3), "too few"),
    ],
)
def test_degenerate_input_is_a_clear_rejection(make, words: str) -> None:
    obs = make()
    got = prepare(obs)
    assert not got
    assert words in got.reason.lower()
    with pytest.raises(GestureInputError, match=f"(?i){words}"):
        prepare_or_raise(obs)
    assert not prepare_windows(obs)


def test_time_going_backwards_is_rejected() -> None:
    p = gesture_observation("square").points.copy()
    rows = np.flatnonzero(p[:, 1] == 1)
    p[[rows[10], rows[12]]] = p[[rows[12], rows[10]]]  # out of order in the file
    got = prepare(Observation(points=p))
    assert not got
    assert "backwards" in got.reason


@pytest.mark.slow
def test_a_million_points_are_decimated_and_still_recognised() -> None:
    obs = gesture_observation("hourglass", points=500_000, duration=4.0)
    p = prepare(obs)
    assert p
    assert p.points.shape == (32, 3)
    db = train_database({g: [gesture_observation(g)] for g in GESTURES}, threshold=1.0)
    assert Recognizer(db).recognize(obs).best == "hourglass"


@pytest.mark.slow
@given(angle=st.floats(0, 360), scale=st.floats(0.2, 5.0), dx=st.floats(-2000, 2000), dt=st.floats(-1e4, 1e4))
def test_normalised_cloud_ignores_camera_motion_and_time_shift(
    angle: float, scale: float, dx: float, dt: float
) -> None:
    obs = gesture_observation("half_arrow")
    opts = ICPConfig().prepare_options()
    a = prepare(obs, opts)
    b = prepare(move(obs, angle_deg=angle, scale=scale, dx=dx, dy=-dx / 2, dt=dt), opts)
    assert a and b
    np.testing.assert_allclose(a.points, b.points, atol=1e-5)
    assert b.duration == pytest.approx(a.duration, abs=1e-6)


def _held_square(lead_out: bool) -> Observation:
    """A square drawn at constant speed with 0.3 s holds at both ends (the paper asks divers
    to pause at vertices); with ``lead_out`` the card then moves on at drawing speed until
    the track ends (it leaves the view)."""
    v = np.array([(0, 1), (1, 1), (1, 0), (0, 0), (0, 1)], dtype=float) * 200.0
    if lead_out:
        v = np.vstack([v, v[-1] + (120.0, 80.0)])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(v, axis=0).T))])
    speed = 400.0  # px/s
    t_move = s / speed
    t = np.arange(0.0, 0.3 + t_move[4] + 0.3 + (t_move[-1] - t_move[4] if lead_out else 0.0), 1 / 30)
    u = np.clip(t - 0.3, 0.0, None) * speed
    after = s[4] + (t - 0.6 - t_move[4]) * speed  # the lead-out, after the final hold
    u = np.where(t < 0.3 + t_move[4], np.minimum(u, s[4]), np.where(t < 0.6 + t_move[4], s[4], after))
    x, y = np.interp(u, s, v[:, 0]), np.interp(u, s, v[:, 1])
    free = np.column_stack([t, 320.0 + x, 400.0 - y])
    org = np.column_stack([t, np.full(len(t), 100.0), np.full(len(t), 100.0)])
    return Observation.from_tracks({0: org, 1: free})


def test_a_track_that_ends_moving_pays_for_keeping_that_end() -> None:
    # Past IV-C: a track ending at rest (the last vertex's pause) keeps its end for free;
    # one that ends while the card moves on (a lead-out) pays when a window keeps that end,
    # and the window that ends at the pause before it is free.
    still = prepare_windows(_held_square(False))
    moving = prepare_windows(_held_square(True))
    assert still and moving
    assert still[0].trim_cost == 0.0
    assert moving[0].trim_cost > 0.5
    n = moving[0].raw_count
    cut = [w for w in moving if w.window[1] < n - 1]
    assert cut and min(w.trim_cost for w in cut) == 0.0


def _timed(
    pieces: list[tuple[str, list[tuple[float, float]], float]], fps: float = 30.0, keep: np.ndarray | None = None
) -> Observation:
    """An observation from moves (min-jerk, through the given points) and holds, in pixels
    (y up); ``keep`` drops the free card's frames where False (lost by the detector)."""
    from robochat.gestures.sim.motion import Timeline

    tl = Timeline()
    for kind, pts, seconds in pieces:
        p = np.asarray(pts, dtype=float)
        if kind == "move":
            tl.move(p, seconds)
        else:
            tl.hold(p[0], seconds)
    t = np.arange(int(tl.t * fps) + 1) / fps
    xy = tl.sample(t)
    sel = np.ones(len(t), bool) if keep is None else keep[: len(t)]
    free = np.column_stack([t[sel], 320.0 + xy[sel, 0], 240.0 - xy[sel, 1]])
    org = np.column_stack([t, np.full(len(t), 100.0), np.full(len(t), 100.0)])
    return Observation.from_tracks({0: org, 1: free})


def test_pauses_are_found_alike_at_any_frame_rate_and_across_lost_frames() -> None:
    # A half arrow paused briefly at its vertices, between an approach and a lead-out. The
    # windows start and end at the same instants whether the camera runs at 30 or 60 fps, and
    # frames lost in the middle of the fast shaft (motion blur) are not a pause.
    pieces = [
        ("move", [(-150, -150), (0, 0)], 0.4),
        ("hold", [(0, 0)], 0.12),
        ("move", [(0, 0), (200, 0)], 0.5),
        ("hold", [(200, 0)], 0.12),
        ("move", [(200, 0), (144, 56)], 0.3),
        ("hold", [(144, 56)], 0.12),
        ("move", [(144, 56), (300, 200)], 0.4),
    ]

    def bounds(obs: Observation) -> np.ndarray:
        wins = prepare_windows(obs)
        assert wins
        t = np.unique(obs.points[obs.points[:, 1] == 1, 0])
        return np.array(sorted((float(t[w.window[0]]), float(t[w.window[1]])) for w in wins))

    def alike(a: np.ndarray, b: np.ndarray) -> bool:  # the same windows, ends within 50 ms
        return a.shape == b.shape and bool(np.all(np.abs(a - b) <= 0.05))

    at30 = bounds(_timed(pieces, fps=30.0))
    assert len(at30) > 1
    assert alike(at30, bounds(_timed(pieces, fps=60.0)))
    keep = np.ones(200, bool)
    keep[17:21] = False  # 0.57-0.7 s: the middle of the shaft
    assert alike(at30, bounds(_timed(pieces, fps=30.0, keep=keep)))


def test_a_long_approach_from_outside_is_cut_when_it_is_one_movement(sim_db: GestureDatabase) -> None:
    # A half arrow (arc 280 px) after a 310 px approach from outside: the approach is 53 %
    # of the arc, more than MAX_CUT, but it is one movement into the first vertex's pause.
    half = [
        ("move", [(0, 0), (200, 0)], 0.5),
        ("hold", [(200, 0)], 0.3),
        ("move", [(200, 0), (144, 56)], 0.3),
        ("hold", [(144, 56)], 0.4),
    ]
    one = [("move", [(-220, -220), (0, 0)], 0.5), ("hold", [(0, 0)], 0.3)] + half
    wins = prepare_windows(_timed(one))
    assert wins
    start = int(0.55 * 30)  # into the pause at the first vertex
    assert any(w.window[0] >= start for w in wins)
    got = Recognizer(sim_db).recognize(_timed(one))
    assert got.gesture == "half_arrow", got.reason
    # The same approach in two movements (a stop on the way) is not one; past MAX_CUT it stays.
    two = [
        ("move", [(-220, -220), (-110, -110)], 0.3),
        ("hold", [(-110, -110)], 0.3),
        ("move", [(-110, -110), (0, 0)], 0.3),
        ("hold", [(0, 0)], 0.3),
    ] + half
    wins2 = prepare_windows(_timed(two))
    assert wins2
    assert all(w.window[0] < int(0.9 * 30) for w in wins2)


@pytest.mark.slow
@given(
    st.lists(
        st.tuples(st.floats(0.0, 360.0), st.floats(80.0, 200.0), st.floats(0.7, 1.3), st.floats(0.0, 0.3)),
        min_size=1,
        max_size=5,
    )
)
def test_each_stop_and_go_segment_is_one_movement(segments: list[tuple[float, float, float, float]]) -> None:
    # A path drawn segment by segment, each a human reach (minimum jerk: from rest to rest)
    # at speeds within 30 % of each other, with or without a pause between: one movement per
    # segment, whatever the directions, lengths and pauses. (At 30 fps a stop between two
    # reaches of under about 0.2 s each falls between frames: hypothesis found 2 x 0.16 s.)
    from robochat.gestures.prepare.cuts import STROKE_SPAN, card_speed, count_strokes, moving_speed

    pieces: list[tuple[str, list[tuple[float, float]], float]] = [("hold", [(0.0, 0.0)], 0.2)]
    p = np.zeros(2)
    for angle, length, pace, pause in segments:
        q = p + length * np.array([np.cos(np.radians(angle)), np.sin(np.radians(angle))])
        pieces.append(("move", [tuple(p), tuple(q)], length / (250.0 * pace)))  # >= 0.25 s
        pieces.append(("hold", [tuple(q)], pause))
        p = q
    pieces.append(("hold", [tuple(p)], 0.2))
    obs = _timed(pieces)
    pts = obs.points[obs.points[:, 1] == 1]
    rel = np.column_stack([pts[:, 0], pts[:, 2], -pts[:, 3]])
    v = card_speed(rel, STROKE_SPAN)
    assert count_strokes(v, moving_speed(v)) == len(segments)


Reach = tuple[tuple[float, float], tuple[float, float], float, float]


def _swept(moves: list[Reach], fps: float = 30.0) -> Observation:
    """An observation from overlapping reaches (start, end, t0, seconds; pixels, y up): each
    minimum-jerk reach starts before the last one ends, so the card slows at a corner but does
    not stop there (a diver who never pauses). 0.3 s of rest before and after."""
    t_end = max(t0 + d for _a, _b, t0, d in moves) + 0.3
    t = np.arange(0.0, t_end + 0.3, 1 / fps)
    xy = np.tile(np.asarray(moves[0][0], dtype=float), (len(t), 1))
    for a, b, t0, d in moves:
        u = np.clip((t - 0.3 - t0) / d, 0.0, 1.0)
        xy += np.outer(10 * u**3 - 15 * u**4 + 6 * u**5, np.subtract(b, a))
    free = np.column_stack([t, 320.0 + xy[:, 0], 240.0 - xy[:, 1]])
    org = np.column_stack([t, np.full(len(t), 100.0), np.full(len(t), 100.0)])
    return Observation.from_tracks({0: org, 1: free})


def test_an_approach_the_card_sweeps_through_is_cut_at_the_low_point(sim_db: GestureDatabase) -> None:
    # A half arrow after an approach from outside, drawn without a stop anywhere: the card
    # only slows where the approach turns into the shaft. That low point is a candidate start,
    # since what it drops reaches outside the drawing; the corners inside the drawing, which
    # the card sweeps through in the same way, are never cut.
    from robochat.gestures.prepare.cuts import pause_runs

    shaft = [((0, 0), (200, 0), 0.45, 0.5), ((200, 0), (144, 56), 0.85, 0.35)]
    obs = _swept([((-200, -150), (0, 0), 0.0, 0.55), *shaft])
    wins = prepare_windows(obs)
    assert wins
    pts = obs.points[obs.points[:, 1] == 1]
    rel = np.column_stack([pts[:, 0], pts[:, 2], -pts[:, 3]])
    assert not [r for r in pause_runs(rel) if 0 < r[0] and r[1] < len(rel) - 1]  # no stop inside
    vertex = int(round((0.3 + 0.5) * 30))  # where the approach meets the shaft, give or take
    assert any(abs(w.window[0] - vertex) <= 3 and w.trim_cost == 0.0 for w in wins)
    got = Recognizer(sim_db).recognize(obs)
    assert got.gesture == "half_arrow", got.reason
    # Without the approach nothing reaches outside: no window drops a corner of the drawing.
    alone = prepare_windows(_swept(shaft))
    assert alone and all(w.window[0] == 0 for w in alone)


@pytest.mark.slow
@given(st.lists(st.floats(0.0, 3.0, allow_nan=False), min_size=0, max_size=60), st.floats(0.1, 3.0))
def test_stroke_dips_are_the_low_points_between_movements(speeds: list[float], moving: float) -> None:
    # One low point per boundary between two movements, each under STROKE_LOW x the moving
    # speed and the slowest sample of its fall, in track order: as many as count_strokes
    # counts movements, less the first.
    from robochat.gestures.prepare.cuts import STROKE_HIGH, STROKE_LOW, count_strokes, stroke_dips

    v = np.array(speeds)
    dips = stroke_dips(v, moving)
    assert len(dips) == max(count_strokes(v, moving) - 1, 0)
    assert dips == sorted(set(dips))
    for d in dips:
        assert v[d] < STROKE_LOW * moving
        left = d
        while left > 0 and v[left - 1] <= STROKE_HIGH * moving:
            left -= 1
        right = d
        while right < len(v) - 1 and v[right + 1] <= STROKE_HIGH * moving:
            right += 1
        assert v[d] == v[left : right + 1].min()


def test_a_slow_down_split_into_several_pauses_is_one_candidate(shipped_database: GestureDatabase) -> None:
    # The shipped references: a database of clean drawings takes this barb for a five.
    # A half arrow, then a short lead-out whose card drifts to a halt in small nudges: each
    # nudge splits the stop into another pause, but none is a movement. The stops of that one
    # slow-down are one candidate end, so the pause at the last vertex is still a candidate.
    nudges: list[tuple[str, list[tuple[float, float]], float]] = []
    p = np.array([264.0, 100.0])
    for _ in range(4):
        q = p + (6.0, 1.5)
        nudges += [("move", [tuple(p), tuple(q)], 0.25), ("hold", [tuple(q)], 0.15)]
        p = q
    pieces = [
        ("hold", [(0, 0)], 0.3),
        ("move", [(0, 0), (200, 0)], 0.5),
        ("hold", [(200, 0)], 0.3),
        ("move", [(200, 0), (144, 56)], 0.3),
        ("hold", [(144, 56)], 0.3),
        ("move", [(144, 56), (264, 100)], 0.35),
        *nudges,
    ]
    obs = _timed(pieces)
    wins = prepare_windows(obs)
    assert wins
    last_vertex = int((0.3 + 0.5 + 0.3 + 0.3) * 30)  # the pause at the barb's end begins
    assert any(abs(w.window[1] - last_vertex) <= 3 for w in wins)
    got = Recognizer(shipped_database).recognize(obs)
    assert got.gesture == "half_arrow", got.reason
