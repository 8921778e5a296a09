"""Calibration (robochat.gestures.training.calibrate): held-out scores, thresholds, operating curves,
and the replay of the recogniser's decisions."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robochat.gestures import GestureDatabase, Recognizer
from robochat.gestures.acceptance import (
    BASE_FEATURES,
    EVIDENCE,
    AcceptanceModel,
    features_for,
)
from robochat.gestures.observation import iter_dataset
from robochat.gestures.result import Candidate
from robochat.gestures.sim.families import (
    family_of,
    family_samples,
)
from robochat.gestures.sim.simulate import generate_dataset
from robochat.gestures.training import train_database
from robochat.gestures.training.calibrate import (
    Scored,
    apply_thresholds,
    choose_thresholds,
    decide,
    fit_acceptance,
    held_out_scores,
    score_samples,
    summarise_scores,
)
from robochat.gestures.training.curves import operating_curve

from ._helpers import gesture_model

scored = st.builds(
    Scored,
    truth=st.sampled_from(["triangle", "square", "_noise"]),
    best=st.sampled_from(["triangle", "square"]),
    error=st.floats(0.0001, 0.02),
    passed=st.booleans(),
    population=st.sampled_from(["sim", "pen"]),
)


def _objective(scores: list[Scored], thr: dict[str, float], cost: float) -> float:
    s = summarise_scores(scores, thr)
    return sum(
        v["correct"] - cost * (v["wrong"] + (v["false_accepts"] if v["noise"] else 0.0)) for v in s.values() if v["n"]
    ) + sum(-cost * v["false_accepts"] for v in s.values() if not v["n"] and v["noise"])


@given(st.lists(scored, min_size=1, max_size=40), st.sampled_from([0.5, 2.0, 8.0]), st.floats(0.0001, 0.03))
def test_chosen_thresholds_are_optimal_on_their_scores(scores: list[Scored], cost: float, other: float) -> None:
    thr = choose_thresholds(scores, ("triangle", "square"), cost, floor=0.0)
    best = _objective(scores, thr, cost)
    for g in ("triangle", "square"):
        assert best >= _objective(scores, {**thr, g: other}, cost) - 1e-9


def test_operating_curve_trades_acceptance_for_errors() -> None:
    rng = np.random.default_rng(1)
    scores = [Scored("triangle", "triangle", float(e), True) for e in rng.lognormal(-7, 0.6, 200)]
    scores += [Scored("_noise", "triangle", float(e), True) for e in rng.lognormal(-5.5, 0.6, 100)]
    curve = operating_curve(scores, ("triangle",), costs=(0.5, 2, 8, 32))
    fa = [p.false_accepts["sim"] for p in curve]
    ok = [p.correct["sim"] for p in curve]
    assert fa == sorted(fa, reverse=True) and ok == sorted(ok, reverse=True)
    assert fa[-1] < fa[0] and curve[-1].thresholds["triangle"] < curve[0].thresholds["triangle"]


def test_held_out_scores_never_score_a_fold_with_its_own_training(tiny_database: GestureDatabase) -> None:
    samples = family_samples(("rhythm", "pauses"), divers=1, per_gesture=2, noise=1, seed=5)
    seen: list[set[str]] = []

    def train(train_samples: list) -> GestureDatabase:  # type: ignore[type-arg]
        seen.append({s.user for s in train_samples})
        return tiny_database

    scores = held_out_scores(samples, lambda s: family_of(s.user), train, population=lambda s: "sim")
    assert seen == [{"rhythm-01"}, {"pauses-01"}]  # folds in sorted order, the other one trained
    assert {s.fold for s in scores} == {"pauses", "rhythm"} and len(scores) == len(samples)
    db = apply_thresholds(tiny_database, {"triangle": 0.001}, cost=8.0)
    assert db.threshold_for("triangle") == 0.001 and db.meta["calibration"]["cost"] == 8.0


@pytest.mark.slow
def test_calibration_replays_the_recognisers_decision(small: tuple[GestureDatabase, list]) -> None:  # type: ignore[type-arg]
    """decide() on recorded candidates is what Recognizer.recognize does, sample by sample."""
    db, samples = small
    scores = score_samples(db, samples)
    model = fit_acceptance(scores, db.gestures, 2.0)
    # Make the walk go past the first gesture sometimes: refuse what the fit accepts least.
    models = dict(model.models)
    models["half_arrow"] = replace(models["half_arrow"], cut=math.inf)
    model = replace(model, models=models)
    thr = {g: db.threshold_for(g) for g in db.gestures}
    rec = Recognizer(replace(db, acceptance=model))
    walked = 0
    for s, sc in zip(samples, scores, strict=True):
        r = rec.recognize(s.observation)
        assert r.gesture == decide(sc, model, thr), s.path
        walked += bool(r.passed_over)
    assert walked > 0


@pytest.mark.slow
def test_held_out_scores_record_candidates(tmp_path: Path) -> None:
    generate_dataset(tmp_path, users=3, samples_per_gesture=2, noise_per_user=2, seed=9)
    samples = list(iter_dataset(tmp_path))
    scores = held_out_scores(
        samples, lambda s: s.user, lambda tr: train_database(tr, per_gesture=1), population=lambda s: "sim"
    )
    assert len(scores) == len(samples)
    with_cands = [s for s in scores if s.candidates]
    assert with_cands and all(s.candidates[0].gesture == s.best for s in with_cands)
    model = fit_acceptance(scores, ("triangle", "square", "hourglass", "half_arrow", "two", "five"))
    assert set(model.models) == {"triangle", "square", "hourglass", "half_arrow", "two", "five"}
    assert model.models["half_arrow"].features == features_for("half_arrow") != BASE_FEATURES


@pytest.fixture(scope="module")
def small_scored(small: tuple[GestureDatabase, list]) -> tuple:  # type: ignore[type-arg]
    db, samples = small
    few = samples[::3]
    return db, few, score_samples(db, few)


@pytest.mark.slow
@settings(max_examples=15, deadline=None)
@given(
    st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6),
    st.integers(1, 3),
    st.sampled_from([None, 0.3, 0.5, 0.8, 1.0]),
)
def test_any_models_are_replayed_exactly(  # type: ignore[type-arg]
    small_scored: tuple, cuts: list[float], depth: int, ratio: float | None
) -> None:
    """Whatever the cuts, depth and the model's own ratio test, decide() on recorded candidates
    equals the recogniser."""
    db, samples, scores = small_scored
    base = fit_acceptance(scores, db.gestures, 4.0)
    model = AcceptanceModel(
        {g: replace(m, cut=m.score(scores[0].candidates[0].evidence) + c) if scores[0].candidates else m
         for (g, m), c in zip(base.models.items(), cuts, strict=True)},
        depth=depth,
        max_ratio=ratio,
    )  # fmt: skip
    thr = {g: db.threshold_for(g) for g in db.gestures}
    rec = Recognizer(replace(db, acceptance=model))
    for s, sc in zip(samples, scores, strict=True):
        weighed = rec.candidates(s.observation, depth)
        recorded = replace(sc, candidates=weighed)
        assert rec.recognize(s.observation).gesture == decide(recorded, model, thr), s.path
        # ... and so on candidates read back from a scores cache (JSON).
        cached = Scored.from_json(json.loads(json.dumps(recorded.to_json())))
        assert decide(cached, model, thr) == decide(recorded, model, thr), s.path


def test_a_model_is_fitted_on_the_matches_the_walk_reaches() -> None:
    from robochat.gestures.training.calibrate import Scored, _reached

    ev = dict.fromkeys(EVIDENCE, 0.0)
    first = Candidate.from_json({"gesture": "half_arrow", "error": 0.001, "passes_ratio": True, "evidence": ev})
    second = Candidate.from_json({"gesture": "triangle", "error": 0.002, "passes_ratio": True, "evidence": ev}, 1)
    s = Scored("triangle", "half_arrow", 0.001, True, candidates=(first, second))
    assert _reached(s, None, 2) == [first]  # the first fit: best matches only
    refuse = AcceptanceModel({"half_arrow": gesture_model(features_for("half_arrow"), cut=math.inf)})
    assert _reached(s, refuse, 2) == [first, second]  # the walk goes on past a refusal ...
    assert _reached(s, refuse, 1) == [first]  # ... within its depth
    accept = AcceptanceModel({"half_arrow": gesture_model(features_for("half_arrow"), cut=-math.inf)})
    assert _reached(s, accept, 2) == [first]
    blocked = replace(s, candidates=(replace(first, passes_ratio=False), second))
    assert _reached(blocked, refuse, 2) == []  # a ratio-test refusal ends the walk


def test_nested_decisions_judge_each_fold_by_a_fit_that_never_saw_it() -> None:
    # Fold "a" alone holds non-gestures that match the square closely. Fitted on every fold,
    # the model refuses close squares for their sake and accepts none of them; a fit on the
    # other folds has never seen such a non-gesture and accepts them, which is what a new
    # diver drawing like fold "a" would meet: the nested rates show it, the in-sample ones hide it.
    from robochat.gestures.training.calibrate import Scored, summarise_decisions
    from robochat.gestures.training.curves import nested_decisions

    rng = np.random.default_rng(3)

    def scored(truth: str, error: float, fold: str) -> Scored:
        e = float(error * math.exp(rng.normal(0.0, 0.2)))
        ev = {"log_error": math.log(e), "log_gap": math.log(e) + 1.0, "log_runner_ratio": float(rng.normal(-2.0, 0.3))}
        ev.update({"reversed": 0.0, "log_stretch": 0.0})
        cand = Candidate.from_json({"gesture": "square", "error": e, "passes_ratio": True, "evidence": ev})
        return Scored(truth, "square", e, True, population="sim", fold=fold, candidates=(cand,))

    scores = [scored("_noise", 1e-4, "a") for _ in range(12)]
    for f in ("b", "c"):
        scores += [scored("square", 1e-4, f) for _ in range(15)] + [scored("_noise", 1e-2, f) for _ in range(6)]
    own = fit_acceptance(scores, ("square",), 8.0)
    inside = summarise_decisions(scores, lambda s: decide(s, own, {}))
    nested = nested_decisions(scores, ("square",), 8.0)
    assert inside["sim"]["false_accepts"] == 0.0
    assert nested["sim"]["false_accepts"] >= 12 / 24
    assert nested["sim"]["n"] == inside["sim"]["n"] == 30
