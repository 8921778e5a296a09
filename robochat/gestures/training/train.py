"""Training: pick references and learn which variants are admissible (paper section IV-F).

:func:`train_database` runs named phases, each a function with its own docstring:

1. prepare (:func:`~robochat.gestures.training.select.prepare_samples`): every sample
   pre-processed, lines let in when the vocabulary draws them;
2. medoids (:func:`~robochat.gestures.training.select.pick_medoids`): per gesture, the reference
   is the medoid of its training samples, the sample with the smallest mean symmetric error
   against the others (IV-F); with ``per_gesture=K`` the K medoids of a k-medoids clustering,
   so that a gesture drawn in several styles keeps one reference per style;
3. windows (:func:`~robochat.gestures.training.select.settle_windows`): trimming windows kept
   only when the data needs them;
4. orientation (:func:`~robochat.gestures.training.variants.merged_by_rotation`): the image
   frame instead when rotation invariance merges two gestures;
5. variants (:func:`~robochat.gestures.training.variants.seen_variants`,
   :func:`~robochat.gestures.training.variants.cross_check_variants`): the variants the samples show, less
   those that make one gesture look like another;
6. handedness (:func:`~robochat.gestures.training.variants.handedness`);
7. calibration (:func:`calibrate`): the acceptance thresholds and the ratio test.

Every decision is recorded in the database.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from robochat.errors import InputError
from robochat.gestures.config import ORIENTED_VARIANTS, ICPConfig
from robochat.gestures.database import Decision, GestureDatabase, Reference
from robochat.gestures.observation import Observation, Sample
from robochat.gestures.prepare.preprocess import Prepared
from robochat.gestures.recognizer import Recognizer
from robochat.gestures.shapes import GESTURE_PATHS, canonical_observation
from robochat.gestures.training.pairwise import error_matrix, error_tensor, k_medoids, mirror_distance
from robochat.gestures.training.select import (
    Selection,
    Templates,
    TrainingSet,
    collect,
    pick_medoids,
    prepare_samples,
    settle_windows,
)
from robochat.gestures.training.variants import (
    cross_check_variants,
    handedness,
    make_references,
    merged_by_rotation,
    reference_list,
    seen_variants,
)
from robochat.gestures.variants import VARIANTS

__all__ = [
    "DEFAULT_MAX_RATIO",
    "DEFAULT_THRESHOLD",
    "LENIENT_THRESHOLD",
    "MIN_THRESHOLD",
    "Calibration",
    "calibrate",
    "canonical_observation",
    "error_matrix",
    "error_tensor",
    "k_medoids",
    "mirror_distance",
    "train_database",
]

# Acceptance threshold when training data cannot calibrate one (a single sample per gesture).
DEFAULT_THRESHOLD = 0.003
# ... and when no non-gestures are given to calibrate against.
LENIENT_THRESHOLD = 0.02
DEFAULT_MAX_RATIO = 0.5
# Never calibrate below this: identical training samples would otherwise reject everything.
MIN_THRESHOLD = 0.0005


@dataclass(frozen=True)
class Calibration:
    """What :func:`calibrate` decided: the global ``threshold``, the lower ``thresholds`` of the
    gestures that non-gestures come close to, the ratio test's ``max_ratio`` and the numbers
    behind them (``info``, recorded in the database's meta)."""

    threshold: float
    max_ratio: float
    thresholds: dict[str, float] = field(default_factory=dict)
    info: dict[str, object] = field(default_factory=dict)


def calibrate(
    references: tuple[Reference, ...],
    cfg: ICPConfig,
    gestures: tuple[str, ...],
    handed: set[str],
    loo: Mapping[str, np.ndarray],
    noise: Sequence[tuple[Prepared, ...]],
    threshold: float | None,
    max_ratio: float | None,
) -> Calibration:
    """Phase 7, calibration: the acceptance threshold above nearly all leave-one-out own errors
    (``loo``) and, per gesture, below the non-gestures (``noise``) that match it; the ratio
    test on when there are non-gestures. ``threshold`` / ``max_ratio`` given are kept."""
    finite = np.concatenate([x[np.isfinite(x)] for x in loo.values()]) if loo else np.zeros(0)
    calib: dict[str, object] = {}
    per: dict[str, float] = {}
    if max_ratio is None:
        max_ratio = DEFAULT_MAX_RATIO if noise else 1.0
    if threshold is None:
        # Without non-gestures to stay below, be generous: a rejection costs a real gesture.
        thr = float(np.quantile(finite, 0.99)) * (1.3 if noise else 3.0) if len(finite) >= 5 else 0.0
        # The direction term's share of an error is a tangent mismatch, not a foreign shape:
        # without non-gestures it widens the lenient floor (up to 60 degrees off on average).
        thr = max(thr, DEFAULT_THRESHOLD if noise else LENIENT_THRESHOLD + float(cfg.direction_weight or 0.0))
        if noise:
            rec_db = GestureDatabase(
                references=references,
                config=cfg,
                threshold=math.inf,
                max_ratio=max_ratio,
                gestures=gestures,
                handed=frozenset(handed),
            )
            rz = Recognizer(rec_db, max_ratio=max_ratio)
            got = [rz.recognize_prepared(w) for w in noise]
            # Only non-gestures that pass the ratio test can be accepted: each gesture's
            # threshold stays below those that match it best (a near-line can look like a
            # half arrow without costing the square its threshold).
            for r in got:
                if r.best is not None and r.gesture is not None:  # passed the ratio test
                    per[r.best] = min(per.get(r.best, thr), max(r.error * 0.95, MIN_THRESHOLD))
            calib["noise_limited"] = {g: round(v, 6) for g, v in sorted(per.items())}
        threshold = max(thr, MIN_THRESHOLD)
    calib["loo_q99"] = round(float(np.quantile(finite, 0.99)), 6) if len(finite) else None
    return Calibration(threshold=float(threshold), max_ratio=max_ratio, thresholds=per, info=calib)


def train_database(
    samples: Iterable[Sample] | Mapping[str, Sequence[Observation]],
    *,
    per_gesture: int = 1,
    config: ICPConfig | None = None,
    threshold: float | None = None,
    max_ratio: float | None = None,
    variants: Sequence[str] = VARIANTS,
    learn_variants: bool = True,
    cross_check: bool = True,
    templates: Templates | None = None,
    meta: Mapping[str, object] | None = None,
    orientation: Literal["auto", "invariant"] = "auto",
) -> GestureDatabase:
    """Train a database from samples (IV-F).

    ``samples``: :class:`Sample` objects (as from ``iter_dataset``; gestures whose name starts
    with ``_`` are non-gestures, used to keep the threshold below them) or a mapping
    ``{gesture: [Observation, ...]}``. ``per_gesture``: references per gesture (K medoids;
    all samples when there are at most K). ``threshold``: the acceptance threshold; None
    calibrates it from the leave-one-out errors and lowers it per gesture below the
    non-gestures that match that gesture (``thresholds``). ``max_ratio``: a
    match must have at most this share of the runner-up's error (None: calibrated against
    the non-gestures when there are some, else off). ``variants``: the candidate variants;
    with ``learn_variants`` only those the training samples show (plus the 180° rotation)
    stay, and the cross-check then disables those that merge two gestures. ``templates``:
    canonical vertex paths that define orientation (default: the six gestures of issue 4,
    :data:`robochat.gestures.shapes.GESTURE_PATHS`). Raises :class:`InputError` when no
    gesture has a usable sample. ``orientation="auto"``: trained in the image frame instead
    when the vocabulary tells gestures by direction (:func:`_oriented`); "invariant" never
    switches.
    """
    tpls = GESTURE_PATHS if templates is None else templates
    if not isinstance(samples, Mapping):
        samples = list(samples)  # may be needed twice (orientation)
    again: dict[str, Any] = {"per_gesture": per_gesture, "threshold": threshold, "max_ratio": max_ratio}
    again.update(templates=templates, learn_variants=learn_variants, cross_check=cross_check, config=config, meta=meta)
    # 1. prepare
    data = _prepared(samples, config, orientation)
    if data.orient:
        return _oriented(samples, {"lines": list(data.line_gestures)}, again)
    if not data.by_gesture:
        raise InputError("no usable training sample (every sample was rejected or none given)")
    var_all = tuple(v for v in VARIANTS if v in set(variants)) or ("identity",)
    # 2. medoids and 3. windows
    data, sel, share = _medoids_and_windows(data, per_gesture, tpls, var_all, config)
    gestures, cfg = data.gestures, data.cfg
    ref_list = reference_list(data, sel)
    # 4. orientation
    if orientation == "auto" and cfg.rotate and len(gestures) > 1:
        merged = merged_by_rotation(ref_list, data.train_cfg)
        if merged is not None:
            return _oriented(samples, {"merged": list(merged[:2]), "error": round(merged[2], 6)}, again)
    # 5. variants (those the samples show, then the cross-check) and 6. handedness
    allowed, handed, decisions = _variants_and_hands(data, sel, ref_list, var_all, learn_variants, cross_check)
    # 7. calibration
    info = {"per_gesture": per_gesture, "trimmed_share": round(share, 4)}
    return _calibrated(data, sel, ref_list, allowed, handed, decisions, tpls, threshold, max_ratio, info, meta)


def _prepared(
    samples: list[Sample] | Mapping[str, Sequence[Observation]], config: ICPConfig | None, orientation: str
) -> TrainingSet:
    """Training phase 1: every sample pre-processed, lines let in when the vocabulary draws
    them (unless the caller's config sets ``min_aspect``)."""
    return prepare_samples(
        collect(samples),
        (config or ICPConfig()).resolved(),
        auto_lines=config is None or config.min_aspect is None,
        may_orient=orientation == "auto",
    )


def _oriented(
    samples: list[Sample] | Mapping[str, Sequence[Observation]], why: dict[str, object], again: dict[str, Any]
) -> GestureDatabase:
    """Train again in the image frame (:meth:`ICPConfig.oriented`, identity variant), with
    ``why`` the vocabulary needs it recorded in ``meta["oriented"]``; ``again``: the caller's
    other arguments.

    When the rotation-invariant frame makes two gestures of the vocabulary nearly identical
    (references of different gestures within MERGE_FLOOR in the identity variant, or two
    gestures that are straight lines, as a left and a right swipe), the vocabulary tells
    gestures by direction."""
    config, meta = again["config"], again["meta"]
    options = {k: v for k, v in again.items() if k not in ("config", "meta")}
    config_o = ICPConfig.oriented(method=(config or ICPConfig()).method)
    meta_o = {**(meta or {}), "oriented": why}
    return train_database(
        samples, config=config_o, meta=meta_o, orientation="invariant", variants=ORIENTED_VARIANTS, **options
    )


def _medoids_and_windows(
    data: TrainingSet, per_gesture: int, tpls: Templates, var_all: tuple[str, ...], config: ICPConfig | None
) -> tuple[TrainingSet, Selection, float]:
    """Training phases 2 and 3: the medoids, then the trimming windows settled (the shape
    terms chosen with them where the caller's config leaves them to training)."""
    sel = pick_medoids(data, per_gesture, tpls, var_all)
    auto = {"auto_aligned": config is None or config.aligned_weight is None}
    auto["auto_direction"] = config is None or config.direction_weight is None
    return settle_windows(data, sel, per_gesture, tpls, var_all, **auto)


def _variants_and_hands(
    data: Any, sel: Any, ref_list: Any, var_all: tuple[str, ...], learn_variants: bool, cross_check: bool
) -> tuple[dict[str, set[str]], set[str], list[Decision]]:
    """Training phases 5 and 6: each gesture's variants (those the samples show, then the
    cross-check against the other gestures) and which gestures are handed, with the decisions."""
    gestures = data.gestures
    allowed: dict[str, set[str]] = {g: set(var_all) for g in gestures}
    decisions: list[Decision] = []
    if learn_variants:
        allowed, unseen = seen_variants(gestures, var_all, sel.seen)
        decisions += unseen
    if cross_check and len(gestures) > 1:
        allowed, disabled = cross_check_variants(data, sel, ref_list, allowed, var_all)
        decisions += disabled
    handed, hand_decisions = handedness(gestures, allowed, ref_list)
    return allowed, handed, decisions + list(hand_decisions)


def _calibrated(
    data: Any, sel: Any, ref_list: Any, allowed: dict[str, set[str]], handed: Any, decisions: list[Decision],
    tpls: Templates, threshold: float | None, max_ratio: float | None, info: Mapping[str, object],
    meta: Mapping[str, object] | None,
) -> GestureDatabase:  # fmt: skip
    """Training phase 7: the references made, the thresholds and ratio test calibrated; the
    database, its ``meta`` in this order: samples, noise samples, rejected, ``info``, the
    calibration, ``meta``."""
    cfg, gestures = data.cfg, data.gestures
    references = make_references(ref_list, allowed, tpls, cfg)
    cal = calibrate(references, cfg, gestures, handed, sel.loo, data.noise, threshold, max_ratio)
    db_meta: dict[str, Any] = {
        "samples": {g: len(v) for g, v in data.by_gesture.items()},
        "noise_samples": len(data.noise),
        "rejected": data.rejected[:50],
        **info,
        "calibration": cal.info,
        **dict(meta or {}),
    }
    return GestureDatabase(
        references=references,
        config=cfg,
        threshold=cal.threshold,
        thresholds=cal.thresholds,
        max_ratio=cal.max_ratio,
        gestures=gestures,
        handed=frozenset(handed),
        decisions=tuple(decisions),
        meta=db_meta,
    )
