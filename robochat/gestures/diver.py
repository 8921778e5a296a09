"""An enrolled diver's own references and the limits fitted to that diver (issue 24).

The paper says of its acceptance threshold: "this threshold is very user-dependent". The
base database's thresholds and acceptance model are calibrated on many divers' matches to
many divers' references; a diver whose drawings are unlike them is refused even where their
drawing matches *their own* enrolled reference far better than anything else. An enrolled
database therefore carries a :class:`DiverProfile`: when the recogniser's decision (the
thresholds, the ratio test, the acceptance model) refuses the best-ranked gesture, the
diver's own route accepts it all the same if

- its best match among the diver's own references (``Reference.source`` ``enrol:...``) has an
  error at most the gesture's ``limits`` entry (fitted at enrolment: a multiple of the largest
  error of the diver's samples against their other samples' references, leave one out), and
- that error is at most ``ratio`` times the error of the best other gesture (the recogniser's
  ratio-test rival): the diver's own reference fits many times better than anything else.

Both numbers were chosen on held-out divers and people (docs/gestures.md, "Enrolment"); the
route can only accept what the base refused, never refuse what it accepted.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robochat.fileio import finite_number
from robochat.gestures.matching.candidates import first_least

__all__ = ["ENROLLED", "DiverProfile", "is_own", "own_best"]

#: The ``source`` prefix of a reference enrolled from a diver's sample.
ENROLLED = "enrol:"


def is_own(source: str) -> bool:
    """Whether a reference of this ``source`` was enrolled from the diver's own sample."""
    return source.startswith(ENROLLED)


def own_best(errors: np.ndarray, own: np.ndarray) -> int | None:
    """The candidate of least finite error among the diver's own (``errors``, ``own`` shape
    (C,): each candidate's error and whether its reference is the diver's); None: none."""
    mine = np.flatnonzero(own & np.isfinite(errors))
    if not len(mine):
        return None
    return int(mine[first_least(errors[mine])])


@dataclass(frozen=True)
class DiverProfile:
    """The own route of one enrolled diver (module docstring). ``limits``: per gesture, the
    largest own-reference error accepted (a gesture without an entry has no own route)."""

    name: str
    ratio: float
    limits: Mapping[str, float] = field(default_factory=dict)

    def accepts(self, gesture: str, own_error: float, rival_error: float) -> bool:
        """The own route's verdict on a match of ``gesture`` to the diver's own reference."""
        limit = self.limits.get(gesture)
        if limit is None or not math.isfinite(own_error):
            return False
        return own_error <= limit and own_error <= self.ratio * rival_error

    def margin(self, gesture: str, own_error: float) -> float:
        """ln(limit / error): how far inside its limit an accepted own match is."""
        return math.log(self.limits[gesture] / own_error) if own_error > 0 else math.inf

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "ratio": float(f"{self.ratio:.10g}"),
            "limits": {g: float(f"{v:.10g}") for g, v in self.limits.items()},
        }

    @classmethod
    def from_json(cls, data: Any, where: str = "diver") -> DiverProfile:
        """Raises ValueError naming ``where`` and the key that is wrong."""
        if not isinstance(data, dict):
            raise ValueError(f"'{where}' must be an object with 'name', 'ratio' and 'limits'")
        name, ratio, limits = data.get("name", ""), data.get("ratio"), data.get("limits", {})
        if not isinstance(name, str):
            raise ValueError(f"{where}.name must be a string")
        if not (finite_number(ratio) and 0 < ratio <= 1):
            raise ValueError(f"{where}.ratio must be a number in (0, 1], got {str(ratio)[:40]}")
        if not isinstance(limits, dict) or not all(finite_number(v) and v > 0 for v in limits.values()):
            raise ValueError(f"{where}.limits must map gesture names to numbers > 0")
        return cls(name, float(ratio), {str(g): float(v) for g, v in limits.items()})
