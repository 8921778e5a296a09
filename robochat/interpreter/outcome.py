"""How a program run ends (:class:`RunResult`), the states an
:class:`~robochat.interpreter.execution.Execution` goes through, and waiting for its end."""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

from robochat.errors import ExecutionError
from robochat.interpreter.model import Pose

__all__ = ["ESTOPPED", "FAILED", "FINISHED", "PENDING", "RUNNING", "RunResult"]

PENDING, RUNNING, FINISHED, FAILED, ESTOPPED = "pending", "running", "finished", "failed", "estopped"


@dataclass(frozen=True)
class RunResult:
    """How a program ended. ``status`` is ``finished``, ``failed`` or ``estopped``;
    ``n_done`` counts the actions completed in full, ``cut`` is the seq (within the program,
    from 1) of the action the e-stop cut short (0: none was running); ``error`` is set unless
    finished. Times are on the session clock."""

    program: int
    status: str
    n_planned: int
    n_done: int
    t_start: float
    t_end: float
    pose: Pose
    cut: int = 0
    error: ExecutionError | None = None

    @property
    def ok(self) -> bool:
        return self.status == FINISHED

    @property
    def n_started(self) -> int:
        return self.n_done + (1 if self.cut else 0)

    def to_json(self) -> dict[str, Any]:
        """This result as a JSON object (``error``: its message, or None)."""
        return {
            "program": self.program,
            "status": self.status,
            "n_planned": self.n_planned,
            "n_done": self.n_done,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "pose": Pose(*self.pose).as_dict(),
            "cut": self.cut,
            "error": str(self.error) if self.error is not None else None,
        }

    def raise_for_status(self) -> RunResult:
        if self.error is not None:
            raise self.error
        return self


class _Waitable:
    """Waiting for how a program ends, as with :class:`concurrent.futures.Future`: the part of
    :class:`~robochat.interpreter.execution.Execution` that other threads call. The execution
    sets ``_result`` and then ``_done`` when the program ends."""

    program: int
    _result: RunResult | None
    _done: threading.Event

    def wait(self, timeout: float | None = None) -> RunResult | None:
        """Block until the program ends (or ``timeout`` s); its result, or None on timeout."""
        self._done.wait(timeout)
        return self._result

    @property
    def outcome(self) -> RunResult | None:
        """How the program ended, or None while it runs (never blocks)."""
        return self._result

    def result(self, timeout: float | None = None) -> RunResult:
        """How the program ended, waiting for it as :meth:`concurrent.futures.Future.result`
        does: raises :class:`TimeoutError` when it has not ended within ``timeout`` seconds
        (None: wait as long as it takes). A program that failed or was e-stopped is not an
        exception here, as with :meth:`Session.run`: its :class:`RunResult` says so, and
        ``result().raise_for_status()`` raises its error. An externally clocked execution ends
        only when another thread advances it past its end."""
        if not self._done.wait(timeout):
            raise TimeoutError(f"program {self.program} has not ended within {timeout} s")
        assert self._result is not None
        return self._result

    def exception(self, timeout: float | None = None) -> ExecutionError | None:
        """The error the program ended with (None when it finished), waiting as :meth:`result`."""
        return self.result(timeout).error

    @property
    def done(self) -> bool:
        return self._done.is_set()
