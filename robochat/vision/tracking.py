"""Marker tracking between full searches: real time at 1080p with the classic detector's rate.

:class:`TrackingDetector` has the :class:`~robochat.vision.markers.MarkerDetector` interface
(``detect(image, t) -> Detections``), so the frame loop does not change. Per frame it reads
three stages, each cheaper than searching the whole frame at full resolution:

1. **Coarse search** of the whole frame downscaled to ``COARSE_SIDE`` px on its long side (a
   1920x1080 frame is read at 640x360, sampled, not averaged: the colour frame is downscaled
   before it is converted to grey): it finds every card whose side is at least about
   ``COARSE_SIDE`` / 20 px in the small image (about 100 px at 1080p) anywhere in the frame,
   on every frame, an ESTOP card included. The squares it saw but could not read (a card too
   small or too blurred at that scale) become regions of stage 2 in the same frame, at most
   ``CANDIDATES`` of them: so a card of about 32 px or more at 1080p (measured: the squares
   then include every card the classic detector reads) is read at full resolution on the
   first frame it shows.
2. **Regions** around the cards seen last, at their position predicted from their motion
   (constant velocity from the last two sightings). A region's half-width is
   ``REGION_SIDES`` card sides plus ``SPEED_GAIN`` times the card's predicted displacement
   since it was last seen, so it grows with speed and with the time the card has been
   missing. Small cards are read at full resolution with OpenCV's classic settings (hence the
   classic detector's small-marker rate); a large card is read downscaled to about
   ``REGION_CARD_SIDE`` px. Only the regions are converted to grey.
3. **Full search** at full resolution (the ``fast`` settings) every ``interval`` seconds of
   source time (default ``FULL_SEARCH_INTERVAL``, 300 ms), and at once, in the same frame,
   when a card seen on the previous frame is missing from the coarse search and its region.

So a card that is not tracked yet is found on the first frame of the full search that follows
its appearance: within ``interval`` of source time (plus the wait for the next frame),
whatever the frame rate. That bound holds for the ESTOP card anywhere in the frame; one large
enough for the coarse search, or for its candidates, is seen on its first frame. A card
missing from its region keeps it (growing) for ``COAST`` seconds before it is dropped, or
until the region would cover more than ``REGION_SHARE`` of the frame.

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
    "CANDIDATES",
    "COARSE_SIDE",
    "DETECTORS",
    "COAST",
    "FULL_SEARCH_INTERVAL",
    "REGION_CARD_SIDE",
    "REGION_SHARE",
    "REGION_SIDES",
    "SPEED_GAIN",
    "Region",
    "Track",
    "TrackingDetector",
    "make_detector",
    "region_for",
]

FULL_SEARCH_INTERVAL = 0.3
"""Seconds of source time between two full-resolution searches of the whole frame: the bound
on how late a card too small for the coarse search's squares (under about 32 px at 1080p)
is first seen. A full search costs several frames' worth of the other stages at 1080p."""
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
COAST = 1.5
"""Seconds a card that is no longer seen keeps its region before it is dropped (a card at the
limit of detection, blurred or far, is read only now and then: its region keeps looking)."""
REGION_SHARE = 0.25
"""A lost card whose region would cover more of the frame than this is left to the searches."""
CANDIDATES = 6
"""At most this many of the coarse search's unread squares are read at full resolution."""
_MIN_CANDIDATE = 4.0  # coarse px: a smaller square is noise, and no card the classic detector reads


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


class _Pixels:
    """One frame, (H, W) grey or (H, W, 3) BGR, converted to grey only where it is read: the
    whole frame for a full search, else the coarse image and the regions."""

    def __init__(self, image: np.ndarray) -> None:
        self.image = image
        self._grey = image if image.ndim == 2 else None
        self.size = (int(image.shape[1]), int(image.shape[0]))

    def grey(self) -> np.ndarray:
        if self._grey is None:
            self._grey = cv2.cvtColor(self.image, cv2.COLOR_BGR2GRAY)
        return self._grey

    def crop(self, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
        """The grey crop ``[y0:y1, x0:x1]`` (clipped to the frame)."""
        x0, y0 = max(0, x0), max(0, y0)
        if self._grey is not None:
            return self._grey[y0:y1, x0:x1]
        return cv2.cvtColor(self.image[y0:y1, x0:x1], cv2.COLOR_BGR2GRAY)

    def coarse(self, scale: float) -> tuple[np.ndarray, float, float]:
        """The frame downscaled by 1 / ``scale`` (bilinear: at a whole factor, a sample of the
        pixels; colour is downscaled before it is converted), grey, and the exact scales."""
        w, h = self.size
        sw, sh = max(1, round(w / scale)), max(1, round(h / scale))
        # At an odd whole factor (3 at 1080p) bilinear samples one pixel of each block: the
        # nearest-exact resize gives the same image at half the cost.
        k = w / sw
        odd = k == h / sh and k == int(k) and int(k) % 2 == 1
        small = cv2.resize(self.image, (sw, sh), interpolation=cv2.INTER_NEAREST_EXACT if odd else cv2.INTER_LINEAR)
        return (cv2.cvtColor(small, cv2.COLOR_BGR2GRAY) if small.ndim == 3 else small), w / sw, h / sh


def _refined(px: _Pixels, m: Marker, scale: float) -> Marker:
    """``m``, found in a downscaled image, with its corners refined at full resolution
    (``cv2.cornerSubPix`` on the grey around them, a window of about ``scale`` px, well inside
    one marker cell), so a card read coarsely is placed as precisely as at full resolution."""
    if scale <= 1.0:
        return m
    half = int(math.ceil(scale)) + 1
    if m.side / 10.0 < half:  # the window would reach the next cell's corners
        return m
    margin = 2 * half + 2  # the crop holds every corner's window: the same pixels as the whole frame
    lo = np.floor(m.corners.min(axis=0)).astype(int) - margin
    hi = np.ceil(m.corners.max(axis=0)).astype(int) + margin
    x0, y0 = max(0, int(lo[0])), max(0, int(lo[1]))
    grey = px.crop(x0, y0, int(hi[0]), int(hi[1]))
    pts = np.ascontiguousarray(m.corners - (x0, y0), dtype=np.float32).reshape(4, 1, 2)
    out = cv2.cornerSubPix(grey, pts, (half, half), (-1, -1), _SUBPIX).reshape(4, 2).astype(float) + (x0, y0)
    if not np.all(np.isfinite(out)) or np.abs(out - m.corners).max() > 2.0 * scale:
        return m
    return _with_corners(m, out)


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
    ``coarse_side`` the long side (px) of the whole frame's downscaled search, ``candidates``
    how many of its unread squares are read at full resolution (0: none).
    """

    mode = "tracking"

    def __init__(
        self,
        dictionary: str = DEFAULT_DICTIONARY,
        *,
        interval: float = FULL_SEARCH_INTERVAL,
        coarse_side: int = COARSE_SIDE,
        coast: float = COAST,
        candidates: int = CANDIDATES,
    ) -> None:
        if not (math.isfinite(interval) and interval >= 0):
            raise InputError(f"the full-search interval must be a finite number of seconds >= 0, not {interval}")
        if coarse_side < 64:
            raise InputError(f"the coarse search's long side must be at least 64 px, not {coarse_side}")
        self.dictionary = dictionary
        self.interval = float(interval)
        self.coarse_side = int(coarse_side)
        self.coast = float(coast)
        self.candidates = int(candidates)
        self._full = MarkerDetector(dictionary, mode="fast")
        # The coarse image's cards are 24 px and more: the 3 px window finds none of them.
        self._coarse = MarkerDetector(dictionary, mode="fast", windows=(13, 13))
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
        if img.size == 0 or not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)):
            return Detections(t=float(t), markers=())
        px = _Pixels(img)
        t = float(t)
        size = px.size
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
        unread: list[Track] = []
        if long_side <= self.coarse_side or due:
            self._search_full(px, t, keep)
        else:
            small, sx, sy = px.coarse(long_side / self.coarse_side)
            dets, squares = self._coarse.detect_candidates(small, t)
            for m in dets.markers:
                keep(_refined(px, _to_frame(m, sx, sy), sx), 2)
            unread = self._candidates(squares, sx, sy, t, [m for _, m in found.values()])[: self.candidates]
        lost = [tr for tr in self.tracks.values() if tr.id not in found]
        regions = [r for tr in (*lost, *unread) for r in [region_for(tr, t, size)]
                   if r is not None and r.area <= REGION_SHARE * size[0] * size[1]]  # fmt: skip
        for r in _merge(regions):
            crop = px.crop(r.x0, r.y0, r.x1, r.y1)
            sx = sy = 1.0
            if r.scale > 1.0:
                crop, sx, sy = _downscaled(crop, r.scale)
            for m in self._fine.detect(crop, t).markers:
                keep(_refined(px, _to_frame(m, sx, sy, r.x0, r.y0), sx), 1)
        # A card seen on the previous frame and missing now: search the whole frame at once.
        if self._t_full < t and any(tr.t == self._prev and tr.id not in found for tr in self.tracks.values()):
            self._search_full(px, t, keep)
        self._update(t, found)
        return Detections(t=t, markers=tuple(found[k][1] for k in sorted(found)))

    # -- stages --------------------------------------------------------------------------------
    def _search_full(self, px: _Pixels, t: float, keep: Callable[[Marker, int], None]) -> None:
        self._t_full = t
        self.full_searches += 1
        for m in self._full.detect(px.grey(), t).markers:
            keep(m, 0)

    @staticmethod
    def _candidates(squares: tuple[np.ndarray, ...], sx: float, sy: float, t: float, seen: list[Marker]) -> list[Track]:
        """The coarse search's unread squares (coarse px) as still, untracked cards in frame px:
        the largest ``CANDIDATES`` of them that are not the outline of a card already read."""
        out: list[tuple[float, Track]] = []
        for q in squares:
            side_c = float(np.mean(np.linalg.norm(q - np.roll(q, -1, axis=0), axis=1)))
            if side_c < _MIN_CANDIDATE:
                continue
            cx, cy = _centre(q)
            centre = ((cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5)
            side = side_c * sx
            if any(math.dist(centre, m.centre) < 0.75 * max(m.side, side) for m in seen):
                continue
            out.append((side, Track(-1 - len(out), t, centre, side)))
        out.sort(key=lambda st: -st[0])
        return [tr for _, tr in out[:CANDIDATES]]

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
