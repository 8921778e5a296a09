"""Settings of gesture pre-processing and matching: :class:`ICPConfig` and its method defaults.

``ICPConfig(method=...)`` leaves most fields at None; :meth:`ICPConfig.resolved` fills them
from :data:`METHOD_DEFAULTS`, the one table of what each method means. The kernel parameter
record :class:`MatchParams` is what the fast matchers (numpy and compiled) read per call.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, replace
from types import MappingProxyType
from typing import Literal, NamedTuple

from robochat.errors import InputError
from robochat.gestures.prepare.prepared import MIN_ASPECT, AspectMode, PrepareOptions, TimeMode

__all__ = [
    "ALIGNED_WEIGHT",
    "DIRECTION_WEIGHT",
    "MAX_STRETCH",
    "METHOD_DEFAULTS",
    "ORIENTED_ROTATION",
    "ORIENTED_VARIANTS",
    "ConfigError",
    "ICPConfig",
    "MatchParams",
    "Method",
    "MethodDefaults",
]

Method = Literal["fast", "paper"]

# Weight of the i <-> i residual added to the fast method's symmetric error, for whole drawings
# (no trimming windows): it separates shapes that nearest points merge (a square bracket and a
# curly brace). Measurements: docs/dev/decisions.md, "Matching".
ALIGNED_WEIGHT = 0.15
# Weight of the i <-> i tangent-direction term (1 - cos, averaged), likewise for whole
# drawings: it tells corners from curves.
DIRECTION_WEIGHT = 0.05
# Bound on the ratio of the singular values of the fast method's affine refinement: a diver's
# habitual stretch and slant is absorbed, one gesture is not turned into another.
MAX_STRETCH = 1.5
# The orientation-sensitive settings (:meth:`ICPConfig.oriented`), for vocabularies whose
# gestures differ by direction; the diver gestures are drawn in any orientation, so rotation
# invariance stays the default.
ORIENTED_ROTATION = 30.0
ORIENTED_VARIANTS: tuple[str, ...] = ("identity",)


class ConfigError(InputError, ValueError):
    """An ICP configuration that cannot work (unknown method, pre-processing unlike the database's)."""


@dataclass(frozen=True)
class MethodDefaults:
    """What a method sets for the :class:`ICPConfig` fields left at None.

    ``aligned_weight`` and ``direction_weight`` apply to whole drawings only: with trimming
    windows the drawing need not start and end where the reference does, and they resolve to 0.
    """

    points: int
    time_mode: TimeMode
    aspect: AspectMode
    max_iterations: int
    trim: bool
    trim_min_run: int
    init: Literal["none", "procrustes"]
    prune_after: int
    windows: bool
    aligned_weight: float
    direction_weight: float
    max_stretch: float
    min_aspect: float


# The one table of per-method defaults. "paper": the algorithm as written (observed points,
# real normalised time, alternated rotation and scale steps, in-loop trimming, no pruning);
# "fast": resampled clouds, one similarity step per iteration, pruning, trimming windows.
METHOD_DEFAULTS: Mapping[str, MethodDefaults] = MappingProxyType(
    {
        "fast": MethodDefaults(
            points=32,
            time_mode="arclength",
            aspect="keep",
            max_iterations=4,
            trim=False,
            trim_min_run=3,
            init="procrustes",
            prune_after=2,
            windows=True,
            aligned_weight=ALIGNED_WEIGHT,
            direction_weight=DIRECTION_WEIGHT,
            max_stretch=MAX_STRETCH,
            min_aspect=MIN_ASPECT,
        ),
        "paper": MethodDefaults(
            points=0,
            time_mode="time",
            aspect="unit",
            max_iterations=30,
            trim=True,
            trim_min_run=2,
            init="none",
            prune_after=0,
            windows=False,
            aligned_weight=0.0,
            direction_weight=0.0,
            max_stretch=1.0,
            min_aspect=MIN_ASPECT,
        ),
    }
)


class MatchParams(NamedTuple):
    """The settings the fast matchers read, as one record (a NamedTuple, so that the compiled
    kernel takes it as one argument and reads fields by name). Built by :meth:`ICPConfig.match_params`."""

    keep: int
    prune: bool
    penalty: float
    threshold: float
    iterations: int
    max_rot: float  # radians
    lo_s: float
    hi_s: float
    stretch: float
    steps: int
    aligned_w: float
    direction_w: float


@dataclass(frozen=True)
class ICPConfig:
    """Settings of pre-processing and matching. ``method`` picks defaults for the rest.

    ``method="paper"``: the algorithm as written. ``method="fast"`` (default): arc-length
    resampling to ``points`` points with rhythm-invariant time, one closed-form similarity step
    per iteration, pruning of hopeless candidates after a coarse pass, candidate trims of
    terminal outliers at the first and last pause (``windows``), and an initial pose from the
    point-by-point (equal arc length) correspondence (``init``), which PCA cannot give for
    near-isotropic shapes (square, triangle, hourglass). ``max_rotation`` (degrees) bounds the
    rotation ICP may add to the PCA frame, so that the 180° variants, not ICP, decide
    orientation; ``max_scale`` bounds the scale likewise. Fields left at None take the method's
    default from :data:`METHOD_DEFAULTS` (see :meth:`resolved`). ``vertex_weight`` > 0 re-weighs
    the errors of ICP's ``vertex_top`` best gestures by how unlike their vertex chains are
    (:mod:`robochat.gestures.matching.vertex_rank`); 0, the default, is ICP alone. The acceptance
    model then weighs the re-weighed error (``vertex_evidence="weighed"``) or ICP's own ("icp").
    """

    method: Method = "fast"
    points: int | None = None
    time_mode: TimeMode | None = None
    aspect: AspectMode | None = None
    rotate: bool = True
    time_threshold: float = 0.15
    penalty: float = 0.5
    max_iterations: int | None = None
    tolerance: float = 1e-3
    trim: bool | None = None
    trim_min_run: int | None = None
    max_trim: float = 0.25
    max_scale: float = 1.6
    max_rotation: float = 100.0
    init: Literal["none", "procrustes"] | None = None
    prune_after: int | None = None
    keep: int = 8
    cap: int = 256
    windows: bool | None = None
    trim_weight: float = 3.0
    aligned_weight: float | None = None
    direction_weight: float | None = None
    max_stretch: float | None = None
    stretch_steps: int = 2
    min_aspect: float | None = None
    vertex_weight: float = 0.0
    vertex_top: int = 3
    vertex_evidence: Literal["weighed", "icp"] = "weighed"

    @classmethod
    def oriented(cls, **fields: object) -> ICPConfig:
        """Settings for a vocabulary whose gestures differ by direction (a left and a right
        swipe, 3DTCGS): the image frame instead of the principal axis, ICP rotation bounded to
        ORIENTED_ROTATION degrees, no affine stretch (hand-drawn shapes in the air have no
        diver's habitual slant to absorb). Train with ``variants=ORIENTED_VARIANTS``."""
        base: dict[str, object] = {"rotate": False, "max_rotation": ORIENTED_ROTATION, "max_stretch": 1.0}
        base.update(fields)
        return cls(**base)  # type: ignore[arg-type]

    def resolved(self) -> ICPConfig:
        """A copy with every None field set to the method's default (:data:`METHOD_DEFAULTS`)."""
        d = METHOD_DEFAULTS.get(self.method)
        if d is None:
            raise ConfigError(f"unknown ICP method {self.method!r}; expected 'fast' or 'paper'")
        unset = {k: getattr(d, k) for k in MethodDefaults.__dataclass_fields__ if _is_unset(getattr(self, k))}
        if not unset:
            return self
        if unset.get("windows", self.windows):
            # The shape terms assume the drawing starts and ends where the reference does.
            for k in ("aligned_weight", "direction_weight"):
                if k in unset:
                    unset[k] = 0.0
        return replace(self, **unset)

    def prepare_options(self) -> PrepareOptions:
        """The pre-processing part of the resolved settings (:mod:`robochat.gestures.prepare.preprocess`)."""
        r = self.resolved()
        return PrepareOptions(
            points=r.points or None,
            time_mode=r.time_mode or "arclength",
            aspect=r.aspect or "unit",
            rotate=r.rotate,
            cap=r.cap,
            min_aspect=MIN_ASPECT if r.min_aspect is None else r.min_aspect,
        )

    def prepare_kwargs(self) -> dict[str, object]:
        """:meth:`prepare_options` as keyword arguments (the database's pre-processing, compared
        and shown as a dict)."""
        return asdict(self.prepare_options())

    def match_params(self) -> MatchParams:
        """The record the fast matchers read (:mod:`robochat.gestures.matching.fast`, ``_kernels``)."""
        stretch = float(self.max_stretch or 1.0)
        return MatchParams(
            keep=int(self.keep),
            prune=bool(self.prune_after),
            penalty=float(self.penalty),
            threshold=float(self.time_threshold),
            iterations=int(self.max_iterations or 1),
            max_rot=math.radians(self.max_rotation),
            lo_s=1.0 / self.max_scale,
            hi_s=float(self.max_scale),
            stretch=stretch,
            steps=int(self.stretch_steps) if stretch > 1.0 else 0,
            aligned_w=float(self.aligned_weight or 0.0),
            direction_w=float(self.direction_weight or 0.0),
        )

    def to_dict(self) -> dict[str, object]:
        """The fields as a dict; the vertex fields only when the vertex chains are on, so that
        a database without them is written as it was before they existed."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        if not self.vertex_weight:
            del out["vertex_weight"], out["vertex_top"], out["vertex_evidence"]
        return out


def _is_unset(value: object) -> bool:
    # An empty string counts as unset, as None does (databases written by hand).
    return value is None or value == ""
