"""The shipped database (gestures/default_db.json), in this one place: what it holds and how it
decides. Every other recogniser test trains a small database of its own, so a retrain of the
shipped one changes only these tests (and the figures benchmarks/ write to docs/performance.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robochat._resources import shared_file
from robochat.gestures import GESTURES, GestureDatabase, Recognizer, default_database
from robochat.gestures.acceptance import AcceptanceModel, features_for
from robochat.gestures.sim.families import TEST_FAMILIES
from robochat.gestures.sim.simulate import SimulatedDiver, draw, simulate
from robochat.gestures.training.sidecar import CURVES, load_curves, save_with_sidecar, with_curves
from robochat.gestures.variants import variant

from ._helpers import polyline_observation


@pytest.mark.slow
def test_simulated_divers_are_recognised_by_the_default_database() -> None:
    rec = Recognizer(default_database(), threshold=math.inf)
    rng = np.random.default_rng(12345)
    hits = total = 0
    for _ in range(3):
        diver = SimulatedDiver.random(rng)
        for g in GESTURES:
            for _ in range(3):
                hits += rec.recognize(draw(g, rng, diver)).best == g
                total += 1
    # The full evaluation (benchmarks/gesture_accuracy.py) measures ~99 %; 54 samples here.
    assert hits / total >= 0.85


def test_default_database_loads_from_the_shared_folder() -> None:
    path = shared_file("gestures", "default_db.json")
    db = GestureDatabase.load(path)
    assert set(db.gestures) == set(GESTURES)
    assert db.config.method == "fast"
    assert 0 < db.threshold < 1


def _with_curves() -> GestureDatabase:
    return with_curves(default_database(), shared_file("gestures", "default_db.json"))


def test_the_shipped_database_decides_by_its_acceptance_model() -> None:
    db = _with_curves()
    assert db.acceptance is not None and set(db.acceptance.models) == set(db.gestures)
    for g, m in db.acceptance.models.items():
        assert m.features == features_for(g) and m.weights[m.features.index("log_error")] <= 0
    curve = db.meta["calibration"]["acceptance_curve"]
    assert any(p["cost"] == db.meta["calibration"]["cost"] for p in curve)
    assert all(AcceptanceModel.from_json(p["acceptance"]).models for p in curve)
    # Its cuts are the cost point's, moved by the budget's offsets, and the budget point it
    # records spends no more than its budget on the nested rates.
    cal = db.meta["calibration"]
    at_cost = AcceptanceModel.from_json(next(p for p in curve if p["cost"] == cal["cost"])["acceptance"])
    for g, m in db.acceptance.models.items():
        assert m.cut == pytest.approx(at_cost.models[g].cut + cal["cut_offsets"].get(g, 0.0), abs=1e-8)
    chosen = next(p for p in cal["budget_curve"] if p["budget"] == cal["budget"])
    assert chosen["offsets"] == cal["cut_offsets"]
    assert all(v["false_accepts"] <= cal["budget"] and v["wrong"] <= cal["budget"] for v in chosen["nested"].values())


def test_the_shipped_database_says_what_it_was_trained_on() -> None:
    meta = _with_curves().meta
    # the shipped file predates issue 23, when the corpus module was robochat.gestures.wide
    assert meta["trained_from"] in {"robochat.gestures.training.corpus", "robochat.gestures.wide"}
    assert meta["pen"]["subjects"] == ["s01", "s02", "s03", "s04"] and "Wobbrock" in meta["pen"]["source"]
    calib = meta["calibration"]
    assert calib["cost"] in [p["cost"] for p in calib["curve"]]
    assert set(calib["folds"]) >= {"classic", "s01", "rhythm"} and not set(calib["folds"]) & set(TEST_FAMILIES)


def test_the_shipped_database_keeps_two_and_five_apart_and_knows_the_half_arrows_hand() -> None:
    db = default_database()
    for g in ("two", "five"):
        for ref in db.by_gesture(g):
            assert not any(variant(v).mirror for v in ref.variants)
        assert {d.variant for d in db.decisions if d.gesture == g} >= {"mirror", "rot180_mirror"}
    assert "half_arrow" in db.handed
    assert db.config.rotate is True  # the diver vocabulary has no pair that rotation merges
    rec = Recognizer(db)
    for seed in range(4):
        for g in ("two", "five", "square", "hourglass"):
            got = rec.recognize(simulate(g, np.random.default_rng(100 + seed), clean=True).observation)
            assert got.best == g, (seed, g, got.scores)


def test_the_shipped_database_refuses_a_line() -> None:
    assert "line" in Recognizer(default_database()).recognize(polyline_observation([(0, 0), (1, 0)])).reason


def test_the_calibration_curves_are_beside_the_database_not_in_it(tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = shared_file("gestures", "default_db.json")
    loaded = default_database().meta["calibration"]
    assert not set(CURVES) & set(loaded) and {"cost", "budget", "cut_offsets"} <= set(loaded)
    assert set(load_curves(path)) == set(CURVES)
    # Written back, the database and its sidecar hold what they held, and a load reads no curve.
    full = _with_curves()
    side = save_with_sidecar(full, tmp_path / "db.json")
    assert side == tmp_path / "db.calibration.json" and side.is_file()
    assert (tmp_path / "db.json").read_bytes() == path.read_bytes()
    assert GestureDatabase.load(tmp_path / "db.json").meta == default_database().meta
    assert with_curves(GestureDatabase.load(tmp_path / "db.json"), tmp_path / "db.json").meta == full.meta
