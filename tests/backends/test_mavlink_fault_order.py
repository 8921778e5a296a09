"""Any order of faults and signals: no `robochat run` ends with the simulated vehicle armed
unless its last line says the vehicle may still be armed (docs/mavlink.md, "The safety contract").

`robochat run` runs in-process (its own signal handlers on this main thread); the faults come
from timer threads at random moments: link cut, vehicle frozen, one-way link, lost ACKs, and
SIGINT / SIGTERM / SIGHUP sent to this process. The vehicle's own failsafes are off, so only
RoboChat can disarm it.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

pytest.importorskip("pymavlink")
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from robochat.backends._mavlink_ids import CMD_ARM  # noqa: E402
from robochat.cli import main  # noqa: E402

SIGNALS = {"SIGINT": signal.SIGINT, "SIGTERM": signal.SIGTERM, "SIGHUP": signal.SIGHUP}
LINK_FAULTS = ("cut", "freeze", "mute", "lose_acks")
DEADLINE = 4.0  # disarm_deadline (wall s): every link fault below ends well before it

pytestmark = pytest.mark.slow  # about 10 s: six runs of `robochat run` under faults

EVENT = st.tuples(st.sampled_from(LINK_FAULTS + tuple(SIGNALS)), st.floats(0.0, 1.2), st.floats(0.1, 1.2))


@contextmanager
def _signals_ignored() -> Iterator[None]:
    """A signal that comes after `run` has restored the handlers must not end the test run."""
    previous = {s: signal.signal(s, lambda *_: None) for s in SIGNALS.values()}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)


def _fault(sim, kind: str, duration: float) -> Callable[[], None]:
    def play() -> None:
        if kind in SIGNALS:
            os.kill(os.getpid(), SIGNALS[kind])
            return
        start, end = {
            "cut": (sim.cut_link, sim.restore_link),
            "freeze": (sim.freeze, sim.thaw),
            "mute": (sim.mute, sim.unmute),
            "lose_acks": (lambda: sim.lost_acks.add(CMD_ARM), lambda: sim.lost_acks.discard(CMD_ARM)),
        }[kind]
        start()
        time.sleep(duration)
        end()

    return play


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                HealthCheck.too_slow])  # fmt: skip
@given(events=st.lists(EVENT, min_size=1, max_size=3))
# The second SIGINT while `run` waited in session.close() for the frozen vehicle: it ended with
# "interrupted" alone and the vehicle armed.
@example(events=[("freeze", 0.8, 1.2), ("SIGINT", 1.0, 0.1), ("SIGINT", 1.2, 0.1)])
def test_no_order_of_faults_and_signals_leaves_the_vehicle_armed(vehicle, tmp_path: Path, capsys, events) -> None:
    sim = vehicle(fs_pilot_input=0, fs_gcs_enable=0)
    prog = tmp_path / "p.rc"
    prog.write_text("5 DURATION MOVE_FORWARD 9 0 ANGLE TURN_LEFT EXECUTE\n")
    argv = ["run", str(prog), "--backend", "mavlink", "--connect", sim.tcp_url, "--quiet"]
    for opt in ("allow_no_failsafe=1", "link_timeout=0.5", "stop_timeout=0.3", "heartbeat_timeout=2",
                f"disarm_deadline={DEADLINE:g}"):  # fmt: skip
        argv += ["--backend-option", opt]
    capsys.readouterr()
    with _signals_ignored():
        timers = [threading.Timer(at, _fault(sim, kind, d)) for kind, at, d in events]
        for t in timers:
            t.start()
        code = main(argv)
        armed_at_exit = sim.snapshot().armed
        for t in timers:
            t.cancel()
            t.join(5.0)  # the link faults end by themselves
    err = capsys.readouterr().err.strip()
    last = err.splitlines()[-1] if err else ""
    warned = "may still be armed" in last or "may still be moving" in last
    assert code in (0, 1, 2, 130), err
    assert "Traceback" not in err
    assert not armed_at_exit or warned, f"{events}: exit {code}, armed, and the last line was {last!r}"
    signals = sum(kind in SIGNALS for kind, _, _ in events)
    if signals <= 1:  # nobody gave up waiting, and every link fault ends before the deadline
        assert not armed_at_exit and not warned, f"{events}: exit {code}: {last!r}"
