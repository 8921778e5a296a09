"""Training: pick references and learn which variants are admissible (paper section IV-F).

Per gesture, the reference is the medoid of its training samples: the sample with the
smallest mean symmetric error against the others (IV-F); with ``per_gesture=K`` the K
medoids of a k-medoids clustering (greedy build, then swaps), so that a gesture drawn in
several styles keeps one reference per style.

Variant admissibility (issue 4, step 2): a variant of gesture A that makes A look like
another gesture B (the segmented two mirrored is the five; a caret rotated by 180° is a v)
would silently merge them. Training cross-checks every variant of every reference against
the training samples of the other gestures: when a sample of B matches A's variant better
than, or nearly as well as, B's own references, the variant is disabled for A and for B
(variants are their own inverses). A gesture whose mirror image stays admissible and differs
from the gesture itself is *handed*: its matches report handedness as a feature. Every
decision is recorded in the database.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace
from typing import Literal

import numpy as np

from robochat.errors import InputError
from robochat.gestures.database import Decision, GestureDatabase, Reference
from robochat.gestures.geometry import rotation
from robochat.gestures.icp import (
    ALIGNED_WEIGHT,
    DIRECTION_WEIGHT,
    ORIENTED_VARIANTS,
    ICPConfig,
    match_batch,
    window_cost,
)
from robochat.gestures.observation import Observation, Sample
from robochat.gestures.preprocess import Prepared, Rejected, prepare, prepare_windows
from robochat.gestures.shapes import GESTURE_PATHS, canonical_observation
from robochat.gestures.variants import VARIANTS, apply_variant, compose_variants, stack_variants, variant

__all__ = [
    "DEFAULT_MAX_RATIO",
    "DEFAULT_THRESHOLD",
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
# Keep the trimming windows when at least this share of training samples needed one.
MIN_TRIMMED_SHARE = 0.1
DEFAULT_MAX_RATIO = 0.5
# Never calibrate below this: identical training samples would otherwise reject everything.
MIN_THRESHOLD = 0.0005
# A variant of A conflicts with B when a B sample matches it within this factor of B's own error.
CONFLICT_MARGIN = 1.25
# ... or, when B has a single sample (its own error is unknown), within this error: about the
# error between two drawings of one gesture by one person.
CONFLICT_FLOOR = 0.0025
MAX_TRAINING_SAMPLES = 400
# Spatial (time-free) error between a reference's mirror image and its best rotation above
# which the mirror image counts as a different hand (median over the gesture's references;
# unit-normalised clouds: symmetric shapes score 0.0003-0.0017 from noise, the half arrow and
# the segmented digits 0.0026-0.0046).
HANDED_MIN = 0.0022  # per gesture: bounds the O(n^2) medoid search


def error_matrix(
    observations: Sequence[np.ndarray],
    references: Sequence[np.ndarray],
    variants: Sequence[Sequence[str]],
    cfg: ICPConfig,
) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric errors of each observation (P, 3) against each reference, best variant.

    Returns ``errors`` shape (n_obs, n_refs) and ``which`` (n_obs, n_refs): the index into
    ``variants[r]`` of the best variant. One batched ICP run per observation.
    """
    stack, mask, ref_arr, var_arr, _names = stack_variants(references, variants)
    n_obs, n_ref = len(observations), len(references)
    errors = np.full((n_obs, n_ref), np.inf)
    which = np.zeros((n_obs, n_ref), dtype=int)
    if not len(stack):
        return errors, which
    for i, obs in enumerate(observations):
        got = match_batch(obs, stack, cfg, mask, groups=ref_arr)
        err = np.where(got.coarse, np.inf, got.error)
        for r in range(n_ref):
            sel = np.flatnonzero(ref_arr == r)
            if len(sel):
                k = sel[int(np.argmin(err[sel]))]
                errors[i, r] = err[k]
                which[i, r] = var_arr[k]
    return errors, which


def error_tensor(
    observations: Sequence[np.ndarray],
    references: Sequence[np.ndarray],
    variants: Sequence[str],
    cfg: ICPConfig,
) -> np.ndarray:
    """Shape (n_obs, n_refs, n_variants): the symmetric error of every observation against
    every reference in every variant; one batched ICP run per observation."""
    n_ref, n_var = len(references), len(variants)
    cand = [apply_variant(r, v) for r in references for v in variants]
    m = max(len(c) for c in cand)
    stack = np.zeros((len(cand), m, 3))
    mask = np.zeros((len(cand), m), dtype=bool)
    for k, c in enumerate(cand):
        stack[k, : len(c)] = c
        mask[k, : len(c)] = True
    out = np.full((len(observations), n_ref, n_var), np.inf)
    for i, obs in enumerate(observations):
        got = match_batch(obs, stack, cfg, None if mask.all() else mask)
        out[i] = np.where(got.coarse, np.inf, got.error).reshape(n_ref, n_var)
    return out


def mirror_distance(points: np.ndarray, step_deg: float = 5.0) -> float:
    """Time-free symmetric chamfer error (mean squared distance) between a cloud (P, 3) and
    its mirror image at the best rotation (a sweep in ``step_deg`` steps about the centroid)."""
    xy = points[:, :2] - points[:, :2].mean(axis=0)
    mirrored = xy * np.array([1.0, -1.0])
    ang = np.radians(np.arange(0.0, 360.0, step_deg))
    rot = np.stack([np.stack([np.cos(ang), -np.sin(ang)], -1), np.stack([np.sin(ang), np.cos(ang)], -1)], -2)
    cand = mirrored[None] @ rot.transpose(0, 2, 1)  # (A, P, 2)
    d = ((cand[:, :, None, :] - xy[None, None, :, :]) ** 2).sum(axis=3)
    sym = 0.5 * (d.min(axis=2).mean(axis=1) + d.min(axis=1).mean(axis=1))
    return float(sym.min())


def k_medoids(dist: np.ndarray, k: int, *, iterations: int = 20) -> list[int]:
    """Indices of ``k`` medoids of a (n, n) dissimilarity matrix (greedy build, then swaps).

    With k == 1 this is the paper's medoid (IV-F): the sample of smallest mean error.
    """
    n = len(dist)
    if k >= n:
        return list(range(n))
    d = np.where(np.isfinite(dist), dist, np.nanmax(np.where(np.isfinite(dist), dist, 0)) * 10 + 1)
    medoids = [int(np.argmin(d.sum(axis=1)))]
    while len(medoids) < k:
        near = d[:, medoids].min(axis=1)
        gain = np.maximum(near[None, :] - d, 0).sum(axis=1)
        gain[medoids] = -1
        medoids.append(int(np.argmax(gain)))
    cost = d[:, medoids].min(axis=1).sum()
    for _ in range(iterations):  # capped swap phase
        improved = False
        for mi in range(k):
            for cand in range(n):
                if cand in medoids:
                    continue
                trial = medoids.copy()
                trial[mi] = cand
                c = d[:, trial].min(axis=1).sum()
                if c < cost - 1e-12:
                    medoids, cost, improved = trial, c, True
        if not improved:
            break
    return sorted(medoids)


def _frame(ref: Prepared, template: Prepared | None, cfg: ICPConfig) -> tuple[float, bool]:
    """The reference's principal-axis frame in the gesture's canonical frame (angle, mirrored).

    With a canonical template, match the reference onto it over all variants: the chain
    Rot(-theta) . V . Rot(-template angle) maps canonical -> reference frame. Without one, the
    canonical frame is the training image itself.
    """
    if template is None:
        return ref.angle, False
    cands = np.stack([apply_variant(template.points, v) for v in VARIANTS])
    got = match_batch(ref.points, cands, replace(cfg, prune_after=0))
    # A symmetric gesture matches several variants equally: the first of the tied ones, with
    # a tolerance, so that rounding (compiled or numpy matching) cannot flip the frame.
    e_min = float(got.error.min())
    b = int(np.argmax(got.error <= e_min + 1e-6 * abs(e_min) + 1e-9))
    f = rotation(-math.degrees(float(got.theta[b]))) @ variant(VARIANTS[b]).spatial @ rotation(-template.angle)
    mirrored = float(np.linalg.det(f)) < 0
    g = (np.diag([1.0, -1.0]) @ f) if mirrored else f
    return -math.degrees(math.atan2(g[1, 0], g[0, 0])), mirrored


def _windows(o: Observation, cfg: ICPConfig) -> tuple[Prepared, ...] | Rejected:
    opts = cfg.prepare_options()
    if cfg.windows:
        return prepare_windows(o, opts)
    one = prepare(o, opts)
    return (one,) if isinstance(one, Prepared) else one


def _template(gesture: str, templates: Mapping[str, Sequence[tuple[float, float]]], cfg: ICPConfig) -> Prepared | None:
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


# A training sample whose best window is this many times the median error off its gesture's
# canonical path (a lead-in the windows could not cut) may not become a reference.
OUTLIER_FACTOR = 2.5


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


# Two references of different gestures this close in the identity variant of the
# rotation-invariant frame are the same shape drawn in other directions (3DTCGS's left and
# right swipes: 0.003); the closest different gestures of the $1 logs and of the diver
# vocabulary are 0.012-0.015 apart. About twice CONFLICT_FLOOR.
MERGE_FLOOR = 0.005


def _merged_by_rotation(ref_list: Sequence[tuple[str, str, Prepared]], cfg: ICPConfig) -> tuple[str, str, float] | None:
    """The closest pair of different gestures whose references the rotation-invariant
    frame makes nearly identical (identity variant, below MERGE_FLOOR), or None."""
    pts = [p.points for _, _, p in ref_list]
    e, _ = error_matrix(pts, pts, [("identity",)] * len(pts), cfg)
    d = np.minimum(e, e.T)
    best: tuple[str, str, float] | None = None
    for i, (gi, _, _) in enumerate(ref_list):
        for j in range(i + 1, len(ref_list)):
            gj = ref_list[j][0]
            if gi != gj and d[i, j] < MERGE_FLOOR and (best is None or d[i, j] < best[2]):
                best = (gi, gj, float(d[i, j]))
    return best


def _train_oriented(
    samples: Iterable[Sample] | Mapping[str, Sequence[Observation]],
    per_gesture: int,
    cfg: ICPConfig,
    threshold: float | None,
    max_ratio: float | None,
    learn_variants: bool,
    cross_check: bool,
    templates: Mapping[str, Sequence[tuple[float, float]]] | None,
    meta: Mapping[str, object] | None,
    why: dict[str, object],
) -> GestureDatabase:
    """Train again in the image frame (:meth:`ICPConfig.oriented`, identity variant), with
    ``why`` the vocabulary needs it recorded in ``meta["oriented"]``."""
    oriented_meta = dict(meta or {})
    oriented_meta["oriented"] = why
    return train_database(
        samples,
        per_gesture=per_gesture,
        config=ICPConfig.oriented(method=cfg.method),
        threshold=threshold,
        max_ratio=max_ratio,
        variants=ORIENTED_VARIANTS,
        learn_variants=learn_variants,
        cross_check=cross_check,
        templates=templates,
        meta=oriented_meta,
        orientation="invariant",
    )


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
    templates: Mapping[str, Sequence[tuple[float, float]]] | None = None,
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
    stay, and the cross-check then disables those that merge two gestures. ``templates``: canonical vertex paths that
    define orientation (default: the six gestures of issue 4). Raises :class:`InputError`
    when no gesture has a usable sample. ``orientation="auto"``: when the rotation-invariant
    frame makes two gestures of the vocabulary nearly identical (references of different
    gestures within MERGE_FLOOR in the identity variant, or two gestures that are straight
    lines, as a left and a right swipe), the vocabulary tells gestures by direction and the
    database is trained with
    :meth:`ICPConfig.oriented` and the identity variant instead (recorded in ``meta``);
    "invariant" never switches.
    """
    auto_aligned = config is None or config.aligned_weight is None
    auto_direction = config is None or config.direction_weight is None
    cfg = (config or ICPConfig()).resolved()
    if templates is None:
        templates = GESTURE_PATHS
    items: list[tuple[str, str, Observation]] = []
    if not isinstance(samples, Mapping):
        samples = list(samples)  # may be needed twice (orientation)
    if isinstance(samples, Mapping):
        for g, obs_list in samples.items():
            for n, o in enumerate(obs_list):
                items.append((g, f"{g}/{n}", o))
    else:
        for s in samples:
            items.append((s.gesture, f"{s.user}/{s.gesture}/{s.path.name}", s.observation))
    by_gesture: dict[str, list[tuple[str, tuple[Prepared, ...]]]] = {}
    noise: list[tuple[Prepared, ...]] = []
    rejected: list[str] = []
    lines: dict[str, int] = {}
    counts: dict[str, int] = {}
    prepared: list[tuple[str, str, tuple[Prepared, ...] | Rejected]] = []
    for g, sid, o in items:
        wins = _windows(o, cfg)
        prepared.append((g, sid, wins))
        counts[g] = counts.get(g, 0) + 1
        if isinstance(wins, Rejected) and "line" in wins.reason and not g.startswith("_"):
            lines[g] = lines.get(g, 0) + 1
    auto_lines = config is None or config.min_aspect is None
    if auto_lines and cfg.aspect == "keep" and any(2 * k >= counts[g] for g, k in lines.items()):
        # A vocabulary with straight swipes (3DTCGS's left and right swipes): at least half
        # of a gesture's samples are lines, so lines are gestures here, not degenerate input.
        cfg = replace(cfg, min_aspect=0.0)
        line_gestures = sorted(g for g, k in lines.items() if 2 * k >= counts[g])
        if orientation == "auto" and cfg.rotate and len(line_gestures) > 1:
            # Two line gestures are one shape in the rotation-invariant frame (the 180°
            # rotation is always admissible): only orientation tells them apart, whether or
            # not their references happen to fall within MERGE_FLOOR of each other.
            return _train_oriented(
                samples,
                per_gesture,
                cfg,
                threshold,
                max_ratio,
                learn_variants,
                cross_check,
                templates,
                meta,
                {"lines": line_gestures},
            )
        prepared = [(g, sid, _windows(o, cfg)) for g, sid, o in items]
    for g, sid, wins in prepared:
        if isinstance(wins, Rejected):
            rejected.append(sid)
            continue
        if g.startswith("_"):
            noise.append(wins)
        else:
            by_gesture.setdefault(g, []).append((sid, wins))
    if not by_gesture:
        raise InputError("no usable training sample (every sample was rejected or none given)")
    gestures = tuple(by_gesture)
    var_all = tuple(v for v in VARIANTS if v in set(variants)) or ("identity",)
    train_cfg = replace(cfg, prune_after=0)

    # IV-F: medoids per gesture from the within-gesture error matrix (all candidate variants).
    # With windows, a second round re-picks each sample's window against the first medoids,
    # so that lead-ins do not end up in the references.
    chosen: dict[str, list[int]] = {}
    loo: dict[str, np.ndarray] = {}
    picked: dict[str, list[Prepared]] = {}
    seen: dict[str, set[str]] = {}
    for g, items_g in by_gesture.items():
        items_g[:] = items_g[:MAX_TRAINING_SAMPLES]
        cur = [w[0] for _, w in items_g]
        tpl = _template(g, templates, cfg) if cfg.windows else None
        path_err = None
        if tpl is not None:
            # The canonical path picks each sample's window: lead-ins never seed a medoid.
            best = [_best_window(w, [tpl.points], var_all, train_cfg) for _, w in items_g]
            cur = [p for p, _ in best]
            path_err = np.array([e for _, e in best])
        rounds = 2 if cfg.windows and len(cur) > 1 and tpl is None else 1
        for rnd in range(rounds):
            pts = [p.points for p in cur]
            if len(pts) == 1:
                chosen[g], loo[g] = [0], np.array([np.inf])
                break
            chosen[g], loo[g], seen[g] = _medoids(pts, per_gesture, path_err, var_all, train_cfg)
            if rnd == rounds - 1:
                break
            meds = [cur[i].points for i in chosen[g]]
            cur = [
                cur[i] if i in chosen[g] else _best_window(wins, meds, var_all, train_cfg)[0]
                for i, (_sid, wins) in enumerate(items_g)
            ]
        picked[g] = cur

    if cfg.windows:
        # Trimming windows are worth their risk only when the training data has terminal
        # outliers (divers bringing the card in); pen or hand data without them keeps the
        # whole drawing, as a stroke's own corners would otherwise be cut.
        trimmed = [
            p.window != w[0].window for g in gestures for p, (_s, w) in zip(picked[g], by_gesture[g], strict=True)
        ]
        share = float(np.mean(trimmed)) if trimmed else 0.0
        if share < MIN_TRIMMED_SHARE:
            # Whole drawings start and end where their references do: the fast method's
            # i <-> i residual then separates shapes that nearest points merge (brackets).
            aligned = ALIGNED_WEIGHT if auto_aligned else cfg.aligned_weight
            direction = DIRECTION_WEIGHT if auto_direction else cfg.direction_weight
            cfg = replace(cfg, windows=False, aligned_weight=aligned, direction_weight=direction)
            train_cfg = replace(train_cfg, windows=False, aligned_weight=aligned, direction_weight=direction)
            picked = {g: [w[0] for _s, w in by_gesture[g]] for g in gestures}
            noise = [w[:1] for w in noise]
            # Medoids and leave-one-out errors again, of the whole drawings with the errors
            # the recogniser will compute (the threshold is calibrated on them).
            for g in gestures:
                pts = [p.points for p in picked[g]]
                if len(pts) < 2:
                    continue
                tpl = _template(g, templates, cfg)
                path_err = None
                if tpl is not None and len(pts) > per_gesture:
                    path_err = error_matrix(pts, [tpl.points], [var_all], train_cfg)[0][:, 0]
                chosen[g], loo[g], seen[g] = _medoids(pts, per_gesture, path_err, var_all, train_cfg)
    else:
        share = 0.0

    ref_list: list[tuple[str, str, Prepared]] = [
        (g, by_gesture[g][i][0], picked[g][i]) for g in gestures for i in chosen[g]
    ]
    if orientation == "auto" and cfg.rotate and len(gestures) > 1:
        merged = _merged_by_rotation(ref_list, train_cfg)
        if merged is not None:
            return _train_oriented(
                samples,
                per_gesture,
                cfg,
                threshold,
                max_ratio,
                learn_variants,
                cross_check,
                templates,
                meta,
                {"merged": list(merged[:2]), "error": round(merged[2], 6)},
            )
    allowed: dict[str, set[str]] = {g: set(var_all) for g in gestures}
    decisions: list[Decision] = []
    if learn_variants:
        # A variant is admissible when the training samples show the gesture drawn that way
        # (some sample matches another best in it). The 180° rotation always is: PCA fixes
        # the principal axis only up to its direction, whatever the diver did.
        for g in gestures:
            keep = ({"identity", "rot180"} & set(var_all)) | seen.get(g, set())
            for v in sorted(allowed[g] - keep, key=VARIANTS.index):
                decisions.append(Decision(g, v, "", math.inf, math.inf, "unseen"))
            allowed[g] = keep
    if cross_check and len(gestures) > 1:
        ref_pts = [p.points for _, _, p in ref_list]
        ref_g = np.array([gestures.index(g) for g, _, _ in ref_list])
        ref_sid = [sid for _, sid, _ in ref_list]
        obs_pts, obs_g, obs_sid, obs_own = [], [], [], []
        for gi, g in enumerate(gestures):
            for i, p in enumerate(picked[g]):
                obs_pts.append(p.points)
                obs_g.append(gi)
                obs_sid.append(by_gesture[g][i][0])
                obs_own.append(loo[g][i])
        tensor = error_tensor(obs_pts, ref_pts, var_all, train_cfg)  # (n_obs, n_ref, n_var)
        typical = [
            float(np.median(loo[g][np.isfinite(loo[g])])) if np.isfinite(loo[g]).any() else math.inf for g in gestures
        ]
        for vi, v in enumerate(var_all):
            if v == "identity":
                continue
            for si in range(len(obs_pts)):
                b = obs_g[si]
                mine = (ref_g == b) & np.array([sid != obs_sid[si] for sid in ref_sid])
                own_err = float(tensor[si][mine].min()) if mine.any() else float("inf")
                if not np.isfinite(own_err):
                    own_err = float(obs_own[si])
                # A badly drawn sample (own error far above its gesture's typical one) must
                # not disable variants: its own error counts at most as the median.
                own_err = min(own_err, float(typical[b]))
                limit = max(own_err * CONFLICT_MARGIN, 0.5 * CONFLICT_FLOOR) if np.isfinite(own_err) else CONFLICT_FLOOR
                for ri in np.flatnonzero(ref_g != b):
                    a = gestures[ref_g[ri]]
                    err_v = float(tensor[si, ri, vi])
                    if v in allowed[a] and err_v <= limit:
                        # A in v looks like B, so A in v.u looks like B in u for the
                        # rotations and reversals u that B admits (and B in v.u like A in
                        # u): disable that coset too, since the samples need not show it.
                        bad_a = {compose_variants(v, u) for u in allowed[gestures[b]] if not variant(u).mirror}
                        bad_b = {compose_variants(v, u) for u in allowed[a] if not variant(u).mirror}
                        for x, y, bad in ((a, gestures[b], bad_a), (gestures[b], a, bad_b)):
                            for u in sorted(bad - {"identity"}):
                                if u in allowed[x]:
                                    allowed[x].discard(u)
                                    decisions.append(Decision(x, u, y, err_v, float(own_err), "disabled"))

    handed: set[str] = set()
    for g in gestures:
        if not any(variant(v).mirror for v in allowed[g]):
            continue
        # Handed: the mirror image is admissible and differs in shape from every rotation of
        # the gesture (half_arrow: the other turn direction); a square's mirror is a square.
        dist = float(np.median([mirror_distance(p.points) for gg, _, p in ref_list if gg == g]))
        if dist > HANDED_MIN:
            handed.add(g)
            first_m = next(v for v in VARIANTS if variant(v).mirror and v in allowed[g])
            decisions.append(Decision(g, first_m, g, dist, HANDED_MIN, "handedness"))

    references = tuple(_make_refs(ref_list, allowed, templates, cfg))
    # Acceptance threshold: above nearly all leave-one-out own errors, below every non-gesture.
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
            from robochat.gestures.recognizer import Recognizer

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

    info: dict[str, object] = {
        "samples": {g: len(v) for g, v in by_gesture.items()},
        "noise_samples": len(noise),
        "rejected": rejected[:50],
        "per_gesture": per_gesture,
        "trimmed_share": round(share, 4),
        "calibration": calib,
    }
    info.update(dict(meta or {}))
    return GestureDatabase(
        references=references,
        config=cfg,
        threshold=float(threshold),
        thresholds=per,
        max_ratio=max_ratio,
        gestures=gestures,
        handed=frozenset(handed),
        decisions=tuple(decisions),
        meta=info,
    )


def _make_refs(
    ref_list: Sequence[tuple[str, str, Prepared]],
    allowed: Mapping[str, set[str]],
    templates: Mapping[str, Sequence[tuple[float, float]]],
    cfg: ICPConfig,
) -> list[Reference]:
    tpl_cache: dict[str, Prepared | None] = {}
    out = []
    for g, sid, p in ref_list:
        if g not in tpl_cache:
            tpl_cache[g] = _template(g, templates, cfg)
        angle, mirrored = _frame(p, tpl_cache[g], cfg)
        vs = tuple(v for v in VARIANTS if v in allowed[g]) or ("identity",)
        out.append(Reference(g, p.points, vs, sid, angle, mirrored))
    return out
