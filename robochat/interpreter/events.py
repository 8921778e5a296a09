"""What a running program tells the outside world: frozen event dataclasses and subscribers.

Every event carries ``program`` (1-based count of programs in the session) and ``t``: the
session clock in seconds when it happened (simulated, real, or the source's clock; see
:mod:`robochat.interpreter.execution`). A robot may turn them into lights or sounds for the
diver; the CLI prints them. The program-level events also say ``status`` (running, finished,
failed, estopped) and the program's ``text``; the live layer journals these same objects.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

from robochat.interpreter.model import Pose

__all__ = [
    "ActionFinished",
    "ActionStarted",
    "Event",
    "EventBus",
    "ProgramEmergencyStopped",
    "ProgramFailed",
    "ProgramFinished",
    "ProgramStarted",
    "Subscriber",
]

_log = logging.getLogger(__name__)


def _n(count: int, word: str) -> str:
    return f"{count} {word}{'' if count == 1 else 's'}"


def _params(params: dict[str, float]) -> str:
    return " ".join(f"{k}={v:g}" for k, v in params.items())


def _pose(p: Pose) -> str:
    return f"x={p.x:.2f} y={p.y:.2f} depth={p.depth:.2f} heading={p.heading:.1f}"


@dataclass(frozen=True)
class Event:
    program: int
    t: float
    kind: ClassVar[str] = "event"

    def describe(self) -> str:
        return f"{self.t:9.2f} s  {self.kind}"


@dataclass(frozen=True)
class ProgramStarted(Event):
    n_actions: int = 0
    duration: float = 0.0
    text: str = ""
    kind: ClassVar[str] = "program started"
    status: ClassVar[str] = "running"

    def describe(self) -> str:
        return (
            f"{self.t:9.2f} s  program {self.program} started: {_n(self.n_actions, 'action')}, "
            f"{self.duration:g} s planned"
        )


@dataclass(frozen=True)
class ActionStarted(Event):
    seq: int = 0
    name: str = ""
    params: dict[str, float] | None = None
    kind: ClassVar[str] = "action started"

    def describe(self) -> str:
        return f"{self.t:9.2f} s  [{self.seq}] {self.name} {_params(self.params or {})}".rstrip()


@dataclass(frozen=True)
class ActionFinished(Event):
    seq: int = 0
    name: str = ""
    params: dict[str, float] | None = None
    t_start: float = 0.0
    pose: Pose | None = None
    kind: ClassVar[str] = "action finished"

    def describe(self) -> str:
        where = f"  -> {_pose(self.pose)}" if self.pose is not None else ""
        what = f"{self.name} {_params(self.params or {})}".rstrip()
        return f"{self.t:9.2f} s  [{self.seq}] {what}{where}"


@dataclass(frozen=True)
class ProgramFinished(Event):
    n_actions: int = 0
    pose: Pose | None = None
    text: str = ""
    kind: ClassVar[str] = "program finished"
    status: ClassVar[str] = "finished"

    def describe(self) -> str:
        where = f" at {_pose(self.pose)}" if self.pose is not None else ""
        return f"{self.t:9.2f} s  program {self.program} finished: {_n(self.n_actions, 'action')}{where}"


@dataclass(frozen=True)
class ProgramFailed(Event):
    seq: int = 0
    error: str = ""
    text: str = ""
    kind: ClassVar[str] = "program failed"
    status: ClassVar[str] = "failed"

    def describe(self) -> str:
        return f"{self.t:9.2f} s  program {self.program} FAILED at action {self.seq}: {self.error}"


@dataclass(frozen=True)
class ProgramEmergencyStopped(Event):
    """The e-stop cut the program: ``seq`` is the action that was cut (0 if none had started),
    ``n_done`` the actions completed before it."""

    seq: int = 0
    n_done: int = 0
    reason: str = ""
    pose: Pose | None = None
    text: str = ""
    kind: ClassVar[str] = "emergency stop"
    status: ClassVar[str] = "estopped"

    def describe(self) -> str:
        where = f" at {_pose(self.pose)}" if self.pose is not None else ""
        what = f"action {self.seq} cut" if self.seq else (
            f"between actions, {self.n_done} done" if self.n_done else "before any action"
        )  # fmt: skip
        return f"{self.t:9.2f} s  EMERGENCY STOP ({self.reason}): program {self.program} aborted, {what}{where}"


Subscriber = Callable[[Event], None]


class EventBus:
    """Delivers events to subscribers in order, on the thread that runs the program.

    A subscriber that raises is logged and skipped: a broken light must not strand the robot
    mid-program. Falsy when nobody listens, so the executor can skip building events.
    """

    def __init__(self) -> None:
        self._subs: list[Subscriber] = []

    def subscribe(self, fn: Subscriber) -> Callable[[], None]:
        """Add ``fn``; returns a function that removes it."""
        self._subs = [*self._subs, fn]  # copy-on-write: emit may run on another thread

        def unsubscribe() -> None:
            self._subs = [s for s in self._subs if s is not fn]

        return unsubscribe

    def __bool__(self) -> bool:
        return bool(self._subs)

    def emit(self, event: Event) -> None:
        for fn in self._subs:
            try:
                fn(event)
            except Exception:  # noqa: BLE001 - see the class docstring
                _log.exception("event subscriber %r failed on %s", fn, event.kind)
