"""The vehicle's motion answers (issue 21, optional): a yaw wiggle for "no", a heave bob for "yes".

The live layer offers an :class:`~robochat.interpreter.AnswerEvent` only while the robot is
idle and the answer stays inside the envelope (``watch``/``replay --motion-answers``; off by
default). :class:`Motion` makes it with the pilot input RoboChat streams anyway
(MANUAL_CONTROL, ref "Moving"): a few tenths of a second of yaw stick one way and the other
(the heading comes back), or of heave stick down and up (in ALT_HOLD the vehicle then holds the
depth it is at, about where it began).

Never in the way of an action or the e-stop, and never a reason to move:

* :meth:`Motion.answer` only queues (one waits; a newer one replaces it), for a thread of its own.
* The worker sends each step of the pattern under a lock and only while ``may_move()`` holds:
  the backend says so only while the vehicle is armed by RoboChat, no stop is latched and no
  pilot has taken over. RoboChat never arms to answer: before the first program, nothing moves.
* :meth:`Motion.block` (an action beginning, ``stop()``) cuts the pattern at once and waits at
  most for the one stick message being written: after it returns, the worker sends nothing
  until the next answer, so the action's sticks (or the stop's neutral) are the last word.
"""

from __future__ import annotations

import collections
import logging
import threading
from collections.abc import Callable

from robochat.interpreter.signals import MotionAnswer

__all__ = ["NEUTRAL_Z", "PATTERNS", "Motion"]

_log = logging.getLogger(__name__)

#: The heave stick's neutral (MANUAL_CONTROL.z is 0..1000, ref "Moving").
NEUTRAL_Z = 500
#: Each answer: steps of (yaw stick r, heave stick z, seconds), then neutral. Small sticks,
#: symmetric, so the vehicle ends about where it began (the bob goes down first: it never
#: breaks the surface, and the live layer checks the envelope's maximum depth).
PATTERNS: dict[MotionAnswer, tuple[tuple[int, int, float], ...]] = {
    MotionAnswer.NO: ((300, NEUTRAL_Z, 0.35), (-300, NEUTRAL_Z, 0.7), (300, NEUTRAL_Z, 0.35)),
    MotionAnswer.YES: ((0, 300, 0.5), (0, 700, 0.5)),
}


class Motion:
    """Makes motion answers: ``sticks(r, z)`` sets the streamed yaw and heave sticks (x, y
    neutral); ``may_move()`` whether the vehicle may move now (module docstring)."""

    def __init__(self, sticks: Callable[[int, int], None], may_move: Callable[[], bool]) -> None:
        self._sticks = sticks
        self._may_move = may_move
        self._lock = threading.Lock()  # held only while one step's sticks are written
        self._cond = threading.Condition()
        self._queue: collections.deque[MotionAnswer] = collections.deque(maxlen=1)
        self._cut = threading.Event()
        self._blocked = True  # until the first answer: an idle robot, told so by the live layer
        self._closed = False
        self.made: list[MotionAnswer] = []  # the answers begun (tests, the log)
        self._thread = threading.Thread(target=self._run, name="robochat-motion", daemon=True)
        self._thread.start()

    def answer(self, answer: MotionAnswer) -> None:
        """Queue ``answer`` (returns at once): the robot is idle now, say the live layer."""
        with self._cond:
            if self._closed:
                return
            with self._lock:
                self._blocked = False
            self._cut.clear()
            self._queue.append(answer)
            self._cond.notify()

    def block(self) -> None:
        """An action or a stop: no more motion sticks from here on (module docstring)."""
        self._cut.set()
        with self._lock:
            self._blocked = True
        with self._cond:
            self._queue.clear()

    def close(self, timeout: float = 1.0) -> None:
        self.block()
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._thread.join(timeout)

    def _step(self, r: int, z: int) -> bool:
        """Send one step's sticks, unless blocked or the vehicle may not move; whether sent."""
        with self._lock:
            if self._blocked or not self._may_move():
                return False
            self._sticks(r, z)
            return True

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._queue and not self._closed:
                    self._cond.wait()
                if self._closed:
                    return
                answer = self._queue.popleft()
            try:
                self._make(answer)
            except Exception:  # noqa: BLE001 - an answer failing must not end the dive
                _log.exception("the motion answer %s failed", answer.value)

    def _make(self, answer: MotionAnswer) -> None:
        began = False
        for r, z, seconds in PATTERNS[answer]:
            if not self._step(r, z):
                break
            if not began:
                began = True
                self.made.append(answer)
            if self._cut.wait(seconds):
                break
        if began:
            self._step(0, NEUTRAL_Z)  # back to neutral, unless an action or a stop has the sticks
