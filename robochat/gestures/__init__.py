"""Gesture recognition (issue 4): ICP with temporal penalty, trimming and inverse matching.

This package is the runtime a dive loads: the modules at its top (observation, database, config,
variants, features, shapes, acceptance, recognizer, vocabulary) and its two stages,
:mod:`~robochat.gestures.prepare` and :mod:`~robochat.gestures.matching`. The offline tools live
in :mod:`~robochat.gestures.training`, :mod:`~robochat.gestures.sim`, :mod:`~robochat.gestures.data`
and :mod:`~robochat.gestures.evaluation`; ``import robochat.gestures`` loads none of them.

May import: :mod:`robochat.errors`, :mod:`robochat.fileio` and the shared root modules; nothing
else of robochat. The runtime never imports the offline subpackages.

The public API::

    from robochat.gestures import Recognizer, default_database, read_csv, default_vocabulary
    rec = Recognizer(default_database())
    result = rec.recognize(read_csv("drawing.csv"))   # falsy when no gesture
    tokens = result.tokens()  # e.g. ("9", "0", "ANGLE", "TURN_LEFT"); or result.tokens(my_vocabulary)
"""

from robochat.gestures.config import ICPConfig
from robochat.gestures.database import GestureDatabase, Reference
from robochat.gestures.features import Features
from robochat.gestures.observation import Observation, Sample, iter_dataset, read_csv, write_csv
from robochat.gestures.prepare.preprocess import GestureInputError
from robochat.gestures.recognizer import Recognition, Recognizer
from robochat.gestures.variants import VARIANTS
from robochat.gestures.vocabulary import Vocabulary, default_vocabulary, load_vocabulary

__all__ = [
    "GESTURES",
    "VARIANTS",
    "Features",
    "GestureDatabase",
    "GestureInputError",
    "ICPConfig",
    "Observation",
    "Recognition",
    "Recognizer",
    "Reference",
    "Sample",
    "Vocabulary",
    "default_database",
    "default_vocabulary",
    "iter_dataset",
    "load_vocabulary",
    "read_csv",
    "write_csv",
]

# The paper's six gestures, in this order (issue 4).
GESTURES: tuple[str, ...] = ("triangle", "square", "hourglass", "half_arrow", "two", "five")

_DEFAULT: GestureDatabase | None = None


def default_database() -> GestureDatabase:
    """The shipped database ``gestures/default_db.json`` (trained from the simulated divers)."""
    global _DEFAULT
    if _DEFAULT is None:
        from robochat._resources import shared_file

        _DEFAULT = GestureDatabase.load(shared_file("gestures", "default_db.json"))
    return _DEFAULT
