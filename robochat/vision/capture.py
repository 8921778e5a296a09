"""Gesture capture (paper IV-G): record the two gesture cards while both are in view.

Capture starts on the first frame where both the origin and the free card are visible, and
ends when fewer than two have been seen for longer than ``timeout`` (default 0.5 s). The
observation holds every sighting of either card from the start to the last frame that showed
both (what comes after is the diver lowering the cards), with each card's median apparent
side length in :attr:`Observation.side`, so gesture size can be read in card units.

The capture hands over the observation; recognising it is the live layer's
(:mod:`robochat.live.frames`, on a worker thread, so the frame loop never waits for it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robochat.gestures.observation import Observation
from robochat.vision.markers import Detections

__all__ = ["CapturedGesture", "GestureCapture"]


@dataclass(frozen=True, eq=False)
class CapturedGesture:
    """One captured gesture: both cards in view from ``t_start`` to ``t_end`` (source s)."""

    t_start: float
    t_end: float
    observation: Observation
    frames: int


class GestureCapture:
    """Follows the gesture cards frame by frame; :meth:`update` returns a finished capture."""

    def __init__(self, origin: int, free: int, *, timeout: float = 0.5) -> None:
        self.origin = int(origin)
        self.free = int(free)
        self.timeout = float(timeout)
        self._rows: list[tuple[float, int, float, float]] = []
        self._sides: dict[int, list[float]] = {}
        self._start: float | None = None
        self._last_both = 0.0
        self._frames = 0

    @property
    def active(self) -> bool:
        return self._start is not None

    @property
    def started(self) -> float | None:
        """Source time the open capture started, None when idle."""
        return self._start

    def update(self, det: Detections) -> CapturedGesture | None:
        """Feed one frame; returns the capture that this frame closed, if any."""
        o, f = det.get(self.origin), det.get(self.free)
        both = o is not None and f is not None
        if self._start is None:
            if not both:
                return None
            self._start = det.t
        if both:
            self._last_both = det.t
            self._frames += 1
        elif det.t - self._last_both > self.timeout:
            return self._close()
        for m in (o, f):
            if m is not None:
                self._rows.append((m.t, m.id, m.centre[0], m.centre[1]))
                self._sides.setdefault(m.id, []).append(m.side)
        return None

    def finish(self) -> CapturedGesture | None:
        """The source ended: close an open capture (None when idle)."""
        return self._close() if self._start is not None else None

    def abort(self) -> None:
        """Drop an open capture (an e-stop: the diver is not drawing)."""
        self._reset()

    def _close(self) -> CapturedGesture:
        start, end = float(self._start or 0.0), self._last_both
        rows = [r for r in self._rows if r[0] <= end]
        pts = np.array(rows, dtype=float).reshape(-1, 4)
        side = {m: float(np.median(v)) for m, v in self._sides.items() if v}
        obs = Observation(points=pts, side=side)
        out = CapturedGesture(t_start=start, t_end=end, observation=obs, frames=self._frames)
        self._reset()
        return out

    def _reset(self) -> None:
        self._rows, self._sides, self._start, self._frames = [], {}, None, 0
