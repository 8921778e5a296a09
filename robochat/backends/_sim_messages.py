"""What the simulated vehicle does with a message it hears, as ArduSub does (ref
``../shared/reference/ardusub-mavlink.md``, by section): pilot input, COMMAND_LONG and its
COMMAND_ACK, SET_MODE, parameters, the depth target, the lights' buttons and the camera.

:class:`MessagesIn` is a part of :class:`~robochat.backends.mavlink_sim.VehicleSimulator`, which
owns the state, the wire and the clock; these methods run on its thread, under its lock."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

from robochat.backends._mavlink_ids import ALT_HOLD, FORCE_DISARM
from robochat.backends._mavlink_lights import (
    BRIGHTER_BUTTON,
    DIMMER_BUTTON,
    LIGHTS1,
    LIGHTS2,
    LIGHTS_OUTPUT,
    OFF,
    ON,
    RCIN9,
)
from robochat.backends._sim_model import DEFAULT_RATES, DEPTH_ONLY, MODES, SimConfig, State

__all__ = ["MessagesIn"]


class MessagesIn:
    """The vehicle's answers to what it hears (the simulator's own attributes, declared here)."""

    s: State
    config: SimConfig
    params: dict[str, float]
    lost_acks: set[int]
    unanswered: set[int]
    received: dict[str, int]
    manual: list[tuple[float, int, int, int, int, int]]
    rates: dict[int, float]
    _due: dict[int, float]
    _enc: Any
    _send: Callable[[Any], None]
    _say: Callable[..., None]
    _set_mode: Callable[[int], None]
    _disarm: Callable[[str], None]

    def _handle(self, m: Any) -> None:
        kind = m.get_type()
        self.received[kind] = self.received.get(kind, 0) + 1
        src = m.get_srcSystem()
        s = self.s
        if kind == "HEARTBEAT" and src == 255:
            s.last_gcs = s.t
        elif kind == "MANUAL_CONTROL" and m.target == 1:
            self.manual.append((s.t, src, m.x, m.y, m.z, m.r))
            if src == 255:  # MANUAL_CONTROL is obeyed only from MAV_GCS_SYSID (ref "Link basics")
                s.sticks = (m.x, m.y, m.z, m.r)
                s.last_mc = s.last_gcs = s.t
                self._buttons(int(m.buttons))
        elif kind == "COMMAND_LONG" and m.target_system == 1 and m.target_component in (0, 1):
            if m.command in self.unanswered:
                return
            result = self._command(m)
            if m.command in self.lost_acks:
                return
            self._send(self._enc.command_ack_encode(m.command, result, 0, 0, src, m.get_srcComponent()))
            if m.command in (mav.MAV_CMD_DO_DIGICAM_CONTROL, mav.MAV_CMD_IMAGE_START_CAPTURE) and result == 0:
                self._photo()
        elif kind == "SET_MODE" and m.target_system == 1:
            if m.custom_mode in MODES and self._mode_allowed(m.custom_mode):
                self._set_mode(m.custom_mode)
        elif kind in ("PARAM_REQUEST_READ", "PARAM_SET") and m.target_system == 1:
            self._param(m, kind == "PARAM_SET")
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT" and m.target_system == 1:
            if s.mode == ALT_HOLD and m.type_mask == DEPTH_ONLY:
                # One message moves the target at most about 1.1 m (ref "Depth").
                s.target = max(0.0, min(s.d + 1.1, max(s.d - 1.1, -m.alt)))

    def _param(self, m: Any, setting: bool) -> None:
        name = m.param_id if isinstance(m.param_id, str) else bytes(m.param_id).decode(errors="replace")
        name = name.rstrip("\x00")
        names = list(self.params)
        if not setting and m.param_index >= 0:
            name = names[m.param_index] if m.param_index < len(names) else ""
        if name not in self.params:
            return  # ArduPilot does not answer an unknown parameter
        if setting:
            self.params[name] = float(m.param_value)
        self._send(self._enc.param_value_encode(name.encode(), self.params[name], mav.MAV_PARAM_TYPE_REAL32,
                                                len(names), names.index(name)))  # fmt: skip

    def _mode_allowed(self, mode: int) -> bool:
        if mode in self.config.refuse_modes or mode == 3:  # AUTO: no mission
            return False
        return mode not in (4, 16) or self.s.t >= self.config.position_after

    def _command(self, m: Any) -> int:
        s, cfg = self.s, self.config
        if m.command == mav.MAV_CMD_DO_SET_MODE:
            mode = int(m.param2)
            if mode not in MODES or not self._mode_allowed(mode):
                if mode in (4, 16):
                    self._say(f"Mode change failed: {MODES[mode]} requires position", mav.MAV_SEVERITY_WARNING)
                elif mode in MODES:
                    self._say(f"Mode change failed: {MODES[mode]}", mav.MAV_SEVERITY_WARNING)
                return mav.MAV_RESULT_FAILED
            self._set_mode(mode)
            return mav.MAV_RESULT_ACCEPTED
        if m.command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            if m.param1 == 1:
                if s.armed:
                    return mav.MAV_RESULT_ACCEPTED
                if s.t < cfg.ready_after or cfg.arm_refusal:
                    self._say(cfg.arm_refusal or "Arm: Battery 1 unhealthy", mav.MAV_SEVERITY_CRITICAL)
                    return mav.MAV_RESULT_FAILED
                s.armed, s.armed_at = True, s.t
                self._say("Arming motors")
                return mav.MAV_RESULT_ACCEPTED
            if s.armed and cfg.disarm_needs_force and int(m.param2) != FORCE_DISARM:
                return mav.MAV_RESULT_FAILED
            if s.armed:
                self._disarm("Disarming motors")
            return mav.MAV_RESULT_ACCEPTED
        if m.command == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            msgid, interval = int(m.param1), m.param2
            if interval < 0:
                self.rates.pop(msgid, None)
            elif interval == 0:
                name = mav.mavlink_map[msgid].msgname if msgid in mav.mavlink_map else ""
                if name in DEFAULT_RATES:
                    self.rates[msgid] = 1.0 / DEFAULT_RATES[name]
            else:
                self.rates[msgid] = interval / 1e6
            self._due[msgid] = s.t
            return mav.MAV_RESULT_ACCEPTED
        if m.command == mav.MAV_CMD_DO_SET_SERVO:
            # Output 9 (the lights): taken while it passes RC input 9 through (59, the default)
            # and held; Lights1/2 (181/182) own it (ref "Lights").
            if int(m.param1) != LIGHTS_OUTPUT:
                return mav.MAV_RESULT_ACCEPTED  # no other output is simulated
            if int(self.params.get("SERVO9_FUNCTION", RCIN9)) in (LIGHTS1, LIGHTS2):
                self._say("ServoRelayEvent: Channel 9 is already in use", mav.MAV_SEVERITY_WARNING)
                return mav.MAV_RESULT_FAILED
            s.servo9 = int(m.param2)
            return mav.MAV_RESULT_ACCEPTED
        if m.command == mav.MAV_CMD_DO_DIGICAM_CONTROL:
            return mav.MAV_RESULT_ACCEPTED  # ACKed 0 even without a camera (ref "Camera")
        if m.command == mav.MAV_CMD_IMAGE_START_CAPTURE:
            return mav.MAV_RESULT_ACCEPTED if cfg.camera else mav.MAV_RESULT_FAILED
        return mav.MAV_RESULT_UNSUPPORTED

    def _buttons(self, buttons: int) -> None:
        """Lights1 (SERVO9_FUNCTION 181) steps 100 us a press of button 14 (brighter) or 13
        (dimmer) within 1100-1900; with any other function a press changes no output."""
        s = self.s
        pressed, s.buttons = buttons & ~s.buttons, buttons
        if int(self.params.get("SERVO9_FUNCTION", RCIN9)) != LIGHTS1:
            return
        for bit, step in ((BRIGHTER_BUTTON, 100), (DIMMER_BUTTON, -100)):
            if pressed & bit:
                s.servo9 = max(OFF, min(ON, max(s.servo9, OFF) + step))

    def _photo(self) -> None:
        s = self.s
        if not self.config.camera:
            return
        s.images += 1
        self._send(self._enc.camera_feedback_encode(int(s.t * 1e6), 1, 0, s.images, 0, 0, -s.d, -s.d, 0.0, 0.0,
                                                    s.yaw, 0.0, 0))  # fmt: skip
