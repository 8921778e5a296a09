"""The robot's answers to the diver (issue 21): how soon a token's signal reaches the robot,
and that the lights leave the e-stop as fast as before.

Run: ``python benchmarks/signals.py [--tokens 300] [--blinks 40] [--trials 24] [--write]``.

1. Token -> backend: cards (HOVER, DELETE, ...: the program never grows) through a live
   :class:`~robochat.live.stream.TokenStream` whose simulated robot stamps the ACCEPTED signal in
   its ``feedback()``; from ``card()`` called to ``feedback()`` entered.
2. Token -> vehicle: the same on the MAVLink backend against the simulated ArduSub vehicle (its
   own process, real time, loopback TCP): from ``card()`` to the vehicle's COMMAND_ACK of the
   lights' first edge (MAV_CMD_DO_SET_SERVO on output 9), one card every 0.7 s (a blink is not
   stale).
3. The e-stop with the lights busy: as ``benchmarks/estop_disarm.py`` (trigger -> ``stop()``
   returned, the disarm seen in HEARTBEAT), once with a thread signalling the backend every
   50 ms (the lights blink all the time) and once without, in the same run, alternating.

Target: p99 of 1 <= 50 ms, and of 2; 3 with the lights within 10 % of without (p99).
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine  # noqa: E402
from _peers import event_wakeups  # noqa: E402
from _report import add_write_option, invocation, markdown_table, pct, sig, write_section  # noqa: E402
from estop_disarm import _vehicle  # noqa: E402

from robochat.backends.mavlink import MavlinkBackend  # noqa: E402
from robochat.interpreter import Session, Signal, SignalEvent, SimRobot  # noqa: E402
from robochat.live.stream import TokenStream  # noqa: E402

WORDS = ("HOVER", "DELETE", "MOVE_FORWARD", "DELETE")


class _Stamped(SimRobot):
    def __init__(self) -> None:
        super().__init__()
        self.stamps: list[float] = []

    def feedback(self, event: object) -> None:
        if isinstance(event, SignalEvent) and event.signal is Signal.ACCEPTED:
            self.stamps.append(time.perf_counter())
        super().feedback(event)


def token_to_backend(n: int) -> list[float]:
    robot = _Stamped()
    stream = TokenStream(Session(robot))
    out = []
    for k in range(n):
        t0 = time.perf_counter()
        stream.card(float(k), WORDS[k % len(WORDS)])
        out.append(robot.stamps[-1] - t0)
    return out


def token_to_vehicle(url: str, n: int) -> list[float]:
    backend = MavlinkBackend(url)
    backend.connect()
    try:
        assert backend.lights is not None, "the vehicle's output 9 is not drivable"
        stream = TokenStream(Session(backend))
        out = []
        for k in range(n):
            before = len(backend.lights.stats.to_ack)
            t0 = time.perf_counter()
            stream.card(float(k), WORDS[k % len(WORDS)])
            t_fb = time.perf_counter()
            end = time.monotonic() + 2.0
            while len(backend.lights.stats.to_ack) == before and time.monotonic() < end:
                time.sleep(0.001)
            if len(backend.lights.stats.to_ack) == before:
                raise RuntimeError("no ACK of the lights")
            out.append((t_fb - t0) + backend.lights.stats.to_ack[-1][1])
            time.sleep(0.7)
        return out
    finally:
        backend.close()


def estops(url: str, n: int, rng: random.Random) -> dict[str, list[float]]:
    """Trials in pairs, one with the lights blinking and one without (in random order): trigger
    -> stop returned, and trigger -> the disarm's ACK (without the wait for the next HEARTBEAT).

    The stop ends with the next HEARTBEAT (10 Hz), and the trial sees the vehicle armed on a
    HEARTBEAT: so the trigger's phase in the HEARTBEAT period, and the stop's time, is set by
    the random wait before it. Both trials of a pair wait the same, so the two columns see the
    same phases (drawn apart, their medians differed by the luck of the draws)."""
    out: dict[str, list[float]] = {"lights blinking": [], "no signals": [], "ack lights": [], "ack none": []}
    backend = MavlinkBackend(url)
    order: list[tuple[bool, float]] = []
    for _ in range(n):
        wait = rng.uniform(0.2, 0.6)
        first = rng.random() < 0.5
        order += [(first, wait), (not first, wait)]
    with Session(backend) as s:
        for busy, wait in order:
            if s.estop.latched:
                s.release()
            done = threading.Event()

            def blink(done: threading.Event = done) -> None:
                while not done.wait(0.05):
                    backend.feedback(SignalEvent(t=0.0, signal=Signal.NOT_UNDERSTOOD))

            th = threading.Thread(target=blink) if busy else None
            ex = s.run_async("6 0 DURATION MOVE_FORWARD EXECUTE")
            while not (backend._we_armed and backend._link.tel.armed) and not ex.done:
                time.sleep(0.005)
            if th is not None:
                th.start()
            time.sleep(wait)
            t0 = time.monotonic()
            s.estop.trigger("benchmark")
            out["lights blinking" if busy else "no signals"].append(time.monotonic() - t0)
            done.set()
            if th is not None:
                th.join()
            ex.wait(10.0)
            rep = backend.last_stop
            if rep is None or rep.ack is None:
                raise RuntimeError("a stop saw no ACK of the disarm")
            out["ack lights" if busy else "ack none"].append(rep.ack)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tokens", type=int, default=300, help="cards for token -> backend (default 300)")
    ap.add_argument("--blinks", type=int, default=40, help="cards for token -> vehicle (default 40)")
    ap.add_argument("--trials", type=int, default=24, help="e-stops with and without the lights each (default 24)")
    add_write_option(ap)
    args = ap.parse_args(argv)
    rng = random.Random(21)
    where = machine()
    print(where, flush=True)
    local = token_to_backend(args.tokens)
    peer = event_wakeups(200, rng)
    proc, url = _vehicle()
    try:
        time.sleep(3.5)  # the vehicle's pre-arm checks pass 3 s after boot
        vehicle = token_to_vehicle(url, args.blinks)
        stops = estops(url, args.trials, rng)
    finally:
        proc.terminate()
        proc.wait(5)

    def ms(xs: list[float]) -> list[object]:
        v = [x * 1000 for x in xs]
        return [len(v), sig(statistics.median(v)), sig(pct(v, 99)), sig(max(v))]

    rows = [
        ["card -> ACCEPTED in the simulator's feedback()", *ms(local)],
        ["card -> the vehicle's ACK of the lights' first edge (MAVLink)", *ms(vehicle)],
        ["peer: `Event.set()` -> waiting thread awake", *ms(peer)],
        ["e-stop trigger -> stop() returned, lights blinking", *ms(stops["lights blinking"])],
        ["e-stop trigger -> stop() returned, no signals", *ms(stops["no signals"])],
        ["e-stop trigger -> the disarm's ACK, lights blinking", *ms(stops["ack lights"])],
        ["e-stop trigger -> the disarm's ACK, no signals", *ms(stops["ack none"])],
    ]
    body = markdown_table(["interval", "n", "p50 ms", "p99 ms", "max ms"], rows)
    busy, idle = pct(stops["lights blinking"], 99), pct(stops["no signals"], 99)
    ack_busy, ack_idle = statistics.median(stops["ack lights"]), statistics.median(stops["ack none"])
    body += (
        f"\n\nTarget: a token's signal at the robot within 50 ms (p99); the e-stop with the lights blinking"
        f" within 10 % of without (p99 ratio here {busy / idle:.2f}, the disarm's ACK median ratio"
        f" {ack_busy / ack_idle:.2f}; the vehicle's own disarm ends the stop,"
        f" so the spread of {len(stops['no signals'])} trials each is that of its 10 Hz HEARTBEAT). The"
        " lights blink servo output 9 by MAV_CMD_DO_SET_SERVO from their own thread (docs/dialogue.md);"
        " the second row adds the loopback round trip of the DO_SET_SERVO and its ACK on a shared machine."
        f" Medians of stop() returned: {statistics.median(stops['lights blinking']) * 1000:.0f} ms with the"
        f" lights, {statistics.median(stops['no signals']) * 1000:.0f} ms without. A stop returns on the next"
        " HEARTBEAT after the disarm (0-100 ms at 10 Hz), and a trial sees the vehicle armed on a HEARTBEAT,"
        " so the random wait before the trigger sets its phase: each pair of trials (one with the lights,"
        " one without) waits the same. Earlier runs drew the waits apart, always the same ones (a seeded"
        " generator), and their medians differed (48-58 ms against 20-41 ms, equal p99s) by those draws"
        " alone: the draws predict 46 against 27 ms."
    )
    print(body)
    if args.write:
        write_section("signals", "Signals to the diver: token to robot, and the e-stop with the lights busy",
                      command=invocation(argv), machine=where, body=body)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
