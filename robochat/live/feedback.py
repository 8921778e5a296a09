"""Feedback events of the vision front end: what the diver is told, and what the journal keeps.

Every event is a frozen dataclass stamped with the source time ``t`` (s). ``describe()`` is
the line the CLI prints; ``to_json()`` the journal record (``{"type": kind, "t": ..., ...}``).
The same events are offered to a backend that has a ``feedback(event)`` method, so a robot
can turn them into lights or sounds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from robochat.gestures.observation import Observation

__all__ = [
    "ActionEvent",
    "CardEvent",
    "EStopEvent",
    "GestureEvent",
    "ProgramEvent",
    "ResumeEvent",
    "TokenEvent",
    "VisionEvent",
    "observation_from_json",
    "observation_to_json",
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
class VisionEvent:
    t: float
    kind: ClassVar[str] = "event"

    def describe(self) -> str:
        return f"{self.t:8.2f} s  {self.kind}"

    def to_json(self) -> dict[str, Any]:
        return {"type": self.kind, "t": float(self.t)}


@dataclass(frozen=True)
class CardEvent(VisionEvent):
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
class TokenEvent(VisionEvent):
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
class GestureEvent(VisionEvent):
    """A captured gesture (an input: its observation is kept) and what it was recognised as."""

    t_start: float = 0.0
    gesture: str | None = None
    tokens: tuple[str, ...] = ()
    reason: str = ""
    recognition: dict[str, Any] = field(default_factory=dict)
    observation: Observation | None = None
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
        return f"{self.t:8.2f} s  gesture REJECTED ({span}): {self.reason}{near}"

    def to_json(self) -> dict[str, Any]:
        return {
            **super().to_json(), "t_start": float(self.t_start), "gesture": self.gesture,
            "tokens": list(self.tokens), "reason": self.reason, "recognition": self.recognition,
            "observation": observation_to_json(self.observation) if self.observation is not None else None,
        }  # fmt: skip


@dataclass(frozen=True)
class ProgramEvent(VisionEvent):
    """A program handed to the robot: queued, running, finished, failed, estopped or refused."""

    status: str = "running"
    program: int = 0
    text: str = ""
    message: str = ""
    kind: ClassVar[str] = "program"

    def describe(self) -> str:
        msg = f": {self.message}" if self.message else ""
        num = f" {self.program}" if self.program else ""
        return f"{self.t:8.2f} s  program{num} {self.status.upper()}{msg}  [{self.text}]"

    def to_json(self) -> dict[str, Any]:
        return {
            **super().to_json(), "status": self.status, "program": self.program, "text": self.text,
            "message": self.message,
        }  # fmt: skip


@dataclass(frozen=True)
class ActionEvent(VisionEvent):
    """An action the robot completed (or that the e-stop cut: ``cut``)."""

    seq: int = 0
    action: str = ""
    params: dict[str, float] = field(default_factory=dict)
    t_start: float = 0.0
    pose: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    cut: bool = False
    kind: ClassVar[str] = "action"

    def describe(self) -> str:
        p = " ".join(f"{k.lower()}={v:g}" for k, v in self.params.items())
        x, y, d, h = self.pose
        cut = " (CUT by the e-stop)" if self.cut else ""
        return f"{self.t:8.2f} s  [{self.seq}] {self.action} {p} -> x={x:.2f} y={y:.2f} heading={h:.0f}{cut}"

    def to_json(self) -> dict[str, Any]:
        x, y, d, h = self.pose
        return {
            **super().to_json(), "seq": self.seq, "action": self.action,
            "params": {k.lower(): float(v) for k, v in self.params.items()}, "t_start": float(self.t_start),
            "pose": {"x": _r(x, 6), "y": _r(y, 6), "depth": _r(d, 6), "heading": _r(h, 6)}, "cut": self.cut,
        }  # fmt: skip


@dataclass(frozen=True)
class EStopEvent(VisionEvent):
    reason: str = "ESTOP card"
    kind: ClassVar[str] = "estop"

    def describe(self) -> str:
        return f"{self.t:8.2f} s  EMERGENCY STOP ({self.reason}); show RESUME to release"

    def to_json(self) -> dict[str, Any]:
        return {**super().to_json(), "reason": self.reason}


@dataclass(frozen=True)
class ResumeEvent(VisionEvent):
    released: bool = True
    kind: ClassVar[str] = "resume"

    def describe(self) -> str:
        what = "e-stop released" if self.released else "nothing to release"
        return f"{self.t:8.2f} s  RESUME: {what}"

    def to_json(self) -> dict[str, Any]:
        return {**super().to_json(), "released": self.released}
