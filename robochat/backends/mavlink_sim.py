"""A MAVLink 2 vehicle simulator that behaves like ArduSub where our backend depends on it.

It is a thread speaking real MAVLink 2 (pymavlink's ``v20.ardupilotmega`` dialect) over loopback
TCP (it listens, like SITL's port 5760) and UDP (it answers whoever wrote to it). Every
convention below is the real firmware's, as recorded in ``../shared/reference/ardusub-mavlink.md``
("ref" below, by section):

* HEARTBEAT from system 1, component 1: type 12 (MAV_TYPE_SUBMARINE), autopilot 3, base_mode
  81 disarmed / 209 armed, custom_mode = the mode, system_status 3 standby / 4 armed (ref
  "Identity and start-up");
* modes (STABILIZE 0, ACRO 1, ALT_HOLD 2, AUTO 3, GUIDED 4, CIRCLE 7, SURFACE 9, POSHOLD 16,
  MANUAL 19, SURFTRAK 21; boot in MANUAL) by COMMAND_LONG MAV_CMD_DO_SET_MODE, ACKed 0, or
  ACKed 4 for unknown modes, AUTO without a mission and GUIDED/POSHOLD without a position
  estimate; SET_MODE obeyed with no ACK (ref "Identity and start-up");
* readiness: the SYS_STATUS pre-arm bit after ``ready_after`` s (3 s on the firmware); arming
  before that is ACKed 4 with STATUSTEXT "Arm: Battery 1 unhealthy"; failing pre-arm checks
  are reported every 30 s ("PreArm: ..."); "Arming motors" / "Disarming motors"; force-disarm
  param2 = 21196; arming sends no immediate HEARTBEAT (ref "Identity", "Stop latency");
* MANUAL_CONTROL obeyed only from system 255: x, y, r in -1000..1000, z in 0..1000 with 500
  neutral; speeds, yaw rates and lags from ref "Moving" and "Heading and turning" (surge
  against linear and quadratic drag, as the bluerov2 profile's dynamics; yaw a first-order lag; an
  ESC dead band below |x| = 125);
* ALT_HOLD holds depth; SET_POSITION_TARGET_GLOBAL_INT (type_mask 0x0DFB, alt = -depth) sets
  the depth target, at most 1.1 m from the depth at that moment; z outside 400..600 climbs or
  descends at the measured rates; SURFACE rises and switches itself to ALT_HOLD at the top
  (ref "Depth");
* failsafes read from the vehicle's parameters (PARAM_REQUEST_READ / PARAM_SET answered with
  PARAM_VALUE, changes take effect at once): FS_PILOT_INPUT 2 disarms ("Lost manual control")
  FS_PILOT_TIMEOUT (3 s) after the last MANUAL_CONTROL, 1 goes neutral; FS_GCS_ENABLE 2 disarms
  FS_GCS_TIMEOUT (5 s) after the last heartbeat or MANUAL_CONTROL from system 255, once heard
  (ref "Failsafes");
* a cold boot: EKF_STATUS_REPORT (only when asked for) says 0x400 until the yaw alignment at
  ``align_after`` (5.3 s), then 0xA7 (bit 0, EKF_ATTITUDE); ATTITUDE.yaw reads 0.0 until then
  (ref "Readiness before arming: the heading");
* faults for the tests: ``cut_link()`` (the tether: nothing in or out, the vehicle runs on),
  ``mute()`` (one way: it obeys, nothing it sends arrives), ``freeze()`` (the vehicle's
  process stopped, as SIGSTOP: no time passes, nothing is read or sent until ``thaw()``),
  ``lost_acks`` (obeyed, the ACK lost) and ``unanswered`` commands (neither);
* telemetry at the firmware's default rates (ATTITUDE 10, VFR_HUD 10, GLOBAL_POSITION_INT 3,
  SYSTEM_TIME 3, SYS_STATUS 2, HEARTBEAT 1 Hz; LOCAL_POSITION_NED only with a position
  estimate), changed by MAV_CMD_SET_MESSAGE_INTERVAL (ref "Telemetry");
* lights (ref "Lights"): output 9 with SERVO9_FUNCTION 59 (RCIN9, the default) set and held by
  MAV_CMD_DO_SET_SERVO (ACK 0); with 181 (Lights1) DO_SET_SERVO is ACKed 4 ("ServoRelayEvent:
  Channel 9 is already in use") and MANUAL_CONTROL buttons 14 / 13 step it 100 us within
  1100-1900; SERVO_OUTPUT_RAW (servo9_raw, 0 at boot) when asked for by
  MAV_CMD_SET_MESSAGE_INTERVAL;
* camera: DO_DIGICAM_CONTROL ACKed 0, IMAGE_START_CAPTURE ACKed 0 only with a camera
  configured, then CAMERA_FEEDBACK (ref "Camera").

Everything runs on the vehicle's clock (``time_boot_ms``), which can run ``speedup`` times
faster than the wall clock, as SITL's speed-up does. Run one by hand:
``python -m robochat.backends.mavlink_sim --tcp 5760`` (then ``--connect tcp:127.0.0.1:5760``).
"""

from __future__ import annotations

import argparse
import math
import select
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

from robochat.backends._mavlink_ids import ALT_HOLD, ARMED_FLAG, FORCE_DISARM, MANUAL, PREARM, SURFACE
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
from robochat.backends._sim_model import (
    CLIMB,
    DEFAULT_RATES,
    DEPTH_ONLY,
    DIVE,
    EKF_ALIGNED,
    EKF_UNINITIALISED,
    EKF_WITH_POSITION,
    MODES,
    SURGE,
    SURGE_REVERSE,
    SWAY,
    YAW,
    SimConfig,
    State,
    default_params,
    interp,
    surge_accel,
)  # fmt: skip

__all__ = ["ALT_HOLD", "FORCE_DISARM", "MANUAL", "MODES", "SURFACE", "SimConfig", "VehicleSimulator"]


class VehicleSimulator:
    """The simulated vehicle. ``start()`` binds 127.0.0.1 ports (0: ephemeral) and runs the
    thread; ``tcp_url`` / ``udp_url`` are what a backend connects to."""

    def __init__(self, config: SimConfig | None = None, *, host: str = "127.0.0.1", tcp_port: int | None = 0,
                 udp_port: int | None = 0) -> None:  # fmt: skip
        self.config = config or SimConfig()
        self.host, self._tcp_port, self._udp_port = host, tcp_port, udp_port
        self.s = State(yaw=self.config.yaw % 360.0, d=self.config.depth, target=self.config.depth)
        self.s.armed = self.config.armed
        self.lock = threading.RLock()
        self.link_up = True
        self.frozen = False
        self.muted = False
        self.params = default_params(self.config)
        self.lost_acks = set(self.config.lost_acks)  # changeable while running, as the faults are
        self.unanswered = set(self.config.unanswered)
        self.received: dict[str, int] = {}
        self.manual: list[tuple[float, int, int, int, int, int]] = []  # (t, sysid, x, y, z, r)
        self.rates = {getattr(mav, f"MAVLINK_MSG_ID_{k}"): 1.0 / v for k, v in DEFAULT_RATES.items()}
        self._due: dict[int, float] = {}
        self._enc = mav.MAVLink(None, srcSystem=1, srcComponent=1)
        self._tcp: socket.socket | None = None
        self._udp: socket.socket | None = None
        self._clients: list[tuple[socket.socket, Any]] = []
        self._peers: dict[tuple[str, int], Any] = {}
        self._running = False
        self._thread: threading.Thread | None = None

    # -- lifetime ------------------------------------------------------------------------------
    def start(self) -> VehicleSimulator:
        if self._tcp_port is not None:
            self._tcp = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self._tcp.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._tcp.bind((self.host, self._tcp_port))
            self._tcp.listen(4)
        if self._udp_port is not None:
            self._udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._udp.bind((self.host, self._udp_port))
        self._running = True
        self._thread = threading.Thread(target=self._loop, name="mavlink-sim", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._running = False
        if self._thread is not None:
            self._thread.join(5.0)
        for client, _ in self._clients:
            client.close()
        for sock in (self._tcp, self._udp):
            if sock is not None:
                sock.close()

    def __enter__(self) -> VehicleSimulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def tcp_url(self) -> str:
        assert self._tcp is not None
        return f"tcp:{self.host}:{self._tcp.getsockname()[1]}"

    @property
    def udp_url(self) -> str:
        """For the backend: ``udpout`` to the simulator, which answers the sender."""
        assert self._udp is not None
        return f"udpout:{self.host}:{self._udp.getsockname()[1]}"

    # -- test hooks ---------------------------------------------------------------------------
    def pilot(self, x: int = 0, y: int = 0, z: int = 500, r: int = 0) -> None:
        """A second GCS's joystick (QGroundControl as system 255, component 190) sends one
        MANUAL_CONTROL: the vehicle obeys it, and RoboChat's endpoint hears it, as BlueOS's
        router forwards it (the test plays the pilot; call it at the joystick's rate)."""
        qgc = mav.MAVLink(None, srcSystem=255, srcComponent=mav.MAV_COMP_ID_MISSIONPLANNER)
        msg = qgc.manual_control_encode(1, x, y, z, r, 0)
        buf = msg.pack(qgc)  # sets the message's source ids
        with self.lock:
            self._handle(msg)
            for sock, _ in list(self._clients):
                try:
                    sock.sendall(buf)
                except OSError:
                    self._drop(sock)

    def cut_link(self) -> None:
        """The tether is cut: nothing goes out, what comes in is lost."""
        self.link_up = False

    def restore_link(self) -> None:
        self.link_up = True

    def mute(self) -> None:
        """A one-way tether fault: the vehicle hears and obeys, but nothing it sends arrives."""
        self.muted = True

    def unmute(self) -> None:
        self.muted = False

    def freeze(self) -> None:
        """The vehicle's process is stopped (SIGSTOP): no time passes, nothing is read or sent;
        what the backend sends meanwhile waits in the socket until :meth:`thaw`."""
        self.frozen = True

    def thaw(self) -> None:
        self.frozen = False

    def events(self) -> list[tuple[float, str]]:
        with self.lock:
            return list(self.s.log)

    def wait_for(self, predicate: Callable[[VehicleSimulator], bool], timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.lock:
                if predicate(self):
                    return True
            time.sleep(0.005)
        return False

    def snapshot(self) -> State:
        with self.lock:
            return replace(self.s, log=list(self.s.log))

    # -- the loop ------------------------------------------------------------------------------
    def _loop(self) -> None:
        cfg = self.config
        wall0 = time.monotonic()
        while self._running:
            if self.frozen:
                time.sleep(0.005)
                wall0 = time.monotonic() - self.s.t / cfg.speedup  # no vehicle time passes
                continue
            target_t = (time.monotonic() - wall0) * cfg.speedup
            with self.lock:
                steps = 0
                while self.s.t + cfg.dt <= target_t and steps < 200:
                    self._step(cfg.dt)
                    steps += 1
                if steps == 200:  # the machine fell behind: do not try to catch up
                    wall0 = time.monotonic() - self.s.t / cfg.speedup
                self._telemetry()
            self._poll(0.002)

    def _poll(self, timeout: float) -> None:
        socks = [c for c, _ in self._clients] + [s for s in (self._tcp, self._udp) if s is not None]
        try:
            ready, _, _ = select.select(socks, [], [], timeout)
        except (OSError, ValueError):
            return
        for sock in ready:
            try:
                if sock is self._tcp:
                    conn, _ = sock.accept()
                    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                    self._clients.append((conn, mav.MAVLink(None)))
                elif sock is self._udp:
                    data, addr = sock.recvfrom(65536)
                    parser = self._peers.setdefault(addr, mav.MAVLink(None))
                    self._feed(parser, data)
                else:
                    data = sock.recv(65536)
                    parser = next(p for c, p in self._clients if c is sock)
                    if not data:
                        self._drop(sock)
                    else:
                        self._feed(parser, data)
            except OSError:
                if sock not in (self._tcp, self._udp):
                    self._drop(sock)

    def _drop(self, sock: socket.socket) -> None:
        self._clients = [(c, p) for c, p in self._clients if c is not sock]
        sock.close()

    def _feed(self, parser: Any, data: bytes) -> None:
        if not self.link_up:
            return
        try:
            msgs = parser.parse_buffer(data) or []
        except mav.MAVError:
            return
        with self.lock:
            for m in msgs:
                self._handle(m)

    def _send(self, msg: Any) -> None:
        if not self.link_up or self.muted:
            return
        buf = msg.pack(self._enc)
        for sock, _ in list(self._clients):
            try:
                sock.sendall(buf)
            except OSError:
                self._drop(sock)
        if self._udp is not None:
            for addr in list(self._peers):
                try:
                    self._udp.sendto(buf, addr)
                except OSError:
                    pass

    def _say(self, text: str, severity: int = mav.MAV_SEVERITY_INFO) -> None:
        self.s.log.append((self.s.t, text))
        self._send(self._enc.statustext_encode(severity, text.encode()))

    # -- messages in ---------------------------------------------------------------------------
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

    def _set_mode(self, mode: int) -> None:
        s = self.s
        if mode == ALT_HOLD and s.mode != ALT_HOLD:
            s.target = s.d
        s.mode = mode
        self._send_heartbeat()  # the new mode shows in a HEARTBEAT within ms (ref "Identity")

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

    def _disarm(self, text: str) -> None:
        self.s.armed = False
        self.s.sticks = (0, 0, 500, 0)
        self._say(text)

    def _photo(self) -> None:
        s = self.s
        if not self.config.camera:
            return
        s.images += 1
        self._send(self._enc.camera_feedback_encode(int(s.t * 1e6), 1, 0, s.images, 0, 0, -s.d, -s.d, 0.0, 0.0,
                                                    s.yaw, 0.0, 0))  # fmt: skip

    # -- physics -------------------------------------------------------------------------------
    def _step(self, dt: float) -> None:
        s, cfg = self.s, self.config
        s.t += dt
        if s.armed:
            self._failsafes()
        x, y, z, r = s.sticks if s.armed and not cfg.stuck else (0, 0, 500, 0)
        surge = interp(SURGE, x) * (SURGE_REVERSE if x < 0 else 1.0)
        sway = interp(SURGE, y) * SWAY
        yaw_rate = interp(YAW, r)
        # Drag: 90 % of speed in 1.84 s at x = 200, 0.39 s at x = 1000; 0.4-0.8 m of coasting
        # after x returns to 0 (ref "Moving"; _sim_model.surge_accel).
        s.u += surge_accel(s.u, surge) * dt
        s.v += (sway - s.v) * min(1.0, dt / (1.1 if abs(sway) < abs(s.v) else 0.5))
        s.rate += (yaw_rate - s.rate) * min(1.0, dt / (0.5 if abs(yaw_rate) >= abs(s.rate) else 0.55))
        s.w += (self._climb_target(z) - s.w) * min(1.0, dt / 0.3)
        c, sn = math.cos(math.radians(s.yaw)), math.sin(math.radians(s.yaw))
        s.n += (s.u * c - s.v * sn) * dt
        s.e += (s.u * sn + s.v * c) * dt
        s.d = max(0.0, s.d + s.w * dt)
        s.yaw = (s.yaw + s.rate * dt) % 360.0
        if s.mode == SURFACE and s.d <= 0.05:
            s.target = 0.0
            self._set_mode(ALT_HOLD)  # SURFACE switches itself to ALT_HOLD at the top (ref "Depth")
        if not s.armed and s.t >= s.next_prearm and s.t < cfg.ready_after:
            s.next_prearm = s.t + cfg.prearm_report
            self._say("PreArm: Battery 1 unhealthy", mav.MAV_SEVERITY_CRITICAL)

    def _climb_target(self, z: int) -> float:
        s = self.s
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

    def _failsafes(self) -> None:
        s, p = self.s, self.params
        quiet = s.t - max(s.last_mc, s.armed_at)
        pilot = int(p["FS_PILOT_INPUT"])
        if pilot and quiet > p["FS_PILOT_TIMEOUT"]:
            if pilot == 2:
                self._disarm("Lost manual control")
                return
            s.sticks = (0, 0, 500, 0)
        gcs = int(p["FS_GCS_ENABLE"])
        if gcs and s.last_gcs > -math.inf and s.t - s.last_gcs > p["FS_GCS_TIMEOUT"]:
            s.last_gcs = -math.inf  # acts once
            self._say("MYGCS: 255, heartbeat lost", mav.MAV_SEVERITY_CRITICAL)
            if gcs == 2:
                self._disarm("Disarming motors")
            else:
                self._set_mode(ALT_HOLD)

    # -- telemetry out -------------------------------------------------------------------------
    def _send_heartbeat(self) -> None:
        s = self.s
        base = 81 | (ARMED_FLAG if s.armed else 0)  # 81 disarmed, 209 armed (ref "Identity")
        status = mav.MAV_STATE_ACTIVE if s.armed else mav.MAV_STATE_STANDBY
        self._send(self._enc.heartbeat_encode(self.config.vehicle_type, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, base,
                                              s.mode, status, 3))  # fmt: skip

    def _telemetry(self) -> None:
        s = self.s
        for msgid, period in list(self.rates.items()):
            if s.t < self._due.get(msgid, 0.0):
                continue
            self._due[msgid] = max(s.t, self._due.get(msgid, 0.0) + period)
            self._message(msgid)

    @property
    def aligned(self) -> bool:
        """Whether the EKF has aligned its yaw (the heading it reports is the vehicle's)."""
        return self.s.t >= self.config.align_after

    def _message(self, msgid: int) -> None:
        s, e = self.s, self._enc
        ms = int(s.t * 1000)
        # Until the yaw alignment the EKF reports a heading of 0.0 whatever the vehicle's is.
        yaw = s.yaw if self.aligned else 0.0
        yaw_rad = math.atan2(math.sin(math.radians(yaw)), math.cos(math.radians(yaw)))  # (-pi, pi]
        c, sn = math.cos(math.radians(s.yaw)), math.sin(math.radians(s.yaw))
        vn, ve = s.u * c - s.v * sn, s.u * sn + s.v * c
        if msgid == mav.MAVLINK_MSG_ID_HEARTBEAT:
            self._send_heartbeat()
        elif msgid == mav.MAVLINK_MSG_ID_ATTITUDE:
            self._send(e.attitude_encode(ms, 0.0, 0.0, yaw_rad, 0.0, 0.0, math.radians(s.rate)))
        elif msgid == mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            lat = int((-35.3632621 + s.n / 111_320.0) * 1e7)
            lon = int((149.1652374 + s.e / (111_320.0 * math.cos(math.radians(35.36)))) * 1e7)
            self._send(e.global_position_int_encode(ms, lat, lon, int(584_000 - s.d * 1000), int(-s.d * 1000),
                                                    int(vn * 100), int(ve * 100), int(s.w * 100),
                                                    int(round(yaw * 100)) % 36000))  # fmt: skip
        elif msgid == mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            if s.t >= self.config.position_after:  # only with a position estimate (ref "Telemetry")
                self._send(e.local_position_ned_encode(ms, s.n, s.e, s.d, vn, ve, s.w))
        elif msgid == mav.MAVLINK_MSG_ID_VFR_HUD:
            self._send(e.vfr_hud_encode(0.0, math.hypot(vn, ve), int(round(yaw)) % 360, 0, -s.d, -s.w))
        elif msgid == mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT:
            if not self.aligned:
                flags = EKF_UNINITIALISED
            else:
                flags = EKF_WITH_POSITION if s.t >= self.config.position_after else EKF_ALIGNED
            self._send(e.ekf_status_report_encode(flags, 0.1, 0.1, 0.1, 0.05, 0.0))
        elif msgid == mav.MAVLINK_MSG_ID_SYS_STATUS:
            health = PREARM if s.t >= self.config.ready_after else 0
            self._send(e.sys_status_encode(PREARM, PREARM, health, 0, 16000, 100, 90, 0, 0, 0, 0, 0, 0))
        elif msgid == mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW:  # only when asked for, like EKF_STATUS_REPORT
            self._send(e.servo_output_raw_encode(int(s.t * 1e6) & 0xFFFFFFFF, 0, *([0] * 8), s.servo9, *([0] * 7)))
        elif msgid == mav.MAVLINK_MSG_ID_SYSTEM_TIME:
            self._send(e.system_time_encode(int(time.time() * 1e6), ms))


def main(argv: list[str] | None = None) -> int:
    """Run a simulated ArduSub vehicle until Ctrl-C."""
    ap = argparse.ArgumentParser(prog="python -m robochat.backends.mavlink_sim", description=main.__doc__)
    ap.add_argument("--tcp", type=int, default=5760, help="TCP port to listen on (default 5760, as SITL)")
    ap.add_argument("--udp", type=int, default=None, help="UDP port to listen on too")
    ap.add_argument("--speedup", type=float, default=1.0, help="vehicle seconds per wall second")
    args = ap.parse_args(argv)
    sim = VehicleSimulator(SimConfig(speedup=args.speedup), tcp_port=args.tcp, udp_port=args.udp).start()
    print(f"simulated ArduSub on {sim.tcp_url}" + (f" and udp:127.0.0.1:{args.udp}" if args.udp else ""), flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        sim.stop()
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
