"""The vehicle's own failsafes, read at connect: what a crash of RoboChat would leave.

RoboChat streams MANUAL_CONTROL all the time it is connected. If it dies (killed, crashed, the
laptop's battery), the vehicle keeps the last stick it got (ref "Failsafes": a stick value never
expires by itself) until its own failsafe acts:

* ``FS_PILOT_INPUT`` 2 disarms ``FS_PILOT_TIMEOUT`` s after the last MANUAL_CONTROL (default 2,
  3 s); 1 only goes neutral, and stays armed; 0 does nothing;
* ``FS_GCS_ENABLE`` 2 disarms ``FS_GCS_TIMEOUT`` s after the last GCS heartbeat (default 2, 5 s);
  MANUAL_CONTROL counts as a heartbeat, so it acts no sooner than the pilot-input failsafe.

:func:`judge` turns the parameters into a :class:`FailsafeVerdict` against the profile's limit
(``failsafe_limit``), and :class:`Failsafes` says in words what a crash leaves and when.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

__all__ = ["DEFAULT_PILOT_TIMEOUT", "FAILSAFE_PARAMS", "FailsafeVerdict", "Failsafes", "judge"]

DEFAULT_PILOT_TIMEOUT = 3.0  # the firmware's FS_PILOT_TIMEOUT, when it could not be read (ref "Failsafes")
FAILSAFE_PARAMS = ("FS_PILOT_INPUT", "FS_PILOT_TIMEOUT", "FS_GCS_ENABLE", "FS_GCS_TIMEOUT")
_DISARM = 2  # FS_PILOT_INPUT / FS_GCS_ENABLE value that disarms


class FailsafeVerdict(enum.Enum):
    """What the failsafe parameters mean for a session."""

    OK = "ok"
    """A crash of RoboChat disarms the vehicle within the limit."""
    SLOW = "slow"
    """A crash disarms it, but later than the limit (the firmware's default 3 s against 1 s)."""
    NO_DISARM = "no_disarm"
    """The pilot-input failsafe does not disarm (FS_PILOT_INPUT 0 or 1): arming is refused."""
    UNKNOWN = "unknown"
    """The parameters could not be read: nobody can say what a crash would leave."""


@dataclass(frozen=True)
class Failsafes:
    """The failsafe parameters as read from the vehicle (None: not answered)."""

    pilot_input: int | None = None
    pilot_timeout: float | None = None
    gcs_enable: int | None = None
    gcs_timeout: float | None = None

    @classmethod
    def from_params(cls, values: dict[str, float | None]) -> Failsafes:
        def whole(key: str) -> int | None:
            v = values.get(key)
            return int(v) if v is not None and math.isfinite(v) else None

        def secs(key: str) -> float | None:
            v = values.get(key)
            return float(v) if v is not None and math.isfinite(v) and v >= 0 else None

        return cls(whole("FS_PILOT_INPUT"), secs("FS_PILOT_TIMEOUT"), whole("FS_GCS_ENABLE"), secs("FS_GCS_TIMEOUT"))

    @property
    def known(self) -> bool:
        return self.pilot_input is not None and self.pilot_timeout is not None

    def disarms_after(self) -> float | None:
        """Seconds from the last MANUAL_CONTROL until the vehicle disarms itself; None: never
        (or unknown). MANUAL_CONTROL counts as a GCS heartbeat, so both clocks start together."""
        times = []
        if self.pilot_input == _DISARM and self.pilot_timeout is not None:
            times.append(self.pilot_timeout)
        if self.gcs_enable == _DISARM and self.gcs_timeout is not None:
            times.append(self.gcs_timeout)
        return min(times) if times else None

    def describe(self) -> str:
        """The parameters, as read: ``FS_PILOT_INPUT=2, FS_PILOT_TIMEOUT=3 s, FS_GCS_ENABLE=2``."""

        def show(v: float | None, unit: str = "") -> str:
            return "unread" if v is None else f"{v:g}{unit}"

        return (f"FS_PILOT_INPUT={show(self.pilot_input)}, FS_PILOT_TIMEOUT={show(self.pilot_timeout, ' s')}, "
                f"FS_GCS_ENABLE={show(self.gcs_enable)}")  # fmt: skip

    def after_death(self) -> str:
        """What a crash of RoboChat would leave, in a sentence."""
        if not self.known:
            return ("if RoboChat dies, nobody can say what the vehicle does: its failsafe parameters could not be "
                    f"read ({self.describe()})")  # fmt: skip
        after = self.disarms_after()
        if after is not None:
            return f"if RoboChat dies, the vehicle disarms {after:.1f} s later ({self.describe()})"
        if self.pilot_input == 1:
            return (f"if RoboChat dies, the vehicle keeps its last command for {self.pilot_timeout:.1f} s, then goes "
                    f"neutral and stays armed ({self.describe()})")  # fmt: skip
        return f"if RoboChat dies, the vehicle keeps its last command and stays armed ({self.describe()})"


def judge(fs: Failsafes, limit: float) -> FailsafeVerdict:
    """The verdict on the failsafes against ``limit`` (s, the profile's ``failsafe_limit``)."""
    if not fs.known:
        return FailsafeVerdict.UNKNOWN
    if fs.pilot_input != _DISARM:
        return FailsafeVerdict.NO_DISARM
    after = fs.disarms_after()
    assert after is not None  # pilot_input == 2 with a known timeout
    return FailsafeVerdict.OK if after <= limit + 1e-9 else FailsafeVerdict.SLOW
