"""Enrolment: adapt a database to one diver from one to three samples per gesture (issue 11).

``robochat gestures enrol DIR --out DB.json [--db BASE.json]``. ``DIR`` holds one diver's
``<gesture>/*.csv`` in the native format (``_noise/*.csv``, optional: movements of theirs that
are not gestures). The base database (the shipped one by default) keeps its references, its
variant decisions and its calibrated thresholds; enrolment

1. adds each sample as a reference of its gesture: the window of the drawing (lead-in and
   lead-out cut as the recogniser would) that best matches the base references of that
   gesture, in the gesture's canonical frame as training places references;
2. recalibrates the thresholds for this diver: a gesture whose samples, each matched against
   the database without that sample's own reference (leave one out), are not all accepted by
   the base threshold gets its threshold raised to accept them with a margin, at most
   :data:`MAX_RAISE` times the base's; a sample even that would refuse raises nothing (a
   threshold raised part way would not bring it in, only loosen the gesture for the diver's
   accidental shapes). The diver's own non-gestures, when given, keep every threshold below
   their errors, as training does. A base with an acceptance model
   (:mod:`robochat.gestures.acceptance`) has its cuts lowered alike: at most as far as a
   match :data:`MAX_RAISE` times worse (its error and its gap) would lower a score.

A diver's own drawings then meet their own references, which is what makes an enrolled
database accept a distinctive style the base rejects. It takes well under a second per sample.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from robochat.errors import InputError, SourceError
from robochat.gestures.acceptance import AcceptanceModel, GestureModel
from robochat.gestures.database import GestureDatabase, Reference
from robochat.gestures.observation import Observation, read_csv
from robochat.gestures.prepare.preprocess import Prepared, Rejected
from robochat.gestures.recognizer import Recognizer
from robochat.gestures.training.collisions import check_collisions

__all__ = ["MAX_RAISE", "EnrolSample", "enrol", "read_enrolment"]

# A diver's threshold is never raised past this factor of the base's: the base was calibrated
# against non-gestures of many divers, enrolment sees only this diver's few gestures.
MAX_RAISE = 2.0
# The margin above the diver's worst leave-one-out error.
MARGIN = 1.25
# ... and the share of a non-gesture's error a threshold stays under (as training).
NOISE_MARGIN = 0.95


EnrolSample = tuple[str, str, Observation]  # (gesture or _noise, source name, observation)


def read_enrolment(folder: str | Path) -> list[EnrolSample]:
    """The samples of an enrolment folder ``<gesture>/*.csv``; SourceError if it is not a folder
    or holds none, DataFileError for a bad CSV."""
    root = Path(folder)
    if not root.is_dir():
        raise SourceError(f"{root}: not a folder (expected <DIR>/<gesture>/<sample>.csv)")
    out: list[EnrolSample] = []
    for sub in sorted(p for p in root.iterdir() if p.is_dir()):
        for f in sorted(sub.glob("*.csv")):
            out.append((sub.name, f"{sub.name}/{f.name}", read_csv(f)))
    if not out:
        raise SourceError(f"{root}: no samples (expected <DIR>/<gesture>/<sample>.csv)")
    return out


def _best_window(rec: Recognizer, obs: Observation, source: str) -> tuple[Prepared, float]:
    """The window of ``obs`` that best matches ``rec``'s references, and its error."""
    wins = rec.prepare(obs)
    if isinstance(wins, Rejected):
        raise InputError(f"{source}: not usable as a gesture sample: {wins.reason}")
    best: tuple[Prepared, float] | None = None
    for w in wins:
        e = rec.recognize_prepared((w,)).error
        if best is None or e < best[1]:
            best = (w, e)
    assert best is not None
    return best


def _frame(p: Prepared, gesture: str, db: GestureDatabase) -> tuple[float, bool]:
    """The new reference's frame in the gesture's canonical frame, as training computes it."""
    from robochat.gestures.shapes import GESTURE_PATHS
    from robochat.gestures.training.select import template
    from robochat.gestures.training.variants import reference_frame

    return reference_frame(p, template(gesture, GESTURE_PATHS, db.config), db.config)


def enrol(base: GestureDatabase, samples: Sequence[EnrolSample], *, diver: str = "") -> GestureDatabase:
    """``base`` adapted to one diver (module docstring). Raises InputError for a gesture the base
    does not know or a sample that is not usable."""
    gestures = [g for g, _s, _o in samples if not g.startswith("_")]
    unknown = sorted(set(gestures) - set(base.gestures))
    if unknown:
        raise InputError(
            f"gestures {unknown} are not in the base database (it knows {', '.join(base.gestures)}); "
            "train a database to add gestures"
        )
    if not gestures:
        raise InputError("no gesture samples to enrol (only non-gestures)")
    added = _added_references(base, samples, diver)
    db = replace(base, references=base.references + tuple(added))
    loo, loo_scores = _leave_one_out(base, samples, added)
    thresholds = {g: base.threshold_for(g) for g in base.gestures}
    report: dict[str, dict[str, object]] = {}
    for g, errs in loo.items():
        worst = max(errs)
        new = _raised(thresholds[g], errs)
        report[g] = {
            "base": round(thresholds[g], 6),
            "loo_max": round(worst, 6) if math.isfinite(worst) else None,
            "threshold": round(new, 6),
        }
        thresholds[g] = new
    acceptance, cuts = _adapt_cuts(base.acceptance, loo_scores)
    noise = [(s, o) for g, s, o in samples if g.startswith("_")]
    if noise:
        acceptance = _under_own_noise(db, thresholds, acceptance, noise, report, cuts)
    enrolled = replace(db, thresholds=thresholds, threshold=max(thresholds.values()), acceptance=acceptance)
    meta = dict(base.meta)
    meta["enrolment"] = {
        "diver": diver,
        "base": base.meta.get("trained_from", ""),
        "added": len(added),
        "samples": {g: gestures.count(g) for g in dict.fromkeys(gestures)},
        "noise": len(noise),
        "thresholds": report,
        **({"acceptance": cuts} if acceptance is not None else {}),
        "collisions": [p.to_json() for p in check_collisions(enrolled, samples).flagged],
    }
    return replace(enrolled, meta=meta)


def _added_references(base: GestureDatabase, samples: Sequence[EnrolSample], diver: str) -> list[Reference]:
    """One reference per gesture sample: its best window against the base's references of that
    gesture, in the base's reference frame, with the variants the base allows that gesture."""
    added: list[Reference] = []
    for g, source, obs in samples:
        if g.startswith("_"):
            continue
        own = GestureDatabase(
            references=base.by_gesture(g),
            config=base.config,
            threshold=math.inf,
            max_ratio=math.inf,
            gestures=(g,),
            handed=base.handed,
        )
        w, _e = _best_window(Recognizer(own, threshold=math.inf), obs, source)
        angle, mirrored = _frame(w, g, base)
        variants = tuple(dict.fromkeys(v for r in base.by_gesture(g) for v in r.variants))
        added.append(Reference(g, w.points, variants, f"enrol:{diver or 'diver'}/{source}", angle, mirrored))
    return added


def _leave_one_out(
    base: GestureDatabase, samples: Sequence[EnrolSample], added: Sequence[Reference]
) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """Each gesture sample against the database without its own reference: per gesture the
    errors (inf where another gesture matched best) and the model's scores (-inf: none)."""
    loo: dict[str, list[float]] = {}
    loo_scores: dict[str, list[float]] = {}
    models = base.acceptance.models if base.acceptance is not None else {}
    # The ratio test the recogniser will apply: the model's own, where it has one. (The leave-
    # one-out errors of the thresholds are the best match's, whatever the ratio.)
    ratio = base.acceptance.ratio(base.max_ratio) if base.acceptance is not None else base.max_ratio
    for k, (g, _source, obs) in enumerate(s for s in samples if not s[0].startswith("_")):
        others = base.references + tuple(r for j, r in enumerate(added) if j != k)
        rec = Recognizer(replace(base, references=others), threshold=math.inf, max_ratio=ratio)
        r, weighed = rec.weigh(obs)
        loo.setdefault(g, []).append(r.error if r.best == g else math.inf)
        if g in models:
            mine = [c for c in weighed if c.gesture == g and c.passes_ratio]
            loo_scores.setdefault(g, []).append(models[g].score(mine[0].evidence) if mine else -math.inf)
    return loo, loo_scores


def _under_own_noise(
    db: GestureDatabase,
    thresholds: dict[str, float],
    acceptance: AcceptanceModel | None,
    noise: Sequence[tuple[str, Observation]],
    report: dict[str, dict[str, object]],
    cuts: dict[str, dict[str, object]],
) -> AcceptanceModel | None:
    """The diver's own non-gestures stay refused: thresholds (in place) and the adapted cuts
    (returned) held under them, noted in ``report`` and ``cuts``."""
    rec = Recognizer(replace(db, thresholds=thresholds), threshold=math.inf, max_ratio=db.max_ratio)
    for source, o in noise:
        r = rec.recognize(o)
        if r.gesture is not None and r.error <= thresholds[r.gesture]:
            thresholds[r.gesture] = r.error * NOISE_MARGIN
            report.setdefault(r.gesture, {})["noise_limited"] = source
    if acceptance is None:
        return None
    models = dict(acceptance.models)
    adapted = Recognizer(replace(db, thresholds=thresholds, acceptance=acceptance))
    for source, o in noise:
        r = adapted.recognize(o)
        if r.gesture is not None and "score" in r.evidence:
            gm = models[r.gesture]
            models[r.gesture] = replace(gm, cut=r.evidence["score"] + _error_units(gm, 1 / NOISE_MARGIN))
            cuts.setdefault(r.gesture, {})["noise_limited"] = source
    return replace(acceptance, models=models)


def _raised(threshold: float, errors: Sequence[float]) -> float:
    """``threshold`` raised to accept the diver's leave-one-out ``errors`` with MARGIN, at most
    to MAX_RAISE times it. An error even that would refuse raises nothing: a threshold raised
    part way would not bring the sample in, only loosen the gesture for the diver's accidental
    shapes (as the cuts, :func:`_adapt_cuts`)."""
    within = [e for e in errors if e * MARGIN <= MAX_RAISE * threshold]
    return max(threshold, max(within, default=0.0) * MARGIN)


def _error_units(gm: GestureModel, factor: float) -> float:
    """How much ``gm``'s score falls when the match gets ``factor`` times worse: its error and
    its gap both ``factor`` times larger, the rest unchanged."""
    fall = 0.0
    for name in ("log_error", "log_gap"):
        if name in gm.features:
            i = gm.features.index(name)
            fall += max(-gm.weights[i], 0.0) / gm.scale[i] * math.log(factor)
    return fall


def _adapt_cuts(
    acceptance: AcceptanceModel | None, loo_scores: dict[str, list[float]]
) -> tuple[AcceptanceModel | None, dict[str, dict[str, object]]]:
    """The acceptance model adapted to the diver as the thresholds are: a gesture whose samples'
    leave-one-out scores are not all above its cut gets its cut lowered under the lowest, by
    the score a match MARGIN times worse would lose, and never by more than a match MAX_RAISE
    times worse would lose (:func:`_error_units`); a sample beyond that lowers nothing."""
    if acceptance is None:
        return None, {}
    models = dict(acceptance.models)
    report: dict[str, dict[str, object]] = {}
    for g, got in loo_scores.items():
        gm = models[g]
        worst = min(got)
        new = gm.cut
        floor = gm.cut - _error_units(gm, MAX_RAISE)
        # A sample that even the lowest cut would refuse is not brought in by lowering the
        # cut part way: that only loosens it for the diver's accidental shapes.
        within = [v for v in got if math.isfinite(v) and v - _error_units(gm, MARGIN) >= floor]
        if within and math.isfinite(gm.cut) and min(within) - _error_units(gm, MARGIN) < gm.cut:
            new = min(within) - _error_units(gm, MARGIN)
        report[g] = {
            "base": round(gm.cut, 6) if math.isfinite(gm.cut) else None,
            "loo_min": round(worst, 6) if math.isfinite(worst) else None,
            "cut": round(new, 6) if math.isfinite(new) else None,
        }
        models[g] = replace(gm, cut=new)
    return replace(acceptance, models=models), report
