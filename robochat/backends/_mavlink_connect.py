"""Connecting the MAVLink backend and making the vehicle ready: the HEARTBEAT, the vehicle's
type and who armed it, its failsafe parameters, its telemetry rates and clock, its pre-arm checks,
a valid heading and the profile's flight mode (ref ``../shared/reference/ardusub-mavlink.md``,
"Identity and start-up", "Failsafes", "Readiness before arming").

:class:`Connecting` is a part of :class:`~robochat.backends.mavlink.MavlinkBackend`, which owns
the link and the state these methods read and set (declared below)."""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

from robochat.backends._mavlink_arming import ArmState
from robochat.backends._mavlink_errors import LinkError, VehicleError, _Halted
from robochat.backends._mavlink_failsafe import (
    DEFAULT_PILOT_TIMEOUT,
    FAILSAFE_PARAMS,
    Failsafes,
    FailsafeVerdict,
    judge,
)
from robochat.backends._mavlink_settings import MavlinkSettings

# pymavlink (the robochat[mavlink] extra): without it the backend's constructor says so, and
# nothing here runs.
try:
    from robochat.backends import _mavlink_lights as _lights
    from robochat.backends import _mavlink_link as _ml
    from robochat.backends import _mavlink_motion as _motion
    from robochat.backends._mavlink_ids import CMD_INTERVAL, CMD_SET_MODE, EKF_ATTITUDE, SUBMARINE, mode_id
except ImportError as exc:  # pragma: no cover - exercised without pymavlink only
    if exc.name is None or not exc.name.startswith("pymavlink"):
        raise

__all__ = ["Connecting"]

_log = logging.getLogger("robochat.backends.mavlink")


class Connecting:
    """``connect()`` and what it waits for; ``_set_mode`` (also used when arming)."""

    settings: MavlinkSettings
    failsafes: Failsafes
    lights: Any
    motion: Any
    _link: Any
    _halt: threading.Event
    _arm_state: ArmState
    _restore: dict[str, float]
    _time_scale: float
    _reckon: Callable[[float, float], None]
    _may_answer: Callable[[], bool]
    _check_halt: Callable[[str], None]
    _wait_vehicle: Callable[..., bool]
    _refused: Callable[[int, str, int | None, float], VehicleError]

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
