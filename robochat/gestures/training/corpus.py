"""The wide training set of the shipped database, its folds and its held-out calibration.

What the shipped ``gestures/default_db.json`` learns from (issue 11):

- the divers of :mod:`robochat.gestures.sim.simulate` (6 divers, seed 0: the database's old data);
- the training families of :mod:`robochat.gestures.sim.families` (:data:`TRAIN_FAMILIES`, 2 divers
  each, seed 0); the test families never train or calibrate anything;
- real pen strokes of the $1 unistroke logs (Wobbrock, Wilson & Li, UIST 2007), subjects
  :data:`PEN_TRAIN_SUBJECTS` only: their ``triangle`` and ``rectangle`` as ``triangle`` and
  ``square``, their 14 other classes as non-gestures. Subjects s05 and s06 (and s07-s11, not
  in this copy) never train or calibrate anything.

Calibration is leave-one-group-out (:func:`robochat.gestures.training.calibrate.held_out_scores`): one
fold per family, one for the old simulator's divers, one per $1 subject. Each fold is scored
by a database trained on all the others, and the thresholds are chosen on those scores.
"""

from __future__ import annotations

import re
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path

from robochat.errors import SourceError
from robochat.gestures.database import GestureDatabase
from robochat.gestures.observation import Sample, iter_dataset
from robochat.gestures.sim.families import TRAIN_FAMILIES, family_of, family_samples

__all__ = [
    "GESTURE_ORDER",
    "PEN_RENAME",
    "PEN_TEST_SUBJECTS",
    "PEN_TRAIN_SUBJECTS",
    "dollar_logs",
    "fold_of",
    "is_pen",
    "load_pen",
    "population_of",
    "sim_training_samples",
    "train_wide",
]

GESTURE_ORDER = ("triangle", "square", "hourglass", "half_arrow", "two", "five")
PEN_TRAIN_SUBJECTS = ("s01", "s02", "s03", "s04")
PEN_TEST_SUBJECTS = ("s05", "s06")
# The $1 classes that are gestures of the diver vocabulary.
PEN_RENAME = {"triangle": "triangle", "rectangle": "square"}
CLASSIC = {"users": 6, "samples_per_gesture": 10, "noise_per_user": 5, "seed": 0}
FAMILY_SETTINGS = {"divers": 2, "per_gesture": 6, "noise": 8, "seed": 0}
_PEN_USER = re.compile(r"s\d\d(-(slow|medium|fast))?$")


def is_pen(s: Sample) -> bool:
    return bool(_PEN_USER.match(s.user))


def population_of(s: Sample) -> str:
    return "pen" if is_pen(s) else "sim"


def fold_of(s: Sample) -> str:
    """The held-out group of a sample: a $1 subject, a family, or ``classic``."""
    if is_pen(s):
        return s.user[:3]
    if s.user.startswith("diver"):
        return "classic"
    return family_of(s.user)


def dollar_logs(datasets: Path | None = None) -> Path:
    """The $1 logs folder (``$ROBOCHAT_DATASETS`` or ``../shared/datasets``); SourceError if absent."""
    import os

    if datasets is None:
        env = os.environ.get("ROBOCHAT_DATASETS")
        # Otherwise the nearest shared/datasets beside the checkout or one of its parents,
        # whatever the layout of the checkout (a clone, a worktree, an unpacked sdist).
        checkout = Path(__file__).resolve().parents[3]
        near = [d / "shared" / "datasets" for d in checkout.parents]
        datasets = Path(env) if env else next((p for p in near if p.is_dir()), near[0])
    logs = datasets / "dollar1-unistroke" / "xml_logs"
    if not logs.is_dir():
        raise SourceError(
            f"{logs}: the $1 unistroke logs are not there; the shipped database is trained on "
            "them (set ROBOCHAT_DATASETS to the folder holding dollar1-unistroke/)"
        )
    return logs


def load_pen(subjects: Sequence[str], datasets: Path | None = None) -> list[Sample]:
    """The $1 samples of ``subjects`` (``s01`` ...; each subject's speeds as users ``s01-fast`` ...),
    ``triangle`` and ``rectangle`` renamed to the vocabulary, the other classes as ``_<name>``."""
    from robochat.gestures.data.importers import import_dollar_xml

    logs = dollar_logs(datasets)
    out: list[Sample] = []
    with tempfile.TemporaryDirectory(prefix="robochat-pen-") as tmp:
        for sub in subjects:
            src = [p for p in sorted(logs.iterdir()) if p.is_dir() and p.name.split(" ")[0] == sub]
            if not src:
                raise SourceError(f"{logs}: no folder for subject {sub}")
            import_dollar_xml(src[0], Path(tmp) / sub)
            for s in iter_dataset(Path(tmp) / sub):
                g = PEN_RENAME.get(s.gesture, "_" + s.gesture)
                out.append(replace(s, gesture=g, path=Path(s.user, s.gesture, s.path.name)))
    return out


def sim_training_samples() -> list[Sample]:
    """The simulated training divers: the old simulator's six and the training families."""
    from robochat.gestures.sim.simulate import generate_dataset

    with tempfile.TemporaryDirectory(prefix="robochat-sim-") as tmp:
        generate_dataset(tmp, **CLASSIC)
        classic = [replace(s, path=Path(s.user, s.gesture, s.path.name)) for s in iter_dataset(tmp)]
    return classic + family_samples(TRAIN_FAMILIES, **FAMILY_SETTINGS)


def _ordered(samples: Sequence[Sample]) -> list[Sample]:
    order = {g: i for i, g in enumerate(GESTURE_ORDER)}
    return sorted(samples, key=lambda s: (order.get(s.gesture, len(order)), s.user, str(s.path)))


def train_wide(
    per_gesture: int = 3, meta: dict[str, object] | None = None, *, matching: Mapping[str, object] | None = None
) -> Callable[[Sequence[Sample]], GestureDatabase]:
    """A trainer for :func:`held_out_scores`: the pen non-gestures are left out of training
    (they only calibrate, which the held-out scores do), everything else trains. ``matching``:
    config fields that change only how the trained references are matched (the vertex chains,
    ``vertex_weight`` ...), set on every database it trains, so that held-out scores and
    calibration see that matching."""
    from robochat.gestures.training.train import train_database

    def train(samples: Sequence[Sample]) -> GestureDatabase:
        use = [s for s in samples if not (is_pen(s) and not s.is_gesture)]
        db = train_database(_ordered(use), per_gesture=per_gesture, meta=dict(meta or {}))
        return replace(db, config=replace(db.config, **matching)) if matching else db  # type: ignore[arg-type]

    return train
