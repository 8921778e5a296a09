"""What the recogniser says of one observation: :class:`Recognition`, its :class:`Verdict`, and
the :class:`Candidate` the decision weighs (issues 21 and 23: results in a module of their own).

The recogniser decides accept or reject (:mod:`robochat.gestures.recognizer`). A rejection is
not all alike to a diver, so the result also carries a three-way :class:`Verdict`, derived
from the decision's own data and never changing it:

* :attr:`Verdict.ACCEPTED`: a gesture was accepted;
* :attr:`Verdict.UNSURE`: rejected, but close to a gesture (``best``; ``rival`` the one it
  could not be told from, when the ratio test refused it);
* :attr:`Verdict.NOT_A_GESTURE`: rejected and far from every reference (a stray movement).

The rule (:func:`verdict_of`): rejected is NOT_A_GESTURE when nothing could be prepared or
matched; when the best candidate the decision weighed is at least :data:`FAR_ALONE` under
acceptance (``margin``: the acceptance model's score minus its cut, or the log of threshold
over error for a gesture without a model); or when every gesture's best error is above
:data:`FAR_ERROR_FACTOR` times its threshold *and* the margin is at least :data:`FAR_MARGIN`
under acceptance. Otherwise it is UNSURE. An UNSURE stray movement costs the diver a DELETE;
a gesture taken for NOT_A_GESTURE is ignored and can change the program, so the rule leans
to UNSURE (and the live layer makes an UNSURE stray cheap: after EXECUTE it reads back the
program without it, for the diver's OK). Chosen on people and divers no training used and the
program benchmark does not use (families rushed, slanted and lowfps of seeds 300-307, the old
simulator's divers of seed 11, the $1 pen subjects s05-s06): no refused gesture is
NOT_A_GESTURE, and about 1 stray movement in 20 is; the former factor 4 and margin 6 ignored
4 of the 8 refused pen rectangles (``python benchmarks/verdict_rule.py``, docs/performance.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Any

from robochat.gestures.features import Features

if TYPE_CHECKING:  # pragma: no cover - the vocabulary module imports this one
    from robochat.gestures.vocabulary import Vocabulary

__all__ = [
    "FAR_ALONE",
    "FAR_ERROR_FACTOR",
    "FAR_MARGIN",
    "Candidate",
    "Recognition",
    "Refusal",
    "Verdict",
    "verdict_of",
]

#: A rejection this far under acceptance (logit units) is far from every gesture, whatever
#: its errors.
FAR_ALONE = 18.0
#: Otherwise it is far only when that gesture's best error is above this many
#: times its threshold (for every gesture) ...
FAR_ERROR_FACTOR = 12.0
#: ... and the best weighed candidate's margin is at least this far under acceptance (logit
#: units of the acceptance model's score).
FAR_MARGIN = 8.0


class Verdict(Enum):
    """The recogniser's three-way answer for the live layer."""

    ACCEPTED = "accepted"
    """A gesture was accepted: its tokens go into the program."""
    UNSURE = "unsure"
    """Rejected, but it looks like a gesture (``best``) without being clearly one, or like two
    at once: the program holds a hole at its place until the diver redraws or deletes it."""
    NOT_A_GESTURE = "not_a_gesture"
    """Rejected and far from every reference (a stray movement of the cards): ignored, and the
    diver is told so."""


class Refusal(Enum):
    """Which test of the decision refused the best candidate (None on an accepted one)."""

    NO_MATCH = "no_match"
    """Nothing could be prepared or matched (too few points, a still track ...)."""
    THRESHOLD = "threshold"
    """Its error is above its threshold (a gesture without an acceptance model)."""
    RATIO = "ratio"
    """It is not clearly better than its rival (the ratio test)."""
    MODEL = "model"
    """Its acceptance model scored it under its cut."""


@dataclass(frozen=True)
class Recognition:
    """The outcome of recognising one observation. Falsy when no gesture was accepted.

    ``gesture`` is the accepted gesture (None when rejected); ``best`` the best-matching
    gesture even when rejected; ``error`` its symmetric error; ``runner_up`` and
    ``runner_up_error`` the best other gesture; ``scores`` the best error per gesture;
    ``variant`` the matched variant of ``reference`` (its source sample id); ``reason``
    says why it was rejected (empty when accepted; for people: code reads ``verdict`` and
    ``refusal``); ``gap`` the cost of the worst-covered reference point (a part of the gesture
    the drawing lacks); ``evidence`` what the database's acceptance model weighed for ``best``
    (:mod:`robochat.gestures.acceptance`, with its ``score`` and ``cut``; empty when a
    threshold decided); ``passed_over`` the gestures that matched better but were refused by
    their acceptance models (``best`` is then the next one, and ``runner_up`` the best gesture
    after it that was not passed over).

    ``verdict`` (:class:`Verdict`; by default ACCEPTED when ``gesture`` is set, else
    NOT_A_GESTURE), ``refusal`` (:class:`Refusal`, None when accepted), ``rival`` (the gesture
    the ratio test weighed ``best`` against; None: none in the running) and ``margin`` (how far
    the decision was from the other side: the acceptance model's score minus its cut, or
    ln(threshold / error) without a model; > 0 accepted; NaN when nothing was matched).
    """

    gesture: str | None
    best: str | None = None
    error: float = math.inf
    runner_up: str | None = None
    runner_up_error: float = math.inf
    variant: str | None = None
    reference: str | None = None
    scores: dict[str, float] = field(default_factory=dict)
    features: Features | None = None
    reason: str = ""
    gap: float = math.inf
    evidence: dict[str, float] = field(default_factory=dict)
    passed_over: tuple[str, ...] = ()
    verdict: Verdict | None = None
    refusal: Refusal | None = None
    rival: str | None = None
    margin: float = math.nan

    def __post_init__(self) -> None:
        if self.verdict is None:
            object.__setattr__(self, "verdict", Verdict.ACCEPTED if self.gesture is not None else Verdict.NOT_A_GESTURE)
        elif (self.verdict is Verdict.ACCEPTED) != (self.gesture is not None):
            raise ValueError(f"a recognition of {self.gesture!r} cannot have the verdict {self.verdict}")

    def __bool__(self) -> bool:
        return self.gesture is not None

    def to_json(self) -> dict[str, object]:
        def num(v: float) -> float | None:
            return round(v, 6) if math.isfinite(v) else None

        assert self.verdict is not None
        return {
            "gesture": self.gesture,
            "best": self.best,
            "error": num(self.error),
            "runner_up": self.runner_up,
            "runner_up_error": num(self.runner_up_error),
            "variant": self.variant,
            "reference": self.reference,
            "scores": {k: num(v) for k, v in self.scores.items()},
            "features": self.features.to_json() if self.features else None,
            "reason": self.reason,
            "gap": num(self.gap),
            "evidence": {k: num(v) for k, v in self.evidence.items()},
            "passed_over": list(self.passed_over),
            "verdict": self.verdict.value,
            "refusal": self.refusal.value if self.refusal is not None else None,
            "rival": self.rival,
            "margin": num(self.margin),
        }

    def tokens(self, vocabulary: Vocabulary | None = None) -> tuple[str, ...]:
        """The RoboChat tokens this recognition emits under ``vocabulary`` (default: the shipped
        ``gestures/vocabulary.toml``), e.g. ``("9", "0", "ANGLE", "TURN_LEFT")``; empty when
        rejected or when the vocabulary does not map the gesture."""
        if vocabulary is None:
            from robochat.gestures.vocabulary import default_vocabulary

            vocabulary = default_vocabulary()
        return vocabulary.tokens_for(self)


def verdict_of(gesture: str | None, scores: dict[str, float], thresholds: dict[str, float], margin: float) -> Verdict:
    """The three-way verdict of a decision (module docstring): ``scores`` the best error per
    gesture, ``thresholds`` each gesture's threshold, ``margin`` the best weighed candidate's
    (negative: under acceptance; NaN: nothing matched)."""
    if gesture is not None:
        return Verdict.ACCEPTED
    if math.isnan(margin) or margin <= -FAR_ALONE:
        return Verdict.NOT_A_GESTURE
    near = any(e <= FAR_ERROR_FACTOR * thresholds.get(g, math.inf) for g, e in scores.items())
    if near or margin > -FAR_MARGIN:
        return Verdict.UNSURE
    return Verdict.NOT_A_GESTURE


@dataclass(frozen=True)
class Candidate:
    """One gesture as the decision weighs it: its best match's ``error`` (``index``: the
    candidate), whether it passes the ratio test against ``rival`` (the best other gesture
    still in the running, in a window that cuts no more of the drawing and holds this one's),
    the ``runner_up`` still in the running, its ``evidence``
    (:func:`robochat.gestures.acceptance.evidence`) and its ``rank`` in order of error."""

    gesture: str
    error: float
    passes_ratio: bool
    evidence: dict[str, float]
    rival: str | None
    rival_error: float
    runner_up: str | None
    runner_up_error: float
    rank: int
    index: int

    def to_json(self) -> dict[str, object]:
        return {
            "gesture": self.gesture,
            "error": self.error,
            "passes_ratio": self.passes_ratio,
            # What another ratio test would need (calibrate.decide); None: no rival.
            "rival_error": self.rival_error if math.isfinite(self.rival_error) else None,
            "evidence": dict(self.evidence),
        }

    @classmethod
    def from_json(cls, data: dict[str, Any], rank: int = 0) -> Candidate:
        """A candidate as :meth:`to_json` recorded it (a calibration's held-out scores). What
        the record leaves out is unknown: no rival or runner-up named, ``index`` -1, and
        ``rival_error`` nan when the record predates rival errors (None: no rival, inf)."""
        rival = data.get("rival_error", math.nan)
        return cls(
            gesture=str(data["gesture"]),
            error=float(data["error"]),
            passes_ratio=bool(data["passes_ratio"]),
            evidence={str(k): float(v) for k, v in dict(data.get("evidence") or {}).items()},
            rival=None,
            rival_error=math.inf if rival is None else float(rival),
            runner_up=None,
            runner_up_error=math.inf,
            rank=rank,
            index=-1,
        )
