"""The RoboChat interpreter: plan a program, run it on a robot backend, stop it at once.

* :class:`Session`: parameters and macros that persist across programs (its :class:`DiveState`),
  the e-stop, events, the trace; runs programs inline, on a worker thread, or stepped by an
  external clock.
* :func:`plan_program` / :class:`Plan`: the expansion and the safety envelope;
  :func:`plan_script`: every program of a file, in order, as a session would run them.
* Backends: the :class:`Backend` protocol, :class:`SimRobot`, :class:`RecordingBackend`,
  :class:`FailingBackend`, :func:`load_backend`.
* :class:`EStop`: the out-of-band emergency stop.
"""

from robochat.interpreter.backend import Backend, BackendSpecError, load_backend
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
from robochat.interpreter.execution import Execution, RunResult
from robochat.interpreter.model import ORIGIN, Command, Pose, advance
from robochat.interpreter.plan import Plan, PlannedAction, plan_program
from robochat.interpreter.recording import Call, FailingBackend, RecordingBackend
from robochat.interpreter.script import plan_script
from robochat.interpreter.session import Session
from robochat.interpreter.signals import SIGNALS, Signal, SignalEvent
from robochat.interpreter.sim import SimRobot
from robochat.interpreter.state import DiveState
from robochat.interpreter.trace import TRACE_KEYS, TraceWriter, read_trace, trace_record

__all__ = [
    "ActionFinished",
    "ActionStarted",
    "Backend",
    "BackendSpecError",
    "Call",
    "Command",
    "DiveState",
    "EStop",
    "Event",
    "EventBus",
    "Execution",
    "FailingBackend",
    "ORIGIN",
    "Plan",
    "PlannedAction",
    "Pose",
    "ProgramEmergencyStopped",
    "ProgramFailed",
    "ProgramFinished",
    "ProgramStarted",
    "RecordingBackend",
    "RunResult",
    "SIGNALS",
    "Session",
    "Signal",
    "SignalEvent",
    "SimRobot",
    "TRACE_KEYS",
    "TraceWriter",
    "advance",
    "load_backend",
    "plan_program",
    "plan_script",
    "read_trace",
    "trace_record",
]
