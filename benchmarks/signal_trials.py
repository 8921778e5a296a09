"""SIGINT, SIGTERM and SIGHUP at every phase of `robochat run --backend mavlink`: is the vehicle
ever left armed?

Run: ``python benchmarks/signal_trials.py [--trials 5] [--write]``. Each trial starts the
simulated ArduSub vehicle (``robochat.backends.mavlink_sim``, in this process, 10x speed-up,
its own failsafes OFF so that only RoboChat can disarm it) and a fresh ``robochat run``
subprocess on ``5 DURATION MOVE_FORWARD 5 DURATION HOVER EXECUTE``, and sends one signal at a
phase, detected on the vehicle's side:

* connecting: the vehicle has heard the first PARAM_REQUEST_READ (failsafes being read);
* arming: the vehicle has just armed (the ARM obeyed, its ACK on the way);
* mid-action: armed, with forward thrust;
* between actions: the first action's trace record is written, the second not yet;
* closing: the last trace record is written (the command is disarming and closing).

Per signal and phase: the exit codes, how often the vehicle was armed when RoboChat had exited
(the target is never), and signal -> the vehicle disarmed, on its own side (when it was armed). The
vehicle's own clock runs 10x, RoboChat's wall-clock timeouts do not: times are wall ms.
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _machine import machine  # noqa: E402
from _report import add_write_option, invocation, markdown_table, sig, write_section  # noqa: E402

from robochat.backends.mavlink_sim import SimConfig, VehicleSimulator  # noqa: E402

SIGNALS = {"SIGINT": signal.SIGINT, "SIGTERM": signal.SIGTERM, "SIGHUP": signal.SIGHUP}
PHASES = ("connecting", "arming", "mid-action", "between actions", "closing")
PROGRAM = "5 DURATION MOVE_FORWARD 5 DURATION HOVER EXECUTE\n"


def _lines(path: Path) -> int:
    try:
        return sum(1 for line in path.read_text().splitlines() if line.strip())
    except OSError:
        return 0


def _reached(phase: str, sim: VehicleSimulator, trace: Path) -> bool:
    s = sim.s
    if phase == "connecting":
        return sim.received.get("PARAM_REQUEST_READ", 0) > 0
    if phase == "arming":
        return s.armed
    if phase == "mid-action":
        return s.armed and s.sticks[0] > 200
    return _lines(trace) >= (1 if phase == "between actions" else 2)


def trial(sig_name: str, phase: str, workdir: Path) -> dict[str, object]:
    sim = VehicleSimulator(SimConfig(speedup=10.0, ready_after=0.5, align_after=0.6, fs_pilot_input=0,
                                     fs_gcs_enable=0)).start()  # fmt: skip
    prog, trace = workdir / "p.rc", workdir / "t.jsonl"
    prog.write_text(PROGRAM)
    trace.unlink(missing_ok=True)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "robochat", "run", str(prog), "--backend", "mavlink", "--connect", sim.tcp_url,
           "--trace", str(trace), "--quiet", "--backend-option", "allow_no_failsafe=1"]  # fmt: skip
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        # the phase on the vehicle's side, polled without the simulator's lock (a hint, not a barrier)
        end = time.monotonic() + 60
        while not _reached(phase, sim, trace) and proc.poll() is None and time.monotonic() < end:
            time.sleep(0.001)
        sent = time.monotonic()
        armed_at_signal = sim.s.armed
        if proc.poll() is None:
            proc.send_signal(SIGNALS[sig_name])
        disarmed_after = None
        while proc.poll() is None and time.monotonic() - sent < 60:
            if armed_at_signal and disarmed_after is None and not sim.s.armed:
                disarmed_after = time.monotonic() - sent
            time.sleep(0.001)
        if proc.poll() is None:
            proc.kill()
        _, err = proc.communicate(timeout=30)
        armed_after_exit = sim.snapshot().armed
        if armed_at_signal and disarmed_after is None and not armed_after_exit:
            disarmed_after = time.monotonic() - sent
        return {"code": proc.returncode, "armed_after_exit": armed_after_exit, "armed_at_signal": armed_at_signal,
                "disarm_s": disarmed_after, "traceback": "Traceback" in err,
                "said_may_be_armed": "may still be" in (err.strip().splitlines() or [""])[-1]}  # fmt: skip
    finally:
        if proc.poll() is None:
            proc.kill()
        sim.stop()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=5, help="trials per signal and phase (default 5)")
    add_write_option(ap)
    args = ap.parse_args()
    where = machine()
    print(where, flush=True)
    rows = []
    total_armed = 0
    with tempfile.TemporaryDirectory() as tmp:
        for sig_name in SIGNALS:
            for phase in PHASES:
                results = [trial(sig_name, phase, Path(tmp)) for _ in range(args.trials)]
                codes = Counter(r["code"] for r in results)
                armed = sum(bool(r["armed_after_exit"]) for r in results)
                total_armed += armed
                ms = [float(r["disarm_s"]) * 1000 for r in results if r["disarm_s"] is not None]
                rows.append([
                    sig_name, phase, len(results), ", ".join(f"{c}: {n}" for c, n in sorted(codes.items())),
                    sum(bool(r["armed_at_signal"]) for r in results), armed,
                    sig(statistics.median(ms)) if ms else "-", sig(max(ms)) if ms else "-",
                    sum(bool(r["traceback"]) for r in results),
                ])  # fmt: skip
                print(" | ".join(str(c) for c in rows[-1]), flush=True)
    table = markdown_table(["signal", "phase", "trials", "exit codes", "armed at the signal",
                            "armed after exit", "signal -> vehicle disarmed p50 ms", "max ms", "tracebacks"],
                           rows)  # fmt: skip
    print(table)
    verdict = (f"{total_armed} of {len(rows) * args.trials} trials left the vehicle armed after RoboChat exited "
               "(target: none).")  # fmt: skip
    print(verdict)
    if args.write:
        body = (
            "`robochat run --backend mavlink` against the simulated vehicle (10x speed-up, its own failsafes off, "
            "so only RoboChat can disarm it), one signal per trial at each phase, detected on the vehicle's "
            "side. Exit 1: the e-stop (the run was e-stopped); 130: interrupted before a program ran.\n\n"
            + table + "\n\n" + verdict
        )
        path = write_section("signal_trials", "Signals at every phase (MAVLink)", command=invocation(),
                             machine=where, body=body)  # fmt: skip
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
