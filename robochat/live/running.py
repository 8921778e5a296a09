"""Programs on the robot: the queue, the source's clock, and the robot's own.

* An accepted EXECUTE hands the program to the robot at that source time. With an instant
  backend (the simulator) the program is clocked by the source: :meth:`Running.advance` moves
  it, so an ESTOP at 12.0 s cuts a program that began at 10.0 s at exactly 12.0 s, on every run.
  A program shown while another runs waits its turn; an e-stop drops the waiting ones.
* With a real-time backend (a vehicle) the program runs on the robot's own thread and clock:
  each finished action is told on the source's thread as a
  :class:`~robochat.live.feedback.RobotActionEvent` (the robot's time and the source's), and
  with ``pace=True`` (a video file, a journal) :meth:`Running.advance` waits for the wall clock
  (÷ the backend's ``time_scale``, a SITL speed-up) to reach each source time, so a card shown
  4.6 s after EXECUTE reaches the robot 4.6 s after its program began.

:class:`Running` is the part of :class:`~robochat.live.stream.TokenStream` that does this.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING

from robochat.errors import RoboChatError
from robochat.interpreter import (
    ActionFinished,
    Event,
    Execution,
    ProgramEmergencyStopped,
    ProgramFailed,
    ProgramFinished,
    ProgramStarted,
    Session,
)
from robochat.language import Program
from robochat.live.feedback import FeedbackEvent, ProgramQueued, ProgramRefused, RobotActionEvent
from robochat.live.readback import Handed, bare, describe, text_of

__all__ = ["Running"]

#: The interpreter's events the diver hears of, as they are.
_PASSED_ON = (ProgramStarted, ActionFinished, ProgramFinished, ProgramFailed, ProgramEmergencyStopped)


class Running:
    """The programs handed to the robot, and the source time they are at."""

    session: Session
    stepped: bool
    pace: bool
    t: float
    programs: list[Program]
    _queue: deque[tuple[float, Handed]]
    _current: Execution | None
    _inbox: deque[ActionFinished]
    _told: set[int]
    _ticks: list[Callable[[], None]]
    _wall0: float | None

    if TYPE_CHECKING:

        def _emit(self, ev: FeedbackEvent) -> None: ...
        def _expire(self, t: float) -> None: ...

    def _run(self, t: float, program: Handed) -> None:
        self.programs.append(bare(program))
        cur = self._current
        if cur is not None and not cur.done:
            self._queue.append((t, program))
            self._emit(ProgramQueued(t=t, text=text_of(program)))
            return
        self._start(t, program)

    def _start(self, t: float, program: Handed) -> None:
        try:
            if self.stepped:
                ex = self.session.start(program, t0=t)
            else:
                ex = self.session.run_async(program)
        except RoboChatError as err:
            self._emit(ProgramRefused(t=t, text=text_of(program), message=describe(err)))
            return
        self._current = ex
        if self.stepped:
            self._robot(ex.advance(t))  # its ProgramStarted comes first
        else:
            # It runs on the robot's clock; the diver hears of it on the source's.
            if self.pace and self._wall0 is not None:
                # The program began now (connecting may have taken seconds): the cards after
                # EXECUTE reach it as long after its start as the diver showed them.
                self._wall0 = max(self._wall0, time.monotonic() - t / self._scale())
            self._emit(ProgramStarted(ex.program, t, len(ex.plan), ex.plan.duration, ex.text))

    def advance(self, t: float) -> None:
        """Move the robot on to source time ``t`` (never backwards)."""
        t = max(float(t), self.t)
        if self.pace:
            self._pace(t)
        self.t = t
        self._expire(t)
        while True:
            cur = self._current
            if cur is not None and not cur.done:
                if not self.stepped:
                    self._drain()
                    return
                self._robot(cur.advance(t))
                if not cur.done:
                    return
            if cur is not None and not self.stepped:
                self._tell(cur)  # a real-time program that ended since: say so, once
            if not self._queue:
                return
            t_exec, program = self._queue.popleft()
            end = cur.outcome.t_end if cur is not None and cur.outcome is not None else t_exec
            self._start(max(t_exec, end), program)

    def finish(self, t: float) -> None:
        """The source ended at ``t``: let the robot complete what it was given."""
        self.advance(t)
        for _ in range(100_000):  # one turn per queued program; the cap guards a bug, not the user
            if self.done:
                return
            cur = self._current
            if cur is not None and not cur.done:
                if self.stepped:
                    self.advance(cur.t0 + cur.plan.duration)
                    continue
                while cur.wait(0.05) is None:  # short waits: its actions are told as they end
                    if self.pace:  # the source has ended, its clock goes on: the diver's time
                        self.t = max(self.t, self._source_now())
                    self._drain()
                self._tell(cur)
            self.advance(self.t)

    # -- robot events ------------------------------------------------------------------------
    def _robot(self, events: list[Event]) -> None:
        # The interpreter's own events, as they are; an action is news when it is done.
        for ev in events:
            if isinstance(ev, _PASSED_ON):
                self._emit(ev)

    def _from_robot(self, ev: Event) -> None:
        # On the robot's thread: only queue (the subscribers run on the source's thread).
        if isinstance(ev, ActionFinished):
            self._inbox.append(ev)

    def _drain(self) -> None:
        while self._inbox:
            self._emit(RobotActionEvent(t=self.t, action=self._inbox.popleft()))
        for fn in self._ticks:
            fn()

    def on_tick(self, fn: Callable[[], None]) -> None:
        """Call ``fn()`` on the source's thread while a real-time robot runs: on every frame, and
        every 50 ms while the stream waits (pacing, the end of the source); e.g. telemetry."""
        self._ticks.append(fn)

    def _tell(self, ex: Execution) -> None:
        """A real-time program's actions and end, each told once, when it has ended."""
        self._drain()
        if ex.outcome is not None and ex.program not in self._told:
            self._told.add(ex.program)
            self._robot_result(ex)

    def _robot_result(self, ex: Execution) -> None:
        """How a real-time program ended, stamped with the source time we learnt it (its own
        times are on the robot's clock, in its trace)."""
        r = ex.outcome
        if r is None:
            return
        if r.status == "finished":
            ev: Event = ProgramFinished(r.program, self.t, r.n_done, r.pose, ex.text)
        elif r.status == "failed":
            ev = ProgramFailed(r.program, self.t, r.n_done + 1, str(r.error), ex.text)
        else:
            cut = ex.seq_offset + r.cut if r.cut else 0
            ev = ProgramEmergencyStopped(r.program, self.t, cut, r.n_done, self.session.estop.reason, r.pose, ex.text)
        self._emit(ev)

    # -- pacing ------------------------------------------------------------------------------
    def _scale(self) -> float:
        scale = getattr(self.session.backend, "time_scale", 1.0)
        return float(scale) if isinstance(scale, int | float) and math.isfinite(scale) and scale > 0 else 1.0

    def _source_now(self) -> float:
        """The source time the wall clock is at (paced streams, once started)."""
        return (time.monotonic() - self._wall0) * self._scale() if self._wall0 is not None else self.t

    def _pace(self, t: float) -> None:
        """Wait until the wall clock reaches source time ``t`` (the first call sets the origin)."""
        scale = self._scale()
        if self._wall0 is None:
            self._wall0 = time.monotonic() - t / scale
        end = self._wall0 + t / scale
        while (left := end - time.monotonic()) > 0:
            time.sleep(min(left, 0.05))
            self.t = max(self.t, min(t, self._source_now()))
            self._drain()

    # -- state -------------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return (self._current is None or self._current.done) and not self._queue

    @property
    def current(self) -> Execution | None:
        """The program started last (running or ended), or None before the first."""
        return self._current

    @property
    def end_time(self) -> float:
        """When the robot will be done with what it has (the source time)."""
        cur = self._current
        if cur is None or cur.done:
            return self.t if cur is None or cur.outcome is None else max(self.t, cur.outcome.t_end)
        return cur.t0 + cur.plan.duration if self.stepped else math.inf
