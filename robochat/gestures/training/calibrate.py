"""Acceptance thresholds calibrated for divers the database has not seen (issue 11).

Training calibrates a database on its own training divers: their leave-one-out errors and the
one or two training non-gestures nearest each gesture. A diver who was not among them draws
worse than that (their errors are larger) and their accidental shapes fall elsewhere, so the
thresholds reject too much and accept the wrong non-gestures. Here the decision is calibrated
on *held-out* errors instead:

1. :func:`held_out_scores`: the samples are split into folds (a family of simulated divers, a
   person of the $1 logs); for each fold a database is trained on everything else and the
   fold's samples are recognised by it. Every sample is thus scored by a database that never
   saw its diver, as the shipped database will score yours.
2. :func:`~robochat.gestures.training.curves.operating_curve`: for a cost ``lam`` of an error
   (a non-gesture or a wrong gesture accepted) against a rejection, each gesture's threshold
   maximises, over the held-out scores, accepted-and-correct minus ``lam`` x errors, every population (simulated divers,
   pen strokes) weighted by its own size so that rates, not counts, are traded. Sweeping
   ``lam`` gives the operating curve: accepted and correct against false accepts.
3. :func:`apply_thresholds`: the chosen point's thresholds written into the database.

The decision is the recogniser's own: the best gesture is accepted when its error is at most
its threshold and it passes the ratio test (``max_ratio``), which the scores record.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from robochat.gestures.acceptance import DEPTH, AcceptanceModel, features_for, fit_gesture_model, passes_ratio, walk
from robochat.gestures.database import GestureDatabase
from robochat.gestures.observation import Sample
from robochat.gestures.recognizer import Recognizer
from robochat.gestures.result import Candidate

__all__ = [
    "DEFAULT_COST",
    "decide",
    "fit_acceptance",
    "summarise_decisions",
    "Scored",
    "apply_thresholds",
    "choose_thresholds",
    "held_out_scores",
    "objective",
    "score_samples",
    "summarise_scores",
]

# The default operating point: one error (a non-gesture or a wrong gesture accepted) costs as
# much as this many rejections, in rates per population (docs/gestures.md, "Calibration").
DEFAULT_COST = 8.0
# Thresholds are never set below this (a database calibrated on few samples would otherwise
# reject nearly everything) nor above the loosest error seen correct.
MIN_THRESHOLD = 0.0005


@dataclass(frozen=True)
class Scored:
    """One held-out sample as the decision sees it.

    ``truth`` is its gesture (``_noise`` and other ``_`` names: a non-gesture); ``best`` the
    best-matching gesture (None: nothing could be matched, always rejected); ``error`` the
    best match's error; ``passed`` whether it passes the ratio test; ``population`` the data
    it comes from (``sim``, ``pen`` ...), whose rates are traded separately; ``fold`` the
    held-out group it was scored in.
    """

    truth: str
    best: str | None
    error: float
    passed: bool
    population: str = "sim"
    fold: str = ""
    user: str = ""
    gap: float = math.inf
    runner_error: float = math.inf
    #: The first gestures in order of error as the decision weighs them
    #: (:meth:`robochat.gestures.recognizer.Recognizer.candidates`; from a JSON cache,
    #: :meth:`Candidate.from_json`).
    candidates: tuple[Candidate, ...] = ()

    def to_json(self) -> dict[str, Any]:
        """The record of a scores cache (:meth:`from_json` reads it back)."""
        return {
            **{f.name: getattr(self, f.name) for f in fields(self)},
            "candidates": [c.to_json() for c in self.candidates],
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Scored:
        cands = tuple(Candidate.from_json(c, k) for k, c in enumerate(data.get("candidates", ())))
        return cls(**{**data, "candidates": cands})

    @property
    def is_gesture(self) -> bool:
        return not self.truth.startswith("_")


def score_samples(
    db: GestureDatabase,
    samples: Iterable[Sample],
    *,
    population: str | Callable[[Sample], str] = "sim",
    fold: str = "",
    rename: dict[str, str] | None = None,
) -> list[Scored]:
    """Score samples with ``db``'s ratio test but no threshold (the thresholds are chosen later).

    ``rename`` maps a dataset's gesture names onto the vocabulary's (the $1 ``rectangle`` is a
    ``square``); any other name not in the vocabulary is a non-gesture.
    """
    rec = Recognizer(db, threshold=math.inf, max_ratio=db.max_ratio)
    names = dict(rename or {})
    out = []
    for s in samples:
        truth = names.get(s.gesture, s.gesture)
        if not truth.startswith("_") and truth not in db.gestures:
            truth = "_" + truth
        r, weighed = rec.weigh(s.observation, DEPTH)
        cands = tuple(weighed)
        pop = population(s) if callable(population) else population
        out.append(
            Scored(
                truth,
                r.best,
                float(r.error),
                r.gesture is not None,
                pop,
                fold,
                s.user,
                float(r.gap),
                float(r.runner_up_error),
                cands,
            )
        )
    return out


def held_out_scores(
    samples: Sequence[Sample],
    fold_of: Callable[[Sample], str | None],
    train: Callable[[Sequence[Sample]], GestureDatabase],
    *,
    population: Callable[[Sample], str],
    rename: dict[str, str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[Scored]:
    """Each fold scored by a database trained on all the other samples.

    ``fold_of`` names a sample's fold (None: always trained on, never scored). ``train`` gets
    the training samples of one fold and returns its database.
    """
    folds = sorted({f for s in samples if (f := fold_of(s)) is not None})
    out: list[Scored] = []
    for f in folds:
        if progress:
            progress(f)
        db = train([s for s in samples if fold_of(s) != f])
        out += score_samples(db, [s for s in samples if fold_of(s) == f], population=population, fold=f, rename=rename)
    return out


def _weights(scores: Sequence[Scored]) -> tuple[np.ndarray, np.ndarray]:
    """Per score: the weight of a correct accept, and of an error (before the cost)."""
    pops = sorted({s.population for s in scores})
    n_g = {p: sum(1 for s in scores if s.population == p and s.is_gesture) for p in pops}
    n_n = {p: sum(1 for s in scores if s.population == p and not s.is_gesture) for p in pops}
    good = np.array([1.0 / n_g[s.population] if s.is_gesture and n_g[s.population] else 0.0 for s in scores])
    bad = np.array(
        [
            (1.0 / n_g[s.population] if s.is_gesture else 1.0 / n_n[s.population])
            if (n_g[s.population] if s.is_gesture else n_n[s.population])
            else 0.0
            for s in scores
        ]
    )
    return good, bad


def choose_thresholds(
    scores: Sequence[Scored], gestures: Sequence[str], cost: float = DEFAULT_COST, *, floor: float = MIN_THRESHOLD
) -> dict[str, float]:
    """Per gesture, the threshold maximising correct - ``cost`` x errors over the scores.

    Only scores whose best gesture is g and that pass the ratio test are affected by g's
    threshold, so the gestures are chosen independently. A threshold sits midway between the
    last error it accepts and the next one (in log scale), never below ``floor``.
    """
    good_w, bad_w = _weights(scores)
    out: dict[str, float] = {}
    for g in gestures:
        idx = [i for i, s in enumerate(scores) if s.best == g and s.passed and math.isfinite(s.error)]
        if not idx:
            out[g] = floor
            continue
        err = np.array([scores[i].error for i in idx])
        gain = np.array([good_w[i] if scores[i].truth == g else -cost * bad_w[i] for i in idx])
        order = np.argsort(err, kind="stable")
        err, gain = err[order], gain[order]
        # Cuts only between different errors: a threshold accepts all of a tie or none.
        cuts = np.concatenate([[0], np.flatnonzero(np.diff(err) > 0) + 1, [len(err)]])
        total = np.concatenate([[0.0], np.cumsum(gain)])[cuts]  # accepting the first cuts[j]
        k = int(cuts[int(np.argmax(total))])  # the first maximum: the tightest of the best
        if k == 0:
            thr = floor
        elif k == len(err):
            thr = float(err[-1]) * 1.25
        else:
            thr = math.sqrt(float(err[k - 1]) * float(err[k]))
        out[g] = max(thr, floor)
    return out


def summarise_scores(scores: Sequence[Scored], thresholds: dict[str, float]) -> dict[str, dict[str, float]]:
    """Rates per population with ``thresholds``: correct, rejected, wrong, false_accepts, noise."""

    def by_threshold(s: Scored) -> str | None:
        ok = s.best is not None and s.passed and s.error <= thresholds.get(s.best, -1.0)
        return s.best if ok else None

    return summarise_decisions(scores, by_threshold)


def decide(s: Scored, model: AcceptanceModel, thresholds: dict[str, float]) -> str | None:
    """The gesture the recogniser accepts for ``s`` with ``model`` (None: rejected), from its
    recorded candidates: the same walk and the same :func:`~robochat.gestures.acceptance.judge`."""
    cands = [replace(c, passes_ratio=_passes(c, model.max_ratio)) for c in s.candidates[: model.depth]]
    for step in walk(cands, model, lambda g: thresholds.get(g, -1.0), len(cands)):
        if step.last:
            return step.candidate.gesture if step.verdict == "accepted" else None
    return None


def _passes(c: Candidate, max_ratio: float | None) -> bool:
    """Whether the recorded candidate ``c`` passes the ratio test at ``max_ratio`` (None, or a
    score recorded without its rival's error, nan: as recorded, at the database's)."""
    if max_ratio is None or math.isnan(c.rival_error):
        return c.passes_ratio
    return passes_ratio(c.error, c.rival_error, max_ratio)


def objective(summary: dict[str, dict[str, float]], cost: float = DEFAULT_COST) -> float:
    """The calibration's objective on a :func:`summarise_decisions` summary: accepted and
    correct minus ``cost`` x (wrong gestures + false accepts), rates summed over populations."""

    def rate(v: dict[str, float], key: str) -> float:
        return 0.0 if math.isnan(v[key]) else v[key]  # a population without any: nothing to count

    return sum(rate(v, "correct") - cost * (rate(v, "wrong") + rate(v, "false_accepts")) for v in summary.values())


def summarise_decisions(
    scores: Sequence[Scored], decision: Callable[[Scored], str | None]
) -> dict[str, dict[str, float]]:
    """Rates per population of ``decision`` (the accepted gesture or None): correct, rejected,
    wrong, false_accepts, noise."""
    out: dict[str, dict[str, float]] = {}
    for p in sorted({s.population for s in scores}):
        mine = [s for s in scores if s.population == p]
        g = [(s, decision(s)) for s in mine if s.is_gesture]
        nz = [decision(s) for s in mine if not s.is_gesture]
        out[p] = {
            "n": len(g),
            "correct": sum(d == s.truth for s, d in g) / len(g) if g else math.nan,
            "rejected": sum(d is None for _, d in g) / len(g) if g else math.nan,
            "wrong": sum(d is not None and d != s.truth for s, d in g) / len(g) if g else math.nan,
            "false_accepts": sum(d is not None for d in nz) / len(nz) if nz else math.nan,
            "noise": len(nz),
        }
    return out


def fit_acceptance(
    scores: Sequence[Scored],
    gestures: Sequence[str],
    cost: float = DEFAULT_COST,
    *,
    depth: int = DEPTH,
    max_ratio: float | None = None,
) -> AcceptanceModel:
    """One acceptance model per gesture from held-out scores (:mod:`robochat.gestures.acceptance`),
    each correct match worth its population weight, each error ``cost`` times its weight.

    A model is fitted on the matches it will judge: first on every sample's best match that
    passes the ratio test; then, for each further rank of the walk (``depth``), again with the
    matches the walk reaches when the models so far refuse the ones before (a half arrow's
    model also judges the half arrows behind a refused triangle)."""
    good_w, bad_w = _weights(scores)
    model: AcceptanceModel | None = None
    for _stage in range(max(depth, 1)):
        rows: dict[str, list[tuple[int, Candidate]]] = {g: [] for g in gestures}
        for i, s in enumerate(scores):
            for c in _reached(s, model, depth, max_ratio):
                if c.gesture in rows:
                    rows[c.gesture].append((i, c))
        models = {}
        for g in gestures:
            feats = features_for(g)
            mine = rows[g]
            values = np.array([[c.evidence[f] for f in feats] for _, c in mine], dtype=float)
            correct = np.array([scores[i].truth == g for i, _ in mine])
            gain = np.array([good_w[i] for i, _ in mine])
            loss = np.array([cost * bad_w[i] for i, _ in mine])
            models[g] = fit_gesture_model(feats, values.reshape(len(mine), len(feats)), correct, gain, loss)
        model = AcceptanceModel(models, depth, max_ratio)
    assert model is not None
    return model


def _reached(s: Scored, model: AcceptanceModel | None, depth: int, max_ratio: float | None = None) -> list[Candidate]:
    """The candidates of ``s`` that the walk weighs with ``model`` and pass the ratio test at
    ``max_ratio`` (:func:`_passes`; with no model yet: the first one only): the walk
    (:func:`~robochat.gestures.acceptance.walk`) over them as they pass, until one fails it."""
    passing = []
    for c in s.candidates[: depth if model is not None else 1]:
        if not _passes(c, max_ratio):
            break
        passing.append(replace(c, passes_ratio=True))
    return [step.candidate for step in walk(passing, model, lambda g: -math.inf, depth)]


def apply_thresholds(db: GestureDatabase, thresholds: dict[str, float], **meta: object) -> GestureDatabase:
    """``db`` with per-gesture thresholds (the global one becomes their maximum), ``meta`` added
    under ``meta["calibration"]``."""
    info = dict(db.meta)
    calib = dict(info.get("calibration", {}) or {})
    calib.update(meta)
    info["calibration"] = calib
    per = {g: float(thresholds[g]) for g in db.gestures if g in thresholds}
    return replace(db, thresholds=per, threshold=max(per.values(), default=db.threshold), meta=info)
