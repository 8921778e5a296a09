"""E-stop edge cases and faults on the way out (issue 13 items 5, 8, 9; issue 14 item 5)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from robochat.cli import main
from robochat.errors import EmergencyStopped
from robochat.interpreter import Session, SimRobot
from robochat.interpreter.trace import TraceWriter, read_trace

ROOT = Path(__file__).resolve().parents[2]


def _wait_running(s: Session) -> None:
    deadline = time.monotonic() + 5.0
    while s.state != "running" and time.monotonic() < deadline:
        time.sleep(0.001)


@pytest.mark.parametrize("trial", range(10))
def test_a_trigger_released_at_once_still_ends_the_running_program_estopped(trial: int) -> None:
    s = Session(SimRobot(realtime=True, time_scale=20.0))
    ex = s.run_async("8 REPEAT 1 DURATION HOVER END")  # 0.4 s of wall time
    _wait_running(s)
    time.sleep(0.02 + 0.005 * trial)
    s.estop.trigger("blink")
    s.estop.release()  # within microseconds: the program must see the event, not the level
    r = ex.wait(5.0)
    assert r is not None and r.status == "estopped" and r.n_done < 8
    assert isinstance(r.error, EmergencyStopped) and "blink" in str(r.error)
    assert s.state == "idle"  # released: the next program may run
    assert s.run("STOP").ok


def test_a_trigger_released_at_once_in_the_externally_clocked_mode() -> None:
    s = Session(SimRobot())
    ex = s.start("4 DURATION HOVER HOVER", t0=0.0)
    ex.advance(1.0)
    s.estop.trigger("blink", at=1.5)
    s.estop.release()
    ex.advance(2.0)
    assert ex.outcome is not None and ex.outcome.status == "estopped" and ex.outcome.t_end == 1.5


def test_the_cut_action_is_marked_aborted_with_the_seconds_it_ran(tmp_path: Path) -> None:
    path = tmp_path / "t.jsonl"
    s = Session(SimRobot(realtime=True, time_scale=10.0), trace=path)
    ex = s.run_async("2 DURATION HOVER 5 0 DURATION HOVER")
    deadline = time.monotonic() + 5
    while s.trace is not None and s.trace.count < 1 and time.monotonic() < deadline:  # the first HOVER is done
        time.sleep(0.005)
    time.sleep(0.1)
    s.estop.trigger("test")
    r = ex.wait(5)
    s.close()
    assert r is not None and r.status == "estopped" and r.cut == 2
    first, cut = read_trace(path)
    assert "aborted" not in first and "ran" not in first
    assert cut["aborted"] is True and 0 < cut["ran"] < 50 and cut["ran"] == pytest.approx(cut["t_end"] - cut["t_start"])


DEAF = """
import time


class Deaf:
    clock = "real"

    def perform(self, command):
        time.sleep(command.duration)  # ignores stop()

    def stop(self):
        pass
"""


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_a_second_ctrl_c_gives_up_on_a_backend_that_ignores_stop(tmp_path: Path) -> None:
    (tmp_path / "deaf.py").write_text(DEAF)
    (tmp_path / "p.rc").write_text("6 0 DURATION HOVER\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "robochat", "run", "p.rc", "--backend", "./deaf.py:Deaf"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        assert proc.stdout is not None
        while "HOVER" not in proc.stdout.readline():  # the action has started
            assert time.monotonic() < deadline
        proc.send_signal(signal.SIGINT)
        time.sleep(0.3)
        assert proc.poll() is None  # the first Ctrl-C waits for the backend to stop
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=10)  # a third Ctrl-C was needed before
    finally:
        if proc.poll() is None:
            proc.kill()
    err = proc.stderr.read() if proc.stderr else ""
    assert rc == 130 and "no longer waiting" in err and "Traceback" not in err


# -- --time-scale and other option values ---------------------------------------------------
@pytest.mark.parametrize(
    "argv",
    [
        ["--time-scale", "0", "--realtime"],
        ["--time-scale", "-1", "--realtime"],
        ["--time-scale", "nan", "--realtime"],
        ["--time-scale", "3"],  # no --realtime: nothing to speed up
    ],
)
def test_a_time_scale_that_means_nothing_is_a_usage_error(tmp_path: Path, argv: list[str], capsys) -> None:  # type: ignore[no-untyped-def]
    f = tmp_path / "p.rc"
    f.write_text("HOVER\n")
    assert main(["run", str(f), *argv]) == 2
    assert "--time-scale" in capsys.readouterr().err


@pytest.mark.slow
def test_a_time_scale_is_honoured_with_the_realtime_simulator(tmp_path: Path) -> None:
    # 20 minutes of robot time at 1000 x: about a second; ignored, it would run for 20 minutes,
    # far past the generous hang guard (no speed asserted: the machine is noisy)
    f = tmp_path / "p.rc"
    f.write_text("6 0 0 DURATION HOVER HOVER\n")
    cmd = [sys.executable, "-m", "robochat", "run", str(f), "--realtime", "--time-scale", "1000", "--quiet"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr


@pytest.mark.parametrize("fps", ["nan", "-5", "0", "inf", "fast"])
def test_a_bad_fps_is_a_usage_error_with_the_whole_message(tmp_path: Path, fps: str, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["watch", str(tmp_path), "--fps", fps]) == 2
    err = capsys.readouterr().err
    assert "--fps" in err and "frames per second" in err and repr(fps) in err


def test_the_simulator_refuses_a_nan_time_scale() -> None:
    with pytest.raises(ValueError):
        SimRobot(realtime=True, time_scale=float("nan"))


# -- full disk, files left alone ------------------------------------------------------------
@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_a_trace_on_a_full_disk_fails_the_program_and_close_does_not_raise(capsys) -> None:  # type: ignore[no-untyped-def]
    s = Session(SimRobot(), trace="/dev/full")
    r = s.run("HOVER STOP")
    assert r.status == "failed" and "No space" in str(r.error)
    s.close()  # raised OSError before
    tw = TraceWriter("/dev/full")
    tw.close()


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_run_with_a_trace_on_a_full_disk_exits_1_without_a_traceback(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    f = tmp_path / "p.rc"
    f.write_text("HOVER\n")
    assert main(["run", str(f), "--trace", "/dev/full"]) == 1
    err = capsys.readouterr().err
    assert "No space" in err and "Traceback" not in err


def test_a_refused_run_leaves_an_earlier_trace_alone(tmp_path: Path) -> None:
    trace = tmp_path / "t.jsonl"
    f = tmp_path / "p.rc"
    f.write_text("HOVER\n")
    assert main(["run", str(f), "--trace", str(trace)]) == 0
    before = trace.read_text()
    s = Session(SimRobot(), trace=trace)  # a session whose only program is refused
    with pytest.raises(Exception):  # noqa: B017 - the envelope error
        s.run("4 5 DEPTH GOTO_DEPTH")
    s.close()
    assert trace.read_text() == before


def test_a_writer_that_cannot_write_is_reported_before_anything_moves(tmp_path: Path) -> None:
    from robochat.errors import SourceError

    with pytest.raises(SourceError):
        TraceWriter(tmp_path)  # a folder


def test_the_trace_is_at_its_name_after_a_kill(tmp_path: Path) -> None:
    # Crash safety: records are at the file's own name, flushed, while the run goes on.
    path = tmp_path / "t.jsonl"
    s = Session(SimRobot(realtime=True, time_scale=100.0), trace=path)
    ex = s.run_async("5 0 REPEAT 0 POINT 1 DURATION HOVER END")
    time.sleep(0.1)
    assert path.exists() and read_trace(path)
    s.estop.trigger("end")
    ex.wait(5)
    s.close()


def test_many_triggers_and_releases_from_other_threads_never_leave_a_program_running() -> None:
    s = Session(SimRobot(realtime=True, time_scale=50.0))
    ex = s.run_async("1 0 REPEAT 1 DURATION HOVER END")
    _wait_running(s)
    threads = [threading.Thread(target=lambda: (s.estop.trigger("t"), s.estop.release())) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    r = ex.wait(5)
    assert r is not None and r.status == "estopped"
