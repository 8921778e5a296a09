"""Training phases that decide how references may be matched: orientation, variants, handedness.

4. :func:`merged_by_rotation`: whether the rotation-invariant frame merges two gestures (then
   the vocabulary tells gestures by direction and is trained in the image frame).
5. :func:`seen_variants` and :func:`cross_check_variants`: a variant is admissible when the samples show
   it, unless it makes one gesture look like another (issue 4, step 2: the segmented two
   mirrored is the five; a caret rotated by 180° is a v). Variants are their own inverses, so a
   conflict disables the variant for both gestures.
6. :func:`handedness`: a gesture whose mirror image stays admissible and differs from the
   gesture itself is *handed*; its matches report handedness as a feature.

Every decision is recorded (:class:`robochat.gestures.database.Decision`). :func:`make_references`
then fixes each reference's frame against its gesture's canonical path.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from robochat.gestures.config import ICPConfig
from robochat.gestures.database import Decision, Reference
from robochat.gestures.geometry import rotation
from robochat.gestures.matching.icp import match_batch
from robochat.gestures.prepare.preprocess import Prepared
from robochat.gestures.training.pairwise import error_matrix, error_tensor, mirror_distance
from robochat.gestures.training.select import Selection, Templates, TrainingSet, template
from robochat.gestures.variants import VARIANTS, apply_variant, compose_variants, variant

__all__ = [
    "CONFLICT_FLOOR",
    "CONFLICT_MARGIN",
    "HANDED_MIN",
    "MERGE_FLOOR",
    "RefEntry",
    "cross_check_variants",
    "handedness",
    "make_references",
    "merged_by_rotation",
    "reference_frame",
    "reference_list",
    "seen_variants",
]

# A variant of A conflicts with B when a B sample matches it within this factor of B's own error.
CONFLICT_MARGIN = 1.25
# ... or, when B has a single sample (its own error is unknown), within this error: about the
# error between two drawings of one gesture by one person.
CONFLICT_FLOOR = 0.0025
# Two references of different gestures this close in the identity variant of the
# rotation-invariant frame are one shape drawn in other directions; different gestures of the
# $1 logs and of the diver vocabulary stay well apart (docs/dev/decisions.md). About twice CONFLICT_FLOOR.
MERGE_FLOOR = 0.005
# Spatial (time-free) error between a reference's mirror image and its best rotation above
# which the mirror image counts as a different hand (median over the gesture's references;
# between what symmetric shapes score from noise and what the half arrow and the segmented
# digits score: docs/dev/decisions.md).
HANDED_MIN = 0.0022

RefEntry = tuple[str, str, Prepared]  # gesture, sample id, the picked window


def reference_list(data: TrainingSet, sel: Selection) -> list[RefEntry]:
    """The chosen references, gesture by gesture."""
    return [(g, data.by_gesture[g][i][0], sel.picked[g][i]) for g in data.gestures for i in sel.chosen[g]]


def merged_by_rotation(ref_list: Sequence[RefEntry], cfg: ICPConfig) -> tuple[str, str, float] | None:
    """Phase 4, orientation: the closest pair of different gestures whose references the
    rotation-invariant frame makes nearly identical (identity variant, below MERGE_FLOOR), or None."""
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


def seen_variants(
    gestures: Sequence[str], var_all: Sequence[str], seen: Mapping[str, set[str]]
) -> tuple[dict[str, set[str]], list[Decision]]:
    """Phase 5a, variants shown: per gesture, the variants in which some training sample
    matches another best, plus the 180° rotation, which is always admissible (PCA fixes the
    principal axis only up to its direction, whatever the diver did)."""
    allowed: dict[str, set[str]] = {}
    decisions: list[Decision] = []
    for g in gestures:
        keep = ({"identity", "rot180"} & set(var_all)) | seen.get(g, set())
        for v in sorted(set(var_all) - keep, key=VARIANTS.index):
            decisions.append(Decision(g, v, "", math.inf, math.inf, "unseen"))
        allowed[g] = keep
    return allowed, decisions


def _own_errors(
    tensor: np.ndarray, ref_g: np.ndarray, ref_sid: Sequence[object], obs_g: Sequence[int],
    obs_sid: Sequence[object], obs_own: Sequence[float], typical: Sequence[float],
) -> tuple[list[float], list[float]]:  # fmt: skip
    """Each sample's own error (its best against its gesture's other references, in any
    variant) and the error within which another gesture's reference conflicts with it."""
    own: list[float] = []
    limits: list[float] = []
    for si in range(len(obs_g)):
        b = obs_g[si]
        mine = (ref_g == b) & np.array([sid != obs_sid[si] for sid in ref_sid])
        own_err = float(tensor[si][mine].min()) if mine.any() else float("inf")
        if not np.isfinite(own_err):
            own_err = float(obs_own[si])
        # A badly drawn sample (own error far above its gesture's typical one) must
        # not disable variants: its own error counts at most as the median.
        own_err = min(own_err, float(typical[b]))
        own.append(own_err)
        limits.append(max(own_err * CONFLICT_MARGIN, 0.5 * CONFLICT_FLOOR) if np.isfinite(own_err) else CONFLICT_FLOOR)
    return own, limits


def cross_check_variants(
    data: TrainingSet,
    sel: Selection,
    ref_list: Sequence[RefEntry],
    allowed: Mapping[str, set[str]],
    var_all: Sequence[str],
) -> tuple[dict[str, set[str]], list[Decision]]:
    """Phase 5b, variant cross-check: every variant of every reference against the training
    samples of the other gestures. When a sample of B matches A's variant within
    CONFLICT_MARGIN of B's own error (or CONFLICT_FLOOR), the variant is disabled for A and
    for B. Returns the variants still allowed and the decisions."""
    allowed = {g: set(v) for g, v in allowed.items()}
    decisions: list[Decision] = []
    gestures, loo = data.gestures, sel.loo
    ref_pts = [p.points for _, _, p in ref_list]
    ref_g = np.array([gestures.index(g) for g, _, _ in ref_list])
    ref_sid = [sid for _, sid, _ in ref_list]
    obs_pts, obs_g, obs_sid, obs_own = [], [], [], []
    for gi, g in enumerate(gestures):
        for i, p in enumerate(sel.picked[g]):
            obs_pts.append(p.points)
            obs_g.append(gi)
            obs_sid.append(data.by_gesture[g][i][0])
            obs_own.append(loo[g][i])
    tensor = error_tensor(obs_pts, ref_pts, var_all, data.train_cfg)  # (n_obs, n_ref, n_var)
    typical = [
        float(np.median(loo[g][np.isfinite(loo[g])])) if np.isfinite(loo[g]).any() else math.inf for g in gestures
    ]
    own, limits = _own_errors(tensor, ref_g, ref_sid, obs_g, obs_sid, obs_own, typical)
    for vi, v in enumerate(var_all):
        if v == "identity":
            continue
        for si in range(len(obs_pts)):
            b, own_err, limit = obs_g[si], own[si], limits[si]
            for ri in np.flatnonzero(ref_g != b):
                a = gestures[ref_g[ri]]
                err_v = float(tensor[si, ri, vi])
                if v in allowed[a] and err_v <= limit:
                    # A in v looks like B, so A in v.u looks like B in u for the rotations and
                    # reversals u that B admits (and B in v.u like A in u): disable that coset
                    # too, since the samples need not show it.
                    bad_a = {compose_variants(v, u) for u in allowed[gestures[b]] if not variant(u).mirror}
                    bad_b = {compose_variants(v, u) for u in allowed[a] if not variant(u).mirror}
                    for x, y, bad in ((a, gestures[b], bad_a), (gestures[b], a, bad_b)):
                        for u in sorted(bad - {"identity"}):
                            if u in allowed[x]:
                                allowed[x].discard(u)
                                decisions.append(Decision(x, u, y, err_v, float(own_err), "disabled"))
    return allowed, decisions


def handedness(
    gestures: Sequence[str], allowed: Mapping[str, set[str]], ref_list: Sequence[RefEntry]
) -> tuple[set[str], list[Decision]]:
    """Phase 6, handedness: the gestures whose mirror image is admissible and differs in shape
    from every rotation of the gesture (half_arrow: the other turn direction; a square's
    mirror is a square)."""
    handed: set[str] = set()
    decisions: list[Decision] = []
    for g in gestures:
        if not any(variant(v).mirror for v in allowed[g]):
            continue
        dist = float(np.median([mirror_distance(p.points) for gg, _, p in ref_list if gg == g]))
        if dist > HANDED_MIN:
            handed.add(g)
            first_m = next(v for v in VARIANTS if variant(v).mirror and v in allowed[g])
            decisions.append(Decision(g, first_m, g, dist, HANDED_MIN, "handedness"))
    return handed, decisions


def reference_frame(ref: Prepared, tpl: Prepared | None, cfg: ICPConfig) -> tuple[float, bool]:
    """The reference's principal-axis frame in the gesture's canonical frame (angle, mirrored).

    With a canonical template, match the reference onto it over all variants: the chain
    Rot(-theta) . V . Rot(-template angle) maps canonical -> reference frame. Without one, the
    canonical frame is the training image itself.
    """
    if tpl is None:
        return ref.angle, False
    cands = np.stack([apply_variant(tpl.points, v) for v in VARIANTS])
    got = match_batch(ref.points, cands, replace(cfg, prune_after=0))
    # A symmetric gesture matches several variants equally: the first of the tied ones, with
    # a tolerance, so that rounding (compiled or numpy matching) cannot flip the frame.
    e_min = float(got.error.min())
    b = int(np.argmax(got.error <= e_min + 1e-6 * abs(e_min) + 1e-9))
    f = rotation(-math.degrees(float(got.theta[b]))) @ variant(VARIANTS[b]).spatial @ rotation(-tpl.angle)
    mirrored = float(np.linalg.det(f)) < 0
    g = (np.diag([1.0, -1.0]) @ f) if mirrored else f
    return -math.degrees(math.atan2(g[1, 0], g[0, 0])), mirrored


def make_references(
    ref_list: Sequence[RefEntry], allowed: Mapping[str, set[str]], templates: Templates, cfg: ICPConfig
) -> tuple[Reference, ...]:
    """The database's references: each with its admissible variants and its frame against the
    gesture's canonical path (which way it points, whether it is mirrored)."""
    tpl_cache: dict[str, Prepared | None] = {}
    out = []
    for g, sid, p in ref_list:
        if g not in tpl_cache:
            tpl_cache[g] = template(g, templates, cfg)
        angle, mirrored = reference_frame(p, tpl_cache[g], cfg)
        vs = tuple(v for v in VARIANTS if v in allowed[g]) or ("identity",)
        out.append(Reference(g, p.points, vs, sid, angle, mirrored))
    return tuple(out)
