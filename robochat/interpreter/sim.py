"""The simulated robot: a 3-D kinematic model of a hovering underwater vehicle.

State: x, y, depth (m, positive down) and heading (deg, 0 along +x, counter-clockwise
positive); see :mod:`robochat.interpreter.model`. Each command moves the robot uniformly over
its duration.

Two clocks:

* simulated (default): ``perform`` integrates at once and advances :attr:`SimRobot.time` by
  the command's duration. Instant and deterministic: the dry run.
* real time (``realtime=True``): ``perform`` takes the command's duration of wall-clock time
  (divided by ``time_scale``), waiting on a :class:`threading.Event`, so :meth:`stop` from
  another thread ends the wait at once and the robot keeps the pose reached at that moment.

Stop latency: ``stop()`` only sets an event (microseconds); a real-time ``perform`` returns as
soon as its thread is scheduled (well under a millisecond on an idle machine; see the
benchmark). After ``stop()`` a real-time robot stays halted (``perform`` returns without
moving) until :meth:`resume`, which the interpreter calls before each program. On the simulated
clock ``perform`` is instant, so there is nothing to cut: the interpreter checks the e-stop
between actions, and the externally clocked mode (``Session.start``) integrates on the
source's clock even after ``stop()``.
"""

from __future__ import annotations

import math
import threading
import time

from robochat.interpreter.model import ORIGIN, Command, Pose, advance
from robochat.interpreter.signals import AnswerEvent, SignalEvent

__all__ = ["SimRobot"]


class SimRobot:
    """A simulated robot backend. ``pose`` and ``time`` are its state."""

    def __init__(self, *, realtime: bool = False, pose: Pose = ORIGIN, time_scale: float = 1.0) -> None:
        if not (isinstance(time_scale, int | float) and math.isfinite(time_scale) and time_scale > 0):
            raise ValueError(f"time_scale must be a finite number above 0, got {time_scale!r}")
        self.realtime = realtime
        self.time_scale = time_scale
        self.pose = Pose(*pose)
        self.time = 0.0
        self.performed = 0
        self.signals: list[SignalEvent] = []
        self.answers: list[AnswerEvent] = []
        self._halt = threading.Event()

    @property
    def clock(self) -> str:
        return "real" if self.realtime else "simulated"

    @property
    def halted(self) -> bool:
        return self._halt.is_set()

    def perform(self, command: Command) -> None:
        if not self.realtime:
            self.pose = advance(self.pose, command)
            self.time += command.duration
            self.performed += 1
            return
        if self._halt.is_set():  # stopped before this action began: do not move
            return
        wall = command.duration / self.time_scale
        start = time.monotonic()
        end = start + wall
        stopped = False
        # Event.wait may return early on spurious wake-ups; cap the loop all the same.
        for _ in range(1_000_000):
            left = end - time.monotonic()
            if left <= 0:
                break
            if self._halt.wait(left):
                stopped = True
                break
        elapsed = (time.monotonic() - start) * self.time_scale
        if stopped and elapsed < command.duration:
            self.perform_partial(command, elapsed)
        else:
            self.pose = advance(self.pose, command)
            self.time += command.duration
        self.performed += 1

    def perform_partial(self, command: Command, elapsed: float) -> None:
        """Apply the first ``elapsed`` seconds of ``command`` (a cut action)."""
        dur = command.duration
        frac = min(1.0, max(0.0, elapsed / dur)) if dur > 0 else 1.0
        self.pose = advance(self.pose, command, frac)
        self.time += min(max(elapsed, 0.0), dur)

    def stop(self) -> None:
        self._halt.set()

    def resume(self) -> None:
        self._halt.clear()

    def feedback(self, event: object) -> None:
        """Keep the robot's signals to the diver (:attr:`signals`, in order) and its motion
        answers (:attr:`answers`: a bob and a wiggle end where they began, so the pose stays);
        the live session also writes them into the trace and the journal. Instant."""
        if isinstance(event, SignalEvent):
            self.signals.append(event)
        elif isinstance(event, AnswerEvent):
            self.answers.append(event)

    def connect(self) -> None:
        """Nothing to open: a simulator."""

    def close(self) -> None:
        self._halt.set()
