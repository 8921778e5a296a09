"""Scoring gesture recognisers: one interface for every recogniser, and the summary numbers.

Every recogniser is seen through one small interface, a *classifier* ``Observation -> Guess``,
so RoboChat's ICP recogniser, the clean-room $1 and dollarpy ($P) are measured by the same code.
:func:`summarise` turns the tested samples (:class:`Record`) into a :class:`Summary`, whose
numbers :mod:`robochat.gestures.evaluation.evaluate` describes.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from robochat.gestures.observation import Observation, Sample, iter_dataset

__all__ = [
    "SUMMARY_KEYS",
    "Classifier",
    "Guess",
    "Progress",
    "Record",
    "Summary",
    "Trainer",
    "classify_all",
    "icp_trainer",
    "load_samples",
    "recognizer_classifier",
    "summarise",
]

SUMMARY_KEYS = ("top1", "top2", "n", "rejected", "false_accepts", "ms_median", "per_user", "per_gesture")


@dataclass(frozen=True)
class Guess:
    """What a classifier says about one observation.

    ``gesture`` is the accepted name, None when rejected. ``ranking`` holds (gesture, error)
    pairs best first, one per known gesture (lower error is better; a recogniser with a
    similarity score reports ``1 - score``). ``reason`` says why it was rejected.
    """

    gesture: str | None
    ranking: tuple[tuple[str, float], ...] = ()
    reason: str = ""
    handedness: str | None = None

    @property
    def best(self) -> tuple[str | None, float]:
        return self.ranking[0] if self.ranking else (None, math.inf)


Classifier = Callable[[Observation], Guess]
Trainer = Callable[[Sequence[Sample], int], Classifier]


@dataclass(frozen=True)
class Record:
    """One tested sample: its truth, the guess and the time the classifier took."""

    user: str
    truth: str
    path: str
    guess: Guess
    ms: float
    handedness: str | None = None  # the drawn handedness when known (simulated divers' manifest)

    @property
    def is_gesture(self) -> bool:
        return not self.truth.startswith("_")

    @property
    def accepted(self) -> bool:
        return self.guess.gesture is not None

    @property
    def correct(self) -> bool:
        return self.guess.gesture == self.truth

    @property
    def top2(self) -> bool:
        return self.truth in [g for g, _ in self.guess.ranking[:2]]


@dataclass(frozen=True)
class Summary:
    """The evaluation numbers (see the module docstring); ``records`` are the raw results."""

    top1: float
    top2: float
    n: int
    rejected: float
    false_accepts: int
    ms_median: float
    per_user: dict[str, dict[str, Any]]
    per_gesture: dict[str, dict[str, Any]]
    records: tuple[Record, ...] = field(default=(), repr=False)

    def to_json(self) -> dict[str, Any]:
        """Exactly the keys of :data:`SUMMARY_KEYS`."""
        return {
            "top1": round(self.top1, 6),
            "top2": round(self.top2, 6),
            "n": self.n,
            "rejected": round(self.rejected, 6),
            "false_accepts": self.false_accepts,
            "ms_median": round(self.ms_median, 4),
            "per_user": self.per_user,
            "per_gesture": self.per_gesture,
        }


# --- progress -------------------------------------------------------------------------------


class Progress:
    """Progress over ``total`` items: the project's one progress display (a tqdm bar on
    ``stream``, default stderr). ``enabled``: True draws, False never, None only on a terminal."""

    def __init__(
        self, total: int, label: str = "", *, stream: TextIO | None = None, enabled: bool | None = True
    ) -> None:
        from robochat._progress import progress_bar

        self.total = max(int(total), 0)
        self.label = label
        self.done = 0
        self._bar = progress_bar(self.total, label, enabled=enabled if self.total > 0 else False, file=stream)

    def step(self, k: int = 1) -> None:
        self.done += k
        self._bar.update(k)

    def close(self) -> None:
        self._bar.close()


# --- classifiers ------------------------------------------------------------------------------


def _ranking_from(scores: Any) -> tuple[tuple[str, float], ...]:
    """(gesture, error) best first from a mapping or a sequence of pairs/objects."""
    if scores is None:
        return ()
    items: Iterable[Any] = scores.items() if isinstance(scores, dict) else scores
    pairs: list[tuple[str, float]] = []
    for item in items:
        if isinstance(item, tuple | list) and len(item) >= 2:
            name, value = item[0], item[1]
        else:
            name, value = getattr(item, "gesture", None), getattr(item, "error", getattr(item, "score", None))
        if name is None or value is None:
            continue
        v = float(value)
        pairs.append((str(name), v if math.isfinite(v) else math.inf))
    best: dict[str, float] = {}
    for name, v in pairs:
        best[name] = min(v, best.get(name, math.inf))
    return tuple(sorted(best.items(), key=lambda kv: kv[1]))


def recognizer_classifier(recognizer: Any) -> Classifier:
    """Wrap a :class:`robochat.gestures.Recognizer` (its ``recognize(obs)``) as a classifier."""

    def classify(obs: Observation) -> Guess:
        rec = recognizer.recognize(obs)
        ranking = _ranking_from(getattr(rec, "scores", None))
        features = getattr(rec, "features", None)
        return Guess(
            gesture=str(rec.gesture) if rec else None,
            ranking=ranking,
            reason=str(getattr(rec, "reason", "") or ""),
            handedness=getattr(features, "handedness", None) if features is not None else None,
        )

    return classify


def icp_trainer(config: Any = None, variants: Sequence[str] | None = None) -> Trainer:
    """Train RoboChat's ICP recogniser on samples (``per_gesture`` references each);
    ``variants``: the candidate variants (default all eight)."""

    def train(samples: Sequence[Sample], per_gesture: int) -> Classifier:
        from robochat.gestures import VARIANTS, Recognizer
        from robochat.gestures.training import train_database

        db = train_database(
            [s for s in samples if s.is_gesture],
            per_gesture=per_gesture,
            config=config,
            variants=VARIANTS if variants is None else variants,
        )
        return recognizer_classifier(Recognizer(db))

    return train


# --- classifying and summarising ------------------------------------------------------------


def load_samples(root: str | Path) -> list[Sample]:
    """All samples of a dataset folder, in sorted order."""
    return list(iter_dataset(root))


def classify_all(classify: Classifier, samples: Iterable[Sample], *, progress: Progress | None = None) -> list[Record]:
    """Classify every sample, timing each recognition (``time.perf_counter``)."""
    records = []
    for s in samples:
        t0 = time.perf_counter()
        guess = classify(s.observation)
        ms = (time.perf_counter() - t0) * 1000.0
        records.append(Record(s.user, s.gesture, str(s.path), guess, ms))
        if progress is not None:
            progress.step()
    return records


def _group(records: Sequence[Record]) -> dict[str, Any]:
    gestures = [r for r in records if r.is_gesture]
    noise = [r for r in records if not r.is_gesture]
    n = len(gestures)
    out: dict[str, Any] = {
        "top1": round(sum(r.correct for r in gestures) / n, 6) if n else 0.0,
        "top2": round(sum(r.top2 for r in gestures) / n, 6) if n else 0.0,
        "n": n,
        "rejected": round(sum(not r.accepted for r in gestures) / n, 6) if n else 0.0,
        "false_accepts": sum(r.accepted for r in noise),
    }
    if noise:
        out["noise"] = len(noise)
    return out


def summarise(records: Sequence[Record]) -> Summary:
    """The :class:`Summary` of a list of records."""
    records = tuple(records)
    head = _group(records)
    per_user = {u: _group([r for r in records if r.user == u]) for u in sorted({r.user for r in records})}
    per_gesture: dict[str, dict[str, Any]] = {}
    for g in sorted({r.truth for r in records}):
        rows = [r for r in records if r.truth == g]
        if g.startswith("_"):
            accepted_as = Counter(str(r.guess.gesture) for r in rows if r.accepted)
            per_gesture[g] = {
                "n": len(rows),
                "false_accepts": sum(accepted_as.values()),
                "accepted_as": dict(sorted(accepted_as.items())),
            }
            continue
        entry = _group(rows)
        entry["confused"] = dict(
            sorted(Counter(str(r.guess.gesture) for r in rows if r.accepted and not r.correct).items())
        )
        entry["runner_up"] = dict(sorted(Counter(_runner_up(r) for r in rows).items()))
        handed = [r for r in rows if r.handedness and r.correct]
        if handed:
            # Of the correct matches whose handedness is known: reported the same (TURN_LEFT/RIGHT).
            entry["handedness"] = round(sum(r.guess.handedness == r.handedness for r in handed) / len(handed), 6)
        per_gesture[g] = entry
    ms = [r.ms for r in records]
    return Summary(
        top1=head["top1"],
        top2=head["top2"],
        n=head["n"],
        rejected=head["rejected"],
        false_accepts=head["false_accepts"],
        ms_median=float(np.median(ms)) if ms else 0.0,
        per_user=per_user,
        per_gesture=per_gesture,
        records=records,
    )


def _runner_up(r: Record) -> str:
    """The best-ranked gesture other than the truth (the closest competitor)."""
    for g, _ in r.guess.ranking:
        if g != r.truth:
            return g
    return "-"
