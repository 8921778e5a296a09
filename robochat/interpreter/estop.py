"""The out-of-band emergency-stop channel.

Triggered from any thread: the vision front end's ESTOP card, an API call, SIGINT in the CLI.
``trigger`` latches the channel and calls ``stop()`` on every attached backend *from the
triggering thread*, before it returns; the thread running the program sees the latch as soon
as the backend's ``perform`` returns, aborts the program and records the cut action. The
latch holds (no new program starts) until :meth:`EStop.release` is called on purpose (an API
call, or the RESUME card).
"""

from __future__ import annotations

import itertools
import threading
import time
from collections.abc import Callable
from typing import Any

from robochat.errors import EmergencyStopped

__all__ = ["EStop"]


class EStop:
    """A thread-safe latching emergency stop."""

    def __init__(self) -> None:
        self._latched = threading.Event()
        self._lock = threading.Lock()
        self._backends: list[Any] = []
        self._listeners: list[Callable[[bool, str], None]] = []
        self.reason = ""
        self.at: float | None = None
        self.triggered_at: float | None = None  # time.monotonic() of the first trigger
        self.count = 0
        # A trigger is an event, not only a level: a program that was running when it came
        # ends e-stopped even if release() follows within a microsecond. ``generation``
        # counts triggers (itertools.count: atomic under the GIL, no lock a signal handler
        # could deadlock on); ``last_reason`` and ``last_at`` survive a release.
        self._triggers = itertools.count(1)
        self.generation = 0
        self.last_reason = ""
        self.last_at: float | None = None

    def attach(self, backend: Any) -> None:
        """Call ``backend.stop()`` on every trigger."""
        with self._lock:
            self._backends = [*self._backends, backend]

    def detach(self, backend: Any) -> None:
        with self._lock:
            self._backends = [b for b in self._backends if b is not backend]

    def on_change(self, fn: Callable[[bool, str], None]) -> None:
        """``fn(latched, reason)`` after every trigger and release (on the caller's thread)."""
        with self._lock:
            self._listeners = [*self._listeners, fn]

    @property
    def latched(self) -> bool:
        return self._latched.is_set()

    def is_set(self) -> bool:
        """Same as :attr:`latched` (a method, for tight loops)."""
        return self._latched.is_set()

    def trigger(self, reason: str = "emergency stop", *, at: float | None = None) -> None:
        """Latch and stop every attached backend now. ``at`` is the time on the source's clock
        (externally clocked runs cut the running action there); the first trigger's reason and
        time are kept until release. Safe from any thread and from a signal handler."""
        # The latch goes up before stop(): the program thread must never see a cut perform()
        # return while the latch still looks open.
        first = not self._latched.is_set()
        if first:
            self.reason = reason
            self.at = at
            self.triggered_at = time.monotonic()
        self._latched.set()
        self.last_reason, self.last_at = (reason, at) if first else (self.reason, self.at)
        self.generation = next(self._triggers)
        self.count += 1
        errors: list[BaseException] = []
        for b in self._backends:
            try:
                b.stop()
            except Exception as exc:  # stop the others all the same
                errors.append(exc)
        for fn in self._listeners:
            fn(True, reason)
        if errors:
            raise errors[0]

    def release(self) -> bool:
        """Lift the latch on purpose; returns whether it was latched."""
        was = self._latched.is_set()
        with self._lock:
            self._latched.clear()
            self.reason = ""
            self.at = None
            self.triggered_at = None
        for fn in self._listeners:
            fn(False, "released")
        return was

    def since(self, generation: int) -> bool:
        """Whether the stop is latched, or was triggered at all since ``generation`` (a value
        of :attr:`generation` read earlier), released or not."""
        return self._latched.is_set() or self.generation != generation

    def wait(self, timeout: float | None = None) -> bool:
        """Block until triggered (or ``timeout``); returns whether latched."""
        return self._latched.wait(timeout)

    def check(self) -> None:
        """Raise :class:`~robochat.errors.EmergencyStopped` while latched."""
        if self._latched.is_set():
            raise EmergencyStopped(f"emergency stop is latched ({self.reason}); release it first")
