"""E-stop soak: 200 e-stops at random moments on the real-time simulator, with a trace attached.

Run: ``python benchmarks/estop_soak.py [--trials N] [--seed S] [--write]``.

Each trial runs a program of eight actions (about 0.1 s of wall time, time scale 2) on the
real-time simulator, with the session writing its JSON-lines trace to a file, and triggers the
e-stop from another thread at a random moment of the program: mid-action or between two
actions, early or late. It counts what must always hold (the program ended ``estopped``, the
latch held and ``release()`` lifted it, the trace marks the cut action ``"aborted"`` and stays
valid to its last record) and measures two latencies: trigger -> ``stop()`` entered (the
interpreter's part) and trigger -> ``Session.run()`` returned (the whole stop: the backend's
wait ends, the cut action is recorded in the trace, the program's events go out). The peer,
measured in the same run, is the floor of any thread hand-off: ``Event.set()`` -> the waiting
thread awake.
"""

from __future__ import annotations

import argparse
import random
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _machine import machine  # noqa: E402
from _peers import event_wakeups  # noqa: E402
from _report import add_write_option, invocation, markdown_table, pct, write_section  # noqa: E402
from _report import p50_p99_us as _us  # noqa: E402

from robochat.interpreter import Session, SimRobot  # noqa: E402
from robochat.interpreter.trace import read_trace  # noqa: E402

PROGRAM = "4 REPEAT 0 POINT 0 2 DURATION HOVER 0 POINT 0 3 DURATION MOVE_FORWARD END"  # 0.2 s planned
TIME_SCALE = 2.0


class _TimedSim(SimRobot):
    """The real-time simulator, noting when stop() is first entered."""

    def __init__(self) -> None:
        super().__init__(realtime=True, time_scale=TIME_SCALE)
        self.t_stop = 0.0

    def stop(self) -> None:
        if not self.t_stop:
            self.t_stop = time.perf_counter()
        super().stop()


def soak(trials: int, seed: int, folder: Path) -> dict[str, object]:
    rng = random.Random(seed)
    sim = _TimedSim()
    trace = folder / "soak-trace.jsonl"
    session = Session(sim, trace=trace)
    plan = session.plan(PROGRAM)
    wall = plan.duration / TIME_SCALE
    to_stop: list[float] = []
    to_return: list[float] = []
    ok = {"estopped": 0, "latched": 0, "released": 0, "cut": 0, "between": 0}
    for _ in range(trials):
        sim.t_stop = 0.0
        returned = [0.0]
        result: list[object] = []

        def run(result: list[object] = result, returned: list[float] = returned) -> None:
            result.append(session.run(plan))
            returned[0] = time.perf_counter()

        worker = threading.Thread(target=run)
        worker.start()
        time.sleep(rng.uniform(0.0, wall * 0.95))  # a random moment of the program
        t = time.perf_counter()
        session.estop.trigger("soak")
        worker.join(10)
        r = result[0] if result else None
        if r is not None and getattr(r, "status", "") == "estopped":
            ok["estopped"] += 1
            ok["cut" if r.cut else "between"] += 1  # type: ignore[attr-defined]
        ok["latched"] += session.estop.latched
        ok["released"] += session.release() and not session.estop.latched
        to_stop.append(sim.t_stop - t)
        to_return.append(returned[0] - t)
    session.close()
    records = read_trace(trace)  # valid to the last record, or it raises
    aborted = sum(1 for r in records if r.get("aborted"))
    peer = event_wakeups(trials, rng)
    return {
        "trials": trials, "ok": ok, "aborted": aborted, "records": len(records),
        "to_stop": to_stop, "to_return": to_return, "peer": peer,
    }  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200, help="e-stops (default 200)")
    ap.add_argument("--seed", type=int, default=13, help="seed of the random moments")
    add_write_option(ap)
    args = ap.parse_args()
    print(f"machine: {machine()}")
    with tempfile.TemporaryDirectory() as tmp:
        res = soak(args.trials, args.seed, Path(tmp))
    n = args.trials
    ok: dict[str, int] = res["ok"]  # type: ignore[assignment]
    to_stop, to_return, peer = res["to_stop"], res["to_return"], res["peer"]  # type: ignore[assignment]
    print(f"{n} e-stops at random moments of '{PROGRAM}' (real-time simulator, x{TIME_SCALE:g}, trace attached):")
    print(f"  ended estopped {ok['estopped']}/{n} ({ok['cut']} mid-action, {ok['between']} between actions)")
    print(f"  latched {ok['latched']}/{n}, released {ok['released']}/{n}")
    print(f"  trace: {res['records']} records, valid; {res['aborted']} marked aborted (= {ok['cut']} cut)")
    print(f"  trigger -> stop() entered    {_us(to_stop)}")
    print(f"  trigger -> run() returned    {_us(to_return)}")
    print(f"  peer: Event.set -> awake     {_us(peer)}")
    healthy = ok["estopped"] == ok["latched"] == ok["released"] == n and res["aborted"] == ok["cut"]
    if args.write:
        floor = f"`Event.set()` → waiting thread awake: {_us(peer)}"
        rows = [
            ["programs ended e-stopped", f"{ok['estopped']} / {n} ({ok['cut']} mid-action, {ok['between']} between)",
             "", "", "all"],
            ["latched, then released by `release()`", f"{ok['latched']} / {n}, {ok['released']} / {n}", "", "", "all"],
            ["trace: cut actions marked `\"aborted\"`", f"{res['aborted']} / {ok['cut']} ({res['records']} records, "
             "all valid)", "", "", "all"],
            ["trigger → `stop()` entered", _us(to_stop), floor, f"{pct(to_stop, 99) / pct(peer, 99):.2f}", ""],
            ["trigger → `Session.run()` returned", _us(to_return), floor, f"{pct(to_return, 99) / pct(peer, 99):.2f}",
             ""],
        ]  # fmt: skip
        body = (
            f"{n} e-stops triggered from another thread at random moments of `{PROGRAM}` on the real-time "
            f"simulator (time scale {TIME_SCALE:g}), the session writing its trace to a file. Ratio: p99 over "
            "the peer's p99.\n\n" + markdown_table(["measure", "result", "peer, same run", "ratio", "must"], rows)
        )
        path = write_section("estop_soak", "E-stop soak", command=invocation(), machine=machine(), body=body)
        print(f"wrote {path}")
    return 0 if healthy else 1


if __name__ == "__main__":
    sys.exit(main())
