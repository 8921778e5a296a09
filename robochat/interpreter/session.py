"""A RoboChat session: one robot, its parameters and macros, its e-stop, its programs.

Nothing here is global: two sessions in one process share nothing. Parameters start at the
profile's defaults and persist from program to program; so do macros: the session owns them,
as one :class:`~robochat.interpreter.state.DiveState` (:attr:`Session.dive`) that the live
composer reads too. A program is planned (and refused, with nothing moved and nothing kept, if
it breaks the envelope) before its first action runs.

>>> from robochat.interpreter import Session
>>> s = Session()                                         # the simulated robot, dry run
>>> r = s.run("4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE")
>>> r.status, r.n_done, s.params["ANGLE"]
('finished', 8, 90.0)
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any

from robochat.errors import ExecutionError
from robochat.interpreter.backend import Backend
from robochat.interpreter.estop import EStop
from robochat.interpreter.events import EventBus, Subscriber
from robochat.interpreter.execution import RUNNING, Execution, RunResult
from robochat.interpreter.model import ORIGIN, Pose
from robochat.interpreter.plan import Plan, plan_program, state_after
from robochat.interpreter.sim import SimRobot
from robochat.interpreter.state import DiveState
from robochat.interpreter.trace import TraceWriter
from robochat.language.nodes import MacroDef, Program, Script
from robochat.language.profile import Profile, default_profile

__all__ = ["ProgramLike", "Session"]

#: What :meth:`Session.run` accepts: program text (one program), a parsed
#: :class:`~robochat.language.nodes.Program`, a checked one
#: (:class:`~robochat.language.checker.CheckedProgram`), or the composer's output (anything with
#: a ``program`` attribute holding one, e.g. :class:`robochat.language.Feedback`).
ProgramLike = str | Program | Any


def _text_of(handed: object, plan: Plan) -> str | None:
    """The text of the planned program when it came checked by the composer, which rendered it
    (None: the execution renders it)."""
    from robochat.language.checker import CheckedProgram

    checked = handed if isinstance(handed, CheckedProgram) else getattr(handed, "checked", None)
    if isinstance(checked, CheckedProgram) and checked.program is plan.program:
        return checked.text
    return None


class Session:
    """A robot session. ``backend`` defaults to a dry-run :class:`SimRobot`; ``trace`` is a
    path or text stream that receives the JSON-lines trace of every program.

    State: :attr:`dive` (:attr:`params` and :attr:`macros`, which persist across programs;
    read-only, replaced when a program ends), :attr:`pose`,
    :attr:`time` (session clock, s), :attr:`state` (``idle``, ``running``, ``estopped``),
    :attr:`estop` (the channel; ``session.estop.trigger(reason)`` from any thread),
    :attr:`last_result`.
    """

    def __init__(
        self,
        backend: Backend | None = None,
        *,
        profile: Profile | None = None,
        trace: str | Path | IO[str] | TraceWriter | None = None,
        subscribers: tuple[Subscriber, ...] = (),
    ) -> None:
        self.profile = profile or default_profile()
        self.backend: Backend = backend if backend is not None else SimRobot()
        self.estop = EStop()
        self.estop.attach(self.backend)
        self.bus = EventBus()
        for fn in subscribers:
            self.bus.subscribe(fn)
        if trace is None or isinstance(trace, TraceWriter):
            self.trace = trace
        else:
            self.trace = TraceWriter(trace)
        self.dive = DiveState.initial(self.profile)
        start = getattr(self.backend, "pose", None)
        self.pose: Pose = Pose(*start) if start is not None else ORIGIN
        self.time = 0.0
        self.programs = 0
        self.actions = 0  # actions executed (trace records) so far: the trace's seq
        self.last_result: RunResult | None = None
        self._current: Execution | None = None
        self._lock = threading.Lock()
        self._origin = time.monotonic()
        self._connected = False

    # -- state -------------------------------------------------------------------------------
    @property
    def state(self) -> str:
        cur = self._current
        if cur is not None and cur.state == RUNNING:
            return "running"
        if self.estop.latched:
            return "estopped"
        return "idle"

    @property
    def params(self) -> Mapping[str, float]:
        """The parameters now (read-only; a program's SET and RESET change them when it ends)."""
        return self.dive.params

    @property
    def macros(self) -> Mapping[int, MacroDef]:
        """The macros defined so far (read-only; the composer of a live session reads these)."""
        return self.dive.macros

    @property
    def current(self) -> Execution | None:
        """The execution running now (or last started), if any."""
        return self._current

    def subscribe(self, fn: Subscriber) -> Callable[[], None]:
        """Deliver every event to ``fn`` (on the thread running the program); returns the
        function that unsubscribes."""
        return self.bus.subscribe(fn)

    def release(self) -> bool:
        """Release the e-stop latch on purpose (the RESUME card, an operator)."""
        return self.estop.release()

    def reset(self) -> None:
        """Parameters back to the profile's defaults (what the RESET token does)."""
        self.dive = self.dive.replace(params=self.profile.defaults())

    # -- backend lifetime ------------------------------------------------------------------
    def connect(self) -> None:
        if not self._connected:
            fn = getattr(self.backend, "connect", None)
            if fn is not None:
                fn()
            self._connected = True
            if self.programs == 0:  # a real robot knows where it is (its depth) only once connected
                start = getattr(self.backend, "pose", None)
                if start is not None:
                    self.pose = Pose(*start)

    def close(self, timeout: float | None = None) -> bool:
        """Wait for the running program (at most ``timeout`` s), close the backend and the
        trace. False when the program had not ended by then: the backend, still inside
        ``perform``, is left open (a backend that ignores ``stop()``)."""
        cur = self._current
        if cur is not None and cur.thread is not None:
            cur.thread.join(timeout)
            if cur.thread.is_alive():
                if self.trace is not None:
                    self.trace.close()
                return False
        try:
            if self._connected:
                fn = getattr(self.backend, "close", None)
                self._connected = False
                if fn is not None:
                    fn()  # may raise: a vehicle that may still be armed says so
        finally:
            if self.trace is not None:
                self.trace.close()
        return True

    def __enter__(self) -> Session:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- programs ------------------------------------------------------------------------------
    def program(
        self, program: ProgramLike, *, source: str | None = None, filename: str | None = None
    ) -> tuple[Program, str | None]:
        """The :class:`Program` in ``program`` (parsed and checked against this session's
        macros when it is text), and its source text if any. A
        :class:`~robochat.language.checker.CheckedProgram` (what the live composer hands back)
        is not checked again while this session's profile and macros are those it was checked
        against."""
        from robochat.language import check_program, parse_program
        from robochat.language.checker import CheckedProgram

        checked = program if isinstance(program, CheckedProgram) else getattr(program, "checked", None)
        if isinstance(checked, CheckedProgram):
            if checked.holds_for(self.profile, self.macros):
                return checked.program, source
            program = checked.program
        if isinstance(program, str):
            source = program
            program = parse_program(program, profile=self.profile, filename=filename)
        elif not isinstance(program, Program):
            inner = getattr(program, "program", None)
            if isinstance(program, Script) or not isinstance(inner, Program):
                raise TypeError(
                    f"expected program text, a Program or the composer's output, got {type(program).__name__}"
                )
            program = inner
        check_program(program, profile=self.profile, macros=self.macros, source=source, filename=filename)
        return program, source

    def plan(self, program: ProgramLike, *, source: str | None = None, filename: str | None = None) -> Plan:
        """Expand and check ``program`` from the session's current state; moves nothing.
        Raises the language's syntax/semantic errors or :class:`~robochat.errors.EnvelopeError`
        (``source``, the text a parsed program came from, lets the error show the line)."""
        prog, source = self.program(program, source=source, filename=filename)
        return plan_program(
            prog, profile=self.profile, macros=self.macros, params=self.params, pose=self.pose,
            source=source, filename=filename,
        )  # fmt: skip

    def _execution(self, plan: Plan, t0: float | None, *, stepped: bool, handed: object = None) -> Execution:
        with self._lock:
            cur = self._current
            if cur is not None and not cur.done:
                raise ExecutionError(f"program {cur.program} is still running: one program at a time")
            self.estop.check()  # latched: refuse before touching the backend
            resume = getattr(self.backend, "resume", None)
            if resume is not None:
                resume()
            # Again after resume(): a trigger from now on halts the backend and is seen here or
            # by the executor between actions.
            self.estop.check()
            self.connect()
            if stepped:
                if getattr(self.backend, "clock", "real") != "simulated":
                    raise ExecutionError(
                        "the externally clocked mode needs an instant backend (clock = 'simulated'), "
                        "e.g. SimRobot() without realtime"
                    )
                clock = None
                start = self.time if t0 is None else float(t0)
            elif getattr(self.backend, "clock", "real") == "simulated":
                clock = None
                start = self.time
            else:
                clock = self._real_clock
                start = clock()
            self.programs += 1
            ex = Execution(
                plan, backend=self.backend, estop=self.estop, bus=self.bus, trace=self.trace,
                program=self.programs, seq_offset=self.actions, t0=start, clock=clock, on_done=self._commit,
                stepped=stepped, text=_text_of(handed, plan),
            )  # fmt: skip
            self._current = ex
            return ex

    def now(self) -> float:
        """The session clock now (s): measured for a real-time backend (robot seconds), where the
        last program ended for an instant one."""
        if getattr(self.backend, "clock", "real") == "simulated":
            return self.time
        return self._real_clock()

    def _real_clock(self) -> float:
        # A simulator running faster than real time (time_scale) reports robot seconds.
        scale = getattr(self.backend, "time_scale", 1.0)
        return (time.monotonic() - self._origin) * (scale if isinstance(scale, int | float) and scale > 0 else 1.0)

    def _commit(self, ex: Execution, result: RunResult) -> None:
        # The parameters and macros persist as far as the program actually got: all of it
        # when it finished; up to the cut or failed action otherwise. One assignment, so a
        # reader on another thread sees the state before or after, never half of it.
        read = result.n_done + (1 if result.cut or result.status == "failed" else 0)
        params, macros = state_after(ex.plan, read, completed=result.ok)
        self.dive = DiveState(params, macros)
        self.time = result.t_end
        self.pose = result.pose
        self.actions += result.n_started  # the trace records written
        self.last_result = result

    def run(self, program: ProgramLike | Plan, *, filename: str | None = None) -> RunResult:
        """Plan and run ``program`` on the calling thread; returns how it ended (``status``
        finished / failed / estopped; ``result.raise_for_status()`` raises the error). Input
        errors and a latched e-stop raise before anything moves."""
        plan = program if isinstance(program, Plan) else self.plan(program, filename=filename)
        return self._execution(plan, None, stepped=False, handed=program).run()

    def run_async(self, program: ProgramLike | Plan, *, filename: str | None = None) -> Execution:
        """Plan ``program`` here (errors raise here), then run it on a worker thread; returns
        the :class:`Execution` (``.wait()`` for the result)."""
        plan = program if isinstance(program, Plan) else self.plan(program, filename=filename)
        ex = self._execution(plan, None, stepped=False, handed=program)
        ex.thread = threading.Thread(target=ex.run, name=f"robochat-program-{ex.program}", daemon=True)
        ex.thread.start()
        return ex

    def start(self, program: ProgramLike | Plan, t0: float | None = None, *, filename: str | None = None) -> Execution:
        """Externally clocked run: the program begins at source time ``t0`` (default: the
        session clock) and moves only when you call ``execution.advance(t)`` with the source's
        times; ``execution.emergency_stop(t)`` (or ``session.estop.trigger(reason, at=t)``) cuts
        it at exactly ``t``. Nothing depends on the machine's clock."""
        plan = program if isinstance(program, Plan) else self.plan(program, filename=filename)
        return self._execution(plan, t0, stepped=True, handed=program)

    def run_script(self, programs: Script | str, *, filename: str | None = None) -> list[RunResult]:
        """Run every program of a script (a file's text, or a parsed Script) in order, stopping
        after the first that does not finish. Each is planned just before it runs."""
        from robochat.language import parse

        source = programs if isinstance(programs, str) else None
        script = parse(programs, profile=self.profile, filename=filename) if isinstance(programs, str) else programs
        results: list[RunResult] = []
        for prog in script.programs:
            results.append(self.run(self.plan(prog, source=source, filename=filename)))
            if not results[-1].ok:
                break
        return results

    def __repr__(self) -> str:
        return f"<Session {self.state} programs={self.programs} pose={tuple(round(v, 3) for v in self.pose)}>"
