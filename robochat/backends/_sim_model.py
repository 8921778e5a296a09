"""The simulated vehicle's model: ArduSub's numbers (modes, flags, measured speeds and rates),
the state the simulator integrates and its physics (:func:`move`: one step of the sticks'
motion). Sources: ``../shared/reference/ardusub-mavlink.md`` ("ref"), sections named at each
number."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mav

from robochat.backends._mavlink_ids import ALT_HOLD, MANUAL, SURFACE
from robochat.backends.frame import DEPTH_ONLY

__all__ = ["DEPTH_ONLY", "MODES", "SimConfig", "State", "climb_target", "default_params", "interp", "move",
           "surge_accel"]  # fmt: skip

MODES = {0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 7: "CIRCLE", 9: "SURFACE",
         16: "POSHOLD", 19: "MANUAL", 21: "SURFTRAK"}  # fmt: skip
# (stick, steady value) pairs measured on the firmware (ref "Moving", "Heading and turning", "Depth").
SURGE = ((0, 0.0), (125, 0.0), (200, 0.186), (400, 0.392), (600, 0.599), (800, 0.803), (1000, 1.008))
SURGE_REVERSE = 0.642 / 0.599  # x = -600 gives -0.642 m/s
SWAY = 0.566 / 0.599  # y = 600 gives 0.566 m/s
YAW = ((0, 0.0), (100, 0.0), (200, 8.2), (400, 24.9), (600, 41.4), (800, 57.4), (1000, 71.9))
CLIMB = ((0, 0.0), (100, 0.0), (250, 0.34), (500, 0.90))  # |z - 500| above the dead band
DIVE = ((0, 0.0), (100, 0.0), (250, 0.37), (500, 0.98))
EKF_UNINITIALISED, EKF_ALIGNED, EKF_WITH_POSITION = 0x400, 0xA7, 0x33F
# Surge against linear and quadratic drag, du/dt = F - c u - u|u| / L, the thrust F set for the
# stick's steady speed: the same numbers as the bluerov2 profile's [dynamics] (fitted there to the
# measured times to 90 % of speed and coasting distances, ref "Moving", "More dynamics").
DRAG_LENGTH, LINEAR_DRAG = 0.285, 0.33  # m, 1/s


def surge_accel(u: float, steady: float) -> float:
    """m/s^2 of surge at speed ``u`` with thrust for a ``steady`` speed (both signed, m/s)."""
    thrust = LINEAR_DRAG * steady + steady * abs(steady) / DRAG_LENGTH
    return thrust - LINEAR_DRAG * u - u * abs(u) / DRAG_LENGTH


DEFAULT_RATES = {"ATTITUDE": 10.0, "VFR_HUD": 10.0, "GLOBAL_POSITION_INT": 3.0, "SYSTEM_TIME": 3.0,
                 "SYS_STATUS": 2.0, "HEARTBEAT": 1.0, "LOCAL_POSITION_NED": 3.0}  # fmt: skip


def interp(table: tuple[tuple[float, float], ...], value: float) -> float:
    a = abs(value)
    for (x0, y0), (x1, y1) in zip(table, table[1:], strict=False):
        if a <= x1:
            return math.copysign(y0 + (y1 - y0) * (a - x0) / (x1 - x0), value)
    return math.copysign(table[-1][1], value)


@dataclass(frozen=True)
class SimConfig:
    """What the simulated vehicle is like. Times are vehicle seconds."""

    speedup: float = 1.0
    ready_after: float = 3.0  # pre-arm checks pass (math.inf: never)
    position_after: float = 0.0  # position estimate (LOCAL_POSITION_NED, GUIDED); math.inf: never
    vehicle_type: int = mav.MAV_TYPE_SUBMARINE
    armed: bool = False  # armed at boot: someone else armed it
    arm_refusal: str | None = None  # arming ACKed 4 with this STATUSTEXT even when ready
    refuse_modes: tuple[int, ...] = ()  # extra modes ACKed 4
    camera: bool = True  # CAM1_TYPE set
    disarm_needs_force: bool = False  # a plain disarm is ACKed 4 (exercise the force path)
    prearm_report: float = 30.0  # seconds between "PreArm: ..." reports
    fs_pilot_input: int = 2  # 2 disarm, 1 neutral, 0 off
    fs_pilot_timeout: float = 3.0
    fs_gcs_enable: int = 2  # 2 disarm, 3 ALT_HOLD, 0 off
    fs_gcs_timeout: float = 5.0
    stuck: bool = False  # thrusters do nothing (an action that can never converge)
    # A cold boot (ref "Readiness before arming: the heading"): EKF_STATUS_REPORT flags 0x400
    # (not initialised) and ATTITUDE.yaw 0.0 until the yaw alignment at ``align_after``, then
    # 0xA7 (bit 0, EKF_ATTITUDE: the heading is valid), 0x33F once there is a position estimate.
    align_after: float = 5.3
    lost_acks: tuple[int, ...] = ()  # commands obeyed whose COMMAND_ACK is lost (a lossy tether)
    unanswered: tuple[int, ...] = ()  # commands neither obeyed nor ACKed (an autopilot without them)
    yaw: float = 30.0  # compass heading at boot, deg
    depth: float = 0.0
    dt: float = 0.01


def default_params(cfg: SimConfig) -> dict[str, float]:
    """The vehicle's parameters at boot (ref "Failsafes": the firmware's defaults); PARAM_SET
    changes them at run time and the failsafes read them from here."""
    return {"FS_PILOT_INPUT": float(cfg.fs_pilot_input), "FS_PILOT_TIMEOUT": cfg.fs_pilot_timeout,
            "FS_GCS_ENABLE": float(cfg.fs_gcs_enable), "FS_GCS_TIMEOUT": cfg.fs_gcs_timeout,
            "JS_GAIN_DEFAULT": 0.5, "FS_EKF_THRESH": 0.8,
            "SERVO9_FUNCTION": 59.0}  # fmt: skip  # RCIN9: the lights' output passes RC input 9 (ref "Lights")


@dataclass
class State:
    t: float = 0.0
    n: float = 0.0
    e: float = 0.0
    d: float = 0.0
    yaw: float = 0.0
    u: float = 0.0  # surge, m/s
    v: float = 0.0  # sway, m/s
    w: float = 0.0  # down, m/s
    rate: float = 0.0  # yaw rate, deg/s clockwise
    armed: bool = False
    mode: int = MANUAL
    target: float = 0.0  # ALT_HOLD depth target
    sticks: tuple[int, int, int, int] = (0, 0, 500, 0)
    last_mc: float = -math.inf
    last_gcs: float = -math.inf
    armed_at: float = 0.0
    next_prearm: float = 0.0
    images: int = 0
    servo9: int = 0  # the lights' output in us (ref "Lights": 0, no RC input, at boot)
    buttons: int = 0  # the last MANUAL_CONTROL buttons (a press is a rising bit)
    log: list[tuple[float, str]] = field(default_factory=list)


def move(s: State, cfg: SimConfig, dt: float) -> None:
    """One ``dt`` of motion under the sticks (neutral when disarmed or ``stuck``): speeds through
    their lags, then position, depth and heading."""
    x, y, z, r = s.sticks if s.armed and not cfg.stuck else (0, 0, 500, 0)
    surge = interp(SURGE, x) * (SURGE_REVERSE if x < 0 else 1.0)
    sway = interp(SURGE, y) * SWAY
    yaw_rate = interp(YAW, r)
    # Drag: 90 % of speed in 1.84 s at x = 200, 0.39 s at x = 1000; 0.4-0.8 m of coasting
    # after x returns to 0 (ref "Moving"; surge_accel).
    s.u += surge_accel(s.u, surge) * dt
    s.v += (sway - s.v) * min(1.0, dt / (1.1 if abs(sway) < abs(s.v) else 0.5))
    s.rate += (yaw_rate - s.rate) * min(1.0, dt / (0.5 if abs(yaw_rate) >= abs(s.rate) else 0.55))
    s.w += (climb_target(s, z) - s.w) * min(1.0, dt / 0.3)
    c, sn = math.cos(math.radians(s.yaw)), math.sin(math.radians(s.yaw))
    s.n += (s.u * c - s.v * sn) * dt
    s.e += (s.u * sn + s.v * c) * dt
    s.d = max(0.0, s.d + s.w * dt)
    s.yaw = (s.yaw + s.rate * dt) % 360.0


def climb_target(s: State, z: int) -> float:
    """The vertical speed (m/s, down positive) the vehicle heads for with throttle ``z``; a
    climb or dive stick moves the depth-holding modes' target along (ref "Depth")."""
    if not s.armed:
        return 0.0  # neutrally buoyant
    if s.mode == SURFACE:
        return -1.0
    stick = z - 500
    if abs(stick) > 100:  # outside the dead band 400..600
        w = -interp(CLIMB, stick) if stick > 0 else interp(DIVE, -stick)
        s.target = s.d
        return w
    if s.mode in (ALT_HOLD, 4, 16, 21):
        return max(-1.25, min(1.25, 2.0 * (s.target - s.d)))
    return 0.0
