"""Decision step, variant admissibility and the default database (paper IV, IV-F)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from robochat._resources import shared_file
from robochat.gestures import (
    GESTURES,
    VARIANTS,
    GestureDatabase,
    ICPConfig,
    Observation,
    Recognition,
    Recognizer,
    default_database,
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


def test_square_and_hourglass_are_told_apart_by_time() -> None:
    rec = Recognizer(default_database())
    for seed in range(6):
        for g in ("square", "hourglass"):
            got = rec.recognize(_simulated(g, seed, clean=True).observation)
            assert got.best == g, (seed, g, got.scores)


def test_two_and_five_are_not_merged() -> None:
    db = default_database()
    for g in ("two", "five"):
        for ref in db.by_gesture(g):
            assert not any(variant(v).mirror for v in ref.variants)
        assert {d.variant for d in db.decisions if d.gesture == g} >= {"mirror", "rot180_mirror"}
    rec = Recognizer(db)
    for seed in range(6):
        for g in ("two", "five"):
            got = rec.recognize(_simulated(g, 100 + seed, clean=True).observation)
            assert got.best == g, (seed, g, got.scores)


def test_training_disables_the_variants_that_merge_two_and_five() -> None:
    data = {g: [_simulated(g, s, clean=True).observation for s in range(3)] for g in ("two", "five", "square")}
    # All eight variants as candidates: only the cross-check against the other gestures'
    # samples can find that a mirrored two is a five.
    db = train_database(data, learn_variants=False)
    for g, other in (("two", "five"), ("five", "two")):
        allowed = set(db.by_gesture(g)[0].variants)
        assert allowed and all(not variant(v).mirror for v in allowed)
        assert any(d.gesture == g and d.other == other and d.action == "disabled" for d in db.decisions)
    assert {v for v in VARIANTS if variant(v).mirror} <= set(db.by_gesture("square")[0].variants)
    assert "two" not in db.handed and "square" not in db.handed


def test_variants_are_learnt_from_how_the_samples_were_drawn() -> None:
    upright = {g: [gesture_observation(g)] for g in ("square", "two", "triangle")}
    db = train_database(upright)
    # One sample per gesture shows nothing: only the PCA sign ambiguity (rot180) is allowed.
    assert all(set(r.variants) == {"identity", "rot180"} for r in db.references)
    assert any(d.action == "unseen" and d.variant == "mirror" for d in db.decisions)
    mirrored = {"square": [_simulated("square", s, clean=True, mirror=s % 2 == 1).observation for s in range(4)]}
    mirrored["two"] = [gesture_observation("two")]
    db = train_database(mirrored)
    assert any(variant(v).mirror for v in db.by_gesture("square")[0].variants)


def test_half_arrow_handedness_and_orientation() -> None:
    rec = Recognizer(default_database())
    assert "half_arrow" in default_database().handed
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


def test_features_size_in_card_units_and_duration() -> None:
    rec = Recognizer(default_database())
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


def test_simulated_divers_are_recognised_by_the_default_database() -> None:
    rec = Recognizer(default_database(), threshold=math.inf)
    rng = np.random.default_rng(12345)
    hits = total = 0
    for _ in range(3):
        diver = simulate.SimulatedDiver.random(rng)
        for g in GESTURES:
            for _ in range(3):
                hits += rec.recognize(simulate.draw(g, rng, diver)).best == g
                total += 1
    # The full evaluation (benchmarks/gesture_accuracy.py) measures ~99 %; 54 samples here.
    assert hits / total >= 0.85


def test_default_database_loads_from_the_shared_folder() -> None:
    path = shared_file("gestures", "default_db.json")
    db = GestureDatabase.load(path)
    assert set(db.gestures) == set(GESTURES)
    assert db.config.method == "fast"
    assert 0 < db.threshold < 1


def test_config_with_other_preprocessing_is_refused(clean_db: GestureDatabase) -> None:
    with pytest.raises(ValueError, match="pre-processing"):
        Recognizer(clean_db, ICPConfig(points=64))


def test_non_gestures_lower_the_threshold_of_the_gesture_they_resemble() -> None:
    data: dict[str, list[Observation]] = {
        g: [_simulated(g, s, clean=True).observation for s in range(3)] for g in ("square", "half_arrow", "two")
    }
    # A "non-gesture" that looks like a half arrow: it lowers half_arrow's threshold only.
    data["_noise"] = [move(data["half_arrow"][1], angle_deg=30, scale=1.2)]
    db = train_database(data)
    assert "half_arrow" in db.thresholds
    assert db.threshold_for("half_arrow") < db.threshold_for("square") == db.threshold
    square = Recognizer(db).recognize(move(data["square"][0], angle_deg=50, scale=0.7))
    assert square.gesture == "square"


def test_a_rival_that_drops_more_of_the_drawing_does_not_veto_the_match() -> None:
    # Two windows of one observation: the whole hourglass, and its first strokes, a perfect
    # half arrow, that a cut inside the drawing left (trim cost c). The half arrow's error,
    # raised by the cut, is 1.4 x the hourglass's: a close runner-up, but it explains less
    # of the drawing, so the ratio test (max_ratio 0.5) must not reject the hourglass.
    from dataclasses import replace

    rec = Recognizer(default_database())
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


def test_a_rival_that_keeps_less_of_the_drawing_does_not_veto_the_match() -> None:
    # A window inside the drawing (the last strokes of a two, cut where the card slowed, for
    # free) holds a half arrow whose error is close to the two's. It explains part of what the
    # two explains: no rival for the ratio test. A rival window as large as the two's is one.
    # (The database's ratio test, max_ratio 0.5: the shipped model has none of its own.)
    from dataclasses import replace

    db = default_database()
    assert db.acceptance is not None
    rec = Recognizer(replace(db, acceptance=replace(db.acceptance, max_ratio=None)))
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


def _with_tail(obs: Observation, direction: tuple[float, float], length: float) -> Observation:
    """``obs`` whose free card (marker 1) moves on from its last position by ``length`` px in
    ``direction`` at 400 px/s: a lead-out too long for a trimming window to cut."""
    p = obs.points
    free, org = p[p[:, 1] == 1], p[p[:, 1] == 0]
    k = int(length / 400.0 * 30) + 1
    t = free[-1, 0] + np.arange(1, k + 1) / 30
    d = np.asarray(direction) / np.hypot(*direction)
    xy = free[-1, 2:4] + np.outer(np.arange(1, k + 1) * length / k, d)
    free2 = np.vstack([free[:, [0, 2, 3]], np.column_stack([t, xy])])
    org2 = np.vstack([org[:, [0, 2, 3]], np.column_stack([t, np.repeat(org[-1:, 2:4], k, axis=0)])])
    return Observation.from_tracks({0: org2, 1: free2})


def test_a_sample_unlike_its_gesture_never_becomes_a_reference() -> None:
    # k-medoids spends a second medoid on an outlier when there is one: a half arrow with a
    # lead-out longer than the arrow (no window can cut it) would become a reference that
    # matches everything. Training picks medoids among the samples that look like the path.
    data: dict[str, list[Observation]] = {
        g: [_simulated(g, s, clean=True).observation for s in range(4)] for g in ("half_arrow", "triangle")
    }
    data["half_arrow"].append(_with_tail(_simulated("half_arrow", 9, clean=True).observation, (0.3, 1.0), 400.0))
    db = train_database(data, per_gesture=2)
    sources = {r.source for r in db.references if r.gesture == "half_arrow"}
    assert len(sources) == 2
    assert "half_arrow/4" not in sources


def test_a_vocabulary_of_swipes_accepts_lines() -> None:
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
    assert "line" in Recognizer(default_database()).recognize(line).reason


def test_training_turns_orientation_sensitive_when_rotation_merges_two_gestures() -> None:
    # An L drawn eastwards and the same L turned a quarter are one shape in the
    # rotation-invariant frame: training notices (their references coincide) and trains in
    # the image frame, where they differ.
    rng = np.random.default_rng(1)

    def drawn(path: list[tuple[int, int]]) -> Observation:
        return polyline_observation(np.asarray(path, float) + rng.normal(0, 0.01, (len(path), 2)))

    paths = {
        "east": [(0, 0), (2, 0), (2, 1)],
        "north": [(0, 0), (0, 2), (-1, 2)],
        "zigzag": [(0, 0), (1, 1), (2, 0), (3, 1)],
    }
    db = train_database({g: [drawn(p) for _ in range(2)] for g, p in paths.items()})
    assert db.config.rotate is False
    assert set(db.meta["oriented"]["merged"]) == {"east", "north"}  # type: ignore[index]
    rec = Recognizer(db)
    assert [rec.recognize(drawn(p)).gesture for p in paths.values()] == list(paths)
    # The diver vocabulary has no such pair: rotation invariance stays.
    assert default_database().config.rotate is True
    assert (
        train_database(
            {g: [drawn(p) for _ in range(2)] for g, p in paths.items()}, orientation="invariant"
        ).config.rotate
        is True
    )


def test_two_line_gestures_train_orientation_sensitive_however_their_references_fall() -> None:
    # Two straight swipes can only differ by orientation. A swipe that starts with a small
    # backward jerk (as one 3DTCGS left swipe does) is not within MERGE_FLOOR of the other
    # swipe point by point, yet both are lines: training goes to the image frame anyway.
    rng = np.random.default_rng(2)

    def drawn(path: list[tuple[float, float]], wobble: float = 0.003) -> Observation:
        pts = np.asarray(path, float)
        return polyline_observation(pts + rng.normal(0, wobble, pts.shape))

    data = {
        "right": [drawn([(0, 0), (0.5, 0), (1, 0)])],
        "left": [drawn([(1, 0), (1.15, 0), (0.5, 0), (0, 0)])],
        "corner": [drawn([(0, 0), (1, 0), (1, 1)], 0.01)],
    }
    db = train_database(data)
    assert db.config.rotate is False
    assert db.meta["oriented"] == {"lines": ["left", "right"]}
    rec = Recognizer(db)
    assert rec.recognize(drawn([(0, 0), (1, 0)])).gesture == "right"
    assert rec.recognize(drawn([(1, 0), (0, 0)])).gesture == "left"
    # One line gesture among shapes is no reason: the invariant frame tells it from them.
    assert train_database({"right": data["right"], "corner": data["corner"]}).config.rotate is True
