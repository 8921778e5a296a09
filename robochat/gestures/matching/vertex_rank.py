"""ICP's ranking re-weighed by the vertex chains (:mod:`robochat.gestures.matching.vertices`).

The best candidate of each of ICP's ``top`` best gestures is compared at the vertex level: the
whole drawing (:func:`whole_chain`), against its reference in the variant it matched (a mirror
changes the turns' sign, a reversal their order). Each candidate of that gesture then has its
error multiplied by ``exp(weight * d)``, ``d`` the chain distance (0 for the same polygon,
at most :data:`~robochat.gestures.matching.vertices.CAP`); the gestures outside the ``top``
take the factor of the cap, so that no gesture ICP ranked lower overtakes unseen. The product
is a symmetric error like ICP's, so the thresholds, the ratio test and the acceptance model
read it unchanged (they are calibrated on it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from robochat.gestures.config import ICPConfig
from robochat.gestures.matching.vertices import CAP, VertexChain, chain_distance, extract
from robochat.gestures.prepare.prepared import Prepared
from robochat.gestures.variants import variant

__all__ = ["VertexRanker", "whole_chain"]


def whole_chain(wins: Sequence[Prepared]) -> VertexChain:
    """The chain of the widest window: the whole drawing, lead-in and lead-out included (the
    distance drops those itself), so that a gesture matched in part of the drawing (a half
    arrow in an hourglass's first strokes) is compared with all of it."""
    win = max(wins, key=lambda w: w.window[1] - w.window[0])
    return extract(win.points[:, :2], win.seconds if len(win.seconds) == len(win.points) else None)


class VertexRanker:
    """Re-weighs candidate errors by vertex evidence (module docstring).

    ``refs``: each reference's points (P_i, 3); ``ref_of`` (C0,) the reference of each
    candidate of one window; ``variants`` (C0,) its variant's name; ``weight`` the exponent's
    weight (0 leaves errors alone); ``top`` how many of ICP's best gestures are compared.
    """

    def __init__(
        self, refs: Sequence[np.ndarray], ref_of: np.ndarray, variants: Sequence[str], weight: float, top: int
    ) -> None:
        self.weight = float(weight)
        self.top = max(int(top), 1)
        self.ref_of = np.asarray(ref_of, dtype=int)
        chains = [extract(np.asarray(p)[:, :2]) for p in refs]
        # A chain per candidate of one window: its reference's, in the candidate's variant.
        self._chains: list[VertexChain] = []
        for r, name in zip(self.ref_of.tolist(), variants, strict=True):
            v = variant(name)
            self._chains.append(chains[r].flipped(mirror=v.mirror, reverse=v.reverse))

    @classmethod
    def for_config(
        cls, refs: Sequence[np.ndarray], ref_of: np.ndarray, variants: Sequence[str], config: ICPConfig
    ) -> VertexRanker | None:
        """The ranker ``config`` asks for (``vertex_weight``, ``vertex_top``); None when it asks
        for ICP alone (``vertex_weight`` 0)."""
        if config.vertex_weight <= 0:
            return None
        return cls(refs, ref_of, variants, config.vertex_weight, config.vertex_top)

    def distances(self, err: np.ndarray, groups: np.ndarray, wins: Sequence[Prepared]) -> dict[int, float]:
        """Shapes (C,), (C,) -> the chain distance of the best candidate of each of the
        ``top`` best gestures (by ``err``), keyed by gesture index."""
        c0 = len(self._chains)
        order = np.argsort(err, kind="stable")
        seen: dict[int, float] = {}
        obs: VertexChain | None = None
        for c in order.tolist():
            g = int(groups[c])
            if g in seen:
                continue
            if not math.isfinite(float(err[c])) or len(seen) >= self.top:
                break
            if obs is None:
                obs = whole_chain(wins)
            seen[g] = chain_distance(obs, self._chains[c % c0])
        return seen

    def reweigh(self, err: np.ndarray, groups: np.ndarray, wins: Sequence[Prepared]) -> np.ndarray:
        """Shape (C,) -> (C,): ``err`` times each candidate's gesture's vertex factor."""
        if self.weight <= 0 or not len(err):
            return err
        d = self.distances(err, groups, wins)
        n = int(groups.max()) + 1
        per = np.full(n, CAP)
        for g, v in d.items():
            per[g] = v
        return err * np.exp(self.weight * per)[groups]
