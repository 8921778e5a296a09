"""Training (robochat.gestures.training.train): references, variants, thresholds and orientation learnt from samples."""

from __future__ import annotations

import numpy as np

from robochat.gestures import (
    VARIANTS,
    GestureDatabase,
    Observation,
    Recognizer,
)
from robochat.gestures.sim import simulate
from robochat.gestures.training import train_database
from robochat.gestures.variants import variant

from ._helpers import gesture_observation, move, polyline_observation


def _simulated(gesture: str, seed: int, **kw: object) -> simulate.Drawing:
    return simulate.simulate(gesture, np.random.default_rng(seed), **kw)  # type: ignore[arg-type]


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


def test_training_turns_orientation_sensitive_when_rotation_merges_two_gestures(tiny_database: GestureDatabase) -> None:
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
    assert tiny_database.config.rotate is True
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


def test_k_medoids_gives_k_references_per_gesture() -> None:
    data = {g: [move(gesture_observation(g), angle_deg=a) for a in (0, 40, 80, 120)] for g in ("square", "two")}
    db = train_database(data, per_gesture=2)
    assert [r.gesture for r in db.references].count("square") == 2
    assert len({r.source for r in db.references}) == 4
