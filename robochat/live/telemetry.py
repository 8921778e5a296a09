"""Telemetry for a dive (``watch`` / ``replay --telemetry T.jsonl``): the records of
:mod:`robochat.interpreter.telemetry`, written beside the trace as the token stream runs programs.

A real-time robot is sampled on the stream's ticks (each frame, and while the stream waits) at
the writer's rate of the robot's clock; an instant one (the simulator) from its model when each
program ends, up to where it ended. Each program's plan goes first.
"""

from __future__ import annotations

from robochat.interpreter import Execution, ProgramEmergencyStopped, ProgramFailed, ProgramFinished, ProgramStarted
from robochat.interpreter.telemetry import TelemetryWriter, planned_record, sample_backend, sample_plan
from robochat.live.feedback import FeedbackEvent
from robochat.live.stream import TokenStream

__all__ = ["TelemetryRecorder"]

_ENDS = (ProgramFinished, ProgramFailed, ProgramEmergencyStopped)


class TelemetryRecorder:
    """Writes ``stream``'s programs' plans and samples to ``out`` (see the module docstring)."""

    def __init__(self, stream: TokenStream, out: TelemetryWriter) -> None:
        self.stream, self.out = stream, out
        self._planned: set[int] = set()
        self._ended: set[int] = set()
        stream.on_tick(self.tick)
        stream.subscribe(self.event)

    def _plan(self, ex: Execution) -> None:
        if ex.program not in self._planned:
            self._planned.add(ex.program)
            self.out.write(planned_record(ex.plan, ex.t0, ex.program, rate=self.out.rate))

    def tick(self) -> None:
        ex = self.stream.current
        if ex is None or ex.done or self.stream.stepped:
            return
        self._plan(ex)
        now = self.stream.session.now()
        if self.out.due(now):
            self.out.write_sample(sample_backend(self.stream.session.backend, now, ex.program))

    def event(self, ev: FeedbackEvent) -> None:
        ex = self.stream.current
        if ex is None:
            return
        if isinstance(ev, ProgramStarted):
            self._plan(ex)
        elif isinstance(ev, _ENDS) and ex.program not in self._ended:
            self._ended.add(ex.program)
            self._plan(ex)
            if self.stream.stepped:  # the simulator follows its plan exactly: sample the model
                end = ex.outcome.t_end if ex.outcome is not None else None
                for sample in sample_plan(ex.plan, ex.t0, ex.program, rate=self.out.rate, t_end=end):
                    self.out.write_sample(sample)
            else:  # where it stopped
                self.out.write_sample(sample_backend(self.stream.session.backend, self.stream.session.now(),
                                                     ex.program))  # fmt: skip
