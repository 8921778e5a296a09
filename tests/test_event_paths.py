"""How far a card and a gesture travel through the package to reach the robot (issue 23).

A rendered scene is watched twice: once to learn when the event happens, then again with a
profiler (``sys.setprofile`` and ``threading.setprofile``, so the recognition thread is seen
too) from the frame that carries the event (a card: the frame that counts EXECUTE; a gesture:
the first frame after its drawing, which closes the capture) to the robot's first
``perform(command)``. Every call of robochat code in that window is recorded with its caller.

Two figures come out of it (``python tests/test_event_paths.py`` prints both, and the modules):

* **entered**: every robochat module whose code ran in the window, helpers included (the
  lexer's word table, the planner's expansion, the recogniser's stages ...);
* **path**: the modules the event is handed through from part to part: the robochat modules
  on the call stack, from the frame loop's entry down, whenever a call crosses from one part
  (vision, gestures, live, language, interpreter, backends) into another, the callee included.
  A part's inner modules that never call out of it (the marker detector and the card debouncer
  under ``vision.frontend``, the recogniser's stages under ``gestures.recognizer``) are not on it;
  they are in the first figure.

And one rule, **no going back**: no call in the window goes from a part to a part it may not
import (tests/test_import_graph.py's table), i.e. no lower stage calls back into a higher one
(such as vision calling the live layer's recognition). The window ends at the robot itself (the
interpreter calls the backend's ``perform`` through the ``Backend`` protocol), and the composer
reading the session's macros through its ``MacroSource`` protocol is a read, not a hand-off
(:data:`PROTOCOL_READS`).
"""

from __future__ import annotations

import importlib.util
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import CodeType, FrameType
from typing import Any

import pytest

import robochat

# The package as imported: CI installs it (site-packages), a checkout may run it from the tree.
PACKAGE = Path(robochat.__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("_import_graph", Path(__file__).with_name("test_import_graph.py"))
assert _spec is not None and _spec.loader is not None
_graph = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_graph)
ALLOWED: dict[str, set[str]] = _graph.ALLOWED
SHARED: set[str] = _graph.SHARED

# Issue 23's targets: a card reaches the robot through at most 12 modules and a gesture through
# at most 16, without going back. Both are held here, on the modules the event is handed
# through (``path``). The modules entered (helpers and stages included) are printed by
# ``python tests/test_event_paths.py`` and not held: splitting a long module into named stages
# (issue 23's size targets) adds to them, and their lines alone (5,514 for a card, 9,605 for a
# gesture at the last count) need more than 12 and 16 modules of at most 400 lines.
TARGET_CARD, TARGET_GESTURE = 12, 16
# Reads through a protocol a lower part declares, which are not the event going back: the
# composer reads the session's macros through its ``MacroSource`` (a value, at each token).
PROTOCOL_READS = {("language", "macros")}
# Where a frame enters the package: the live layer's frame loop (``Frames.frame(image, t)``).
ENTRY = ("robochat.live.frames", "frame")


def _module(filename: str) -> str | None:
    """The robochat module a code object's file is (None: not robochat's, or generated code)."""
    if not filename.endswith(".py"):
        return None
    try:
        rel = Path(filename).resolve().relative_to(PACKAGE.parent)
    except ValueError:
        return None
    parts = rel.with_suffix("").parts
    if parts[0] != "robochat":
        return None
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


@dataclass
class Walk:
    """What the profiler saw between the start frame and the robot's first command."""

    entered: list[str] = field(default_factory=list)
    path: list[str] = field(default_factory=list)
    back: set[tuple[str, str, str]] = field(default_factory=set)  # (caller, callee, function)


class _Profiler:
    def __init__(self, start: float, backend_perform: CodeType) -> None:
        self.start = start
        self.perform = backend_perform
        self.on = False
        self.done = False
        self.walk = Walk()
        self._names: dict[str, str | None] = {}

    def _mod(self, code: CodeType) -> str | None:
        name = code.co_filename
        if name not in self._names:
            self._names[name] = _module(name)
        return self._names[name]

    def __call__(self, frame: FrameType, event: str, arg: Any) -> None:
        if event != "call" or self.done:
            return
        code = frame.f_code
        mod = self._mod(code)
        if mod is None:
            return
        if not self.on:
            if (mod, code.co_name) == ENTRY and frame.f_locals["t"] >= self.start:
                self.on = True
            else:
                return
        if code is self.perform:
            self.done = True
            return
        stack: list[str] = []  # robochat modules from this call up to the frame's entry
        f: FrameType | None = frame
        while f is not None:
            m = self._mod(f.f_code)
            if m is not None:
                stack.append(m)
            if f.f_code.co_name == ENTRY[1] and m == ENTRY[0]:  # the frame loop's entry: the top
                break
            f = f.f_back
        else:  # not under a frame's entry: the loop between frames (reading the next one), or a thread
            if threading.current_thread() is threading.main_thread():
                return
        walk = self.walk
        if mod not in walk.entered:
            walk.entered.append(mod)
        caller = next((m for m in stack[1:] if m != mod), None) if len(stack) > 1 else None
        if caller is not None and _part(caller) != _part(mod) and _part(mod) not in SHARED:
            for m in stack:
                if m not in walk.path:
                    walk.path.append(m)
            src, dst = _part(caller), _part(mod)
            if dst not in ALLOWED.get(src, set()) and (src, code.co_name) not in PROTOCOL_READS:
                walk.back.add((caller, mod, code.co_name))


def _robot() -> Any:
    from robochat.interpreter import SimRobot

    return SimRobot()


def walk_of(video: Path, start: Callable[[Any], float], **watch: Any) -> Walk:
    """Watch ``video`` (untraced, to find the start time), then again under the profiler."""
    from robochat.interpreter import SimRobot
    from robochat.live.camera import watch as run

    first = run(video, backend=_robot(), **watch)
    prof = _Profiler(start(first), SimRobot.perform.__code__)
    sys.setprofile(prof)
    threading.setprofile(prof)
    try:
        again = run(video, backend=_robot(), **watch)
    finally:
        sys.setprofile(None)
        threading.setprofile(None)
    assert prof.done, "the robot was never reached"
    assert list(again.programs) == list(first.programs)
    return prof.walk


def _card_start(res: Any) -> float:
    return next(e.t for e in res.of("card") if e.token == "EXECUTE")


def _gesture_start(res: Any) -> float:
    return next(e.t for e in res.of("gesture"))  # the drawing's end; the next frame closes it


@pytest.fixture(scope="module")
def walks(scenes: Any) -> dict[str, Walk]:
    from robochat.vision.render import Script

    card = scenes.get("path_card", Script().cards("MOVE_FORWARD EXECUTE"))
    gesture = scenes.get("path_gesture", Script().gesture("triangle").cards("EXECUTE"))
    return {"card": walk_of(card.path, _card_start), "gesture": walk_of(gesture.path, _gesture_start)}


@pytest.mark.slow
def test_a_card_reaches_the_robot_without_going_back(walks: dict[str, Walk]) -> None:
    w = walks["card"]
    assert sorted(w.back) == []
    assert {"robochat.vision.frontend", "robochat.language.composer", "robochat.interpreter.session"} <= set(w.path)
    assert len(w.path) <= TARGET_CARD, _over("card", w.path, TARGET_CARD)


@pytest.mark.slow
def test_a_gesture_reaches_the_robot_without_going_back(walks: dict[str, Walk]) -> None:
    w = walks["gesture"]
    assert sorted(w.back) == []
    assert "robochat.gestures.recognizer" in w.path and "robochat.language.composer" in w.path
    assert len(w.path) <= TARGET_GESTURE, _over("gesture", w.path, TARGET_GESTURE)


def _over(what: str, path: list[str], target: int) -> str:
    names = " ".join(m.removeprefix("robochat.") for m in path)
    return f"a {what} is handed through {len(path)} modules on its way to the robot (at most {target}): {names}"


def test_a_call_back_up_is_reported() -> None:
    """The rule itself: under a frame's entry, live calling vision is going down; vision calling
    into live is going back."""
    prof = _Profiler(0.0, _robot.__code__)
    prof.on = True
    ns: dict[str, Any] = {}
    for rel, src in (("live/stream.py", "def up():\n    return 1\n"), ("vision/frontend.py", "def down():\n    up()\n"),
                     ("live/frames.py", "def frame(t):\n    down()\n")):  # fmt: skip
        exec(compile(src, str(PACKAGE / rel), "exec"), ns)
    sys.setprofile(prof)
    try:
        ns["frame"](0.0)
    finally:
        sys.setprofile(None)
    assert prof.walk.back == {("robochat.vision.frontend", "robochat.live.stream", "up")}
    assert prof.walk.entered == ["robochat.live.frames", "robochat.vision.frontend", "robochat.live.stream"]


if __name__ == "__main__":  # pragma: no cover - the figures, for docs/architecture.md
    import tempfile

    from robochat.vision.render import Script, render_video

    with tempfile.TemporaryDirectory() as tmp:
        for name, script, start in (
            ("card", Script().cards("MOVE_FORWARD EXECUTE"), _card_start),
            ("gesture", Script().gesture("triangle").cards("EXECUTE"), _gesture_start),
        ):
            out = Path(tmp) / f"{name}.avi"
            render_video(script, out, size=(320, 240), fps=15.0, seed=0)
            w = walk_of(out, start)
            target = TARGET_CARD if name == "card" else TARGET_GESTURE
            print(f"{name}: path {len(w.path)} modules, entered {len(w.entered)} (target {target}),"
                  f" going back {len(w.back)}")  # fmt: skip
            print("  path:   ", " ".join(m.removeprefix("robochat.") for m in w.path))
            print("  entered:", " ".join(m.removeprefix("robochat.") for m in w.entered))
            for caller, callee, fn in sorted(w.back):
                print(f"  back:    {caller} -> {callee}.{fn}")
