"""SIGINT, SIGTERM and SIGHUP as the emergency stop of the commands that drive a robot.

A closed terminal (SIGHUP), ``kill`` or ``systemctl stop`` (SIGTERM) must not leave a vehicle
armed with its last stick: ``run``, ``watch``, ``replay`` and ``demo`` treat all three like
Ctrl-C. The first one is the e-stop (``on_stop(reason)``, or a KeyboardInterrupt on the main
thread that the live loops turn into the e-stop); the vehicle is then stopped and disarmed
on the way out (docs/mavlink.md, "The safety contract"). A second one raises
KeyboardInterrupt wherever the main thread is: stop waiting (the backend then says whether
the vehicle may still be armed).

Only the CLI installs handlers (on the main thread; elsewhere nothing is installed); the
library offers the means: :meth:`robochat.interpreter.estop.EStop.trigger` is safe in a
signal handler.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any, TextIO

__all__ = ["STOP_SIGNALS", "reason_of", "stop_signals"]

STOP_SIGNALS: tuple[signal.Signals, ...] = tuple(
    s for s in (getattr(signal, n, None) for n in ("SIGINT", "SIGTERM", "SIGHUP")) if s is not None
)
_REASONS = {"SIGINT": "SIGINT (Ctrl-C)", "SIGTERM": "SIGTERM (asked to end)", "SIGHUP": "SIGHUP (the terminal closed)"}


def reason_of(signum: int) -> str:
    """The e-stop reason for a signal, in the user's words."""
    name = signal.Signals(signum).name
    return _REASONS.get(name, name)


class _QuietStream:
    """stdout/stderr after SIGHUP: the terminal is gone, a write must not end the shutdown."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except (OSError, ValueError):
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except (OSError, ValueError):
            pass

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _quiet_streams() -> None:
    for name in ("stdout", "stderr"):
        stream = getattr(sys, name)
        if not isinstance(stream, _QuietStream):
            setattr(sys, name, _QuietStream(stream))


@contextmanager
def stop_signals(on_stop: Callable[[str], None] | None = None) -> Iterator[list[str]]:
    """While inside, the first of SIGINT/SIGTERM/SIGHUP calls ``on_stop(reason)`` (it must be
    quick and signal-safe: :meth:`EStop.trigger`), or, with no ``on_stop``, raises
    KeyboardInterrupt; any later one raises KeyboardInterrupt. Yields the reasons received."""
    received: list[str] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        if signum == getattr(signal, "SIGHUP", None):
            _quiet_streams()
        first = not received
        received.append(reason_of(signum))
        if first and on_stop is not None:
            # On a thread of its own: the handler interrupts the main thread wherever it is, maybe
            # holding a lock the stop needs (sending a message, writing stderr); the thread just
            # waits for it, where the handler would deadlock.
            threading.Thread(target=on_stop, args=(received[0],), name="robochat-signal-stop", daemon=True).start()
            return
        raise KeyboardInterrupt(received[-1])

    previous = {s: signal.signal(s, handler) for s in STOP_SIGNALS}
    try:
        yield received
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
