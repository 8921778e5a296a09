"""Small plane geometry shared by training, features and the simulator."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["rotate", "rotation", "stretch_ratio"]


def rotation(deg: float) -> np.ndarray:
    """Shape (2, 2): the counter-clockwise rotation by ``deg`` degrees."""
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def rotate(points: np.ndarray, deg: float) -> np.ndarray:
    """Points (K, 2) rotated counter-clockwise by ``deg`` degrees about the origin."""
    return points @ rotation(deg).T


def stretch_ratio(a: np.ndarray) -> float:
    """The ratio of the singular values of a 2x2 map ``a`` (1: no stretch; inf: singular)."""
    (p, q), (r, t) = (float(v) for v in a[0]), (float(v) for v in a[1])
    # The singular values of a 2x2 map in closed form: sqrt(e +- f), e the half squared norm.
    e = 0.5 * (p * p + q * q + r * r + t * t)
    det = p * t - q * r
    f = math.sqrt(max(e * e - det * det, 0.0))
    small = e - f
    return math.sqrt((e + f) / small) if small > 0 else math.inf
