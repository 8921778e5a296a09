"""One contract for every matcher: the paper's loop, the general loop with the fast method,
the batched numpy fast path and the compiled kernel (numba; skipped without it) take the same
inputs, and one case matrix holds them to the same properties and tolerances.

Inputs are prepared clouds (N, 3): x, y unit-normalised, t in [0, 1] (what pre-processing
hands the matcher). A candidate is a reference cloud; the result is a MatchBatch.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from robochat.gestures import ICPConfig
from robochat.gestures.matching import jit
from robochat.gestures.matching.candidates import MatchBatch
from robochat.gestures.matching.fast import match_windows_numpy
from robochat.gestures.matching.general import match_general
from robochat.gestures.matching.icp import match_batch
from robochat.gestures.prepare.normalise import resample
from robochat.gestures.shapes import GESTURE_PATHS

N = 32
Matcher = Callable[[np.ndarray, np.ndarray], MatchBatch]


def _paper(obs: np.ndarray, refs: np.ndarray) -> MatchBatch:
    return match_batch(obs, refs, ICPConfig(method="paper"))


def _general(obs: np.ndarray, refs: np.ndarray) -> MatchBatch:
    # The fast method through the general loop (what trimming or padded references take).
    return match_general(obs[None], refs, ICPConfig().resolved(), None, None, np.zeros(len(refs), dtype=int))


def _numpy(obs: np.ndarray, refs: np.ndarray) -> MatchBatch:
    return match_windows_numpy(obs[None], refs, ICPConfig().resolved().match_params())


def _numba(obs: np.ndarray, refs: np.ndarray) -> MatchBatch:
    kernel = jit.kernel(wait=True, timeout=300.0)
    if kernel is None:
        pytest.skip("numba is not installed (or cannot compile here): only the numpy fast path exists")
    obs3, refs3 = np.ascontiguousarray(obs[None], float), np.ascontiguousarray(refs, float)
    error, forward, inverse, theta, scale, mat, shift, coarse, gap = kernel(
        obs3, refs3, np.zeros(0, np.int64), ICPConfig().resolved().match_params()
    )
    kept = np.broadcast_to(np.array([0, N - 1]), (len(error), 2))
    return MatchBatch(error, forward, inverse, theta, scale, mat, shift, kept, np.zeros(len(error), int), coarse, gap)


MATCHERS: dict[str, Matcher] = {"paper": _paper, "general": _general, "numpy": _numpy, "numba": _numba}
# Both fast implementations agree to rounding; the general loop runs the same method with its
# own iteration schedule, the paper's its own method: they agree on what matches, not to the bit.
FAST_PAIR = ("numpy", "numba")


def cloud(path: list[tuple[float, float]] | np.ndarray, n: int = N) -> np.ndarray:
    """A prepared cloud (n, 3) of a polyline drawn at constant speed: centred, unit-normalised."""
    pts = np.asarray(path, float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    t = np.concatenate([[0.0], np.cumsum(seg)]) / max(seg.sum(), 1e-12)
    xy = resample(np.column_stack([t, pts]), n)[:, 1:3]
    xy = xy - xy.mean(axis=0)
    xy = xy / max(math.sqrt((xy**2).sum(axis=1).mean()), 1e-12)
    return np.column_stack([xy, np.linspace(0.0, 1.0, n)])


def moved(c: np.ndarray, deg: float = 0.0, scale: float = 1.0, dx: float = 0.0, dy: float = 0.0) -> np.ndarray:
    a = math.radians(deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    out = c.copy()
    out[:, :2] = scale * c[:, :2] @ rot.T + [dx, dy]
    return out


SQUARE, TRIANGLE, HOURGLASS = (cloud(GESTURE_PATHS[g]) for g in ("square", "triangle", "hourglass"))
REFS = np.stack([SQUARE, TRIANGLE, HOURGLASS])

# (name, observation, the reference it is, the most error allowed for it)
CASES = [
    ("the reference itself", SQUARE, 0, 1e-9),
    ("turned 8 degrees", moved(TRIANGLE, deg=8.0), 1, 1e-6),
    ("scaled 1.2 and shifted", moved(HOURGLASS, scale=1.2, dx=0.05, dy=-0.03), 2, 1e-6),
    ("with noise", SQUARE + np.column_stack([np.random.default_rng(0).normal(0, 0.01, (N, 2)), np.zeros(N)]), 0, 2e-3),
]


# How close a pose found from scratch comes: the paper's loop (no initial pose, a small-angle
# rotation step) stops at a relative improvement of 0.1 % (``tolerance``); the fast method
# starts from the closed-form i <-> i pose.
CONVERGED = {"paper": 2e-3, "general": 1e-6, "numpy": 1e-6, "numba": 1e-6}


@pytest.fixture(params=list(MATCHERS))
def matcher(request: pytest.FixtureRequest) -> Matcher:
    fn = MATCHERS[request.param]
    fn.converged = CONVERGED[request.param]  # type: ignore[attr-defined]
    return fn


@pytest.mark.parametrize(("name", "obs", "truth", "most"), CASES, ids=[c[0] for c in CASES])
def test_every_matcher_finds_the_reference_a_cloud_is(
    matcher: Matcher, name: str, obs: np.ndarray, truth: int, most: float
) -> None:
    got = matcher(obs, REFS)
    assert got.error.shape == (len(REFS),) and np.isfinite(got.error).all()
    assert int(np.argmin(got.error)) == truth, (name, got.error)
    assert got.error[truth] <= most, (name, got.error[truth])
    others = np.delete(got.error, truth)
    assert (others > 10 * max(got.error[truth], 1e-6)).all(), (name, got.error)
    # The symmetric error is the mean of its two directions (IV-E), each at least zero.
    assert np.allclose(got.error, 0.5 * (got.forward + got.inverse), rtol=1e-12, atol=1e-15)
    assert (got.forward >= 0).all() and (got.inverse >= 0).all() and (got.gap >= 0).all()


def test_every_matcher_undoes_a_rotation_and_a_scale(matcher: Matcher) -> None:
    got = matcher(moved(SQUARE, deg=5.0, scale=1.1), SQUARE[None])
    assert got.error[0] < matcher.converged  # type: ignore[attr-defined]
    # The pose maps the observation onto the reference: the inverse rotation and scale.
    assert math.degrees(float(got.theta[0])) == pytest.approx(-5.0, abs=0.5)
    assert float(got.scale[0]) == pytest.approx(1 / 1.1, rel=0.02)


@pytest.mark.parametrize(
    "obs",
    [np.column_stack([np.zeros((N, 2)), np.linspace(0, 1, N)]), np.column_stack([np.ones((N, 2)), np.zeros(N)])],
    ids=["all points equal", "no time span"],
)
def test_every_matcher_survives_degenerate_clouds(matcher: Matcher, obs: np.ndarray) -> None:
    got = matcher(obs, REFS)
    assert got.error.shape == (len(REFS),)
    assert not np.isnan(got.error).any() and (got.error >= 0).all()


def test_the_two_fast_implementations_agree_to_rounding() -> None:
    rng = np.random.default_rng(7)
    for _ in range(5):
        obs = moved(REFS[rng.integers(3)], deg=float(rng.uniform(-30, 30)), scale=float(rng.uniform(0.8, 1.25)))
        obs[:, :2] += rng.normal(0, 0.02, (N, 2))
        a, b = (MATCHERS[k](obs, REFS) for k in FAST_PAIR)
        for field in ("error", "forward", "inverse", "gap", "theta", "scale"):
            np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=1e-9, atol=1e-12, err_msg=field)
