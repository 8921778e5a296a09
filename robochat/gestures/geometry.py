"""Small plane geometry shared by training, features and the simulator."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["rotate", "rotation"]


def rotation(deg: float) -> np.ndarray:
    """Shape (2, 2): the counter-clockwise rotation by ``deg`` degrees."""
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def rotate(points: np.ndarray, deg: float) -> np.ndarray:
    """Points (K, 2) rotated counter-clockwise by ``deg`` degrees about the origin."""
    return points @ rotation(deg).T
