"""Marker tracking between full searches: real time at 1080p with the classic detector's rate.

:class:`TrackingDetector` has the :class:`~robochat.vision.markers.MarkerDetector` interface
(``detect(image, t) -> Detections``), so the frame loop does not change. Per frame it reads
three stages, each cheaper than searching the whole frame at full resolution:

1. **Coarse search** of the whole frame downscaled to ``COARSE_SIDE`` px on its long side (a
   1920x1080 frame is read at 640x360): it finds every card whose side is at least about
   ``COARSE_SIDE``/ 20 px in the small image (about 100 px at 1080p) anywhere in the frame, on
   every frame, an ESTOP card included.
2. **Regions** around the cards seen last, at their position predicted from their motion
   (constant velocity from the last two sightings). A region's half-width is
   ``REGION_SIDES`` card sides plus ``SPEED_GAIN`` times the card's predicted displacement
   since it was last seen, so it grows with speed and with the time the card has been
   missing. Small cards are read at full resolution with OpenCV's classic settings (hence the
   classic detector's small-marker rate); a large card is read downscaled to about
   ``REGION_CARD_SIDE`` px.
3. **Full search** at full resolution (the ``fast`` settings) every ``interval`` seconds of
   source time (default ``FULL_SEARCH_INTERVAL``, 200 ms), and at once, in the same frame,
   when a card seen on the previous frame is missing from the coarse search and its region.

So a card that is not tracked yet is found on the first frame of the full search that follows
its appearance: within ``interval`` of source time (plus the wait for the next frame),
whatever the frame rate. That bound holds for the ESTOP card anywhere in the frame; one large
enough for the coarse search is seen on its first frame. A card missing from its region keeps
it (growing) for ``COAST`` seconds before it is dropped.

A frame at most ``COARSE_SIDE`` px on its long side (320x240 in the tests) is searched whole
on every frame: tracking then only adds regions for the cards that search missed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from robochat.errors import InputError
from robochat.vision.markers import DEFAULT_DICTIONARY, MODES, Detections, Detector, Marker, MarkerDetector, _centre

__all__ = [
    "COARSE_SIDE",
    "DETECTORS",
    "COAST",
    "FULL_SEARCH_INTERVAL",
    "REGION_CARD_SIDE",
    "REGION_SIDES",
    "SPEED_GAIN",
    "Region",
    "Track",
    "TrackingDetector",
    "make_detector",
    "region_for",
]

FULL_SEARCH_INTERVAL = 0.2
"""Seconds of source time between two full-resolution searches of the whole frame."""
COARSE_SIDE = 640
"""Long side (px) of the downscaled whole frame searched on every frame."""
REGION_SIDES = 1.5
"""A region's half-width around the predicted centre, in card sides (card, quiet zone, margin)."""
SPEED_GAIN = 1.0
"""How much of the predicted displacement the region adds on each side: 1 covers a card that
stopped or went twice as fast."""
REGION_PAD = 12.0
"""Pixels added to every region's half-width (the adaptive threshold's widest window)."""
DETECTORS: tuple[str, ...] = ("tracking", *MODES)
"""What ``watch --detector`` takes: tracking (the default), or one mode on every whole frame."""
REGION_CARD_SIDE = 64.0
"""Cards larger than about 1.5 times this side (px) are read downscaled to it in their region."""
COAST = 0.5
"""Seconds a card that is no longer seen keeps its region before it is dropped."""


@dataclass(frozen=True)
class Region:
    """A rectangle of the frame, ``x0 <= x < x1`` and ``y0 <= y < y1`` (px), read at ``scale``
    (the frame's pixels per pixel of the image the detector reads, >= 1)."""

    x0: int
    y0: int
    x1: int
    y1: int
    scale: float = 1.0

    @property
    def area(self) -> int:
        return max(0, self.x1 - self.x0) * max(0, self.y1 - self.y0)

    def overlaps(self, other: Region) -> bool:
        return self.x0 < other.x1 and other.x0 < self.x1 and self.y0 < other.y1 and other.y0 < self.y1

    def union(self, other: Region) -> Region:
        return Region(min(self.x0, other.x0), min(self.y0, other.y0), max(self.x1, other.x1),
                      max(self.y1, other.y1), min(self.scale, other.scale))  # fmt: skip


@dataclass(frozen=True)
class Track:
    """A card being followed: last seen at ``t`` (s) with centre ``centre`` (px) and ``side``
    (px), moving at ``velocity`` (px/s, from its last two sightings)."""

    id: int
    t: float
    centre: tuple[float, float]
    side: float
    velocity: tuple[float, float] = (0.0, 0.0)

    def predict(self, t: float) -> tuple[float, float]:
        """The centre expected at time ``t`` (constant velocity)."""
        dt = max(0.0, t - self.t)
        return self.centre[0] + self.velocity[0] * dt, self.centre[1] + self.velocity[1] * dt

    def speed(self) -> float:
        return math.hypot(*self.velocity)


def region_for(track: Track, t: float, size: tuple[int, int]) -> Region | None:
    """Where to look for ``track`` at time ``t`` in a frame of ``size`` (W, H); None when the
    region lies wholly outside the frame. Its half-width is ``REGION_SIDES`` sides plus
    ``SPEED_GAIN`` times the displacement predicted since the card was last seen."""
    w, h = size
    cx, cy = track.predict(t)
    moved = track.speed() * max(0.0, t - track.t)
    half = REGION_SIDES * track.side + SPEED_GAIN * moved + REGION_PAD
    x0, x1 = max(0, int(math.floor(cx - half))), min(w, int(math.ceil(cx + half)))
    y0, y1 = max(0, int(math.floor(cy - half))), min(h, int(math.ceil(cy + half)))
    if x1 - x0 < 8 or y1 - y0 < 8:
        return None
    scale = track.side / REGION_CARD_SIDE
    return Region(x0, y0, x1, y1, scale if scale >= 1.5 else 1.0)


def _merge(regions: list[Region]) -> list[Region]:
    """Overlapping regions joined into their bounding rectangles (read once, at the finer scale)."""
    out = list(regions)
    merged = True
    while merged:
        merged = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                if out[i].overlaps(out[j]):
                    out[i] = out[i].union(out.pop(j))
                    merged = True
                    break
            if merged:
                break
    return out


def _to_frame(m: Marker, sx: float, sy: float, dx: float = 0.0, dy: float = 0.0) -> Marker:
    """``m``, found in an image read at (``sx``, ``sy``) frame pixels per pixel whose origin is
    (``dx``, ``dy``) of the frame, in frame pixels. Pixel centres map as
    x_frame = (x + 0.5) * sx - 0.5 + dx; the map is affine, so the centre (the diagonals'
    intersection) maps the same way."""
    if sx == 1.0 and sy == 1.0 and dx == 0.0 and dy == 0.0:
        return m
    ox, oy = 0.5 * sx - 0.5 + dx, 0.5 * sy - 0.5 + dy
    corners = m.corners * np.array([sx, sy]) + np.array([ox, oy])
    centre = (m.centre[0] * sx + ox, m.centre[1] * sy + oy)
    side = float(np.mean(np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1)))
    return Marker(id=m.id, corners=corners, centre=centre, side=side, t=m.t)


_SUBPIX = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 10, 0.05)
"""Corner refinement: at most 10 iterations, or until a corner moves less than 0.05 px."""


def _refined(grey: np.ndarray, m: Marker, scale: float) -> Marker:
    """``m``, found in a downscaled image, with its corners refined on the full-resolution
    ``grey`` (H, W) (``cv2.cornerSubPix``, a window of about ``scale`` px, well inside one
    marker cell), so a card read coarsely is placed as precisely as at full resolution."""
    if scale <= 1.0:
        return m
    half = int(math.ceil(scale)) + 1
    if m.side / 10.0 < half:  # the window would reach the next cell's corners
        return m
    pts = np.ascontiguousarray(m.corners, dtype=np.float32).reshape(4, 1, 2)
    corners = cv2.cornerSubPix(grey, pts, (half, half), (-1, -1), _SUBPIX).reshape(4, 2).astype(float)
    if not np.all(np.isfinite(corners)) or np.abs(corners - m.corners).max() > 2.0 * scale:
        return m
    return _with_corners(m, corners)


def _with_corners(m: Marker, corners: np.ndarray) -> Marker:
    side = float(np.mean(np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1)))
    return Marker(id=m.id, corners=corners, centre=_centre(corners), side=side, t=m.t)


def _downscaled(grey: np.ndarray, scale: float) -> tuple[np.ndarray, float, float]:
    """``grey`` (H, W) resized by 1 / ``scale`` (area averaging) and the exact scales (x, y)."""
    h, w = grey.shape
    sw, sh = max(1, round(w / scale)), max(1, round(h / scale))
    small = cv2.resize(grey, (sw, sh), interpolation=cv2.INTER_AREA)
    return small, w / sw, h / sh


class TrackingDetector:
    """A :class:`~robochat.vision.markers.MarkerDetector` that tracks cards between full
    searches (see the module docstring). Frames must come in source-time order; a frame whose
    time goes back, or whose size changes, starts afresh (:meth:`reset`).

    ``interval`` is the longest time (s, source clock) between two full-resolution searches,
    ``coarse_side`` the long side (px) of the whole frame's downscaled search.
    """

    mode = "tracking"

    def __init__(
        self,
        dictionary: str = DEFAULT_DICTIONARY,
        *,
        interval: float = FULL_SEARCH_INTERVAL,
        coarse_side: int = COARSE_SIDE,
        coast: float = COAST,
    ) -> None:
        if not (math.isfinite(interval) and interval >= 0):
            raise InputError(f"the full-search interval must be a finite number of seconds >= 0, not {interval}")
        if coarse_side < 64:
            raise InputError(f"the coarse search's long side must be at least 64 px, not {coarse_side}")
        self.dictionary = dictionary
        self.interval = float(interval)
        self.coarse_side = int(coarse_side)
        self.coast = float(coast)
        self._full = MarkerDetector(dictionary, mode="fast")
        self._fine = MarkerDetector(dictionary, mode="classic")
        self.tracks: dict[int, Track] = {}
        self.full_searches = 0
        self.frames = 0
        self._t_full = -math.inf
        self._t = -math.inf
        self._prev = -math.inf  # the previous frame's time
        self._size: tuple[int, int] | None = None

    def reset(self) -> None:
        """Forget every track; the next frame is searched in full."""
        self.tracks.clear()
        self._t_full = -math.inf
        self._t = -math.inf
        self._prev = -math.inf
        self._size = None

    def detect(self, image: np.ndarray, t: float = 0.0) -> Detections:
        """Markers in ``image`` (H, W) grey or (H, W, 3) BGR uint8 at source time ``t`` (s)."""
        img = np.asarray(image)
        grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img
        if grey.ndim != 2 or grey.size == 0:
            return Detections(t=float(t), markers=())
        t = float(t)
        size = (int(grey.shape[1]), int(grey.shape[0]))
        if size != self._size or t < self._t:
            self.reset()
            self._size = size
        self._t = t
        self.frames += 1
        found: dict[int, tuple[int, Marker]] = {}  # id -> (rank: 0 full, 1 region, 2 coarse; marker)

        def keep(m: Marker, rank: int) -> None:
            old = found.get(m.id)
            if old is None or (rank, -m.side) < (old[0], -old[1].side):
                found[m.id] = (rank, m)

        long_side = max(size)
        due = t - self._t_full >= self.interval - 1e-9
        if long_side <= self.coarse_side or due:
            self._search_full(grey, t, keep)
        else:
            small, sx, sy = _downscaled(grey, long_side / self.coarse_side)
            for m in self._full.detect(small, t).markers:
                keep(_refined(grey, _to_frame(m, sx, sy), sx), 2)
        regions = [r for tr in self.tracks.values() if tr.id not in found
                   for r in [region_for(tr, t, size)] if r is not None]  # fmt: skip
        for r in _merge(regions):
            crop = grey[r.y0 : r.y1, r.x0 : r.x1]
            sx = sy = 1.0
            if r.scale > 1.0:
                crop, sx, sy = _downscaled(crop, r.scale)
            for m in self._fine.detect(crop, t).markers:
                keep(_refined(grey, _to_frame(m, sx, sy, r.x0, r.y0), sx), 1)
        # A card seen on the previous frame and missing now: search the whole frame at once.
        if self._t_full < t and any(tr.t == self._prev and tr.id not in found for tr in self.tracks.values()):
            self._search_full(grey, t, keep)
        self._update(t, found)
        return Detections(t=t, markers=tuple(found[k][1] for k in sorted(found)))

    # -- stages --------------------------------------------------------------------------------
    def _search_full(self, grey: np.ndarray, t: float, keep: Callable[[Marker, int], None]) -> None:
        self._t_full = t
        self.full_searches += 1
        for m in self._full.detect(grey, t).markers:
            keep(m, 0)

    def _update(self, t: float, found: dict[int, tuple[int, Marker]]) -> None:
        for marker_id, (_, m) in found.items():
            old = self.tracks.get(marker_id)
            v = (0.0, 0.0)
            if old is not None and t > old.t:
                dt = t - old.t
                v = ((m.centre[0] - old.centre[0]) / dt, (m.centre[1] - old.centre[1]) / dt)
            self.tracks[marker_id] = Track(marker_id, t, m.centre, m.side, v)
        for marker_id in [k for k, tr in self.tracks.items() if t - tr.t > self.coast]:
            del self.tracks[marker_id]
        self._prev = t


def make_detector(dictionary: str = DEFAULT_DICTIONARY, mode: str = "tracking") -> Detector:
    """The detector ``watch --detector MODE`` runs: a :class:`TrackingDetector` for
    ``"tracking"``, else a :class:`~robochat.vision.markers.MarkerDetector` of that mode."""
    if mode == "tracking":
        return TrackingDetector(dictionary)
    if mode not in MODES:
        raise InputError(f"unknown detector {mode!r}; expected one of {', '.join(DETECTORS)}")
    return MarkerDetector(dictionary, mode=mode)  # type: ignore[arg-type]
