"""Simulated divers: deterministic, valid, faithful to the issue's vertex paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robochat.gestures.observation import iter_dataset
from robochat.gestures.shapes import GESTURE_PATHS
from robochat.gestures.sim.simulate import (
    FRAME,
    NOISE_KINDS,
    SimulatedDiver,
    draw,
    draw_noise,
    generate_dataset,
    read_manifest,
    simulate,
    simulate_noise,
)


def _up(vertices_px: np.ndarray) -> np.ndarray:
    """Image pixels (y down) to the displayed y-up frame, as complex numbers."""
    return vertices_px[:, 0] - 1j * vertices_px[:, 1]


def _fit_residual(src: np.ndarray, dst: np.ndarray) -> float:
    """Relative residual of the best proper similarity z -> a z + b mapping src onto dst."""
    s, d = src - src.mean(), dst - dst.mean()
    a = np.vdot(s, d) / np.vdot(s, s)
    return float(np.linalg.norm(a * s - d) / np.linalg.norm(d))


def _canonical(gesture: str) -> np.ndarray:
    p = np.asarray(GESTURE_PATHS[gesture], dtype=float)
    return p[:, 0] + 1j * p[:, 1]


def test_dataset_is_deterministic_per_seed(tmp_path: Path) -> None:
    generate_dataset(tmp_path / "a", users=2, samples_per_gesture=2, noise_per_user=2, seed=3)
    generate_dataset(tmp_path / "b", users=2, samples_per_gesture=2, noise_per_user=2, seed=3)
    generate_dataset(tmp_path / "c", users=2, samples_per_gesture=2, noise_per_user=2, seed=4)
    files = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*.csv"))
    assert files == sorted(p.relative_to(tmp_path / "b") for p in (tmp_path / "b").rglob("*.csv"))
    same = [(tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes() for f in files]
    assert all(same)
    differ = [(tmp_path / "a" / f).read_bytes() != (tmp_path / "c" / f).read_bytes() for f in files]
    assert any(differ)


def test_dataset_layout_and_valid_csvs(tmp_path: Path) -> None:
    generate_dataset(tmp_path, users=2, samples_per_gesture=3, noise_per_user=5, seed=0)
    samples = list(iter_dataset(tmp_path))
    assert {s.user for s in samples} == {"diver01", "diver02"}
    assert {s.gesture for s in samples} == set(GESTURE_PATHS) | {"_noise"}
    assert len(samples) == 2 * (6 * 3 + 5)
    w, h = FRAME
    for s in samples:
        assert s.observation.markers == [0, 1]
        for m in (0, 1):
            tr = s.observation.track(m)
            assert len(tr) >= 10
            assert np.all(np.diff(tr[:, 0]) > 0)
            assert np.all((tr[:, 1] >= 0) & (tr[:, 1] < w) & (tr[:, 2] >= 0) & (tr[:, 2] < h))
    manifest = read_manifest(tmp_path)
    assert set(manifest) == {s.path.relative_to(tmp_path).as_posix() for s in samples}
    hands = {row["handedness"] for row in manifest.values() if row["gesture"] == "half_arrow"}
    assert hands == {"left", "right"}
    assert {row["kind"] for row in manifest.values() if row["gesture"] == "_noise"} == set(NOISE_KINDS)


@pytest.mark.parametrize("gesture", sorted(GESTURE_PATHS))
def test_clean_path_passes_through_the_vertices_in_order(gesture: str) -> None:
    rng = np.random.default_rng(11)
    d = simulate(gesture, rng, SimulatedDiver(), clean=True, centre=(320.0, 240.0), size_px=150.0)
    free = d.free_track
    times = []
    for v in d.vertices_px:
        dist = np.hypot(free[:, 1] - v[0], free[:, 2] - v[1])
        assert dist.min() < 1e-6
        times.append(free[dist < 1e-6, 0])
    # Drawing order: each vertex is reached after the previous one (closed paths revisit
    # their start, so compare the first visit of each vertex with the last of the previous).
    for before, after in zip(times, times[1:], strict=False):
        assert after.max() > before.min()
    assert np.allclose([(d.vertices_px.min(axis=0) + d.vertices_px.max(axis=0)) / 2], [(320.0, 240.0)])
    # The drawn vertices are the path under a similarity (mirror only if recorded).
    drawn = _up(d.vertices_px)
    ref = _canonical(gesture)
    if d.reversed:
        ref = ref[::-1]
    if d.mirrored:
        ref = -ref.conj()
    assert _fit_residual(ref, drawn) < 1e-9
    origin = d.origin_track
    assert np.ptp(origin[:, 1]) == 0 and np.ptp(origin[:, 2]) == 0


def test_size_is_the_unit_box_in_pixels() -> None:
    d = simulate("square", np.random.default_rng(0), clean=True, size_px=120.0, centre=(320.0, 240.0))
    sides = np.hypot(*np.diff(d.vertices_px, axis=0).T)
    assert np.allclose(sides, 120.0)


@pytest.mark.parametrize("seed", range(8))
def test_two_five_and_half_arrow_keep_their_handedness(seed: int) -> None:
    rng = np.random.default_rng(seed)
    diver = SimulatedDiver.random(rng)
    for gesture in ("two", "five"):
        d = simulate(gesture, rng, diver)
        assert not d.mirrored
        ref = _canonical(gesture)
        ref = ref[::-1] if d.reversed else ref
        drawn = _up(d.vertices_px)
        assert _fit_residual(ref, drawn) < 0.2 < _fit_residual(ref.conj(), drawn)
    for hand in ("left", "right"):
        d = simulate("half_arrow", rng, diver, handedness=hand)
        assert d.handedness == hand
        tail, tip, barb = _up(d.vertices_px)[:: -1 if d.reversed else 1]
        # Left-handed: the barb lies left of the shaft seen from the tail towards the tip.
        side = ((tip - tail).conjugate() * (barb - tail)).imag
        assert (side > 0) == (hand == "left")
        # orientation_deg is where the shaft points (within the diver's slant and jitter).
        shaft = np.degrees(np.angle(tip - tail))
        assert abs((shaft - d.orientation_deg + 180.0) % 360.0 - 180.0) < 25.0


def test_mirroring_two_is_refused() -> None:
    with pytest.raises(ValueError, match="mirror"):
        simulate("two", np.random.default_rng(0), mirror=True)


def test_noisy_samples_stay_near_their_path_and_show_the_imperfections() -> None:
    rng = np.random.default_rng(2)
    diver = SimulatedDiver.random(rng)
    for gesture in GESTURE_PATHS:
        d = simulate(gesture, rng, diver, lead_in=True, lead_out=True)
        free = d.free_track
        during = free[(free[:, 0] >= d.start_s) & (free[:, 0] <= d.start_s + d.duration_s)]
        for v in d.vertices_px:
            assert np.hypot(during[:, 1] - v[0], during[:, 2] - v[1]).min() < 0.2 * d.size_px
        origin = d.origin_track
        assert 0 < np.ptp(origin[:, 1]) < d.size_px
        # Drop-outs: the free card is missing from some frames the origin card is seen in.
        assert len(free) < len(np.unique(d.observation.points[:, 0]))


def test_frame_rate_and_marker_ids_are_options() -> None:
    obs = draw("triangle", np.random.default_rng(0), fps=60.0, origin_marker=7, free_marker=3)
    assert obs.markers == [3, 7]
    assert np.median(np.diff(obs.track(7)[:, 0])) == pytest.approx(1 / 60)


def test_non_gestures_of_every_kind() -> None:
    rng = np.random.default_rng(0)
    for kind in NOISE_KINDS:
        d = simulate_noise(rng, kind=kind)
        assert d.gesture == "_noise" and d.kind == kind
        assert d.observation.markers == [0, 1]
    assert len(draw_noise(rng).points) > 20


@given(seed=st.integers(0, 2**32 - 1), gesture=st.sampled_from(sorted(GESTURE_PATHS) + ["_noise"]))
@settings(max_examples=40)
def test_any_seed_gives_a_valid_two_marker_observation(seed: int, gesture: str) -> None:
    rng = np.random.default_rng(seed)
    diver = SimulatedDiver.random(rng)
    d = simulate_noise(rng, diver) if gesture == "_noise" else simulate(gesture, rng, diver)
    w, h = FRAME
    for m in (d.origin_marker, d.free_marker):
        tr = d.observation.track(m)
        assert len(tr) >= 5
        assert np.all(np.diff(tr[:, 0]) > 0)
        assert np.all((tr[:, 1] >= 0) & (tr[:, 1] < w) & (tr[:, 2] >= 0) & (tr[:, 2] < h))
    # The origin card is the steadier of the two (the recogniser's origin rule, IV-A).
    spread = {m: np.trace(np.cov(d.observation.track(m)[:, 1:].T)) for m in (0, 1)}
    assert spread[d.origin_marker] < spread[d.free_marker]
