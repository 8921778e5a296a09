"""Frames into the token stream: the vision front end's inputs, gestures recognised once each.

:class:`Frames` is the frame loop of a dive. Per frame it asks the vision front end
(:class:`~robochat.vision.frontend.FrontEnd`) what the frame releases -- counted cards and
captured gestures' observations, in source-time order -- and hands them to the
:class:`~robochat.live.stream.TokenStream` in that order. Vision recognises nothing and never
calls the live layer: the live layer owns recognition, the grammar-aware choice and the
vocabulary, and runs the recogniser once per observation, on a worker thread
(:class:`RecognitionWorker`), so a slow recognition never stalls the frames. An input that
comes after a gesture still being recognised waits for it; the ESTOP card waits only for the
recognitions in flight (milliseconds), then stops the robot at its frame's time.

That keeps a session deterministic: the same video gives the same tokens, programs and robot
trace, however fast this machine is.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Generic, TypeVar

import numpy as np

from robochat.gestures.observation import Observation
from robochat.gestures.result import Recognition, Refusal, Verdict
from robochat.live.stream import TokenStream
from robochat.vision.capture import CapturedGesture
from robochat.vision.frontend import FrameInfo, FrontEnd, Released
from robochat.vision.markers import Detections

__all__ = ["Frames", "Recognize", "RecognitionWorker"]

R = TypeVar("R")

#: What recognises a finished gesture's observation (falsy: no gesture), e.g.
#: ``Recognizer(db).recognize`` or :meth:`robochat.live.choice.GrammarChoice.recognize`.
Recognize = Callable[[Observation], Recognition]


class RecognitionWorker(Generic[R]):
    """Runs ``recognize`` on one worker thread; :meth:`submit` returns a future at once.

    One thread is enough (gestures end seconds apart) and keeps results in submission order.
    Use as a context manager or call :meth:`close`.
    """

    def __init__(self, recognize: Callable[[Observation], R]) -> None:
        self._recognize = recognize
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="robochat-recognize")

    def submit(self, obs: Observation) -> Future[R]:
        return self._pool.submit(self._recognize, obs)

    def close(self) -> None:
        self._pool.shutdown(wait=True)

    def __enter__(self) -> RecognitionWorker[R]:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True, eq=False)
class _Waiting:
    """An input released by vision, waiting for the gestures before it to be recognised."""

    t: float
    what: Released
    recognition: Future[Recognition] | None = None


class Frames:
    """The frame loop: ``front``'s inputs, gestures recognised by ``recognize``, into ``stream``.

    ``threaded=False`` recognises on the calling thread (the same inputs, in the same order).
    """

    def __init__(self, front: FrontEnd, stream: TokenStream, recognize: Recognize, *, threaded: bool = True) -> None:
        self.front = front
        self.stream = stream
        self._recognize = recognize
        self._worker: RecognitionWorker[Recognition] | None = RecognitionWorker(recognize) if threaded else None
        self._waiting: deque[_Waiting] = deque()

    @property
    def t(self) -> float:
        """The source time of the last frame."""
        return self.front.t

    def frame(self, image: np.ndarray, t: float) -> FrameInfo:
        """One frame taken at source time ``t`` (s): what it showed, the pending program's tokens."""
        return self._take(self.front.process(image, t))

    def detections(self, det: Detections) -> FrameInfo:
        """One frame's markers (what :meth:`frame` does after detection)."""
        return self._take(self.front.process_detections(det))

    def drain(self) -> None:
        """The source ended: every input still waiting is handed over (its gesture recognised)."""
        for what in self.front.drain():
            self._wait_for(what)
        self._hand_over(self.front.t, wait=True)
        if self._worker is not None:
            self._worker.close()
            self._worker = None

    def close(self) -> None:
        """:meth:`drain`, then let the robot complete what it was given."""
        self.drain()
        self.stream.finish(self.front.t)

    # -- in source-time order ------------------------------------------------------------------
    def _take(self, info: FrameInfo) -> FrameInfo:
        urgent = None
        for what in info.released:
            if isinstance(what, CapturedGesture) or not what.immediate:
                self._wait_for(what)
            else:
                urgent = what
        if urgent is not None:  # the ESTOP: after everything before it, at once
            self._hand_over(info.frontier, wait=True)
            self.stream.card(urgent.t, urgent.token, urgent.marker, urgent.since)
        else:
            self._hand_over(info.frontier, wait=False)
        return replace(info, pending=self.stream.pending)

    def _wait_for(self, what: Released) -> None:
        if isinstance(what, CapturedGesture):
            self._waiting.append(_Waiting(what.t_end, what, self._submit(what.observation)))
        else:
            self._waiting.append(_Waiting(what.t, what))

    def _submit(self, obs: Observation) -> Future[Recognition]:
        if self._worker is not None:
            return self._worker.submit(obs)
        fut: Future[Recognition] = Future()
        try:
            fut.set_result(self._recognize(obs))
        except Exception as exc:  # noqa: BLE001 - delivered as a rejection, as on the worker thread
            fut.set_exception(exc)
        return fut

    def _hand_over(self, frontier: float, *, wait: bool) -> None:
        """Hand the stream every waiting input whose gestures before it are recognised (``wait``:
        all of them), then move it on to where nothing can overtake any more."""
        while self._waiting:
            head = self._waiting[0]
            if head.recognition is not None and not head.recognition.done() and not wait:
                frontier = head.t
                break
            self._waiting.popleft()
            self._deliver(head)
        self.stream.advance(frontier if not self._waiting else min(frontier, self._waiting[0].t))

    def _deliver(self, item: _Waiting) -> None:
        what = item.what
        if not isinstance(what, CapturedGesture):
            self.stream.card(what.t, what.token, what.marker, what.since)
            return
        assert item.recognition is not None
        try:
            rec = item.recognition.result()
        except Exception as exc:  # noqa: BLE001 - a recognizer crash must not end the dive
            # Unsure, not "no gesture": the diver drew something, and it must not silently vanish.
            rec = Recognition(
                gesture=None, reason=f"the recognizer failed: {exc}", verdict=Verdict.UNSURE, refusal=Refusal.NO_MATCH
            )
        self.stream.gesture(what.t_end, what.t_start, what.observation, rec)
