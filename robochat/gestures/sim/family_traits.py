"""The families of simulated divers of :mod:`robochat.gestures.sim.families`: a diver's
:class:`Traits`, moderate by default (:func:`_base`), and per family the one way it departs
from the vertex path, exaggerated (:func:`family_traits`). Which families only ever test
(:data:`TEST_FAMILIES`) was fixed before any measurement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

__all__ = ["FAMILIES", "TEST_FAMILIES", "TRAIN_FAMILIES", "Traits", "family_traits"]


@dataclass(frozen=True)
class Traits:
    """One diver of a family. Lengths in unit-box units unless named ``_px``."""

    fps: float = 30.0
    speed: float = 1.3  # unit-box lengths per second at the peak of a stroke
    speed_cv: float = 0.15  # per-stroke variation of the speed
    lognormal_sigma: float = 0.3  # the skew of a stroke's speed bell
    pause_prob: float = 0.8
    pause_s: float = 0.25
    hesitate_prob: float = 0.0  # a stop in the middle of a stroke
    vertex_bias: float = 0.02  # fixed misplacement of each vertex, per gesture
    vertex_jitter: float = 0.02  # per sample
    wobble: float = 0.01  # low-frequency sideways wobble (unit box)
    rounding: float = 0.0  # share of the adjacent strokes a corner is cut by
    overshoot: float = 0.0  # the card runs past a corner and comes back
    aspect: float = 1.0
    slant: float = 0.0
    tremor_px: float = 1.0
    dropout: float = 0.02  # chance a frame starts a burst of lost detections
    burst: float = 2.0  # mean burst length (frames)
    lead_prob: float = 0.5  # chance of a lead-in (and, independently, a lead-out)
    lead_len: float = 0.6  # lead length, in gesture sizes
    reverse_prob: float = 0.3
    size_px: float = 190.0
    card_px: float = 55.0
    drift_px: float = 6.0


def _u(rng: np.random.Generator, a: float, b: float) -> float:
    return float(rng.uniform(a, b))


def _base(rng: np.random.Generator) -> Traits:
    return Traits(
        fps=float(rng.choice([25.0, 30.0])),
        speed=_u(rng, 0.9, 1.8),
        speed_cv=_u(rng, 0.05, 0.2),
        lognormal_sigma=_u(rng, 0.2, 0.4),
        pause_prob=_u(rng, 0.6, 1.0),
        pause_s=_u(rng, 0.15, 0.4),
        vertex_bias=_u(rng, 0.0, 0.03),
        vertex_jitter=_u(rng, 0.01, 0.03),
        wobble=_u(rng, 0.0, 0.015),
        aspect=math.exp(rng.normal(0, 0.05)),
        slant=float(rng.normal(0, 0.04)),
        tremor_px=_u(rng, 0.4, 1.8),
        dropout=_u(rng, 0.0, 0.04),
        lead_prob=_u(rng, 0.3, 0.8),
        lead_len=_u(rng, 0.3, 0.8),
        reverse_prob=_u(rng, 0.0, 0.4),
        size_px=_u(rng, 150, 240),
        card_px=_u(rng, 40, 75),
        drift_px=_u(rng, 1, 12),
    )


def family_traits(name: str, rng: np.random.Generator) -> Traits:
    """A random diver of family ``name`` (one of :data:`FAMILIES`)."""
    if name not in FAMILIES:
        raise ValueError(f"unknown family {name!r}; expected one of {', '.join(FAMILIES)}")
    return _family(name, rng)


def _family(name: str, rng: np.random.Generator) -> Traits:
    t = _base(rng)
    u = lambda a, b: _u(rng, a, b)  # noqa: E731 - short local alias
    changes: dict[str, dict[str, float]] = {
        "rhythm": {"speed": u(0.6, 2.6), "speed_cv": u(0.3, 0.5), "lognormal_sigma": u(0.4, 0.6)},
        "pauses": {"pause_prob": u(0.9, 1.0), "pause_s": u(0.5, 1.0), "hesitate_prob": u(0.2, 0.5)},
        "rushed": {"pause_prob": u(0.0, 0.3), "pause_s": u(0.05, 0.15), "speed": u(1.8, 2.8)},
        "vertex": {"vertex_bias": u(0.05, 0.09), "overshoot": u(0.04, 0.1)},
        "sloppy": {"wobble": u(0.03, 0.05), "vertex_jitter": u(0.04, 0.06), "tremor_px": u(2.0, 3.5)},
        "rounded": {"rounding": u(0.15, 0.3), "pause_prob": u(0.0, 0.4)},
        "stretched": {"aspect": math.exp(rng.choice([-1, 1]) * u(0.15, 0.3))},
        "slanted": {"slant": float(rng.choice([-1, 1])) * u(0.15, 0.3)},
        "lowfps": {"fps": float(rng.choice([10.0, 12.0, 15.0])), "dropout": u(0.04, 0.1), "burst": u(2, 4)},
        "leads": {"lead_prob": 1.0, "lead_len": u(0.8, 1.4)},
        "backwards": {"reverse_prob": u(0.5, 0.9)},
    }
    return replace(t, **changes[name])


FAMILIES: tuple[str, ...] = (
    "rhythm",
    "pauses",
    "rushed",
    "vertex",
    "sloppy",
    "rounded",
    "stretched",
    "slanted",
    "lowfps",
    "leads",
    "backwards",
)
# Fixed before any measurement: families that only ever test (never train or calibrate).
TEST_FAMILIES: tuple[str, ...] = ("rushed", "slanted", "lowfps")
TRAIN_FAMILIES: tuple[str, ...] = tuple(f for f in FAMILIES if f not in TEST_FAMILIES)
