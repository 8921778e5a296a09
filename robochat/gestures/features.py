"""Features of a recognised gesture: size, orientation, duration, handedness (paper section V).

These become command parameters through the vocabulary (``gestures/vocabulary.toml``).

- ``size``: the spread of the drawing along its principal axis, in units of the origin
  card's apparent side length when the observation knows it (independent of the diver's
  distance to the camera), else in pixels (``size_unit``).
- ``orientation``: degrees in [0, 360), counter-clockwise as displayed, of the gesture's
  canonical x axis (for ``half_arrow``: the direction the shaft points), from the principal
  axis, the matched variant and the ICP rotation.
- ``duration``: seconds of drawing after trimming the terminal outliers.
- ``handedness``: for gestures whose mirror image is admissible and distinct ("handed" in
  the database), "left" when drawn as the canonical path (issue 4), "right" when mirrored;
  None otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robochat.gestures.variants import variant

__all__ = ["Features", "measure"]


@dataclass(frozen=True)
class Features:
    """What a recognised gesture says besides its name."""

    size: float
    size_unit: str
    orientation: float
    duration: float
    handedness: str | None = None

    def to_json(self) -> dict[str, object]:
        return {
            "size": round(self.size, 4),
            "size_unit": self.size_unit,
            "orientation": round(self.orientation, 2),
            "duration": round(self.duration, 4),
            "handedness": self.handedness,
        }


def measure(
    *,
    obs_angle: float,
    extent: tuple[float, float],
    side: float | None,
    seconds: np.ndarray,
    kept: tuple[int, int],
    icp_theta: float,
    variant_name: str,
    ref_angle: float,
    ref_mirrored: bool,
    handed: bool,
) -> Features:
    """Compute the features of a match.

    The chain canonical -> image is Rot(obs_angle) . Rot(-icp_theta) . V . F_ref, where V is
    the variant's linear map and F_ref = M . Rot(-ref_angle) (M = diag(1, -1) when the reference
    is mirrored) maps the canonical frame onto the reference's principal-axis frame; the axis
    scalings of IV-A do not turn the axes and are left out.
    """
    # The chain in closed form: rotations add, and a mirror D = diag(1, -1) moves past a
    # rotation by negating it (D R(a) = R(-a) D), so the chain is +-R(phi) or +-R(phi) D.
    v = variant(variant_name)
    mirrored = v.mirror != ref_mirrored
    turn = obs_angle - math.degrees(icp_theta)
    phi = turn + ref_angle if mirrored else turn - ref_angle
    orientation = (phi + (180.0 if v.rotate else 0.0)) % 360.0
    size_px = float(max(extent))
    size, unit = (size_px / side, "card") if side else (size_px, "px")
    first, last = kept
    duration = float(seconds[last] - seconds[first]) if len(seconds) else 0.0
    hand = ("right" if mirrored else "left") if handed else None
    return Features(size=size, size_unit=unit, orientation=orientation, duration=duration, handedness=hand)
