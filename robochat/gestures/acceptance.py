"""The acceptance model: per gesture, a calibrated score of the evidence for a match (issue 11).

An error threshold asks one question of a match: is it close? A diver's accidental shapes are
sometimes closer to a gesture than the diver's own sloppy gestures are (a check mark is a half
arrow drawn backwards), and a diver's rectangle differs from the reference in ways the error
does not weigh (a side drawn short leaves a corner uncovered). The acceptance model weighs
several measurements of the match (its *evidence*) in one logistic score per gesture:

- ``log_error``: ln of the symmetric error (IV-E);
- ``log_gap``: ln of the gap, the cost of the worst-covered reference point (a part of the
  gesture that was not drawn);
- ``log_runner_ratio``: ln of error / the error of the best other gesture still in the running
  (how clearly this gesture wins);
- ``reversed``: 1 when the matched variant runs the reference backwards in time;
- ``log_stretch``: ln of the ratio of the singular values of the fitted map (how much the
  bounded affine refinement had to stretch the drawing).

``score = bias + sum(weight * (value - mean) / scale)``; the match is accepted when the score
is above the gesture's ``cut``. Weights are fitted by weighted logistic regression, the
error's kept <= 0 (:data:`MONOTONE`: a worse match is never more acceptable), and the cut
chosen on the same objective as thresholds (accepted and correct minus ``cost`` x errors, per
population), both on held-out scores (:mod:`robochat.gestures.training.calibrate`).

The recogniser takes the gestures in order of error: one refused by its model is passed over
and the next is weighed against the gestures still in the running, up to :data:`DEPTH`
candidates (a pen triangle whose last two sides look like a half arrow is refused as a half
arrow and accepted as the triangle it also matches).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from robochat.fileio import finite_number

if TYPE_CHECKING:  # pragma: no cover
    from robochat.gestures.result import Candidate

__all__ = [
    "BASE_FEATURES",
    "DEPTH",
    "EVIDENCE",
    "EXTRA_FEATURES",
    "MONOTONE",
    "AcceptanceModel",
    "GestureModel",
    "Verdict",
    "Weighed",
    "evidence",
    "features_for",
    "fit_gesture_model",
    "judge",
    "passes_ratio",
    "walk",
]

#: Every evidence name a model may use, in a fixed order.
EVIDENCE = ("log_error", "log_gap", "log_runner_ratio", "reversed", "log_stretch")
#: The evidence every gesture's model weighs ...
BASE_FEATURES = ("log_error", "log_gap", "log_runner_ratio")
#: ... and what a gesture that accidental shapes mimic weighs besides: a check mark is a half
#: arrow drawn backwards, a v or a caret one stretched (held-out calibration, docs/gestures.md).
EXTRA_FEATURES: dict[str, tuple[str, ...]] = {"half_arrow": ("reversed", "log_stretch")}
#: Evidence whose growth may never make a match more acceptable (its weight is kept <= 0): a
#: worse match is never a better gesture. The gap and the runner ratio stay free: a true
#: hourglass has a close rival in the half arrow of its own first strokes.
MONOTONE = frozenset({"log_error"})
#: How many gestures, in order of error, the recogniser weighs before it rejects.
DEPTH = 2
# Errors and gaps are clamped to [_FLOOR, _CEIL] before the logarithm: an exact match (0) or a
# gesture nothing matched (inf) must still give a finite score.
_FLOOR = 1e-7
_CEIL = 10.0
# Logistic regression: Newton steps, L2 on the weights (not the bias), capped iterations.
_L2 = 1e-2
_MAX_ITERATIONS = 50
_STEP_TOLERANCE = 1e-9


def _log(v: float) -> float:
    return math.log(min(max(v, _FLOOR), _CEIL)) if not math.isnan(v) else math.log(_CEIL)


def evidence(
    *, error: float, gap: float, runner_error: float, reversed_variant: bool, stretch: float
) -> dict[str, float]:
    """The evidence of one match, every value finite (see the module docstring)."""
    return {
        "log_error": _log(error),
        "log_gap": _log(gap),
        "log_runner_ratio": _log(error) - _log(runner_error),
        "reversed": 1.0 if reversed_variant else 0.0,
        "log_stretch": math.log(max(stretch, 1.0)) if math.isfinite(stretch) else math.log(_CEIL),
    }


def features_for(gesture: str) -> tuple[str, ...]:
    """The evidence the model of ``gesture`` weighs."""
    return BASE_FEATURES + EXTRA_FEATURES.get(gesture, ())


@dataclass(frozen=True)
class GestureModel:
    """One gesture's logistic score. ``mean``, ``scale`` and ``weights`` have one entry per
    feature; ``cut`` may be ``-inf`` (accept every match that passes the ratio test) or
    ``inf`` (accept none)."""

    features: tuple[str, ...]
    mean: tuple[float, ...]
    scale: tuple[float, ...]
    weights: tuple[float, ...]
    bias: float
    cut: float

    def score(self, values: Mapping[str, float]) -> float:
        return self.bias + sum(
            w * (values[f] - m) / s
            for f, m, s, w in zip(self.features, self.mean, self.scale, self.weights, strict=True)
        )

    def accepts(self, values: Mapping[str, float]) -> bool:
        return self.score(values) > self.cut

    def to_json(self) -> dict[str, Any]:
        def num(v: float) -> float | str:
            return v if math.isfinite(v) else ("inf" if v > 0 else "-inf")

        return {
            "features": list(self.features),
            "mean": [float(f"{v:.10g}") for v in self.mean],
            "scale": [float(f"{v:.10g}") for v in self.scale],
            "weights": [float(f"{v:.10g}") for v in self.weights],
            "bias": float(f"{self.bias:.10g}"),
            "cut": num(float(f"{self.cut:.10g}")),
        }

    @classmethod
    def from_json(cls, data: Any, where: str) -> GestureModel:
        """Raises ValueError naming ``where`` and the key that is wrong."""
        if not isinstance(data, dict):
            raise ValueError(f"{where} must be an object")
        feats = data.get("features")
        if not isinstance(feats, list) or not feats or not all(isinstance(f, str) and f in EVIDENCE for f in feats):
            raise ValueError(f"{where}.features must be a non-empty list of {', '.join(EVIDENCE)}")
        if len(set(feats)) != len(feats):
            raise ValueError(f"{where}.features names a feature twice")

        def numbers(key: str, positive: bool = False) -> tuple[float, ...]:
            got = data.get(key)
            if not isinstance(got, list) or len(got) != len(feats) or not all(finite_number(v) for v in got):
                raise ValueError(f"{where}.{key} must be {len(feats)} finite numbers, one per feature")
            if positive and not all(v > 0 for v in got):
                raise ValueError(f"{where}.{key} must be > 0")
            return tuple(float(v) for v in got)

        bias = data.get("bias")
        if not finite_number(bias):
            raise ValueError(f"{where}.bias must be a finite number")
        bias_v = float(bias)
        cut = data.get("cut")
        if cut in ("inf", "-inf"):
            cut_v = math.inf if cut == "inf" else -math.inf
        elif finite_number(cut):
            cut_v = float(cut)
        else:
            raise ValueError(f'{where}.cut must be a finite number, "inf" or "-inf"')
        return cls(tuple(feats), numbers("mean"), numbers("scale", True), numbers("weights"), bias_v, cut_v)


@dataclass(frozen=True)
class AcceptanceModel:
    """The models of a database's gestures; a gesture without one is decided by its threshold.

    ``max_ratio``: the ratio test a match must pass before its model weighs it (its error at
    most this times its rival's); None: the database's ``max_ratio``. At 1 there is none: a
    candidate of the walk is the best of the gestures still in the running, and how clearly it
    wins is the model's ``log_runner_ratio`` to weigh."""

    models: Mapping[str, GestureModel]
    depth: int = DEPTH
    max_ratio: float | None = None

    def ratio(self, default: float) -> float:
        """The ratio test the models decide after: their own, else ``default`` (the database's)."""
        return default if self.max_ratio is None else self.max_ratio

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"depth": self.depth, "models": {g: m.to_json() for g, m in self.models.items()}}
        if self.max_ratio is not None:
            out["max_ratio"] = self.max_ratio
        return out

    @classmethod
    def from_json(cls, data: Any, where: str = "acceptance") -> AcceptanceModel:
        if not isinstance(data, dict) or not isinstance(data.get("models"), dict):
            raise ValueError(f"'{where}' must be an object with 'models'")
        depth = data.get("depth", DEPTH)
        if isinstance(depth, bool) or not isinstance(depth, int) or not 1 <= depth <= 16:
            raise ValueError(f"{where}.depth must be a whole number from 1 to 16, got {depth!r}")
        models = {str(g): GestureModel.from_json(m, f"{where}.models.{g}") for g, m in data["models"].items()}
        ratio = data.get("max_ratio")
        if ratio is not None and not (finite_number(ratio) and ratio > 0):
            raise ValueError(f"{where}.max_ratio must be a finite number > 0, got {str(ratio)[:40]}")
        return cls(models, depth, None if ratio is None else float(ratio))


def _logistic(x: np.ndarray, y: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Weighted L2-regularised logistic regression by Newton's method. ``x`` (n, k) standardised,
    ``y`` (n,) 0/1, ``w`` (n,) > 0. Returns (k + 1,) weights, bias last."""
    xb = np.column_stack([x, np.ones(len(x))])
    beta = np.zeros(xb.shape[1])
    ridge = _L2 * np.eye(len(beta))
    ridge[-1, -1] = 0.0
    for _ in range(_MAX_ITERATIONS):
        p = 1.0 / (1.0 + np.exp(-np.clip(xb @ beta, -30.0, 30.0)))
        grad = xb.T @ (w * (p - y)) + ridge @ beta
        hess = (xb * (w * p * (1.0 - p))[:, None]).T @ xb + ridge + 1e-12 * np.eye(len(beta))
        step = np.linalg.solve(hess, grad)
        beta = beta - step
        if float(np.abs(step).max()) < _STEP_TOLERANCE:
            break
    return beta


def fit_gesture_model(
    features: Sequence[str], values: np.ndarray, correct: np.ndarray, gain: np.ndarray, loss: np.ndarray
) -> GestureModel:
    """One gesture's model from the matches it won (held-out scores).

    ``values`` (n, k): the ``features`` of each match; ``correct`` (n,) whether the sample was
    that gesture; ``gain`` (n,) what accepting a correct match is worth and ``loss`` (n,) what
    accepting a wrong one costs (the error cost already applied). The cut maximises the sum of
    the gains minus the losses of the accepted matches; of equal sums, the one accepting fewest.
    """
    x = np.asarray(values, dtype=float).reshape(len(correct), len(features))
    y = np.asarray(correct, dtype=float)
    weight = np.where(y > 0, gain, loss).astype(float)
    if len(x) == 0:
        k = len(features)
        return GestureModel(tuple(features), (0.0,) * k, (1.0,) * k, (0.0,) * k, 0.0, math.inf)
    mean = x.mean(axis=0)
    scale = x.std(axis=0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    z = (x - mean) / scale
    w_norm = weight / max(float(weight.mean()), 1e-300)
    # Monotone evidence with a weight of the wrong sign is left out and the rest refitted
    # (an active-set fit of the sign constraints; at most one round per feature).
    free = list(range(len(features)))
    while True:
        part = _logistic(z[:, free], y, w_norm)
        beta = np.zeros(len(features) + 1)
        beta[free], beta[-1] = part[:-1], part[-1]
        wrong = [i for i in free if features[i] in MONOTONE and beta[i] > 0]
        if not wrong:
            break
        free.remove(max(wrong, key=lambda i: beta[i]))
    s = z @ beta[:-1] + beta[-1]
    order = np.argsort(-s, kind="stable")
    total = np.concatenate([[0.0], np.cumsum(np.where(y > 0, weight, -weight)[order])])
    # Cuts only between different scores: a cut accepts all of a tie or none of it.
    ranked = s[order]
    allowed = np.concatenate([[True], ranked[1:] < ranked[:-1], [True]])
    k = int(np.argmax(np.where(allowed, total, -np.inf)))
    if k == 0:
        cut = math.inf
    elif k == len(order):
        cut = -math.inf
    else:
        cut = 0.5 * (float(s[order[k - 1]]) + float(s[order[k]]))
    return GestureModel(
        tuple(features),
        tuple(float(v) for v in mean),
        tuple(float(v) for v in scale),
        tuple(float(v) for v in beta[:-1]),
        float(beta[-1]),
        cut,
    )


def passes_ratio(error: float, rival_error: float, max_ratio: float) -> bool:
    """The ratio test: ``error`` at most ``max_ratio`` times the rival's (no rival, inf: passes)."""
    return not error > max_ratio * rival_error


#: What the decision says of one candidate: accepted, over its threshold (a gesture without a
#: model), not clearly better than its rival (the ratio test), or refused by its model.
Verdict = Literal["accepted", "threshold", "ratio", "refused"]


def judge(
    gesture: str,
    error: float,
    passes_ratio: bool,
    values: Mapping[str, float],
    model: AcceptanceModel | None,
    threshold: float,
) -> tuple[Verdict, float | None]:
    """The verdict on one candidate of the walk, and its model's score (None: no model).

    A gesture with a model is accepted when it passes the ratio test and scores above its cut;
    one without is accepted when its error is at most ``threshold`` and it passes the ratio
    test. Only a ``"refused"`` candidate lets the walk go on to the next gesture.
    """
    gm = model.models.get(gesture) if model is not None else None
    if gm is None:
        if error > threshold:
            return "threshold", None
        return ("accepted" if passes_ratio else "ratio"), None
    if not passes_ratio:
        return "ratio", None
    score = gm.score(values)
    return ("accepted" if score > gm.cut else "refused"), score


@dataclass(frozen=True)
class Weighed:
    """One step of the walk: a candidate, the verdict on it and its model's score (None: no
    model); ``last``: this verdict decides (the walk goes on only past a refusal)."""

    candidate: Candidate
    verdict: Verdict
    score: float | None
    last: bool


def walk(
    candidates: Iterable[Candidate],
    model: AcceptanceModel | None,
    limit: Callable[[str], float],
    depth: int,
) -> Iterator[Weighed]:
    """The accept/reject walk, the one the recogniser decides by and calibration replays:
    the candidates in order of error (each weighed as if the ones before it were passed
    over), each judged (:func:`judge`, ``limit(gesture)`` its threshold); a candidate its
    model refuses passes the decision on to the next, up to ``depth`` candidates (at most as
    many as there are). The last step yielded decides: accepted, or the reason it was not."""
    for k, cand in enumerate(candidates):
        verdict, score = judge(cand.gesture, cand.error, cand.passes_ratio, cand.evidence, model, limit(cand.gesture))
        last = verdict != "refused" or k + 1 >= depth
        yield Weighed(cand, verdict, score, last)
        if last:
            return
