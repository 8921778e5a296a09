"""Recognise an observation against a database (paper section IV, decision step).

Every reference is matched in each of its admissible variants, all candidates in one batched
ICP run (:func:`robochat.gestures.icp.match_batch`). The best variant per reference, the best
reference per gesture, the best gesture and the runner-up decide; the match is accepted only
under the acceptance threshold. "No gesture" is a falsy :class:`Recognition` carrying the
reason and the scores, never an exception.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from robochat.gestures.candidates import window_cost
from robochat.gestures.config import ConfigError, ICPConfig
from robochat.gestures.database import GestureDatabase
from robochat.gestures.features import Features, measure
from robochat.gestures.icp import match_batch, match_windows
from robochat.gestures.observation import Observation
from robochat.gestures.preprocess import Prepared, Rejected, prepare, prepare_windows
from robochat.gestures.variants import stack_variants

if TYPE_CHECKING:  # pragma: no cover - the vocabulary module imports this one
    from robochat.gestures.vocabulary import Vocabulary

__all__ = ["Recognition", "Recognizer"]


@dataclass(frozen=True)
class Recognition:
    """The outcome of recognising one observation. Falsy when no gesture was accepted.

    ``gesture`` is the accepted gesture (None when rejected); ``best`` the best-matching
    gesture even when rejected; ``error`` its symmetric error; ``runner_up`` and
    ``runner_up_error`` the best other gesture; ``scores`` the best error per gesture;
    ``variant`` the matched variant of ``reference`` (its source sample id); ``reason``
    says why it was rejected (empty when accepted); ``gap`` the cost of the worst-covered
    reference point (a part of the gesture the drawing lacks).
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

    def __bool__(self) -> bool:
        return self.gesture is not None

    def to_json(self) -> dict[str, object]:
        def num(v: float) -> float | None:
            return round(v, 6) if math.isfinite(v) else None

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
        }

    def tokens(self, vocabulary: Vocabulary | None = None) -> tuple[str, ...]:
        """The RoboChat tokens this recognition emits under ``vocabulary`` (default: the shipped
        ``gestures/vocabulary.toml``), e.g. ``("9", "0", "ANGLE", "TURN_LEFT")``; empty when
        rejected or when the vocabulary does not map the gesture."""
        if vocabulary is None:
            from robochat.gestures.vocabulary import default_vocabulary

            vocabulary = default_vocabulary()
        return vocabulary.tokens_for(self)


class Recognizer:
    """Matches observations against a :class:`GestureDatabase`.

    ``config`` overrides the database's matching settings (penalty, iterations, method ...);
    the pre-processing must stay the database's, since its references were made with it.
    ``threshold`` overrides the database's acceptance thresholds (global and per gesture;
    ``math.inf`` accepts all);
    ``max_ratio`` the database's bound on error / runner-up error (a match must be clearly
    better than the best other gesture; ``math.inf`` disables it).
    """

    def __init__(
        self,
        database: GestureDatabase,
        config: ICPConfig | None = None,
        *,
        threshold: float | None = None,
        max_ratio: float | None = None,
    ) -> None:
        self.database = database
        self.config = (config or database.config).resolved()
        self._options = self.config.prepare_options()
        if self._options != database.config.prepare_options():
            raise ConfigError(
                "the config's pre-processing differs from the database's "
                f"({self.config.prepare_kwargs()} vs {database.config.resolved().prepare_kwargs()}); "
                "train a database with that config instead"
            )
        self.threshold = database.threshold if threshold is None else float(threshold)
        self._own_thresholds = threshold is None
        if max_ratio is None:
            max_ratio = math.inf if threshold is not None and math.isinf(threshold) else database.max_ratio
        self.max_ratio = float(max_ratio)
        self._build()

    def _build(self) -> None:
        db = self.database
        refs = db.references
        stack, mask, ref_idx, _k, var_names = stack_variants([r.points for r in refs], [r.variants for r in refs])
        self._refs = stack
        self._mask = mask
        self._ref_idx = ref_idx
        self._variants = var_names
        gi = {g: k for k, g in enumerate(db.gestures)}
        self._groups = np.array([gi[db.references[i].gesture] for i in ref_idx])
        self._layouts: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}

    def _layout(self, n_windows: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Candidate bookkeeping for ``n_windows`` windows (cached): the window and gesture of
        each candidate, the candidates sorted by gesture and where each gesture starts."""
        got = self._layouts.get(n_windows)
        if got is None:
            c0 = len(self._refs)
            obs_of = np.repeat(np.arange(n_windows), c0)
            groups = np.tile(self._groups, n_windows)
            by_group = np.argsort(groups, kind="stable")
            starts = np.flatnonzero(np.diff(groups[by_group], prepend=-1))
            got = (obs_of, groups, by_group, starts)
            self._layouts[n_windows] = got
        return got

    def prepare(self, obs: Observation) -> tuple[Prepared, ...] | Rejected:
        """Pre-process as the database's references were: the windows to try (IV-A, IV-C)."""
        if self.config.windows:
            return prepare_windows(obs, self._options)
        got = prepare(obs, self._options)
        return (got,) if isinstance(got, Prepared) else got

    def recognize(self, obs: Observation) -> Recognition:
        """Recognise one observation; a falsy result says why nothing was accepted."""
        prep = self.prepare(obs)
        if isinstance(prep, Rejected):
            return Recognition(gesture=None, reason=prep.reason)
        return self.recognize_prepared(prep)

    def recognize_prepared(self, windows: Prepared | Sequence[Prepared]) -> Recognition:
        """Decision step on pre-processed windows of one observation (all the same point count)."""
        db = self.database
        wins = (windows,) if isinstance(windows, Prepared) else tuple(windows)
        c0 = len(self._refs)
        cfg = self.config
        obs_of, groups, by_group, starts = self._layout(len(wins))
        fast = (
            cfg.method == "fast"
            and not cfg.trim
            and self._mask is None
            and cfg.init == "procrustes"
            and all(len(w.points) == self._refs.shape[1] for w in wins)
        )
        if fast:
            got = match_windows(np.stack([w.points for w in wins]), self._refs, cfg, self._groups)
        else:
            refs = np.tile(self._refs, (len(wins), 1, 1))
            mask = None if self._mask is None else np.tile(self._mask, (len(wins), 1))
            if len(wins) == 1:
                got = match_batch(wins[0].points, refs, cfg, mask, groups)
            else:
                got = match_batch(np.stack([w.points for w in wins]), refs, cfg, mask, groups, obs_of)
        cand_cost = np.array([w.trim_cost for w in wins])[obs_of]  # each candidate's window's
        if cand_cost.any():
            # A window that cuts what may be a stroke of the gesture, or keeps a moving track
            # end, pays for it (past IV-C).
            got = replace(got, error=window_cost(got.error, cand_cost, self.config))
        err = np.where(got.coarse, np.inf, got.error)
        # Best error per gesture in one call; pruning keeps every gesture's best candidate.
        # Pruned candidates carry only their coarse error, not comparable with the refined
        # ones: the scores are the refined errors (every gesture keeps one survivor).
        best_per = np.minimum.reduceat(err[by_group], starts)
        present = groups[by_group[starts]]
        scores = {db.gestures[k]: float(v) for k, v in zip(present, best_per, strict=True)}
        for g in db.gestures:
            scores.setdefault(g, math.inf)
        # Symmetric gestures (a two, a five) tie in several variants; the first of the tied
        # ones wins, so that rounding (a saved database) does not flip the reported variant.
        e_min = float(err.min())
        b = int(np.argmax(err <= e_min + 1e-6 * abs(e_min) + 1e-9)) if math.isfinite(e_min) else int(np.argmin(err))
        if not math.isfinite(float(err[b])):
            return Recognition(gesture=None, scores=scores, reason="no reference could be matched")
        cand = b % c0
        self._dbg = (got, b)
        prep = wins[b // c0]
        best_gesture = db.references[self._ref_idx[cand]].gesture
        runner, runner_err = None, math.inf
        for g, e in sorted(scores.items(), key=lambda kv: kv[1]):
            if g != best_gesture:
                runner, runner_err = g, e
                break
        # The ratio test weighs explanations of the same evidence: a rival that drops more of
        # the drawing than the best match does (a half arrow in an hourglass's first two
        # strokes) is not one, whatever its error.
        rival_name, rival_err = runner, runner_err
        if len(wins) > 1:
            rival = np.flatnonzero((cand_cost <= cand_cost[b] + 1e-9) & (groups != groups[b]))
            k = rival[int(np.argmin(err[rival]))] if len(rival) else -1
            rival_err = float(err[k]) if k >= 0 else math.inf
            rival_name = db.references[self._ref_idx[k % c0]].gesture if k >= 0 else None
        ref = db.references[self._ref_idx[cand]]
        features = measure(
            obs_angle=prep.angle,
            extent=prep.extent,
            side=prep.side,
            seconds=prep.seconds,
            kept=(int(got.kept[b, 0]), int(got.kept[b, 1])),
            icp_theta=float(got.theta[b]),
            variant_name=self._variants[cand],
            ref_angle=ref.frame_angle,
            ref_mirrored=ref.frame_mirrored,
            handed=ref.gesture in db.handed,
        )
        error = float(err[b])
        reason = ""
        limit = db.threshold_for(best_gesture) if self._own_thresholds else self.threshold
        if error > limit:
            reason = f"best match {best_gesture} has error {error:.5f} above the threshold {limit:.5f}"
        elif error > self.max_ratio * rival_err:
            reason = (
                f"best match {best_gesture} ({error:.5f}) is not clearly better than "
                f"{rival_name} ({rival_err:.5f}); ratio above {self.max_ratio:g}"
            )
        accepted = not reason
        return Recognition(
            gesture=best_gesture if accepted else None,
            best=best_gesture,
            error=error,
            runner_up=runner,
            runner_up_error=runner_err,
            variant=self._variants[cand],
            reference=ref.source,
            scores=scores,
            features=features,
            reason=reason,
            gap=float(got.gap[b]) if got.gap is not None else math.inf,
        )
