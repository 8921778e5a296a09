"""The frame loop: markers -> cards and gestures -> one time-ordered token stream.

Per frame, :class:`FrontEnd` detects the markers, counts token cards (:mod:`.cards`), follows
the gesture cards (:mod:`.capture`) and hands finished gestures to the recognizer on a
worker thread, so a slow recognition never stalls the frames. Cards and gestures are then
merged back in source-time order before they reach the token sink (a :class:`TokenSink`, in a
dive the live layer's :class:`~robochat.live.stream.TokenStream`): a card
counted while a gesture is being captured or recognised waits, if the gesture came first.
That makes a session deterministic: the same video gives the same tokens, programs and robot
trace, however fast this machine is.

ESTOP bypasses the queue's patience: on its first frame, the front end drops any open
capture, waits for the recognitions in flight (milliseconds), releases everything before it
and stops the robot at the ESTOP frame's time.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from robochat.gestures.observation import Observation
from robochat.gestures.recognizer import Recognition
from robochat.gestures.result import Refusal, Verdict
from robochat.vision.capture import CapturedGesture, GestureCapture, RecognitionWorker
from robochat.vision.cards import CardDebouncer, CountedCard
from robochat.vision.deck import Deck
from robochat.vision.markers import Detections, Detector, MarkerDetector

__all__ = ["FrameInfo", "FrontEnd", "Recognize", "TokenSink", "TokensFor"]

# The recognition seam: what the frame loop runs on a finished gesture, and how a result becomes
# tokens; e.g. ``Recognizer(db).recognize`` and ``default_vocabulary().tokens_for``.
Recognize = Callable[[Observation], Recognition]
TokensFor = Callable[[Recognition], Sequence[str]]


class TokenSink(Protocol):
    """What the front end hands its time-ordered inputs to (the live layer's token stream)."""

    @property
    def pending(self) -> tuple[str, ...]:
        """The tokens of the unfinished program (shown on the annotated video)."""
        ...

    def card(self, t: float, token: str, marker: int = -1, since: float | None = None) -> None: ...

    def gesture(
        self, t: float, t_start: float, observation: Observation, recognition: Recognition, tokens: Sequence[str]
    ) -> None: ...

    def advance(self, t: float) -> None: ...

    def finish(self, t: float) -> None: ...


@dataclass(frozen=True, eq=False)
class FrameInfo:
    """What one frame showed (for the annotated video and progress display)."""

    t: float
    detections: Detections
    capturing: bool
    counted: tuple[CountedCard, ...] = ()
    pending: tuple[str, ...] = ()


@dataclass(order=True)
class _Item:
    t: float
    seq: int
    kind: str = field(compare=False)
    card: CountedCard | None = field(default=None, compare=False)
    gesture: CapturedGesture | None = field(default=None, compare=False)
    future: Future[Recognition] | None = field(default=None, compare=False)


class FrontEnd:
    """Turns frames into tokens for ``stream`` (see the module docstring).

    ``recognize`` maps an :class:`Observation` to a :class:`Recognition` (falsy: no gesture)
    and ``tokens_for`` a recognition to its tokens; e.g. ``Recognizer(db).recognize`` and
    ``default_vocabulary().tokens_for``. ``frame_interval`` is the source's (s).
    """

    def __init__(
        self,
        deck: Deck,
        stream: TokenSink,
        recognize: Recognize,
        tokens_for: TokensFor,
        *,
        detector: Detector | None = None,
        frame_interval: float | None = None,
        hold: float = 0.3,
        release: float = 0.25,
        timeout: float = 0.5,
        threaded: bool = True,
    ) -> None:
        self.deck = deck
        self.stream = stream
        self.detector: Detector = detector or MarkerDetector(deck.dictionary)
        self.cards = CardDebouncer(deck.cards, hold=hold, release=release, frame_interval=frame_interval)
        self.capture = GestureCapture(deck.origin, deck.free, timeout=timeout)
        self._recognize = recognize
        self._tokens_for = tokens_for
        self._worker: RecognitionWorker[Recognition] | None = RecognitionWorker(recognize) if threaded else None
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
            self._push_gesture(closed)
        for c in counted:
            if not c.immediate:
                heapq.heappush(self._heap, _Item(c.t, next(self._seq), "card", card=c))
        if urgent:
            self.capture.abort()
            self._release(t, wait=True)
            c = urgent[0]
            self.stream.card(c.t, c.token, c.marker, c.since)
        else:
            self._release(t, wait=False)
        return FrameInfo(
            t=t, detections=det, capturing=self.capture.active, counted=tuple(counted),
            pending=self.stream.pending,
        )  # fmt: skip

    def drain(self) -> None:
        """The source ended: close the open capture and hand over every input still waiting."""
        closed = self.capture.finish()
        if closed is not None:
            self._push_gesture(closed)
        self._release(self.t, wait=True)
        if self._worker is not None:
            self._worker.close()
            self._worker = None

    def close(self) -> None:
        """:meth:`drain`, then let the robot complete what it was given."""
        self.drain()
        self.stream.finish(self.t)

    # -- merging -------------------------------------------------------------------------------
    def _push_gesture(self, g: CapturedGesture) -> None:
        fut: Future[Recognition]
        if self._worker is not None:
            fut = self._worker.submit(g.observation)
        else:
            fut = Future()
            try:
                fut.set_result(self._recognize(g.observation))
            except Exception as exc:  # noqa: BLE001 - delivered as a rejection, as on the worker thread
                fut.set_exception(exc)
        heapq.heappush(self._heap, _Item(g.t_end, next(self._seq), "gesture", gesture=g, future=fut))

    def _release(self, t: float, *, wait: bool) -> None:
        """Hand over, in time order, every input that nothing earlier can still overtake."""
        start = self.capture.started
        frontier = t if start is None else min(t, start)
        while self._heap and self._heap[0].t <= frontier:
            item = self._heap[0]
            if item.future is not None and not item.future.done():
                if not wait:
                    frontier = item.t
                    break
            heapq.heappop(self._heap)
            self._deliver(item)
        self.stream.advance(frontier if not self._heap else min(frontier, self._heap[0].t))

    def _deliver(self, item: _Item) -> None:
        if item.kind == "card" and item.card is not None:
            c = item.card
            self.stream.card(c.t, c.token, c.marker, c.since)
            return
        g = item.gesture
        assert g is not None and item.future is not None
        try:
            rec = item.future.result()
        except Exception as exc:  # noqa: BLE001 - a recognizer crash must not end the dive
            # Unsure, not "no gesture": the diver drew something, and it must not silently vanish.
            rec = Recognition(
                gesture=None, reason=f"the recognizer failed: {exc}", verdict=Verdict.UNSURE, refusal=Refusal.NO_MATCH
            )
        tokens = tuple(self._tokens_for(rec)) if rec else ()
        self.stream.gesture(g.t_end, g.t_start, g.observation, rec, tokens)
