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
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

from robochat.backends import _sim_telemetry as telemetry
from robochat.backends._mavlink_ids import (  # noqa: F401 - ARMED_FLAG, PREARM: the simulator's names, as before
    ALT_HOLD,
    ARMED_FLAG,
    FORCE_DISARM,
    MANUAL,
    PREARM,
    SURFACE,
)
from robochat.backends._sim_messages import MessagesIn
from robochat.backends._sim_model import DEFAULT_RATES, MODES, SimConfig, State, default_params, move
from robochat.backends._sim_wire import SimWire

__all__ = ["ALT_HOLD", "FORCE_DISARM", "MANUAL", "MODES", "SURFACE", "SimConfig", "VehicleSimulator"]


class VehicleSimulator(MessagesIn):
    """The simulated vehicle. ``start()`` binds 127.0.0.1 ports (0: ephemeral) and runs the
    thread; ``tcp_url`` / ``udp_url`` are what a backend connects to.

    It owns the vehicle's state, clock and link faults; its sockets are a
    :class:`~robochat.backends._sim_wire.SimWire`, what it does with a message it hears is
    :class:`~robochat.backends._sim_messages.MessagesIn`, its motion ``_sim_model.move`` and
    what it says about itself ``_sim_telemetry``."""

    def __init__(self, config: SimConfig | None = None, *, host: str = "127.0.0.1", tcp_port: int | None = 0,
                 udp_port: int | None = 0) -> None:  # fmt: skip
        self.config = config or SimConfig()
        self.host = host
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
        self._wire = SimWire(host, tcp_port, udp_port)
        self._running = False
        self._thread: threading.Thread | None = None

    # -- lifetime ------------------------------------------------------------------------------
    def start(self) -> VehicleSimulator:
        self._wire.open()
        self._running = True
        self._thread = threading.Thread(target=self._loop, name="mavlink-sim", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._running = False
        if self._thread is not None:
            self._thread.join(5.0)
        self._wire.close()

    def __enter__(self) -> VehicleSimulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def tcp_url(self) -> str:
        return self._wire.tcp_url

    @property
    def udp_url(self) -> str:
        """For the backend: ``udpout`` to the simulator, which answers the sender."""
        return self._wire.udp_url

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
            self._wire.send_tcp(buf)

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
            self._wire.poll(0.002, self._feed)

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
        self._wire.send(msg.pack(self._enc))

    def _say(self, text: str, severity: int = mav.MAV_SEVERITY_INFO) -> None:
        self.s.log.append((self.s.t, text))
        self._send(self._enc.statustext_encode(severity, text.encode()))

    def _set_mode(self, mode: int) -> None:
        s = self.s
        if mode == ALT_HOLD and s.mode != ALT_HOLD:
            s.target = s.d
        s.mode = mode
        self._send_heartbeat()  # the new mode shows in a HEARTBEAT within ms (ref "Identity")

    def _disarm(self, text: str) -> None:
        self.s.armed = False
        self.s.sticks = (0, 0, 500, 0)
        self._say(text)

    # -- the vehicle's time --------------------------------------------------------------------
    def _step(self, dt: float) -> None:
        s, cfg = self.s, self.config
        s.t += dt
        if s.armed:
            self._failsafes()
        move(s, cfg, dt)
        if s.mode == SURFACE and s.d <= 0.05:
            s.target = 0.0
            self._set_mode(ALT_HOLD)  # SURFACE switches itself to ALT_HOLD at the top (ref "Depth")
        if not s.armed and s.t >= s.next_prearm and s.t < cfg.ready_after:
            s.next_prearm = s.t + cfg.prearm_report
            self._say("PreArm: Battery 1 unhealthy", mav.MAV_SEVERITY_CRITICAL)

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
        self._send(telemetry.heartbeat(self._enc, self.s, self.config))

    def _telemetry(self) -> None:
        for msgid in telemetry.due(self.s, self.rates, self._due):
            msg = telemetry.message(self._enc, self.s, self.config, msgid)
            if msg is not None:
                self._send(msg)

    @property
    def aligned(self) -> bool:
        """Whether the EKF has aligned its yaw (the heading it reports is the vehicle's)."""
        return telemetry.aligned(self.s, self.config)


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
