"""Regenerate the shipped default database ``gestures/default_db.json``.

    python -m robochat.gestures.training.default [--out gestures/default_db.json] [--per-gesture K]
                                              [--cost C] [--budget B] [--scores FILE.json]
                                              [--vertex-weight W] [--vertex-evidence weighed|icp]

It reads **real pen strokes**: the $1 unistroke logs (Wobbrock, Wilson & Li, UIST 2007),
subjects s01-s04, from ``$ROBOCHAT_DATASETS`` or ``../shared/datasets``
(``dollar1-unistroke/xml_logs``), and stops with an error naming the folder when they are
absent. The rest is simulated and regenerated here (:mod:`robochat.gestures.training.corpus` lists the
whole training set). Steps, all deterministic:

1. held-out scores: one database per fold (a family of simulated divers, the old simulator's
   divers, a $1 subject), trained on all the other folds, scores the fold's samples
   (:func:`robochat.gestures.training.calibrate.held_out_scores`); ``--scores`` caches them;
2. the final database, trained on everything (``--per-gesture`` references per gesture);
3. its per-gesture thresholds and its acceptance model (:mod:`robochat.gestures.acceptance`),
   both fitted on the held-out scores at error cost ``--cost``
   (:data:`robochat.gestures.training.calibrate.DEFAULT_COST`), and both operating curves recorded in
   the calibration sidecar ``default_db.calibration.json`` (``curve``, ``acceptance_curve``:
   :mod:`robochat.gestures.training.sidecar`); each point of the acceptance
   curve also says what models fitted without a fold do on it (``nested``,
   :func:`robochat.gestures.training.curves.nested_decisions`);
4. the acceptance model's own ratio test (``AcceptanceModel.max_ratio``), the one of
   :data:`MODEL_RATIOS` with the best nested objective (the sidecar's ``ratio_curve``,
   ``model_max_ratio``);
5. the cuts of the acceptance model lowered within a false-accept budget on those nested rates
   (``--budget``, :mod:`robochat.gestures.training.budget`), recorded as ``meta["calibration"]``
   ``budget`` and ``cut_offsets``, and the sidecar's ``budget_curve`` (the same at every budget of
   :data:`robochat.gestures.training.budget.BUDGETS`).

With ``--vertex-weight`` every database of steps 1-2 matches with the vertex chains
(:mod:`robochat.gestures.matching.vertex_rank`), so that everything is calibrated on that
matching (a ``--scores`` cache is only valid for the matching it was made with).

It takes about seven minutes on one core of the machine in docs/performance.md.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

from robochat._resources import shared_file
from robochat.errors import SourceError
from robochat.gestures.database import GestureDatabase
from robochat.gestures.training.budget import BUDGET, BUDGETS, budget_point, shifted
from robochat.gestures.training.calibrate import (
    DEFAULT_COST,
    Scored,
    apply_thresholds,
    choose_thresholds,
    fit_acceptance,
    held_out_scores,
)
from robochat.gestures.training.corpus import (
    CLASSIC,
    FAMILY_SETTINGS,
    PEN_TRAIN_SUBJECTS,
    fold_of,
    load_pen,
    population_of,
    sim_training_samples,
    train_wide,
)
from robochat.gestures.training.curves import (
    acceptance_curve,
    fold_models,
    nested_decisions,
    operating_curve,
    ratio_curve,
)
from robochat.gestures.training.sidecar import save_with_sidecar

__all__ = ["DEFAULT_PER_GESTURE", "build_default", "held_out", "main"]

DEFAULT_PER_GESTURE = 3
#: The ratio tests the acceptance model may be fitted under (``AcceptanceModel.max_ratio``; 1 is
#: none): the one whose nested objective is best is kept (the first of equals).
MODEL_RATIOS = (0.5, 0.6, 0.7, 0.8, 1.0)


def _meta() -> dict[str, object]:
    return {
        "trained_from": "robochat.gestures.training.corpus",
        "simulation": CLASSIC,
        "families": FAMILY_SETTINGS,
        "pen": {
            "source": "$1 unistroke logs (Wobbrock, Wilson & Li, UIST 2007)",
            "subjects": list(PEN_TRAIN_SUBJECTS),
            "as": {"triangle": "triangle", "rectangle": "square"},
        },
    }


def held_out(
    per_gesture: int = DEFAULT_PER_GESTURE, *, progress: bool = False, matching: dict[str, object] | None = None
) -> tuple[list, list[Scored]]:  # type: ignore[type-arg]
    """The training samples and their held-out scores (``matching``: see :func:`train_wide`)."""
    samples = sim_training_samples() + load_pen(PEN_TRAIN_SUBJECTS)
    say = (lambda f: print(f"held-out fold {f}", file=sys.stderr, flush=True)) if progress else None
    train = train_wide(per_gesture, matching=matching)
    scores = held_out_scores(samples, fold_of, train, population=population_of, progress=say)
    return samples, scores


def build_default(
    *,
    per_gesture: int = DEFAULT_PER_GESTURE,
    cost: float = DEFAULT_COST,
    budget: float = BUDGET,
    scores: list[Scored] | None = None,
    samples: list | None = None,
    progress: bool = False,  # type: ignore[type-arg]
    matching: dict[str, object] | None = None,
) -> GestureDatabase:
    """Train and calibrate the default database (same result every run); ``matching``: config
    fields for how its references are matched, calibrated with (:func:`train_wide`)."""
    if samples is None or scores is None:
        samples, scores = held_out(per_gesture, progress=progress, matching=matching)
    if any(math.isnan(c.rival_error) for s in scores for c in s.candidates):
        raise SourceError("the held-out scores do not record their rivals' errors (an older --scores cache?): rescore")
    db = train_wide(per_gesture, _meta(), matching=matching)(samples)
    thr = choose_thresholds(scores, db.gestures, cost)
    curve = [p.to_json() for p in operating_curve(scores, db.gestures)]
    ratios = ratio_curve(scores, db.gestures, MODEL_RATIOS, cost)
    ratio = max(ratios, key=lambda p: p["objective"])["max_ratio"]
    folds = fold_models(scores, db.gestures, cost, max_ratio=ratio)
    points = [budget_point(scores, db.gestures, b, cost, folds=folds) for b in sorted({*BUDGETS, budget})]
    chosen = next(p for p in points if p.budget == budget)
    db = apply_thresholds(
        db,
        thr,
        method="held-out (leave one family / subject out)",
        cost=cost,
        folds=sorted({s.fold for s in scores}),
        curve=curve,
        acceptance_curve=[
            {**p.to_json(), "acceptance": m.to_json(),
             "nested": nested_decisions(scores, db.gestures, p.cost, max_ratio=ratio)}
            for p, m in acceptance_curve(scores, db.gestures, max_ratio=ratio)
        ],  # fmt: skip
        model_max_ratio=ratio,
        ratio_curve=ratios,
        budget=budget,
        cut_offsets=chosen.offsets,
        budget_curve=[p.to_json() for p in points],
    )
    model = fit_acceptance(scores, db.gestures, cost, max_ratio=ratio)
    return replace(db, acceptance=shifted(model, chosen.offsets))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(shared_file("gestures", "default_db.json")))
    ap.add_argument("--per-gesture", type=int, default=DEFAULT_PER_GESTURE)
    ap.add_argument("--cost", type=float, default=DEFAULT_COST, help="error cost of the operating point")
    ap.add_argument("--budget", type=float, default=BUDGET,
                    help="nested false accepts allowed per population, in [0, 1)")  # fmt: skip
    ap.add_argument("--scores", help="cache of the held-out scores (JSON; read if present, else written)")
    ap.add_argument("--vertex-weight", type=float, default=0.0,
                    help="match with the vertex chains at this weight (ICPConfig.vertex_weight; 0: off)")  # fmt: skip
    ap.add_argument("--vertex-evidence", choices=("weighed", "icp"), default="weighed")  # fmt: skip
    args = ap.parse_args(argv)
    vertex = {"vertex_weight": args.vertex_weight, "vertex_evidence": args.vertex_evidence}
    matching: dict[str, object] | None = vertex if args.vertex_weight else None
    if not 0.0 <= args.budget < 1.0:
        ap.error(f"--budget must be in [0, 1), got {args.budget:g}")
    try:
        scores = None
        if args.scores and Path(args.scores).is_file():
            scores = [Scored.from_json(d) for d in json.loads(Path(args.scores).read_text())]
            samples = sim_training_samples() + load_pen(PEN_TRAIN_SUBJECTS)
        else:
            samples, scores = held_out(args.per_gesture, progress=True, matching=matching)
            if args.scores:
                Path(args.scores).write_text(json.dumps([s.to_json() for s in scores]))
    except SourceError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        db = build_default(
            per_gesture=args.per_gesture, cost=args.cost, budget=args.budget, scores=scores, samples=samples,
            matching=matching,
        )
    except SourceError as exc:
        print(f"error: {args.scores}: {exc}", file=sys.stderr)
        return 2
    save_with_sidecar(db, args.out)  # the curves beside it (training/sidecar.py), not loaded by a dive
    print(
        f"wrote {args.out}: {len(db.references)} references, thresholds "
        + ", ".join(f"{g} {v:.5f}" for g, v in db.thresholds.items())
        + f"; trained on simulated divers and $1 subjects {', '.join(PEN_TRAIN_SUBJECTS)}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
