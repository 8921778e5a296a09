"""The false-accept budget that sets the shipped database's default point (robochat.gestures.training.budget)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robochat.gestures.result import Candidate
from robochat.gestures.training.budget import STEP, budget_point, shifted
from robochat.gestures.training.calibrate import Scored, decide, summarise_decisions
from robochat.gestures.training.curves import fold_models

G = ("square",)


def _scored(truth: str, error: float, fold: str, rng: np.random.Generator, population: str = "sim") -> Scored:
    e = float(error * math.exp(rng.normal(0.0, 0.3)))
    ev = {"log_error": math.log(e), "log_gap": math.log(e) + 1.0, "log_runner_ratio": float(rng.normal(-2.0, 0.3))}
    ev.update({"reversed": 0.0, "log_stretch": 0.0})
    cand = Candidate.from_json({"gesture": "square", "error": e, "passes_ratio": True, "evidence": ev})
    return Scored(truth, "square", e, True, population=population, fold=fold, candidates=(cand,))


def _data(seed: int, squares: int, loose: int, noise: int, noise_error: float) -> list[Scored]:
    # Per fold: close squares, squares drawn looser (errors between them and the non-gestures),
    # and non-gestures further out.
    rng = np.random.default_rng(seed)
    out: list[Scored] = []
    for f in ("a", "b", "c", "d"):
        out += [_scored("square", 1e-4, f, rng) for _ in range(squares)]
        out += [_scored("square", 1e-3, f, rng) for _ in range(loose)]
        out += [_scored("_noise", noise_error, f, rng) for _ in range(noise)]
    return out


def _nested(scores: list[Scored], offsets: dict[str, float]) -> dict[str, dict[str, float]]:
    folds = {f: shifted(m, offsets) for f, m in fold_models(scores, G).items()}
    return summarise_decisions(scores, lambda s: decide(s, folds[s.fold], {}))


def test_the_budget_lowers_a_cut_to_take_gestures_the_cost_refused_and_stays_within_it() -> None:
    scores = _data(1, squares=12, loose=4, noise=8, noise_error=3e-3)
    start = _nested(scores, {})["sim"]
    point = budget_point(scores, G, 0.05)
    assert point.offsets.get("square", 0.0) < 0.0 and point.offsets["square"] % STEP == 0.0
    got = _nested(scores, point.offsets)["sim"]
    assert got == point.nested["sim"]
    assert got["correct"] > start["correct"] and got["false_accepts"] <= 0.05


def test_a_budget_of_zero_lowers_no_cut_past_a_non_gesture() -> None:
    scores = _data(2, squares=12, loose=4, noise=8, noise_error=3e-3)
    assert _nested(scores, {})["sim"]["false_accepts"] == 0.0
    point = budget_point(scores, G, 0.0)
    assert point.nested["sim"]["false_accepts"] == 0.0
    looser = _nested(scores, {"square": point.offsets.get("square", 0.0) - 8 * STEP})["sim"]
    assert looser["false_accepts"] > 0.0  # the data does hold non-gestures one could let in


def test_a_start_already_over_the_budget_is_left_as_it_is() -> None:
    scores = _data(3, squares=12, loose=0, noise=8, noise_error=1e-4)  # non-gestures among the squares
    start = _nested(scores, {})["sim"]
    assert start["false_accepts"] > 0.0
    point = budget_point(scores, G, 0.0)
    assert point.offsets == {} and point.nested["sim"] == start


def test_a_budget_outside_zero_to_one_is_an_error() -> None:
    with pytest.raises(ValueError, match="budget"):
        budget_point([], G, 1.0)


@pytest.mark.slow
@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    loose=st.integers(0, 6),
    noise=st.integers(1, 8),
    noise_error=st.floats(2e-4, 1e-2),
    budget=st.sampled_from([0.0, 0.02, 0.1]),
)
def test_the_budget_never_loses_a_correct_gesture_nor_overspends(
    seed: int, loose: int, noise: int, noise_error: float, budget: float
) -> None:
    scores = _data(seed, squares=8, loose=loose, noise=noise, noise_error=noise_error)
    start = _nested(scores, {})["sim"]
    point = budget_point(scores, G, budget)
    got = point.nested["sim"]
    assert got["correct"] >= start["correct"]
    if point.offsets:
        assert got["false_accepts"] <= budget and got["wrong"] <= budget
    assert all(v < 0.0 for v in point.offsets.values())
