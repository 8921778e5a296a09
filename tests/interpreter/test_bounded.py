"""Bounded work (issue 13 items 1, 2, 4): huge expansions are refused before expanding, a stop
never leaves the process replaying the program, and limits are compared as a user reads them."""

from __future__ import annotations

import subprocess
import sys
import threading
import tracemalloc
from collections.abc import Callable
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robochat.errors import EnvelopeError
from robochat.interpreter import FailingBackend, RecordingBackend, Session, plan_program
from robochat.interpreter.plan import state_after
from robochat.language import default_profile, parse, parse_program
from robochat.language.nodes import Action, MacroDef, Program, Repeat, Reset, RunMacro, SetParam
from robochat.testing import programs


def _finishes(fn: Callable[[], Any], within: float = 60.0) -> Any:
    """``fn()``, asserting it returns at all: a hang guard, not a speed test (the machine is
    shared and noisy; what these tests guard against took minutes to forever before the fix)."""
    out: list[Any] = []
    err: list[BaseException] = []

    def target() -> None:
        try:
            out.append(fn())
        except BaseException as exc:  # re-raised on the test's thread
            err.append(exc)

    worker = threading.Thread(target=target, daemon=True)
    worker.start()
    worker.join(within)
    assert not worker.is_alive(), f"still running after {within} s: it hangs"
    if err:
        raise err[0]
    return out[0]


CHAIN = ["1 MACRO {bottom} END"] + [f"{k} MACRO " + f"{k - 1} RUN " * 30 + "END" for k in range(2, 8)]


def _chain(bottom: str) -> list[str]:
    return [p.format(bottom=bottom) for p in CHAIN] + ["7 RUN"]


@pytest.mark.parametrize("bottom", ["1 SPEED", "TAKE_PICTURE", "RESET 2 DURATION"])
def test_seven_macros_running_each_other_30_times_plan_at_once(bottom: str) -> None:
    s = Session(RecordingBackend())
    *defs, last = _chain(bottom)
    for d in defs:
        s.run(d)
    if bottom == "TAKE_PICTURE":  # 30**6 actions: refused at the action past the limit
        with pytest.raises(EnvelopeError) as info:
            _finishes(lambda: s.plan(last))
        assert info.value.limit == "max_actions" and info.value.value == 1_000_001
        assert info.value.token == "7 RUN" and "729,000,000 actions" in str(info.value)
    else:  # no action at all: it plans to nothing (minutes before the fix), and the parameters persist
        r = _finishes(lambda: s.run(last))
        assert r.ok and r.n_done == 0
        assert s.params["SPEED"] == 1.0 or s.params["DURATION"] == 2.0


def test_the_action_limit_is_found_without_expanding_up_to_it() -> None:
    prof = default_profile()
    text = "1 0 0 REPEAT 1 0 0 REPEAT 1 0 0 REPEAT 1 0 0 REPEAT 1 0 0 REPEAT 2 DURATION HOVER END END END END END"
    program = parse_program(text)
    reference = parse_program("1 0 0 REPEAT 1 0 0 REPEAT 0 POINT 1 DURATION HOVER END END")  # 10,000 actions
    tracemalloc.start()
    try:
        plan_program(reference, profile=prof)
        _, planned_10k = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        with pytest.raises(EnvelopeError) as info:
            plan_program(program, profile=prof)
        _, refused = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # the million actions before it are not planned: less memory than a plan of 10,000 (memory,
    # not time, so the check holds on a loaded machine)
    assert refused < planned_10k / 10
    assert info.value.limit == "max_actions" and info.value.column == text.index("HOVER") + 1


def test_inside_an_earlier_macro_the_limit_points_at_the_run() -> None:
    s = Session(RecordingBackend())
    s.run("3 MACRO 1 0 0 REPEAT 1 0 0 REPEAT 1 0 0 REPEAT 1 0 0 REPEAT STOP END END END END END")
    with pytest.raises(EnvelopeError) as info:
        s.plan("HOVER 3 RUN")
    assert info.value.token == "3 RUN" and info.value.column == 9


ISSUE_2 = "100 REPEAT " * 5 + "RESET " + "END " * 5 + "5 DURATION MOVE_FORWARD MOVE_FORWARD"

# The e-stop is pulled once the first MOVE_FORWARD has started (10 s of wall time for both): it
# always lands mid-run, however loaded the machine, unlike a timer racing the program.
_STOPPED_RUN = f"""
import sys, threading
from robochat.interpreter import FailingBackend, Session, SimRobot
from robochat.interpreter.events import ActionStarted
kind = sys.argv[1]
if kind == "failed":
    s = Session(FailingBackend(fail_at=2))
    r = s.run({ISSUE_2!r})
else:
    def pull(ev):
        if isinstance(ev, ActionStarted):
            threading.Timer(0.05, s.estop.trigger, ("test",)).start()
    s = Session(SimRobot(realtime=True), subscribers=(pull,))
    r = s.run({ISSUE_2!r})
print(r.status, s.params["DURATION"])
"""


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["failed", "estopped"])
def test_a_stop_or_failure_ends_the_process_at_once_whatever_the_program(kind: str) -> None:
    # before the fix the session replayed 10**10 RESETs to find the parameters it keeps
    out = subprocess.run(
        [sys.executable, "-c", _STOPPED_RUN, kind], capture_output=True, text=True, timeout=60, check=True
    )
    assert out.stdout.split() == [kind, "5.0"]


def test_state_after_a_huge_program_takes_no_time() -> None:
    plan = plan_program(parse_program(ISSUE_2))
    params, _ = _finishes(lambda: state_after(plan, 1))  # 10**10 RESETs replayed before the fix
    assert params["DURATION"] == 5.0


# -- state_after against a reference that expands everything --------------------------------
def _reference(program: Program, macros: dict, params: dict, n: int) -> tuple[dict, dict]:
    """The parameters and macros once ``n`` actions have begun, by brute-force expansion."""
    defaults = default_profile().defaults()
    params, macros = dict(params), dict(macros)
    if n == 0:
        return params, macros
    seen = 0

    class Done(Exception):
        pass

    def run(body) -> None:  # type: ignore[no-untyped-def]
        nonlocal seen, params
        for s in body:
            if isinstance(s, Action):
                seen += 1
                if seen == n:
                    raise Done
            elif isinstance(s, SetParam):
                params[s.param] = s.value
            elif isinstance(s, Reset):
                params = dict(defaults)
            elif isinstance(s, Repeat):
                for _ in range(s.count):
                    run(s.body)
            elif isinstance(s, RunMacro):
                run(macros[s.number].body)
            elif isinstance(s, MacroDef):
                macros[s.number] = s

    try:
        run(program.body)
    except Done:
        pass
    return params, macros


@pytest.mark.slow
@settings(max_examples=150, deadline=2000)
@given(programs(), st.integers(0, 60))
def test_state_after_equals_expanding_up_to_that_action(program: Program, n: int) -> None:
    prof = default_profile()
    try:
        plan = plan_program(program, profile=prof)
    except EnvelopeError:
        return
    n = min(n, len(plan))
    assert state_after(plan, n) == _reference(program, {}, prof.defaults(), n if n < len(plan) else -1)


def test_state_after_with_macros_of_an_earlier_program() -> None:
    s = Session(FailingBackend(fail_at=4))
    s.run("1 MACRO 3 DURATION HOVER 4 DURATION HOVER 2 SPEED END")
    r = s.run("2 REPEAT 1 RUN 7 ANGLE END")
    assert r.status == "failed"
    # the 4th action (the second iteration's second HOVER) was read: DURATION 4, SPEED not yet 2 again
    assert s.params["DURATION"] == 4.0 and s.params["ANGLE"] == 7.0 and s.params["SPEED"] == 2.0


# -- limits as the user reads them ----------------------------------------------------------
def test_400_descents_of_a_tenth_of_a_metre_reach_exactly_the_40_m_limit() -> None:
    text = "0 POINT 1 DURATION 1 SPEED " + "DESCEND " * 400
    r = Session(RecordingBackend()).run(text)
    assert r.ok and r.pose.depth == pytest.approx(40.0)
    with pytest.raises(EnvelopeError):  # one more is over, tolerance or not
        Session(RecordingBackend()).run(text + "DESCEND")


def test_the_same_in_a_loop_and_for_the_mission_time() -> None:
    from dataclasses import replace

    prof = default_profile()
    prof = replace(prof, envelope=replace(prof.envelope, max_mission_time=40.0))
    assert Session(RecordingBackend()).run("4 REPEAT 1 0 0 REPEAT 0 POINT 1 DURATION 1 SPEED DESCEND END END").ok
    assert Session(RecordingBackend(), profile=prof).run("0 POINT 1 DURATION " + "HOVER " * 400).ok


def test_script_of_the_chain_is_checked_ok_and_planned_quickly(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from robochat.cli import main

    f = tmp_path / "chain.rc"
    f.write_text(" EXECUTE\n".join(_chain("TAKE_PICTURE")) + "\n")
    assert len(parse(f.read_text()).programs) == 8
    assert _finishes(lambda: main(["plan", "--totals", str(f)])) == 1
