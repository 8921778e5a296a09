"""Training phases that pick the references (paper IV-F): prepare, medoids, windows.

1. :func:`prepare_samples`: every sample pre-processed into its windows, split into gestures,
   non-gestures and rejects; straight lines are let in when a gesture is drawn as one.
2. :func:`pick_medoids`: per gesture, each sample's window and the K medoids of the
   within-gesture error matrix.
3. :func:`settle_windows`: keep the trimming windows only when the data needs them; without
   them, the medoids again, of the whole drawings.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from robochat.gestures.config import ALIGNED_WEIGHT, DIRECTION_WEIGHT, ICPConfig
from robochat.gestures.matching.candidates import window_cost
from robochat.gestures.observation import Observation, Sample
from robochat.gestures.prepare.preprocess import Prepared, Rejected, prepare, prepare_windows
from robochat.gestures.shapes import canonical_observation
from robochat.gestures.training.pairwise import error_matrix, k_medoids

__all__ = [
    "MAX_TRAINING_SAMPLES",
    "MIN_TRIMMED_SHARE",
    "OUTLIER_FACTOR",
    "Selection",
    "TrainingSet",
    "collect",
    "pick_medoids",
    "prepare_samples",
    "settle_windows",
    "template",
]

Templates = Mapping[str, Sequence[tuple[float, float]]]

# Per gesture: bounds the O(n^2) medoid search.
MAX_TRAINING_SAMPLES = 400
# Keep the trimming windows when at least this share of training samples needed one.
MIN_TRIMMED_SHARE = 0.1
# A training sample whose best window is this many times the median error off its gesture's
# canonical path (a lead-in the windows could not cut) may not become a reference.
OUTLIER_FACTOR = 2.5


@dataclass(frozen=True)
class TrainingSet:
    """The prepared training samples.

    ``cfg`` is the resolved config they were prepared with; ``by_gesture`` maps each gesture
    to its (sample id, windows) pairs, at most MAX_TRAINING_SAMPLES; ``noise`` holds the
    non-gestures' windows; ``rejected`` the ids of unusable samples. ``line_gestures``: the
    gestures drawn as straight lines, when lines were let in; with ``orient`` set, two of them
    need the image frame and nothing else was prepared.
    """

    cfg: ICPConfig
    by_gesture: dict[str, list[tuple[str, tuple[Prepared, ...]]]] = field(default_factory=dict)
    noise: list[tuple[Prepared, ...]] = field(default_factory=list)
    rejected: list[str] = field(default_factory=list)
    line_gestures: tuple[str, ...] = ()
    orient: bool = False

    @property
    def gestures(self) -> tuple[str, ...]:
        return tuple(self.by_gesture)

    @property
    def train_cfg(self) -> ICPConfig:
        """The config training matches with: no pruning, every candidate is measured."""
        return replace(self.cfg, prune_after=0)


@dataclass(frozen=True)
class Selection:
    """Per gesture: each sample's chosen window (``picked``), the medoids' indices into it
    (``chosen``), each sample's leave-one-out error (``loo``) and the variants in which the
    samples match each other best (``seen``)."""

    picked: dict[str, list[Prepared]]
    chosen: dict[str, list[int]]
    loo: dict[str, np.ndarray]
    seen: dict[str, set[str]]


def collect(samples: Iterable[Sample] | Mapping[str, Sequence[Observation]]) -> list[tuple[str, str, Observation]]:
    """(gesture, sample id, observation) of every sample, in the given order."""
    if isinstance(samples, Mapping):
        return [(g, f"{g}/{n}", o) for g, obs_list in samples.items() for n, o in enumerate(obs_list)]
    return [(s.gesture, f"{s.user}/{s.gesture}/{s.path.name}", s.observation) for s in samples]


def _windows(o: Observation, cfg: ICPConfig) -> tuple[Prepared, ...] | Rejected:
    opts = cfg.prepare_options()
    if cfg.windows:
        return prepare_windows(o, opts)
    one = prepare(o, opts)
    return (one,) if isinstance(one, Prepared) else one


def prepare_samples(
    items: Sequence[tuple[str, str, Observation]], cfg: ICPConfig, *, auto_lines: bool, may_orient: bool
) -> TrainingSet:
    """Phase 1, prepare: pre-process every sample (``cfg`` resolved).

    With ``auto_lines`` (the caller left ``min_aspect`` to training) and aspect-keeping
    clouds, a vocabulary with straight swipes (3DTCGS's left and right swipes: at least half
    of a gesture's samples are lines) has lines as gestures, not degenerate input: they are
    prepared again with ``min_aspect=0``. Two line gestures are one shape in the
    rotation-invariant frame (the 180° rotation is always admissible), so with ``may_orient``
    and a rotating config the result only says so (``orient``), for training in the image frame.
    """
    lines: dict[str, int] = {}
    counts: dict[str, int] = {}
    prepared: list[tuple[str, str, tuple[Prepared, ...] | Rejected]] = []
    for g, sid, o in items:
        wins = _windows(o, cfg)
        prepared.append((g, sid, wins))
        counts[g] = counts.get(g, 0) + 1
        if isinstance(wins, Rejected) and "line" in wins.reason and not g.startswith("_"):
            lines[g] = lines.get(g, 0) + 1
    line_gestures: tuple[str, ...] = ()
    if auto_lines and cfg.aspect == "keep" and any(2 * k >= counts[g] for g, k in lines.items()):
        cfg = replace(cfg, min_aspect=0.0)
        line_gestures = tuple(sorted(g for g, k in lines.items() if 2 * k >= counts[g]))
        if may_orient and cfg.rotate and len(line_gestures) > 1:
            return TrainingSet(cfg, line_gestures=line_gestures, orient=True)
        prepared = [(g, sid, _windows(o, cfg)) for g, sid, o in items]
    out = TrainingSet(cfg, line_gestures=line_gestures)
    for g, sid, wins in prepared:
        if isinstance(wins, Rejected):
            out.rejected.append(sid)
        elif g.startswith("_"):
            out.noise.append(wins)
        else:
            out.by_gesture.setdefault(g, []).append((sid, wins))
    for items_g in out.by_gesture.values():
        del items_g[MAX_TRAINING_SAMPLES:]
    return out


def template(gesture: str, templates: Templates, cfg: ICPConfig) -> Prepared | None:
    """The gesture's canonical path prepared as ``cfg`` prepares samples (None without one)."""
    if gesture not in templates:
        return None
    got = prepare(canonical_observation(templates[gesture]), cfg.prepare_options())
    return got if isinstance(got, Prepared) else None


def _best_window(
    wins: Sequence[Prepared], refs: Sequence[np.ndarray], var_all: Sequence[str], cfg: ICPConfig
) -> tuple[Prepared, float]:
    """The window of a sample that best matches any of ``refs`` (in any variant), and its
    error against them (without the window's cost)."""
    e, _ = error_matrix([w.points for w in wins], refs, [tuple(var_all)] * len(refs), cfg)
    best = e.min(axis=1)
    if len(wins) == 1:
        return wins[0], float(best[0])
    # As the recognizer weighs them; a trimmed window must also be clearly better (20 %).
    cost = window_cost(best, np.array([w.trim_cost for w in wins]), cfg)
    cost[1:] /= 0.8
    k = int(np.argmin(cost))
    return wins[k], float(best[k])


def _inlier_medoids(d: np.ndarray, k: int, path_err: np.ndarray | None) -> list[int]:
    """K medoids of ``d`` chosen among the samples that look like the canonical path
    (``path_err``: each sample's error against it; None: no canonical path, all samples).

    k-medoids spends its second medoid on the outliers when there are some; a reference made
    of a half arrow and the lead-out the windows kept matches everything."""
    if path_err is None or len(path_err) <= k:
        return k_medoids(d, k)
    inl = np.flatnonzero(path_err <= OUTLIER_FACTOR * float(np.median(path_err)))
    if len(inl) <= k:
        return k_medoids(d, k)
    sub = k_medoids(d[np.ix_(inl, inl)], k)
    return sorted(int(inl[i]) for i in sub)


def _medoids(
    pts: Sequence[np.ndarray], k: int, path_err: np.ndarray | None, var_all: Sequence[str], cfg: ICPConfig
) -> tuple[list[int], np.ndarray, set[str]]:
    """IV-F on one gesture's training clouds (at least two): its K medoids (among path-like
    samples, :func:`_inlier_medoids`), each sample's leave-one-out error (against its nearest
    other sample) and the variants in which the samples match each other best."""
    e, which = error_matrix(pts, pts, [tuple(var_all)] * len(pts), cfg)
    seen = {var_all[v] for v in np.unique(which[~np.eye(len(pts), dtype=bool)])}
    d = 0.5 * (e + e.T)
    np.fill_diagonal(d, 0.0)
    loo = (d + np.diag(np.full(len(d), np.inf))).min(axis=1)
    return _inlier_medoids(d, k, path_err), loo, seen


def pick_medoids(data: TrainingSet, per_gesture: int, templates: Templates, var_all: Sequence[str]) -> Selection:
    """Phase 2, medoids (IV-F): per gesture, the medoids of the within-gesture error matrix
    (all candidate variants).

    With windows, the canonical path picks each sample's window, so that lead-ins never seed
    a medoid; without a canonical path, a second round re-picks each sample's window against
    the first medoids.
    """
    cfg, train_cfg = data.cfg, data.train_cfg
    sel = Selection(picked={}, chosen={}, loo={}, seen={})
    for g, items_g in data.by_gesture.items():
        cur = [w[0] for _, w in items_g]
        tpl = template(g, templates, cfg) if cfg.windows else None
        path_err = None
        if tpl is not None:
            best = [_best_window(w, [tpl.points], var_all, train_cfg) for _, w in items_g]
            cur = [p for p, _ in best]
            path_err = np.array([e for _, e in best])
        rounds = 2 if cfg.windows and len(cur) > 1 and tpl is None else 1
        for rnd in range(rounds):
            pts = [p.points for p in cur]
            if len(pts) == 1:
                sel.chosen[g], sel.loo[g] = [0], np.array([np.inf])
                break
            sel.chosen[g], sel.loo[g], sel.seen[g] = _medoids(pts, per_gesture, path_err, var_all, train_cfg)
            if rnd == rounds - 1:
                break
            meds = [cur[i].points for i in sel.chosen[g]]
            cur = [
                cur[i] if i in sel.chosen[g] else _best_window(wins, meds, var_all, train_cfg)[0]
                for i, (_sid, wins) in enumerate(items_g)
            ]
        sel.picked[g] = cur
    return sel


def settle_windows(
    data: TrainingSet,
    sel: Selection,
    per_gesture: int,
    templates: Templates,
    var_all: Sequence[str],
    *,
    auto_aligned: bool,
    auto_direction: bool,
) -> tuple[TrainingSet, Selection, float]:
    """Phase 3, windows: whether the recogniser tries trimming windows; returns the training
    set and selection to go on with, and the share of samples whose picked window is trimmed.

    Trimming windows are worth their risk only when the training data has terminal outliers
    (divers bringing the card in); pen or hand data without them keeps the whole drawing, as a
    stroke's own corners would otherwise be cut. Whole drawings start and end where their
    references do, so the fast method's i <-> i shape terms come on (unless the caller set
    them), and the medoids and leave-one-out errors are taken again, of the whole drawings
    with the errors the recogniser will compute (the threshold is calibrated on them).
    """
    cfg = data.cfg
    if not cfg.windows:
        return data, sel, 0.0
    trimmed = [
        p.window != w[0].window
        for g in data.gestures
        for p, (_s, w) in zip(sel.picked[g], data.by_gesture[g], strict=True)
    ]
    share = float(np.mean(trimmed)) if trimmed else 0.0
    if share >= MIN_TRIMMED_SHARE:
        return data, sel, share
    aligned = ALIGNED_WEIGHT if auto_aligned else cfg.aligned_weight
    direction = DIRECTION_WEIGHT if auto_direction else cfg.direction_weight
    cfg = replace(cfg, windows=False, aligned_weight=aligned, direction_weight=direction)
    data = replace(data, cfg=cfg, noise=[w[:1] for w in data.noise])
    train_cfg = data.train_cfg
    sel = Selection(
        picked={g: [w[0] for _s, w in data.by_gesture[g]] for g in data.gestures},
        chosen=dict(sel.chosen),
        loo=dict(sel.loo),
        seen=dict(sel.seen),
    )
    for g in data.gestures:
        pts = [p.points for p in sel.picked[g]]
        if len(pts) < 2:
            continue
        tpl = template(g, templates, cfg)
        path_err = None
        if tpl is not None and len(pts) > per_gesture:
            path_err = error_matrix(pts, [tpl.points], [var_all], train_cfg)[0][:, 0]
        sel.chosen[g], sel.loo[g], sel.seen[g] = _medoids(pts, per_gesture, path_err, var_all, train_cfg)
    return data, sel, share
