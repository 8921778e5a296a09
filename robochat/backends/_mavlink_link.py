"""The MAVLink link of :mod:`robochat.backends.mavlink`: the connection, its two threads, the
vehicle's telemetry and clock, commands with their ACKs.

* The receiver thread reads every message, keeps the latest telemetry and wakes waiters.
* The sender thread streams MANUAL_CONTROL (the current sticks) at ``pilot_rate`` Hz and our
  GCS HEARTBEAT at 1 Hz, both on the *vehicle's* clock: ArduSub times its failsafes on its own
  clock (ref "Link basics": at 10x speed-up a 1 Hz wall-clock heartbeat tripped the GCS
  failsafe), so a vehicle running faster than real time gets them faster too.
* The vehicle clock is ``time_boot_ms`` of ATTITUDE, GLOBAL_POSITION_INT, LOCAL_POSITION_NED
  and SYSTEM_TIME, extrapolated between messages at the measured rate (vehicle s per wall s):
  :class:`~robochat.backends._vehicle_clock.VehicleClock`.
"""

from __future__ import annotations

import collections
import logging
import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from robochat.backends._vehicle_clock import VehicleClock
from robochat.backends.frame import DEPTH_ONLY, depth_from_relative_alt, wrap360

os.environ.setdefault("MAVLINK20", "1")  # pymavlink speaks MAVLink 1 unless told (ref "Link basics")

from pymavlink import mavutil  # noqa: E402

__all__ = ["Link", "Telemetry", "VehicleClock", "command_name", "result_name"]

_log = logging.getLogger("robochat.backends.mavlink")
mavlink = mavutil.mavlink


def _pymavlink_print(*args: object, **_kw: object) -> None:
    # pymavlink's TCP link print()s its reconnect attempts ("Attempting reconnect", "EOF on TCP
    # socket"), hundreds of lines while a vehicle reboots: they go to the log, not the console.
    _log.debug("pymavlink: %s", " ".join(str(a) for a in args))


mavutil.print = _pymavlink_print  # type: ignore[attr-defined]  # shadows the builtin in that module only
NEUTRAL = (0, 0, 500, 0)  # x, y, z, r: z is 0..1000 with 500 neutral (ref "Moving")
#: A stick further than this from neutral is a pilot's input: past the ESC dead band (|x| < 125
#: moves nothing) and the yaw dead band (r = 100 turns nothing; ref "Moving", "Heading and turning").
PILOT_BAND = 150
_CLOCKED = {"ATTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "SYSTEM_TIME"}


def command_name(cmd: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(cmd)
    return entry.name if entry is not None else f"command {cmd}"


def result_name(result: int) -> str:
    entry = mavlink.enums["MAV_RESULT"].get(result)
    return f"{entry.name} ({result})" if entry is not None else f"result {result}"


@dataclass
class Telemetry:
    """The latest of what the vehicle said (wall times from ``time.monotonic``)."""

    heartbeat_at: float = -math.inf
    vehicle_type: int = -1
    base_mode: int = 0
    mode: int = -1
    yaw: float = math.nan  # compass deg
    yaw_rate: float = 0.0  # deg/s, clockwise
    roll: float = math.nan  # deg (ATTITUDE), for the telemetry
    pitch: float = math.nan
    battery_v: float | None = None  # SYS_STATUS.voltage_battery; None: not reported (UINT16_MAX)
    # Another pilot's MANUAL_CONTROL (QGroundControl's joystick), as a router forwards it to us:
    # (system, component), its sticks (x, y, z, r), when heard and when last off neutral (wall s).
    pilot: tuple[int, int] | None = None
    pilot_sticks: tuple[int, int, int, int] = (0, 0, 500, 0)
    pilot_at: float = -math.inf
    pilot_moved_at: float = -math.inf
    depth_alt: float = math.nan  # -relative_alt, m
    local: tuple[float, float, float, float, float] | None = None  # n, e, d, vn, ve
    local_at: float = -math.inf
    health: int = 0
    photos: int = 0
    ekf_flags: int | None = None  # EKF_STATUS_REPORT.flags, None before the first report
    params: dict[str, float] = field(default_factory=dict)  # PARAM_VALUEs heard

    @property
    def armed(self) -> bool:
        return bool(self.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


class Link:
    """One MAVLink connection to one vehicle (``system``/``component``), from GCS ``gcs_system``."""

    def __init__(self, url: str, *, system: int, component: int, gcs_system: int, pilot_rate: float) -> None:
        self.url, self.system, self.component = url, system, component
        self.gcs_system, self.pilot_rate = gcs_system, pilot_rate
        self.tel = Telemetry()
        self.clock = VehicleClock()
        self.cond = threading.Condition()
        self.texts: collections.deque[tuple[float, str]] = collections.deque(maxlen=50)
        self._waiting: dict[int, collections.deque[list[int | None]]] = collections.defaultdict(collections.deque)
        # Re-entrant: stop() may run in a signal handler that interrupted a send on the same thread.
        self._send_lock = threading.RLock()
        self._sticks = NEUTRAL
        self._depth_target: float | None = None
        self.streaming = False
        self.held = False  # neutral latched by stop() until resume()
        self._closed = threading.Event()
        self._conn: Any = None
        self._threads: list[threading.Thread] = []
        self.on_attitude: Callable[[float, float], None] | None = None  # (vehicle s, yaw deg)

    # -- lifetime ------------------------------------------------------------------------------
    def open(self) -> None:
        kw: dict[str, Any] = {"source_system": self.gcs_system, "source_component": mavlink.MAV_COMP_ID_MISSIONPLANNER,
                              "dialect": "ardupilotmega", "autoreconnect": True}  # fmt: skip
        if self.url.startswith("tcp:"):
            kw["retries"] = 0
        self._conn = mavutil.mavlink_connection(self.url, **kw)
        for name, fn in (("recv", self._receive), ("send", self._stream)):
            t = threading.Thread(target=fn, name=f"robochat-mavlink-{name}", daemon=True)
            t.start()
            self._threads.append(t)

    def close(self) -> None:
        self._closed.set()
        for t in self._threads:
            t.join(2.0)
        self._threads = []
        conn, self._conn = self._conn, None
        if conn is not None:
            try:
                conn.close()
            # pymavlink's TCP link has no socket left after a failed reconnect (the vehicle
            # died): closing it raises AttributeError. There is nothing left to close.
            except (OSError, AttributeError) as exc:
                _log.debug("close: %s", exc)

    # -- receiving ----------------------------------------------------------------------------
    def _receive(self) -> None:
        conn = self._conn
        while not self._closed.is_set():
            try:
                m = conn.recv_match(blocking=True, timeout=0.05)
            # A serial device unplugged, a socket reset, pymavlink's TCP link without a socket
            # between reconnect attempts (AttributeError): the link watch reports the silence.
            except (OSError, ValueError, AttributeError) as exc:
                _log.debug("receive: %s", exc)
                time.sleep(0.05)
                continue
            # A MANUAL_CONTROL heard is another pilot's: a router never sends ours back to us.
            if m is not None and m.get_type() == "MANUAL_CONTROL":
                self._pilot(m, time.monotonic())
                continue
            # Only the autopilot itself: a camera or gimbal of the vehicle (another component)
            # has its own clock and its own attitude.
            if m is None or m.get_srcSystem() != self.system or m.get_srcComponent() != self.component:
                continue
            try:
                self._take(m, time.monotonic())
            except Exception:  # one malformed message must not end the telemetry
                _log.exception("receive: could not take %s", m.get_type())

    def _pilot(self, m: Any, wall: float) -> None:
        sticks = (int(m.x), int(m.y), int(m.z), int(m.r))
        moved = max(abs(sticks[0]), abs(sticks[1]), abs(sticks[3]), abs(sticks[2] - 500)) > PILOT_BAND
        with self.cond:
            tel = self.tel
            tel.pilot, tel.pilot_sticks, tel.pilot_at = (m.get_srcSystem(), m.get_srcComponent()), sticks, wall
            if moved:
                tel.pilot_moved_at = wall
            self.cond.notify_all()

    def _take(self, m: Any, wall: float) -> None:
        kind = m.get_type()
        tel = self.tel
        if kind in _CLOCKED:
            self.clock.update(m.time_boot_ms / 1000.0, wall)
        with self.cond:
            if kind == "HEARTBEAT":
                tel.heartbeat_at, tel.vehicle_type = wall, m.type
                tel.base_mode, tel.mode = m.base_mode, m.custom_mode
            elif kind == "ATTITUDE":
                tel.yaw = wrap360(math.degrees(m.yaw))
                tel.yaw_rate = math.degrees(m.yawspeed)
                tel.roll, tel.pitch = math.degrees(m.roll), math.degrees(m.pitch)
                if self.on_attitude is not None:
                    self.on_attitude(m.time_boot_ms / 1000.0, tel.yaw)
            elif kind == "GLOBAL_POSITION_INT":
                tel.depth_alt = depth_from_relative_alt(m.relative_alt)
            elif kind == "LOCAL_POSITION_NED":
                tel.local, tel.local_at = (m.x, m.y, m.z, m.vx, m.vy), wall
            elif kind == "SYS_STATUS":
                tel.health = m.onboard_control_sensors_health
                tel.battery_v = m.voltage_battery / 1000.0 if m.voltage_battery != 65535 else None
            elif kind == "STATUSTEXT":
                text = m.text if isinstance(m.text, str) else bytes(m.text).decode(errors="replace")
                self.texts.append((wall, text.rstrip("\x00")))
                _log.info("vehicle: %s", text)
            elif kind == "COMMAND_ACK":
                # The vehicle answers commands in order: the oldest waiting one gets this ACK (a
                # disarm sent by stop() while an arm waits must not take the arm's ACK).
                waiting = self._waiting.get(m.command)
                if waiting:
                    waiting.popleft()[0] = m.result
            elif kind == "CAMERA_FEEDBACK":
                tel.photos += 1
            elif kind == "EKF_STATUS_REPORT":
                tel.ekf_flags = m.flags
            elif kind == "PARAM_VALUE":
                name = m.param_id if isinstance(m.param_id, str) else bytes(m.param_id).decode(errors="replace")
                tel.params[name.rstrip("\x00")] = float(m.param_value)
            else:
                return
            self.cond.notify_all()

    def wait(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Wait (wall seconds) until ``predicate()`` holds; checked on every message."""
        end = time.monotonic() + timeout
        with self.cond:
            while not predicate():
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self.cond.wait(min(left, 0.05))
        return True

    def texts_since(self, wall: float) -> list[str]:
        with self.cond:
            return [t for w, t in self.texts if w >= wall]

    def depth(self) -> float:
        """Depth (m, down): LOCAL_POSITION_NED.z with a position estimate (ALT_HOLD's own
        reference, ref "Depth"), else -GLOBAL_POSITION_INT.relative_alt."""
        with self.cond:
            if self.tel.local is not None and time.monotonic() - self.tel.local_at < 1.0:
                return self.tel.local[2]
            return self.tel.depth_alt

    def local(self) -> tuple[float, float, float, float, float] | None:
        """North, east, down, v_north, v_east when the vehicle has a fresh position estimate."""
        with self.cond:
            fresh = self.tel.local is not None and time.monotonic() - self.tel.local_at < 1.0
            return self.tel.local if fresh else None

    # -- sending ------------------------------------------------------------------------------
    def send(self, fn: Callable[[Any], None]) -> None:
        """Send one message (``fn(conn.mav)``), serialised with every other sender."""
        with self._send_lock:
            conn = self._conn
            if conn is None:
                return
            try:
                fn(conn.mav)
            except (OSError, AttributeError) as exc:  # the link is down; the heartbeat watch reports it
                _log.debug("send: %s", exc)

    def command(self, cmd: int, *params: float, timeout: float = 1.5, tries: int = 2,
                cancel: threading.Event | None = None) -> tuple[int | None, float]:  # fmt: skip
        """COMMAND_LONG to the vehicle, re-sent when unanswered; (ACK result or None, sent at).
        ``cancel`` set (the e-stop) ends the wait at once, unanswered."""
        p = (list(params) + [0.0] * 7)[:7]
        sent = time.monotonic()
        ticket: list[int | None] = [None]
        with self.cond:
            self._waiting[cmd].append(ticket)
        for attempt in range(tries):

            def long(m: Any, a: int = attempt) -> None:
                m.command_long_send(self.system, self.component, cmd, a, *p)

            self.send(long)
            if self.wait(lambda: ticket[0] is not None or (cancel is not None and cancel.is_set()), timeout):
                if ticket[0] is not None:
                    return ticket[0], sent
                break
        with self.cond:  # unanswered: it must not take a later command's ACK
            queue = self._waiting[cmd]
            for i, other in enumerate(queue):
                if other is ticket:
                    del queue[i]
                    break
        return ticket[0], sent

    def param(self, name: str, *, timeout: float = 1.0, tries: int = 2,
              cancel: threading.Event | None = None) -> float | None:  # fmt: skip
        """Read one parameter (PARAM_REQUEST_READ, answered by PARAM_VALUE); None unanswered."""
        for _ in range(tries):
            with self.cond:
                self.tel.params.pop(name, None)
            self.send(lambda m: m.param_request_read_send(self.system, self.component, name.encode(), -1))
            done = self.wait(lambda: name in self.tel.params or (cancel is not None and cancel.is_set()), timeout)
            if name in self.tel.params:
                return self.tel.params[name]
            if done:  # cancelled
                break
        return None

    def set_param(self, name: str, value: float, *, timeout: float = 1.0, tries: int = 2) -> bool:
        """PARAM_SET, confirmed by the PARAM_VALUE echo carrying the new value."""
        for _ in range(tries):
            with self.cond:
                self.tel.params.pop(name, None)
            self.send(lambda m: m.param_set_send(self.system, self.component, name.encode(), value,
                                                 mavlink.MAV_PARAM_TYPE_REAL32))  # fmt: skip
            if self.wait(lambda: name in self.tel.params, timeout):
                return abs(self.tel.params[name] - value) < 1e-3
        return False

    def set_sticks(self, x: float = 0, y: float = 0, z: float = 500, r: float = 0) -> None:
        """The pilot input streamed from now on (sent at once when it changes)."""
        if self.held:  # stop() latched neutral: a racing action thread cannot undo it
            x, y, z, r = NEUTRAL
        sticks = (int(max(-1000, min(1000, x))), int(max(-1000, min(1000, y))), int(max(0, min(1000, z))),
                  int(max(-1000, min(1000, r))))  # fmt: skip
        changed = sticks != self._sticks
        self._sticks = sticks
        if changed and self.streaming:
            self._send_sticks(sticks)

    def neutral(self, *, hold: bool = False) -> None:
        """Neutral pilot input at once; ``hold`` latches it until ``held`` is cleared."""
        self.held = self.held or hold
        self._depth_target = None
        self.set_sticks()
        self._send_sticks(NEUTRAL)

    def hold_depth(self, depth: float | None) -> None:
        """Stream an ALT_HOLD depth target at 5 Hz (None: stop); a first target is sent at once,
        a moving one goes with the stream."""
        target = None if self.held else depth
        first = self._depth_target is None
        self._depth_target = target
        if target is not None and first:
            self._send_depth(target)

    def _send_sticks(self, s: tuple[int, int, int, int]) -> None:
        self.send(lambda m: m.manual_control_send(self.system, s[0], s[1], s[2], s[3], 0))

    def _send_depth(self, depth: float) -> None:
        # Only z used (DEPTH_ONLY), alt = -depth; ALT_HOLD takes it as its target (ref "Depth").
        ms = int(self.clock.now() * 1000) & 0xFFFFFFFF
        self.send(lambda m: m.set_position_target_global_int_send(
            ms, self.system, self.component, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, DEPTH_ONLY,
            0, 0, -depth, 0, 0, 0, 0, 0, 0, 0, 0))  # fmt: skip

    def _stream(self) -> None:
        next_mc = next_hb = next_depth = 0.0
        while not self._closed.is_set():
            now = self.clock.now()
            if next_hb > now + 2.0:  # the clock jumped back (first vehicle time, a reboot)
                next_mc = next_hb = next_depth = now
            if now >= next_hb:
                self.send(lambda m: m.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                                     mavlink.MAV_STATE_ACTIVE))  # fmt: skip
                next_hb = now + 1.0
            if self.streaming and now >= next_mc:
                self._send_sticks(self._sticks)
                next_mc = now + 1.0 / self.pilot_rate
            target = self._depth_target
            if target is not None and now >= next_depth:
                self._send_depth(target)
                next_depth = now + 0.2  # re-sent at 5 Hz: one message moves at most 1.1 m (ref "Depth")
            rate = self.clock.rate if self.clock.rate > 0 else 1.0
            until_mc = next_mc - now if self.streaming else 0.2  # no pilot input before streaming
            self._closed.wait(max(0.001, min(until_mc, next_hb - now, 0.2) / rate))
