"""The feedback of a live session: what the diver is told, and what the journal keeps.

One vocabulary. What happens to a program and its actions is told by the interpreter's own
events (:class:`~robochat.interpreter.ProgramStarted`, :class:`~robochat.interpreter.ActionFinished`,
:class:`~robochat.interpreter.ProgramFinished`, :class:`~robochat.interpreter.ProgramFailed`,
:class:`~robochat.interpreter.ProgramEmergencyStopped`), passed on as they are. The live layer
adds only what the interpreter never sees: a counted card, a gesture, a token offered to the
composer, a program queued behind another or refused before it moved, the e-stop card and
RESUME (:class:`LiveEvent` and its subclasses).

Every event has the source time ``t`` (s) and ``kind``. :func:`describe` is the line the CLI
prints and :func:`to_json` the journal record (``{"type": ..., "t": ..., ...}``, where
``type`` is :func:`topic`: card, gesture, token, hole, held, which, program, action, estop or
resume). The same
events are offered to a backend that has a ``feedback(event)`` method, so a robot can turn
them into lights or sounds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any, ClassVar

import numpy as np

from robochat.gestures.observation import Observation
from robochat.interpreter.events import (
    ActionFinished,
    Event,
    ProgramEmergencyStopped,
    ProgramFailed,
    ProgramFinished,
    ProgramStarted,
)
from robochat.interpreter.model import Pose
from robochat.interpreter.signals import AnswerEvent, SignalEvent
from robochat.live.live_event import LiveEvent
from robochat.live.program_notes import (
    ProgramAwaiting,
    ProgramCancelled,
    ProgramConfirmed,
    ProgramQueued,
    ProgramRefused,
    program_line,
    program_record,
)

__all__ = [
    "FeedbackEvent",
    "CardEvent",
    "EStopEvent",
    "GestureEvent",
    "HeldEvent",
    "HoleEvent",
    "HoleStatus",
    "LiveEvent",
    "PROGRAM_NEWS",
    "ProgramAwaiting",
    "ProgramCancelled",
    "ProgramConfirmed",
    "ProgramNews",
    "ProgramQueued",
    "ProgramRefused",
    "ResumeEvent",
    "RobotActionEvent",
    "TokenEvent",
    "describe",
    "WhichEvent",
    "observation_from_json",
    "observation_to_json",
    "to_json",
    "topic",
]


def _r(x: float, nd: int = 4) -> float:
    return round(float(x), nd)


def observation_to_json(obs: Observation) -> dict[str, Any]:
    """``{"points": [[t, marker, x, y], ...], "side": {marker: px}}``."""
    # Full precision: a replay must re-recognise exactly what the session saw.
    pts = [[float(t), int(m), float(x), float(y)] for t, m, x, y in np.asarray(obs.points).reshape(-1, 4)]
    return {"points": pts, "side": {str(k): float(v) for k, v in obs.side.items()}}


def observation_from_json(data: dict[str, Any]) -> Observation:
    pts = np.asarray(data.get("points", []), dtype=float).reshape(-1, 4)
    side = {int(k): float(v) for k, v in dict(data.get("side", {})).items()}
    return Observation(points=pts, side=side)


@dataclass(frozen=True)
class CardEvent(LiveEvent):
    """A card counted (an input of the session: replay re-runs from these)."""

    token: str = ""
    marker: int = -1
    since: float = 0.0
    kind: ClassVar[str] = "card"

    def describe(self) -> str:
        return f"{self.t:8.2f} s  card {self.token} (marker {self.marker})"

    def to_json(self) -> dict[str, Any]:
        return {**super().to_json(), "token": self.token, "marker": self.marker, "since": float(self.since)}


@dataclass(frozen=True)
class TokenEvent(LiveEvent):
    """A token offered to the composer: accepted, or rejected with the reason and what fits."""

    token: str = ""
    source: str = "card"  # "card" or "gesture"
    accepted: bool = True
    reason: str = ""
    expected: tuple[str, ...] = ()
    pending: tuple[str, ...] = ()
    kind: ClassVar[str] = "token"

    def describe(self) -> str:
        if self.accepted:
            note = f": {self.reason}" if self.reason else ""
            return f"{self.t:8.2f} s  + {self.token:<12} [{' '.join(self.pending)}]{note}"
        fits = f" (expected: {', '.join(self.expected[:8])}{' ...' if len(self.expected) > 8 else ''})"
        return f"{self.t:8.2f} s  x {self.token:<12} REJECTED: {self.reason}{fits if self.expected else ''}"

    def to_json(self) -> dict[str, Any]:
        return {
            **super().to_json(), "token": self.token, "source": self.source, "accepted": self.accepted,
            "reason": self.reason, "expected": list(self.expected), "pending": list(self.pending),
        }  # fmt: skip


@dataclass(frozen=True, eq=False)
class GestureEvent(LiveEvent):
    """A captured gesture (an input: its observation is kept) and what it was recognised as."""

    t_start: float = 0.0
    gesture: str | None = None
    tokens: tuple[str, ...] = ()
    reason: str = ""
    recognition: dict[str, Any] = field(default_factory=dict)
    observation: Observation | None = None
    verdict: str = ""  # robochat.gestures.result.Verdict's value: accepted, unsure, not_a_gesture
    kind: ClassVar[str] = "gesture"

    def describe(self) -> str:
        span = f"{self.t_start:.2f}-{self.t:.2f} s"
        if self.gesture:
            f = self.recognition.get("features") or {}
            bits = [str(f["handedness"])] if f.get("handedness") else []
            if isinstance(f.get("size"), int | float):
                unit = {"card": "card widths", "px": "px"}.get(str(f.get("size_unit")), "")
                bits.append(f"size {f['size']:.1f} {unit}".rstrip())
            if isinstance(f.get("orientation"), int | float):
                bits.append(f"{f['orientation']:.0f} deg")
            what = f"{span}{', ' if bits else ''}{', '.join(bits)}"
            return f"{self.t:8.2f} s  gesture {self.gesture} ({what}) -> {' '.join(self.tokens) or '(nothing)'}"
        best = self.recognition.get("best")
        near = f"; closest: {best}" if best else ""
        if self.verdict == "not_a_gesture":
            return f"{self.t:8.2f} s  NOT A GESTURE ({span}), ignored: {self.reason}{near}"
        return f"{self.t:8.2f} s  gesture NOT UNDERSTOOD ({span}): {self.reason}{near}; draw it again"

    def to_json(self) -> dict[str, Any]:
        return {
            **super().to_json(), "t_start": float(self.t_start), "gesture": self.gesture,
            "tokens": list(self.tokens), "reason": self.reason, "recognition": self.recognition,
            "observation": observation_to_json(self.observation) if self.observation is not None else None,
            **({"verdict": self.verdict} if self.verdict else {}),
        }  # fmt: skip


class HoleStatus(Enum):
    """What happened to the hole a gesture the robot could not take left in the program."""

    OPENED = "opened"
    """A gesture was not understood (or its tokens did not fit): nothing after it runs until
    the diver resolves it; cards shown meanwhile are held."""
    FILLED = "filled"
    """The next accepted gesture took its place (an hourglass: deleting the token before it);
    it comes only with nothing held."""
    REMOVED = "removed"
    """The DELETE card took it out; it comes only with nothing held."""
    CLEARED = "cleared"
    """CLEAR discarded the unfinished program, the hole and the held cards."""
    SKIPPED = "skipped"
    """After a held EXECUTE the robot read back the program without it, and the diver ran that
    with the OK card: the held cards follow what came before it (a stray movement)."""


@dataclass(frozen=True)
class HoleEvent(LiveEvent):
    """A hole in the program (issue 21): where a gesture the robot could not take was drawn.

    ``after`` the program's tokens before it; ``gesture`` the closest gesture (None: unknown);
    ``candidates`` the gestures it may be (a "which one?"); ``held`` the cards waiting on it;
    ``reason`` what happened and what resolves it."""

    status: HoleStatus = HoleStatus.OPENED
    after: tuple[str, ...] = ()
    gesture: str | None = None
    candidates: tuple[str, ...] = ()
    held: tuple[str, ...] = ()
    reason: str = ""
    kind: ClassVar[str] = "hole"

    def describe(self) -> str:
        where = f"after [{' '.join(self.after)}]" if self.after else "at the start"
        held = f"; held: {' '.join(self.held)}" if self.held else ""
        return f"{self.t:8.2f} s  HOLE {self.status.value.upper()} {where}: {self.reason}{held}"

    def to_json(self) -> dict[str, Any]:
        return {
            **super().to_json(), "status": self.status.value, "after": list(self.after), "gesture": self.gesture,
            "candidates": list(self.candidates), "held": list(self.held), "reason": self.reason,
        }  # fmt: skip


@dataclass(frozen=True)
class HeldEvent(LiveEvent):
    """A card shown while a hole is open: held (neither dropped nor appended) until the hole is
    resolved, then fed in order. ``held`` all the cards waiting, this one last."""

    token: str = ""
    held: tuple[str, ...] = ()
    reason: str = ""
    kind: ClassVar[str] = "held"

    def describe(self) -> str:
        return f"{self.t:8.2f} s  HELD {self.token}: {self.reason}"

    def to_json(self) -> dict[str, Any]:
        return {**super().to_json(), "token": self.token, "held": list(self.held), "reason": self.reason}


@dataclass(frozen=True)
class EStopEvent(LiveEvent):
    reason: str = "ESTOP card"
    kind: ClassVar[str] = "estop"

    def describe(self) -> str:
        return f"{self.t:8.2f} s  EMERGENCY STOP ({self.reason}); show RESUME to release"

    def to_json(self) -> dict[str, Any]:
        return {**super().to_json(), "reason": self.reason}


@dataclass(frozen=True)
class ResumeEvent(LiveEvent):
    released: bool = True
    kind: ClassVar[str] = "resume"

    def describe(self) -> str:
        what = "e-stop released" if self.released else "nothing to release"
        return f"{self.t:8.2f} s  RESUME: {what}"

    def to_json(self) -> dict[str, Any]:
        return {**super().to_json(), "released": self.released}


@dataclass(frozen=True)
class RobotActionEvent(LiveEvent):
    """A real-time robot finished an action: ``t`` is the source time it was told at, ``action``
    the interpreter's event on the robot's clock (wall-clock seconds of the session; vehicle
    seconds under a SITL speed-up). Journalled as an ``action`` record with ``robot_t`` and
    ``robot_t_start`` beside the source's ``t``."""

    action: ActionFinished | None = None
    kind: ClassVar[str] = "action"

    def describe(self) -> str:
        a = self.action
        if a is None:
            return f"{self.t:8.2f} s  action"
        return f"{describe(a)}  (source {self.t:.2f} s)"

    def to_json(self) -> dict[str, Any]:
        a = self.action
        if a is None:
            return super().to_json()
        return {**to_json(a), "t": float(self.t), "robot_t": float(a.t), "robot_t_start": float(a.t_start)}


#: What a live session emits: its own events and the interpreter's program and action events.
FeedbackEvent = LiveEvent | Event | SignalEvent | AnswerEvent
#: What happened to a program; every one has ``status``, ``program`` (0 until started) and ``text``.
ProgramNews = (
    ProgramStarted
    | ProgramFinished
    | ProgramFailed
    | ProgramEmergencyStopped
    | ProgramQueued
    | ProgramRefused
    | ProgramAwaiting
    | ProgramConfirmed
    | ProgramCancelled
)
PROGRAM_NEWS = (ProgramStarted, ProgramFinished, ProgramFailed, ProgramEmergencyStopped, ProgramQueued, ProgramRefused,
                ProgramAwaiting, ProgramConfirmed, ProgramCancelled)  # fmt: skip


def _message(ev: ProgramNews) -> str:
    if isinstance(ev, ProgramStarted):
        return f"{ev.n_actions} actions, {ev.duration:g} s"
    if isinstance(ev, ProgramFinished):
        return f"{ev.n_actions} actions"
    if isinstance(ev, ProgramEmergencyStopped):
        return f"action {ev.seq} cut, {ev.n_done} done" if ev.seq else f"{ev.n_done} actions done"
    if isinstance(ev, ProgramFailed):
        return ev.error
    return ev.message


def _pose_json(p: Pose | None) -> dict[str, float]:
    x, y, d, h = (float(v) for v in p) if p is not None else (0.0, 0.0, 0.0, 0.0)
    return {"x": _r(x, 6), "y": _r(y, 6), "depth": _r(d, 6), "heading": _r(h, 6)}


def topic(ev: FeedbackEvent) -> str:
    """The journal's ``type`` of an event: card, gesture, token, program, action, estop, resume."""
    if isinstance(ev, ActionFinished):
        return "action"
    if isinstance(ev, PROGRAM_NEWS):
        return "program"
    return ev.kind


def describe(ev: FeedbackEvent) -> str:
    """The line the diver's console shows for ``ev``."""
    if isinstance(ev, LiveEvent | SignalEvent | AnswerEvent):
        return ev.describe()
    if isinstance(ev, ActionFinished):
        p = " ".join(f"{k.lower()}={v:g}" for k, v in (ev.params or {}).items())
        x, y, _d, h = ev.pose if ev.pose is not None else (0.0, 0.0, 0.0, 0.0)
        return f"{ev.t:8.2f} s  [{ev.seq}] {ev.name} {p} -> x={x:.2f} y={y:.2f} heading={h:.0f}"
    if isinstance(ev, PROGRAM_NEWS):
        return program_line(ev.t, ev.status, ev.program, ev.text, _message(ev))
    return ev.describe()


def to_json(ev: FeedbackEvent) -> dict[str, Any]:
    """The journal record of ``ev`` (the keys the journal has always had)."""
    if isinstance(ev, LiveEvent | SignalEvent | AnswerEvent):
        return ev.to_json()
    if isinstance(ev, ActionFinished):
        return {
            "type": "action", "t": float(ev.t), "seq": ev.seq, "action": ev.name,
            "params": {k.lower(): float(v) for k, v in (ev.params or {}).items()}, "t_start": float(ev.t_start),
            "pose": _pose_json(ev.pose), "cut": False,
        }  # fmt: skip
    if isinstance(ev, PROGRAM_NEWS):
        return program_record(ev.t, ev.status, ev.program, ev.text, _message(ev))
    return {"type": ev.kind, "t": float(ev.t), "program": ev.program}


@dataclass(frozen=True)
class WhichEvent(LiveEvent):
    """A gesture too close between two candidates that both fit the program: the diver is asked
    which one (nothing was fed; draw it again)."""

    candidates: tuple[str, ...] = ()
    tokens: tuple[tuple[str, ...], ...] = ()
    reason: str = ""
    kind: ClassVar[str] = "which"

    def describe(self) -> str:
        opts = " or ".join(f"{g} ({' '.join(t)})" for g, t in zip(self.candidates, self.tokens, strict=False))
        return f"{self.t:8.2f} s  WHICH ONE? {opts}: draw it again"

    def to_json(self) -> dict[str, Any]:
        return {**super().to_json(), "candidates": list(self.candidates), "tokens": [list(t) for t in self.tokens],
                "reason": self.reason}  # fmt: skip
