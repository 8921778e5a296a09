"""Recognise an observation against a database (paper section IV, decision step).

Every reference is matched in each of its admissible variants, all candidates in one batched
ICP run (:func:`robochat.gestures.matching.icp.match_batch`). The best variant per reference, the best
reference per gesture, the best gesture and the runner-up decide; the match is accepted only
under the acceptance threshold. "No gesture" is a falsy :class:`Recognition` carrying the
reason, the scores and a :class:`~robochat.gestures.result.Verdict`, never an exception
(the results live in :mod:`robochat.gestures.result`; re-exported here).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from robochat.gestures.acceptance import DEPTH, AcceptanceModel, evidence, passes_ratio, walk
from robochat.gestures.config import ConfigError, ICPConfig
from robochat.gestures.database import GestureDatabase
from robochat.gestures.features import measure
from robochat.gestures.geometry import stretch_ratio
from robochat.gestures.matching.candidates import MatchBatch, first_least, window_cost
from robochat.gestures.matching.icp import match_batch, match_windows
from robochat.gestures.matching.vertex_rank import VertexRanker
from robochat.gestures.observation import Observation
from robochat.gestures.prepare.preprocess import Prepared, Rejected, prepare, prepare_windows
from robochat.gestures.result import Candidate, Recognition, Refusal, verdict_of
from robochat.gestures.variants import stack_variants

__all__ = ["Candidate", "Recognition", "Recognizer"]


#: The decision's word for a refusal (:func:`robochat.gestures.acceptance.judge`), as a value.
_REFUSALS = {"threshold": Refusal.THRESHOLD, "ratio": Refusal.RATIO, "refused": Refusal.MODEL}


@dataclass(frozen=True, eq=False)
class _Matched:
    """Every candidate of one observation matched: what the decision walks through."""

    wins: tuple[Prepared, ...]
    got: MatchBatch
    err: np.ndarray
    groups: np.ndarray
    cand_cost: np.ndarray
    cand_span: np.ndarray  # (C, 2): each candidate's window (first, last index of the track)
    scores: dict[str, float]
    best: int
    ranked: tuple[str, ...]  # the best candidate's gesture, then the others matched, by error
    order: tuple[str, ...]  # every gesture by error (unmatched ones last)
    icp: np.ndarray | None = None  # ICP's own errors where the vertex chains re-weighed ``err``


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
        self._vertex = VertexRanker.for_config([r.points for r in refs], ref_idx, var_names, self.config)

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
            return Recognition(gesture=None, reason=prep.reason, refusal=Refusal.NO_MATCH)
        return self.recognize_prepared(prep)

    def recognize_prepared(self, windows: Prepared | Sequence[Prepared]) -> Recognition:
        """Decision step on pre-processed windows of one observation (all the same point count)."""
        m = self._match((windows,) if isinstance(windows, Prepared) else tuple(windows))
        return m if isinstance(m, Recognition) else self._decide(m)

    def candidates(self, obs: Observation, depth: int = DEPTH) -> tuple[Candidate, ...]:
        """The first ``depth`` gestures in order of error, each weighed as the decision would
        weigh it after passing over the ones before it (for calibration: evidence of every
        feature, whatever the database's acceptance model)."""
        return self.weigh(obs, depth)[1]

    def weigh(self, obs: Observation, depth: int = DEPTH) -> tuple[Recognition, tuple[Candidate, ...]]:
        """:meth:`recognize` and :meth:`candidates` of one observation, from one matching."""
        prep = self.prepare(obs)
        if isinstance(prep, Rejected):
            return Recognition(gesture=None, reason=prep.reason, refusal=Refusal.NO_MATCH), ()
        m = self._match(prep)
        if isinstance(m, Recognition):
            return m, ()
        return self._decide(m), tuple(self._walk(m, depth, evidence_for=None))

    def _decide(self, m: _Matched) -> Recognition:
        """Walk the gestures of ``m`` in order (:func:`robochat.gestures.acceptance.judge`)."""
        db = self.database
        model = db.acceptance if self._own_thresholds else None
        depth = model.depth if model is not None else 1
        # A model may bring its own ratio test (AcceptanceModel.max_ratio).
        ratio = model.ratio(self.max_ratio) if model is not None else self.max_ratio
        passed_over: list[str] = []
        notes: list[str] = []
        margin = -math.inf  # the nearest to acceptance of the candidates weighed (the verdict's)
        limit_of = db.threshold_for if self._own_thresholds else (lambda _g: self.threshold)
        cands = self._walk(m, depth, evidence_for=model.models if model is not None else {}, ratio=ratio)
        for step in walk(cands, model, limit_of, min(depth, len(m.ranked))):
            cand, verdict, score = step.candidate, step.verdict, step.score
            g, limit = cand.gesture, limit_of(cand.gesture)
            margin = max(margin, self._margin(cand, model, limit))
            ev = dict(cand.evidence)
            if score is not None and model is not None:
                ev.update(score=score, cut=model.models[g].cut)
            reason = self._reason(verdict, cand, limit, ev, ratio)
            if not step.last:
                # The next gesture is weighed against those still in the running.
                passed_over.append(g)
                notes.append(reason)
                continue
            if passed_over and reason:
                reason = "; ".join([*notes, reason])
            refusal = _REFUSALS.get(verdict) if reason else None
            return self._result(m, cand, None if reason else g, reason, ev, passed_over, refusal, margin)
        raise AssertionError("unreachable: the walk yields the best candidate first")  # pragma: no cover

    @staticmethod
    def _margin(cand: Candidate, model: AcceptanceModel | None, limit: float) -> float:
        """How far ``cand`` is from acceptance, the ratio test aside: its model's score minus
        the cut, or ln(threshold / error) for a gesture without a model (> 0: accepted)."""
        gm = model.models.get(cand.gesture) if model is not None else None
        if gm is not None and cand.evidence:
            return gm.score(cand.evidence) - gm.cut
        if cand.error <= 0:
            return math.inf
        return math.log(limit / cand.error) if limit > 0 else -math.inf

    def _thresholds(self) -> dict[str, float]:
        db = self.database
        return {g: db.threshold_for(g) if self._own_thresholds else self.threshold for g in db.gestures}

    def _reason(self, verdict: str, cand: Candidate, limit: float, ev: Mapping[str, float], ratio: float) -> str:
        """Why ``cand`` was not accepted (empty when it was); formatted only when it was not."""
        g, error = cand.gesture, cand.error
        if verdict == "threshold":
            return f"best match {g} has error {error:.5f} above the threshold {limit:.5f}"
        if verdict == "ratio":
            return (
                f"best match {g} ({error:.5f}) is not clearly better than "
                f"{cand.rival} ({cand.rival_error:.5f}); ratio above {ratio:g}"
            )
        if verdict == "refused":
            return (
                f"best match {g} is refused by its acceptance model "
                f"(score {ev.get('score', math.nan):.3f}, cut {ev.get('cut', math.nan):.3f}; error {error:.5f})"
            )
        return ""

    def _match(self, wins: Sequence[Prepared]) -> _Matched | Recognition:
        """Match every candidate of every window; a Recognition when nothing could be matched."""
        db = self.database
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
        trim = [w.trim_cost for w in wins]
        cand_cost = np.array(trim)[obs_of]  # each candidate's window's
        cand_span = np.array([w.window for w in wins])[obs_of]
        if any(trim):
            # A window that cuts what may be a stroke of the gesture, or keeps a moving track
            # end, pays for it (past IV-C).
            got = replace(got, error=window_cost(got.error, cand_cost, self.config))
        err = np.where(got.coarse, np.inf, got.error)
        icp, err = err, self._vertex.reweigh(err, groups, wins) if self._vertex is not None else err
        # Best error per gesture in one call; pruning keeps every gesture's best candidate.
        # Pruned candidates carry only their coarse error, not comparable with the refined
        # ones: the scores are the refined errors (every gesture keeps one survivor).
        best_per = np.minimum.reduceat(err[by_group], starts)
        present = groups[by_group[starts]]
        scores = {db.gestures[k]: v for k, v in zip(present.tolist(), best_per.tolist(), strict=True)}
        for g in db.gestures:
            scores.setdefault(g, math.inf)
        b = first_least(err)
        if not math.isfinite(float(err[b])):
            return Recognition(
                gesture=None, scores=scores, reason="no reference could be matched", refusal=Refusal.NO_MATCH
            )
        first = db.references[self._ref_idx[b % c0]].gesture
        order = tuple(g for g, _e in sorted(scores.items(), key=lambda kv: kv[1]))
        ranked = (first, *(g for g in order if g != first and math.isfinite(scores[g])))
        return _Matched(tuple(wins), got, err, groups, cand_cost, cand_span, scores, b, ranked, order, icp)

    def _walk(
        self, m: _Matched, depth: int, *, evidence_for: Mapping[str, object] | None, ratio: float | None = None
    ) -> Iterator[Candidate]:
        """The first ``depth`` gestures of ``m`` in order, each with the ones before passed
        over. Evidence is measured for the gestures of ``evidence_for`` (None: all); the ratio
        test is at ``ratio`` (None: the recogniser's ``max_ratio``)."""
        db = self.database
        ratio = self.max_ratio if ratio is None else ratio
        c0 = len(self._refs)
        passed: list[str] = []
        for rank, g in enumerate(m.ranked[:depth]):
            if rank == 0:
                c = m.best
            else:
                mine = np.flatnonzero(m.groups == db.gestures.index(g))
                c = int(mine[first_least(m.err[mine])])
            rival, rival_err, runner, runner_err = self._rivals(m, g, c, passed)
            error = float(m.err[c])
            ev: dict[str, float] = {}
            if evidence_for is None or g in evidence_for:
                # With the vertex chains the model weighs ICP's own error, and the runner ratio
                # of the re-weighed errors (the runner's scaled alike keeps that ratio).
                own = float(m.icp[c]) if m.icp is not None and self.config.vertex_evidence == "icp" else error
                ev = evidence(
                    error=own,
                    gap=float(m.got.gap[c]) if m.got.gap is not None else math.inf,
                    runner_error=runner_err * own / error if 0 < error < math.inf else runner_err,
                    reversed_variant="reverse" in self._variants[c % c0],
                    stretch=stretch_ratio(m.got.transform[c]),
                )
            yield Candidate(
                gesture=g,
                error=error,
                passes_ratio=passes_ratio(error, rival_err, ratio),
                evidence=ev,
                rival=rival,
                rival_error=rival_err,
                runner_up=runner,
                runner_up_error=runner_err,
                rank=rank,
                index=c,
            )
            passed.append(g)

    def _rivals(
        self, m: _Matched, g: str, c: int, passed_over: Sequence[str]
    ) -> tuple[str | None, float, str | None, float]:
        """For candidate ``c`` (of gesture ``g``): the rival of the ratio test (name, error) and
        the runner-up (name, error), among the gestures not passed over."""
        db = self.database
        runner = next((h for h in m.order if h != g and h not in passed_over), None)
        runner_err = m.scores[runner] if runner is not None else math.inf
        if len(m.wins) == 1:
            return runner, runner_err, runner, runner_err
        # The ratio test weighs explanations of the same evidence: a rival that drops more of
        # the drawing than this match does (a half arrow in an hourglass's first two strokes)
        # is not one, whatever its error.
        cost = m.cand_cost
        ok = (cost <= cost[c] + 1e-9) & (m.groups != m.groups[c])
        # Nor is one whose window does not hold all of this one's: a half arrow in the last
        # strokes of a two explains part of what the two explains, however little its cut
        # costs (a cut is free when what it drops reaches outside the rest).
        spans = m.cand_span
        ok &= (spans[:, 0] <= spans[c, 0]) & (spans[:, 1] >= spans[c, 1])
        if passed_over:
            ok &= ~np.isin(m.groups, [db.gestures.index(h) for h in passed_over])
        rival = np.flatnonzero(ok)
        if not len(rival):
            return None, math.inf, runner, runner_err
        k = int(rival[int(np.argmin(m.err[rival]))])
        return db.references[self._ref_idx[k % len(self._refs)]].gesture, float(m.err[k]), runner, runner_err

    def _result(
        self,
        m: _Matched,
        cand: Candidate,
        gesture: str | None,
        reason: str,
        ev: dict[str, float],
        passed_over: Sequence[str],
        refusal: Refusal | None = None,
        margin: float = math.nan,
    ) -> Recognition:
        wins, got, c = m.wins, m.got, cand.index
        db = self.database
        c0 = len(self._refs)
        cand_i = c % c0
        prep = wins[c // c0]
        ref = db.references[self._ref_idx[cand_i]]
        features = measure(
            obs_angle=prep.angle,
            extent=prep.extent,
            side=prep.side,
            seconds=prep.seconds,
            kept=(int(got.kept[c, 0]), int(got.kept[c, 1])),
            icp_theta=float(got.theta[c]),
            variant_name=self._variants[cand_i],
            ref_angle=ref.frame_angle,
            ref_mirrored=ref.frame_mirrored,
            handed=ref.gesture in db.handed,
        )
        return Recognition(
            gesture=gesture,
            best=cand.gesture,
            error=cand.error,
            runner_up=cand.runner_up,
            runner_up_error=cand.runner_up_error,
            variant=self._variants[cand_i],
            reference=ref.source,
            scores=m.scores,
            features=features,
            reason=reason,
            gap=float(got.gap[c]) if got.gap is not None else math.inf,
            evidence=ev,
            passed_over=tuple(passed_over),
            verdict=verdict_of(gesture, m.scores, self._thresholds(), margin),
            refusal=refusal,
            rival=cand.rival,
            margin=margin,
        )
