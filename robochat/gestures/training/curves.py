"""Operating curves of a calibration, and its rates judged nested (each fold by models fitted
on the other folds): what ``python -m robochat.gestures.training.default`` records in the
calibration sidecar and chooses its default point, ratio test and budget from.

:func:`operating_curve` (thresholds) and :func:`acceptance_curve` (acceptance models) sweep the
error cost; :func:`nested_decisions` and :func:`fold_models` hold the models out from the
folds they judge; :func:`ratio_curve` sweeps the models' own ratio test.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

from robochat.gestures.acceptance import DEPTH, AcceptanceModel
from robochat.gestures.training.calibrate import (
    DEFAULT_COST,
    Scored,
    choose_thresholds,
    decide,
    fit_acceptance,
    objective,
    summarise_decisions,
    summarise_scores,
)

__all__ = ["OperatingPoint", "acceptance_curve", "fold_models", "nested_decisions", "operating_curve", "ratio_curve"]


@dataclass(frozen=True)
class OperatingPoint:
    """One point of the operating curve (rates over the held-out scores, per population)."""

    cost: float
    thresholds: dict[str, float]
    correct: dict[str, float]
    rejected: dict[str, float]
    wrong: dict[str, float]
    false_accepts: dict[str, float]
    noise: dict[str, int]

    def to_json(self) -> dict[str, object]:
        return {
            "cost": self.cost,
            "thresholds": {g: round(v, 6) if math.isfinite(v) else None for g, v in sorted(self.thresholds.items())},
            "correct": self.correct,
            "rejected": self.rejected,
            "wrong": self.wrong,
            "false_accepts": self.false_accepts,
            "noise": self.noise,
        }


def operating_curve(
    scores: Sequence[Scored], gestures: Sequence[str], costs: Sequence[float] = (0.5, 1, 2, 4, 8, 16, 32, 64, 128)
) -> list[OperatingPoint]:
    """The operating points for a sweep of error costs (cheap errors first)."""
    points = []
    for c in costs:
        thr = choose_thresholds(scores, gestures, c)
        points.append(_point(c, thr, summarise_scores(scores, thr)))
    return points


def acceptance_curve(
    scores: Sequence[Scored],
    gestures: Sequence[str],
    costs: Sequence[float] = (0.5, 1, 2, 4, 8, 16, 32, 64, 128),
    *,
    max_ratio: float | None = None,
) -> list[tuple[OperatingPoint, AcceptanceModel]]:
    """The operating points of acceptance models fitted at a sweep of error costs, with the
    models; an operating point's ``thresholds`` are then the models' cuts."""
    out = []
    for c in costs:
        model = fit_acceptance(scores, gestures, c, max_ratio=max_ratio)
        summ = summarise_decisions(scores, partial(decide, model=model, thresholds={}))
        out.append((_point(c, {g: m.cut for g, m in model.models.items()}, summ), model))
    return out


def _point(cost: float, thresholds: dict[str, float], summ: dict[str, dict[str, float]]) -> OperatingPoint:
    return OperatingPoint(
        cost=float(cost),
        thresholds=thresholds,
        correct={p: v["correct"] for p, v in summ.items()},
        rejected={p: v["rejected"] for p, v in summ.items()},
        wrong={p: v["wrong"] for p, v in summ.items()},
        false_accepts={p: v["false_accepts"] for p, v in summ.items()},
        noise={p: int(v["noise"]) for p, v in summ.items()},
    )


def nested_decisions(
    scores: Sequence[Scored],
    gestures: Sequence[str],
    cost: float = DEFAULT_COST,
    *,
    depth: int = DEPTH,
    max_ratio: float | None = None,
) -> dict[str, dict[str, float]]:
    """:func:`summarise_decisions` of acceptance models judged on divers their fit never saw:
    each fold's scores decided by models fitted (:func:`fit_acceptance`) on the other folds'.

    The scores are already held out from the references; this holds them out from the models
    too, so the rates are what the fitting does for a new fold, not how well it fits its own
    data. With a single fold there is nothing to fit on and every match is refused."""
    models = fold_models(scores, gestures, cost, depth=depth, max_ratio=max_ratio)
    return summarise_decisions(scores, lambda s: decide(s, models[s.fold], {}))


def fold_models(
    scores: Sequence[Scored],
    gestures: Sequence[str],
    cost: float = DEFAULT_COST,
    *,
    depth: int = DEPTH,
    max_ratio: float | None = None,
) -> dict[str, AcceptanceModel]:
    """Per fold of ``scores``, the acceptance models fitted (:func:`fit_acceptance`) on the
    other folds' scores: what :func:`nested_decisions` decides each fold by."""
    return {
        f: fit_acceptance([s for s in scores if s.fold != f], gestures, cost, depth=depth, max_ratio=max_ratio)
        for f in sorted({s.fold for s in scores})
    }


def ratio_curve(
    scores: Sequence[Scored], gestures: Sequence[str], ratios: Sequence[float], cost: float = DEFAULT_COST
) -> list[dict[str, Any]]:
    """Per ratio test of the acceptance model (``AcceptanceModel.max_ratio``): the nested rates
    (:func:`nested_decisions`) and their :func:`objective` at ``cost``. The scores must record
    their rivals' errors (as :func:`score_samples` does)."""
    out = []
    for r in ratios:
        n = nested_decisions(scores, gestures, cost, max_ratio=r)
        out.append({"max_ratio": float(r), "objective": round(objective(n, cost), 6), "nested": n})
    return out
