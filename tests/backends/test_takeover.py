"""Pilot takeover beside QGroundControl: another pilot's sticks end RoboChat's program and leave
the vehicle to them (armed, RoboChat silent); it is handed back by neutral sticks."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from robochat.cli import main


def _pilot(sim, sticks: tuple[int, int, int, int], seconds: float, stop: threading.Event) -> None:  # type: ignore[no-untyped-def]
    end = time.monotonic() + seconds
    while time.monotonic() < end and not stop.is_set():
        sim.pilot(*sticks)
        time.sleep(0.1)  # QGroundControl's joystick rate


def test_the_pilots_sticks_take_over_and_leave_the_vehicle_to_them(vehicle, tmp_path: Path, capsys) -> None:
    sim = vehicle(speedup=2.0)
    prog = tmp_path / "long.rc"
    prog.write_text("3 0 DURATION MOVE_FORWARD EXECUTE\n")
    done: list[int] = []
    runner = threading.Thread(target=lambda: done.append(main(["run", str(prog), "--backend", "mavlink",
                                                                "--connect", sim.tcp_url, "-q"])))  # fmt: skip
    runner.start()
    stop = threading.Event()
    pilot = threading.Thread(target=_pilot, args=(sim, (0, 0, 500, 400), 6.0, stop))  # the pilot yaws
    try:
        assert sim.wait_for(lambda v: v.s.armed and v.s.sticks[0] > 100, 30.0)
        pilot.start()
        runner.join(20.0)
        assert not runner.is_alive() and done == [1]
        time.sleep(0.5)
        snap = sim.snapshot()
        assert snap.armed  # left to the pilot, not disarmed under their hands
        assert snap.sticks == (0, 0, 500, 400)  # only the pilot's sticks: RoboChat went quiet
    finally:
        stop.set()
        runner.join(5.0)
        if pilot.is_alive():
            pilot.join(5.0)
    err = capsys.readouterr().err
    assert "pilot takeover: system 255 component 190" in err
    assert "the vehicle is theirs (left armed)" in err
    assert not any(text == "Disarming motors" for _, text in sim.events())


@pytest.mark.slow
def test_a_program_waits_for_the_hand_back(vehicle, backend) -> None:
    pytest.importorskip("pymavlink")
    from robochat.backends.mavlink import PilotTakeover
    from robochat.interpreter.model import Command

    sim = vehicle(speedup=2.0)
    b = backend(sim.tcp_url, handback_quiet=1.0)
    b.connect()
    move = Command("MOVE_FORWARD", "forward", {"speed": 0.5, "duration": 20.0}, 20.0, distance=10.0)
    stop = threading.Event()
    pilot = threading.Thread(target=_pilot, args=(sim, (300, 0, 500, 0), 1.5, stop))
    try:
        timer = threading.Timer(1.0, pilot.start)
        timer.start()
        with pytest.raises(PilotTakeover, match="pilot takeover"):
            b.perform(move)
        b.stop()  # what the interpreter does after a failed action: nothing, the pilot has it
        assert sim.snapshot().armed
        with pytest.raises(PilotTakeover, match="still has the vehicle"):
            b.resume()
            b.perform(Command("HOVER", "hover", {"duration": 0.5}, 0.5))
    finally:
        stop.set()
        pilot.join(5.0)
    time.sleep(1.2)  # the pilot's sticks neutral (silent) for handback_quiet
    b.resume()
    b.perform(Command("HOVER", "hover", {"duration": 0.5}, 0.5))  # RoboChat drives again
    assert sim.snapshot().armed
