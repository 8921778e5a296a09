"""Interpreter benchmarks: dry-run throughput, plan time, e-stop latency.

Run: ``python benchmarks/interpreter_bench.py [--quick] [--write]`` (``--quick`` for a smoke run,
``--write`` to put the table into docs/performance.md). Prints the
machine, then medians over repeats; each figure comes with a peer measured in the same run (a
bare loop doing the same kinematics, the parser on the same text) so the ratios mean something
on a noisy machine.

1. Dry-run throughput: a program that expands to 100,000 actions, planned, then run on the
   simulated-clock simulator (target >= 200,000 actions/s end to end).
2. Plan time of a 10,000-token program.
3. E-stop latency with the real-time simulator mid-action and a trace attached, >= 1000 triggers: trigger ->
   backend.stop() entered, and trigger -> perform() returned (targets: 1 ms and 20 ms p99).
"""

from __future__ import annotations

import argparse
import dataclasses
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _machine import machine  # noqa: E402
from _peers import event_wakeups  # noqa: E402
from _report import add_write_option, invocation, markdown_table, pct, sig, write_section  # noqa: E402
from _report import p50_p99_us as _us  # noqa: E402

from robochat.interpreter import Session, SimRobot, plan_program  # noqa: E402
from robochat.interpreter.model import ORIGIN, advance  # noqa: E402
from robochat.language import default_profile, parse_program  # noqa: E402

BIG = "1 0 0 REPEAT 1 0 0 REPEAT 5 REPEAT 9 0 ANGLE TURN_LEFT 1 DURATION MOVE_FORWARD END END END"
# The same size, but GOTO_DEPTH depends on the depth it starts from, so no loop iteration can be
# replayed: the planner's slow path, statement by statement.
BIG_NO_REPLAY = "1 0 0 REPEAT 1 0 0 REPEAT 5 REPEAT 9 0 ANGLE TURN_LEFT 1 DEPTH GOTO_DEPTH END END END"


def wide_profile():  # 100,000 one-second actions break the shipped 3600 s mission limit
    prof = default_profile()
    return dataclasses.replace(prof, envelope=dataclasses.replace(prof.envelope, max_mission_time=1e9))


def bench_throughput(repeats: int) -> list[list[object]]:
    prof = wide_profile()
    prog = parse_program(BIG, profile=prof)
    plan_s, run_s, both_s, peer_s = [], [], [], []
    n = 0
    for _ in range(repeats):
        t = time.perf_counter()
        plan = plan_program(prog, profile=prof)
        plan_s.append(time.perf_counter() - t)
        n = len(plan)
        session = Session(SimRobot(), profile=prof)
        t = time.perf_counter()
        result = session.run(plan)
        run_s.append(time.perf_counter() - t)
        assert result.ok and result.n_done == n
        session = Session(SimRobot(), profile=prof)
        t = time.perf_counter()
        session.run(prog)  # check + plan + run, as a user calls it
        both_s.append(time.perf_counter() - t)
        # peer: the bare kinematic integration of the same commands, nothing else
        cmds = plan.commands
        t = time.perf_counter()
        pose = ORIGIN
        for c in cmds:
            pose = advance(pose, c)
        peer_s.append(time.perf_counter() - t)
    slow = parse_program(BIG_NO_REPLAY, profile=prof)
    slow_s = []
    for _ in range(repeats):
        t = time.perf_counter()
        assert len(plan_program(slow, profile=prof)) == n
        slow_s.append(time.perf_counter() - t)
    p, r, b, q = (statistics.median(x) for x in (plan_s, run_s, both_s, peer_s))
    sl = statistics.median(slow_s)
    print(f"dry run, {n:,} actions (median of {repeats}):")
    print(f"  Session.run(program) end to end  {n / b:12,.0f} actions/s  ({b * 1e3:.0f} ms; target >= 200,000)")
    print(f"  plan only                        {n / p:12,.0f} actions/s  ({p * 1e3:.0f} ms)")
    print(f"  plan only, no loop replay        {n / sl:12,.0f} actions/s  ({sl * 1e3:.0f} ms; GOTO_DEPTH in the loop)")
    print(f"  run a ready plan                 {n / r:12,.0f} actions/s  ({r * 1e3:.0f} ms)")
    print(f"  peer: bare advance() loop        {n / q:12,.0f} actions/s  ({q * 1e3:.0f} ms)")
    print(f"  ratio end to end / bare loop     {q / b:.2f}")
    peer = f"bare `advance()` loop: {sig(n / q)} actions/s"
    return [
        [f"dry run, {n:,} actions, `Session.run(program)` end to end", f"{sig(n / b)} actions/s", peer,
         f"{q / b:.2f}", "≥ 200,000 actions/s"],
        ["plan only", f"{sig(n / p)} actions/s", peer, f"{q / p:.2f}", ""],
        ["plan only, no loop-iteration replay (GOTO_DEPTH in the loop)", f"{sig(n / sl)} actions/s", peer,
         f"{q / sl:.2f}", ""],
        ["run a ready plan", f"{sig(n / r)} actions/s", peer, f"{q / r:.2f}", ""],
    ]  # fmt: skip


def bench_plan_10k(repeats: int) -> list[list[object]]:
    unit = "1 DURATION MOVE_FORWARD 9 0 ANGLE TURN_LEFT 2 SPEED RESET "  # 10 tokens
    text = unit * 1000
    assert len(text.split()) == 10_000
    prof = wide_profile()
    parse_s, plan_s = [], []
    for _ in range(repeats):
        t = time.perf_counter()
        prog = parse_program(text, profile=prof)
        parse_s.append(time.perf_counter() - t)
        t = time.perf_counter()
        plan = plan_program(prog, profile=prof)
        plan_s.append(time.perf_counter() - t)
    pa, pl = statistics.median(parse_s), statistics.median(plan_s)
    print(f"10,000-token program ({len(plan):,} actions, median of {repeats}):")
    print(f"  plan_program                     {pl * 1e3:8.2f} ms")
    print(f"  peer: parse_program              {pa * 1e3:8.2f} ms   (plan / parse = {pl / pa:.2f})")
    return [
        ["plan a 10,000-token program", f"{pl * 1e3:.1f} ms", f"parsing it: {pa * 1e3:.0f} ms", f"{pl / pa:.3f}", ""]
    ]


class _TimedSim(SimRobot):
    """The real-time simulator, noting when stop() is entered and when perform() returns."""

    def __init__(self) -> None:
        super().__init__(realtime=True)
        self.t_stop = 0.0
        self.t_return = 0.0
        self.t_began = 0.0
        self.began = __import__("threading").Event()

    def perform(self, command) -> None:  # type: ignore[no-untyped-def]
        self.t_began = time.perf_counter()
        self.began.set()
        super().perform(command)
        self.t_return = time.perf_counter()

    def stop(self) -> None:
        self.t_stop = time.perf_counter()
        super().stop()


def bench_estop(triggers: int) -> list[list[object]]:
    sim = _TimedSim()
    # with a trace attached, as on a dive: run() returns once the cut action is on disk
    with tempfile.TemporaryDirectory() as tmp:
        session = Session(sim, trace=Path(tmp) / "trace.jsonl")
        plan = session.plan("6 0 DURATION HOVER")  # a minute-long action: always mid-action
        to_stop, to_return, to_result, peer = [], [], [], []
        rng = random.Random(1)
        for _ in range(triggers):
            sim.began.clear()
            ex = session.run_async(plan)
            sim.began.wait(5)
            time.sleep(rng.uniform(0.0005, 0.003))  # well inside the action
            t = time.perf_counter()
            session.estop.trigger("bench")
            res = ex.wait(5)
            to_result.append(time.perf_counter() - t)
            assert res is not None and res.status == "estopped", res
            to_stop.append(sim.t_stop - t)
            to_return.append(sim.t_return - t)
            session.estop.release()
        peer = event_wakeups(triggers, rng)  # the floor for any thread hand-off
        session.close()
    print(f"e-stop latency, real-time simulator mid-action, trace attached, {triggers} triggers:")
    _row("trigger -> stop() entered", to_stop, "   (target p99 <= 1000 us)")
    _row("trigger -> perform() returned", to_return, "   (target p99 <= 20000 us)")
    _row("trigger -> run() result in hand", to_result, "   (the cut action traced)")
    _row("peer: Event.set -> thread awake", peer, "")
    floor = f"`Event.set()` → waiting thread awake: {_us(peer)}"
    return [
        [f"e-stop trigger → `stop()` entered, real-time simulator mid-action, trace attached, {triggers} triggers",
         _us(to_stop), floor, f"{pct(to_stop, 99) / pct(peer, 99):.2f}", "p99 ≤ 1 ms"],
        ["e-stop trigger → `perform()` returned", _us(to_return), floor, f"{pct(to_return, 99) / pct(peer, 99):.2f}",
         "p99 ≤ 20 ms"],
        ["e-stop trigger → `run()` returned (the cut action in the trace)", _us(to_result), floor,
         f"{pct(to_result, 99) / pct(peer, 99):.2f}", ""],
    ]  # fmt: skip


def _row(label: str, xs: list[float], note: str) -> None:
    print(f"  {label:<32} p50 {pct(xs, 50) * 1e6:8.1f} us   p99 {pct(xs, 99) * 1e6:8.1f} us{note}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    add_write_option(ap)
    args = ap.parse_args()
    print(f"machine: {machine()}")
    repeats = 2 if args.quick else 7
    rows = bench_throughput(repeats) + bench_plan_10k(repeats) + bench_estop(100 if args.quick else 1000)
    if args.write:
        header = ["measure", "result", "peer, same run", "ratio", "target"]
        body = (
            f"Medians of {repeats} repeats. Ratio: the peer's time over ours for throughput (1.00 would be as fast "
            "as the bare kinematic loop), ours over the peer's for plan time and latency (p99 against p99).\n\n"
            + markdown_table(header, rows)
        )
        path = write_section("interpreter", "Interpreter", command=invocation(), machine=machine(), body=body)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
