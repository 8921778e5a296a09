"""The robot's answers to the diver (issue 21): a small signal vocabulary every backend gets.

The live layer turns what happens to the diver's tokens and programs into one
:class:`SignalEvent` at a time and offers it to the backend's ``feedback(event)``, beside the
other events. A backend shows it as it can: the simulator writes it into the trace and the
journal, ``robochat demo``'s video draws a lamp with the word, the MAVLink backend blinks the
vehicle's lights (:mod:`robochat.backends._mavlink_lights`). Showing a signal must never delay
an action or the e-stop: a backend that takes time to show one does it off that path.

Motion answers (off by default; ``watch``/``replay --motion-answers``): while the robot is
idle and the answer stays inside the envelope, the live layer also offers an
:class:`AnswerEvent` for ACCEPTED (:attr:`MotionAnswer.YES`, a heave bob) and NOT UNDERSTOOD
(:attr:`MotionAnswer.NO`, a yaw wiggle), after Fulton, Edge and Sattar, "Robot Communication
Via Motion" (2019). Both end where they began. A backend makes the motion off the action and
e-stop path and drops it the moment an action or a stop comes.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any, ClassVar

__all__ = ["BOB_DEPTH", "MOTION_FOR", "SIGNALS", "AnswerEvent", "MotionAnswer", "Signal", "SignalEvent"]


class Signal(Enum):
    """What the robot tells the diver (docs/dialogue.md)."""

    ACCEPTED = "accepted"
    """The card or gesture went into the program."""
    NOT_UNDERSTOOD = "not_understood"
    """The gesture (or card) could not be taken: draw it again (a stray movement is ignored)."""
    WHICH_ONE = "which_one"
    """The gesture looked like two that both fit: draw it again, more clearly."""
    HELD = "held"
    """The card waits: the program has a hole to resolve first (redraw, DELETE card or CLEAR)."""
    READY = "ready"
    """The program is complete and checked (with ``--confirm``: show EXECUTE or OK to run it)."""
    RUNNING = "running"
    """The robot is carrying out the program."""
    FINISHED = "finished"
    """The program has ended (``detail`` says whether it failed)."""
    ESTOPPED = "estopped"
    """The emergency stop latched: nothing moves until RESUME."""


#: Every signal, in the order of the table in docs/dialogue.md.
SIGNALS = tuple(Signal)


@dataclass(frozen=True)
class SignalEvent:
    """One answer: ``signal`` at source time ``t`` (s), ``detail`` the words behind it."""

    t: float
    signal: Signal
    detail: str = ""
    program: int = 0
    kind: ClassVar[str] = "signal"

    def describe(self) -> str:
        note = f": {self.detail}" if self.detail else ""
        return f"{self.t:8.2f} s  signal {self.signal.value.upper()}{note}"

    def to_json(self) -> dict[str, Any]:
        return {"type": "signal", "t": float(self.t), "signal": self.signal.value, "detail": self.detail}


class MotionAnswer(Enum):
    """A short motion that answers the diver (docs/dialogue.md)."""

    YES = "yes"
    """A heave bob: down by about :data:`BOB_DEPTH`, and back up to where it was."""
    NO = "no"
    """A yaw wiggle: a little right, left, and back to the heading it had."""


#: The signals a motion answer goes with, when motion answers are on.
MOTION_FOR: dict[Signal, MotionAnswer] = {Signal.ACCEPTED: MotionAnswer.YES, Signal.NOT_UNDERSTOOD: MotionAnswer.NO}
#: How deep a heave bob goes below the depth it starts from (m): the room it needs above the
#: envelope's maximum depth.
BOB_DEPTH = 0.2


@dataclass(frozen=True)
class AnswerEvent:
    """A motion answer to make now (the robot is idle): ``answer`` for ``signal`` at ``t`` (s)."""

    t: float
    answer: MotionAnswer
    signal: Signal
    kind: ClassVar[str] = "answer"

    def describe(self) -> str:
        what = "heave bob" if self.answer is MotionAnswer.YES else "yaw wiggle"
        return f"{self.t:8.2f} s  answer {self.answer.value.upper()} ({what}, for {self.signal.value.upper()})"

    def to_json(self) -> dict[str, Any]:
        return {"type": "answer", "t": float(self.t), "answer": self.answer.value, "signal": self.signal.value}
