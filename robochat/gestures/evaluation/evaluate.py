"""Evaluation of gesture recognisers on datasets, and the $1 paper's user-dependent protocol.

A dataset is ``<root>/<user>/<gesture>/<sample>.csv``; folders starting with ``_`` hold
non-gestures, which must be rejected. Every recogniser is seen through one small interface,
a *classifier* ``Observation -> Guess``, so RoboChat's ICP recogniser, the clean-room $1 and
dollarpy ($P) are measured by the same code (``benchmarks/gesture_accuracy.py``).

Summary numbers (:class:`Summary`, JSON keys exactly ``top1, top2, n, rejected,
false_accepts, ms_median, per_user, per_gesture``):

- ``n``: gesture samples tested (non-gestures are not counted in ``n``);
- ``top1``: fraction of the n accepted *and* named correctly;
- ``top2``: fraction of the n whose gesture is among the two best-ranked gestures, accepted
  or not (so top2 >= top1);
- ``rejected``: fraction of the n rejected (no gesture);
- ``false_accepts``: number of non-gesture samples accepted as some gesture;
- ``ms_median``: median wall time of one recognition, in milliseconds;
- ``per_user`` / ``per_gesture``: the same numbers per group (``per_gesture`` also has
  ``confused``: accepted wrong names with counts; ``runner_up``: the closest other gesture;
  ``handedness``: for datasets with a simulator manifest, the fraction of correct matches
  reporting the drawn handedness; and ``_noise`` for the non-gestures).

The parts: :mod:`robochat.gestures.evaluation.scoring` (classifiers, records, the summary),
:mod:`robochat.gestures.evaluation.protocol` (the $1 paper's user-dependent protocol) and
:mod:`robochat.gestures.evaluation.figures` (the paper's Fig. 6-9); this module evaluates a database on a
dataset folder and gives all their names in one place.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from robochat.gestures.evaluation.figures import threshold_sweep, write_report
from robochat.gestures.evaluation.protocol import Split, protocol_splits, run_protocol
from robochat.gestures.evaluation.scoring import (
    SUMMARY_KEYS,
    Classifier,
    Guess,
    Progress,
    Record,
    Summary,
    Trainer,
    classify_all,
    icp_trainer,
    load_samples,
    recognizer_classifier,
    summarise,
)

__all__ = [
    "SUMMARY_KEYS",
    "Classifier",
    "Guess",
    "Progress",
    "Record",
    "Split",
    "Summary",
    "Trainer",
    "classify_all",
    "evaluate_dataset",
    "icp_trainer",
    "load_samples",
    "protocol_splits",
    "recognizer_classifier",
    "run_protocol",
    "summarise",
    "threshold_sweep",
    "write_report",
]


def evaluate_dataset(database: Any, root: str | Path, *, config: Any = None, progress: bool | None = False) -> Summary:
    """Evaluate a :class:`robochat.gestures.GestureDatabase` on every sample of a dataset."""
    from robochat.gestures import Recognizer

    samples = load_samples(root)
    classify = recognizer_classifier(Recognizer(database, config))
    bar = Progress(len(samples), "eval", enabled=progress)
    try:
        records = classify_all(classify, samples, progress=bar)
    finally:
        bar.close()
    hands = _manifest_handedness(Path(root))
    if hands:
        records = [replace(r, handedness=hands.get(Path(r.path).resolve())) for r in records]
    return summarise(records)


def _manifest_handedness(root: Path) -> dict[Path, str]:
    """Drawn handedness per file from a simulated dataset's ``manifest.csv`` (empty if none)."""
    if not (root / "manifest.csv").is_file():
        return {}
    from robochat.gestures.sim.simulate import read_manifest

    return {(root / k).resolve(): v["handedness"] for k, v in read_manifest(root).items() if v.get("handedness")}
