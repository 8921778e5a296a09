"""Running one planned program on a backend: inline, on a worker thread, or stepped by an
external clock.

Clocks. Every event and trace record is stamped on the session clock:

* ``simulated`` backends (the default simulator, the recording backend): the planned times,
  continuing from where the previous program of the session ended;
* real-time backends (anything else): measured, seconds since the session was created;
* externally clocked runs (:meth:`Execution.advance`): the source's clock, e.g. a video's
  frame times. "Everything downstream of a source runs on the source's clock": an action
  completes when the source time passes its planned end, and an e-stop at source time t cuts
  the running action at exactly t, on any machine.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

from robochat.errors import EmergencyStopped, ExecutionError
from robochat.interpreter.estop import EStop
from robochat.interpreter.events import (
    ActionFinished,
    ActionStarted,
    Event,
    EventBus,
    ProgramEmergencyStopped,
    ProgramFailed,
    ProgramFinished,
    ProgramStarted,
)
from robochat.interpreter.model import Command, Pose, advance
from robochat.interpreter.outcome import ESTOPPED, FAILED, FINISHED, PENDING, RUNNING, RunResult, _Waitable
from robochat.interpreter.plan import Plan
from robochat.interpreter.trace import TraceWriter
from robochat.language.render import render_text

if TYPE_CHECKING:  # pragma: no cover
    from robochat.interpreter.backend import Backend

__all__ = ["Execution", "RunResult", "FINISHED", "FAILED", "ESTOPPED", "PENDING", "RUNNING"]


class Execution(_Waitable):
    """One program running (or about to run) on a backend. Built by
    :class:`~robochat.interpreter.session.Session`; use :meth:`run` (blocking), or
    :meth:`advance` / :meth:`emergency_stop` for the externally clocked mode, or
    :meth:`wait` when the session started it on a worker thread."""

    def __init__(
        self,
        plan: Plan,
        *,
        backend: Backend,
        estop: EStop,
        bus: EventBus,
        trace: TraceWriter | None,
        program: int,
        seq_offset: int,
        t0: float,
        clock: Callable[[], float] | None,
        on_done: Callable[[Execution, RunResult], None],
        stepped: bool = False,
        text: str | None = None,
    ) -> None:
        self.plan = plan
        self.backend = backend
        self.estop = estop
        self.bus = bus
        self.trace = trace
        self.program = program
        self.seq_offset = seq_offset
        self.t0 = t0
        self._clock = clock  # None: planned times; else the real clock of the session
        self._on_done = on_done
        self.stepped = stepped  # externally clocked: advance() drives it, run() is refused
        self._text = text  # the program's text when the composer rendered it already
        self.state = PENDING
        self._generation = estop.generation  # a trigger after this ends the program
        self._result: RunResult | None = None
        self._done = threading.Event()
        self.thread: threading.Thread | None = None
        # externally clocked mode
        self._i = 0
        self._started_i = False
        self._t_last = t0

    @functools.cached_property
    def text(self) -> str:
        """The program as text (its program-level events carry it)."""
        return self._text if self._text is not None else render_text(self.plan.program)

    # -- shared helpers ------------------------------------------------------------------
    def _emit(self, ev: Event, out: list[Event] | None = None) -> None:
        if out is not None:
            out.append(ev)
        if self.bus:
            self.bus.emit(ev)

    def _pose_source(self) -> str | None:
        """The backend's word on where its pose comes from (``measured``, ``dead-reckoned``)."""
        src = getattr(self.backend, "pose_source", None)
        return src if isinstance(src, str) else None

    def _backend_pose(self, fallback: Pose) -> Pose:
        p = getattr(self.backend, "pose", None)
        if p is None:
            return fallback
        return p if isinstance(p, Pose) else Pose(*p)

    def _pose_before(self, i: int) -> Pose:
        return self.plan.poses[i - 1] if i else self.plan.start_pose

    def _t_start(self, i: int) -> float:
        return self.plan.t_end[i - 1] if i else 0.0

    def _begin(self, out: list[Event] | None = None) -> None:
        self.state = RUNNING
        self._emit(ProgramStarted(self.program, self.t0, len(self.plan), self.plan.duration, self.text), out)

    def _finish(self, result: RunResult, out: list[Event] | None = None) -> RunResult:
        self._result = result
        self.state = result.status
        p, t = self.program, result.t_end
        if result.status == FINISHED:
            self._emit(ProgramFinished(p, t, result.n_done, result.pose, self.text), out)
        elif result.status == FAILED:
            self._emit(ProgramFailed(p, t, result.n_done + 1, str(result.error), self.text), out)
        else:
            seq = self.seq_offset + result.cut if result.cut else 0
            self._emit(ProgramEmergencyStopped(p, t, seq, result.n_done, self._reason(), result.pose, self.text), out)
        self._on_done(self, result)
        self._done.set()
        return result

    def _failed(self, i: int, cmd: Command, exc: BaseException, t: float, pose: Pose) -> RunResult:
        try:  # the robot must not keep doing whatever it was doing
            self.backend.stop()
        except Exception:  # noqa: BLE001 - the original failure is what the user needs
            pass
        err = ExecutionError(f"action {self.seq_offset + i + 1} ({cmd.name}) failed: {type(exc).__name__}: {exc}")
        err.__cause__ = exc
        return RunResult(self.program, FAILED, len(self.plan), i, self.t0, t, pose, 0, err)

    def _reason(self) -> str:
        return self.estop.reason or self.estop.last_reason  # released since: the trigger's reason

    def _stopped(self) -> bool:
        return self.estop.since(self._generation)

    def _estopped(self, n_done: int, cut: int, t: float, pose: Pose) -> RunResult:
        where = f"action {self.seq_offset + cut} cut short" if cut else f"after {n_done} actions"
        err = EmergencyStopped(f"emergency stop ({self._reason()}): program {self.program} aborted, {where}")
        return RunResult(self.program, ESTOPPED, len(self.plan), n_done, self.t0, t, pose, cut, err)

    # -- inline / worker thread --------------------------------------------------------------
    def run(self) -> RunResult:
        """Run the whole program on the calling thread and return how it ended."""
        if self.stepped:
            raise ExecutionError("an externally clocked execution moves with advance(t), not run()")
        if self.state != PENDING:
            raise ExecutionError(f"program {self.program} has already been run")
        self._begin()
        try:
            if self._clock is None and not self.bus and self.trace is None:
                result = self._run_fast()
            else:
                result = self._run_general()
        except KeyboardInterrupt:
            # Ctrl-C on the thread running the program: treat it as the e-stop, then let it go on.
            self.estop.trigger("KeyboardInterrupt")
            i = self._i
            pose = self._backend_pose(self._pose_before(i))
            t = self.t0 + self._t_start(i) if self._clock is None else self._clock()
            self._finish(self._estopped(i, 0, t, pose))
            raise
        except Exception as exc:  # noqa: BLE001 - never leave a program "running", waiters hanging
            try:
                self.backend.stop()
            except Exception:  # noqa: BLE001
                pass
            err = ExecutionError(f"program {self.program} failed inside the interpreter: {exc!r}")
            err.__cause__ = exc
            pose = self._backend_pose(self.plan.start_pose)
            result = RunResult(self.program, FAILED, len(self.plan), 0, self.t0, self.t0, pose, 0, err)
        return self._finish(result)

    def _run_fast(self) -> RunResult:
        # The dry run: planned times, nobody listening. A tight loop, no per-action objects.
        plan = self.plan
        perform = self.backend.perform
        latched = self._stopped
        i = 0
        cmd: Command | None = None
        try:
            for cmd in plan.commands:
                if latched():
                    break
                perform(cmd)
                i += 1
        except KeyboardInterrupt:
            self._i = i
            raise
        except Exception as exc:  # noqa: BLE001 - any backend failure fails the program
            assert cmd is not None
            t = self.t0 + self._t_start(i)
            return self._failed(i, cmd, exc, t, self._backend_pose(self._pose_before(i)))
        t = self.t0 + self._t_start(i)
        pose = self._backend_pose(self._pose_before(i))
        if i < len(plan.commands) or latched():
            return self._estopped(i, 0, t, pose)
        return RunResult(self.program, FINISHED, len(plan), i, self.t0, t, pose)

    def _run_general(self) -> RunResult:
        plan = self.plan
        perform = self.backend.perform
        latched = self._stopped
        clock = self._clock
        bus, trace, prog, off, t0 = self.bus, self.trace, self.program, self.seq_offset, self.t0
        ts = t0 if clock is None else clock()
        for i, cmd in enumerate(plan.commands):
            if latched():
                return self._estopped(i, 0, ts, self._backend_pose(self._pose_before(i)))
            seq = off + i + 1
            if bus:
                bus.emit(ActionStarted(prog, ts, seq, cmd.name, cmd.params))
            try:
                perform(cmd)
            except KeyboardInterrupt:
                self._i = i
                raise
            except Exception as exc:  # noqa: BLE001
                return self._failed(i, cmd, exc, ts if clock is None else clock(), self._pose_before(i))
            cut = latched()
            if clock is None:
                te = t0 + plan.t_end[i]
                pose = self._backend_pose(plan.poses[i])
            else:
                te = clock()
                if cut:  # a real-time action cut short: where did it stop?
                    frac = min(1.0, (te - ts) / cmd.duration) if cmd.duration > 0 else 1.0
                    pose = self._backend_pose(advance(self._pose_before(i), cmd, frac))
                else:
                    pose = self._backend_pose(plan.poses[i])
            if trace is not None:
                try:
                    trace.write(
                        seq, cmd, ts, te, pose, aborted=cut and clock is not None, pose_source=self._pose_source()
                    )
                except (OSError, ValueError) as exc:  # disk full, closed: stop rather than lose it
                    return self._failed(i, cmd, exc, te, pose)
            if cut:
                if clock is None:  # instant actions cannot be cut: this one completed
                    if bus:
                        bus.emit(ActionFinished(prog, te, seq, cmd.name, cmd.params, ts, pose))
                    return self._estopped(i + 1, 0, te, pose)
                return self._estopped(i, i + 1, te, pose)
            if bus:
                bus.emit(ActionFinished(prog, te, seq, cmd.name, cmd.params, ts, pose))
            ts = te
        return RunResult(prog, FINISHED, len(plan), len(plan), t0, ts, self._backend_pose(plan.end_pose))

    # -- externally clocked ------------------------------------------------------------------
    def advance(self, t: float) -> list[Event]:
        """Move the program on to source time ``t`` (seconds, the same clock as the ``t0``
        given to ``Session.start``; never decreasing): complete every action that ends by
        ``t``, start the next, and, if the e-stop is latched, cut the running action at the
        trigger's ``at`` time (clamped to the times already advanced through; the last advanced
        time when the trigger gave none). Returns the events that happened, in order (they
        also go to the session's subscribers)."""
        out: list[Event] = []
        if not self.stepped:
            raise ExecutionError("advance(t) drives executions from Session.start(); this one runs by itself")
        if self.done:
            return out
        if self.state == PENDING:
            self._begin(out)
        t = max(t, self._t_last)
        stop_t: float | None = None
        if self._stopped():
            at = self.estop.at if self.estop.is_set() else self.estop.last_at
            stop_t = self._t_last if at is None else min(max(at, self._t_last), t)
        horizon = stop_t if stop_t is not None else t
        if not self._complete_due(horizon, out):
            return out
        if stop_t is not None:
            self._cut(stop_t, horizon, out)
        else:
            self._step(horizon, out)
        self._t_last = t
        return out

    def _complete_due(self, horizon: float, out: list[Event]) -> bool:
        """Stage of :meth:`advance`: perform, trace and report every action that ends by
        source time ``horizon``. False when one failed (the program has ended)."""
        t0 = self.t0
        plan, n = self.plan, len(self.plan)
        # Compare absolute times, t0 + planned offset, exactly as they are reported: an action
        # completes when the source clock reaches the end time its events and trace carry.
        while self._i < n and t0 + plan.t_end[self._i] <= horizon:
            i = self._i
            cmd = plan.commands[i]
            seq = self.seq_offset + i + 1
            ts, te = self.t0 + self._t_start(i), self.t0 + plan.t_end[i]
            if not self._started_i:
                self._emit(ActionStarted(self.program, ts, seq, cmd.name, cmd.params), out)
            try:
                self.backend.perform(cmd)
            except Exception as exc:  # noqa: BLE001
                self._finish(self._failed(i, cmd, exc, ts, self._pose_before(i)), out)
                return False
            pose = self._backend_pose(plan.poses[i])
            if self.trace is not None:
                try:
                    self.trace.write(seq, cmd, ts, te, pose, pose_source=self._pose_source())
                except (OSError, ValueError) as exc:  # disk full, closed: stop rather than lose it
                    self._finish(self._failed(i, cmd, exc, te, pose), out)
                    return False
            self._emit(ActionFinished(self.program, te, seq, cmd.name, cmd.params, ts, pose), out)
            self._i += 1
            self._started_i = False
        return True

    def _cut(self, stop_t: float, horizon: float, out: list[Event]) -> None:
        """Stage of :meth:`advance` under a latched e-stop: end the program at source time
        ``stop_t``, the running action (if one has begun by ``horizon``) cut short there."""
        i, plan, n = self._i, self.plan, len(self.plan)
        running = i < n and horizon > self.t0 + self._t_start(i)
        if not running:
            self._finish(self._estopped(i, 0, stop_t, self._backend_pose(self._pose_before(i))), out)
            return
        cmd = plan.commands[i]
        seq = self.seq_offset + i + 1
        ts = self.t0 + self._t_start(i)
        if not self._started_i:
            self._emit(ActionStarted(self.program, ts, seq, cmd.name, cmd.params), out)
        elapsed = horizon - ts
        frac = min(1.0, elapsed / cmd.duration) if cmd.duration > 0 else 1.0
        planned = advance(self._pose_before(i), cmd, frac)
        partial = getattr(self.backend, "perform_partial", None)
        if partial is not None:
            partial(cmd, elapsed)
        pose = self._backend_pose(planned)
        if self.trace is not None:
            try:
                self.trace.write(seq, cmd, ts, stop_t, pose, aborted=True, pose_source=self._pose_source())
            except (OSError, ValueError):  # the e-stop result matters more than its record
                pass
        self._finish(self._estopped(i, i + 1, stop_t, pose), out)

    def _step(self, horizon: float, out: list[Event]) -> None:
        """Stage of :meth:`advance` with no e-stop: finish the program when every action is
        done, else start the next action once source time ``horizon`` reaches its start."""
        i, plan, n = self._i, self.plan, len(self.plan)
        if i == n:
            end = RunResult(
                self.program, FINISHED, n, n, self.t0, self.t0 + plan.duration, self._backend_pose(plan.end_pose)
            )
            self._finish(end, out)
        elif not self._started_i and horizon >= self.t0 + self._t_start(i):
            cmd = plan.commands[i]
            ts = self.t0 + self._t_start(i)
            self._emit(ActionStarted(self.program, ts, self.seq_offset + i + 1, cmd.name, cmd.params), out)
            self._started_i = True

    def emergency_stop(self, t: float, reason: str = "emergency stop") -> list[Event]:
        """Externally clocked e-stop at source time ``t``: advance to ``t``, trigger the
        session's e-stop (``backend.stop()`` is called, the channel latches) and cut the
        running action at exactly ``t``. Returns the events."""
        out = self.advance(t)
        self.estop.trigger(reason, at=t)
        return out + self.advance(t)

    def pose_at(self, t: float) -> Pose:
        """The planned pose at source/session time ``t`` (interpolated mid-action)."""
        return self.plan.pose_at(t - self.t0)

    def __repr__(self) -> str:
        return f"<Execution program={self.program} state={self.state} actions={len(self.plan)}>"
