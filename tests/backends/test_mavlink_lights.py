"""The vehicle's lights answer the diver (issue 21): patterns, the worker, ArduSub's output 9."""

from __future__ import annotations

import threading
import time

import pytest

from robochat.interpreter import Signal, SignalEvent

pytest.importorskip("pymavlink")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

from robochat.backends._mavlink_lights import OFF, ON, PATTERNS, QUEUE, Lights, drivable  # noqa: E402


def test_every_signal_has_its_own_pattern() -> None:
    assert set(PATTERNS) == set(Signal)
    assert len(set(PATTERNS.values())) == len(PATTERNS)
    fastest = min(PATTERNS.values(), key=lambda p: max(p))
    assert fastest is PATTERNS[Signal.ESTOPPED]


def test_which_outputs_take_do_set_servo() -> None:
    assert drivable(59) and drivable(0) and drivable(51) and drivable(66)
    assert not drivable(181) and not drivable(182) and not drivable(None) and not drivable(33)


class Recorder:
    def __init__(self, block: threading.Event | None = None) -> None:
        self.sent: list[int] = []
        self.block = block
        self.calls = 0

    def __call__(self, pwm: int) -> int:
        self.calls += 1
        if self.block is not None:
            self.block.wait(5.0)
        self.sent.append(pwm)
        return 0


def _until(pred, timeout: float = 5.0) -> bool:  # type: ignore[no-untyped-def]
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.005)
    return pred()


def test_show_returns_at_once_and_the_worker_blinks() -> None:
    rec = Recorder()
    lights = Lights(rec)
    try:
        t0 = time.perf_counter()
        lights.show(Signal.ACCEPTED)
        assert time.perf_counter() - t0 < 0.5  # queued, never waited for (generous: a loaded machine)
        assert _until(lambda: rec.sent[:2] == [ON, OFF])
    finally:
        lights.close()
    assert rec.sent[-1] == OFF


def test_stale_blinks_are_dropped_and_the_estop_cuts_in() -> None:
    gate = threading.Event()
    rec = Recorder(gate)
    lights = Lights(rec)
    try:
        lights.show(Signal.ACCEPTED)
        assert _until(lambda: rec.calls == 1)  # the worker is showing it (its first edge waits)
        for _ in range(5):
            lights.show(Signal.ACCEPTED)
        assert lights.stats.dropped == 5 - QUEUE
        lights.show(Signal.ESTOPPED)
        gate.set()
        # The pattern under way is cut; what was waiting is gone; the e-stop's blinks follow.
        assert _until(lambda: len(lights.stats.to_ack) >= 2)
        assert [sig for sig, _s in lights.stats.to_ack] == [Signal.ACCEPTED, Signal.ESTOPPED]
        assert lights.stats.dropped == 5
    finally:
        lights.close()


# -- against the vehicle simulator ---------------------------------------------------------------
def _client(sim):  # type: ignore[no-untyped-def]
    conn = mavutil.mavlink_connection(sim.tcp_url, source_system=255, dialect="ardupilotmega")
    conn.wait_heartbeat(timeout=5)
    return conn


def _ack(conn, cmd: int) -> int:  # type: ignore[no-untyped-def]
    m = conn.recv_match(type="COMMAND_ACK", condition=f"COMMAND_ACK.command=={cmd}", blocking=True, timeout=5)
    assert m is not None
    return int(m.result)


def test_the_simulator_drives_output_9_as_ardusub_does(vehicle) -> None:  # type: ignore[no-untyped-def]
    sim = vehicle()
    conn = _client(sim)
    try:
        conn.mav.command_long_send(1, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                   mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, 20_000, 0, 0, 0, 0, 0)  # fmt: skip
        assert _ack(conn, mav.MAV_CMD_SET_MESSAGE_INTERVAL) == 0
        m = conn.recv_match(type="SERVO_OUTPUT_RAW", blocking=True, timeout=5)
        assert m is not None and m.servo9_raw == 0  # no RC input at boot
        conn.mav.command_long_send(1, 1, mav.MAV_CMD_DO_SET_SERVO, 0, 9, 1500, 0, 0, 0, 0, 0)
        assert _ack(conn, mav.MAV_CMD_DO_SET_SERVO) == 0
        assert sim.wait_for(lambda v: v.s.servo9 == 1500, 5.0)
        m = conn.recv_match(type="SERVO_OUTPUT_RAW", condition="SERVO_OUTPUT_RAW.servo9_raw==1500", blocking=True,
                            timeout=5)  # fmt: skip
        assert m is not None  # reported as the firmware does, and held
        # Lights1 owns the output: DO_SET_SERVO refused, the buttons step it.
        conn.mav.param_set_send(1, 1, b"SERVO9_FUNCTION", 181, mav.MAV_PARAM_TYPE_REAL32)
        assert sim.wait_for(lambda v: v.params["SERVO9_FUNCTION"] == 181, 5.0)
        conn.mav.command_long_send(1, 1, mav.MAV_CMD_DO_SET_SERVO, 0, 9, 1900, 0, 0, 0, 0, 0)
        assert _ack(conn, mav.MAV_CMD_DO_SET_SERVO) == mav.MAV_RESULT_FAILED
        for buttons in (1 << 14, 0, 1 << 14, 0, 1 << 13, 0):
            conn.mav.manual_control_send(1, 0, 0, 500, 0, buttons)
        assert sim.wait_for(lambda v: v.s.servo9 == 1600, 5.0)
    finally:
        conn.close()


def test_the_backend_blinks_the_lights_for_a_signal(vehicle, backend) -> None:  # type: ignore[no-untyped-def]
    sim = vehicle()
    b = backend(sim.tcp_url)
    b.connect()
    assert b.lights is not None  # SERVO9_FUNCTION 59: output 9 is driven
    seen: list[int] = []
    b.feedback(SignalEvent(t=1.0, signal=Signal.ACCEPTED))
    assert sim.wait_for(lambda v: seen.append(v.s.servo9) or v.s.servo9 == ON, 5.0)
    assert sim.wait_for(lambda v: v.s.servo9 == OFF, 5.0)
    b.feedback(object())  # anything else is not a signal: nothing happens


def test_no_lights_when_the_firmware_owns_the_output(vehicle, backend) -> None:  # type: ignore[no-untyped-def]
    sim = vehicle()
    sim.params["SERVO9_FUNCTION"] = 181.0
    b = backend(sim.tcp_url)
    b.connect()
    assert b.lights is None
    b.feedback(SignalEvent(t=1.0, signal=Signal.ACCEPTED))  # nothing to blink, nothing raised
    off = backend(sim.tcp_url, lights_servo=0)
    assert off.settings.lights_servo == 0
