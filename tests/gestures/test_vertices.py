"""The vertex chains and their distance (robochat.gestures.matching.vertices)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robochat.gestures.matching.vertices import (
    CAP,
    VertexChain,
    align,
    chain_distance,
    dwell,
    extract,
    pick_vertices,
    resample,
    turning,
    vertex_chain,
)
from robochat.gestures.shapes import GESTURE_PATHS, NO_MIRROR


def _path(name: str) -> np.ndarray:
    return np.asarray(GESTURE_PATHS[name], dtype=float)


def _dense(vertices: np.ndarray, n: int = 120) -> np.ndarray:
    return resample(vertices, None, n)[0]


def _similar(xy: np.ndarray, angle: float, scale: float, shift: tuple[float, float]) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return scale * xy @ np.array([[c, s], [-s, c]]) + np.asarray(shift)


def _best(a: VertexChain, b: VertexChain, mirrors: tuple[bool, ...] = (False, True)) -> float:
    """The distance in the best of b's drawing directions (the recogniser passes the variant's)."""
    return min(chain_distance(a, b.flipped(mirror=m, reverse=r)) for m in mirrors for r in (False, True))


similarity = st.tuples(
    st.floats(-math.pi, math.pi), st.floats(0.05, 50.0), st.floats(-100, 100), st.floats(-100, 100)
)


@pytest.mark.parametrize("name", sorted(GESTURE_PATHS))
def test_the_canonical_shapes_have_their_vertices(name: str) -> None:
    got = extract(_dense(_path(name)))
    assert len(got.points) == len(GESTURE_PATHS[name])
    assert got.lengths.sum() == pytest.approx(1.0)
    assert chain_distance(got, got) == 0.0


@pytest.mark.parametrize("name", sorted(GESTURE_PATHS))
def test_each_shape_is_nearest_itself(name: str) -> None:
    own = extract(_dense(_path(name)))
    # A two mirrored is a five: those two are never matched mirrored (NO_MIRROR).
    mirrors = (False,) if name in NO_MIRROR else (False, True)
    others = {g: _best(own, extract(_dense(_path(g))), mirrors) for g in GESTURE_PATHS if g != name}
    assert min(others.values()) > 0.5, others


@settings(max_examples=40, deadline=None)
@given(name=st.sampled_from(sorted(GESTURE_PATHS)), pose=similarity)
def test_chains_do_not_see_position_size_or_rotation(name: str, pose: tuple[float, float, float, float]) -> None:
    a = extract(_dense(_path(name)))
    angle, scale, dx, dy = pose
    b = extract(_dense(_similar(_path(name), angle, scale, (dx, dy))))
    # Up to the resampling's grid: a corner between two samples may go to either.
    assert len(a.points) == len(b.points)
    assert np.allclose(a.turns, b.turns, atol=0.1)
    assert np.allclose(a.lengths, b.lengths, atol=0.03)
    assert chain_distance(a, b) < 0.25


@settings(max_examples=40, deadline=None)
@given(a=st.sampled_from(sorted(GESTURE_PATHS)), b=st.sampled_from(sorted(GESTURE_PATHS)))
def test_the_distance_is_symmetric_and_bounded(a: str, b: str) -> None:
    ca, cb = extract(_dense(_path(a))), extract(_dense(_path(b)))
    d = chain_distance(ca, cb)
    assert 0.0 <= d <= CAP
    assert d == pytest.approx(chain_distance(cb, ca), abs=1e-9)


@settings(max_examples=30, deadline=None)
@given(name=st.sampled_from(sorted(GESTURE_PATHS)), mirror=st.booleans(), reverse=st.booleans())
def test_flipping_twice_gives_the_chain_back(name: str, mirror: bool, reverse: bool) -> None:
    c = extract(_dense(_path(name)))
    back = c.flipped(mirror=mirror, reverse=reverse).flipped(mirror=mirror, reverse=reverse)
    assert np.allclose(back.turns, c.turns) and np.allclose(back.lengths, c.lengths)


def test_a_mirrored_or_backwards_drawing_matches_its_flipped_chain() -> None:
    square = _dense(_path("two"))
    backwards, mirrored = square[::-1], square * np.array([1.0, -1.0])
    ref = extract(square)
    assert chain_distance(extract(backwards), ref.flipped(mirror=False, reverse=True)) == pytest.approx(0, abs=1e-6)
    assert chain_distance(extract(mirrored), ref.flipped(mirror=True, reverse=False)) == pytest.approx(0, abs=1e-6)


@settings(max_examples=30, deadline=None)
@given(xy=st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)), max_size=8))
def test_degenerate_paths_make_a_chain_and_a_finite_distance(xy: list[tuple[float, float]]) -> None:
    arr = np.array(xy, dtype=float).reshape(-1, 2)
    c = extract(arr)
    assert len(c.points) >= 2 and len(c.lengths) == len(c.points) - 1 and len(c.turns) == len(c.points) - 2
    d = chain_distance(c, extract(_dense(_path("square"))))
    assert math.isfinite(d) and 0.0 <= d <= CAP


def test_a_point_and_nothing_are_chains() -> None:
    for arr in (np.zeros((0, 2)), np.ones((1, 2)), np.ones((5, 2))):
        c = extract(arr)
        assert c.closure == 0.0 and not c.lengths.any()


def _rounded(vertices: np.ndarray, r: float) -> np.ndarray:
    """The polygon with each interior corner cut by a quadratic curve ``r`` of the way along."""
    out = [vertices[0]]
    for k in range(1, len(vertices) - 1):
        a, v, b = vertices[k - 1], vertices[k], vertices[k + 1]
        p, q = v + r * (a - v), v + r * (b - v)
        u = np.linspace(0, 1, 8)[:, None]
        out += list((1 - u) ** 2 * p + 2 * u * (1 - u) * v + u**2 * q)
    out.append(vertices[-1])
    return _dense(np.array(out))


def test_rounded_corners_lead_ins_and_a_sloppy_barb_stay_nearest_their_gesture() -> None:
    sq, tri = extract(_dense(_path("square"))), extract(_dense(_path("triangle")))
    rounded = extract(_rounded(_path("square"), 0.3))
    assert _best(rounded, sq) < _best(rounded, tri)
    # A lead-in at an angle (from the frame's edge) becomes a short first segment and is
    # dropped; one in line with the first side only lengthens it.
    for lead_in in ([-0.2, 0.7], [-0.3, 1.1]):
        lead = extract(_dense(np.vstack([[lead_in], _path("square"), [[0.2, 1.3]]])))
        assert _best(lead, sq) < _best(lead, tri)
        assert _best(lead, sq) < 1.0
    barb = _path("half_arrow").copy()
    barb[-1] = (0.8, 0.15)  # a short, shallow barb
    got = extract(_dense(barb))
    dists = {g: _best(got, extract(_dense(_path(g)))) for g in GESTURE_PATHS}
    assert min(dists, key=dists.get) == "half_arrow", dists  # type: ignore[arg-type]


def test_a_pause_lets_a_gentle_corner_count() -> None:
    xy = _dense(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.6]]), 48)  # a 31 degree bend
    steady = np.linspace(0.0, 2.0, 48)
    bend = int(np.argmin(np.hypot(*(xy - [1.0, 0.0]).T)))
    paused = steady + np.where(np.arange(48) > bend, 1.0, 0.0)  # a second's stop at the bend
    assert len(extract(xy, steady).points) == 2
    assert len(extract(xy, paused).points) == 3


def test_stages_on_short_input() -> None:
    assert turning(np.zeros((3, 2))).tolist() == [0.0, 0.0, 0.0]
    assert dwell(np.array([0.0, 0.0])).tolist() == [1.0, 1.0]
    assert pick_vertices(np.zeros(1), np.ones(1)).tolist() == [0]
    assert len(vertex_chain(np.zeros((0, 2))).points) == 2


def test_the_compiled_alignment_gives_the_python_numbers(monkeypatch: pytest.MonkeyPatch) -> None:
    from robochat.gestures.matching import _vertex_kernel

    pytest.importorskip("numba")
    assert _vertex_kernel.build(align) is not None
    chains = [extract(_dense(_path(g))) for g in sorted(GESTURE_PATHS)]
    chains.append(extract(_rounded(_path("square"), 0.3)))
    compiled = [[chain_distance(a, b) for b in chains] for a in chains]
    monkeypatch.setattr(_vertex_kernel, "ready", lambda: None)
    python = [[chain_distance(a, b) for b in chains] for a in chains]
    assert np.allclose(compiled, python, rtol=0, atol=1e-12)
