"""E-stop on the MAVLink backend: trigger -> disarm seen in the vehicle's HEARTBEAT.

Run: ``python benchmarks/estop_disarm.py [--trials 50] [--write]``. The simulated ArduSub vehicle
(``robochat.backends.mavlink_sim``) runs in its own process, at real-time speed, on a loopback
TCP port; the backend drives it through a Session. Each trial arms the vehicle with a long
MOVE_FORWARD, lets it run a random 0.2-0.6 s, then triggers the session's e-stop and takes the
times that ``stop()`` reports: the disarm's COMMAND_ACK, and the first HEARTBEAT showing the
vehicle disarmed. The peer, in the same run: the same with the vehicle's HEARTBEAT left at its
default 1 Hz instead of the 10 Hz the backend asks for (the reference measured p50 0.435 s /
p99 0.919 s at 1 Hz and 46 / 104 ms at 10 Hz on the real firmware). Target: p99 <= 250 ms.
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _machine import machine  # noqa: E402
from _report import add_write_option, invocation, markdown_table, pct, sig, write_section  # noqa: E402

from robochat.backends.mavlink import MavlinkBackend  # noqa: E402
from robochat.interpreter import Session  # noqa: E402


def _vehicle() -> tuple[subprocess.Popen, str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "robochat.backends.mavlink_sim", "--tcp", "0"], env=env,
                            stdout=subprocess.PIPE, text=True)  # fmt: skip
    assert proc.stdout is not None
    line = proc.stdout.readline()
    return proc, line.split()[-1]


def trials(n: int, heartbeat_rate: float, rng: random.Random) -> dict[str, list[float]]:
    proc, url = _vehicle()
    out: dict[str, list[float]] = {"trigger->stop returned": [], "trigger->ACK": [], "trigger->disarm seen": []}
    try:
        time.sleep(3.5)  # the vehicle's pre-arm checks pass 3 s after boot (ref "Identity")
        # At 1 Hz the disarm's HEARTBEAT may come a second later: give stop() the time to see it.
        backend = MavlinkBackend(url, heartbeat_rate=heartbeat_rate, stop_timeout=2.5)
        with Session(backend) as s:
            for _ in range(n):
                if s.estop.latched:
                    s.release()
                ex = s.run_async("6 0 DURATION MOVE_FORWARD EXECUTE")
                while not (backend._we_armed and backend._link.tel.armed) and not ex.done:
                    time.sleep(0.005)
                time.sleep(rng.uniform(0.2, 0.6))
                t0 = time.monotonic()
                s.estop.trigger("benchmark")
                out["trigger->stop returned"].append(time.monotonic() - t0)
                ex.wait(10.0)
                rep = backend.last_stop
                if rep is None or rep.disarm_seen is None or rep.ack is None:
                    raise RuntimeError("a stop did not see the disarm")
                out["trigger->ACK"].append(rep.ack)
                out["trigger->disarm seen"].append(rep.disarm_seen)
    finally:
        proc.terminate()
        proc.wait(5)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=50, help="e-stops at 10 Hz HEARTBEAT (default 50)")
    ap.add_argument("--peer-trials", type=int, default=20, help="e-stops at the default 1 Hz (default 20)")
    add_write_option(ap)
    args = ap.parse_args()
    rng = random.Random(12)
    where = machine()
    print(where, flush=True)
    results = {
        "10 Hz (asked for)": trials(args.trials, 10.0, rng),
        "1 Hz (default, peer)": trials(args.peer_trials, 1.0, rng),
    }
    rows = []
    for label, res in results.items():
        for what, xs in res.items():
            ms = [x * 1000 for x in xs]
            rows.append([label, what, len(ms), sig(statistics.median(ms)), sig(pct(ms, 99)), sig(max(ms))])
    table = markdown_table(["vehicle HEARTBEAT", "interval", "trials", "p50 ms", "p99 ms", "max ms"], rows)
    print(table)
    fast = statistics.median(results["10 Hz (asked for)"]["trigger->disarm seen"])
    slow = statistics.median(results["1 Hz (default, peer)"]["trigger->disarm seen"])
    ratio = f"Asking for HEARTBEAT at 10 Hz shows the disarm {slow / fast:.1f} x sooner (median) than the default 1 Hz."
    print(ratio)
    if args.write:
        body = (
            "The MAVLink backend's e-stop against the simulated ArduSub vehicle (its own process, real-time, "
            "loopback TCP): `stop()` sends neutral, then MAV_CMD_COMPONENT_ARM_DISARM, and returns when a "
            "HEARTBEAT shows the vehicle disarmed. Target p99 <= 250 ms.\n\n" + table + "\n\n" + ratio
        )
        path = write_section("estop_disarm", "E-stop to disarm (MAVLink)", command=invocation(), machine=where,
                             body=body)  # fmt: skip
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
