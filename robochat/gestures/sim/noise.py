"""Simulated non-gestures: what a diver's card does that is no gesture of the vocabulary
(a scribble, a near-line, a circle, a spiral, an aimless wander), drawn by the same simulated
divers with the same imperfections as their gestures (:mod:`robochat.gestures.sim.simulate`).
"""

from __future__ import annotations

import math

import numpy as np

from robochat.gestures.geometry import rotate
from robochat.gestures.observation import Observation
from robochat.gestures.sim.divers import FRAME, Drawing, SimulatedDiver
from robochat.gestures.sim.motion import bowed, film, place

__all__ = ["NOISE_KINDS", "draw_noise", "simulate_noise"]

NOISE_KINDS: tuple[str, ...] = ("scribble", "near_line", "circle", "spiral", "wander")


def _noise_shape(kind: str, rng: np.random.Generator) -> tuple[list[np.ndarray], bool]:
    """A non-gesture in the unit box (y up): (strokes, has corners)."""
    if kind == "circle":
        turns = rng.uniform(0.9, 1.4)
        a = rng.uniform(0, 2 * math.pi) + np.linspace(0.0, 2 * math.pi * turns, 80) * rng.choice([-1, 1])
        ecc = rng.uniform(0.75, 1.0)
        return [np.column_stack([np.cos(a), ecc * np.sin(a)])], False
    if kind == "spiral":
        a = np.linspace(0.0, 2 * math.pi * rng.uniform(1.5, 2.5), 120)
        r = np.linspace(0.2, 1.0, len(a))
        return [np.column_stack([r * np.cos(a), r * np.sin(a)])], False
    if kind == "near_line":
        # A nearly straight stroke, sometimes there and back again.
        a, b = np.array([0.0, 0.0]), np.array([1.0, rng.normal(0.0, 0.04)])
        strokes = [bowed(a, b, float(rng.normal(0.0, 0.05)))]
        if rng.random() < 0.5:
            strokes.append(bowed(b, a + rng.normal(0.0, 0.04, 2), float(rng.normal(0.0, 0.05))))
        return strokes, True
    if kind == "wander":
        # Aimless, tangled movement: many short random steps, so that the whole is no shape
        # of the vocabulary (a walk of a few long steps could be a half arrow or a two).
        knots = int(rng.integers(24, 36))
        steps = np.cumsum(rng.normal(0.0, 1.0, (knots, 2)), axis=0)
        t = np.linspace(0, knots - 1, 8 * knots)
        k = np.arange(knots)
        return [np.column_stack([np.interp(t, k, steps[:, 0]), np.interp(t, k, steps[:, 1])])], False
    # scribble: a smooth curve through many random points (Catmull-Rom)
    ctrl = rng.uniform(0.0, 1.0, (int(rng.integers(7, 12)), 2))
    p = np.vstack([ctrl[:1], ctrl, ctrl[-1:]])
    s = np.linspace(0.0, 1.0, 12)[:, None]
    out = []
    for i in range(1, len(p) - 2):
        p0, p1, p2, p3 = p[i - 1], p[i], p[i + 1], p[i + 2]
        out.append(
            0.5
            * ((2 * p1) + (-p0 + p2) * s + (2 * p0 - 5 * p1 + 4 * p2 - p3) * s**2 + (-p0 + 3 * p1 - 3 * p2 + p3) * s**3)
        )
    return [np.vstack(out)], False


def simulate_noise(
    rng: np.random.Generator,
    diver: SimulatedDiver | None = None,
    *,
    kind: str | None = None,
    origin_marker: int = 0,
    free_marker: int = 1,
    fps: float = 30.0,
    frame: tuple[int, int] = FRAME,
    centre: tuple[float, float] | None = None,
    size_px: float | None = None,
    t0: float = 0.0,
) -> Drawing:
    """A non-gesture (scribble, near-line, circle, spiral, wander) with the same imperfections."""
    if diver is None:
        diver = SimulatedDiver.random(rng)
    if kind is None:
        kind = str(rng.choice(NOISE_KINDS))
    if kind not in NOISE_KINDS:
        raise ValueError(f"unknown non-gesture {kind!r}; expected one of {', '.join(NOISE_KINDS)}")
    strokes, corners = _noise_shape(kind, rng)
    rot = float(rng.uniform(0.0, 360.0))
    allpts, lengths = np.vstack(strokes), [len(s) for s in strokes]
    allpts = (allpts - allpts.min(axis=0)) / max(float(np.ptp(allpts, axis=0).max()), 1e-9)
    rotated = rotate(allpts, rot)
    if size_px is None:
        size_px = diver.size_px * math.exp(rng.normal(0.0, 0.15))
    pixels, origin, size_px = place(rng, rotated, size_px, diver.card_side_px, frame, centre)
    parts = np.split(pixels, np.cumsum(lengths)[:-1])
    leads = (bool(rng.random() < diver.lead_in_prob), bool(rng.random() < diver.lead_out_prob))
    return film(
        rng,
        diver,
        parts,
        pixels,
        origin=origin,
        size_px=size_px,
        corners=corners,
        clean=False,
        leads=leads,
        fps=fps,
        frame=frame,
        t0=t0,
        markers=(origin_marker, free_marker),
        gesture="_noise",
        kind=kind,
        rotation_deg=rot,
    )


def draw_noise(rng: np.random.Generator, diver: SimulatedDiver | None = None, **options: object) -> Observation:
    """Just the observation of :func:`simulate_noise` (same options)."""
    return simulate_noise(rng, diver, **options).observation  # type: ignore[arg-type]
