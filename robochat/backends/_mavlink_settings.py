"""Settings of the MAVLink backend: ``--backend-option key=value`` or ``[backend.mavlink]``.

Every value is validated (finite, in range) and a bad one names its key. The defaults come
from ``../shared/reference/ardusub-mavlink.md`` (``ref``), measured on ArduSub.
"""

from __future__ import annotations

import importlib.util
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from robochat.backends.loader import BackendOptionError, BackendSpecError, _truth

__all__ = ["FLIGHT_MODES", "MavlinkSettings", "THRUST_TABLE", "check_endpoint", "speed_to_x"]

#: (MANUAL_CONTROL x, steady forward speed m/s) with JS_GAIN_DEFAULT = 0.5 (ref "Moving").
THRUST_TABLE: tuple[tuple[float, float], ...] = ((200, 0.186), (400, 0.392), (600, 0.599), (800, 0.803),
                                                 (1000, 1.008))  # fmt: skip


#: The modes RoboChat can drive in, by ArduSub's names (pymavlink's SUB_MODE_<name>).
FLIGHT_MODES = ("ALT_HOLD", "STABILIZE", "POSHOLD")


@dataclass(frozen=True)
class MavlinkSettings:
    """See docs/mavlink.md for what each does. Times in vehicle seconds unless said."""

    connect: str = "udpin:0.0.0.0:14550"  # the BlueOS / QGroundControl convention
    allow_any_type: bool = False  # drive a vehicle that is not MAV_TYPE_SUBMARINE
    take_over: bool = False  # accept a vehicle someone else armed
    system: int = 1  # the vehicle (ref "Link basics": system 1, component 1)
    component: int = 1
    gcs_system: int = 255  # MANUAL_CONTROL is obeyed only from 255 (ref "Link basics")
    heartbeat_timeout: float = 10.0  # wall s to wait for the vehicle's first HEARTBEAT
    ready_timeout: float = 30.0  # for the pre-arm checks to pass
    link_timeout: float = 2.0  # wall s without HEARTBEAT: link lost
    stop_timeout: float = 1.0  # wall s for stop() to see the disarm in HEARTBEAT
    disarm_deadline: float = 10.0  # wall s close() keeps streaming neutral and retrying the disarm
    heading_timeout: float = 30.0  # s to wait for EKF_STATUS_REPORT to say the heading is valid
    require_heading: bool = True  # never arm before EKF_STATUS_REPORT says EKF_ATTITUDE
    failsafe_limit: float = 1.0  # s: warn when a crash of RoboChat would leave the vehicle armed longer
    allow_no_failsafe: bool = False  # arm although FS_PILOT_INPUT does not disarm (0 or 1)
    set_failsafe: bool = False  # set FS_PILOT_INPUT=2, FS_PILOT_TIMEOUT=failsafe_limit for the session
    pilot_rate: float = 20.0  # Hz of MANUAL_CONTROL (>= 10: the pilot-input failsafe, ref "Failsafes")
    heartbeat_rate: float = 10.0  # Hz of the vehicle's HEARTBEAT we ask for (stop latency, ref "Stop latency")
    telemetry_rate: float = 20.0  # Hz of ATTITUDE, GLOBAL_POSITION_INT, LOCAL_POSITION_NED we ask for
    turn_tolerance: float = 3.0  # deg
    depth_tolerance: float = 0.2  # m
    position_tolerance: float = 0.1  # m, moves closed on LOCAL_POSITION_NED
    turn_r: int = 300  # MANUAL_CONTROL r of a turn (ref "Heading and turning": best at 300)
    correction_r: int = 200  # r of the corrections after it
    turn_lead: float = 0.45  # s: r back to 0 when the angle left <= lead x yaw rate (ref)
    settle_time: float = 2.0  # s at most to let the yaw rate die out after a turn (ref)
    thrust_table: tuple[tuple[float, float], ...] = THRUST_TABLE
    spin_up: float = 0.25  # s lost speeding up, timed moves (ref "Moving")
    coast_time: float = 1.125  # coasting distance / speed: 0.45 m at 0.4 m/s (ref "Moving")
    coast_wait: float = 2.0  # s of coasting let pass after a timed move
    use_position: bool = True  # close moves on LOCAL_POSITION_NED when the vehicle has it
    timeout_factor: float = 3.0  # an action times out after factor x its expected time + margin
    timeout_margin: float = 10.0
    camera: str = "digicam"  # TAKE_PICTURE: digicam (MAV_CMD_DO_DIGICAM_CONTROL) or image_capture
    # The flight mode RoboChat drives in (docs/mavlink.md, "Modes"): ALT_HOLD holds depth and
    # heading; STABILIZE holds the attitude only (no depth actions); POSHOLD also holds position
    # and needs a position estimate (a DVL or GPS), refused at connect without one.
    mode: str = "ALT_HOLD"
    # Hold the planned heading during moves with small yaw corrections (the vehicle alone drifted
    # about 4 deg on forward legs); false leaves the heading to the vehicle's own hold.
    heading_hold: bool = True
    # Pilot takeover (docs/mavlink.md, "Pilot takeover"): another pilot's sticks off neutral end
    # RoboChat's program and leave the vehicle to them; it drives again once their sticks have
    # been neutral (or silent) this long (wall s).
    pilot_takeover: bool = True
    handback_quiet: float = 2.0
    lights_servo: int = 9  # the servo output of the lights the signals blink (ref "Lights"); 0: none

    @classmethod
    def from_options(cls, options: Mapping[str, Any], connect: str | None = None) -> MavlinkSettings:
        known = {f.name: f for f in fields(cls)}
        values: dict[str, Any] = {}
        for key, raw in options.items():
            f = known.get(key)
            if f is None:
                raise BackendOptionError(
                    key, f"unknown option {key!r} of the mavlink backend; known: {', '.join(known)}"
                )
            values[key] = _value(key, raw, getattr(cls, key))
        if connect is not None:  # --connect wins over the profile's connect
            values["connect"] = connect
        url = str(values.get("connect", cls.connect))
        try:
            values["connect"] = check_endpoint(url)
        except ValueError as exc:
            if connect is not None:  # --connect: a usage error of its own
                raise BackendSpecError(f"--connect {url!r}: {exc}") from None
            raise BackendOptionError("connect", f"connect={url!r}: {exc}") from None
        settings = cls(**values)
        settings.check()
        return settings

    def check(self) -> None:
        def need(ok: bool, key: str, what: str) -> None:
            if not ok:
                raise BackendOptionError(key, f"option {key}={getattr(self, key)!r}: expected {what}")

        for key in ("heartbeat_timeout", "ready_timeout", "link_timeout", "stop_timeout", "disarm_deadline",
                    "heading_timeout", "heartbeat_rate",
                    "telemetry_rate", "turn_tolerance", "depth_tolerance", "position_tolerance", "turn_lead",
                    "settle_time", "timeout_factor", "timeout_margin"):  # fmt: skip
            v = getattr(self, key)
            need(math.isfinite(v) and v > 0, key, "a finite number > 0")
        need(math.isfinite(self.handback_quiet) and 0 <= self.handback_quiet <= 60, "handback_quiet",
             "a number of seconds in [0, 60]")  # fmt: skip
        for key in ("spin_up", "coast_time", "coast_wait"):
            v = getattr(self, key)
            need(math.isfinite(v) and 0 <= v <= 60, key, "a number of seconds in [0, 60]")
        # ArduSub documents FS_PILOT_TIMEOUT as 0.1..3 s; below 0.1 s it fires continuously (ref "Failsafes").
        need(math.isfinite(self.failsafe_limit) and 0.1 <= self.failsafe_limit <= 3.0, "failsafe_limit",
             "0.1..3 s (FS_PILOT_TIMEOUT's documented range)")  # fmt: skip
        need(10 <= self.pilot_rate <= 100, "pilot_rate", "10..100 Hz (ArduSub's pilot-input failsafe needs >= 10)")
        for key in ("turn_r", "correction_r"):
            need(100 < getattr(self, key) <= 1000, key, "a MANUAL_CONTROL r in 101..1000")
        for key in ("system", "component", "gcs_system"):
            need(1 <= getattr(self, key) <= 255, key, "a MAVLink id in 1..255")
        need(self.camera in ("digicam", "image_capture"), "camera", "digicam or image_capture")
        need(self.mode in FLIGHT_MODES, "mode", f"one of {', '.join(FLIGHT_MODES)}")
        need(0 <= self.lights_servo <= 16, "lights_servo", "a servo output 1..16, or 0 for no lights")

    def max_speed(self) -> float:
        return self.thrust_table[-1][1]


_NETWORK = ("tcp", "tcpin", "udp", "udpin", "udpout", "udpbcast")
_SERIAL = re.compile(r"^(?P<port>/dev/[^,\s]+|COM\d+)(?:,(?P<baud>[^,]*))?$")
_FORMS = "tcp:HOST:PORT, udpin:HOST:PORT, udpout:HOST:PORT, or a serial port such as /dev/ttyACM0,115200"


def check_endpoint(url: str) -> str:
    """A ``--connect`` string, checked before pymavlink sees it (which would raise an
    OverflowError for port 99999, or a ModuleNotFoundError for a serial port without pyserial):
    ``tcp``/``tcpin``/``udp``/``udpin``/``udpout``/``udpbcast`` with ``HOST:PORT`` (port
    1..65535), or a serial device ``/dev/...`` / ``COMn`` with an optional ``,BAUD``. A
    ValueError says what is wrong."""
    text = url.strip()

    def bad(why: str) -> ValueError:
        return ValueError(f"{why}; expected {_FORMS}")

    if not text:
        raise bad("empty")
    scheme, sep, rest = text.partition(":")
    if sep and scheme.lower() in _NETWORK:
        host, sep, port = rest.rpartition(":")
        if not sep or not host:
            raise bad(f"{scheme} needs HOST:PORT")
        if not port.isdigit() or not 1 <= int(port) <= 65535:
            raise bad(f"the port must be a number in 1..65535, not {port!r}")
        return text
    m = _SERIAL.match(text)
    if m is None:
        raise bad("not a MAVLink endpoint")
    baud = m.group("baud")
    if baud is not None and (not baud.isdigit() or not 50 <= int(baud) <= 10_000_000):
        raise bad(f"the baud rate must be a whole number (e.g. 115200), not {baud!r}")
    if importlib.util.find_spec("serial") is None:
        raise ValueError("a serial port needs pyserial: pip install 'robochat[mavlink]' (or pip install pyserial)")
    return text


def _value(key: str, raw: Any, default: Any) -> Any:
    try:
        if isinstance(default, bool):
            return _truth(raw)
        if isinstance(default, int):
            if isinstance(raw, bool) or (isinstance(raw, float) and not raw.is_integer()):
                raise ValueError("expected a whole number")
            return int(raw)
        if isinstance(default, float):
            if isinstance(raw, bool):
                raise ValueError("expected a number")
            value = float(raw)
            if not math.isfinite(value):
                raise ValueError("expected a finite number")
            return value
        if isinstance(default, tuple):
            return _thrust_table(raw)
        return str(raw)
    except (TypeError, ValueError) as exc:
        raise BackendOptionError(key, f"option {key}={raw!r}: {exc}") from None


def _thrust_table(raw: Any) -> tuple[tuple[float, float], ...]:
    """``[[x, speed], ...]`` (TOML) or ``"x:speed,x:speed"`` (command line): x in 1..1000
    increasing, speed (m/s) finite, positive, increasing."""
    if isinstance(raw, str):
        pairs: list[Any] = [p.split(":") for p in raw.split(",") if p.strip()]
    else:
        pairs = list(raw)
    table: list[tuple[float, float]] = []
    for p in pairs:
        if isinstance(p, str) or len(p) != 2:
            raise ValueError("expected pairs of (MANUAL_CONTROL x, speed m/s), e.g. 200:0.19,400:0.39")
        x, v = float(p[0]), float(p[1])
        if not (math.isfinite(x) and math.isfinite(v) and 0 < x <= 1000 and v > 0):
            raise ValueError(f"pair {x:g}:{v:g}: x must be in 1..1000 and the speed a finite number > 0")
        if table and (x <= table[-1][0] or v <= table[-1][1]):
            raise ValueError("x and speed must both increase from pair to pair")
        table.append((x, v))
    if not table:
        raise ValueError("expected at least one (x, speed) pair")
    return tuple(table)


def speed_to_x(table: tuple[tuple[float, float], ...], speed: float) -> float:
    """The MANUAL_CONTROL x for a steady ``speed`` (m/s, signed): the table read backwards,
    through (0, 0), linear between points, beyond the last point proportionally (capped at 1000)."""
    a = abs(speed)
    x0, v0 = 0.0, 0.0
    for x1, v1 in table:
        if a <= v1:
            return math.copysign(x0 + (x1 - x0) * (a - v0) / (v1 - v0), speed)
        x0, v0 = x1, v1
    return math.copysign(min(1000.0, x0 * a / v0), speed)
