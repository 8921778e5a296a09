"""The MAVLink ids the backend and the vehicle simulator use, by their pymavlink names: one
place, no raw numbers elsewhere (ref = ``../shared/reference/ardusub-mavlink.md``)."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

__all__ = [
    "ALT_HOLD", "ARMED_FLAG", "CMD_ARM", "CMD_CAPTURE", "CMD_DIGICAM", "CMD_INTERVAL", "CMD_SET_MODE",
    "EKF_ATTITUDE", "FORCE_DISARM", "MANUAL", "PREARM", "SUBMARINE", "SURFACE", "mode_id", "mode_name",
]  # fmt: skip

CMD_SET_MODE = mav.MAV_CMD_DO_SET_MODE  # param1 = 1 (custom mode), param2 = the mode
CMD_ARM = mav.MAV_CMD_COMPONENT_ARM_DISARM  # param1 = 1 arm, 0 disarm
CMD_INTERVAL = mav.MAV_CMD_SET_MESSAGE_INTERVAL
CMD_DIGICAM = mav.MAV_CMD_DO_DIGICAM_CONTROL
CMD_CAPTURE = mav.MAV_CMD_IMAGE_START_CAPTURE
#: CMD_ARM's param2 that forces a disarm: ArduPilot's magic number, which has no pymavlink name.
FORCE_DISARM = 21196
SUBMARINE = mav.MAV_TYPE_SUBMARINE
ALT_HOLD, SURFACE, MANUAL = mav.SUB_MODE_ALT_HOLD, mav.SUB_MODE_SURFACE, mav.SUB_MODE_MANUAL
ARMED_FLAG = mav.MAV_MODE_FLAG_SAFETY_ARMED  # HEARTBEAT.base_mode bit 128
PREARM = mav.MAV_SYS_STATUS_PREARM_CHECK  # SYS_STATUS: the pre-arm checks passed
EKF_ATTITUDE = mav.EKF_ATTITUDE  # EKF_STATUS_REPORT bit 0: the heading is valid (ref "Readiness")


def mode_id(name: str) -> int:
    """ArduSub's custom_mode of a mode name (``ALT_HOLD`` -> SUB_MODE_ALT_HOLD = 2)."""
    return int(getattr(mav, f"SUB_MODE_{name}"))


_MODE_NAMES = {int(getattr(mav, n)): n.removeprefix("SUB_MODE_") for n in dir(mav) if n.startswith("SUB_MODE_")}


def mode_name(custom_mode: int) -> str:
    """The name of an ArduSub custom_mode (2 -> ``ALT_HOLD``), or the number when it has none."""
    return _MODE_NAMES.get(custom_mode, str(custom_mode))
