"""Simulated divers' traits (:class:`SimulatedDiver`) and one simulated sample with its ground
truth (:class:`Drawing`); :mod:`robochat.gestures.sim.simulate` draws them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from robochat.gestures.observation import Observation

__all__ = ["FRAME", "Drawing", "SimulatedDiver"]

FRAME: tuple[int, int] = (640, 480)


@dataclass(frozen=True)
class SimulatedDiver:
    """The traits of one simulated diver (all drawn once per diver by :meth:`random`).

    Speeds are in gesture sizes per second (the unit box), times in seconds, lengths in
    pixels unless named otherwise.
    """

    name: str = "diver"
    speed: float = 1.2  # unit-box lengths per second while moving
    speed_jitter: float = 0.2  # log-normal sigma of the per-segment speed
    pause_mean: float = 0.3  # mean pause at a vertex (s)
    pause_prob: float = 0.9  # chance of pausing at a vertex
    tremor_px: float = 1.5  # std of the hand tremor (AR(1), a few Hz)
    detect_px: float = 0.6  # std of the marker detector's white noise
    bow: float = 0.04  # std of the sideways bow of a straight segment (fraction of its length)
    vertex_jitter: float = 0.03  # std of the vertex misplacement (unit box)
    aspect: float = 1.0  # the diver's habitual stretch of x against y
    shear: float = 0.0  # and habitual slant
    size_px: float = 200.0  # typical gesture size (largest extent)
    card_side_px: float = 60.0  # apparent side of the cards
    blur: float = 0.5  # motion-blur drop-out strength
    lead_in_prob: float = 0.7
    lead_out_prob: float = 0.7
    edge_entry_prob: float = 0.5  # lead-in from (lead-out to) the frame edge
    drift_px: float = 10.0  # camera/diver drift moving both cards over a gesture
    drift_deg: float = 1.0  # camera roll drift
    origin_jitter_px: float = 1.0  # the held origin card's own shake
    origin_drift_px: float = 4.0  # and slow drift
    reverse_prob: float = 0.3  # chance of drawing a gesture backwards

    @classmethod
    def random(cls, rng: np.random.Generator, name: str = "diver") -> SimulatedDiver:
        """A diver with plausible random traits."""
        u = rng.uniform
        return cls(
            name=name,
            speed=float(u(0.7, 2.2)),
            speed_jitter=float(u(0.1, 0.3)),
            pause_mean=float(u(0.12, 0.5)),
            pause_prob=float(u(0.6, 1.0)),
            tremor_px=float(u(0.5, 2.5)),
            detect_px=float(u(0.3, 1.0)),
            bow=float(u(0.0, 0.06)),
            vertex_jitter=float(u(0.015, 0.045)),
            aspect=float(math.exp(rng.normal(0.0, 0.08))),
            shear=float(rng.normal(0.0, 0.06)),
            size_px=float(u(140.0, 260.0)),
            card_side_px=float(u(40.0, 80.0)),
            blur=float(u(0.2, 0.8)),
            lead_in_prob=float(u(0.4, 1.0)),
            lead_out_prob=float(u(0.4, 1.0)),
            edge_entry_prob=float(u(0.2, 0.8)),
            drift_px=float(u(2.0, 25.0)),
            drift_deg=float(u(0.0, 2.0)),
            origin_jitter_px=float(u(0.4, 1.6)),
            origin_drift_px=float(u(1.0, 8.0)),
            reverse_prob=float(u(0.0, 0.5)),
        )


@dataclass(frozen=True, eq=False)
class Drawing:
    """One simulated sample and its ground truth.

    ``vertices_px`` has shape (K, 2): the intended (clean, drift-free) vertices in image
    pixels, in drawing order. ``rotation_deg`` is counter-clockwise as displayed (y up),
    applied to the issue's vertex path after the optional mirror (x -> -x) and reversal.
    ``duration_s`` is the gesture proper, without lead-in and lead-out.
    """

    observation: Observation
    gesture: str
    kind: str = ""  # the non-gesture kind (scribble, circle ...) for noise, else ""
    handedness: str | None = None  # "left"/"right" for half_arrow, else None
    mirrored: bool = False
    reversed: bool = False
    rotation_deg: float = 0.0
    size_px: float = 0.0
    centre: tuple[float, float] = (0.0, 0.0)
    duration_s: float = 0.0
    card_side_px: float = 0.0
    fps: float = 30.0
    origin_marker: int = 0
    free_marker: int = 1
    vertices_px: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    start_s: float = 0.0  # time the gesture proper starts (after the lead-in)

    @property
    def orientation_deg(self) -> float:
        """Direction of the issue path's x axis as displayed (counter-clockwise, y up), in [0, 360).

        For half_arrow, the way the shaft points. The mirror (x -> -x) comes before the
        rotation, so a mirrored drawing points the other way: rotation + 180.
        """
        return (self.rotation_deg + (180.0 if self.mirrored else 0.0)) % 360.0

    @property
    def free_track(self) -> np.ndarray:
        """Shape (M, 3): t, x, y of the drawing card, in image pixels."""
        return self.observation.track(self.free_marker)

    @property
    def origin_track(self) -> np.ndarray:
        """Shape (M, 3): t, x, y of the origin card, in image pixels."""
        return self.observation.track(self.origin_marker)
