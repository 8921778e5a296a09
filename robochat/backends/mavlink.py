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
import enum
import logging
import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from robochat.errors import ExecutionError, SourceError
from robochat.interpreter.model import ORIGIN, Command, Pose
from robochat.interpreter.signals import AnswerEvent, SignalEvent

try:
    from robochat.backends import _mavlink_lights as _lights
    from robochat.backends import _mavlink_link as _ml
    from robochat.backends import _mavlink_motion as _motion
    from robochat.backends._mavlink_ids import (  # the ids by their pymavlink names
        ALT_HOLD,  # noqa: F401 - the backend's names, as before (tests compare them)
        CMD_ARM,
        CMD_INTERVAL,
        CMD_SET_MODE,
        EKF_ATTITUDE,
        FORCE_DISARM,
        SUBMARINE,
        mode_id,
        mode_name,
    )
except ImportError as exc:  # pragma: no cover - exercised without pymavlink only
    if exc.name is None or not exc.name.startswith("pymavlink"):
        raise
    _ml = None  # type: ignore[assignment]
    _lights = None  # type: ignore[assignment]
    _motion = None  # type: ignore[assignment]
from robochat.backends import _mavlink_actions as _actions
from robochat.backends._mavlink_errors import PilotTakeover, VehicleError
from robochat.backends._mavlink_failsafe import FAILSAFE_PARAMS, Failsafes, FailsafeVerdict, judge
from robochat.backends._mavlink_settings import MavlinkSettings, speed_to_x
from robochat.backends.frame import Frame

__all__ = ["ArmState", "Failsafes", "LinkError", "MavlinkBackend", "MavlinkSettings", "PilotTakeover", "StopReport",
           "VehicleError"]  # fmt: skip

_log = logging.getLogger("robochat.backends.mavlink")
DEFAULT_PILOT_TIMEOUT = 3.0  # the firmware's FS_PILOT_TIMEOUT, when it could not be read (ref "Failsafes")


class LinkError(SourceError):
    """The vehicle cannot be reached or is not the vehicle we drive (a usage/IO error: exit 2)."""


class _Halted(Exception):
    """stop() was called: the running action returns at once."""


class ArmState(enum.Enum):
    """Who answers for the vehicle being armed (docs/mavlink.md, "The safety contract")."""

    DISARMED = "disarmed"
    """Nothing to do on exit: never armed by us, or a HEARTBEAT after our disarm said disarmed."""
    UNCERTAIN = "uncertain"
    """An ARM sent and not (yet) answered, or a disarm not yet confirmed: treated as armed."""
    ARMED = "armed"
    """The ARM was ACKed or a HEARTBEAT says armed (a vehicle taken over included)."""


@dataclass
class StopReport:
    """How the last disarm of :meth:`MavlinkBackend.stop` or ``close`` went (wall s after the call)."""

    ack: float | None = None
    disarm_seen: float | None = None
    forced: bool = False
    attempts: int = 0
    interrupted: bool = False  # a second signal: no longer waiting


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

    # -- connect / close -----------------------------------------------------------------------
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

    def connect(self) -> None:
        if self._link is not None:
            return
        st = self.settings
        link = _ml.Link(st.connect, system=st.system, component=st.component, gcs_system=st.gcs_system,
                        pilot_rate=st.pilot_rate)  # fmt: skip
        link.on_attitude = self._reckon
        try:
            link.open()
        # OSError: refused, no such device, a name that does not resolve; pymavlink raises
        # others for strings it cannot use: all are the endpoint's fault, none a traceback.
        except Exception as exc:  # noqa: BLE001
            link.close()
            raise LinkError(f"{st.connect}: cannot open the MAVLink endpoint: {exc or type(exc).__name__}") from None
        try:
            self._link = link
            try:
                self._handshake(link)
            except _Halted:
                self._check_halt("connecting")
                raise
            st = self.settings
            self.lights = _lights.open_lights(link, st.lights_servo, system=st.system, component=st.component)
            self.motion = _motion.Motion(lambda r, z: link.set_sticks(z=z, r=r), self._may_answer)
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
        self._arm_state = ArmState.ARMED if tel.armed else ArmState.DISARMED  # taken over: ours to disarm
        link.streaming = True  # neutral pilot input from now on: ALT_HOLD holds still
        self._check_failsafes(link)
        unanswered = False
        for name, hz in (("HEARTBEAT", st.heartbeat_rate), ("ATTITUDE", st.telemetry_rate),
                         ("GLOBAL_POSITION_INT", st.telemetry_rate), ("LOCAL_POSITION_NED", st.telemetry_rate),
                         ("SYS_STATUS", 2.0), ("EKF_STATUS_REPORT", 2.0)):  # fmt: skip
            msgid = getattr(_ml.mavlink, f"MAVLINK_MSG_ID_{name}")
            # An autopilot that ACKed none so far will not ACK the rest: one short try each.
            timeout, tries = (0.3, 1) if unanswered else (1.5, 2)
            result, _ = link.command(CMD_INTERVAL, msgid, 1e6 / hz, timeout=timeout, tries=tries, cancel=self._halt)
            self._check_halt("connecting")
            unanswered = unanswered or result is None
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
        if not tel.armed:
            self._wait_heading()
        self._enter_mode()

    def _enter_mode(self) -> None:
        """The profile's flight mode (``mode``; ALT_HOLD by default). POSHOLD needs the vehicle's
        position estimate: without LOCAL_POSITION_NED it is refused here, plainly, before arming
        (the vehicle would ACK it 4, "requires position"; ref "Identity and start-up")."""
        name = self.settings.mode
        if name == "POSHOLD" and not self._link.wait(lambda: self._link.local() is not None, 3.0):
            raise VehicleError("mode POSHOLD needs a position estimate (a DVL or GPS), and the vehicle reports none "
                               "(no LOCAL_POSITION_NED within 3 s); use mode=ALT_HOLD")  # fmt: skip
        self._set_mode(mode_id(name), name)

    def _heading_valid(self) -> bool:
        flags = self._link.tel.ekf_flags
        return flags is not None and bool(flags & EKF_ATTITUDE)

    def _wait_heading(self) -> None:
        """Wait (``heading_timeout``) until EKF_STATUS_REPORT says the attitude, heading included,
        is valid: armed before the yaw alignment, a vehicle turns the wrong way (ref "Readiness")."""
        st, link = self.settings, self._link
        if not st.require_heading or self._heading_valid():
            return
        _log.warning("waiting up to %g s for the vehicle's heading: EKF_STATUS_REPORT does not say EKF_ATTITUDE "
                     "yet (the compass yaw alignment takes about 5 s after the vehicle boots)",
                     st.heading_timeout)  # fmt: skip
        since = time.monotonic()
        if self._wait_vehicle(self._heading_valid, st.heading_timeout):
            _log.warning("the vehicle's heading is valid (after %.1f s)", time.monotonic() - since)
            return
        if self._halt.is_set():
            raise _Halted
        flags = link.tel.ekf_flags
        if flags is None:
            raise VehicleError(f"{st.connect}: no EKF_STATUS_REPORT from the vehicle within {st.heading_timeout:g} s, "
                               "so nobody can tell whether its heading is valid; RoboChat does not arm on a heading "
                               "it cannot trust (--backend-option require_heading=0 arms anyway)")  # fmt: skip
        texts = link.texts_since(-math.inf)
        said = f"; the vehicle says: {texts[-1]!r}" if texts else ""
        raise VehicleError(f"{st.connect}: the vehicle's heading is not valid after {st.heading_timeout:g} s "
                           f"(EKF_STATUS_REPORT flags 0x{flags:X}, EKF_ATTITUDE not set){said}; RoboChat does not "
                           "arm on an unaligned heading: wait for 'initial yaw alignment complete'")  # fmt: skip

    def _check_failsafes(self, link: Any) -> None:
        """Read the vehicle's failsafe parameters, say what a crash of RoboChat would leave, refuse
        a pilot-input failsafe that does not disarm (``allow_no_failsafe`` overrides) and warn
        when it acts later than ``failsafe_limit``; ``set_failsafe`` sets them for the session."""
        st = self.settings
        values: dict[str, float | None] = {}
        for name in FAILSAFE_PARAMS:  # a vehicle that answered none so far: one short try each
            quick = bool(values) and all(v is None for v in values.values())
            values[name] = link.param(name, timeout=0.3 if quick else 1.0, tries=1 if quick else 2, cancel=self._halt)
            self._check_halt("connecting")
        fs = self.failsafes = Failsafes.from_params(values)
        verdict = judge(fs, st.failsafe_limit)
        if st.set_failsafe and verdict in (FailsafeVerdict.SLOW, FailsafeVerdict.NO_DISARM):
            for name, value in (("FS_PILOT_INPUT", 2.0), ("FS_PILOT_TIMEOUT", st.failsafe_limit)):
                old = values[name]
                if old is None or abs(old - value) < 1e-6:
                    continue
                if not link.set_param(name, value):
                    raise VehicleError(f"{st.connect}: set_failsafe: the vehicle did not take {name}={value:g}")
                self._restore[name] = old
                _log.warning("%s set to %g for this session (was %g); set back when RoboChat closes", name, value, old)
            values.update({name: link.tel.params.get(name) for name in FAILSAFE_PARAMS[:2]})
            fs = self.failsafes = Failsafes.from_params(values)
            verdict = judge(fs, st.failsafe_limit)
        fix_input = ("set FS_PILOT_INPUT to 2 (disarm) in QGroundControl (Vehicle Setup > Parameters), or "
                     "--backend-option set_failsafe=1 sets FS_PILOT_INPUT=2 and "
                     f"FS_PILOT_TIMEOUT={st.failsafe_limit:g} for this session and restores them at the "
                     "end")  # fmt: skip
        if verdict is FailsafeVerdict.NO_DISARM:
            if not st.allow_no_failsafe:
                raise VehicleError(f"{st.connect}: refusing to arm: the pilot-input failsafe does not disarm "
                                   f"(FS_PILOT_INPUT={fs.pilot_input}, 2 disarms): {fs.after_death()}. "
                                   f"To fix it, {fix_input} "
                                   "(--backend-option allow_no_failsafe=1 arms anyway)")  # fmt: skip
            _log.warning("%s (allow_no_failsafe=1)", fs.after_death())
        elif verdict is FailsafeVerdict.SLOW:
            _log.warning("%s, more than the limit of %g s (failsafe_limit). To fix it, set FS_PILOT_TIMEOUT to %g in "
                         "QGroundControl (Vehicle Setup > Parameters), or --backend-option set_failsafe=1 sets it for "
                         "this session and restores it at the end", fs.after_death(), st.failsafe_limit,
                         st.failsafe_limit)  # fmt: skip
        elif verdict is FailsafeVerdict.UNKNOWN:
            _log.warning("%s; on the firmware's defaults it disarms %g s later", fs.after_death(),
                         DEFAULT_PILOT_TIMEOUT)  # fmt: skip
        else:
            _log.info("%s", fs.after_death())

    def _restore_params(self) -> None:
        link, restore, self._restore = self._link, self._restore, {}
        for name, value in restore.items():
            if not link.set_param(name, value, timeout=0.5):
                _log.error("could not set %s back to %g (the link is down?): set it in QGroundControl", name, value)
            else:
                _log.warning("%s set back to %g", name, value)

    def close(self) -> None:
        """Neutral, then disarm what RoboChat armed: neutral keeps streaming and the disarm is
        retried until a HEARTBEAT confirms it or ``disarm_deadline`` (wall s) passes; then a
        :class:`VehicleError` says the vehicle may still be armed and what its failsafe will do."""
        link = self._link
        if link is None:
            return
        self._halt.set()
        motion, self.motion = self.motion, None
        if motion is not None:
            motion.close(timeout=0.0)  # blocked at once, not waited for: the disarm comes first
        lights, self.lights = self.lights, None
        if lights is not None:
            lights.close(timeout=0.0)  # told to stop, not waited for: the disarm comes first
        failure: str | None = None
        try:
            with self._stop_lock:
                if self._pilot_has_it:
                    _log.warning("the pilot (system %s, component %s) has the vehicle: RoboChat leaves it to them, "
                                 "%s", *(link.tel.pilot or ("?", "?")),
                                 "armed" if link.tel.armed else "disarmed")  # fmt: skip
                else:
                    link.neutral(hold=True)
                if self._arm_state is not ArmState.DISARMED and not self._pilot_has_it:
                    report = StopReport()
                    try:
                        self._disarm(report, self.settings.disarm_deadline)
                    except KeyboardInterrupt:  # a second Ctrl-C / signal: stop waiting, say so
                        report.interrupted = True
                    self.last_stop = report
                    if self._arm_state is not ArmState.DISARMED:
                        failure = self._gave_up(report)
                if self._restore:
                    self._restore_params()
        finally:
            self._link = None
            link.close()
        if failure is not None:
            raise VehicleError(failure)

    def _link_state(self, attempts: int | None = None) -> str:
        quiet = time.monotonic() - self._link.tel.heartbeat_at
        if quiet > self.settings.link_timeout:
            return f"the link is down: no HEARTBEAT for {quiet:.1f} s"
        return "the vehicle did not answer the disarm" + (f" ({attempts} tries)" if attempts else "")

    def _gave_up(self, report: StopReport) -> str:
        """The last line when the disarm was not confirmed: plainly, and what happens next."""
        st = self.settings
        why = ("you stopped waiting for the disarm" if report.interrupted else
               f"no HEARTBEAT confirmed the disarm within {st.disarm_deadline:g} s")  # fmt: skip
        link_state = self._link_state(report.attempts)
        fs = self.failsafes
        after = fs.disarms_after()
        if after is not None:
            then = (f"its own failsafe ({fs.describe()}) disarms it {after:.1f} s after the last pilot input it "
                    f"received, so at the latest {after:.1f} s from now")  # fmt: skip
        elif fs.known:
            then = (f"its own failsafe will NOT disarm it ({fs.describe()}): disarm it from QGroundControl or cut "
                    "its power")  # fmt: skip
        else:
            then = (f"its failsafe parameters are unknown; on the firmware's defaults (FS_PILOT_INPUT=2, "
                    f"FS_PILOT_TIMEOUT={DEFAULT_PILOT_TIMEOUT:g} s) it disarms {DEFAULT_PILOT_TIMEOUT:g} s after the "
                    "last pilot input it received")  # fmt: skip
        return f"the vehicle may still be armed: {why} ({link_state}); {then}. Check it in QGroundControl."

    # -- commands ------------------------------------------------------------------------------
    def _check_halt(self, what: str) -> None:
        if self._halt.is_set():
            if what == "arming":
                raise _Halted
            raise ExecutionError(f"{what} to the vehicle stopped by the emergency stop (Ctrl-C, a signal or the "
                                 "ESTOP card); nothing was armed")  # fmt: skip

    def _refused(self, cmd: int, what: str, result: int | None, sent: float) -> VehicleError:
        time.sleep(0.1)  # a STATUSTEXT giving the reason may follow the ACK by a few ms
        texts = self._link.texts_since(sent - 0.05)
        why = f"; the vehicle says: {'; '.join(repr(t) for t in texts[-3:])}" if texts else ""
        answer = "no COMMAND_ACK" if result is None else f"ACKed {_ml.result_name(result)}"
        return VehicleError(f"{what} refused: {_ml.command_name(cmd)} {answer}{why}")

    def _set_mode(self, mode: int, name: str) -> None:
        link = self._link
        # param1 = 1: a custom mode (ref "Identity")
        result, sent = link.command(CMD_SET_MODE, 1, mode, cancel=self._halt)
        if self._halt.is_set() and result is None:
            raise _Halted
        if result != 0:
            raise self._refused(CMD_SET_MODE, f"mode {name} ({mode})", result, sent)
        if not link.wait(lambda: link.tel.mode == mode, 2.0):
            raise VehicleError(f"mode {name} ({mode}): ACKed, but the HEARTBEAT still says mode {link.tel.mode}")

    def _arm(self) -> None:
        link, st, tel = self._link, self.settings, self._link.tel
        if tel.armed:
            if self._arm_state is ArmState.DISARMED and not st.take_over:
                raise VehicleError("the vehicle was armed by someone else; --backend-option take_over=1 to drive it")
            self._arm_state = ArmState.ARMED
            return
        if st.require_heading and not self._heading_valid():
            self._wait_heading()  # the EKF reset its yaw since connect: never arm on it
        if tel.mode != mode_id(st.mode):
            self._set_mode(mode_id(st.mode), st.mode)
        link.neutral()
        # From the ARM on, RoboChat answers for the vehicle until a HEARTBEAT says disarmed:
        # every way out (a refusal, a lost ACK, a stop) goes through neutral and a disarm.
        self._arm_state = ArmState.UNCERTAIN
        result, sent = link.command(CMD_ARM, 1, cancel=self._halt)
        self._check_halt("arming")
        if result is None:
            # A lossy tether can lose the ACK of an ARM the vehicle obeyed: the HEARTBEAT decides.
            if not link.wait(lambda: (tel.heartbeat_at > sent and tel.armed) or self._halt.is_set(), 1.5):
                raise VehicleError("arming: no COMMAND_ACK for MAV_CMD_COMPONENT_ARM_DISARM and no HEARTBEAT showing "
                                   "the vehicle armed; it may have armed, so it is being disarmed")  # fmt: skip
            self._check_halt("arming")
            _log.warning("arming: the COMMAND_ACK was lost, but the HEARTBEAT says armed: carrying on")
        elif result != 0:
            raise self._refused(CMD_ARM, "arming", result, sent)
        elif not link.wait(lambda: tel.armed or self._halt.is_set(), 3.0):
            raise VehicleError("arming: ACKed, but the HEARTBEAT does not show the vehicle armed within 3 s")
        self._check_halt("arming")
        self._arm_state = ArmState.ARMED

    def _disarm(self, report: StopReport, deadline: float) -> None:
        """Disarm until a HEARTBEAT confirms it or ``deadline`` wall seconds pass: neutral is
        re-sent (and keeps streaming), the disarm re-sent, forced once refused or unanswered."""
        link, tel = self._link, self._link.tel
        t0 = time.monotonic()
        end = t0 + deadline
        self._arm_state = ArmState.UNCERTAIN  # until a HEARTBEAT says otherwise

        def disarmed() -> bool:
            # Only a HEARTBEAT received after the first disarm (an older one may predate the arming).
            return tel.heartbeat_at > t0 and not tel.armed

        result: int | None = None
        while True:
            link.neutral(hold=True)
            left = end - time.monotonic()
            param2 = FORCE_DISARM if report.forced else 0  # ref "Identity": force with 21196
            result, _ = link.command(CMD_ARM, 0, param2, timeout=max(0.05, min(0.25, left)), tries=1)
            report.attempts += 1
            if result == 0 and report.ack is None:
                report.ack = time.monotonic() - t0
            if result != 0 and not report.forced:  # refused or unanswered: force it at once
                report.forced = True
                if time.monotonic() < end:
                    continue
            if link.wait(disarmed, max(0.0, min(0.5, end - time.monotonic()))):
                report.disarm_seen = time.monotonic() - t0
                self._arm_state = ArmState.DISARMED
                return
            if time.monotonic() >= end:
                break
            if report.attempts == 2 and deadline > self.settings.stop_timeout:  # say why we wait
                _log.warning("the disarm is not confirmed yet (%s): streaming neutral and retrying it for up to %g s; "
                             "Ctrl-C again stops waiting", self._link_state(), deadline)  # fmt: skip
        _log.error("disarm not confirmed in HEARTBEAT within %g s (%d tries, last: %s)", deadline, report.attempts,
                   "no ACK" if result is None else _ml.result_name(result))  # fmt: skip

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
