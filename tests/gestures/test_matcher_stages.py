"""The named stages the fast matchers share (robochat.gestures.matching, stage table in its
``__init__``): the batched numpy code of ``fast`` and the compiled kernels of
``_refine_kernels`` (numba; skipped without it) take the same inputs stage by stage, agree
to rounding, and each stage does what it is named for on known cases.

Inputs are C candidates of N points: the posed observation ``z`` (complex x + iy), each
candidate's reference (rx, ry) and times, folded as the fast code folds them (``rp`` = |r|^2
plus the temporal penalty, ``r2`` = 2 r).
"""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from robochat.gestures import ICPConfig
from robochat.gestures.matching import fast

C, N = 4, 24
PRM = ICPConfig().resolved().match_params()


def _case(seed: int) -> dict[str, np.ndarray]:
    """C candidates: references on a noisy curve, observations near them (turned, scaled, moved)."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, N)
    rx = np.cos(3 * s)[None] + rng.normal(0, 0.05, (C, N))
    ry = np.sin(2 * s)[None] + rng.normal(0, 0.05, (C, N))
    rt = np.tile(s, (C, 1))
    turn = np.exp(1j * rng.uniform(-0.3, 0.3, C)) * rng.uniform(0.85, 1.15, C)
    z = turn[:, None] * (rx + 1j * ry) + (rng.normal(0, 0.1, C) + 1j * rng.normal(0, 0.1, C))[:, None]
    z = z + rng.normal(0, 0.02, (C, N)) + 1j * rng.normal(0, 0.02, (C, N))
    ot = np.clip(rt + rng.normal(0, 0.05, (C, N)), 0, 1)
    pen = PRM.penalty * (np.abs(ot[:, :, None] - rt[:, None, :]) > PRM.threshold)
    return {
        "z": z,
        "rx": rx,
        "ry": ry,
        "rt": rt,
        "ot": ot,
        "rp": (rx * rx + ry * ry)[:, None, :] + pen,
        "r2": 2.0 * np.stack([rx, ry], axis=1),
        "flat_r": (rx + 1j * ry).ravel(),
        "offs": (np.arange(C) * N)[:, None],
    }


AVG = np.full(N, 1.0 / N)


def _kernels():  # type: ignore[no-untyped-def]
    pytest.importorskip("numba")
    from robochat.gestures.matching import _refine_kernels as k

    if k.njit is None:  # pragma: no cover
        pytest.skip("numba is not usable here")
    return k


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_correspond_takes_each_points_nearest_reference_point_with_the_penalty(seed: int) -> None:
    c = _case(seed)
    q = fast._correspond(c["z"], c["rp"], c["r2"], c["flat_r"], c["offs"])
    # By the definition: the reference point minimising |z - r|^2 + penalty, one point at a time.
    for k in range(C):
        r = c["rx"][k] + 1j * c["ry"][k]
        pen = PRM.penalty * (np.abs(c["ot"][k][:, None] - c["rt"][k][None, :]) > PRM.threshold)
        cost = np.abs(c["z"][k][:, None] - r[None, :]) ** 2 + pen
        np.testing.assert_array_equal(q[k], r[cost.argmin(axis=1)])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_correspond_is_the_same_compiled(seed: int) -> None:
    k = _kernels()
    c = _case(seed)
    q = fast._correspond(c["z"], c["rp"], c["r2"], c["flat_r"], c["offs"])
    for j in range(C):
        x, y = c["z"][j].real.copy(), c["z"][j].imag.copy()
        rr = c["rx"][j] ** 2 + c["ry"][j] ** 2
        qx, qy, idx = np.empty(N), np.empty(N), np.full(N, -1, np.int64)
        args = (x, y, c["rx"][j], c["ry"][j], rr, c["ot"][j], c["rt"][j], PRM.penalty, PRM.threshold)
        assert k._correspond(*args, qx, qy, idx)  # new matches
        np.testing.assert_array_equal(qx + 1j * qy, q[j])
        assert not k._correspond(*args, qx, qy, idx)  # the same again: converged


def test_rotate_and_scale_recover_a_similarity_in_one_step() -> None:
    # Points that are an exact similarity of their matches (within the bounds): one closed-form
    # step from the identity pose maps them onto the matches.
    c = _case(3)
    q = c["rx"] + 1j * c["ry"]
    true = cmath.exp(0.2j) * 1.1
    z = (q - 0.3 + 0.1j) / true
    pose, move = fast._rotate_scale(z, q, np.ones(C, complex), np.zeros(C, complex), PRM, AVG)
    np.testing.assert_allclose(pose, true, rtol=1e-12)
    np.testing.assert_allclose(pose[:, None] * z + move[:, None], q, atol=1e-12)


def test_rotate_and_scale_stay_within_the_bounds() -> None:
    c = _case(4)
    q = c["rx"] + 1j * c["ry"]
    z = q * cmath.exp(-2.0j) * 0.2  # a turn and a scale far past the bounds
    pose, _move = fast._rotate_scale(z, q, np.ones(C, complex), np.zeros(C, complex), PRM, AVG)
    assert (np.abs(np.angle(pose)) <= PRM.max_rot + 1e-12).all()
    assert ((np.abs(pose) >= PRM.lo_s - 1e-12) & (np.abs(pose) <= PRM.hi_s + 1e-12)).all()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rotate_and_scale_is_the_same_compiled(seed: int) -> None:
    k = _kernels()
    c = _case(seed)
    q = fast._correspond(c["z"], c["rp"], c["r2"], c["flat_r"], c["offs"])
    start = np.exp(1j * np.linspace(-0.1, 0.1, C)) * np.linspace(0.9, 1.1, C)
    shift = np.linspace(-0.05, 0.05, C) + 0.02j
    z = start[:, None] * c["z"] + shift[:, None]
    pose, move = fast._rotate_scale(z, q, start, shift, PRM, AVG)
    for j in range(C):
        got = k._rotate_scale(
            z[j].real.copy(), z[j].imag.copy(), q[j].real.copy(), q[j].imag.copy(),
            (start[j].real, start[j].imag, shift[j].real, shift[j].imag), PRM.max_rot, PRM.lo_s, PRM.hi_s,
        )  # fmt: skip
        np.testing.assert_allclose(got, [pose[j].real, pose[j].imag, move[j].real, move[j].imag], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_stretch_is_bounded_and_the_same_compiled(seed: int) -> None:
    k = _kernels()
    c = _case(seed)
    z0 = c["z"]
    z, mat, shift = fast._stretch(z0, c["rp"], c["r2"], c["flat_r"], c["offs"], AVG, PRM.stretch, PRM.steps)
    # The bound of the affine map: singular values within max_stretch of each other, no mirror.
    sv = np.linalg.svd(mat, compute_uv=False)
    assert (sv[:, 0] <= PRM.stretch * sv[:, 1] * (1 + 1e-9)).all() and (np.linalg.det(mat) > 0).all()
    applied = np.einsum("cij,cnj->cni", mat, np.stack([z0.real, z0.imag], axis=2)) + shift[:, None, :]
    np.testing.assert_allclose(applied[..., 0] + 1j * applied[..., 1], z, atol=1e-12)
    for j in range(C):
        x, y = z0[j].real.copy(), z0[j].imag.copy()
        zx, zy = x.copy(), y.copy()
        rr = c["rx"][j] ** 2 + c["ry"][j] ** 2
        work = (np.empty(N), np.empty(N), np.empty(N, np.int64))
        a_re, a_im, b_re, b_im, sh_x, sh_y = k._stretch(
            x, y, c["rx"][j], c["ry"][j], rr, c["ot"][j], c["rt"][j], PRM, (zx, zy), work
        )
        got = np.array([[a_re + b_re, b_im - a_im], [a_im + b_im, a_re - b_re]])
        np.testing.assert_allclose(got, mat[j], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose([sh_x, sh_y], shift[j], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(zx + 1j * zy, z[j], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_errors_are_the_same_compiled_and_zero_on_the_reference(seed: int) -> None:
    k = _kernels()
    c = _case(seed)
    fwd, inv, gap = fast._iv_e(c["z"], c["rp"], c["r2"])
    for j in range(C):
        rr = c["rx"][j] ** 2 + c["ry"][j] ** 2
        got = k._errors(
            c["z"][j].real.copy(), c["z"][j].imag.copy(), c["rx"][j], c["ry"][j], rr, c["ot"][j], c["rt"][j],
            PRM.penalty, PRM.threshold,
        )  # fmt: skip
        np.testing.assert_allclose(got, [fwd[j], inv[j], gap[j]], rtol=1e-9, atol=1e-12)
    # The reference against itself, at its own times: no error either way.
    same = c["rx"] + 1j * c["ry"]
    rp0 = (c["rx"] ** 2 + c["ry"] ** 2)[:, None, :] + PRM.penalty * (
        np.abs(c["rt"][:, :, None] - c["rt"][:, None, :]) > PRM.threshold
    )
    f0, i0, g0 = fast._iv_e(same, rp0, c["r2"])
    assert max(f0.max(), i0.max(), g0.max()) < 1e-12 and math.isfinite(float(f0.sum()))
