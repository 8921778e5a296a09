"""Decision step, variant admissibility and the default database (paper IV, IV-F)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from robochat.gestures import (
    GESTURES,
    GestureDatabase,
    ICPConfig,
    Observation,
    Recognition,
    Recognizer,
)
from robochat.gestures.prepare.preprocess import prepare
from robochat.gestures.sim import simulate
from robochat.gestures.training import train_database
from robochat.gestures.variants import variant

from ._helpers import gesture_observation, move, polyline_observation


@pytest.fixture(scope="module")
def clean_db() -> GestureDatabase:
    """One clean reference per gesture: the references are the observations themselves."""
    return train_database({g: [gesture_observation(g)] for g in GESTURES}, threshold=0.01)


@pytest.mark.slow
@given(
    gesture=st.sampled_from(GESTURES),
    angle=st.floats(0, 360),
    scale=st.floats(0.3, 3.0),
    dx=st.floats(-1000, 1000),
    dy=st.floats(-1000, 1000),
    dt=st.floats(-1000, 1000),
)
def test_a_reference_moved_rigidly_scaled_or_time_shifted_is_itself(
    clean_db: GestureDatabase, gesture: str, angle: float, scale: float, dx: float, dy: float, dt: float
) -> None:
    obs = move(gesture_observation(gesture), angle_deg=angle, scale=scale, dx=dx, dy=dy, dt=dt)
    got = Recognizer(clean_db).recognize(obs)
    assert got, got.reason
    assert got.gesture == gesture
    assert got.error < 1e-6
    assert got.runner_up != gesture and got.runner_up_error > got.error


@pytest.mark.slow
@pytest.mark.parametrize("method", ["fast", "paper"])
def test_both_methods_recognise_clean_references(method: str) -> None:
    cfg = ICPConfig(method=method)  # type: ignore[arg-type]
    db = train_database({g: [gesture_observation(g)] for g in GESTURES}, config=cfg, threshold=0.01)
    rec = Recognizer(db)
    for g in GESTURES:
        got = rec.recognize(move(gesture_observation(g), angle_deg=90.0, scale=0.5))
        assert got.best == g


def test_rejection_is_falsy_and_carries_reason_and_scores(clean_db: GestureDatabase) -> None:
    t = np.linspace(0, 2, 60)
    spiral = np.column_stack([t, 320 + 40 * t * np.cos(9 * t), 240 + 40 * t * np.sin(9 * t)])
    still = np.column_stack([t, np.full(60, 50.0), np.full(60, 50.0)])
    got = Recognizer(clean_db, threshold=1e-4).recognize(Observation.from_tracks({0: still, 1: spiral}))
    assert not got
    assert got.gesture is None and got.best in GESTURES
    assert "threshold" in got.reason
    assert set(got.scores) == set(GESTURES)
    assert got.runner_up in GESTURES and got.runner_up != got.best
    degenerate = Recognizer(clean_db).recognize(Observation(points=np.zeros((0, 4))))
    assert not degenerate and "empty" in degenerate.reason
    assert isinstance(degenerate, Recognition) and degenerate.to_json()["gesture"] is None


def test_hostile_input_is_rejected_not_raised(clean_db: GestureDatabase) -> None:
    rec = Recognizer(clean_db)
    bad = gesture_observation("square").points.copy()
    bad[3, 3] = np.inf
    for obs in (Observation(points=bad), Observation(points=np.ones((3, 4)))):
        got = rec.recognize(obs)
        assert not got and got.reason


def _simulated(gesture: str, seed: int, **kw: object) -> simulate.Drawing:
    return simulate.simulate(gesture, np.random.default_rng(seed), **kw)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def sim_db() -> GestureDatabase:
    """Trained here on clean simulated drawings (seeds the tests never draw; the half arrow in
    both hands), so that a retrain of the shipped database cannot flip these tests
    (test_shipped_database.py tests that one)."""
    hands = {"half_arrow": ("right", "left")}
    data = {
        g: [
            _simulated(g, 500 + s, clean=True, **({"handedness": hands[g][s % 2]} if g in hands else {})).observation
            for s in range(4)
        ]
        for g in GESTURES
    }
    return train_database(data, per_gesture=2)


def test_square_and_hourglass_are_told_apart_by_time(sim_db: GestureDatabase) -> None:
    rec = Recognizer(sim_db)
    for seed in range(6):
        for g in ("square", "hourglass"):
            got = rec.recognize(_simulated(g, seed, clean=True).observation)
            assert got.best == g, (seed, g, got.scores)


def test_two_and_five_are_not_merged(sim_db: GestureDatabase) -> None:
    db = sim_db
    for g in ("two", "five"):
        for ref in db.by_gesture(g):
            assert not any(variant(v).mirror for v in ref.variants)
        assert {d.variant for d in db.decisions if d.gesture == g} >= {"mirror", "rot180_mirror"}
    rec = Recognizer(db)
    for seed in range(6):
        for g in ("two", "five"):
            got = rec.recognize(_simulated(g, 100 + seed, clean=True).observation)
            assert got.best == g, (seed, g, got.scores)






def test_half_arrow_handedness_and_orientation(sim_db: GestureDatabase) -> None:
    rec = Recognizer(sim_db)
    assert "half_arrow" in sim_db.handed
    for seed in range(8):
        hand = "left" if seed % 2 else "right"
        d = _simulated("half_arrow", 200 + seed, clean=True, handedness=hand)
        got = rec.recognize(d.observation)
        assert got.best == "half_arrow"
        assert got.features is not None
        assert got.features.handedness == hand
        shaft = (d.rotation_deg + (180.0 if d.mirrored else 0.0)) % 360.0
        diff = (got.features.orientation - shaft + 180.0) % 360.0 - 180.0
        assert abs(diff) < 10.0


def test_features_size_in_card_units_and_duration(sim_db: GestureDatabase) -> None:
    rec = Recognizer(sim_db)
    d = _simulated("square", 7, clean=True, size_px=240.0)
    got = rec.recognize(d.observation)
    assert got.features is not None
    assert got.features.size_unit == "card"
    # The same drawing seen from twice as far: half the pixels, same size in cards.
    far = move(d.observation, scale=0.5)
    far_got = rec.recognize(far)
    assert far_got.features is not None
    assert far_got.features.size == pytest.approx(got.features.size, rel=0.02)
    assert got.features.duration == pytest.approx(d.duration_s, abs=0.5)
    no_side = rec.recognize(Observation(points=d.observation.points))
    assert no_side.features is not None and no_side.features.size_unit == "px"


def test_config_with_other_preprocessing_is_refused(clean_db: GestureDatabase) -> None:
    with pytest.raises(ValueError, match="pre-processing"):
        Recognizer(clean_db, ICPConfig(points=64))




def test_a_rival_that_drops_more_of_the_drawing_does_not_veto_the_match(sim_db: GestureDatabase) -> None:
    # Two windows of one observation: the whole hourglass, and its first strokes, a perfect
    # half arrow, that a cut inside the drawing left (trim cost c). The half arrow's error,
    # raised by the cut, is 1.4 x the hourglass's: a close runner-up, but it explains less
    # of the drawing, so the ratio test (max_ratio 0.5) must not reject the hourglass.
    from dataclasses import replace

    rec = Recognizer(sim_db, threshold=math.inf)
    opts = rec.config.prepare_options()
    hg = prepare(gesture_observation("hourglass"), opts)
    ha = prepare(gesture_observation("half_arrow"), opts)
    assert hg and ha
    e_h, e_a = rec.recognize_prepared(hg).error, rec.recognize_prepared(ha).error
    c = (1.4 * e_h / e_a - 1.0) / rec.config.trim_weight
    assert c > 0
    got = rec.recognize_prepared([hg, replace(ha, trim_cost=c)])
    assert got.gesture == "hourglass", got.reason
    assert got.runner_up == "half_arrow"
    assert got.runner_up_error == pytest.approx(1.4 * e_h, rel=1e-6)


def test_a_rival_that_keeps_less_of_the_drawing_does_not_veto_the_match(shipped_database: GestureDatabase) -> None:
    # A window inside the drawing (the last strokes of a two, cut where the card slowed, for
    # free) holds a half arrow whose error is close to the two's. It explains part of what the
    # two explains: no rival for the ratio test. A rival window as large as the two's is one.
    # (The database's ratio test, max_ratio 0.5; an acceptance model that takes every match
    # that passes it, so that the ratio test alone decides.)
    from dataclasses import replace

    from robochat.gestures.acceptance import AcceptanceModel, GestureModel

    # The shipped references, whose two and half arrow are close enough for this case.
    db = shipped_database
    take_all = GestureModel(("log_error",), (0.0,), (1.0,), (-1.0,), 0.0, -math.inf)
    rec = Recognizer(replace(db, acceptance=AcceptanceModel(dict.fromkeys(db.gestures, take_all))))
    opts = rec.config.prepare_options()
    two = prepare(gesture_observation("two"), opts)
    ha = prepare(polyline_observation([(0, 0), (1, 0), (0.76, 0.24)]), opts)
    assert two and ha
    e_two, e_ha = rec.recognize_prepared(two).error, rec.recognize_prepared(ha).error
    assert e_two < e_ha < 2 * e_two  # a close runner-up (max_ratio 0.5)
    whole = replace(two, window=(0, 79), trim_cost=0.0)
    for inner in ((40, 79), (0, 60), (20, 60)):
        got = rec.recognize_prepared([whole, replace(ha, window=inner, trim_cost=0.0)])
        assert got.gesture == "two", (inner, got.reason)
        assert got.runner_up == "half_arrow"
    same = rec.recognize_prepared([whole, replace(ha, window=(0, 79), trim_cost=0.0)])
    assert not same and "not clearly better than half_arrow" in same.reason






def test_a_vocabulary_of_swipes_accepts_lines(tiny_database: GestureDatabase) -> None:
    # A straight line is degenerate input for the six diver gestures, but a vocabulary with
    # swipes (3DTCGS) has them as gestures: training then accepts lines. Swipes differ by
    # direction only, so they need the orientation-sensitive settings (no PCA rotation,
    # small ICP rotation, the identity variant): then left, right and up are told apart.
    swipes = {
        "right": [(0, 0), (1, 0)],
        "left": [(1, 0), (0, 0)],
        "up": [(0, 0), (0, 1)],
        "corner": [(0, 0), (1, 0), (1, 1)],
    }
    rng = np.random.default_rng(0)

    def drawn(path: list[tuple[int, int]]) -> Observation:
        bent = np.asarray(path, float) + rng.normal(0, 0.01, (len(path), 2))
        return polyline_observation(bent)

    data = {g: [drawn(p) for _ in range(3)] for g, p in swipes.items()}
    db = train_database(data, config=ICPConfig.oriented(), variants=("identity",))
    assert db.config.min_aspect == 0.0
    rec = Recognizer(db)
    for g, p in swipes.items():
        got = rec.recognize(drawn(p))
        assert got.gesture == g, got.reason
    # The diver vocabulary still refuses a line.
    line = polyline_observation([(0, 0), (1, 0)])
    assert "line" in Recognizer(tiny_database).recognize(line).reason




