"""The frame loop's vision half: markers -> counted cards and captured gestures, in source-time order.

Per frame, :class:`FrontEnd` detects the markers, counts token cards (:mod:`.cards`) and follows
the gesture cards (:mod:`.capture`). It recognises nothing: what a frame releases
(:attr:`FrameInfo.released`) is cards (:class:`~.cards.CountedCard`) and finished gestures'
observations (:class:`~.capture.CapturedGesture`), in source-time order, and the live layer
(:class:`robochat.live.frames.Frames`) recognises the gestures and feeds the token stream. A
card counted while a gesture is being captured waits, if the gesture came first: the capture's
observation is released first. That makes a session deterministic: the same video gives the
same inputs, in the same order, however fast this machine is.

ESTOP bypasses the patience: on its first frame, the front end drops any open capture and
releases everything it holds, then the ESTOP card (``immediate``), last.
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass, field

import numpy as np

from robochat.vision.capture import CapturedGesture, GestureCapture
from robochat.vision.cards import CardDebouncer, CountedCard
from robochat.vision.deck import Deck
from robochat.vision.markers import Detections, Detector, MarkerDetector

__all__ = ["FrameInfo", "FrontEnd", "Released"]

#: What a frame releases: a counted card, or a captured gesture (its observation and times).
Released = CountedCard | CapturedGesture


@dataclass(frozen=True, eq=False)
class FrameInfo:
    """What one frame showed (for the annotated video and progress display) and released.

    ``released``: the inputs this frame hands over, in source-time order (an ``immediate`` card,
    the ESTOP, last); ``frontier``: every input before this source time is released (an input
    after it may still be overtaken by an open capture's gesture). ``pending`` is for whoever
    draws the frame: the tokens of the unfinished program (the live layer fills it in).
    """

    t: float
    detections: Detections
    capturing: bool
    counted: tuple[CountedCard, ...] = ()
    pending: tuple[str, ...] = ()
    released: tuple[Released, ...] = ()
    frontier: float = 0.0


@dataclass(order=True)
class _Item:
    t: float
    seq: int
    what: Released = field(compare=False)


class FrontEnd:
    """Turns frames into time-ordered cards and captured gestures (see the module docstring).

    ``frame_interval`` is the source's (s); ``hold`` and ``release`` the card debouncer's,
    ``timeout`` the gesture capture's (s).
    """

    def __init__(
        self,
        deck: Deck,
        *,
        detector: Detector | None = None,
        frame_interval: float | None = None,
        hold: float = 0.3,
        release: float = 0.25,
        timeout: float = 0.5,
    ) -> None:
        self.deck = deck
        self.detector: Detector = detector or MarkerDetector(deck.dictionary)
        self.cards = CardDebouncer(deck.cards, hold=hold, release=release, frame_interval=frame_interval)
        self.capture = GestureCapture(deck.origin, deck.free, timeout=timeout)
        self._heap: list[_Item] = []
        self._seq = itertools.count()
        self.t = 0.0
        self.frames = 0

    # -- per frame -----------------------------------------------------------------------------
    def process(self, image: np.ndarray, t: float) -> FrameInfo:
        """Handle one frame taken at source time ``t`` (s)."""
        return self.process_detections(self.detector.detect(image, t))

    def process_detections(self, det: Detections) -> FrameInfo:
        """Handle one frame's markers (what :meth:`process` does after detection)."""
        t = det.t
        self.t = t
        self.frames += 1
        counted = self.cards.update(t, det.ids)
        urgent = [c for c in counted if c.immediate]
        closed = self.capture.update(det)
        if closed is not None:
            self._push(closed.t_end, closed)
        for c in counted:
            if not c.immediate:
                self._push(c.t, c)
        if urgent:
            self.capture.abort()
            released = (*self._release(t), urgent[0])
        else:
            released = self._release(t)
        return FrameInfo(
            t=t, detections=det, capturing=self.capture.active, counted=tuple(counted),
            released=released, frontier=self._frontier(t),
        )  # fmt: skip

    def drain(self) -> tuple[Released, ...]:
        """The source ended: close the open capture and release every input still waiting."""
        closed = self.capture.finish()
        if closed is not None:
            self._push(closed.t_end, closed)
        return self._release(self.t)

    # -- ordering ------------------------------------------------------------------------------
    def _push(self, t: float, what: Released) -> None:
        heapq.heappush(self._heap, _Item(t, next(self._seq), what))

    def _frontier(self, t: float) -> float:
        """Nothing before this source time can still be overtaken (by an open capture's gesture)."""
        start = self.capture.started
        return t if start is None else min(t, start)

    def _release(self, t: float) -> tuple[Released, ...]:
        """Every input that nothing earlier can still overtake, in time order."""
        frontier = self._frontier(t)
        out: list[Released] = []
        while self._heap and self._heap[0].t <= frontier:
            out.append(heapq.heappop(self._heap).what)
        return tuple(out)
