"""The vehicle's lights answer the diver (issue 21): one blink pattern per signal.

Which output (ref "Lights", ``../shared/reference/ardusub-mavlink.md``): ArduSub on a BlueROV2
("lights1") drives the lights from servo output 9. With its default ``SERVO9_FUNCTION = 59``
(RCIN9: RC input 9 passed through) ``MAV_CMD_DO_SET_SERVO`` (param1 the output, param2 the
PWM) sets the output and holds it, ACKed 0, in about 6 ms. With ``SERVO9_FUNCTION = 181``
(Lights1) the firmware owns the output: DO_SET_SERVO is refused (ACK 4, "Channel 9 is already
in use") and only the joystick's lights buttons step it, 100 us a press. At connect,
:func:`open_lights` reads ``SERVO<n>_FUNCTION`` of the output named by the backend's
``lights_servo`` option (9 by default; 0: no lights) and says in the log which it drives:
an output that is disabled (0) or passes an RC input through (51-66) is driven by
DO_SET_SERVO between :data:`OFF` and :data:`ON`; any other function (181, 182: the
firmware's own lights) is left alone, with a warning, and the diver gets no lights.

Never in the way of an action or the e-stop: :meth:`Lights.show` only queues the signal
(microseconds) for a worker thread of its own, which sends each edge of the pattern. The
queue holds :data:`QUEUE` signals; a newer one pushes out the oldest waiting (a stale blink
is worth nothing), and an e-stop cuts the pattern being shown and everything waiting. The
worker shares only the link's send lock (held while one message is written).
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from robochat.interpreter.signals import Signal

__all__ = [
    "BRIGHTER_BUTTON", "DIMMER_BUTTON", "LIGHTS1", "LIGHTS2", "LIGHTS_OUTPUT", "OFF", "ON", "PATTERNS", "QUEUE",
    "RCIN9", "Lights", "drivable", "open_lights",
]  # fmt: skip

_log = logging.getLogger(__name__)

#: ArduSub's lights output on a BlueROV2, and the SERVOn_FUNCTION values that matter for it
#: (ArduPilot's SRV_Channel functions; pymavlink has no names for them).
LIGHTS_OUTPUT = 9
RCIN9 = 59  # RC input 9 passed through: the default of SERVO9_FUNCTION
LIGHTS1, LIGHTS2 = 181, 182  # the firmware's own lights functions (the joystick buttons step them)
#: MANUAL_CONTROL.buttons bits of the lights buttons (BTN14 brighter, BTN13 dimmer).
BRIGHTER_BUTTON, DIMMER_BUTTON = 1 << 14, 1 << 13
#: PWM of the lights off and fully on (the Lights1 range of ref "Lights": 1100-1900 us).
OFF = 1100
ON = 1900
#: Signals waiting to be shown at most; a newer one pushes the oldest out.
QUEUE = 2
#: The gap (s) of darkness after a pattern, so that two in a row read as two.
GAP = 0.4
#: Each signal's pattern: seconds on, off, on, ... (it starts on and ends off). Distinct by
#: count and length, the e-stop fastest (docs/dialogue.md has the table).
PATTERNS: dict[Signal, tuple[float, ...]] = {
    Signal.ACCEPTED: (0.2,),
    Signal.NOT_UNDERSTOOD: (0.15, 0.15, 0.15, 0.15, 0.15),
    Signal.WHICH_ONE: (0.15, 0.15, 0.15),
    Signal.HELD: (0.6, 0.2, 0.15),
    Signal.READY: (0.6, 0.2, 0.6),
    Signal.RUNNING: (1.0,),
    Signal.FINISHED: (0.6, 0.2, 0.15, 0.2, 0.6),
    Signal.ESTOPPED: (0.08, 0.08, 0.08, 0.08, 0.08, 0.08, 0.08, 0.08, 0.08),
}
# SERVOn_FUNCTION values DO_SET_SERVO may drive: disabled, or an RC input passed through.
_FREE = frozenset({0, *range(51, 67)})


def drivable(function: float | None) -> bool:
    """Whether an output of this SERVOn_FUNCTION takes MAV_CMD_DO_SET_SERVO (ref "Lights")."""
    return function is not None and int(function) in _FREE


@dataclass
class LightsStats:
    """For the benchmark: seconds from :meth:`Lights.show` to the vehicle's ACK of the first
    edge, per signal shown; signals dropped as stale."""

    to_ack: list[tuple[Signal, float]] = field(default_factory=list)
    dropped: int = 0


class Lights:
    """Blinks one output. ``send(pwm)`` sends one edge and returns the vehicle's ACK result
    (None: unanswered); it runs on the worker thread only."""

    def __init__(self, send: Callable[[int], int | None]) -> None:
        self._send = send
        self._cond = threading.Condition()
        self._queue: collections.deque[tuple[Signal, float]] = collections.deque()
        self._cut = threading.Event()
        self._closed = False
        self.stats = LightsStats()
        self._thread = threading.Thread(target=self._run, name="robochat-lights", daemon=True)
        self._thread.start()

    def show(self, signal: Signal) -> None:
        """Queue ``signal`` (returns at once; see the module docstring)."""
        with self._cond:
            if self._closed:
                return
            if signal is Signal.ESTOPPED:
                self.stats.dropped += len(self._queue)
                self._queue.clear()
                self._cut.set()
            elif len(self._queue) >= QUEUE:
                self._queue.popleft()
                self.stats.dropped += 1
            self._queue.append((signal, time.perf_counter()))
            self._cond.notify()

    def close(self, timeout: float = 1.0) -> None:
        """Stop the worker and leave the lights off."""
        with self._cond:
            self._closed = True
            self._queue.clear()
            self._cut.set()
            self._cond.notify()
        self._thread.join(timeout)

    def _wait(self, seconds: float) -> bool:
        """Sleep ``seconds`` unless cut short (an e-stop, close); whether it was cut."""
        return self._cut.wait(seconds)

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._queue and not self._closed:
                    self._cond.wait()
                if self._closed:
                    break
                signal, since = self._queue.popleft()
                self._cut.clear()
            try:
                self._pattern(signal, since)
            except Exception:  # noqa: BLE001 - the lights failing must not end the dive
                _log.exception("the lights could not show %s", signal.value)
        try:
            self._send(OFF)
        except Exception:  # noqa: BLE001
            _log.debug("the lights: the last OFF was not sent")

    def _pattern(self, signal: Signal, since: float) -> None:
        on = True
        for k, seconds in enumerate(PATTERNS[signal]):
            result = self._send(ON if on else OFF)
            if k == 0:
                self.stats.to_ack.append((signal, time.perf_counter() - since))
                if result not in (None, mavlink.MAV_RESULT_ACCEPTED):
                    _log.warning("the vehicle refused the lights (ACK %s): no more signals", result)
                    with self._cond:
                        self._closed = True
                    return
            if self._wait(seconds):
                break
            on = not on
        self._send(OFF)
        self._wait(GAP)


def open_lights(link: Any, servo: int, *, system: int, component: int) -> Lights | None:
    """Read ``SERVO<servo>_FUNCTION`` and start :class:`Lights` on that output when it is
    :func:`drivable` (module docstring); None, logged, when it is not or ``servo`` is 0."""
    if servo <= 0:
        _log.info("lights: off (lights_servo=0): the diver gets no lights")
        return None
    name = f"SERVO{servo}_FUNCTION"
    function = link.param(name)
    if not drivable(function):
        _log.warning("lights: %s is %s, not a free output (0, or an RC input 51-66): the firmware drives the"
                     " lights (181/182 Lights1/2 take only the joystick buttons); the diver gets no lights", name,
                     "unreadable" if function is None else f"{function:g}")  # fmt: skip
        return None
    _log.info("lights: driving servo output %d (%s = %g) by MAV_CMD_DO_SET_SERVO, %d-%d us", servo, name,
              function, OFF, ON)  # fmt: skip

    def send(pwm: int) -> int | None:
        result, _sent = link.command(mavlink.MAV_CMD_DO_SET_SERVO, float(servo), float(pwm), timeout=0.25, tries=1)
        return result

    return Lights(send)
