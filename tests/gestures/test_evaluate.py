"""Evaluation numbers, the user-dependent protocol's sampling, the figures."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from robochat.gestures.evaluation.evaluate import (
    Classifier,
    Guess,
    evaluate_dataset,
    protocol_splits,
    run_protocol,
    summarise,
    write_report,
)
from robochat.gestures.observation import Observation, Sample

from ._helpers import record

_EMPTY = Observation(points=np.zeros((0, 4)))


def _samples(users: int, gestures: int, per: int, noise: int = 1) -> list[Sample]:
    out = []
    for u in range(users):
        for g in range(gestures):
            for k in range(per):
                out.append(Sample(f"u{u}", f"g{g}", Path(f"u{u}/g{g}/{k}.csv"), _EMPTY))
        for k in range(noise):
            out.append(Sample(f"u{u}", "_noise", Path(f"u{u}/_noise/{k}.csv"), _EMPTY))
    return out


@given(
    users=st.integers(1, 3),
    gestures=st.integers(1, 4),
    per=st.integers(1, 6),
    templates=st.integers(1, 4),
    trials=st.integers(1, 3),
    seed=st.integers(0, 1000),
    pool=st.booleans(),
)
def test_protocol_never_trains_on_a_test_sample(
    users: int, gestures: int, per: int, templates: int, trials: int, seed: int, pool: bool
) -> None:
    samples = _samples(users, gestures, per)
    splits = list(protocol_splits(samples, templates, trials, seed=seed, pool=pool))
    for split in splits:
        train = {s.path for s in split.train}
        test = {s.path for s in split.test}
        assert not train & test
        assert all(s.is_gesture for s in split.train)
        # E samples of every gesture that has more than E, and all the others as tests.
        counts: dict[str, int] = {}
        for s in split.train:
            counts[s.gesture] = counts.get(s.gesture, 0) + 1
        assert set(counts.values()) == {templates}
        pool_samples = [s for s in samples if pool or s.user == split.user]
        expected = {s.path for s in pool_samples if s.gesture in counts or not s.is_gesture}
        assert train | test == expected
        if not pool:
            assert {s.user for s in split.train + split.test} == {split.user}
    group = per * users if pool else per
    if group <= templates:
        assert splits == []
    else:
        assert len(splits) == trials * (1 if pool else users)
    again = list(protocol_splits(samples, templates, trials, seed=seed, pool=pool))
    assert [[s.path for s in x.train] for x in again] == [[s.path for s in x.train] for x in splits]


def test_max_tests_caps_the_tests_per_gesture() -> None:
    samples = _samples(2, 3, 6)
    for split in protocol_splits(samples, 2, 3, seed=1, max_tests=1):
        gestures = [s.gesture for s in split.test if s.is_gesture]
        assert sorted(gestures) == ["g0", "g1", "g2"]
        assert not {s.path for s in split.train} & {s.path for s in split.test}


def test_protocol_draws_different_training_sets_across_trials() -> None:
    samples = _samples(1, 2, 10)
    trains = {tuple(s.path for s in x.train) for x in protocol_splits(samples, 1, 12, seed=0)}
    assert len(trains) > 1






def test_run_protocol_tests_only_unseen_samples() -> None:
    # Tag every observation with its index so the classifier can tell which sample it sees.
    samples = [
        Sample(s.user, s.gesture, s.path, Observation(points=np.array([[float(i), 0.0, 0.0, 0.0]])))
        for i, s in enumerate(_samples(2, 3, 5))
    ]
    trained: list[int] = []

    def trainer(train: Sequence[Sample], per_gesture: int) -> Classifier:
        seen = {float(s.observation.points[0, 0]) for s in train}
        assert len(train) == 3 * per_gesture
        trained.append(per_gesture)

        def classify(obs: Observation) -> Guess:
            assert float(obs.points[0, 0]) not in seen
            return Guess("g0", (("g0", 0.1), ("g1", 0.2)))

        return classify

    result = run_protocol(samples, templates=(1, 3), trials=2, trainer=trainer)
    assert set(result) == {"1", "3"}
    # E=1: 2 users x 2 trials x 3 gestures x 4 tests (+ 1 non-gesture per user and trial)
    assert result["1"].n == 2 * 2 * 3 * 4
    assert result["3"].n == 2 * 2 * 3 * 2
    assert result["1"].false_accepts == 2 * 2
    assert result["1"].top1 == pytest.approx(1 / 3)
    assert trained == [1] * 4 + [3] * 4




@pytest.mark.slow
def test_report_figures(tmp_path: Path) -> None:
    records = [record("a", "a", [("a", 0.1), ("b", 0.5)]), record("b", None, [("a", 0.9), ("b", 1.1)]),
               record("_noise", None, [("a", 0.8)], user="v")]
    files = write_report(summarise(records), tmp_path / "fig", threshold=0.5)
    assert {f.name for f in files} == {"accuracy.png", "runner_up.png", "max_correct_error.png", "threshold.png"}
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_evaluate_a_trained_database_on_simulated_divers(tmp_path: Path) -> None:
    from robochat.gestures.observation import iter_dataset
    from robochat.gestures.sim.simulate import generate_dataset
    from robochat.gestures.training import train_database

    generate_dataset(tmp_path / "train", users=1, samples_per_gesture=2, noise_per_user=0, seed=5)
    generate_dataset(tmp_path / "test", users=1, samples_per_gesture=1, noise_per_user=2, seed=6)
    db = train_database(list(iter_dataset(tmp_path / "train")))
    s = evaluate_dataset(db, tmp_path / "test")
    assert s.n == 6 and s.per_gesture["_noise"]["n"] == 2
    assert set(s.per_gesture) == set(db.gestures) | {"_noise"}
    assert all(len(r.guess.ranking) == len(db.gestures) for r in s.records if r.guess.ranking)
    assert s.ms_median > 0
    hands = {r.handedness for r in s.records if r.truth == "half_arrow"}
    assert hands == {"left"}  # one sample per gesture: the first half_arrow is left-handed
    if any(r.correct for r in s.records if r.truth == "half_arrow"):
        assert 0.0 <= s.per_gesture["half_arrow"]["handedness"] <= 1.0
