"""Offline: training, enrolment and calibration of gesture databases; never loaded by a dive.

``train`` (:func:`train_database`: the phases in order), ``select`` (prepare, medoids, windows),
``variants`` (orientation, variant cross-check, handedness), ``pairwise`` (error matrices),
``enrol`` (a diver's own samples), ``calibrate``, ``curves`` and ``budget`` (acceptance from
held-out scores; ``sidecar`` keeps the curves beside the database), ``corpus`` (the shipped
database's training data) and ``default``
(``python -m robochat.gestures.training.default`` regenerates ``gestures/default_db.json``).

May import: everything in :mod:`robochat.gestures` (runtime, ``sim``, ``data``) and
:mod:`robochat.errors`; nothing in the runtime imports this package.
"""

from robochat.gestures.training.train import train_database

__all__ = ["train_database"]
