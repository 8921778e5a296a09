"""The RoboChat interpreter: plan a program, run it on a robot backend, stop it at once.

* :class:`Session`: parameters and macros that persist across programs (its :class:`DiveState`),
  the e-stop, events, the trace; runs programs inline, on a worker thread, or stepped by an
  external clock.
* :func:`plan_program` / :class:`Plan`: the expansion and the safety envelope;
  :func:`plan_script`: every program of a file, in order, as a session would run them.
* Backends: the :class:`Backend` protocol, :class:`SimRobot`, :class:`RecordingBackend`,
  :class:`FailingBackend` (the loader, :func:`robochat.backends.load_backend`, is the backends'
  package's: ``robochat.interpreter.load_backend`` still works, with a DeprecationWarning).
* :class:`EStop`: the out-of-band emergency stop.

May import: :mod:`robochat.language` and the shared root modules (``errors``, ``fileio``, ``jsonl``);
never the backends, gestures, vision or the live layer.
"""

import importlib as _importlib
import warnings as _warnings
from typing import Any as _Any

from robochat.interpreter.backend import Backend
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
from robochat.interpreter.signals import SIGNALS, AnswerEvent, MotionAnswer, Signal, SignalEvent
from robochat.interpreter.sim import SimRobot
from robochat.interpreter.state import DiveState
from robochat.interpreter.trace import TRACE_KEYS, TraceWriter, read_trace, trace_record

__all__ = [
    "ActionFinished",
    "ActionStarted",
    "AnswerEvent",
    "Backend",
    "Call",
    "Command",
    "DiveState",
    "EStop",
    "Event",
    "EventBus",
    "Execution",
    "FailingBackend",
    "MotionAnswer",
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
    "plan_program",
    "plan_script",
    "read_trace",
    "trace_record",
]


# The loader's old names. The backends package depends on the interpreter, not the other way
# round, so they are looked up on first use (by name: no import arrow back up) and warned of.
_MOVED = {"load_backend": "robochat.backends", "BackendSpecError": "robochat.backends"}


def __getattr__(name: str) -> _Any:
    home = _MOVED.get(name)
    if home is None:
        raise AttributeError(f"module 'robochat.interpreter' has no attribute {name!r}")
    _warnings.warn(
        f"robochat.interpreter.{name} is deprecated: import it from {home}", DeprecationWarning, stacklevel=2
    )
    return getattr(_importlib.import_module(home), name)
