"""Recognition never waits for the compiler: numpy serves until the compiled kernel is ready."""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Iterator

import numpy as np
import pytest

from robochat.gestures import Recognizer
from robochat.gestures.matching import _kernels, icp, jit
from robochat.gestures.sim.simulate import simulate

# Generous bounds: they only keep a broken build from hanging the suite, they time nothing.
BOUND = 120.0


class SlowCompile:
    """Stands in for numba's first compile: blocks until the test lets it finish."""

    def __init__(self) -> None:
        self.real = _kernels.match
        self.release = threading.Event()
        self.started = threading.Event()

    def __call__(self):  # type: ignore[no-untyped-def]
        self.started.set()
        self.release.wait(2 * BOUND)
        return self.real()


@pytest.fixture
def slow_compile(monkeypatch: pytest.MonkeyPatch) -> Iterator[SlowCompile]:
    """A fresh, never-started jit state whose compile is :class:`SlowCompile`."""
    if jit._thread is not None:
        jit._done.wait(BOUND)  # a real compile an earlier test started must not finish into ours
    fake = SlowCompile()
    monkeypatch.setattr(_kernels, "match", fake)
    for name, value in (("_done", threading.Event()), ("_thread", None), ("_kernel", None), ("_noticed", False)):
        monkeypatch.setattr(jit, name, value)
    monkeypatch.setattr(jit, "NOTICE_AFTER", 0.05)
    monkeypatch.setattr(icp, "USE_COMPILED", True)
    yield fake
    fake.release.set()
    thread = jit._thread
    if thread is not None:
        thread.join(BOUND)


def _in_thread(fn):  # type: ignore[no-untyped-def]
    """Run ``fn`` on a thread; its result, or None if it did not return within the bound."""
    out: list[object] = []
    t = threading.Thread(target=lambda: out.append(fn()), daemon=True)
    t.start()
    t.join(BOUND)
    return out[0] if out else None


def test_a_recognition_returns_on_the_numpy_path_while_the_kernel_compiles(
    slow_compile: SlowCompile, tiny_database, caplog: pytest.LogCaptureFixture
) -> None:
    obs = simulate("triangle", np.random.default_rng(5)).observation
    rec = Recognizer(tiny_database, threshold=math.inf)
    with caplog.at_level(logging.WARNING, logger="robochat"):
        got = _in_thread(lambda: rec.recognize(obs))
        # It came back while the compiler was still busy: it never waited for it.
        assert got is not None, "the recognition waited for the compiler"
        assert slow_compile.started.wait(BOUND) and not slow_compile.release.is_set()
        assert jit.state() == "compiling"
        # One line says what is going on (after a moment: a cache load says nothing).
        for _ in range(200):
            if any("preparing the gesture kernels" in r.getMessage() for r in caplog.records):
                break
            threading.Event().wait(0.05)
        notices = [r for r in caplog.records if "preparing the gesture kernels" in r.getMessage()]
        assert len(notices) == 1 and notices[0].name.startswith("robochat")
        # The same answer as the numpy code alone.
        icp.USE_COMPILED = False
        numpy_only = rec.recognize(obs)
        icp.USE_COMPILED = True
        assert (got.gesture, got.best) == (numpy_only.gesture, numpy_only.best)  # type: ignore[attr-defined]
        assert got.scores == numpy_only.scores  # type: ignore[attr-defined]
        # Once compiled, the kernel serves, with the same answer to rounding.
        slow_compile.release.set()
        ready = jit.kernel(wait=True, timeout=BOUND)
        assert jit.state() == ("ready" if ready is not None else "unavailable")
        compiled = rec.recognize(obs)
        assert (compiled.gesture, compiled.best) == (numpy_only.gesture, numpy_only.best)
        for g, e in numpy_only.scores.items():
            assert compiled.scores[g] == pytest.approx(e, rel=1e-9, abs=1e-12)


@pytest.mark.slow
def test_a_watch_with_a_gesture_finishes_while_the_kernel_still_compiles(
    slow_compile: SlowCompile, scenes, shipped_database
) -> None:
    from robochat.language import parse_program
    from robochat.live.camera import watch
    from robochat.live.demo import FIG1, fig1_script

    scene = scenes.get("fig1", fig1_script())
    res = _in_thread(lambda: watch(scene.path, database=shipped_database))
    assert res is not None, "the watch stalled on the compiler"
    assert not slow_compile.release.is_set()
    assert [g.gesture for g in res.of("gesture")] == ["two"]  # type: ignore[attr-defined]
    assert list(res.programs) == [parse_program(FIG1)]  # type: ignore[attr-defined]


def test_warm_up_waits_and_reports(slow_compile: SlowCompile) -> None:
    threading.Timer(0.2, slow_compile.release.set).start()
    report = jit.warm_up(timeout=BOUND)
    assert slow_compile.release.is_set()
    assert report.state in ("ready", "unavailable")
    assert (report.state == "ready") == (report.numba is not None and _kernels.njit is not None)
    assert report.to_json()["state"] == report.state and report.describe()


def test_a_failing_compile_leaves_numpy_serving(monkeypatch: pytest.MonkeyPatch, tiny_database) -> None:
    def broken():  # type: ignore[no-untyped-def]
        raise RuntimeError("no LLVM here")

    if jit._thread is not None:
        jit._done.wait(BOUND)
    monkeypatch.setattr(_kernels, "match", broken)
    for name, value in (("_done", threading.Event()), ("_thread", None), ("_kernel", None), ("_noticed", False)):
        monkeypatch.setattr(jit, name, value)
    assert jit.warm_up(timeout=BOUND).state == "unavailable"
    assert jit.kernel() is None
    got = Recognizer(tiny_database).recognize(simulate("square", np.random.default_rng(1), clean=True).observation)
    assert got.gesture == "square", got.reason


def test_the_warmup_command_reports_in_text_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from robochat.cli import main

    assert main(["warmup"]) == 0
    out = capsys.readouterr().out
    assert "gesture kernels ready" in out or "numba is not installed" in out
    assert main(["warmup", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["state"] in ("ready", "unavailable") and set(got) == {"state", "seconds", "numba"}


def test_a_second_first_call_of_kernels_match_waits_for_the_first(monkeypatch: pytest.MonkeyPatch) -> None:
    # Two threads asking _kernels.match() for the first time at once: the second must get the
    # kernel the first is compiling, not None ("numba cannot compile here").
    started, release = threading.Event(), threading.Event()

    def slow_kernel(*args):  # type: ignore[no-untyped-def]
        started.set()
        release.wait(BOUND)

    monkeypatch.setattr(_kernels, "njit", object())
    monkeypatch.setattr(_kernels, "_match", slow_kernel, raising=False)  # absent without numba
    monkeypatch.setattr(_kernels, "_checked", False)
    monkeypatch.setattr(_kernels, "_compiled", None)
    out: dict[str, object] = {}
    first = threading.Thread(target=lambda: out.setdefault("first", _kernels.match()), daemon=True)
    first.start()
    assert started.wait(BOUND)
    second = threading.Thread(target=lambda: out.setdefault("second", _kernels.match()), daemon=True)
    second.start()
    second.join(0.2)
    release.set()
    first.join(BOUND)
    second.join(BOUND)
    assert out == {"first": slow_kernel, "second": slow_kernel}


@pytest.mark.parametrize("value", ["nan", "-1", "0"])
def test_a_bad_warmup_timeout_is_a_usage_error(value: str, capsys: pytest.CaptureFixture[str]) -> None:
    from robochat.cli import main

    assert main(["warmup", "--timeout", value]) == 2
    assert "--timeout" in capsys.readouterr().err
