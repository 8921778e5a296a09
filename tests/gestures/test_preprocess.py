"""Pre-processing (paper IV-A): origin choice, normalisation, degenerate input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from robochat.gestures import GESTURES, ICPConfig, Observation, Recognizer, train_database
from robochat.gestures.preprocess import GestureInputError, prepare, prepare_or_raise, prepare_windows

from ._helpers import gesture_observation, move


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
        {0: np.column_stack([np.linspace(0, 1, 30), np.zeros(30), np.zeros(30)]),
         1: np.column_stack([np.linspace(0, 1, 30), np.linspace(0, 300, 30), np.linspace(0, 300, 30)])}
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


def test_a_million_points_are_decimated_and_still_recognised() -> None:
    obs = gesture_observation("hourglass", points=500_000, duration=4.0)
    p = prepare(obs)
    assert p
    assert p.points.shape == (32, 3)
    db = train_database({g: [gesture_observation(g)] for g in GESTURES}, threshold=1.0)
    assert Recognizer(db).recognize(obs).best == "hourglass"


@given(angle=st.floats(0, 360), scale=st.floats(0.2, 5.0), dx=st.floats(-2000, 2000), dt=st.floats(-1e4, 1e4))
def test_normalised_cloud_ignores_camera_motion_and_time_shift(
    angle: float, scale: float, dx: float, dt: float
) -> None:
    obs = gesture_observation("half_arrow")
    kw = ICPConfig().prepare_kwargs()
    a = prepare(obs, **kw)  # type: ignore[arg-type]
    b = prepare(move(obs, angle_deg=angle, scale=scale, dx=dx, dy=-dx / 2, dt=dt), **kw)  # type: ignore[arg-type]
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
