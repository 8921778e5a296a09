"""Data sources and source-held-out training for ``benchmarks/generalisation.py``.

A *source* is one way of getting gestures: each of the two simulators
(:mod:`robochat.gestures.sim.simulate`, "classic"; :mod:`robochat.gestures.sim.families`),
the real $1 pen strokes and the real 3DTCGS mid-air set. :func:`calibrated` trains a
database on one or more sources and fits its thresholds and acceptance model on scores held
out *within* those sources (folds of divers), so that nothing about the test source enters
any choice.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from robochat.errors import SourceError
from robochat.gestures.acceptance import AcceptanceModel
from robochat.gestures.database import GestureDatabase
from robochat.gestures.observation import Sample, iter_dataset
from robochat.gestures.sim.families import FAMILIES, family_of, family_samples
from robochat.gestures.sim.simulate import generate_dataset
from robochat.gestures.training.calibrate import (
    DEFAULT_COST,
    Scored,
    choose_thresholds,
    fit_acceptance,
    score_samples,
)
from robochat.gestures.training.corpus import load_pen, train_wide
from robochat.gestures.training.curves import ratio_curve

__all__ = ["Calibrated", "calibrated", "classic", "families", "midair", "pen", "score_with"]

#: The ratio tests the acceptance model may take (as the shipped database's training).
RATIOS = (0.5, 0.6, 0.7, 0.8, 1.0)
#: Folds of each simulator's training divers for the held-out calibration.
FOLDS = 3
PER_GESTURE = 3


def classic(seed: int, users: int, per_gesture: int, noise: int) -> list[Sample]:
    """``generate_dataset`` divers (the old simulator), paths relative to the dataset."""
    with tempfile.TemporaryDirectory(prefix="robochat-gen-") as tmp:
        generate_dataset(tmp, users=users, samples_per_gesture=per_gesture, noise_per_user=noise, seed=seed)
        return [replace(s, path=Path(f"c{seed}", s.user, s.gesture, s.path.name)) for s in iter_dataset(tmp)]


def families(seed: int, divers: int, per_gesture: int, noise: int) -> list[Sample]:
    """One or more divers of every family of the families simulator."""
    got = family_samples(FAMILIES, divers=divers, per_gesture=per_gesture, noise=noise, seed=seed)
    return [replace(s, path=Path(f"f{seed}", s.path)) for s in got]


def pen(subjects: Sequence[str]) -> list[Sample]:
    """The $1 pen strokes of ``subjects``: triangles and rectangles as the vocabulary's
    triangle and square, the 14 other classes as non-gestures (SourceError when absent)."""
    return load_pen(subjects)


def _datasets() -> Path:
    env = os.environ.get("ROBOCHAT_DATASETS")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parents[1]
    near = [d / "shared" / "datasets" for d in here.parents]
    return next((p for p in near if p.is_dir()), near[0])


def midair() -> list[Sample]:
    """3DTCGS (13 people, mid-air, Leap Motion): triangle and rectangle as triangle and
    square, the other 24 classes as non-gestures; unpacked into a temporary folder."""
    from robochat.gestures.data.importers import import_midair_json

    archive = _datasets() / "midair-3d-trajectories" / "3DTCGS.tar.xz"
    if not archive.is_file():
        raise SourceError(f"{archive}: the 3DTCGS archive is not there (set ROBOCHAT_DATASETS)")
    rename = {"triangle": "triangle", "rectangle": "square"}
    with tempfile.TemporaryDirectory(prefix="robochat-midair-") as tmp:
        import_midair_json(archive, tmp)
        return [replace(s, gesture=rename.get(s.gesture, "_" + s.gesture)) for s in iter_dataset(tmp)]


def fold_of(s: Sample) -> str:
    """The calibration fold of a training sample: its simulator and a group of its divers."""
    if s.user.startswith("diver"):
        return f"classic-{int(s.user.removeprefix('diver')) % FOLDS}"
    return f"families-{FAMILIES.index(family_of(s.user)) % FOLDS}"


Method = Callable[[GestureDatabase], GestureDatabase]


@dataclass(frozen=True)
class Calibrated:
    """A database trained on some sources, its fold databases, and per method its calibration."""

    db: GestureDatabase
    folds: dict[str, GestureDatabase]
    samples: tuple[Sample, ...]


def trained(samples: Sequence[Sample], name: str, cache: Path | None = None) -> GestureDatabase:
    """The database trained on ``samples`` (kept in ``cache`` as ``name``.json when given:
    the data are deterministic, so a cached database is the one training would give)."""
    path = cache / f"{name}.json" if cache is not None else None
    if path is not None and path.is_file():
        return GestureDatabase.load(path)
    print(f"  training {name}", file=sys.stderr, flush=True)
    db = train_wide(PER_GESTURE)(samples)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        db.save(path)
    return db


def calibrated(samples: Sequence[Sample], name: str, cache: Path | None = None) -> Calibrated:
    """Train the database on ``samples`` and one per fold (:func:`fold_of`) on the others."""
    folds = {}
    for f in sorted({fold_of(s) for s in samples}):
        folds[f] = trained([s for s in samples if fold_of(s) != f], f"{name}-without-{f}", cache)
    return Calibrated(trained(samples, name, cache), folds, tuple(samples))


def score_with(db: GestureDatabase, method: Method, samples: Sequence[Sample], population: str) -> list[Scored]:
    """``samples`` scored by ``db`` matched as ``method`` matches (no threshold yet)."""
    return score_samples(method(db), samples, population=population)


def held_out(cal: Calibrated, method: Method) -> list[Scored]:
    """Every training sample scored by the fold database that never saw it."""
    out: list[Scored] = []
    for f, db in cal.folds.items():
        mine = [s for s in cal.samples if fold_of(s) == f]
        out += [replace(s, fold=f) for s in score_with(db, method, mine, "sim")]
    return out


def fit(scores: Sequence[Scored], gestures: Sequence[str]) -> tuple[dict[str, float], AcceptanceModel]:
    """Thresholds and acceptance model from held-out scores, at the shipped cost; the model's
    ratio test the one of :data:`RATIOS` with the best nested objective (as shipped)."""
    ratios = ratio_curve(scores, gestures, RATIOS, DEFAULT_COST)
    ratio = max(ratios, key=lambda p: p["objective"])["max_ratio"]
    thr = choose_thresholds(scores, gestures, DEFAULT_COST)
    model = fit_acceptance(scores, gestures, DEFAULT_COST, max_ratio=ratio)
    return thr, model

