"""Drive an ArduSub vehicle (a BlueROV2) over MAVLink: ``--backend mavlink --connect URL``.

It follows the :class:`~robochat.interpreter.Backend` protocol: the constructor touches nothing;
``connect()`` waits for the vehicle's HEARTBEAT (a :class:`LinkError`, exit 2, naming the
endpoint), checks it is a submarine, reads its failsafe parameters (refusing a vehicle whose
pilot-input failsafe does not disarm), asks for its telemetry (MAV_CMD_SET_MESSAGE_INTERVAL),
waits for its pre-arm checks and for a valid heading (EKF_STATUS_REPORT) and sets ALT_HOLD,
checking every COMMAND_ACK; ``perform`` arms before a program's first action (and leaves it
armed between programs) and carries each action out closed-loop on telemetry; ``stop()`` (any
thread) sends neutral at once, disarms (forcing if it must) and confirms the disarm in
HEARTBEAT; ``close()`` keeps streaming neutral and retrying the disarm until a HEARTBEAT
confirms it or ``disarm_deadline`` passes, and then raises a :class:`VehicleError` saying the
vehicle may still be armed and what its own failsafe will do (the safety contract of
docs/mavlink.md); ``pose`` is measured, in RoboChat's frame (:mod:`robochat.backends.frame`).
Refusals and NACKs are :class:`VehicleError` (exit 1) naming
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

from robochat.errors import SourceError
from robochat.interpreter.model import ORIGIN, Command, Pose
from robochat.interpreter.signals import AnswerEvent, SignalEvent

try:
    from robochat.backends import _mavlink_lights as _lights
    from robochat.backends import _mavlink_link as _ml
    from robochat.backends import _mavlink_motion as _motion
    from robochat.backends._mavlink_ids import (  # noqa: F401 - the backend's names, as before (tests compare them)
        ALT_HOLD,
        FORCE_DISARM,
        SUBMARINE,
        mode_name,
    )
except ImportError as exc:  # pragma: no cover - exercised without pymavlink only
    if exc.name is None or not exc.name.startswith("pymavlink"):
        raise
    _ml = None  # type: ignore[assignment]
    _lights = None  # type: ignore[assignment]
    _motion = None  # type: ignore[assignment]
from robochat.backends import _mavlink_actions as _actions
from robochat.backends._mavlink_arming import Arming, ArmState, StopReport
from robochat.backends._mavlink_connect import Connecting
from robochat.backends._mavlink_errors import LinkError, PilotTakeover, VehicleError, _Halted
from robochat.backends._mavlink_failsafe import Failsafes
from robochat.backends._mavlink_settings import MavlinkSettings, speed_to_x
from robochat.backends.frame import Frame

__all__ = ["ArmState", "Failsafes", "LinkError", "MavlinkBackend", "MavlinkSettings", "PilotTakeover", "StopReport",
           "VehicleError"]  # fmt: skip

_log = logging.getLogger("robochat.backends.mavlink")


class MavlinkBackend(Connecting, Arming):
    """ArduSub over MAVLink. ``MavlinkBackend(connect="tcp:127.0.0.1:5760", take_over=True, ...)``
    or, from the command line, :meth:`from_options`.

    It owns the link (``_link``) and the state below; ``connect()`` and readiness are in
    :class:`~robochat.backends._mavlink_connect.Connecting`, arming, disarming and ``close()`` in
    :class:`~robochat.backends._mavlink_arming.Arming`, the actions in :mod:`._mavlink_actions`;
    the stop, the pose and the checks each action makes are here."""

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
        self._stop_lock = threading.RLock()  # RLock: a signal handler may stop() while close() disarms
        self._arm_state = ArmState.DISARMED
        self._arm_pending = True
        self.failsafes = Failsafes()  # as read at connect
        self._restore: dict[str, float] = {}  # parameters set for the session, with their old values
        self._pilot_has_it = False  # a pilot took over: RoboChat sends no sticks, stops nothing
        self._pilot_warned = False
        self._driving_since = math.inf  # wall s: a pilot's input after this is a takeover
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
        self.lights: _lights.Lights | None = None  # the signals' blinker (issue 21), from connect
        self.motion: _motion.Motion | None = None  # motion answers (issue 21), from connect

    @classmethod
    def from_options(cls, options: Mapping[str, Any], *, connect: str | None = None) -> MavlinkBackend:
        return cls(MavlinkSettings.from_options(options, connect))  # type: ignore[arg-type]

    # -- state -----------------------------------------------------------------------------------
    @property
    def connected(self) -> bool:
        return self._link is not None

    @property
    def arm_state(self) -> ArmState:
        return self._arm_state

    @property
    def _we_armed(self) -> bool:  # the vehicle is ours to disarm (kept for the benchmarks)
        return self._arm_state is not ArmState.DISARMED

    @property
    def pose_source(self) -> str:
        """``measured`` when x and y come from the vehicle's position estimate, ``dead-reckoned``
        when they are integrated from the commanded speed (heading and depth are always measured)."""
        link = self._link
        if link is not None and self.settings.use_position and link.local() is not None:
            return "measured"
        return "dead-reckoned"

    def telemetry(self) -> dict[str, Any]:
        """What the vehicle last said, for the telemetry samples (robochat.interpreter.telemetry)."""
        link = self._link
        if link is None:
            return {}
        tel = link.tel
        mode = mode_name(tel.mode) if tel.mode >= 0 else None
        return {"roll": tel.roll, "pitch": tel.pitch, "yaw": tel.yaw, "mode": mode, "armed": tel.armed,
                "battery_v": tel.battery_v, "vehicle_t": link.clock.now()}  # fmt: skip

    @property
    def time_scale(self) -> float:
        """Vehicle seconds per wall second (a SITL speed-up); the session stamps the trace with it."""
        return self._time_scale

    # -- stop / resume -------------------------------------------------------------------------
    def feedback(self, event: object) -> None:
        """A signal to the diver blinks the lights (:mod:`._mavlink_lights`): queued for the
        lights' own thread, so it never delays an action or the e-stop. Other events: nothing."""
        lights, motion = self.lights, self.motion
        if lights is not None and isinstance(event, SignalEvent):
            lights.show(event.signal)
        elif motion is not None and isinstance(event, AnswerEvent):
            motion.answer(event.answer)  # queued: made only while idle and armed (_mavlink_motion)

    def _may_answer(self) -> bool:
        """Whether a motion answer may move the vehicle now: armed by RoboChat (it never arms to
        answer), no stop latched, no pilot in charge."""
        link = self._link
        return (link is not None and self._arm_state is ArmState.ARMED and link.tel.armed and not link.held
                and link.streaming and not self._halt.is_set() and not self._pilot_has_it)  # fmt: skip

    def stop(self) -> None:
        """Neutral at once, then disarm and confirm it in HEARTBEAT (bounded by ``stop_timeout``)."""
        self._halt.set()
        motion = self.motion
        if motion is not None:
            motion.block()  # at most one stick message in flight: then the neutral below is the last
        link = self._link
        if link is None:
            return
        if self._pilot_has_it:  # the pilot flies it: no neutral to fight their sticks, no disarm
            self.set_thrust(0.0)
            self._resync = True
            return
        link.neutral(hold=True)
        self.set_thrust(0.0)
        self._resync = True
        with self._stop_lock:
            if self._link is not link:  # closed while we waited: close() disarmed, or said it may not have
                return
            self._arm_pending = True
            if self._arm_state is not ArmState.DISARMED or (link.tel.armed and self.settings.take_over):
                report = StopReport()
                self._disarm(report, self.settings.stop_timeout)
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
        motion = self.motion
        if motion is not None:
            motion.block()  # a motion answer under way ends here: the action has the sticks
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
            if self._pilot_has_it:
                self._hand_back()
            self._driving_since = time.monotonic()
            self._warn_other_pilot()
            self._check()
            if self._arm_pending or not self._link.tel.armed:
                self._arm()
                self._arm_pending = False
            _actions.perform(self, command)
        except _Halted:
            return
        finally:
            if not self._halt.is_set() and self._link is not None and not self._pilot_has_it:
                self._link.neutral()
                self.set_thrust(0.0)

    def _warn_other_pilot(self) -> None:
        tel = self._link.tel
        if tel.pilot is not None and time.monotonic() - tel.pilot_at < 1.0 and not self._pilot_warned:
            self._pilot_warned = True  # once a session: its neutral sticks mix with ours
            _log.warning("another pilot (system %s, component %s) is sending MANUAL_CONTROL: the vehicle mixes its "
                         "neutral sticks with RoboChat's and moves slower (docs/mavlink.md, \"Pilot takeover\"); "
                         "moving them takes the vehicle over", *tel.pilot)  # fmt: skip

    def _hand_back(self) -> None:
        """After a takeover: drive again only once the pilot's sticks have been neutral (or
        silent) for ``handback_quiet`` s; the vehicle is then RoboChat's again, armed or not."""
        link, st = self._link, self.settings
        quiet = time.monotonic() - link.tel.pilot_moved_at
        if quiet < st.handback_quiet:
            raise PilotTakeover(f"the pilot still has the vehicle (sticks moved {quiet:.1f} s ago): hand it back by "
                                f"leaving the sticks neutral for {st.handback_quiet:g} s, then run again")  # fmt: skip
        self._pilot_has_it = False
        self._arm_state = ArmState.ARMED if link.tel.armed else ArmState.DISARMED
        self._arm_pending = True
        self._resync = True
        link.streaming = True
        _log.warning("the pilot handed the vehicle back: RoboChat drives it again")

    def _check(self, action: str = "") -> None:
        """Raise when the action must end: stop(), the link lost, the vehicle disarmed itself."""
        if self._halt.is_set():
            raise _Halted
        link, st = self._link, self.settings
        quiet = time.monotonic() - link.tel.heartbeat_at
        if quiet > st.link_timeout:
            raise VehicleError(f"link lost: no HEARTBEAT from the vehicle for {quiet:.1f} s "
                               f"(limit {st.link_timeout:g} s)")  # fmt: skip
        if st.pilot_takeover and link.tel.pilot_moved_at > self._driving_since:
            # Another pilot's sticks: stop sending ours at once and leave the vehicle to them.
            self._pilot_has_it = True
            link.streaming = False
            src = link.tel.pilot or ("?", "?")
            raise PilotTakeover(f"pilot takeover: system {src[0]} component {src[1]} moved the sticks "
                                f"{link.tel.pilot_sticks}{' during ' + action if action else ''}; the vehicle is "
                                "theirs (left armed). Hand it back: sticks neutral, then run again")  # fmt: skip
        if self._arm_state is ArmState.ARMED and not link.tel.armed:
            self._arm_state = ArmState.DISARMED  # the HEARTBEAT says so: nothing left to disarm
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

    # -- what the actions use (robochat.backends._mavlink_actions.ActionHost) -------------------
    @property
    def link(self) -> Any:
        """The open link (None before connect)."""
        return self._link

    @property
    def frame(self) -> Frame | None:
        return self._frame

    @property
    def nominal(self) -> float:
        return self._nominal

    @nominal.setter
    def nominal(self, value: float) -> None:
        self._nominal = value

    def wait_vehicle(self, done: Callable[[], bool], seconds: float, action: str = "") -> bool:
        return self._wait_vehicle(done, seconds, action)

    def speed_x(self, speed: float) -> float:
        return self._speed_x(speed)

    def set_mode(self, mode: int, name: str) -> None:
        self._set_mode(mode, name)

    def enter_mode(self) -> None:
        self._enter_mode()

    def refused(self, cmd: int, what: str, result: int | None, sent: float) -> VehicleError:
        return self._refused(cmd, what, result, sent)
