"""Arming and disarming the vehicle, and closing the MAVLink backend: who answers for the vehicle
being armed (:class:`ArmState`), the ARM checked in HEARTBEAT, the disarm retried (forced once
refused) until a HEARTBEAT confirms it, and what ``close()`` says when none did (docs/mavlink.md,
"The safety contract"; ref ``../shared/reference/ardusub-mavlink.md``, "Identity", "Stop latency").

:class:`Arming` is a part of :class:`~robochat.backends.mavlink.MavlinkBackend`, which owns the
link and the state these methods read and set (declared below)."""

from __future__ import annotations

import enum
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from robochat.backends._mavlink_errors import VehicleError, _Halted
from robochat.backends._mavlink_failsafe import DEFAULT_PILOT_TIMEOUT, Failsafes
from robochat.backends._mavlink_settings import MavlinkSettings
from robochat.errors import ExecutionError

# pymavlink (the robochat[mavlink] extra): without it the backend's constructor says so, and
# nothing here runs.
try:
    from robochat.backends import _mavlink_link as _ml
    from robochat.backends._mavlink_ids import CMD_ARM, FORCE_DISARM, mode_id
except ImportError as exc:  # pragma: no cover - exercised without pymavlink only
    if exc.name is None or not exc.name.startswith("pymavlink"):
        raise

__all__ = ["ArmState", "Arming", "StopReport"]

_log = logging.getLogger("robochat.backends.mavlink")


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


class Arming:
    """``close()``, the ARM, the disarm and the commands' refusals."""

    settings: MavlinkSettings
    failsafes: Failsafes
    lights: Any
    motion: Any
    last_stop: StopReport | None
    _link: Any
    _halt: threading.Event
    _stop_lock: threading.RLock
    _arm_state: ArmState
    _restore: dict[str, float]
    _pilot_has_it: bool
    _heading_valid: Callable[[], bool]
    _wait_heading: Callable[[], None]
    _set_mode: Callable[[int, str], None]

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
            try:
                failure = self._close_locked(link)
            except KeyboardInterrupt:
                # A second Ctrl-C / signal anywhere on the way (waiting for the stop thread's lock,
                # restoring parameters): stop waiting, and say so if the disarm is not confirmed.
                report = StopReport(interrupted=True)
                self.last_stop = report
                if self._arm_state is not ArmState.DISARMED and not self._pilot_has_it:
                    failure = self._gave_up(report)
        finally:
            self._link = None
            link.close()
        if failure is not None:
            raise VehicleError(failure)

    def _close_locked(self, link: Any) -> str | None:
        """Under the stop lock: neutral, the disarm, the parameters back; the failure to report."""
        failure: str | None = None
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
        return failure

    def _restore_params(self) -> None:
        link, restore, self._restore = self._link, self._restore, {}
        for name, value in restore.items():
            if not link.set_param(name, value, timeout=0.5):
                _log.error("could not set %s back to %g (the link is down?): set it in QGroundControl", name, value)
            else:
                _log.warning("%s set back to %g", name, value)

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
