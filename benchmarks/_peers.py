"""Peers measured in the same run as a benchmark, so its figures read as ratios."""

from __future__ import annotations

import random
import threading
import time

__all__ = ["event_wakeups"]


def event_wakeups(trials: int, rng: random.Random) -> list[float]:
    """Seconds from ``Event.set()`` to a waiting thread awake, ``trials`` times: the floor for
    any hand-off between threads, hence for an e-stop's latency."""
    out = []
    for _ in range(trials):
        ev, woke = threading.Event(), [0.0]

        def waiter(ev: threading.Event = ev, woke: list[float] = woke) -> None:
            ev.wait(60)
            woke[0] = time.perf_counter()

        th = threading.Thread(target=waiter)
        th.start()
        time.sleep(rng.uniform(0.0005, 0.003))
        t = time.perf_counter()
        ev.set()
        th.join()
        out.append(woke[0] - t)
    return out
