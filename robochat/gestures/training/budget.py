"""The acceptance model's default point, chosen by a false-accept budget (issue 11).

The acceptance models (:mod:`robochat.gestures.acceptance`) are fitted at an error cost
(:data:`robochat.gestures.training.calibrate.DEFAULT_COST`): each cut maximises accepted-and-correct
minus the cost times the errors on the calibration folds' own scores. The issue's targets are
stated differently, as a limit on false accepts (at most one non-gesture in 50) with as many
gestures accepted as that allows. The budget point follows that statement on the rates a
diver the fit never saw would meet (*nested*, :func:`robochat.gestures.training.curves.nested_decisions`):

- every fold is decided by models fitted on the other folds (:func:`~robochat.gestures.training.curves.fold_models`);
- a gesture's cut is lowered by whole steps of :data:`STEP` (score units) in every fold's
  model at once, the move that adds most accepted-and-correct per step first (a move may jump
  1, 2 or 4 steps, across a plateau), as long as no population's nested false accepts nor
  wrong gestures exceed the budget;
- it stops when no move adds any, or after :data:`MAX_MOVES` moves.

The shipped models are the ones fitted on every fold at the cost, with the same offsets
added to their cuts (:func:`shifted`). The default budget, :data:`BUDGET`, is half of the
targets' limit: the nested rates are measured on the calibration divers, and a diver unlike
all of them should still find the limit unspent.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

from robochat.gestures.acceptance import AcceptanceModel
from robochat.gestures.training.calibrate import DEFAULT_COST, Scored, decide, summarise_decisions
from robochat.gestures.training.curves import fold_models

__all__ = ["BUDGET", "BUDGETS", "MAX_MOVES", "STEP", "BudgetPoint", "budget_point", "shifted"]

#: The default budget: nested false accepts (and wrong gestures) per population at most this.
BUDGET = 0.01
#: The budgets the database records the operating curve at (``budget_curve`` in the calibration sidecar).
BUDGETS = (0.005, 0.01, 0.015, 0.02)
#: The step a cut is lowered by, in score units (the logistic score's log-odds).
STEP = 0.25
#: At most this many moves: each lowers one gesture's cut by 1, 2 or 4 steps.
MAX_MOVES = 64
_JUMPS = (1, 2, 4)


@dataclass(frozen=True)
class BudgetPoint:
    """The offsets added to each gesture's cut (<= 0; a gesture not named keeps its cut) and the
    nested rates per population they give (``summarise_decisions`` keys)."""

    budget: float
    offsets: dict[str, float] = field(default_factory=dict)
    nested: dict[str, dict[str, float]] = field(default_factory=dict)

    def to_json(self) -> dict[str, object]:
        return {
            "budget": self.budget,
            "offsets": {g: round(v, 6) for g, v in self.offsets.items()},
            "nested": {p: {k: round(v, 6) for k, v in r.items()} for p, r in self.nested.items()},
        }


def shifted(model: AcceptanceModel, offsets: Mapping[str, float]) -> AcceptanceModel:
    """``model`` with ``offsets[g]`` added to the cut of each gesture g it names."""
    return replace(
        model,
        models={g: replace(m, cut=m.cut + offsets.get(g, 0.0)) for g, m in model.models.items()},
    )


def budget_point(
    scores: Sequence[Scored],
    gestures: Sequence[str],
    budget: float = BUDGET,
    cost: float = DEFAULT_COST,
    *,
    folds: Mapping[str, AcceptanceModel] | None = None,
) -> BudgetPoint:
    """The cut offsets within ``budget`` (module docstring). ``folds``: the per-fold models at
    ``cost`` when already fitted (:func:`~robochat.gestures.training.curves.fold_models`).

    A start that already exceeds the budget is returned as it is, with no offsets: lowering a
    cut only accepts more."""
    if not 0.0 <= budget < 1.0:
        raise ValueError(f"budget must be in [0, 1), got {budget}")
    per_fold = dict(folds) if folds is not None else fold_models(scores, gestures, cost)

    def rates(offsets: Mapping[str, float]) -> dict[str, dict[str, float]]:
        moved = {f: shifted(m, offsets) for f, m in per_fold.items()}
        return summarise_decisions(scores, lambda s: decide(s, moved[s.fold], {}))

    def within(r: Mapping[str, Mapping[str, float]]) -> bool:
        return all(
            not (v["false_accepts"] > budget) and not (v["wrong"] > budget)  # nan (none of them): within
            for v in r.values()
        )

    def gained(r: Mapping[str, Mapping[str, float]]) -> float:
        return sum(v["correct"] for v in r.values() if not math.isnan(v["correct"]))

    offsets: dict[str, float] = {}
    now = rates(offsets)
    if not within(now):
        return BudgetPoint(budget, {}, now)
    movable = [g for g in gestures if all(g in m.models and math.isfinite(m.models[g].cut) for m in per_fold.values())]
    for _move in range(MAX_MOVES):
        best: tuple[float, dict[str, float], dict[str, dict[str, float]]] | None = None
        for g in movable:
            for k in _JUMPS:
                trial = {**offsets, g: offsets.get(g, 0.0) - k * STEP}
                r = rates(trial)
                per_step = (gained(r) - gained(now)) / k
                if within(r) and per_step > 1e-12 and (best is None or per_step > best[0]):
                    best = (per_step, trial, r)
        if best is None:
            break
        _gain, offsets, now = best
    return BudgetPoint(budget, offsets, now)
