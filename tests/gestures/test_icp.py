"""ICP with temporal penalty, trimming, both optimisation methods (paper IV-B..IV-E)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from robochat.gestures import ICPConfig
from robochat.gestures.matching.icp import MatchBatch, match_batch
from robochat.gestures.prepare.preprocess import prepare
from robochat.gestures.shapes import GESTURE_PATHS
from robochat.gestures.variants import VARIANTS, apply_variant, compose_variants, variant

from ._helpers import gesture_observation

FAST = ICPConfig()
PAPER = ICPConfig(method="paper")


def _cloud(name: str, cfg: ICPConfig = FAST) -> np.ndarray:
    p = prepare(gesture_observation(name), cfg.prepare_options())
    assert p
    return p.points


def _pose(cloud: np.ndarray, angle_deg: float, scale: float, shift: tuple[float, float]) -> np.ndarray:
    a = math.radians(angle_deg)
    r = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    out = cloud.copy()
    out[:, :2] = scale * cloud[:, :2] @ r.T + np.asarray(shift)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("cfg", [FAST, PAPER], ids=["fast", "paper"])
@given(angle=st.floats(-25, 25), scale=st.floats(0.8, 1.25), sx=st.floats(-0.2, 0.2), sy=st.floats(-0.2, 0.2))
def test_icp_undoes_a_small_pose_error(cfg: ICPConfig, angle: float, scale: float, sx: float, sy: float) -> None:
    ref = _cloud("two", cfg)
    obs = _pose(ref, angle, scale, (sx, sy))
    got = match_batch(obs, ref[None], cfg)
    still = match_batch(obs, ref[None], ICPConfig(method=cfg.method, max_iterations=0, init="none"))
    assert got.error[0] <= still.error[0] * 1.01 + 1e-9
    if cfg.method == "fast":
        assert got.error[0] < 1e-6
        # Point-to-point ICP on a densely sampled path can stall one sample short of the
        # pose (the paper's method); the fast method's initial pose recovers it exactly.
        assert math.degrees(got.theta[0]) == pytest.approx(-angle, abs=1.0)
        assert got.scale[0] == pytest.approx(1.0 / scale, rel=0.02)


@pytest.mark.parametrize("cfg", [FAST, PAPER], ids=["fast", "paper"])
def test_symmetric_error_is_the_mean_of_forward_and_inverse(cfg: ICPConfig) -> None:
    ref = _cloud("square", cfg)
    half = ref[: len(ref) // 2].copy()
    half[:, 2] = half[:, 2] / half[-1, 2]
    got = match_batch(half, ref[None], cfg)
    # Half a square fits into the square (small forward error) but leaves half of it
    # unmatched (large inverse error): only the symmetric error sees the difference.
    assert got.inverse[0] > 2 * got.forward[0]
    assert got.error[0] == pytest.approx(0.5 * (got.forward[0] + got.inverse[0]))


def test_temporal_penalty_tells_square_from_hourglass() -> None:
    sq, hg = _cloud("square"), _cloud("hourglass")
    cands = np.stack([apply_variant(hg, v) for v in VARIANTS])
    with_penalty = match_batch(sq, cands, FAST).error.min()
    no_penalty = match_batch(sq, cands, ICPConfig(penalty=0.0)).error.min()
    own = match_batch(sq, np.stack([apply_variant(sq, v) for v in VARIANTS]), FAST).error.min()
    assert own < 1e-6
    assert with_penalty > 2 * no_penalty


def test_paper_trimming_drops_a_lead_in_and_restretches_time() -> None:
    cfg = ICPConfig(method="paper")
    ref = _cloud("square", cfg)
    # A lead-in: the card travels from far away to the first vertex, 20 leading points.
    start = ref[0, :2]
    lead = np.column_stack([np.linspace(start[0] - 3.0, start[0], 20), np.full(20, start[1]), np.zeros(20)])
    body = ref.copy()
    obs = np.vstack([lead, body])
    obs[:, 2] = np.linspace(0, 1, len(obs))
    trimmed = match_batch(obs, ref[None], cfg)
    untrimmed = match_batch(obs, ref[None], ICPConfig(method="paper", trim=False))
    assert trimmed.kept[0, 0] > 5
    assert trimmed.error[0] < untrimmed.error[0]


def test_batched_candidates_match_one_by_one() -> None:
    obs = _cloud("five")
    refs = np.stack([apply_variant(_cloud(g), "identity") for g in ("two", "five", "square", "triangle")])
    together = match_batch(obs, refs, ICPConfig(prune_after=0))
    alone = [match_batch(obs, r[None], ICPConfig(prune_after=0)).error[0] for r in refs]
    np.testing.assert_allclose(together.error, alone, rtol=1e-9, atol=1e-12)
    assert int(np.argmin(together.error)) == 1


def test_pruning_keeps_every_group_best() -> None:
    obs = _cloud("five")
    names = ["two", "five", "square", "triangle", "hourglass", "half_arrow"]
    plain = [v for v in VARIANTS if not variant(v).mirror]  # a mirrored two is a five
    refs = np.stack([apply_variant(_cloud(g), v) for g in names for v in plain])
    groups = np.repeat(np.arange(len(names)), len(plain))
    got = match_batch(obs, refs, ICPConfig(keep=4), groups=groups)
    for k in range(len(names)):
        assert not got.coarse[groups == k].all()
    assert groups[int(np.argmin(np.where(got.coarse, np.inf, got.error)))] == 1


def test_variants_form_a_group_and_are_their_own_inverse() -> None:
    cloud = _cloud("two")
    for a in VARIANTS:
        np.testing.assert_allclose(apply_variant(apply_variant(cloud, a), a), cloud, atol=1e-12)
        for b in VARIANTS:
            np.testing.assert_allclose(
                apply_variant(apply_variant(cloud, a), b), apply_variant(cloud, compose_variants(a, b)), atol=1e-12
            )
    assert len(set(VARIANTS)) == 8 and VARIANTS[0] == "identity"
    assert variant("rot180_mirror_reverse").reverse


def test_unknown_method_is_refused() -> None:
    with pytest.raises(ValueError, match="method"):
        ICPConfig(method="magic").resolved()  # type: ignore[arg-type]


def _stretched(cloud: np.ndarray, axis_deg: float, factor: float) -> np.ndarray:
    """``cloud`` stretched by ``factor`` along the axis at ``axis_deg`` (a diver's habit)."""
    a = math.radians(axis_deg)
    u = np.array([math.cos(a), math.sin(a)])
    m = np.eye(2) + (factor - 1.0) * np.outer(u, u)
    out = cloud.copy()
    out[:, :2] = cloud[:, :2] @ m.T
    return out


def _similarity_and_refined(name: str, axis: float, factor: float) -> tuple[float, MatchBatch]:
    """A gesture's cloud stretched along ``axis``, matched to itself without and with the
    affine refinement: the similarity's error and the default (refined) match."""
    ref = _cloud(name)
    obs = _stretched(ref, axis, factor)
    rigid = float(match_batch(obs, ref[None], ICPConfig(max_stretch=1.0)).error[0])
    return rigid, match_batch(obs, ref[None], FAST)


# Share of the similarity's error left after the refinement, at most (measured worst on a
# 3-degree grid of axes: hourglass 1e-13, square 0.25, where nearest points slide along an
# edge parallel to the stretch; see icp._stretch).
LEFT_AFTER_STRETCH = {"hourglass": 0.01, "square": 0.35}


@pytest.mark.slow
@given(axis=st.floats(0, 180), factor=st.floats(1.05, 1.2), name=st.sampled_from(sorted(LEFT_AFTER_STRETCH)))
def test_bounded_stretch_absorbs_a_habitual_stretch(axis: float, factor: float, name: str) -> None:
    rigid, got = _similarity_and_refined(name, axis, factor)
    assert got.error[0] < LEFT_AFTER_STRETCH[name] * rigid + 1e-7
    sv = np.linalg.svd(got.transform[0], compute_uv=False)
    assert sv[0] / sv[1] <= FAST.resolved().max_stretch * (1 + 1e-9)  # type: ignore[operator]


@pytest.mark.slow
@given(axis=st.floats(0, 180), factor=st.floats(0.7, 1.4), name=st.sampled_from(sorted(GESTURE_PATHS)))
def test_stretch_never_does_worse_than_the_similarity_nor_mirrors(axis: float, factor: float, name: str) -> None:
    # Nearest points slide along straight strokes and may see only part of a stretch along
    # them (a two along its bars: see icp._stretch), but the refinement never hurts.
    rigid, got = _similarity_and_refined(name, axis, factor)
    assert got.error[0] <= rigid * 1.05 + 1e-9
    assert np.linalg.det(got.transform[0]) > 0  # never a reflection: mirrors are variants


def test_stretch_is_bounded_so_shapes_stay_apart() -> None:
    # A square squeezed to a third of its height is a bar, not a square; the bound keeps
    # the refinement from making it one (its error stays far above a true stretch's).
    sq = _cloud("square")
    bar = _stretched(sq, 90.0, 1 / 3)
    mild = _stretched(sq, 90.0, 1 / 1.15)
    e_bar = match_batch(bar, sq[None], FAST).error[0]
    e_mild = match_batch(mild, sq[None], FAST).error[0]
    assert e_bar > 20 * e_mild
    sv = np.linalg.svd(match_batch(bar, sq[None], FAST).transform[0], compute_uv=False)
    assert sv[0] / sv[1] <= 1.5 + 1e-9


@pytest.mark.slow
def test_compiled_match_gives_the_numpy_results(monkeypatch: pytest.MonkeyPatch) -> None:
    # robochat.gestures.matching._kernels (numba, optional) and the batched numpy code are two
    # implementations of one algorithm: same errors, poses and gaps to rounding.
    from robochat.gestures.matching import icp, jit
    from robochat.gestures.sim import simulate

    if jit.kernel(wait=True) is None:
        pytest.skip("numba is not installed: only the numpy loop exists")
    rng = np.random.default_rng(3)
    refs = np.stack([apply_variant(_cloud(g), v) for g in sorted(GESTURE_PATHS) for v in VARIANTS])
    groups = np.repeat(np.arange(len(GESTURE_PATHS)), len(VARIANTS))
    for _ in range(12):
        g = str(rng.choice(sorted(GESTURE_PATHS)))
        p = prepare(simulate.draw(g, rng), FAST.prepare_options())
        assert p
        got = {}
        for flag in (True, False):
            monkeypatch.setattr(icp, "USE_COMPILED", flag)
            got[flag] = match_batch(p.points, refs, FAST, groups=groups)
        a, b = got[True], got[False]
        # Pruning may break an exact tie of initial errors (two variants of a symmetric
        # shape) the other way after a last-bit difference: compare what both refined, and
        # the best refined error of every gesture.
        both = ~a.coarse & ~b.coarse
        assert both.sum() >= len(refs) // 8
        np.testing.assert_allclose(a.error[both], b.error[both], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(a.transform[both], b.transform[both], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(a.shift[both], b.shift[both], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(a.gap[both], b.gap[both], rtol=1e-9, atol=1e-12)
        pruned = a.coarse & b.coarse  # their initial errors
        np.testing.assert_allclose(a.error[pruned], b.error[pruned], rtol=1e-9, atol=1e-12)
        for k in range(len(GESTURE_PATHS)):
            ea = np.where(a.coarse, np.inf, a.error)[groups == k].min()
            eb = np.where(b.coarse, np.inf, b.error)[groups == k].min()
            assert ea == pytest.approx(eb, rel=1e-9, abs=1e-12)
