"""The MAVLink backend against the simulated ArduSub vehicle on 127.0.0.1."""

from __future__ import annotations

import math
import socket
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("pymavlink")

from robochat.backends.frame import Frame, wrap180  # noqa: E402
from robochat.backends.mavlink import LinkError, MavlinkBackend, VehicleError  # noqa: E402
from robochat.errors import EmergencyStopped, ExecutionError, SourceError  # noqa: E402
from robochat.interpreter import Session, read_trace  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SQUARE = (ROOT / "examples" / "square.rc").read_text()


def _truth(sim, frame: Frame):  # the simulator's own state in RoboChat's frame
    s = sim.snapshot()
    return frame.pose(s.n, s.e, s.d, s.yaw)


def _closure(pose) -> tuple[float, float]:
    return math.hypot(pose.x, pose.y), abs(wrap180(pose.heading))


def test_connect_over_tcp_sets_up_the_vehicle(vehicle, backend) -> None:
    sim = vehicle()
    b = backend(sim.tcp_url)
    assert not b.connected  # the constructor touches nothing
    b.connect()
    b.connect()  # idempotent
    s = sim.snapshot()
    assert s.mode == 2 and not s.armed  # ALT_HOLD; armed only before the first action
    assert sim.rates[0] == pytest.approx(0.1)  # HEARTBEAT asked for at 10 Hz
    assert sim.rates[30] == pytest.approx(0.05)  # ATTITUDE at 20 Hz
    # wait_for returns as soon as it holds: the bound is only for a loaded machine.
    assert sim.wait_for(lambda v: v.received.get("HEARTBEAT", 0) >= 1, 10.0)  # our GCS heartbeat
    assert sim.wait_for(lambda v: len(v.manual) >= 5, 10.0)
    assert {m[1] for m in sim.manual} == {255}  # MANUAL_CONTROL from the GCS id the vehicle obeys
    assert b.time_scale == pytest.approx(sim.config.speedup, rel=0.2)
    assert b.pose.depth == pytest.approx(0.0, abs=0.01)


def test_connect_over_udp(vehicle, backend) -> None:
    sim = vehicle()
    b = backend(sim.udp_url)
    b.connect()
    assert sim.snapshot().mode == 2


def test_no_heartbeat_is_a_link_error_naming_the_endpoint(backend) -> None:
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)  # accepts, never speaks
    url = f"tcp:127.0.0.1:{server.getsockname()[1]}"
    try:
        t0 = time.monotonic()
        with pytest.raises(LinkError, match=f"{url}: no HEARTBEAT"):
            backend(url, heartbeat_timeout=0.5).connect()
        assert time.monotonic() - t0 < 5
    finally:
        server.close()
    with pytest.raises(LinkError, match=url):  # nobody listening any more
        backend(url, heartbeat_timeout=0.5).connect()


def test_a_vehicle_that_is_not_a_submarine_is_refused(vehicle, backend) -> None:
    sim = vehicle(vehicle_type=2)
    with pytest.raises(LinkError, match="MAV_TYPE_QUADROTOR, not a submarine.*allow_any_type=1"):
        backend(sim.tcp_url).connect()
    backend(sim.tcp_url, allow_any_type=True).connect()


def test_a_vehicle_someone_else_armed_is_refused_unless_taken_over(vehicle, backend) -> None:
    sim = vehicle(armed=True, fs_pilot_input=0)  # the other pilot's input keeps it armed
    with pytest.raises(VehicleError, match="already armed by someone else.*take_over=1"):
        backend(sim.tcp_url).connect()
    assert sim.snapshot().armed  # we did not touch it
    b = backend(sim.tcp_url, take_over=True, allow_no_failsafe=True)
    r = Session(b).run("0 POINT 5 DURATION HOVER EXECUTE")
    assert r.ok, r.error
    b.close()
    assert not sim.snapshot().armed  # taken over: ours to disarm


@pytest.mark.slow
def test_the_square_without_a_position_estimate(vehicle, backend, tmp_path: Path) -> None:
    sim = vehicle(position_after=math.inf)  # a BlueROV2 without DVL or GPS
    b = backend(sim.tcp_url)
    trace = tmp_path / "t.jsonl"
    with Session(b, trace=trace) as s:
        r = s.run(SQUARE)
        assert r.ok, r.error
        truth = _truth(sim, b._frame)
    d, h = _closure(truth)  # where the vehicle really is: timed moves, closed-loop turns
    assert d < 0.5 and h < 10
    assert math.hypot(truth.x - r.pose.x, truth.y - r.pose.y) < 0.3  # dead reckoning
    assert {rec["pose_source"] for rec in read_trace(trace)} == {"dead-reckoned"}  # and the trace says so


@pytest.mark.slow
def test_depth_changes_close_on_measured_depth(vehicle, backend) -> None:
    sim = vehicle()
    b = backend(sim.tcp_url)
    with Session(b) as s:
        assert s.run("2 DEPTH GOTO_DEPTH EXECUTE").ok
        assert sim.snapshot().d == pytest.approx(2.0, abs=0.2)
        assert s.run("0 POINT 5 SPEED 2 DURATION ASCEND EXECUTE").ok
        assert sim.snapshot().d == pytest.approx(1.0, abs=0.2)
        r = s.run("SURFACE EXECUTE")
        assert r.ok, r.error
        snap = sim.snapshot()
        assert snap.d <= 0.2 and snap.mode == 2  # back in ALT_HOLD at the top
        assert r.pose.depth <= 0.2


def test_pilot_input_streams_at_10_hz_or_more_during_actions(vehicle, backend) -> None:
    sim = vehicle()
    b = backend(sim.tcp_url)
    with Session(b) as s:
        n0 = len(sim.manual)
        assert s.run("4 DURATION HOVER EXECUTE").ok
        times = [m[0] for m in sim.manual[n0:]]
    gaps = sorted(b - a for a, b in zip(times, times[1:], strict=False))
    # 20 Hz asked for, on the vehicle's clock. At a 10x speed-up a 10 ms wall hiccup of a loaded
    # machine is 0.1 s here (one of 76 ms was seen): so the typical gaps at the rate asked for
    # (median <= 0.1 s, p95 <= 0.25 s), and never one near the pilot-input failsafe's 3 s (the
    # largest under half of it). A stream at 5 Hz, or one that stops, fails.
    p95 = gaps[int(0.95 * (len(gaps) - 1))]
    assert len(times) >= 40 and gaps[len(gaps) // 2] <= 0.1 and p95 <= 0.25 and gaps[-1] < 1.5, gaps[-5:]


def test_estop_mid_action_disarms_and_confirms(vehicle, backend) -> None:
    sim = vehicle()
    b = backend(sim.tcp_url)
    s = Session(b)
    s.connect()
    ex = s.run_async("2 0 DURATION MOVE_FORWARD EXECUTE")
    assert sim.wait_for(lambda v: v.s.armed and v.s.sticks[0] > 200, 5.0)
    t0 = time.monotonic()
    s.estop.trigger("test")
    stop_took = time.monotonic() - t0
    result = ex.wait(5.0)
    assert result is not None and result.status == "estopped"
    assert isinstance(result.error, EmergencyStopped)
    snap = sim.snapshot()
    assert not snap.armed and snap.sticks == (0, 0, 500, 0)
    assert b.last_stop is not None and b.last_stop.disarm_seen is not None and stop_took < 1.0
    # resume() re-arms only when a new program starts
    assert s.release()
    time.sleep(0.3)
    assert not sim.snapshot().armed
    assert s.run("TAKE_PICTURE EXECUTE").ok
    assert sim.snapshot().armed and sim.snapshot().images == 1
    s.close()


def test_stop_forces_the_disarm_when_it_must(vehicle, backend) -> None:
    sim = vehicle(disarm_needs_force=True)
    b = backend(sim.tcp_url)
    s = Session(b)
    ex = s.run_async("2 0 DURATION HOVER EXECUTE")
    assert sim.wait_for(lambda v: v.s.armed, 5.0)
    s.estop.trigger("test")
    assert ex.wait(5.0).status == "estopped"
    assert b.last_stop.forced and b.last_stop.disarm_seen is not None
    assert not sim.snapshot().armed
    s.close()


@pytest.mark.slow
def test_link_loss_fails_the_program_and_neutral_follows_the_link_back(vehicle, backend, tmp_path: Path) -> None:
    sim = vehicle()
    b = backend(sim.tcp_url, link_timeout=1.0, stop_timeout=0.3)
    trace = tmp_path / "t.jsonl"
    s = Session(b, trace=trace)
    ex = s.run_async("TAKE_PICTURE 3 0 DURATION MOVE_FORWARD EXECUTE")
    assert sim.wait_for(lambda v: v.s.armed and v.s.sticks[0] > 200, 5.0)
    sim.cut_link()
    result = ex.wait(10.0)
    assert result is not None and result.status == "failed"
    assert "link lost" in str(result.error)
    n = len(sim.manual)
    sim.restore_link()
    assert sim.wait_for(lambda v: len(v.manual) > n + 3, 3.0)
    assert all(m[2:] == (0, 0, 500, 0) for m in sim.manual[n:])  # neutral once the link is back
    s.close()
    assert [r["action"] for r in read_trace(trace)] == ["TAKE_PICTURE"]  # the trace is kept


def test_arming_refused_quotes_the_vehicle(vehicle, backend, tmp_path: Path) -> None:
    sim = vehicle(arm_refusal="Arm: Leak detected")
    trace = tmp_path / "t.jsonl"
    with Session(backend(sim.tcp_url), trace=trace) as s:
        r = s.run("TAKE_PICTURE EXECUTE")
    assert r.status == "failed"
    msg = str(r.error)
    assert "arming refused: MAV_CMD_COMPONENT_ARM_DISARM ACKed MAV_RESULT_FAILED (4)" in msg
    assert "Arm: Leak detected" in msg


def test_not_ready_to_arm_quotes_the_prearm_text(vehicle, backend) -> None:
    sim = vehicle(ready_after=math.inf, prearm_report=0.5)
    with pytest.raises(VehicleError, match="not ready to arm after 1 s.*PreArm: Battery 1 unhealthy"):
        backend(sim.tcp_url, ready_timeout=1.0).connect()


def test_a_nacked_mode_names_command_and_reason(vehicle, backend) -> None:
    sim = vehicle(refuse_modes=(2,))
    with pytest.raises(VehicleError, match=r"mode ALT_HOLD \(2\) refused: MAV_CMD_DO_SET_MODE ACKed MAV_RESULT_FAILED"):
        backend(sim.tcp_url).connect()


def test_an_action_that_never_converges_fails_with_neutral_thrust(vehicle, backend) -> None:
    sim = vehicle(stuck=True)
    b = backend(sim.tcp_url, timeout_factor=0.1, timeout_margin=1.0)
    with Session(b) as s:
        r = s.run("9 0 ANGLE TURN_LEFT EXECUTE")
        assert r.status == "failed"
        assert "TURN_LEFT did not converge: heading error +90" in str(r.error)
        snap = sim.snapshot()
        assert snap.sticks == (0, 0, 500, 0) and not snap.armed


def test_the_vehicle_disarming_itself_fails_the_program(vehicle, backend) -> None:
    sim = vehicle()
    b = backend(sim.tcp_url)
    with Session(b) as s:
        ex = s.run_async("3 0 DURATION HOVER EXECUTE")
        assert sim.wait_for(lambda v: b.arm_state.value == "armed" and b._link.tel.armed, 5.0)  # the backend sees it
        with sim.lock:
            sim._disarm("Lost manual control")
        r = ex.wait(5.0)
        assert r.status == "failed" and "disarmed itself" in str(r.error) and "Lost manual control" in str(r.error)


def test_stop_from_another_thread_while_connecting_does_not_hang(vehicle, backend) -> None:
    sim = vehicle(ready_after=math.inf)
    b = backend(sim.tcp_url, ready_timeout=30.0)
    threading.Timer(0.5, b.stop).start()
    t0 = time.monotonic()
    with pytest.raises(ExecutionError, match="connecting to the vehicle stopped by the emergency stop"):
        b.connect()
    assert time.monotonic() - t0 < 5


def test_options_are_validated_and_pymavlink_is_named_when_missing(monkeypatch) -> None:
    from robochat.backends import BackendSpecError, load_backend
    from robochat.backends import mavlink as mod

    b = load_backend("mavlink", connect="tcp:127.0.0.1:5760", options={"take_over": "1", "turn_tolerance": "2"})
    assert isinstance(b, MavlinkBackend) and b.settings.take_over and b.settings.turn_tolerance == 2.0
    for bad, says in (("pilot_rate=5", "pilot_rate"), ("turn_tolerance=nan", "turn_tolerance"),
                      ("thrust_table=400:0.4,200:0.2", "increase"), ("nope=1", "unknown option 'nope'")):  # fmt: skip
        key, _, value = bad.partition("=")
        with pytest.raises(BackendSpecError, match=says):
            load_backend("mavlink", options={key: value})
    monkeypatch.setattr(mod, "_ml", None)
    with pytest.raises(SourceError, match=r"robochat\[mavlink\]"):
        MavlinkBackend("tcp:127.0.0.1:1")


def test_the_profile_table_configures_the_backend(tmp_path: Path) -> None:
    from robochat.backends import load_backend
    from robochat.errors import DataFileError
    from robochat.language import load_profile

    text = (ROOT / "robochat" / "data" / "profile.toml").read_text()
    prof = tmp_path / "bluerov2.toml"
    prof.write_text(
        text + '\n[backend.mavlink]\nconnect = "udpin:0.0.0.0:14551"\nthrust_table = [[300, 0.3], [900, 0.9]]\n'
    )
    b = load_backend("mavlink", profile=load_profile(prof))
    assert b.settings.connect == "udpin:0.0.0.0:14551" and b.settings.thrust_table == ((300, 0.3), (900, 0.9))
    assert load_backend("mavlink", profile=load_profile(prof), connect="tcp:127.0.0.1:5760").settings.connect == (
        "tcp:127.0.0.1:5760"
    )
    prof.write_text(text + "\n[backend.mavlink]\ndepth_tolerance = -1\n")
    with pytest.raises(DataFileError, match=r"bluerov2\.toml.*depth_tolerance"):
        load_backend("mavlink", profile=load_profile(prof))
