"""The $1 paper's user-dependent protocol (Wobbrock, Wilson & Li, UIST 2007, "Evaluation").

For each user and each trial, draw E training samples per gesture at random, train on them,
test the user's other samples of those gestures (all of them, not one per gesture as in the
paper: more tests per trial for the same training cost) and the user's non-gestures; repeat N
trials; pool all tests per E. Gestures with fewer than E + 1 samples for a user are left out
for that user. ``max_tests=1`` tests one random remaining sample per gesture, exactly as the
paper. ``pool=True`` treats the whole dataset as one user (for sets such as 3DTCGS that hold
one sample per gesture per user).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robochat.gestures.evaluation.scoring import (
    Progress,
    Record,
    Summary,
    Trainer,
    classify_all,
    icp_trainer,
    load_samples,
    summarise,
)
from robochat.gestures.observation import Sample

__all__ = ["Split", "protocol_splits", "run_protocol"]


@dataclass(frozen=True)
class Split:
    """One user's training and test samples in one trial."""

    user: str
    trial: int
    train: tuple[Sample, ...]
    test: tuple[Sample, ...]


def protocol_splits(
    samples: Sequence[Sample],
    templates: int,
    trials: int,
    *,
    seed: int = 0,
    pool: bool = False,
    max_tests: int | None = None,
) -> Iterator[Split]:
    """The splits of the user-dependent protocol (see the module docstring).

    Deterministic per seed. Training samples are never among the test samples of the same
    split; a user's non-gestures are always test samples. ``max_tests`` caps the test
    samples per gesture and split, drawn at random from the rest (``max_tests=1`` is the
    $1 paper's protocol exactly: one remaining sample per gesture per trial).
    """
    if templates < 1:
        raise ValueError(f"templates must be >= 1, got {templates}")
    by_user: dict[str, list[Sample]] = defaultdict(list)
    for s in samples:
        by_user["all" if pool else s.user].append(s)
    for trial in range(trials):
        for ui, user in enumerate(sorted(by_user)):
            rng = np.random.default_rng([seed, trial, ui])
            mine = by_user[user]
            by_gesture: dict[str, list[Sample]] = defaultdict(list)
            for s in mine:
                if s.is_gesture:
                    by_gesture[s.gesture].append(s)
            train: list[Sample] = []
            test: list[Sample] = []
            for g in sorted(by_gesture):
                group = by_gesture[g]
                if len(group) <= templates:
                    continue
                order = rng.permutation(len(group))
                chosen = set(order[:templates].tolist())
                rest = order[templates:] if max_tests is None else order[templates : templates + max_tests]
                tested = set(rest.tolist())
                train += [s for i, s in enumerate(group) if i in chosen]
                test += [s for i, s in enumerate(group) if i in tested]
            if not train:
                continue
            test += [s for s in mine if not s.is_gesture]
            yield Split(user, trial, tuple(train), tuple(test))


def run_protocol(
    samples: Sequence[Sample] | str | Path,
    *,
    templates: Sequence[int] = (1, 3),
    trials: int = 10,
    trainer: Trainer | None = None,
    seed: int = 0,
    pool: bool = False,
    max_tests: int | None = None,
    progress: bool | None = False,
    label: str = "protocol",
) -> dict[str, Summary]:
    """Run the protocol for each E in ``templates``: ``{str(E): Summary}`` over all trials."""
    if isinstance(samples, str | Path):
        samples = load_samples(samples)
    train = trainer or icp_trainer()
    out: dict[str, Summary] = {}
    for e in templates:
        splits = list(protocol_splits(samples, e, trials, seed=seed, pool=pool, max_tests=max_tests))
        bar = Progress(sum(len(s.test) for s in splits), f"{label} E={e}", enabled=progress)
        records: list[Record] = []
        try:
            for split in splits:
                classify = train(split.train, e)
                records += classify_all(classify, split.test, progress=bar)
        finally:
            bar.close()
        out[str(e)] = summarise(records)
    return out
