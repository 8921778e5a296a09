"""What the simulated vehicle says about itself: the HEARTBEAT and the telemetry messages, encoded
from its :class:`~robochat.backends._sim_model.State` as ArduSub fills them (ref
``../shared/reference/ardusub-mavlink.md``, "Identity and start-up", "Telemetry", "Readiness"),
and which of them are due at the firmware's rates."""

from __future__ import annotations

import math
import time
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

from robochat.backends._mavlink_ids import ARMED_FLAG, PREARM
from robochat.backends._sim_model import EKF_ALIGNED, EKF_UNINITIALISED, EKF_WITH_POSITION, SimConfig, State

__all__ = ["aligned", "due", "heartbeat", "message"]


def aligned(s: State, cfg: SimConfig) -> bool:
    """Whether the EKF has aligned its yaw (the heading it reports is the vehicle's)."""
    return s.t >= cfg.align_after


def due(s: State, rates: dict[int, float], next_at: dict[int, float]) -> list[int]:
    """The message ids whose period (``rates``, s) has come round at ``s.t``; ``next_at`` (when
    each is next due) is moved on."""
    ids = []
    for msgid, period in list(rates.items()):
        if s.t < next_at.get(msgid, 0.0):
            continue
        next_at[msgid] = max(s.t, next_at.get(msgid, 0.0) + period)
        ids.append(msgid)
    return ids


def heartbeat(enc: Any, s: State, cfg: SimConfig) -> Any:
    base = 81 | (ARMED_FLAG if s.armed else 0)  # 81 disarmed, 209 armed (ref "Identity")
    status = mav.MAV_STATE_ACTIVE if s.armed else mav.MAV_STATE_STANDBY
    return enc.heartbeat_encode(cfg.vehicle_type, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, base, s.mode, status, 3)


def message(enc: Any, s: State, cfg: SimConfig, msgid: int) -> Any | None:
    """The message ``msgid`` as the vehicle would send it now (None: it sends none)."""
    e = enc
    ms = int(s.t * 1000)
    # Until the yaw alignment the EKF reports a heading of 0.0 whatever the vehicle's is.
    yaw = s.yaw if aligned(s, cfg) else 0.0
    yaw_rad = math.atan2(math.sin(math.radians(yaw)), math.cos(math.radians(yaw)))  # (-pi, pi]
    c, sn = math.cos(math.radians(s.yaw)), math.sin(math.radians(s.yaw))
    vn, ve = s.u * c - s.v * sn, s.u * sn + s.v * c
    if msgid == mav.MAVLINK_MSG_ID_HEARTBEAT:
        return heartbeat(enc, s, cfg)
    if msgid == mav.MAVLINK_MSG_ID_ATTITUDE:
        return e.attitude_encode(ms, 0.0, 0.0, yaw_rad, 0.0, 0.0, math.radians(s.rate))
    if msgid == mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
        lat = int((-35.3632621 + s.n / 111_320.0) * 1e7)
        lon = int((149.1652374 + s.e / (111_320.0 * math.cos(math.radians(35.36)))) * 1e7)
        return e.global_position_int_encode(ms, lat, lon, int(584_000 - s.d * 1000), int(-s.d * 1000),
                                            int(vn * 100), int(ve * 100), int(s.w * 100),
                                            int(round(yaw * 100)) % 36000)  # fmt: skip
    if msgid == mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
        if s.t >= cfg.position_after:  # only with a position estimate (ref "Telemetry")
            return e.local_position_ned_encode(ms, s.n, s.e, s.d, vn, ve, s.w)
        return None
    if msgid == mav.MAVLINK_MSG_ID_VFR_HUD:
        return e.vfr_hud_encode(0.0, math.hypot(vn, ve), int(round(yaw)) % 360, 0, -s.d, -s.w)
    if msgid == mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT:
        if not aligned(s, cfg):
            flags = EKF_UNINITIALISED
        else:
            flags = EKF_WITH_POSITION if s.t >= cfg.position_after else EKF_ALIGNED
        return e.ekf_status_report_encode(flags, 0.1, 0.1, 0.1, 0.05, 0.0)
    if msgid == mav.MAVLINK_MSG_ID_SYS_STATUS:
        health = PREARM if s.t >= cfg.ready_after else 0
        return e.sys_status_encode(PREARM, PREARM, health, 0, 16000, 100, 90, 0, 0, 0, 0, 0, 0)
    if msgid == mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW:  # only when asked for, like EKF_STATUS_REPORT
        return e.servo_output_raw_encode(int(s.t * 1e6) & 0xFFFFFFFF, 0, *([0] * 8), s.servo9, *([0] * 7))
    if msgid == mav.MAVLINK_MSG_ID_SYSTEM_TIME:
        return e.system_time_encode(int(time.time() * 1e6), ms)
    return None
