"""The safety contract under faults, against the simulated vehicle (docs/mavlink.md).

Every test asserts the SIMULATOR's own state (armed or not, its sticks, its parameters), not
what the backend believes. Most run the vehicle with its own failsafes off
(``fs_pilot_input=0, fs_gcs_enable=0``, and ``allow_no_failsafe=1`` on our side), so that a
disarm seen can only be RoboChat's.
"""

from __future__ import annotations

import json
import logging
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("pymavlink")

from robochat.backends._mavlink_ids import CMD_ARM, CMD_INTERVAL  # noqa: E402
from robochat.backends.frame import wrap180  # noqa: E402
from robochat.backends.mavlink import ArmState, VehicleError  # noqa: E402
from robochat.errors import ExecutionError  # noqa: E402
from robochat.interpreter import Session  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
NO_FS = {"fs_pilot_input": 0, "fs_gcs_enable": 0}  # the vehicle's own failsafes off: only RoboChat disarms


def _moving(sim) -> bool:
    return sim.wait_for(lambda v: v.s.armed and v.s.sticks[0] > 200, 20.0)


def _robochat(*args: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "robochat", *args], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip


def _said(sim, text: str) -> bool:
    return any(text in t for _, t in sim.events())


@pytest.mark.slow
# -- signals (a subprocess: the real handlers) ------------------------------------------------
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_mid_move_are_the_estop(vehicle, tmp_path: Path, sig: int) -> None:
    sim = vehicle(**NO_FS)
    prog = tmp_path / "long.rc"
    prog.write_text("6 0 0 DURATION MOVE_FORWARD EXECUTE\n")
    proc = _robochat("run", str(prog), "--backend", "mavlink", "--connect", sim.tcp_url,
                     "--backend-option", "allow_no_failsafe=1")  # fmt: skip
    try:
        assert _moving(sim), proc.stderr
        proc.send_signal(sig)
        assert sim.wait_for(lambda v: not v.s.armed, 5.0)  # before: killed at once, armed with its stick
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
    snap = sim.snapshot()
    assert not snap.armed and snap.sticks == (0, 0, 500, 0)
    assert _said(sim, "Disarming motors")  # RoboChat's disarm, not a failsafe's
    assert proc.returncode == 1, err
    assert "Traceback" not in err


@pytest.mark.slow
def test_sighup_during_a_replay_is_the_estop(vehicle, tmp_path: Path) -> None:
    sim = vehicle(**NO_FS)
    journal = tmp_path / "dive.jsonl"
    records: list[dict] = [{"type": "session", "version": 1, "source": "test"}]
    for i, word in enumerate("6 0 DURATION MOVE_FORWARD EXECUTE".split()):
        records.append({"type": "card", "t": float(i), "token": word, "marker": -1, "since": float(i)})
    records.append({"type": "end", "t": 100.0, "frames": 0})
    journal.write_text("".join(json.dumps(r) + "\n" for r in records))
    proc = _robochat("replay", str(journal), "--backend", "mavlink", "--connect", sim.tcp_url,
                     "--backend-option", "allow_no_failsafe=1")  # fmt: skip
    try:
        assert _moving(sim), proc.stderr
        proc.send_signal(signal.SIGHUP)  # the terminal closed
        assert sim.wait_for(lambda v: not v.s.armed, 5.0)
        _out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
    assert not sim.snapshot().armed and _said(sim, "Disarming motors")
    assert proc.returncode == 1 and "interrupted (SIGHUP (the terminal closed))" in err, err
    assert "Traceback" not in err


@pytest.mark.slow
def test_killed_mid_move_the_vehicle_failsafe_disarms_as_announced(vehicle, tmp_path: Path) -> None:
    sim = vehicle()  # the firmware's defaults: FS_PILOT_INPUT 2, FS_PILOT_TIMEOUT 3 s
    prog = tmp_path / "long.rc"
    prog.write_text("6 0 0 DURATION MOVE_FORWARD EXECUTE\n")
    proc = _robochat("run", str(prog), "--backend", "mavlink", "--connect", sim.tcp_url)
    try:
        assert _moving(sim), proc.stderr
        t_kill = sim.snapshot().t
        proc.kill()  # kill -9: nothing of RoboChat runs any more
        proc.wait(5)
        assert sim.wait_for(lambda v: not v.s.armed, 5.0)
    finally:
        if proc.poll() is None:
            proc.kill()
    err = proc.stderr.read() if proc.stderr else ""
    t_off = next(t for t, text in sim.events() if text == "Lost manual control")
    assert 2.5 < t_off - t_kill < 3.6  # vehicle seconds: its own pilot-input failsafe, at FS_PILOT_TIMEOUT
    assert "if RoboChat dies, the vehicle disarms 3.0 s later" in err  # said at connect
    assert "set_failsafe=1" in err  # 3 s is over the 1 s limit: how to fix it


# -- link faults (in-process) ------------------------------------------------------------------
def _armed_moving_session(vehicle, backend, **settings):
    sim = vehicle(**NO_FS)
    settings = {"allow_no_failsafe": True, "link_timeout": 0.5, "stop_timeout": 0.3, "disarm_deadline": 8.0,
                **settings}  # fmt: skip
    b = backend(sim.tcp_url, **settings)
    s = Session(b)
    ex = s.run_async("6 0 0 DURATION MOVE_FORWARD EXECUTE")
    assert _moving(sim)
    return sim, b, s, ex


def _close_in_thread(s: Session) -> tuple[threading.Thread, list[BaseException]]:
    errors: list[BaseException] = []

    def run() -> None:
        try:
            s.close()
        except BaseException as exc:  # noqa: BLE001 - reported to the test
            errors.append(exc)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t, errors


@pytest.mark.slow
@pytest.mark.parametrize("fault", ["freeze", "cut"])
def test_a_frozen_or_cut_link_ends_disarmed_once_it_returns(vehicle, backend, fault: str) -> None:
    sim, b, s, ex = _armed_moving_session(vehicle, backend)
    (sim.freeze if fault == "freeze" else sim.cut_link)()
    r = ex.wait(10.0)
    assert r is not None and r.status == "failed" and "link lost" in str(r.error)
    assert sim.snapshot().armed  # nothing reached it: still armed (before: nobody retried)
    closer, errors = _close_in_thread(s)  # close() keeps retrying while the link is down
    time.sleep(0.5)
    assert closer.is_alive()
    back = time.monotonic()
    (sim.thaw if fault == "freeze" else sim.restore_link)()
    assert sim.wait_for(lambda v: not v.s.armed, 3.0)
    took = time.monotonic() - back
    closer.join(10.0)
    assert not closer.is_alive() and not errors, errors
    snap = sim.snapshot()
    assert not snap.armed and snap.sticks == (0, 0, 500, 0) and _said(sim, "Disarming motors")
    assert took < 3.0  # bounded: link back + the retry period (the target is 1 s on the firmware)


@pytest.mark.slow
def test_estop_while_the_link_is_down_disarms_when_it_returns(vehicle, backend) -> None:
    sim, b, s, ex = _armed_moving_session(vehicle, backend, link_timeout=5.0)
    sim.cut_link()
    s.estop.trigger("test")  # stop() cannot be confirmed: 0.3 s, then the session ends
    r = ex.wait(10.0)
    assert r is not None and r.status == "estopped"
    assert sim.snapshot().armed
    closer, errors = _close_in_thread(s)
    time.sleep(0.5)
    sim.restore_link()
    closer.join(10.0)
    assert not errors and not sim.snapshot().armed


@pytest.mark.slow
def test_a_link_that_never_returns_ends_with_a_plain_last_line(vehicle, tmp_path: Path, capsys) -> None:
    from robochat.cli import main

    sim = vehicle(**NO_FS)
    prog = tmp_path / "long.rc"
    prog.write_text("6 0 0 DURATION MOVE_FORWARD EXECUTE\n")

    def cut() -> None:
        if _moving(sim):
            sim.cut_link()

    threading.Thread(target=cut, daemon=True).start()
    argv = ["run", str(prog), "--backend", "mavlink", "--connect", sim.tcp_url, "--backend-option",
            "allow_no_failsafe=1", "--backend-option", "link_timeout=0.5", "--backend-option",
            "disarm_deadline=1"]  # fmt: skip
    assert main(argv) == 1
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert "the vehicle may still be armed" in last and "link is down" in last
    assert "will NOT disarm it (FS_PILOT_INPUT=0" in last  # what its own failsafe does: nothing
    assert sim.snapshot().armed  # true: it is, and nobody claimed otherwise


@pytest.mark.slow
def test_the_vehicle_process_dies_close_says_so_without_a_traceback(vehicle, backend, capfd) -> None:
    sim = vehicle()
    b = backend(sim.tcp_url, link_timeout=0.5, disarm_deadline=1.0)
    s = Session(b)
    ex = s.run_async("6 0 0 DURATION MOVE_FORWARD EXECUTE")
    assert _moving(sim)
    sim.stop()  # the autopilot reboots, the TCP peer is gone
    r = ex.wait(10.0)
    assert r is not None and r.status == "failed"
    with pytest.raises(VehicleError, match=r"may still be armed.*disarms it 3\.0 s after the last pilot input"):
        s.close()
    out, err = capfd.readouterr()
    assert "Attempting reconnect" not in out + err and "EOF on TCP" not in out + err  # into the log


@pytest.mark.slow
# -- commands without answers -------------------------------------------------------------------
def test_a_lost_arm_ack_is_believed_from_the_heartbeat_and_disarmed_at_the_end(vehicle, backend) -> None:
    sim = vehicle(lost_acks=(CMD_ARM,), **NO_FS)  # every ARM/disarm obeyed, its ACK lost
    b = backend(sim.tcp_url, allow_no_failsafe=True)
    with Session(b) as s:
        r = s.run("0 POINT 5 DURATION HOVER EXECUTE")
        assert r.ok, r.error  # the HEARTBEAT said armed: believed over the missing ACK
        assert sim.snapshot().armed
    assert not sim.snapshot().armed  # before: "arming refused", never disarmed


@pytest.mark.slow
def test_an_arm_without_ack_or_heartbeat_counts_as_possibly_armed(vehicle, backend) -> None:
    sim = vehicle(**NO_FS)
    b = backend(sim.tcp_url, allow_no_failsafe=True, stop_timeout=0.3, link_timeout=10.0)
    s = Session(b)
    s.connect()
    sim.mute()  # one way: the vehicle obeys the ARM, but neither its ACK nor its HEARTBEAT arrives
    r = s.run("0 POINT 5 DURATION HOVER EXECUTE")
    assert r.status == "failed" and "it may have armed" in str(r.error)
    assert sim.snapshot().armed or _said(sim, "Disarming motors")  # it did arm
    closer, errors = _close_in_thread(s)  # still ours: close() disarms until a HEARTBEAT confirms it
    time.sleep(0.3)
    sim.unmute()
    closer.join(10.0)
    assert not errors and b.arm_state is ArmState.DISARMED
    assert not sim.snapshot().armed  # before: never disarmed (it "never recorded that it armed")


def test_stop_while_connecting_to_an_autopilot_that_never_acks_intervals(vehicle, backend) -> None:
    sim = vehicle(unanswered=(CMD_INTERVAL,))
    b = backend(sim.tcp_url)
    threading.Timer(0.3, b.stop).start()
    t0 = time.monotonic()
    with pytest.raises(ExecutionError, match="connecting to the vehicle stopped by the emergency stop"):
        b.connect()
    assert time.monotonic() - t0 < 5.0  # before: 15 s of unanswered SET_MESSAGE_INTERVALs
    assert not sim.snapshot().armed


# -- readiness: the heading --------------------------------------------------------------------
@pytest.mark.slow
def test_a_cold_boot_waits_for_the_heading_and_turns_the_commanded_way(vehicle, backend, caplog) -> None:
    sim = vehicle(align_after=5.3, ready_after=3.0, yaw=200.0)  # the firmware's cold boot: yaw 0.0 until 5.3 s
    b = backend(sim.tcp_url)
    with caplog.at_level(logging.WARNING, logger="robochat.backends.mavlink"), Session(b) as s:
        r = s.run("9 0 ANGLE TURN_LEFT EXECUTE")
        assert r.ok, r.error
        snap = sim.snapshot()
    assert snap.armed_at >= sim.config.align_after  # never armed on the unaligned heading
    assert "waiting up to 30 s for the vehicle's heading" in caplog.text
    turned = wrap180(200.0 - snap.yaw)  # a left turn is counter-clockwise: the compass heading falls
    assert abs(turned - 90.0) < 10.0


def test_a_heading_that_never_aligns_is_refused(vehicle, backend) -> None:
    sim = vehicle(align_after=math.inf)
    with pytest.raises(VehicleError, match=r"heading is not valid after 1 s \(EKF_STATUS_REPORT flags 0x400"):
        backend(sim.tcp_url, heading_timeout=1.0).connect()
    assert not sim.snapshot().armed


# -- the vehicle's failsafes ---------------------------------------------------------------------
def test_a_pilot_input_failsafe_off_is_refused_unless_overridden(vehicle, backend) -> None:
    sim = vehicle(fs_pilot_input=0)
    with pytest.raises(VehicleError, match=r"refusing to arm.*FS_PILOT_INPUT=0.*set_failsafe=1.*allow_no_failsafe=1"):
        backend(sim.tcp_url).connect()
    assert not sim.snapshot().armed
    b = backend(sim.tcp_url, allow_no_failsafe=True)
    with Session(b) as s:
        assert s.run("TAKE_PICTURE EXECUTE").ok
        assert sim.snapshot().armed
    assert not sim.snapshot().armed


@pytest.mark.slow
def test_set_failsafe_sets_the_parameters_for_the_session_and_restores_them(vehicle, backend) -> None:
    # 1x: at 10x a 1 s FS_PILOT_TIMEOUT would be 0.1 s of wall clock on a loaded machine.
    sim = vehicle(fs_pilot_input=0, speedup=1.0)
    b = backend(sim.tcp_url, set_failsafe=True)
    with Session(b) as s:
        assert sim.params["FS_PILOT_INPUT"] == 2 and sim.params["FS_PILOT_TIMEOUT"] == 1.0
        assert b.failsafes.disarms_after() == 1.0
        assert s.run("0 POINT 5 DURATION HOVER EXECUTE").ok
    assert sim.params["FS_PILOT_INPUT"] == 0 and sim.params["FS_PILOT_TIMEOUT"] == 3.0  # restored
    assert not sim.snapshot().armed


def test_the_firmware_defaults_arm_with_a_warning(vehicle, backend, caplog) -> None:
    sim = vehicle()
    with caplog.at_level(logging.WARNING, logger="robochat.backends.mavlink"), Session(backend(sim.tcp_url)) as s:
        assert s.run("TAKE_PICTURE EXECUTE").ok
    assert "if RoboChat dies, the vehicle disarms 3.0 s later" in caplog.text
    assert "more than the limit of 1 s" in caplog.text and "FS_PILOT_TIMEOUT to 1" in caplog.text


def test_a_stop_that_waited_for_close_returns_quietly(vehicle, backend) -> None:
    """A signal's stop thread that waited for the lock while ``close()`` gave up on a frozen
    vehicle finds the link closed and returns: it does not disarm on a closed link (it raised
    AttributeError on its thread, a traceback on the user's terminal)."""
    sim = vehicle(**NO_FS)
    b = backend(sim.tcp_url, allow_no_failsafe=True, disarm_deadline=0.5, stop_timeout=0.3)
    b.connect()
    b._arm_state = ArmState.UNCERTAIN  # as after an ARM whose answer was lost
    sim.freeze()
    errors: list[BaseException] = []

    def stop() -> None:
        try:
            b.stop()
        except BaseException as exc:  # noqa: BLE001 - what the signal's thread would die of
            errors.append(exc)

    try:
        with b._stop_lock:  # close() below takes it again (an RLock); stop() waits for it
            thread = threading.Thread(target=stop)
            thread.start()
            time.sleep(0.2)
            with pytest.raises(VehicleError, match="may still be armed"):
                b.close()
        thread.join(10.0)
    finally:
        sim.thaw()
    assert not thread.is_alive() and errors == []
