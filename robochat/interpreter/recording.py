"""Test doubles shipped for users' tests: a backend that records every call, and one that fails.

>>> rec = RecordingBackend()
>>> # session = Session(backend=rec); session.run("2 DURATION MOVE_FORWARD EXECUTE")
>>> # [c.name for c in rec.performed] == ["MOVE_FORWARD"]
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from robochat.interpreter.model import Command

__all__ = ["Call", "FailingBackend", "RecordingBackend"]


@dataclass(frozen=True)
class Call:
    """One call on a backend: ``method`` is perform, perform_partial, stop, resume, connect or
    close; ``command`` is set for perform calls; ``elapsed`` for perform_partial."""

    method: str
    command: Command | None = None
    elapsed: float | None = None


class RecordingBackend:
    """Records every call, in order, thread-safely; performs nothing and takes no time
    (``clock = "simulated"``, so traces use the planned times)."""

    clock = "simulated"

    def __init__(self) -> None:
        self.calls: list[Call] = []
        self._lock = threading.Lock()

    def _add(self, call: Call) -> None:
        with self._lock:
            self.calls.append(call)

    @property
    def performed(self) -> list[Command]:
        """The commands performed (in full), in order."""
        return [c.command for c in self.calls if c.method == "perform" and c.command is not None]

    @property
    def methods(self) -> list[str]:
        return [c.method for c in self.calls]

    def perform(self, command: Command) -> None:
        self._add(Call("perform", command))

    def perform_partial(self, command: Command, elapsed: float) -> None:
        self._add(Call("perform_partial", command, elapsed))

    def stop(self) -> None:
        self._add(Call("stop"))

    def resume(self) -> None:
        self._add(Call("resume"))

    def connect(self) -> None:
        self._add(Call("connect"))

    def close(self) -> None:
        self._add(Call("close"))


class FailingBackend(RecordingBackend):
    """A recording backend whose ``perform`` raises ``error`` on call number ``fail_at``
    (1-based): a thruster that dies mid-program."""

    def __init__(self, fail_at: int = 1, error: Exception | None = None) -> None:
        super().__init__()
        self.fail_at = fail_at
        self.error = error if error is not None else RuntimeError("thruster fault (simulated)")
        self._n = 0

    def perform(self, command: Command) -> None:
        self._n += 1
        if self._n == self.fail_at:
            self._add(Call("perform_failed", command))
            raise self.error
        super().perform(command)
