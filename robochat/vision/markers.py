"""Fiducial markers: the only module that talks to ``cv2.aruco``.

Everything else in RoboChat sees plain frozen dataclasses: :class:`Marker` (one detected
card) and :class:`Detections` (every card of one frame). Card images for rendering and for
printing come from :func:`marker_image`, so the dictionary logic stays here too.

opencv-python-headless 5.1 returns ``ids`` with shape (N,) and an empty array when nothing
is found, 4.x returned (N, 1) or ``None``: :func:`_as_ids` accepts both. Its default
``minMarkerDistanceRate`` (0.125) drops every marker whose white quiet zone is visible (the
outline of the quiet zone is taken as a second, nearer candidate), so we lower it to 0.025.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Literal, Protocol

import cv2
import numpy as np

from robochat.errors import InputError

__all__ = [
    "DEFAULT_DICTIONARY",
    "MODES",
    "Detections",
    "Detector",
    "Marker",
    "MarkerDetector",
    "dictionary_names",
    "dictionary_size",
    "marker_cells",
    "marker_image",
]

DEFAULT_DICTIONARY = "DICT_APRILTAG_36h11"
Mode = Literal["fast", "classic", "aruco3"]
MODES: tuple[str, ...] = ("fast", "classic", "aruco3")


@dataclass(frozen=True, eq=False)
class Marker:
    """One detected marker.

    ``corners`` has shape (4, 2): x, y in pixels, clockwise from the marker's top-left as
    printed. ``centre`` is the intersection of the diagonals (the true centre under
    perspective), ``side`` the mean edge length in pixels, ``t`` the frame time (s).
    """

    id: int
    corners: np.ndarray
    centre: tuple[float, float]
    side: float
    t: float

    def to_dict(self) -> dict[str, object]:
        return {
            "id": self.id,
            "t": round(self.t, 6),
            "centre": [round(self.centre[0], 2), round(self.centre[1], 2)],
            "side": round(self.side, 2),
            "corners": [[round(float(x), 2), round(float(y), 2)] for x, y in self.corners],
        }


@dataclass(frozen=True)
class Detections:
    """Every marker found in one frame at source time ``t`` (s), sorted by id."""

    t: float
    markers: tuple[Marker, ...]

    @property
    def ids(self) -> frozenset[int]:
        return frozenset(m.id for m in self.markers)

    def get(self, marker_id: int) -> Marker | None:
        for m in self.markers:
            if m.id == marker_id:
                return m
        return None

    def __bool__(self) -> bool:
        return bool(self.markers)


class Detector(Protocol):
    """What the frame loop detects markers with: :class:`MarkerDetector`, or one that keeps
    state between frames (:class:`~robochat.vision.tracking.TrackingDetector`)."""

    dictionary: str

    def detect(self, image: np.ndarray, t: float = 0.0) -> Detections:
        """Markers in ``image`` (H, W) grey or (H, W, 3) BGR uint8 at source time ``t`` (s)."""
        ...


def dictionary_names() -> tuple[str, ...]:
    """The predefined ArUco and AprilTag dictionaries, by their OpenCV names."""
    return tuple(sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_")))


@cache
def _dictionary(name: str) -> cv2.aruco.Dictionary:
    key = name.strip()
    if not key.upper().startswith("DICT_"):
        key = "DICT_" + key
    # OpenCV spells the AprilTag families both ways (DICT_APRILTAG_36h11 / _36H11).
    value = getattr(cv2.aruco, key, None)
    if value is None:
        value = getattr(cv2.aruco, key.upper(), None)
    if not isinstance(value, int):
        raise InputError(f"unknown marker dictionary {name!r}; expected one of: {', '.join(dictionary_names())}")
    return cv2.aruco.getPredefinedDictionary(value)


def dictionary_size(name: str = DEFAULT_DICTIONARY) -> int:
    """How many distinct ids the dictionary holds."""
    return int(_dictionary(name).bytesList.shape[0])


def _as_ids(ids: np.ndarray | None) -> np.ndarray:
    """Shape (N,) int ids from OpenCV 5 ((N,), empty) or 4.x ((N, 1) or None)."""
    if ids is None:
        return np.zeros(0, dtype=int)
    return np.asarray(ids, dtype=int).reshape(-1)


def _centre(c: np.ndarray) -> tuple[float, float]:
    """Intersection of the diagonals of the quad ``c`` (4, 2); the mean if they are parallel."""
    p, r = c[0], c[2] - c[0]
    q, s = c[1], c[3] - c[1]
    den = r[0] * s[1] - r[1] * s[0]
    if abs(den) < 1e-9:
        m = c.mean(axis=0)
        return float(m[0]), float(m[1])
    u = ((q[0] - p[0]) * s[1] - (q[1] - p[1]) * s[0]) / den
    x = p + u * r
    return float(x[0]), float(x[1])


class MarkerDetector:
    """Detect markers of one dictionary in frames.

    Modes (measured in benchmarks/vision_bench.py, see docs/vision.md):

    * ``"classic"``: OpenCV's default pipeline, adaptive thresholds with windows of 3, 13 and
      23 px;
    * ``"fast"`` (the default): the same pipeline with the 3 and 13 px windows only. It finds
      the same markers on our rendered scenes and the real photographs, in about half the time;
    * ``"aruco3"``: OpenCV's ArUco3 mode, fastest, but it works on a downscaled image and misses
      markers smaller than ``min_side_ratio`` of the image's long side (and, measured, very
      large ones too).

    ``windows`` (first, last; px) overrides the adaptive threshold windows (every 10 px).
    """

    def __init__(
        self,
        dictionary: str = DEFAULT_DICTIONARY,
        *,
        mode: Mode = "fast",
        min_marker_distance_rate: float = 0.025,
        min_side_ratio: float = 0.02,
        error_correction_rate: float | None = None,
        windows: tuple[int, int] | None = None,
    ) -> None:
        if mode not in MODES:
            raise InputError(f"unknown detector mode {mode!r}; expected one of {', '.join(MODES)}")
        self.dictionary = dictionary
        self.mode = mode
        params = cv2.aruco.DetectorParameters()
        params.minMarkerDistanceRate = float(min_marker_distance_rate)
        if error_correction_rate is not None:
            params.errorCorrectionRate = float(error_correction_rate)
        if mode == "fast":
            # Windows 3 and 13: the 23 px window adds a third pass and found nothing more.
            params.adaptiveThreshWinSizeMax = 13
        if windows is not None:  # adaptive threshold windows (px) from the first to the last, step 10
            params.adaptiveThreshWinSizeMin, params.adaptiveThreshWinSizeMax = windows
        if mode == "aruco3":
            params.useAruco3Detection = True
            params.minMarkerLengthRatioOriginalImg = float(min_side_ratio)
            params.minSideLengthCanonicalImg = 16
        self._detector = cv2.aruco.ArucoDetector(_dictionary(dictionary), params)

    def detect(self, image: np.ndarray, t: float = 0.0) -> Detections:
        """Markers in ``image`` (H, W) grey or (H, W, 3) BGR uint8, stamped with time ``t``."""
        return self.detect_candidates(image, t)[0]

    def detect_candidates(self, image: np.ndarray, t: float = 0.0) -> tuple[Detections, tuple[np.ndarray, ...]]:
        """:meth:`detect`, and the candidates (4, 2) that were square enough but could not be
        read: a marker too small or too blurred at this resolution, or a card's outline."""
        img = np.asarray(image)
        if img.ndim == 3:
            img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
        if img.ndim != 2 or img.size == 0:
            return Detections(t=float(t), markers=()), ()
        corners, ids, rejected = self._detector.detectMarkers(img)
        found: dict[int, Marker] = {}
        for marker_id, quad in zip(_as_ids(ids), corners, strict=True):
            c = np.asarray(quad, dtype=float).reshape(4, 2)
            side = float(np.mean(np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1)))
            m = Marker(id=int(marker_id), corners=c, centre=_centre(c), side=side, t=float(t))
            # The same id twice in one frame: keep the larger (the nearer, surer) one.
            if m.id not in found or found[m.id].side < m.side:
                found[m.id] = m
        unread = tuple(np.asarray(q, dtype=float).reshape(4, 2) for q in rejected)
        return Detections(t=float(t), markers=tuple(found[k] for k in sorted(found))), unread


def marker_cells(marker_id: int, dictionary: str = DEFAULT_DICTIONARY) -> np.ndarray:
    """The marker's cells (C, C) bool, True for black, the black border included: what a
    vector drawing of the marker fills."""
    return marker_image(marker_id, _dictionary(dictionary).markerSize + 2, dictionary) < 128


def marker_image(marker_id: int, side: int, dictionary: str = DEFAULT_DICTIONARY) -> np.ndarray:
    """The marker's image, shape (side, side) uint8, black border included, no quiet zone."""
    d = _dictionary(dictionary)
    n = dictionary_size(dictionary)
    if not 0 <= int(marker_id) < n:
        raise InputError(f"marker id {marker_id} is outside {dictionary} (0..{n - 1})")
    cells = d.markerSize + 2
    # Draw at a whole number of pixels per cell, then resize with nearest neighbour: crisp edges.
    base = cv2.aruco.generateImageMarker(d, int(marker_id), cells * max(1, -(-side // cells)))
    return cv2.resize(base, (side, side), interpolation=cv2.INTER_NEAREST)
