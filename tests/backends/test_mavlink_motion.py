"""Motion answers (issue 21, optional): the worker, and the vehicle's sticks on 127.0.0.1."""

from __future__ import annotations

import threading
import time

import pytest

from robochat.backends._mavlink_motion import NEUTRAL_Z, PATTERNS, Motion
from robochat.interpreter import AnswerEvent, MotionAnswer, Session, Signal


def _until(pred, timeout: float = 5.0) -> bool:  # type: ignore[no-untyped-def]
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.005)
    return pred()


class Sticks:
    def __init__(self) -> None:
        self.sent: list[tuple[int, int]] = []
        self.lock = threading.Lock()

    def __call__(self, r: int, z: int) -> None:
        with self.lock:
            self.sent.append((r, z))


def test_the_patterns_are_small_and_end_where_they_began() -> None:
    for steps in PATTERNS.values():
        assert sum(r * sec for r, _z, sec in steps) == pytest.approx(0.0)  # the heading comes back
        assert sum((z - NEUTRAL_Z) * sec for _r, z, sec in steps) == pytest.approx(0.0)  # so does the depth
        assert all(abs(r) <= 400 and abs(z - NEUTRAL_Z) <= 250 for r, z, _s in steps)
    assert {r for r, _z, _s in PATTERNS[MotionAnswer.NO]} != {0}  # "no" turns
    assert {z for _r, z, _s in PATTERNS[MotionAnswer.YES]} != {NEUTRAL_Z}  # "yes" goes down and up


def test_an_answer_is_queued_made_and_ends_neutral() -> None:
    sticks = Sticks()
    motion = Motion(sticks, lambda: True)
    try:
        t0 = time.perf_counter()
        motion.answer(MotionAnswer.YES)
        assert time.perf_counter() - t0 < 0.5  # queued, never waited for
        want = [(r, z) for r, z, _s in PATTERNS[MotionAnswer.YES]] + [(0, NEUTRAL_Z)]
        assert _until(lambda: sticks.sent == want)
    finally:
        motion.close()
    assert motion.made == [MotionAnswer.YES]


@pytest.mark.slow
def test_block_cuts_the_answer_and_nothing_is_sent_after_it() -> None:
    sticks = Sticks()
    motion = Motion(sticks, lambda: True)
    try:
        motion.answer(MotionAnswer.NO)
        assert _until(lambda: len(sticks.sent) >= 1)
        motion.block()  # an action begins: it has the sticks from here on
        n = len(sticks.sent)
        time.sleep(1.6)  # longer than the whole wiggle
        assert len(sticks.sent) == n and sticks.sent[0] == (300, NEUTRAL_Z)  # not even the closing neutral
    finally:
        motion.close()


def test_no_motion_while_the_vehicle_may_not_move_nor_before_the_first_answer() -> None:
    sticks = Sticks()
    allowed = [False]
    motion = Motion(sticks, lambda: allowed[0])
    try:
        motion.answer(MotionAnswer.NO)
        time.sleep(0.3)
        assert sticks.sent == [] and motion.made == []  # not armed by us, say: nothing moves
    finally:
        motion.close()


# -- against the simulated ArduSub vehicle ----------------------------------------------------
def test_the_idle_vehicle_wiggles_and_an_action_takes_the_sticks_back(vehicle, backend) -> None:
    pytest.importorskip("pymavlink")
    sim = vehicle()
    b = backend(sim.tcp_url)
    with Session(b) as s:
        b.feedback(AnswerEvent(t=0.0, answer=MotionAnswer.NO, signal=Signal.NOT_UNDERSTOOD))
        time.sleep(0.3)
        assert all(m[5] == 0 for m in sim.manual)  # never armed by us yet: no motion
        assert s.run("1 DURATION HOVER EXECUTE").ok  # armed now, and idle after it
        n0 = len(sim.manual)
        b.feedback(AnswerEvent(t=0.0, answer=MotionAnswer.NO, signal=Signal.NOT_UNDERSTOOD))
        assert sim.wait_for(lambda v: v.s.sticks[3] == 300, 5.0)  # the yaw stick, from system 255
        ex = s.run_async("2 DURATION HOVER EXECUTE")  # an action begins mid-wiggle
        assert ex.wait(30.0) is not None
        yaw = [m[5] for m in sim.manual[n0:] if m[1] == 255]
        began = yaw.index(300)
        back = began + yaw[began:].index(0)  # the action's neutral (or the wiggle's own last step)
        assert set(yaw[began:back]) <= {300, -300} and set(yaw[back:]) == {0}  # then no more yaw
        assert sim.snapshot().armed and sim.snapshot().sticks == (0, 0, 500, 0)
