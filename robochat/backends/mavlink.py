"""Drive an ArduSub vehicle (a BlueROV2) over MAVLink: ``--backend mavlink --connect URL``.

It follows the :class:`~robochat.interpreter.Backend` protocol: the constructor touches nothing;
``connect()`` waits for the vehicle's HEARTBEAT (a :class:`LinkError`, exit 2, naming the
endpoint), checks it is a submarine, asks for its telemetry (MAV_CMD_SET_MESSAGE_INTERVAL),
waits for its pre-arm checks and sets ALT_HOLD, checking every COMMAND_ACK; ``perform`` arms
before a program's first action (and leaves it armed between programs) and carries each action
out closed-loop on telemetry; ``stop()`` (any thread) sends neutral at once, disarms (forcing
if it must) and confirms the disarm in HEARTBEAT; ``pose`` is measured, in RoboChat's frame
(:mod:`robochat.backends.frame`). Refusals and NACKs are :class:`VehicleError` (exit 1) naming
the command and the vehicle's reason. What each action does, and how done is decided, is in
docs/mavlink.md. Conventions follow ``../shared/reference/ardusub-mavlink.md`` ("ref").
"""

from __future__ import annotations

import collections
import logging
import math
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

from robochat.errors import ExecutionError, SourceError
from robochat.interpreter.model import ORIGIN, Command, Pose

try:
    from robochat.backends import _mavlink_link as _ml
except ImportError as exc:  # pragma: no cover - exercised without pymavlink only
    if exc.name is None or not exc.name.startswith("pymavlink"):
        raise
    _ml = None  # type: ignore[assignment]
from robochat.backends import _mavlink_actions as _actions
from robochat.backends._mavlink_settings import MavlinkSettings, speed_to_x
from robochat.backends.frame import Frame

__all__ = ["LinkError", "MavlinkBackend", "MavlinkSettings", "VehicleError", "StopReport"]

_log = logging.getLogger("robochat.backends.mavlink")
SUBMARINE, ALT_HOLD, SURFACE, FORCE_DISARM = 12, 2, 9, 21196  # ref "Identity and start-up"
CMD_SET_MODE, CMD_ARM, CMD_INTERVAL, CMD_DIGICAM, CMD_CAPTURE = 176, 400, 511, 203, 2000


class LinkError(SourceError):
    """The vehicle cannot be reached or is not the vehicle we drive (a usage/IO error: exit 2)."""


class VehicleError(ExecutionError):
    """The vehicle refused, NACKed, failed to converge or was lost (exit 1)."""


class _Halted(Exception):
    """stop() was called: the running action returns at once."""


class StopReport:
    """Timings of the last :meth:`MavlinkBackend.stop` (wall s after the call)."""

    def __init__(self) -> None:
        self.ack: float | None = None
        self.disarm_seen: float | None = None
        self.forced = False


class MavlinkBackend:
    """ArduSub over MAVLink. ``MavlinkBackend(connect="tcp:127.0.0.1:5760", take_over=True, ...)``
    or, from the command line, :meth:`from_options`."""

    clock = "real"
    idempotent_connect = True  # the CLI connects it early, the session again: only once happens

    def __init__(self, connect: str | None = None, **settings: Any) -> None:
        if _ml is None:
            raise SourceError("the mavlink backend needs pymavlink: pip install 'robochat[mavlink]'")
        self.settings: MavlinkSettings = (
            connect if isinstance(connect, MavlinkSettings) else MavlinkSettings.from_options(settings, connect)
        )
        self._link: Any = None
        self._halt = threading.Event()
        self._stop_lock = threading.Lock()
        self._we_armed = False
        self._arming = False
        self._arm_pending = True
        self._frame: Frame | None = None
        self._nominal = 0.0  # the heading turns aim at (absolute, so errors do not add up)
        self._resync = True
        self._dr = [0.0, 0.0, 0.0]  # dead reckoning: north, east (m), estimated speed (m/s)
        self._dr_offset: tuple[float, float] | None = None
        self._dr_last: float | None = None
        # Commanded forward speed (m/s) from vehicle time t on, for dead reckoning: telemetry may be
        # read late (a loaded machine, a sped-up SITL), so each message meets the command of its time.
        self._thrusts: collections.deque[tuple[float, float]] = collections.deque([(0.0, 0.0)], maxlen=256)
        self._time_scale = 1.0
        self.last_stop: StopReport | None = None

    @classmethod
    def from_options(cls, options: Mapping[str, Any], *, connect: str | None = None) -> MavlinkBackend:
        return cls(MavlinkSettings.from_options(options, connect))  # type: ignore[arg-type]

    # -- connect / close -----------------------------------------------------------------------
    @property
    def connected(self) -> bool:
        return self._link is not None

    @property
    def time_scale(self) -> float:
        """Vehicle seconds per wall second (a SITL speed-up); the session stamps the trace with it."""
        return self._time_scale

    def connect(self) -> None:
        if self._link is not None:
            return
        st = self.settings
        link = _ml.Link(st.connect, system=st.system, component=st.component, gcs_system=st.gcs_system,
                        pilot_rate=st.pilot_rate)  # fmt: skip
        link.on_attitude = self._reckon
        try:
            link.open()
        except (OSError, ValueError) as exc:
            raise LinkError(f"{st.connect}: cannot open the MAVLink endpoint: {exc}") from None
        try:
            self._link = link
            self._handshake(link)
        except BaseException:
            self._link = None
            link.close()
            raise

    def _handshake(self, link: Any) -> None:
        st, tel = self.settings, link.tel
        if not link.wait(lambda: tel.heartbeat_at > -math.inf or self._halt.is_set(), st.heartbeat_timeout):
            raise LinkError(f"{st.connect}: no HEARTBEAT from system {st.system} within {st.heartbeat_timeout:g} s: "
                            "is the vehicle on, and is this its endpoint?")  # fmt: skip
        self._check_halt("connecting")
        if tel.vehicle_type != SUBMARINE and not st.allow_any_type:
            name = _ml.mavlink.enums["MAV_TYPE"].get(tel.vehicle_type)
            raise LinkError(f"{st.connect}: the vehicle is {name.name if name else tel.vehicle_type}, not a submarine "
                            "(MAV_TYPE_SUBMARINE); --backend-option allow_any_type=1 drives it anyway")  # fmt: skip
        if tel.armed and not st.take_over:
            raise VehicleError(f"{st.connect}: the vehicle is already armed by someone else; disarm it (QGroundControl)"
                               " or take it over with --backend-option take_over=1")  # fmt: skip
        self._we_armed = tel.armed  # taken over: ours to disarm
        link.streaming = True  # neutral pilot input from now on: ALT_HOLD holds still
        for name, hz in (("HEARTBEAT", st.heartbeat_rate), ("ATTITUDE", st.telemetry_rate),
                         ("GLOBAL_POSITION_INT", st.telemetry_rate), ("LOCAL_POSITION_NED", st.telemetry_rate),
                         ("SYS_STATUS", 2.0)):  # fmt: skip
            msgid = getattr(_ml.mavlink, f"MAVLINK_MSG_ID_{name}")
            result, _ = link.command(CMD_INTERVAL, msgid, 1e6 / hz)
            if result != 0:
                _log.warning("MAV_CMD_SET_MESSAGE_INTERVAL %s at %g Hz: %s", name, hz,
                             "no ACK" if result is None else _ml.result_name(result))  # fmt: skip
        # The vehicle clock's rate (SITL may run faster than real time) from a second of telemetry.
        link.wait(lambda: link.clock.span() >= 0.3 or self._halt.is_set(), 3.0)
        rate = link.clock.rate
        self._time_scale = 1.0 if abs(rate - 1.0) < 0.05 else rate
        self._check_halt("connecting")
        ready = _ml.mavlink.MAV_SYS_STATUS_PREARM_CHECK
        if not tel.armed and not self._wait_vehicle(lambda: bool(tel.health & ready), st.ready_timeout):
            self._check_halt("connecting")
            texts = link.texts_since(-math.inf)
            said = f"; the vehicle says: {texts[-1]!r}" if texts else "; it sent no STATUSTEXT saying why"
            raise VehicleError(f"{st.connect}: the vehicle is not ready to arm after {st.ready_timeout:g} s "
                               f"(SYS_STATUS pre-arm check not passed){said}")  # fmt: skip
        self._set_mode(ALT_HOLD, "ALT_HOLD")

    def close(self) -> None:
        link = self._link
        if link is None:
            return
        self._halt.set()
        try:
            link.neutral(hold=True)
            if self._we_armed or self._arming:
                self._disarm(StopReport())
        finally:
            self._link = None
            link.close()

    # -- commands ------------------------------------------------------------------------------
    def _check_halt(self, what: str) -> None:
        if self._halt.is_set():
            if what == "arming":
                raise _Halted
            raise ExecutionError(f"{what} cancelled by stop()")

    def _refused(self, cmd: int, what: str, result: int | None, sent: float) -> VehicleError:
        time.sleep(0.1)  # a STATUSTEXT giving the reason may follow the ACK by a few ms
        texts = self._link.texts_since(sent - 0.05)
        why = f"; the vehicle says: {'; '.join(repr(t) for t in texts[-3:])}" if texts else ""
        answer = "no COMMAND_ACK" if result is None else f"ACKed {_ml.result_name(result)}"
        return VehicleError(f"{what} refused: {_ml.command_name(cmd)} {answer}{why}")

    def _set_mode(self, mode: int, name: str) -> None:
        link = self._link
        result, sent = link.command(CMD_SET_MODE, 1, mode)  # param1 = 1: custom mode (ref "Identity")
        if result != 0:
            raise self._refused(CMD_SET_MODE, f"mode {name} ({mode})", result, sent)
        if not link.wait(lambda: link.tel.mode == mode, 2.0):
            raise VehicleError(f"mode {name} ({mode}): ACKed, but the HEARTBEAT still says mode {link.tel.mode}")

    def _arm(self) -> None:
        link, st = self._link, self.settings
        if link.tel.armed:
            if not self._we_armed and not st.take_over:
                raise VehicleError("the vehicle was armed by someone else; --backend-option take_over=1 to drive it")
            self._we_armed = True
            return
        if link.tel.mode != ALT_HOLD:
            self._set_mode(ALT_HOLD, "ALT_HOLD")
        link.neutral()
        self._arming = True  # a stop() from now on disarms, whatever the HEARTBEAT says yet
        try:
            result, sent = link.command(CMD_ARM, 1)
            if result != 0:
                raise self._refused(CMD_ARM, "arming", result, sent)
            self._we_armed = True  # accepted: ours to disarm, even before a HEARTBEAT shows it
            if not link.wait(lambda: link.tel.armed or self._halt.is_set(), 3.0):
                raise VehicleError("arming: ACKed, but the HEARTBEAT does not show the vehicle armed within 3 s")
            self._check_halt("arming")
        finally:
            self._arming = False

    def _disarm(self, report: StopReport) -> None:
        link, st = self._link, self.settings
        t0 = time.monotonic()
        end = t0 + st.stop_timeout
        result, _ = link.command(CMD_ARM, 0, 0, timeout=min(0.25, st.stop_timeout), tries=1)
        if result != 0:  # refused or unanswered: force it (ref "Identity": param2 = 21196)
            report.forced = True
            result, _ = link.command(CMD_ARM, 0, FORCE_DISARM, timeout=max(0.05, end - time.monotonic()), tries=1)
        if result == 0:
            report.ack = time.monotonic() - t0
        # Confirmed only by a HEARTBEAT sent after the command (an older one may predate the arming).
        if link.wait(lambda: link.tel.heartbeat_at > t0 and not link.tel.armed, max(0.0, end - time.monotonic())):
            report.disarm_seen = time.monotonic() - t0
            self._we_armed = False
        else:
            _log.error("disarm not confirmed in HEARTBEAT within %g s (%s)", st.stop_timeout,
                       "no ACK" if result is None else _ml.result_name(result))  # fmt: skip

    # -- stop / resume -------------------------------------------------------------------------
    def stop(self) -> None:
        """Neutral at once, then disarm and confirm it in HEARTBEAT (bounded by ``stop_timeout``)."""
        self._halt.set()
        link = self._link
        if link is None:
            return
        link.neutral(hold=True)
        self.set_thrust(0.0)
        self._resync = True
        with self._stop_lock:
            self._arm_pending = True
            if self._arming or self._we_armed or (link.tel.armed and self.settings.take_over):
                report = StopReport()
                self._disarm(report)
                self.last_stop = report

    def resume(self) -> None:
        """Before each program: the next action re-arms if a stop disarmed."""
        self._halt.clear()
        if self._link is not None:
            self._link.held = False

    # -- the pose ------------------------------------------------------------------------------
    def _reckon(self, vehicle_s: float, yaw: float) -> None:
        # Dead reckoning for a vehicle without a position estimate: the commanded speed through a
        # first-order lag (spin-up / coasting), along the measured heading. Runs on each ATTITUDE.
        last, self._dr_last = self._dr_last, vehicle_s
        if last is None or not 0 < vehicle_s - last < 1.0:
            return
        dt = vehicle_s - last
        n, e, v = self._dr
        # A copy: the action thread and stop() append while this runs on the receiver thread.
        thrust = next((u for t, u in reversed(tuple(self._thrusts)) if t <= vehicle_s), 0.0)
        speeding = abs(thrust) > abs(v)
        tau = max(0.05, self.settings.spin_up if speeding else self.settings.coast_time)
        v += (thrust - v) * min(1.0, dt / tau)
        r = math.radians(yaw)
        self._dr = [n + v * math.cos(r) * dt, e + v * math.sin(r) * dt, v]

    def _north_east(self) -> tuple[float, float]:
        local = self._link.local() if self.settings.use_position else None
        if local is None:
            return self._dr[0], self._dr[1]
        if self._dr_offset is None:  # the estimate appeared: continue from where we were
            self._dr_offset = (self._dr[0] - local[0], self._dr[1] - local[1])
        n, e = local[0] + self._dr_offset[0], local[1] + self._dr_offset[1]
        self._dr[0], self._dr[1] = n, e
        return n, e

    @property
    def pose(self) -> Pose:
        """The measured pose in RoboChat's frame (ORIGIN before connecting)."""
        link = self._link
        if link is None or math.isnan(link.tel.yaw):
            return ORIGIN
        depth = link.depth()
        depth = 0.0 if math.isnan(depth) else max(0.0, depth)
        if self._frame is None:
            return Pose(0.0, 0.0, depth, 0.0)
        n, e = self._north_east()
        return self._frame.pose(n, e, depth, link.tel.yaw)

    # -- actions -------------------------------------------------------------------------------
    def perform(self, command: Command) -> None:
        if self._halt.is_set():
            return
        if self._link is None:
            self.connect()
        if self._frame is None:
            n, e = self._north_east()
            self._frame = Frame(n, e, self._link.tel.yaw)
        if self._resync:  # after a stop: aim on from where the vehicle is
            self._nominal = self.pose.heading
            self._resync = False
        try:
            self._check()
            if self._arm_pending or not self._link.tel.armed:
                self._arm()
                self._arm_pending = False
            _actions.perform(self, command)
        except _Halted:
            return
        finally:
            if not self._halt.is_set() and self._link is not None:
                self._link.neutral()
                self.set_thrust(0.0)

    def _check(self, action: str = "") -> None:
        """Raise when the action must end: stop(), the link lost, the vehicle disarmed itself."""
        if self._halt.is_set():
            raise _Halted
        link, st = self._link, self.settings
        quiet = time.monotonic() - link.tel.heartbeat_at
        if quiet > st.link_timeout:
            raise VehicleError(f"link lost: no HEARTBEAT from the vehicle for {quiet:.1f} s "
                               f"(limit {st.link_timeout:g} s)")  # fmt: skip
        if self._we_armed and not link.tel.armed:
            self._we_armed = False
            self._arm_pending = True
            texts = link.texts_since(time.monotonic() - 5.0)
            why = f" (the vehicle said: {texts[-1]!r})" if texts else ""
            raise VehicleError(f"the vehicle disarmed itself{' during ' + action if action else ''}{why}")

    def _wait_vehicle(self, done: Callable[[], bool], seconds: float, action: str = "") -> bool:
        """Wait ``seconds`` of vehicle time for ``done()``; False when the time ran out."""
        clock = self._link.clock
        end = clock.now() + seconds
        while True:
            if action:
                self._check(action)
            elif self._halt.is_set():
                return False
            if done():
                return True
            if clock.now() >= end:
                return False
            self._halt.wait(0.02 / max(1.0, clock.rate))

    def set_thrust(self, speed: float) -> None:
        """Note the forward speed commanded from now on (dead reckoning)."""
        link = self._link
        self._thrusts.append((link.clock.now() if link is not None else 0.0, speed))

    def _speed_x(self, speed: float) -> float:
        return speed_to_x(self.settings.thrust_table, speed)
