"""The eight variants a reference is compared in (paper section IV-B).

PCA fixes a gesture's principal axis only up to its direction, and a diver may draw a gesture
mirrored or backwards. Each reference is therefore matched in the identity, the 180° rotation,
the inversion about the principal axis (mirror), the time reversal and their combinations.
Variant names are stable strings, stored in databases and reported with every recognition.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["VARIANTS", "Variant", "apply_variant", "compose_variants", "stack_variants", "variant", "variant_matrix"]


@dataclass(frozen=True)
class Variant:
    """One of the eight variants: a 180° rotation, a mirror about the principal axis, a reversal."""

    name: str
    rotate: bool
    mirror: bool
    reverse: bool

    @property
    def spatial(self) -> np.ndarray:
        """Shape (2, 2): the linear map of the plane this variant applies."""
        return variant_matrix(self.rotate, self.mirror)


def _name(rotate: bool, mirror: bool, reverse: bool) -> str:
    parts = [p for p, on in (("rot180", rotate), ("mirror", mirror), ("reverse", reverse)) if on]
    return "_".join(parts) or "identity"


_ALL = tuple(
    Variant(_name(r, m, v), r, m, v) for v in (False, True) for m in (False, True) for r in (False, True)
)
VARIANTS: tuple[str, ...] = tuple(v.name for v in _ALL)
_BY_NAME = {v.name: v for v in _ALL}


def variant(name: str) -> Variant:
    """The variant called ``name`` (one of :data:`VARIANTS`); KeyError otherwise."""
    return _BY_NAME[name]


def variant_matrix(rotate: bool, mirror: bool) -> np.ndarray:
    """Shape (2, 2): mirror about the principal (x) axis first, then rotate by 180°."""
    m = np.diag([1.0, -1.0]) if mirror else np.eye(2)
    return -m if rotate else m


def apply_variant(points: np.ndarray, name: str) -> np.ndarray:
    """Shape (P, 3) -> (P, 3): the variant of a normalised cloud (x, y, t with t in [0, 1])."""
    v = _BY_NAME[name]
    out = np.array(points, dtype=float, copy=True)
    out[:, :2] = out[:, :2] @ v.spatial.T
    if v.reverse:
        out = out[::-1].copy()
        out[:, 2] = 1.0 - out[:, 2]
    return out


def compose_variants(a: str, b: str) -> str:
    """The variant equal to applying ``a`` then ``b`` (the eight form a group, Z2^3)."""
    va, vb = _BY_NAME[a], _BY_NAME[b]
    return _name(va.rotate != vb.rotate, va.mirror != vb.mirror, va.reverse != vb.reverse)


def stack_variants(
    clouds: Sequence[np.ndarray], variants: Sequence[Sequence[str]]
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray, list[str]]:
    """Every cloud (P_i, 3) in each of its variants, zero-padded into one batch.

    Returns ``stack`` (C, P_max, 3), ``mask`` (C, P_max) of real points (None when no cloud
    needed padding), the cloud index (C,) and the variant's index within its cloud's list (C,)
    of every candidate, and the candidates' variant names.
    """
    cand: list[np.ndarray] = []
    cloud_of: list[int] = []
    index_of: list[int] = []
    names: list[str] = []
    for i, (pts, vs) in enumerate(zip(clouds, variants, strict=True)):
        for k, v in enumerate(vs):
            cand.append(apply_variant(pts, v))
            cloud_of.append(i)
            index_of.append(k)
            names.append(v)
    m = max((len(c) for c in cand), default=0)
    stack = np.zeros((len(cand), m, 3))
    mask = np.zeros((len(cand), m), dtype=bool)
    for k, c in enumerate(cand):
        stack[k, : len(c)] = c
        mask[k, : len(c)] = True
    return stack, None if mask.all() else mask, np.array(cloud_of, dtype=int), np.array(index_of, dtype=int), names
