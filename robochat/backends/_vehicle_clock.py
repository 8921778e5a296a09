"""The vehicle's clock seen from this side of a MAVLink link (:mod:`robochat.backends._mavlink_link`):
``time_boot_ms`` samples extrapolated at the measured rate, never stepping back between reboots."""

from __future__ import annotations

import collections
import math
import threading
import time

__all__ = ["VehicleClock"]


class VehicleClock:
    """The vehicle's clock seen from here: ``now()`` in vehicle seconds, ``rate`` in vehicle
    seconds per wall second (1 for a real vehicle; SITL's speed-up otherwise)."""

    def __init__(self) -> None:
        self._samples: collections.deque[tuple[float, float]] = collections.deque(maxlen=20_000)
        self.rate = 1.0
        # The largest time now() has returned since the vehicle booted: an extrapolation can run
        # ahead of the next sample (a late packet, a rate estimate that is a little high), and a
        # clock that steps back would unsort telemetry and shorten waits on the vehicle's clock.
        self._last = -math.inf
        self._lock = threading.RLock()  # re-entrant: stop() may run in a signal handler on this thread

    def update(self, boot_s: float, wall: float) -> None:
        with self._lock:
            if self._samples and boot_s < self._samples[-1][0] - 1.0:  # the vehicle rebooted
                self._samples.clear()
                self._last = -math.inf
            self._samples.append((boot_s, wall))
            b0, w0 = self._samples[0]
            if wall - w0 >= 0.25 and boot_s > b0:
                self.rate = (boot_s - b0) / (wall - w0)
            while len(self._samples) > 2 and wall - self._samples[0][1] > 3.0:
                self._samples.popleft()

    def span(self) -> float:
        """Wall seconds of samples behind the rate estimate."""
        with self._lock:
            return self._samples[-1][1] - self._samples[0][1] if self._samples else 0.0

    def now(self) -> float:
        """Vehicle seconds, never less than an earlier answer (until the vehicle reboots)."""
        with self._lock:
            if not self._samples:
                return time.monotonic()
            b, w = self._samples[-1]
            self._last = max(self._last, b + (time.monotonic() - w) * self.rate)
            return self._last
